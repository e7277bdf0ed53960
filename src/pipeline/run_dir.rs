//! A run folder as `train` and `sweep run` make it: the resolved config (config.json), the logs,
//! the checkpoint and the policy; training a fresh run or continuing one from its checkpoint; and
//! the evaluation grid (objects × obstacle counts) of its policy.
use super::atomic_file::replace_atomically;
use super::best_policy::{BEST_CRITIC, BEST_POLICY, BEST_RECORD, PolicyChoice, chosen_files};
use super::evaluate::{Episode, evaluate_episodes, evaluate_policy_episodes, summarize};
use super::policy_file::{load_critic, load_policy};
use super::run_log::{EVAL, PROGRESS};
use super::settings::{Obstacles, Repr};
use super::learner_task::{Task, ThrowTask, input_spec};
use super::trainer::{CHECKPOINT, CRITIC, POLICY, Trainer};
use crate::config::{Config, PerturbConfig, PfrState};
use crate::learning::net_spec::NetSpec;
use crate::task::objects::ObjectKind;
use anyhow::{Context, Result, bail};
use serde::Serialize;
use std::path::Path;
use std::sync::atomic::AtomicBool;

pub const RUN_CONFIG: &str = "config.json";

pub fn write_run_config(dir: &Path, cfg: &Config) -> Result<()> {
    let text = serde_json::to_string_pretty(cfg)? + "\n";
    replace_atomically(&dir.join(RUN_CONFIG), |tmp| Ok(std::fs::write(tmp, &text)?))
}

/// A run's resolved config. One written before `pfr.state` existed has no such key: that run
/// read the kernel block and object position beside its grid, and is read back that way.
pub fn read_run_config(dir: &Path) -> Result<Config> {
    let path = dir.join(RUN_CONFIG);
    if !path.exists() {
        bail!("{} holds no run ({} is missing)", dir.display(), RUN_CONFIG);
    }
    let text = std::fs::read_to_string(&path).with_context(|| format!("cannot read config {}", path.display()))?;
    let mut cfg = Config::from_text(&text, &path)?;
    let raw: serde_json::Value = crate::config::parse_json(&text, format_args!("{} is not JSON", path.display()))?;
    if raw.get("pfr").and_then(|p| p.get("state")).is_none() {
        // Nor had it a pre-tanh penalty (a key of the same change).
        cfg.pfr.state = PfrState::KernelObject;
        cfg.learner.actor_preact_penalty.get_or_insert(0.0);
    }
    Ok(cfg)
}

/// A new run's folder: created if absent; one holding another run is refused unless `force`.
pub fn prepare_out(out: &Path, force: bool) -> Result<()> {
    let files = [RUN_CONFIG, PROGRESS, EVAL, CHECKPOINT, CRITIC, POLICY, BEST_POLICY, BEST_CRITIC, BEST_RECORD];
    let taken = files.iter().any(|f| out.join(f).exists());
    if taken && !force {
        bail!("{} already holds a run: pass --resume {} to continue it or --force to replace it", out.display(), out.display());
    }
    std::fs::create_dir_all(out).with_context(|| format!("cannot create {}", out.display()))?;
    if taken {
        for f in files {
            let p = out.join(f);
            if p.exists() {
                std::fs::remove_file(&p).with_context(|| format!("cannot remove {}", p.display()))?;
            }
        }
        let tb = out.join("tb");
        if tb.exists() {
            std::fs::remove_dir_all(&tb).with_context(|| format!("cannot remove {}", tb.display()))?;
        }
    }
    Ok(())
}

/// Trains the run in `dir` to `cfg.train.steps`: a fresh one (its resolved config written first)
/// or, with `resume`, the one checkpointed there. Stops early, checkpointed, when `interrupt` is
/// set. The caller sets the learner's thread count (RAYON_NUM_THREADS) before any thread exists.
pub fn train_in(cfg: &Config, dir: &Path, resume: bool, interrupt: &AtomicBool) -> Result<Trainer> {
    cfg.validate()?;
    cfg.train.check_thread_budget()?;
    let tc = cfg.train.clone();
    let input = input_spec(cfg, tc.repr, tc.obstacles)?;
    let mut trainer = if resume {
        let t = Trainer::resume(cfg, input, 4, dir)?;
        if t.env_steps >= tc.steps {
            bail!("the run in {} already has {} steps; pass --steps N with N above that to continue", dir.display(), t.env_steps);
        }
        // The run's config records the new total (and worker count).
        write_run_config(dir, cfg)?;
        t
    } else {
        let mut resolved = cfg.clone();
        resolved.train = cfg.train.with_threads();
        resolved.learner = cfg.learner.resolved(4, tc.repr == Repr::Pfr);
        write_run_config(dir, &resolved)?;
        Trainer::new(&resolved, input, 4, Some(dir))?
    };
    let make = || -> Result<Box<dyn Task + Send>> { Ok(Box::new(ThrowTask::new(cfg, tc.repr, tc.object, tc.obstacles)?)) };
    if tc.sync {
        trainer.run_sync(&make, interrupt)?;
    } else {
        trainer.run_workers(&make, tc.threads().workers, interrupt)?;
    }
    Ok(trainer)
}

