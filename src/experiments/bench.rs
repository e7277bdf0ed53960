//! `safethrow bench env`: throws per second. Workload: milk, 3 obstacles, a fresh random scene
//! and a uniform random action in the box for every throw. Each worker owns its environment.
use crate::config::Config;
use crate::task::env::ThrowEnv;
use crate::task::objects::ObjectKind;
use anyhow::Result;
use rand::{Rng, SeedableRng};
use serde::Serialize;
use std::time::{Duration, Instant};

#[derive(Debug, Clone, Serialize)]
pub struct EnvBench {
    pub workers: usize,
    pub seconds: f64,
    pub throws: usize,
    pub throws_per_s: f64,
    pub per_worker: Vec<f64>,
    pub sim_steps_per_s: f64,
    pub mean_steps_per_throw: f64,
    pub timestep: f64,
}

pub fn bench_env(cfg: &Config, workers: usize, seconds: f64) -> Result<EnvBench> {
    let workers = workers.max(1);
    let wall = Duration::from_secs_f64(seconds);
    let per: Vec<Result<(usize, usize, f64)>> = std::thread::scope(|s| {
        let handles: Vec<_> = (0..workers)
            .map(|w| {
                s.spawn(move || -> Result<(usize, usize, f64)> {
                    let mut env = ThrowEnv::new(cfg)?;
                    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(1000 + w as u64);
                    // Load the model before the clock starts.
                    env.reset(rng.r#gen(), ObjectKind::Milk, 3)?;
                    let start = Instant::now();
                    let (mut throws, mut steps) = (0usize, 0usize);
                    while start.elapsed() < wall {
                        env.reset(rng.r#gen(), ObjectKind::Milk, 3)?;
                        let a: [f64; 4] = std::array::from_fn(|_| rng.gen_range(-1.0..=1.0));
                        steps += env.step(&a, false)?.steps;
                        throws += 1;
                    }
                    Ok((throws, steps, start.elapsed().as_secs_f64()))
                })
            })
            .collect();
        handles.into_iter().map(|h| h.join().unwrap_or_else(|_| Err(anyhow::anyhow!("a bench worker panicked")))).collect()
    });
    let per = per.into_iter().collect::<Result<Vec<_>>>()?;
    let elapsed = per.iter().map(|p| p.2).fold(0.0, f64::max);
    let throws: usize = per.iter().map(|p| p.0).sum();
    let steps: usize = per.iter().map(|p| p.1).sum();
    Ok(EnvBench {
        workers,
        seconds: elapsed,
        throws,
        throws_per_s: throws as f64 / elapsed,
        per_worker: per.iter().map(|p| p.0 as f64 / p.2).collect(),
        sim_steps_per_s: steps as f64 / elapsed,
        mean_steps_per_throw: steps as f64 / throws.max(1) as f64,
        timestep: cfg.sim.timestep,
    })
}
