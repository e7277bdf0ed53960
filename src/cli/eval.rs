//! `safethrow eval`: a trained policy's deterministic success per object × obstacle count, on
//! held-out scenes, from the run folder's config.json and policy.safetensors alone.
use super::{print_json, say};
use crate::config::Config;
use crate::experiments::handover::{Decision, decide, judged};
use crate::pipeline::settings::default_workers;
use crate::pipeline::best_policy::{BestRecord, PolicyChoice, chosen_files, read_record};
use crate::pipeline::run_dir::{Conditions, GridCell, evaluate_grid, read_run_config, write_grid_csv, write_throws_csv};
use crate::pipeline::settings::Obstacles;
use crate::task::objects::{ObjectKind, parse_list};
use anyhow::{Result, bail};
use serde::Serialize;
use std::path::PathBuf;

#[derive(clap::Args, Debug)]
pub struct Args {
    #[arg(long)]
    run: PathBuf,
    #[arg(long, default_value = "milk,banana,coke_can,sneaker")]
    objects: String,
    /// Obstacle counts, comma-separated (an EPR policy only reads the count it was trained on).
    #[arg(long, default_value = "0,1,3,5")]
    obstacles: String,
    #[arg(long, default_value_t = 500)]
    episodes: usize,
    /// First held-out scene seed (the training config's eval_seed if not given).
    #[arg(long)]
    seed: Option<u64>,
    #[arg(long)]
    workers: Option<usize>,
    /// CSV output (default: RUN/eval_grid.csv).
    #[arg(long)]
    csv: Option<PathBuf>,
    /// Also write every throw (cell, scene seed, the action chosen, outcome) to this CSV.
    #[arg(long)]
    episodes_csv: Option<PathBuf>,
    /// Throw the demonstration kernel (a = 0) at the same scenes instead of the policy.
    #[arg(long)]
    demo: bool,
    /// The real robot's conditions from this file (configs/perturb/*.json: a `perturb` section
    /// and/or `scene.basket_scale`) instead of the run's own.
    #[arg(long)]
    perturb: Option<PathBuf>,
    /// Obstacles this many times the size the run trained with (every half-size, height
    /// included): sizes the policy never saw. PFR reads them; EPR is not told.
    #[arg(long)]
    obstacle_scale: Option<f64>,
    /// Hand the object over instead of throwing when the run's critic values the policy's action
    /// below this (`safethrow handover` picks it on validation scenes).
    #[arg(long)]
    handover_threshold: Option<f32>,
    /// Which policy: the best on the validation scenes during training, or the final one.
    #[arg(long, value_enum, default_value_t = PolicyChoice::Best)]
    policy: PolicyChoice,
    #[arg(long)]
    json: bool,
}

#[derive(Serialize)]
struct Report {
    run: PathBuf,
    seed: u64,
    /// The policy evaluated (best validated, or final) and, for the best, its step.
    policy: PolicyChoice,
    #[serde(skip_serializing_if = "Option::is_none")]
    best: Option<BestRecord>,
    cells: Vec<GridCell>,
    #[serde(skip_serializing_if = "Option::is_none")]
    handover: Option<Vec<Decision>>,
}

pub fn run(_cfg: Config, args: Args) -> Result<()> {
    if args.episodes == 0 {
        bail!("--episodes must be at least 1");
    }
    let cfg = read_run_config(&args.run)?;
    let objects = parse_list(&args.objects)?;
    let counts: Vec<usize> = args
        .obstacles
        .split(',')
        .map(|s| match s.trim().parse::<Obstacles>()? {
            Obstacles::Fixed(k) => Ok(k),
            Obstacles::Mixed => bail!("--obstacles lists counts; 'mixed' is a training distribution"),
        })
        .collect::<Result<_>>()?;
    let seed = args.seed.unwrap_or(cfg.train.eval_seed);
    let workers = args.workers.unwrap_or_else(default_workers).max(1);
    let grid: Vec<(ObjectKind, usize)> = counts.iter().flat_map(|&k| objects.iter().map(move |&o| (o, k))).collect();
    let mut conditions = args.perturb.as_deref().map(Conditions::read).transpose()?.unwrap_or_default();
    if args.obstacle_scale.is_some() {
        conditions.scene.obstacle_scale = args.obstacle_scale;
    }
    if args.demo && args.handover_threshold.is_some() {
        bail!("--handover-threshold judges the policy's actions with its critic; the demonstration kernel has none");
    }
    if args.handover_threshold.is_some_and(|v| !v.is_finite()) {
        bail!("--handover-threshold must be a finite value");
    }
    let (_, _, policy) = chosen_files(&args.run, args.policy);
    let best = if policy == PolicyChoice::Best { read_record(&args.run)? } else { None };
    let cells = evaluate_grid(&args.run, &grid, args.episodes, seed, workers, args.demo, &conditions, args.handover_threshold.is_some(), args.policy)?;
    let handover = args.handover_threshold.map(|v| cells.iter().map(|c| Ok(decide(&judged(&c.throws)?, v))).collect::<Result<Vec<_>>>()).transpose()?;
    let default_csv = if args.demo { "eval_grid_demo.csv" } else { "eval_grid.csv" };
    let csv_path = args.csv.clone().unwrap_or_else(|| args.run.join(default_csv));
    write_grid_csv(&csv_path, &cells)?;
    if let Some(path) = &args.episodes_csv {
        write_throws_csv(path, &cells)?;
    }
    if args.json {
        return print_json(&Report { run: args.run.clone(), seed, policy, best, cells, handover });
    }
    let who = match (args.demo, best) {
        (true, _) => "the demonstration kernel (a = 0)".to_string(),
        (false, Some(b)) => format!("{} (best validated policy: step {}, validation success {:.3})", args.run.display(), b.step, b.success_rate),
        (false, None) if args.policy == PolicyChoice::Best => format!("{} (final policy: the run kept no best one)", args.run.display()),
        (false, None) => format!("{} (final policy)", args.run.display()),
    };
    say!("{who} on {} held-out scenes per cell from seed {seed}:", args.episodes)?;
    say!("{:<9} {:>4} {:>8} {:>15} {:>9} {:>8}", "object", "obst", "success", "95% CI", "collision", "reward")?;
    for (i, c) in cells.iter().enumerate() {
        say!(
            "{:<9} {:>4} {:>8.3} {:>15} {:>9.3} {:>8.3}",
            c.object.name(),
            c.obstacles,
            c.success_rate,
            format!("[{:.3}, {:.3}]", c.ci95[0], c.ci95[1]),
            c.collision_rate,
            c.mean_reward
        )?;
        let causes: Vec<String> = c.failures.iter().filter(|(_, n)| **n > 0).map(|(k, n)| format!("{} {n}", k.replace('_', " "))).collect();
        if !causes.is_empty() {
            say!("    failed: {}", causes.join(", "))?;
        }
        let at_edge = crate::pipeline::evaluate::share_at_edge(&c.throws);
        if at_edge > 0.0 {
            say!("    action at the box edge (some |a| ≥ 0.999) in {at_edge:.3} of throws{}", if at_edge > 0.9 { ": the actor looks saturated" } else { "" })?;
        }
        if let (Some(d), Some(v)) = (handover.as_ref().map(|h| h[i]), args.handover_threshold) {
            say!("    value < {v}: handed over {:.3}, success when thrown {:.3}, success over all scenes {:.3}, failed throws {:.3}", d.handover_rate, d.success_when_thrown, d.success_overall, d.failed_throws)?;
        }
    }
    say!("written to {}", csv_path.display())
}