#[derive(Debug, Clone, Serialize)]
pub struct GridCell {
    pub object: ObjectKind,
    pub obstacles: usize,
    pub episodes: usize,
    pub success_rate: f64,
    pub ci95: [f64; 2],
    pub collision_rate: f64,
    pub mean_reward: f64,
    /// The share of throws with an action component at the box's edge (|a| ≥ 0.999): a
    /// saturated actor shows here. None in grid CSVs written before the column.
    pub at_edge: Option<f64>,
    /// Failed throws per cause (short, long, hit an obstacle in flight, …).
    pub failures: std::collections::BTreeMap<&'static str, usize>,
    /// Every throw behind the rates (not in the grid CSV; `eval --episodes-csv` writes them).
    #[serde(skip)]
    pub throws: Vec<Episode>,
}

/// Conditions an evaluation imposes on a run instead of its own: the real robot's error sources
/// and another basket width (`eval --perturb FILE`: `{"perturb": {…}}` and/or
/// `{"scene": {"basket_scale": 1.5}}`), and obstacles of another size than the run trained with
/// (`eval --obstacle-scale`, or `scene.obstacle_scale` in the file).
#[derive(Debug, Clone, Default, serde::Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Conditions {
    #[serde(default)]
    pub perturb: Option<PerturbConfig>,
    #[serde(default)]
    pub scene: SceneChanges,
}

#[derive(Debug, Clone, Default, serde::Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SceneChanges {
    pub basket_scale: Option<f64>,
    /// Every obstacle half-size (or random-size bound) times this, height included.
    pub obstacle_scale: Option<f64>,
}

impl Conditions {
    pub fn read(path: &Path) -> Result<Self> {
        let text = std::fs::read_to_string(path).with_context(|| format!("cannot read {}", path.display()))?;
        crate::config::parse_json(&text, path.display())
    }

    pub fn apply(&self, cfg: &mut Config) -> Result<()> {
        if let Some(p) = &self.perturb {
            cfg.perturb = p.clone();
        }
        if let Some(s) = self.scene.basket_scale {
            cfg.scene.basket_scale = s;
        }
        if let Some(k) = self.scene.obstacle_scale {
            if !(OBSTACLE_SCALES.contains(&k)) {
                bail!("obstacle scale must be in [{}, {}], got {k}", OBSTACLE_SCALES.start(), OBSTACLE_SCALES.end());
            }
            cfg.scene.obstacle_half_size = cfg.scene.obstacle_half_size.map(|v| v * k);
            cfg.scene.random_obstacle_sizes = cfg.scene.random_obstacle_sizes.map(|b| b.map(|h| h.map(|v| v * k)));
        }
        cfg.validate()
    }
}

/// Obstacle sizes an evaluation may ask for, relative to the run's.
pub const OBSTACLE_SCALES: std::ops::RangeInclusive<f64> = 0.25..=2.0;

