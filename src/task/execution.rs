//! Execution as a ROS/Gazebo robot runs a throw: per-episode, zero-mean errors of the throw
//! itself, in training and in evaluation alike (the `execution` section; the levels and their
//! sources are in `configs/lab_workspace.md`). The release fires off its command, the object
//! sits in the gripper where the pick-up left it, and the object's mass and friction are those of
//! one instance of it. The policy is told none of this. Unlike `perturb` (the real robot's
//! errors, for evaluations of Table II) these are part of the task the policy is trained on.
//!
//! Everything is drawn from the scene's seed, so a noisy evaluation repeats exactly; the oracle's
//! noise ceiling re-throws one scene under draws from other seeds.
use crate::learning::noise::standard_normal;
use crate::sim::GraspOffset;
use anyhow::{Result, bail};
use rand::SeedableRng;
use serde::{Deserialize, Serialize};

/// Keeps this stream apart from the scene's, the perturbation's and the object randomization's.
const SALT: u64 = 0x0065_7865_6375_7465;
/// Every draw is a normal cut at this many standard deviations, so no level can produce a
/// negative mass or a release outside the motion however far its tail reaches.
const CUT: f64 = 3.0;

#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct ExecutionConfig {
    /// The release fires this far (s, standard deviation) before or after its command.
    pub release_jitter_sd: f64,
    /// The object sits off the modelled grasp by this (m, standard deviation) along each of the
    /// two axes the parallel fingers do not centre (approach and pad width) ...
    pub grasp_shift_sd: f64,
    /// ... and tilted about the closing axis by this (degrees, standard deviation).
    pub grasp_tilt_sd_deg: f64,
    /// The object's mass times 1 + this (relative standard deviation) ...
    pub mass_sd: f64,
    /// ... and the sliding friction of its contacts times 1 + this.
    pub friction_sd: f64,
}

impl ExecutionConfig {
    /// True when every level is zero: the throw is executed exactly as commanded.
    pub fn is_off(&self) -> bool {
        *self == Self::default()
    }

    pub fn validate(&self) -> Result<()> {
        let levels = [
            ("release_jitter_sd", self.release_jitter_sd, 0.05),
            ("grasp_shift_sd", self.grasp_shift_sd, 0.01),
            ("grasp_tilt_sd_deg", self.grasp_tilt_sd_deg, 10.0),
            ("mass_sd", self.mass_sd, 0.3),
            ("friction_sd", self.friction_sd, 0.3),
        ];
        for (name, v, max) in levels {
            if !(v.is_finite() && (0.0..=max).contains(&v)) {
                bail!("execution.{name} must be a number in [0, {max}], got {v}");
            }
        }
        Ok(())
    }
}

/// One episode's execution errors.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Executed {
    /// Added to the commanded release time (s); negative is early.
    pub release_offset: f64,
    pub grasp: GraspOffset,
    pub mass_scale: f64,
    pub friction_scale: f64,
}

impl Executed {
    pub const EXACT: Executed = Executed { release_offset: 0.0, grasp: GraspOffset::NONE, mass_scale: 1.0, friction_scale: 1.0 };
}

fn cut_normal(rng: &mut impl rand::Rng) -> f64 {
    standard_normal(rng).clamp(-CUT, CUT)
}

/// Draws one episode's errors from `seed`. Each source draws after the ones before it, so adding
/// a source leaves the others' draws as they were; with every level zero nothing is drawn.
pub fn draw(cfg: &ExecutionConfig, seed: u64) -> Executed {
    if cfg.is_off() {
        return Executed::EXACT;
    }
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(seed ^ SALT);
    let release_offset = cfg.release_jitter_sd * cut_normal(&mut rng);
    // Gripper frame: y closes the fingers (they centre the object there), z approaches.
    let shift = [cfg.grasp_shift_sd * cut_normal(&mut rng), 0.0, cfg.grasp_shift_sd * cut_normal(&mut rng)];
    let tilt = cfg.grasp_tilt_sd_deg.to_radians() * cut_normal(&mut rng);
    let mass_scale = 1.0 + cfg.mass_sd * cut_normal(&mut rng);
    let friction_scale = 1.0 + cfg.friction_sd * cut_normal(&mut rng);
    Executed { release_offset, grasp: GraspOffset { shift, tilt }, mass_scale, friction_scale }
}

/// The grasp a pick-up left, on top of the one the real robot's `perturb` section moved.
pub fn combine_grasp(a: GraspOffset, b: GraspOffset) -> GraspOffset {
    GraspOffset { shift: std::array::from_fn(|i| a.shift[i] + b.shift[i]), tilt: a.tilt + b.tilt }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn levels() -> ExecutionConfig {
        ExecutionConfig { release_jitter_sd: 0.005, grasp_shift_sd: 0.003, grasp_tilt_sd_deg: 2.0, mass_sd: 0.02, friction_sd: 0.1 }
    }

    #[test]
    fn off_draws_nothing() {
        assert_eq!(draw(&ExecutionConfig::default(), 3), Executed::EXACT);
    }

    #[test]
    fn draws_are_zero_mean_at_their_levels_and_repeat_per_seed() {
        let cfg = levels();
        let n = 20_000;
        let draws: Vec<Executed> = (0..n).map(|s| draw(&cfg, s)).collect();
        let stats = |f: fn(&Executed) -> f64| {
            let m = draws.iter().map(f).sum::<f64>() / n as f64;
            let sd = (draws.iter().map(|d| (f(d) - m).powi(2)).sum::<f64>() / n as f64).sqrt();
            (m, sd)
        };
        type Component = fn(&Executed) -> f64;
        let checks: [(&str, Component, f64); 5] = [
            ("release", |d| d.release_offset, cfg.release_jitter_sd),
            ("shift x", |d| d.grasp.shift[0], cfg.grasp_shift_sd),
            ("tilt", |d| d.grasp.tilt, cfg.grasp_tilt_sd_deg.to_radians()),
            ("mass", |d| d.mass_scale - 1.0, cfg.mass_sd),
            ("friction", |d| d.friction_scale - 1.0, cfg.friction_sd),
        ];
        for (name, f, sd) in checks {
            let (m, s) = stats(f);
            // Standard error of the mean is sd/√n ≈ 0.007 sd; the cut at 3σ lowers sd by 1.5 %.
            assert!(m.abs() < 0.03 * sd, "{name}: mean {m} for sd {sd}");
            assert!((s / sd - 0.985).abs() < 0.03, "{name}: sd {s} for {sd}");
        }
        assert!(draws.iter().all(|d| d.grasp.shift[1] == 0.0), "the fingers centre the object");
        assert!(draws.iter().all(|d| d.release_offset.abs() <= CUT * cfg.release_jitter_sd + 1e-15));
        assert_eq!(draw(&cfg, 17), draws[17]);
    }

    #[test]
    fn levels_beyond_reason_are_named() {
        let cfg = ExecutionConfig { mass_sd: 0.5, ..levels() };
        assert!(cfg.validate().unwrap_err().to_string().contains("execution.mass_sd"));
        let cfg = ExecutionConfig { release_jitter_sd: f64::NAN, ..levels() };
        assert!(cfg.validate().unwrap_err().to_string().contains("execution.release_jitter_sd"));
        assert!(levels().validate().is_ok());
    }
}
