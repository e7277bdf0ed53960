//! The action a ∈ [-1, 1]^4 maps affinely onto (j_i, j_f, t_r, θ) inside a box around the
//! demonstration, so a = 0 reproduces it. The release is mapped as a fraction of θ, so t_r < θ
//! always. The box is checked against the UR5e position and velocity limits when it is built.
use super::kernel::{Kernel, KernelParams};
use crate::config::ActionBoxConfig;
use anyhow::{Result, bail};
use std::f64::consts::PI;

/// UR5e joint speed limit: 180 °/s on every joint.
pub const MAX_JOINT_SPEED: f64 = PI;
/// UR5e position limits: ±2π, except the elbow, which is held to ±π (as ROS does).
pub const JOINT_LIMITS: [f64; 6] = [2.0 * PI, 2.0 * PI, PI, 2.0 * PI, 2.0 * PI, 2.0 * PI];

#[derive(Debug, Clone)]
pub struct ActionBox {
    demo: KernelParams,
    demo_fraction: f64,
    cfg: ActionBoxConfig,
}

impl ActionBox {
    pub fn new(kernel: &Kernel, cfg: &ActionBoxConfig) -> Result<Self> {
        let demo = kernel.demo;
        let demo_fraction = demo.release_time / demo.duration;
        let b = Self { demo, demo_fraction, cfg: cfg.clone() };
        let (f_lo, f_hi) = (demo_fraction - cfg.release_fraction_halfwidth, demo_fraction + cfg.release_fraction_halfwidth);
        if !(f_lo > 0.0 && f_hi < 1.0) {
            bail!("action box: release fraction range [{f_lo:.3}, {f_hi:.3}] must lie inside (0, 1)");
        }
        let theta_min = demo.duration - cfg.duration_halfwidth;
        if theta_min <= 0.05 {
            bail!("action box: shortest duration {theta_min:.3} s is too short");
        }
        // Position limits: the pan spans [j_i, j_f]; the other joints follow the demonstration.
        let ranges = kernel.joint_ranges();
        let demo_sweep = demo.pan_end - demo.pan_start;
        let (pan_lo, pan_hi) = if cfg.pan_end_relative {
            let (s_lo, s_hi) = (demo_sweep - cfg.pan_end_halfwidth, demo_sweep + cfg.pan_end_halfwidth);
            (demo.pan_start - cfg.pan_start_halfwidth + s_lo.min(0.0), demo.pan_start + cfg.pan_start_halfwidth + s_hi.max(0.0))
        } else {
            ((demo.pan_start - cfg.pan_start_halfwidth).min(demo.pan_end - cfg.pan_end_halfwidth), (demo.pan_start + cfg.pan_start_halfwidth).max(demo.pan_end + cfg.pan_end_halfwidth))
        };
        for k in 0..6 {
            let (lo, hi) = if k == 0 { (pan_lo, pan_hi) } else { (ranges[k][0], ranges[k][1]) };
            if lo < -JOINT_LIMITS[k] || hi > JOINT_LIMITS[k] {
                bail!("action box: joint {k} reaches [{lo:.3}, {hi:.3}] rad, beyond its limit ±{:.3}", JOINT_LIMITS[k]);
            }
        }
        // Velocity limit at the box's fastest corner: shortest θ, widest pan sweep.
        let widest_sweep = if cfg.pan_end_relative {
            demo_sweep.abs() + cfg.pan_end_halfwidth
        } else {
            demo_sweep.abs() + cfg.pan_start_halfwidth + cfg.pan_end_halfwidth
        };
        let widest = KernelParams {
            pan_start: demo.pan_start,
            pan_end: demo.pan_start + widest_sweep * demo_sweep.signum(),
            release_time: demo_fraction * theta_min,
            duration: theta_min,
        };
        let speeds = kernel.max_joint_speed(&widest);
        for (k, v) in speeds.iter().enumerate() {
            if *v > MAX_JOINT_SPEED {
                bail!("action box: joint {k} would move at {v:.3} rad/s, beyond the UR5e limit of π rad/s");
            }
        }
        Ok(b)
    }

    /// The longest motion an action can ask for (s).
    pub fn max_duration(&self) -> f64 {
        self.demo.duration + self.cfg.duration_halfwidth
    }

    /// Maps an action onto kernel parameters; rejects actions outside [-1, 1]^4 or not finite.
    /// The demonstration's release time as a fraction of its duration (a = 0's fraction).
    pub fn demo_fraction(&self) -> f64 {
        self.demo_fraction
    }

