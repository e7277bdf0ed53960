//! `safethrow bench env`: throws per second. Workload (by default): milk, 3 obstacles, a fresh
//! random scene and a uniform random action in the box for every throw. Each worker owns its
//! environment. It also reports what those random throws did.
use crate::pipeline::parallel::on_workers;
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
    pub object: ObjectKind,
    pub obstacles: usize,
    pub success_rate: f64,
    pub collision_rate: f64,
    /// Throws whose object touched the gripper again after release.
    pub hand_contact_rate: f64,
    pub invalid: usize,
    /// `sim.fast_path`, and with it: the full dual-arm model's steps per throw, the share of
    /// throws that went on with the object alone, and the share that came back to the full
    /// model (the commanded arm neared the object).
    pub fast_path: bool,
    pub mean_full_steps_per_throw: f64,
    /// Of those, the steps that skipped contact detection (`sim.contact_gate`).
    pub mean_skipped_detections_per_throw: f64,
    pub handoff_rate: f64,
    pub fallback_rate: f64,
}

#[derive(Default, Clone, Copy)]
struct Tally {
    throws: usize,
    steps: usize,
    successes: usize,
    collisions: usize,
    hand_contacts: usize,
    invalid: usize,
    full_steps: usize,
    skipped_detections: usize,
    handoffs: usize,
    fallbacks: usize,
    seconds: f64,
}

/// What the benchmark throws: random scenes and actions for a while, or a given list.
pub enum Workload<'a> {
    Random { seconds: f64 },
    /// (scene seed, action) pairs, shared out to the workers in order (another tool's
    /// benchmark can then time the same throws).
    Fixed(&'a [(u64, [f64; 4])]),
}

/// Reads a workload CSV: a header, then `scene_seed,a0,a1,a2,a3` per throw.
pub fn read_workload(path: &std::path::Path) -> Result<Vec<(u64, [f64; 4])>> {
    let mut r = csv::Reader::from_path(path).map_err(|e| anyhow::anyhow!("cannot read workload {}: {e}", path.display()))?;
    let mut out = Vec::new();
    for (i, rec) in r.records().enumerate() {
        let rec = rec.map_err(|e| anyhow::anyhow!("workload {} line {}: {e}", path.display(), i + 2))?;
        let bad = || anyhow::anyhow!("workload {} line {}: expected scene_seed,a0,a1,a2,a3", path.display(), i + 2);
        if rec.len() != 5 {
            return Err(bad());
        }
        let seed: u64 = rec[0].trim().parse().map_err(|_| bad())?;
        let mut a = [0.0; 4];
        for k in 0..4 {
            a[k] = rec[k + 1].trim().parse().map_err(|_| bad())?;
        }
        out.push((seed, a));
    }
    anyhow::ensure!(!out.is_empty(), "workload {} has no throws", path.display());
    Ok(out)
}

pub fn bench_env(cfg: &Config, workers: usize, workload: Workload<'_>, object: ObjectKind, obstacles: usize) -> Result<EnvBench> {
    let workers = workers.max(1);
    let next = std::sync::atomic::AtomicUsize::new(0);
    let per = on_workers(workers, |w| -> Result<Tally> {
        let mut env = ThrowEnv::new(cfg)?;
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(1000 + w as u64);
        // Load the model before the clock starts.
        env.reset(rng.r#gen(), object, obstacles)?;
        let start = Instant::now();
        let mut t = Tally::default();
        loop {
            let (seed, a) = match &workload {
                Workload::Random { seconds } => {
                    if start.elapsed() >= Duration::from_secs_f64(*seconds) {
                        break;
                    }
                    (rng.r#gen(), std::array::from_fn(|_| rng.gen_range(-1.0..=1.0)))
                }
                Workload::Fixed(list) => match list.get(next.fetch_add(1, std::sync::atomic::Ordering::Relaxed)) {
                    Some(&throw) => throw,
                    None => break,
                },
            };
            env.reset(seed, object, obstacles)?;
            let o = env.step(&a, false)?;
            t.steps += o.steps;
            t.throws += 1;
            t.successes += o.success as usize;
            t.collisions += o.collision as usize;
            t.hand_contacts += (o.arm_contact_after_release > 0.0) as usize;
            t.invalid += !o.valid as usize;
            t.full_steps += o.full_steps;
            t.skipped_detections += o.skipped_detections;
            t.handoffs += o.handoff_t.is_some() as usize;
            t.fallbacks += o.fell_back as usize;
        }
        t.seconds = start.elapsed().as_secs_f64();
        Ok(t)
    })?;
    let elapsed = per.iter().map(|p| p.seconds).fold(0.0, f64::max);
    let sum = |f: fn(&Tally) -> usize| per.iter().map(f).sum::<usize>();
    let throws = sum(|t| t.throws);
    let rate = |n: usize| n as f64 / throws.max(1) as f64;
    Ok(EnvBench {
        workers,
        seconds: elapsed,
        throws,
        throws_per_s: throws as f64 / elapsed,
        per_worker: per.iter().map(|t| t.throws as f64 / t.seconds).collect(),
        sim_steps_per_s: sum(|t| t.steps) as f64 / elapsed,
        mean_steps_per_throw: rate(sum(|t| t.steps)),
        timestep: cfg.sim.timestep,
        object,
        obstacles,
        success_rate: rate(sum(|t| t.successes)),
        collision_rate: rate(sum(|t| t.collisions)),
        hand_contact_rate: rate(sum(|t| t.hand_contacts)),
        invalid: sum(|t| t.invalid),
        fast_path: cfg.sim.fast_path,
        mean_full_steps_per_throw: rate(sum(|t| t.full_steps)),
        mean_skipped_detections_per_throw: rate(sum(|t| t.skipped_detections)),
        handoff_rate: rate(sum(|t| t.handoffs)),
        fallback_rate: rate(sum(|t| t.fallbacks)),
    })
}
