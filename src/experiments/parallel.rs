//! Runs jobs on W threads, each with its own environment (its own MjData): the simulator is
//! single-threaded per model, so throws parallelise across environments.
use crate::config::Config;
use crate::task::env::ThrowEnv;
use anyhow::Result;
use std::sync::atomic::{AtomicUsize, Ordering};

/// Calls `job(env, i)` for i in 0..n on `workers` threads; results come back in order of i.
pub fn map_with_envs<T: Send>(
    cfg: &Config,
    workers: usize,
    n: usize,
    job: impl Fn(&mut ThrowEnv, usize) -> Result<T> + Sync,
) -> Result<Vec<T>> {
    let workers = workers.clamp(1, n.max(1));
    let next = AtomicUsize::new(0);
    let results: Vec<Result<Vec<(usize, T)>>> = std::thread::scope(|s| {
        let handles: Vec<_> = (0..workers)
            .map(|_| {
                s.spawn(|| -> Result<Vec<(usize, T)>> {
                    let mut env = ThrowEnv::new(cfg)?;
                    let mut out = Vec::new();
                    loop {
                        let i = next.fetch_add(1, Ordering::Relaxed);
                        if i >= n {
                            return Ok(out);
                        }
                        out.push((i, job(&mut env, i)?));
                    }
                })
            })
            .collect();
        handles.into_iter().map(|h| h.join().unwrap_or_else(|_| Err(anyhow::anyhow!("a worker thread panicked")))).collect()
    });
    let mut all = Vec::with_capacity(n);
    for r in results {
        all.extend(r?);
    }
    all.sort_by_key(|(i, _)| *i);
    Ok(all.into_iter().map(|(_, t)| t).collect())
}

/// Threads to use when the user did not say: the machine's cores.
pub fn default_workers() -> usize {
    std::thread::available_parallelism().map(|n| n.get()).unwrap_or(1)
}
