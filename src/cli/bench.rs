use super::print_json;
use crate::config::Config;
use crate::experiments::bench::bench_env;
use anyhow::{Result, bail};

#[derive(clap::Subcommand, Debug)]
pub enum What {
    /// Throws per second of the environment.
    Env {
        #[arg(long, default_value_t = 1)]
        workers: usize,
        #[arg(long, default_value_t = 10.0)]
        seconds: f64,
        #[arg(long)]
        json: bool,
    },
}

pub fn run(cfg: Config, what: What) -> Result<()> {
    match what {
        What::Env { workers, seconds, json } => {
            if workers == 0 || !(seconds > 0.0) {
                bail!("--workers must be at least 1 and --seconds positive");
            }
            let r = bench_env(&cfg, workers, seconds)?;
            if json {
                print_json(&r)
            } else {
                println!(
                    "{} workers: {:.1} throws/s ({:.1} per worker), {:.0} sim steps/s, {:.0} steps per throw at dt {} s",
                    r.workers, r.throws_per_s, r.throws_per_s / r.workers as f64, r.sim_steps_per_s, r.mean_steps_per_throw, r.timestep
                );
                Ok(())
            }
        }
    }
}
