//! `safethrow report saturation`: do the deterministic actors sit at the box edge? Reads short
//! diagnosis runs laid out as `RUNS/<variant>/<algo>-s<seed>/` (ours: eval.csv and progress.csv,
//! `scripts/saturation_diagnosis.sh`) and, optionally, Stable-Baselines3's checks of the same
//! variants as `SB3/<variant>/<algo>-s<seed>.jsonl` (`scripts/sb3_saturation_check.py`), and
//! lays out per validation step: the share of deterministic actions with some |a| ≥ 0.999, the
//! mean |pre-tanh|, the critic loss, the training throws' success and the validation success.
use crate::pipeline::run_log::{EVAL, EvalRow, PROGRESS, ProgressRow, read_csv};
use anyhow::{Context, Result, bail};
use serde::{Deserialize, Serialize};
use std::collections::BTreeMap;
use std::fmt::Write as _;
use std::path::Path;

/// One validation point of one run.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Point {
    /// "ours" or "sb3".
    pub source: String,
    pub variant: String,
    pub algorithm: String,
    pub seed: u64,
    pub step: u64,
    pub at_edge: f64,
    pub mean_abs_pre_tanh: f64,
    /// Mean critic loss over the log window ending at this step (NaN where not logged).
    pub critic_loss: f64,
    /// Success of the exploring training throws over the last window (NaN where not logged).
    pub train_success: f64,
    pub validation_success: f64,
    pub validation_episodes: usize,
}

/// `<algo>-s<seed>` → (algo, seed).
fn run_name(name: &str) -> Option<(String, u64)> {
    let (algo, seed) = name.rsplit_once("-s")?;
    Some((algo.to_string(), seed.parse().ok()?))
}

fn sorted_entries(dir: &Path) -> Result<Vec<std::path::PathBuf>> {
    let mut v: Vec<_> = std::fs::read_dir(dir).with_context(|| format!("cannot list {}", dir.display()))?.map(|e| Ok(e?.path())).collect::<Result<_>>()?;
    v.sort();
    Ok(v)
}

/// Our runs' points: every eval.csv row, with the progress row of the same step beside it.
pub fn read_ours(runs: &Path) -> Result<Vec<Point>> {
    let mut out = Vec::new();
    for variant_dir in sorted_entries(runs)?.into_iter().filter(|p| p.is_dir()) {
        let variant = variant_dir.file_name().map(|n| n.to_string_lossy().to_string()).unwrap_or_default();
        for run in sorted_entries(&variant_dir)?.into_iter().filter(|p| p.join(EVAL).exists()) {
            let name = run.file_name().map(|n| n.to_string_lossy().to_string()).unwrap_or_default();
            let Some((algorithm, seed)) = run_name(&name) else { bail!("{}: a run folder is named <algo>-s<seed>", run.display()) };
            let progress: BTreeMap<u64, ProgressRow> = if run.join(PROGRESS).exists() { read_csv::<ProgressRow>(&run.join(PROGRESS))?.into_iter().map(|r| (r.step, r)).collect() } else { BTreeMap::new() };
            for e in read_csv::<EvalRow>(&run.join(EVAL))? {
                let p = progress.get(&e.step);
                out.push(Point {
                    source: "ours".into(),
                    variant: variant.clone(),
                    algorithm: algorithm.clone(),
                    seed,
                    step: e.step,
                    at_edge: e.at_edge,
                    mean_abs_pre_tanh: e.mean_abs_pre_tanh,
                    critic_loss: p.map_or(f64::NAN, |p| p.critic_loss),
                    train_success: p.map_or(f64::NAN, |p| p.success_rate),
                    validation_success: e.success_rate,
                    validation_episodes: e.episodes,
                });
            }
        }
    }
    Ok(out)
}

/// A line of `sb3_saturation_check.py`'s output.
#[derive(Deserialize)]
struct Sb3Line {
    step: u64,
    at_edge_throws: f64,
    mean_abs_pre_tanh: f64,
    #[serde(default = "nan")]
    critic_loss: f64,
    #[serde(default = "nan")]
    train_success: f64,
    success: f64,
    scenes: usize,
}

fn nan() -> f64 {
    f64::NAN
}

/// SB3's points from `SB3/<variant>/<algo>-s<seed>.jsonl`.
pub fn read_sb3(dir: &Path) -> Result<Vec<Point>> {
    let mut out = Vec::new();
    for variant_dir in sorted_entries(dir)?.into_iter().filter(|p| p.is_dir()) {
        let variant = variant_dir.file_name().map(|n| n.to_string_lossy().to_string()).unwrap_or_default();
        for file in sorted_entries(&variant_dir)?.into_iter().filter(|p| p.extension().is_some_and(|e| e == "jsonl")) {
            let stem = file.file_stem().map(|n| n.to_string_lossy().to_string()).unwrap_or_default();
            let Some((algorithm, seed)) = run_name(&stem) else { bail!("{}: an SB3 check is named <algo>-s<seed>.jsonl", file.display()) };
            let text = std::fs::read_to_string(&file).with_context(|| format!("cannot read {}", file.display()))?;
            for (i, line) in text.lines().enumerate().filter(|(_, l)| !l.trim().is_empty()) {
                let l: Sb3Line = crate::config::parse_json(line, format_args!("{} line {}", file.display(), i + 1))?;
                out.push(Point {
                    source: "sb3".into(),
                    variant: variant.clone(),
                    algorithm: algorithm.clone(),
                    seed,
                    step: l.step,
                    at_edge: l.at_edge_throws,
                    mean_abs_pre_tanh: l.mean_abs_pre_tanh,
                    critic_loss: l.critic_loss,
                    train_success: l.train_success,
                    validation_success: l.success,
                    validation_episodes: l.scenes,
                });
            }
        }
    }
    Ok(out)
}