/// The run's policy (or, with `demo`, the demonstration kernel a = 0) on `episodes` scenes from
/// `seed` per (object, obstacle count), the best validated policy or the final one as `choice`
/// says (`best_policy::chosen_files`). An EPR policy reads only the count it was trained on.
/// `conditions` replace the run's own where they say so (`eval --perturb`, `--obstacle-scale`); with
/// `with_critic` each throw carries the run's critic's value of the chosen action.
#[allow(clippy::too_many_arguments)]
pub fn evaluate_grid(
    dir: &Path,
    cells: &[(ObjectKind, usize)],
    episodes: usize,
    seed: u64,
    workers: usize,
    demo: bool,
    conditions: &Conditions,
    with_critic: bool,
    choice: PolicyChoice,
) -> Result<Vec<GridCell>> {
    let (policy_file, critic_file, _) = chosen_files(dir, choice);
    let mut cfg = read_run_config(dir)?;
    conditions.apply(&mut cfg)?;
    let tc = &cfg.train;
    let mut out = Vec::new();
    for &(object, k) in cells {
        if let (Repr::Epr, Obstacles::Fixed(trained)) = (tc.repr, tc.obstacles)
            && trained != k
        {
            bail!("this EPR policy was trained with {trained} obstacles and reads only that many; evaluate it with --obstacles {trained} (PFR policies read any count)");
        }
        let expected = NetSpec::new(&cfg.learner, input_spec(&cfg, tc.repr, Obstacles::Fixed(k))?, 4);
        let make = || -> Result<Box<dyn Task + Send>> { Ok(Box::new(ThrowTask::new(&cfg, tc.repr, object, Obstacles::Fixed(k))?)) };
        let throws = if demo {
            evaluate_episodes(&|_: &[f32]| Ok(vec![0.0f32; 4]), make, episodes, seed, workers)?
        } else {
            // Only the final critic may come from the checkpoint: the best one is its own file.
            let checkpoint = if critic_file == dir.join(CRITIC) { dir.join(CHECKPOINT) } else { critic_file.clone() };
            let critic = with_critic.then(|| load_critic(&critic_file, &checkpoint, &expected)).transpose()?;
            evaluate_policy_episodes(&load_policy(&policy_file, &expected)?, critic.as_ref(), make, episodes, seed, workers)?
        };
        let e = summarize(&throws);
        out.push(GridCell {
            object,
            obstacles: k,
            episodes: e.episodes,
            success_rate: e.success_rate,
            ci95: e.ci95,
            collision_rate: e.collision_rate,
            mean_reward: e.mean_reward,
            at_edge: Some(e.at_edge),
            failures: e.failures,
            throws,
        });
    }
    Ok(out)
}

/// A row of the grid CSV as `write_grid_csv` lays it out.
#[derive(serde::Deserialize)]
struct GridCsvRow {
    object: String,
    obstacles: usize,
    episodes: usize,
    success_rate: f64,
    ci95_lo: f64,
    ci95_hi: f64,
    collision_rate: f64,
    mean_reward: f64,
    #[serde(default)]
    at_edge: Option<f64>,
}

