//! `safethrow eval`: a trained policy's deterministic success per object × obstacle count, on
//! held-out scenes, from the run folder's config.json and policy.safetensors alone.
use super::{print_json, say};
use super::train::read_run_config;
use crate::config::Config;
use crate::experiments::parallel::default_workers;
use crate::learning::agent::NetSpec;
use crate::pipeline::evaluate::{evaluate, evaluate_actor};
use crate::pipeline::policy_file::load_policy;
use crate::pipeline::settings::{Obstacles, Repr};
use crate::pipeline::task::{Task, ThrowTask, input_spec};
use crate::pipeline::trainer::POLICY;
use crate::task::objects::{ObjectKind, parse_list};
use anyhow::{Context, Result, bail};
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
    /// Throw the demonstration kernel (a = 0) at the same scenes instead of the policy.
    #[arg(long)]
    demo: bool,
    #[arg(long)]
    json: bool,
}

#[derive(Debug, Clone, Serialize)]
pub struct Cell {
    pub object: ObjectKind,
    pub obstacles: usize,
    pub episodes: usize,
    pub success_rate: f64,
    pub ci95: [f64; 2],
    pub collision_rate: f64,
    pub mean_reward: f64,
}

#[derive(Serialize)]
struct Report {
    run: PathBuf,
    seed: u64,
    cells: Vec<Cell>,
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
    let tc = &cfg.train;
    let seed = args.seed.unwrap_or(tc.eval_seed);
    let workers = args.workers.unwrap_or_else(default_workers).max(1);
    let mut cells = Vec::new();
    for &k in &counts {
        if let (Repr::Epr, Obstacles::Fixed(trained)) = (tc.repr, tc.obstacles)
            && trained != k
        {
            bail!("this EPR policy was trained with {trained} obstacles and reads only that many; evaluate it with --obstacles {trained} (PFR policies read any count)");
        }
        let expected = NetSpec {
            algo: cfg.learner.algo,
            input: input_spec(&cfg, tc.repr, Obstacles::Fixed(k))?,
            act_dim: 4,
            hidden: cfg.learner.hidden.clone(),
            n_critics: cfg.learner.n_critics(),
        };
        let policy = load_policy(&args.run.join(POLICY), &expected)?;
        let kernel = |_: &[f32]| Ok(vec![0.0f32; 4]);
        for &object in &objects {
            let make = || -> Result<Box<dyn Task + Send>> { Ok(Box::new(ThrowTask::new(&cfg, tc.repr, object, Obstacles::Fixed(k))?)) };
            let e = if args.demo {
                evaluate_actor(&kernel, make, args.episodes, seed, workers)?
            } else {
                evaluate(&policy, make, args.episodes, seed, workers)?
            };
            cells.push(Cell {
                object,
                obstacles: k,
                episodes: e.episodes,
                success_rate: e.success_rate,
                ci95: e.ci95,
                collision_rate: e.collision_rate,
                mean_reward: e.mean_reward,
            });
        }
    }
    let default_csv = if args.demo { "eval_grid_demo.csv" } else { "eval_grid.csv" };
    let csv_path = args.csv.clone().unwrap_or_else(|| args.run.join(default_csv));
    let mut w = csv::Writer::from_path(&csv_path).with_context(|| format!("cannot write {}", csv_path.display()))?;
    w.write_record(["object", "obstacles", "episodes", "success_rate", "ci95_lo", "ci95_hi", "collision_rate", "mean_reward"])?;
    for c in &cells {
        w.write_record([
            c.object.name().to_string(),
            c.obstacles.to_string(),
            c.episodes.to_string(),
            format!("{:.4}", c.success_rate),
            format!("{:.4}", c.ci95[0]),
            format!("{:.4}", c.ci95[1]),
            format!("{:.4}", c.collision_rate),
            format!("{:.4}", c.mean_reward),
        ])?;
    }
    w.flush()?;
    if args.json {
        return print_json(&Report { run: args.run.clone(), seed, cells });
    }
    let who = if args.demo { "the demonstration kernel (a = 0)".to_string() } else { args.run.display().to_string() };
    say!("{who} on {} held-out scenes per cell from seed {seed}:", args.episodes)?;
    say!("{:<9} {:>4} {:>8} {:>15} {:>9} {:>8}", "object", "obst", "success", "95% CI", "collision", "reward")?;
    for c in &cells {
        say!(
            "{:<9} {:>4} {:>8.3} {:>15} {:>9.3} {:>8.3}",
            c.object.name(),
            c.obstacles,
            c.success_rate,
            format!("[{:.3}, {:.3}]", c.ci95[0], c.ci95[1]),
            c.collision_rate,
            c.mean_reward
        )?;
    }
    say!("written to {}", csv_path.display())
}