type Key = (String, String, String);

fn mean(v: &[f64]) -> f64 {
    v.iter().sum::<f64>() / v.len() as f64
}

/// "0.42 (0.40, 0.44)": the mean over seeds with each seed's value.
fn over_seeds(v: &[f64], digits: usize) -> String {
    let each: Vec<String> = v.iter().map(|x| format!("{x:.digits$}")).collect();
    if v.len() == 1 { each[0].clone() } else { format!("{:.digits$} ({})", mean(v), each.join(", ")) }
}

/// The summary (each run's last point, and its best validation) and the per-step table.
pub fn markdown(points: &[Point], provenance: &str) -> String {
    let mut runs: BTreeMap<Key, BTreeMap<u64, Vec<&Point>>> = BTreeMap::new();
    for p in points {
        runs.entry((p.source.clone(), p.variant.clone(), p.algorithm.clone())).or_default().entry(p.seed).or_default().push(p);
    }
    let mut s = String::new();
    let _ = writeln!(s, "# Saturation diagnosis: PFR15, milk, mixed 0–5 obstacles\n\n{provenance}\n");
    let _ = writeln!(s, "At each run's last validation (mean over seeds, then each seed): the share of validation throws with some action component at |a| ≥ 0.999, the mean |pre-tanh| output, the critic loss (mean over the last log window), the exploring training throws' success (last 1000), the validation success and each seed's best validation success (over trained policies: SB3's step-0 check of the untrained actor is listed per step below but not counted as a best).\n");
    let _ = writeln!(s, "| source | variant | algorithm | seeds | last step | at edge | mean pre-tanh | critic loss | training success | validation success | best validation |");
    let _ = writeln!(s, "| --- | --- | --- | --- | --- | --- | --- | --- | --- | --- | --- |");
    for ((source, variant, algorithm), seeds) in &runs {
        let last: Vec<&Point> = seeds.values().filter_map(|v| v.iter().max_by_key(|p| p.step).copied()).collect();
        let col = |f: fn(&Point) -> f64, d: usize| over_seeds(&last.iter().map(|p| f(p)).collect::<Vec<_>>(), d);
        // Over trained policies only (SB3's checks start with the untrained actor at step 0).
        let best: Vec<f64> = seeds.values().map(|v| v.iter().filter(|p| p.step > 0).map(|p| p.validation_success).fold(f64::NEG_INFINITY, f64::max)).collect();
        let steps: Vec<u64> = last.iter().map(|p| p.step).collect();
        let _ = writeln!(
            s,
            "| {source} | {variant} | {} | {} | {} | {} | {} | {} | {} | {} | {} |",
            algorithm.to_uppercase(),
            seeds.len(),
            steps.iter().min().map_or(0, |&m| m),
            col(|p| p.at_edge, 2),
            col(|p| p.mean_abs_pre_tanh, 2),
            col(|p| p.critic_loss, 4),
            col(|p| p.train_success, 2),
            col(|p| p.validation_success, 2),
            over_seeds(&best, 2),
        );
    }
    let _ = writeln!(s, "\n## Per validation step (mean over seeds)\n");
    let _ = writeln!(s, "| source | variant | algorithm | step | at edge | mean pre-tanh | critic loss | training success | validation success |");
    let _ = writeln!(s, "| --- | --- | --- | --- | --- | --- | --- | --- | --- |");
    for ((source, variant, algorithm), seeds) in &runs {
        let mut by_step: BTreeMap<u64, Vec<&Point>> = BTreeMap::new();
        for p in seeds.values().flatten() {
            by_step.entry(p.step).or_default().push(p);
        }
        for (step, ps) in by_step {
            let m = |f: fn(&Point) -> f64| mean(&ps.iter().map(|p| f(p)).collect::<Vec<_>>());
            let _ = writeln!(
                s,
                "| {source} | {variant} | {} | {step} | {:.2} | {:.2} | {:.4} | {:.2} | {:.2} |",
                algorithm.to_uppercase(),
                m(|p| p.at_edge),
                m(|p| p.mean_abs_pre_tanh),
                m(|p| p.critic_loss),
                m(|p| p.train_success),
                m(|p| p.validation_success)
            );
        }
    }
    s
}

#[cfg(test)]
mod tests {
    use super::*;

    fn point(variant: &str, seed: u64, step: u64, edge: f64, val: f64) -> Point {
        Point {
            source: "ours".into(),
            variant: variant.into(),
            algorithm: "td3".into(),
            seed,
            step,
            at_edge: edge,
            mean_abs_pre_tanh: 10.0 * edge,
            critic_loss: 0.01,
            train_success: 0.1,
            validation_success: val,
            validation_episodes: 100,
        }
    }

    #[test]
    fn the_summary_reads_each_runs_last_point_and_best_validation() {
        let pts = vec![point("a", 0, 1000, 0.2, 0.5), point("a", 0, 2000, 1.0, 0.1), point("a", 1, 1000, 0.0, 0.3), point("a", 1, 2000, 0.0, 0.4)];
        let md = markdown(&pts, "test");
        assert!(md.contains("| ours | a | TD3 | 2 | 2000 | 0.50 (1.00, 0.00) | 5.00 (10.00, 0.00) |"), "{md}");
        assert!(md.contains("| 0.25 (0.10, 0.40) | 0.45 (0.50, 0.40) |"), "best validation per seed: {md}");
        assert!(md.contains("| ours | a | TD3 | 1000 | 0.10 |"), "{md}");
    }

    #[test]
    fn run_folders_name_algorithm_and_seed() {
        assert_eq!(run_name("td3-s1"), Some(("td3".to_string(), 1)));
        assert_eq!(run_name("td3"), None);
    }
}
