//! Does the chosen timestep buy speed with wrong physics? Throws the same random actions at the
//! same obstacle-free scenes with the configured timestep and with a reference timestep, and
//! compares the landed verdicts and the landing points.
use crate::config::Config;
use crate::task::env::ThrowEnv;
use crate::task::objects::ObjectKind;
use anyhow::Result;
use rand::{Rng, SeedableRng};
use serde::Serialize;

#[derive(Debug, Clone, Serialize)]
pub struct FidelityReport {
    pub timestep: f64,
    pub reference_timestep: f64,
    pub throws: usize,
    /// Fraction of throws whose `landed` verdict is the same under both timesteps.
    pub verdict_agreement: f64,
    /// Median and 90th percentile horizontal distance between the two landing points (m).
    pub median_landing_difference: f64,
    pub p90_landing_difference: f64,
}

pub fn compare_timesteps(cfg: &Config, reference_timestep: f64, throws: usize, seed: u64) -> Result<FidelityReport> {
    let mut fast = ThrowEnv::new(cfg)?;
    // The reference is the full simulation throughout, however the checked config steps.
    let (mut ref_cfg, _) = super::fast_path_check::fast_against_full(cfg);
    ref_cfg.sim.timestep = reference_timestep;
    let mut reference = ThrowEnv::new(&ref_cfg)?;
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(seed);
    let (mut agree, mut diffs) = (0usize, Vec::with_capacity(throws));
    for i in 0..throws {
        let a: [f64; 4] = std::array::from_fn(|_| rng.gen_range(-1.0..=1.0));
        let scene_seed = seed.wrapping_add(i as u64);
        fast.reset(scene_seed, ObjectKind::Milk, 0)?;
        reference.reset(scene_seed, ObjectKind::Milk, 0)?;
        let (x, y) = (fast.step(&a, false)?, reference.step(&a, false)?);
        agree += (x.landed == y.landed) as usize;
        diffs.push((x.landing[0] - y.landing[0]).hypot(x.landing[1] - y.landing[1]));
    }
    let [median, p90] = crate::pipeline::stats::percentiles(&diffs, [0.5, 0.9]);
    Ok(FidelityReport {
        timestep: cfg.sim.timestep,
        reference_timestep,
        throws,
        verdict_agreement: agree as f64 / throws as f64,
        median_landing_difference: median,
        p90_landing_difference: p90,
    })
}
