//! Runs jobs on W threads, each with its own environment (its own MjData): the simulator is
//! single-threaded per model, so throws parallelise across environments.
use crate::config::Config;
use crate::task::env::ThrowEnv;
use anyhow::Result;
use std::sync::atomic::{AtomicUsize, Ordering};

/// Runs `worker(w)` for w in 0..workers, each on its own thread, and collects their results in
/// order; the first error (or a panic, reported as an error) wins.
pub fn on_workers<T: Send>(workers: usize, worker: impl Fn(usize) -> Result<T> + Sync) -> Result<Vec<T>> {
    let worker = &worker;
    std::thread::scope(|s| {
        let handles: Vec<_> = (0..workers).map(|w| s.spawn(move || worker(w))).collect();
        handles.into_iter().map(|h| h.join().unwrap_or_else(|_| Err(anyhow::anyhow!("a worker thread panicked")))).collect()
    })
}

/// Calls `job(env, i)` for i in 0..n on `workers` threads; results come back in order of i.
pub fn map_with_envs<T: Send>(
    cfg: &Config,
    workers: usize,
    n: usize,
    job: impl Fn(&mut ThrowEnv, usize) -> Result<T> + Sync,
) -> Result<Vec<T>> {
    map_with_state(workers, n, || ThrowEnv::new(cfg), job)
}

/// Calls `job(state, i)` for i in 0..n on `workers` threads, each with its own state from
/// `make`; results come back in order of i, so they do not depend on the thread count.
pub fn map_with_state<S, T: Send>(
    workers: usize,
    n: usize,
    make: impl Fn() -> Result<S> + Sync,
    job: impl Fn(&mut S, usize) -> Result<T> + Sync,
) -> Result<Vec<T>> {
    let next = AtomicUsize::new(0);
    let per_worker = on_workers(workers.clamp(1, n.max(1)), |_| {
        let mut state = make()?;
        let mut out = Vec::new();
        loop {
            let i = next.fetch_add(1, Ordering::Relaxed);
            if i >= n {
                return Ok(out);
            }
            out.push((i, job(&mut state, i)?));
        }
    })?;
    let mut all: Vec<(usize, T)> = per_worker.into_iter().flatten().collect();
    all.sort_by_key(|(i, _)| *i);
    Ok(all.into_iter().map(|(_, t)| t).collect())
}
