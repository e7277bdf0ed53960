//! `safethrow train`: a fresh run into --out, or --resume DIR to continue one.
use super::say;
use crate::config::Config;
use crate::learning::hyperparams::Algo;
use crate::pipeline::run_dir::{prepare_out, read_run_config, train_in};
use crate::pipeline::settings::{Obstacles, Repr};
use crate::pipeline::trainer::{CHECKPOINT, POLICY};
use anyhow::{Context, Result, bail};
use std::path::PathBuf;
use std::sync::atomic::{AtomicBool, Ordering};

/// Set by Ctrl-C: the trainer checkpoints and returns.
static INTERRUPTED: AtomicBool = AtomicBool::new(false);

#[derive(clap::Args, Debug)]
pub struct Args {
    #[arg(long, value_enum)]
    algo: Option<Algo>,
    #[arg(long, value_enum)]
    repr: Option<Repr>,
    /// PFR grid size M.
    #[arg(long)]
    grid: Option<usize>,
    /// 0..=8 obstacles per scene, or `mixed` (0–5 drawn per episode; PFR only).
    #[arg(long)]
    obstacles: Option<Obstacles>,
    #[arg(long)]
    object: Option<crate::task::objects::ObjectKind>,
    /// Total environment steps (with --resume: the new total).
    #[arg(long)]
    steps: Option<u64>,
    /// Simulation workers (default: chosen for the representation on the cores this process may use).
    #[arg(long)]
    workers: Option<usize>,
    /// Learner threads (default: chosen for the representation; PFR takes every core).
    #[arg(long)]
    learner_threads: Option<usize>,
    /// The large products' operands: f32, or bf16 with f32 accumulation (learner.precision).
    #[arg(long, value_enum)]
    precision: Option<crate::learning::precision::Precision>,
    #[arg(long)]
    seed: Option<u64>,
    /// One thread, in order: bit-for-bit reproducible from the seed.
    #[arg(long)]
    sync: bool,
    #[arg(long)]
    eval_every: Option<u64>,
    #[arg(long)]
    eval_episodes: Option<usize>,
    /// Allow a plan given by hand to use more threads than cores.
    #[arg(long)]
    oversubscribe: bool,
    /// Output folder of a new run.
    #[arg(long, conflicts_with = "resume")]
    out: Option<PathBuf>,
    /// Continue the run in this folder.
    #[arg(long)]
    resume: Option<PathBuf>,
    /// Replace the run already in --out.
    #[arg(long)]
    force: bool,
    /// Print the configuration the run would use (file, defaults and these flags) and stop.
    #[arg(long)]
    print_config: bool,
}

impl Args {
    /// CLI overrides on top of the config file (or the defaults).
    fn apply(&self, cfg: &mut Config) {
        let t = &mut cfg.train;
        if let Some(a) = self.algo {
            cfg.learner.algo = a;
        }
        if let Some(p) = self.precision {
            cfg.learner.precision = p;
        }
        if let Some(r) = self.repr {
            t.repr = r;
        }
        if let Some(g) = self.grid {
            cfg.pfr.grid = g;
        }
        if let Some(o) = self.obstacles {
            t.obstacles = o;
        }
        if let Some(o) = self.object {
            t.object = o;
        }
        if let Some(s) = self.steps {
            t.steps = s;
        }
        if let Some(w) = self.workers {
            t.workers = w;
        }
        if let Some(l) = self.learner_threads {
            t.learner_threads = l;
        }
        if let Some(s) = self.seed {
            t.seed = s;
        }
        if let Some(e) = self.eval_every {
            t.eval_every = e;
        }
        if let Some(e) = self.eval_episodes {
            t.eval_episodes = e;
        }
        t.sync |= self.sync;
        t.oversubscribe |= self.oversubscribe;
    }
}

/// The configuration a new run gets from `cfg` (file and defaults) and the flags, checked.
pub fn resolve(mut cfg: Config, args: &Args) -> Result<Config> {
    args.apply(&mut cfg);
    cfg.validate()?;
    Ok(cfg)
}

pub fn run(cfg: Config, args: Args) -> Result<()> {
    if args.print_config {
        let cfg = if let Some(dir) = &args.resume { read_run_config(dir)? } else { resolve(cfg, &args)? };
        return super::print_json(&cfg);
    }
    let (cfg, dir, resuming) = match (&args.resume, &args.out) {
        (Some(dir), _) => {
            let mut cfg = read_run_config(dir)?;
            if let Some(s) = args.steps {
                cfg.train.steps = s;
            }
            if let Some(w) = args.workers {
                cfg.train.workers = w;
            }
            (cfg, dir.clone(), true)
        }
        (None, Some(out)) => {
            let mut cfg = cfg;
            args.apply(&mut cfg);
            prepare_out(out, args.force)?;
            (cfg, out.clone(), false)
        }
        (None, None) => bail!("give --out DIR for a new run or --resume DIR to continue one"),
    };
    let threads = cfg.train.threads();
    cfg.train.check_threads(threads)?;
    let mut cfg = cfg;
    cfg.train = cfg.train.with_threads_of(threads);
    say!("threads: {threads}")?;
    // SAFETY: set before any other thread of this process exists.
    unsafe { crate::learning::blas::set_learner_threads(threads.learner_threads) };
    let tc = cfg.train.clone();
    let _ = ctrlc::set_handler(|| INTERRUPTED.store(true, Ordering::Relaxed));
    let trainer = train_in(&cfg, &dir, resuming, &INTERRUPTED)?;
    if INTERRUPTED.load(Ordering::Relaxed) {
        say!("interrupted at step {}: checkpoint written to {}; continue with `safethrow train --resume {}`", trainer.env_steps, dir.join(CHECKPOINT).display(), dir.display())?;
        return Ok(());
    }
    let e = trainer.last_eval.clone().context("the run ended without an evaluation")?;
    say!(
        "{} {} {} obstacles={}: evaluation success {:.3} [{:.3}, {:.3}], collision {:.3}, reward {:.3} over {} held-out scenes at step {} ({:.0} s); policy in {}",
        cfg.learner.algo.name(),
        match tc.repr { Repr::Epr => tc.repr.to_string(), Repr::Pfr => format!("{}{}", tc.repr, cfg.pfr.grid) },
        tc.object,
        tc.obstacles,
        e.success_rate,
        e.ci95[0],
        e.ci95[1],
        e.collision_rate,
        e.mean_reward,
        e.episodes,
        trainer.env_steps,
        trainer.wall_s(),
        dir.join(POLICY).display()
    )
}
