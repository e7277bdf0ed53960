use super::{print_json, say};
use crate::config::Config;
use crate::experiments::bench::bench_env;
use crate::experiments::fidelity::compare_timesteps;
use anyhow::{Result, bail};

#[derive(clap::Subcommand, Debug)]
pub enum What {
    /// Throws per second of the environment.
    Env {
        #[arg(long, default_value_t = 1)]
        workers: usize,
        #[arg(long, default_value_t = 10.0)]
        seconds: f64,
        #[arg(long, default_value = "milk")]
        object: String,
        #[arg(long, default_value_t = 3)]
        obstacles: usize,
        #[arg(long)]
        json: bool,
    },
    /// Learner updates per second on synthetic batches of the real shapes.
    Learner {
        #[arg(long, value_enum, default_value = "sac")]
        algo: crate::learning::hyper::Algo,
        #[arg(long, value_enum, default_value = "epr")]
        repr: crate::pipeline::settings::Repr,
        #[arg(long, default_value_t = 15)]
        grid: usize,
        /// EPR obstacle count (sets the input width).
        #[arg(long, default_value_t = 3)]
        obstacles: usize,
        /// Threads for the matrix arithmetic (default: all cores).
        #[arg(long)]
        threads: Option<usize>,
        #[arg(long, default_value_t = 10.0)]
        seconds: f64,
        #[arg(long)]
        json: bool,
    },
    /// Physics fidelity of the configured timestep against a finer reference.
    Fidelity {
        /// Timestep to check (s); defaults to the config's.
        #[arg(long)]
        timestep: Option<f64>,
        #[arg(long, default_value_t = 0.001)]
        reference: f64,
        #[arg(long, default_value_t = 200)]
        throws: usize,
        #[arg(long, default_value_t = 500)]
        seed: u64,
        #[arg(long)]
        json: bool,
    },
}

pub fn run(cfg: Config, what: What) -> Result<()> {
    match what {
        What::Env { workers, seconds, object, obstacles, json } => {
            if workers == 0 || !(seconds > 0.0) {
                bail!("--workers must be at least 1 and --seconds positive");
            }
            let r = bench_env(&cfg, workers, seconds, object.parse()?, obstacles)?;
            if json {
                print_json(&r)
            } else {
                say!(
                    "{} workers: {:.1} throws/s ({:.1} per worker), {:.0} sim steps/s, {:.0} steps per throw at dt {} s",
                    r.workers, r.throws_per_s, r.throws_per_s / r.workers as f64, r.sim_steps_per_s, r.mean_steps_per_throw, r.timestep
                )?;
                say!(
                    "{} random throws ({}, {} obstacles): success {:.3}, collision {:.3}, hand contact after release {:.3}, invalid {}",
                    r.throws, r.object, r.obstacles, r.success_rate, r.collision_rate, r.hand_contact_rate, r.invalid
                )?;
                Ok(())
            }
        }
        What::Learner { algo, repr, grid, obstacles, threads, seconds, json } => {
            let mut cfg = cfg;
            cfg.learner.algo = algo;
            cfg.pfr.grid = grid;
            cfg.validate()?;
            if !(seconds > 0.0) {
                bail!("--seconds must be positive");
            }
            let threads = threads.unwrap_or_else(crate::experiments::parallel::default_workers).max(1);
            // SAFETY: set before any other thread of this process exists.
            unsafe { std::env::set_var("RAYON_NUM_THREADS", threads.to_string()) };
            let obstacles = crate::pipeline::settings::Obstacles::Fixed(obstacles);
            let input = crate::pipeline::task::input_spec(&cfg, repr, obstacles)?;
            let r = crate::experiments::bench_learner::bench_learner(&cfg, input, threads, seconds)?;
            if json {
                print_json(&r)
            } else {
                say!(
                    "{} {:?} batch {}: {:.1} updates/s ({:.2} ms/update) on {} threads, {} products; actor {} and critic {} parameters",
                    r.algo, r.input, r.batch_size, r.updates_per_s, r.ms_per_update, r.threads, r.blas, r.parameters_actor, r.parameters_critic
                )
            }
        }
        What::Fidelity { timestep, reference, throws, seed, json } => {
            let mut cfg = cfg;
            if let Some(dt) = timestep {
                cfg.sim.timestep = dt;
            }
            cfg.validate()?;
            if throws == 0 || !(reference > 0.0 && reference <= 0.01) {
                bail!("--throws must be at least 1 and --reference in (0, 0.01] s");
            }
            let r = compare_timesteps(&cfg, reference, throws, seed)?;
            if json {
                print_json(&r)
            } else {
                say!(
                    "timestep {} s vs {} s over {} throws: landed verdict agrees on {:.3}, landing difference median {:.4} m, p90 {:.4} m",
                    r.timestep, r.reference_timestep, r.throws, r.verdict_agreement, r.median_landing_difference, r.p90_landing_difference
                )?;
                Ok(())
            }
        }
    }
}