    pub fn params(&self, a: &[f64; 4]) -> Result<KernelParams> {
        for (i, &x) in a.iter().enumerate() {
            if !x.is_finite() {
                bail!("action component {} is {x}: actions must be finite numbers in [-1, 1]", i + 1);
            }
            if !(-1.0..=1.0).contains(&x) {
                bail!("action component {} is {x}, outside [-1, 1]", i + 1);
            }
        }
        let c = &self.cfg;
        let duration = self.demo.duration + a[3] * c.duration_halfwidth;
        let fraction = self.demo_fraction + a[2] * c.release_fraction_halfwidth;
        let pan_start = self.demo.pan_start + a[0] * c.pan_start_halfwidth;
        let pan_end = if c.pan_end_relative {
            pan_start + (self.demo.pan_end - self.demo.pan_start) + a[1] * c.pan_end_halfwidth
        } else {
            self.demo.pan_end + a[1] * c.pan_end_halfwidth
        };
        Ok(KernelParams {
            pan_start,
            pan_end,
            release_time: fraction * duration,
            duration,
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::task::demo::SynthSpec;
    use rand::{Rng, SeedableRng};

    fn kernel() -> Kernel {
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(0);
        Kernel::fit(&SynthSpec::shipped().sample(0.0, 0.0, &mut rng)).unwrap()
    }

    #[test]
    fn zero_action_is_the_demonstration() {
        let k = kernel();
        let b = ActionBox::new(&k, &ActionBoxConfig::default()).unwrap();
        let p = b.params(&[0.0; 4]).unwrap();
        // t_r is mapped through the fraction t_r/θ, so it comes back to within rounding.
        for (x, y) in p.as_array().iter().zip(k.demo.as_array()) {
            assert!((x - y).abs() < 1e-12, "{p:?} vs {:?}", k.demo);
        }
    }

    /// The lab-workspace preset's box: a wide pan, its sweep set relative to it.
    fn relative() -> ActionBoxConfig {
        ActionBoxConfig { pan_start_halfwidth: 0.6, pan_end_halfwidth: 0.3, pan_end_relative: true, release_fraction_halfwidth: 0.3, duration_halfwidth: 0.25 }
    }

    #[test]
    fn every_action_respects_the_ur5e_limits() {
        respects_the_limits(&ActionBoxConfig::default());
    }

    #[test]
    fn every_action_of_a_relative_box_respects_the_ur5e_limits() {
        respects_the_limits(&relative());
        // The same half-widths as a rectangle in (j_i, j_f) ask for a sweep the arm cannot make.
        let err = ActionBox::new(&kernel(), &ActionBoxConfig { pan_end_relative: false, ..relative() }).unwrap_err().to_string();
        assert!(err.contains("rad/s"), "{err}");
    }

    #[test]
    fn a_relative_box_sets_the_sweep() {
        let k = kernel();
        let b = ActionBox::new(&k, &relative()).unwrap();
        let sweep = k.demo.pan_end - k.demo.pan_start;
        let p = b.params(&[1.0, 0.0, 0.0, 0.0]).unwrap();
        assert!((p.pan_start - (k.demo.pan_start + 0.6)).abs() < 1e-12 && (p.pan_end - p.pan_start - sweep).abs() < 1e-12, "{p:?}");
        let p = b.params(&[-1.0, -1.0, 0.0, 0.0]).unwrap();
        assert!((p.pan_end - p.pan_start - (sweep - 0.3)).abs() < 1e-12, "{p:?}");
    }

    fn respects_the_limits(cfg: &ActionBoxConfig) {
        let k = kernel();
        let b = ActionBox::new(&k, cfg).unwrap();
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(7);
        for _ in 0..10_000 {
            let a: [f64; 4] = std::array::from_fn(|_| rng.gen_range(-1.0..=1.0));
            let p = b.params(&a).unwrap();
            assert!(p.release_time > 0.0 && p.release_time < p.duration, "{p:?}");
            for (j, v) in k.max_joint_speed(&p).iter().enumerate() {
                assert!(*v <= MAX_JOINT_SPEED, "joint {j} at {v} rad/s for {a:?}");
            }
            // Sampled instants, measured by finite differences of the commanded positions.
            for i in 0..40 {
                let t = p.duration * i as f64 / 40.0;
                let (q0, _) = k.setpoint(&p, t);
                let (q1, _) = k.setpoint(&p, t + 1e-4);
                for j in 0..6 {
                    assert!(q0[j].abs() <= JOINT_LIMITS[j], "joint {j} at {} rad", q0[j]);
                    assert!(((q1[j] - q0[j]) / 1e-4).abs() <= MAX_JOINT_SPEED * 1.001, "joint {j} too fast for {a:?}");
                }
            }
        }
    }

    #[test]
    fn too_wide_a_box_is_refused() {
        let cfg = ActionBoxConfig { pan_start_halfwidth: 1.5, pan_end_halfwidth: 1.5, ..Default::default() };
        let err = ActionBox::new(&kernel(), &cfg).unwrap_err().to_string();
        assert!(err.contains("rad/s"), "{err}");
        let cfg = ActionBoxConfig { pan_end_halfwidth: 1.5, ..relative() };
        let err = ActionBox::new(&kernel(), &cfg).unwrap_err().to_string();
        assert!(err.contains("rad/s"), "{err}");
    }

    #[test]
    fn bad_actions_are_named() {
        let b = ActionBox::new(&kernel(), &ActionBoxConfig::default()).unwrap();
        assert!(b.params(&[0.0, 1.5, 0.0, 0.0]).unwrap_err().to_string().contains("component 2 is 1.5"));
        assert!(b.params(&[f64::NAN, 0.0, 0.0, 0.0]).unwrap_err().to_string().contains("finite"));
    }
}