/// Reads a grid CSV written by `write_grid_csv`, its failure counts included (files from before
/// those columns read as none); a malformed file is an error naming it.
pub fn read_grid_csv(path: &Path) -> Result<Vec<GridCell>> {
    let mut r = csv::Reader::from_path(path).with_context(|| format!("cannot read {}", path.display()))?;
    let corrupt = |e: &dyn std::fmt::Display| anyhow::anyhow!("{} is corrupt: {e}", path.display());
    let headers = r.headers().map_err(|e| corrupt(&e))?.clone();
    let cause_columns: Vec<(&'static str, usize)> = crate::task::failure::Failure::ALL
        .iter()
        .filter_map(|f| headers.iter().position(|h| h == format!("failed_{}", f.name())).map(|i| (f.name(), i)))
        .collect();
    r.records()
        .map(|record| {
            let record = record.map_err(|e| corrupt(&e))?;
            let g: GridCsvRow = record.deserialize(Some(&headers)).map_err(|e| corrupt(&e))?;
            let mut failures = std::collections::BTreeMap::new();
            for &(cause, i) in &cause_columns {
                let field = record.get(i).unwrap_or("");
                if !field.is_empty() {
                    failures.insert(cause, field.parse::<usize>().map_err(|e| corrupt(&format!("failed_{cause} '{field}': {e}")))?);
                }
            }
            Ok(GridCell {
                object: g.object.parse().with_context(|| format!("{} is corrupt", path.display()))?,
                obstacles: g.obstacles,
                episodes: g.episodes,
                success_rate: g.success_rate,
                ci95: [g.ci95_lo, g.ci95_hi],
                collision_rate: g.collision_rate,
                mean_reward: g.mean_reward,
                at_edge: g.at_edge,
                failures,
                throws: Vec::new(),
            })
        })
        .collect()
}

/// Every throw of an evaluation grid as CSV: the cell, the scene seed, the action chosen there
/// and its outcome (a Python environment reset with that seed sees the same scene).
pub fn write_throws_csv(path: &Path, cells: &[GridCell]) -> Result<()> {
    replace_atomically(path, |tmp| {
        let mut w = csv::Writer::from_path(tmp)?;
        // `value`: the critic's value of the action, when the evaluation asked the critic (else empty).
        w.write_record(["object", "obstacles", "scene_seed", "a0", "a1", "a2", "a3", "reward", "success", "collision", "valid", "value"])?;
        for c in cells {
            for t in &c.throws {
                let mut rec = vec![c.object.name().to_string(), c.obstacles.to_string(), t.scene_seed.to_string()];
                rec.extend(t.action.iter().map(|a| format!("{a:e}")));
                let r = &t.result;
                rec.extend([format!("{:e}", r.reward), r.success.to_string(), r.collision.to_string(), r.valid.to_string(), t.value.map_or(String::new(), |v| format!("{v:e}"))]);
                w.write_record(&rec)?;
            }
        }
        w.flush()?;
        Ok(())
    })
}

/// The grid as CSV, written through a temporary file (a reader never sees half of it).
pub fn write_grid_csv(path: &Path, cells: &[GridCell]) -> Result<()> {
    replace_atomically(path, |tmp| {
        let mut w = csv::Writer::from_path(tmp)?;
        // Then one column per failure cause: how many of the cell's throws failed that way.
        let causes = crate::task::failure::Failure::ALL.map(|f| f.name());
        let mut header: Vec<String> = ["object", "obstacles", "episodes", "success_rate", "ci95_lo", "ci95_hi", "collision_rate", "mean_reward", "at_edge"].map(String::from).to_vec();
        header.extend(causes.iter().map(|c| format!("failed_{c}")));
        w.write_record(&header)?;
        for c in cells {
            let mut rec = vec![
                c.object.name().to_string(),
                c.obstacles.to_string(),
                c.episodes.to_string(),
                format!("{:.4}", c.success_rate),
                format!("{:.4}", c.ci95[0]),
                format!("{:.4}", c.ci95[1]),
                format!("{:.4}", c.collision_rate),
                format!("{:.4}", c.mean_reward),
                c.at_edge.map_or(String::new(), |v| format!("{v:.4}")),
            ];
            rec.extend(causes.iter().map(|k| c.failures.get(k).map_or(String::new(), |n| n.to_string())));
            w.write_record(&rec)?;
        }
        Ok(w.flush()?)
    })
    .with_context(|| format!("cannot write {}", path.display()))
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A run folder from before `pfr.state` read the kernel block and object position beside
    /// its grid, and reads back that way; one that names the key reads what it names.
    #[test]
    fn a_run_config_without_the_pfr_state_is_the_old_layout() {
        let dir = std::env::temp_dir().join(format!("safethrow-run-config-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let mut text: serde_json::Value = serde_json::to_value(Config::default()).unwrap();
        text["pfr"].as_object_mut().unwrap().remove("state");
        std::fs::write(dir.join(RUN_CONFIG), text.to_string()).unwrap();
        assert_eq!(read_run_config(&dir).unwrap().pfr.state, PfrState::KernelObject);
        write_run_config(&dir, &Config::default()).unwrap();
        assert_eq!(read_run_config(&dir).unwrap().pfr.state, PfrState::Paper);
        std::fs::remove_dir_all(&dir).ok();
    }

    fn scaled(k: f64, cfg: &mut Config) -> Result<()> {
        Conditions { perturb: None, scene: SceneChanges { basket_scale: None, obstacle_scale: Some(k) } }.apply(cfg)
    }

    #[test]
    fn obstacle_scale_scales_every_half_size_and_bound() {
        let mut cfg = Config::default();
        cfg.scene.random_obstacle_sizes = Some([[0.1, 0.1, 0.2], [0.2, 0.3, 0.4]]);
        scaled(0.5, &mut cfg).unwrap();
        assert_eq!(cfg.scene.obstacle_half_size, [0.1, 0.1, 0.175]);
        assert_eq!(cfg.scene.random_obstacle_sizes, Some([[0.05, 0.05, 0.1], [0.1, 0.15, 0.2]]));
        assert_eq!(cfg.perturb, Config::default().perturb, "the run's own perturbations stay");
        let err = scaled(3.0, &mut Config::default()).unwrap_err().to_string();
        assert!(err.contains("obstacle scale must be in [0.25, 2]"), "{err}");
    }

    #[test]
    fn a_conditions_file_names_only_known_keys() {
        let c: Conditions = serde_json::from_str(r#"{"scene": {"basket_scale": 1.5, "obstacle_scale": 0.75}}"#).unwrap();
        assert!(c.perturb.is_none() && c.scene.basket_scale == Some(1.5) && c.scene.obstacle_scale == Some(0.75));
        let err = serde_json::from_str::<Conditions>(r#"{"scene": {"obstacle_size": 2}}"#).unwrap_err().to_string();
        assert!(err.contains("unknown field `obstacle_size`"), "{err}");
    }
}
