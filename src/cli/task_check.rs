//! `safethrow task-check`: how hard a task preset is before any training (random action, kernel,
//! oracle, noise ceiling per obstacle count), written as JSON and a markdown table.
use super::say;
use crate::config::Config;
use crate::experiments::oracle::OracleSettings;
use crate::experiments::robust_throw::RobustSettings;
use crate::experiments::task_check::{CountCheck, TaskCheckSettings, check};
use crate::pipeline::atomic_file::replace_atomically;
use crate::pipeline::settings::default_workers;
use crate::task::objects::ObjectKind;
use anyhow::{Context, Result, bail};
use std::fmt::Write as _;
use std::path::PathBuf;

#[derive(clap::Args, Debug)]
pub struct Args {
    /// Scenes per obstacle count.
    #[arg(long, default_value_t = 200)]
    scenes: usize,
    #[arg(long, default_value = "0,1,3,5")]
    obstacles: String,
    /// First scene seed: pilot scenes, apart from the validation (900,000,000) and test
    /// (700,000,000) ranges.
    #[arg(long, default_value_t = 10_000)]
    seed: u64,
    /// The oracle's throws per scene.
    #[arg(long, default_value_t = 1000)]
    budget: usize,
    /// Re-throws of the oracle's action per solved scene under the execution errors.
    #[arg(long, default_value_t = 20)]
    repeats: usize,
    /// Also search each solved scene for the throw with margin (the most successes under the
    /// errors, `experiments::robust_throw`) and re-throw it on the noise ceiling's draws.
    #[arg(long)]
    robust: bool,
    #[arg(long, default_value = "milk")]
    object: String,
    #[arg(long)]
    workers: Option<usize>,
    /// Folder for task_check.json, task_check.md and config.json.
    #[arg(long)]
    out: PathBuf,
}

pub fn run(cfg: Config, args: Args) -> Result<()> {
    if args.scenes == 0 || args.budget == 0 {
        bail!("--scenes and --budget must be at least 1");
    }
    if args.robust && args.repeats == 0 {
        bail!("--robust re-throws the throw it finds --repeats times: give --repeats 1 or more");
    }
    let object: ObjectKind = args.object.parse()?;
    let counts = super::parse_counts(&args.obstacles)?;
    let settings = TaskCheckSettings { scenes: args.scenes, seed: args.seed, oracle: OracleSettings { budget: args.budget, ..OracleSettings::default() }, repeats: args.repeats, robust: args.robust.then(RobustSettings::default) };
    let workers = args.workers.unwrap_or_else(default_workers);
    std::fs::create_dir_all(&args.out).with_context(|| format!("cannot create {}", args.out.display()))?;
    let start = std::time::Instant::now();
    let rows = check(&cfg, object, &counts, settings, workers)?;
    let secs = start.elapsed().as_secs_f64();
    let table = markdown(&rows, &args, secs);
    let mut json = serde_json::json!({ "object": object, "scenes": args.scenes, "seed": args.seed, "budget": args.budget, "repeats": args.repeats, "seconds": secs, "counts": rows });
    if let Some(r) = settings.robust {
        json["robust_search"] = serde_json::json!({ "population": r.population, "generations": r.generations, "rethrows": r.rethrows, "elites": r.elites, "initial_std": r.initial_std });
    }
    let write = |name: &str, text: String| replace_atomically(&args.out.join(name), |p| Ok(std::fs::write(p, text)?));
    write("task_check.json", serde_json::to_string_pretty(&json)?)?;
    write("task_check.md", table.clone())?;
    write("config.json", serde_json::to_string_pretty(&cfg)?)?;
    say!("{}", table.trim_end())?;
    Ok(())
}

fn markdown(rows: &[CountCheck], args: &Args, secs: f64) -> String {
    let mut s = String::new();
    let robust = rows.iter().any(|r| r.robust_ceiling.is_some());
    let _ = writeln!(s, "{} scenes per count from seed {}, {}; oracle budget {}, noise ceiling from {} re-throws per solved scene ({secs:.0} s)\n", args.scenes, args.seed, args.object, args.budget, args.repeats);
    let (extra, extra_rule) = if robust { (" noise ceiling, throw with margin |", " --- |") } else { ("", "") };
    let _ = writeln!(s, "| obstacles | random action | kernel (a = 0) | oracle solvable | noise ceiling |{extra} solved scenes that fail under noise | oracle throws (mean) | invalid throws |");
    let _ = writeln!(s, "| --- | --- | --- | --- | --- |{extra_rule} --- | --- | --- |");
    let ci = |x: f64, c: [f64; 2]| format!("{x:.3} [{:.3}, {:.3}]", c[0], c[1]);
    for r in rows {
        let margin = r.robust_ceiling.map(|v| format!(" {v:.3} |")).unwrap_or_default();
        let _ = writeln!(
            s,
            "| {} | {} | {} | {} | {:.3} |{margin} {:.3} | {:.0} | {} |",
            r.obstacles,
            ci(r.random_success, r.random_ci95),
            ci(r.kernel_success, r.kernel_ci95),
            ci(r.solvable, r.solvable_ci95),
            r.noise_ceiling,
            r.fragile,
            r.mean_oracle_throws,
            r.invalid_throws
        );
    }
    s
}
