//! The throwing kernel (the paper's Methods): the shoulder pan moves from j_i to j_f over the
//! duration θ along the demonstrated (normalised) pan profile, the other joints follow the
//! demonstrated profile with the demonstrated amplitudes, time-scaled to θ, and the gripper opens
//! at t_r. The profiles are knot tables over the phase s = t/θ ∈ [0, 1], read back with C¹
//! cubic Hermite interpolation whose end tangents are zero (the demonstration starts and ends at rest).
use super::demo::Demo;
use anyhow::{Result, bail};
use serde::{Deserialize, Serialize};

/// Number of phase knots a kernel keeps.
const KNOTS: usize = 101;
/// Half-window of the local line fit that estimates joint speed from noisy samples (s).
const SPEED_WINDOW: f64 = 0.010;
/// Motion is detected where the fitted speed exceeds this (rad/s) or 1 % of the peak speed.
const MOTION_SPEED_FLOOR: f64 = 0.03;
/// Samples in a row above the threshold that mark the start (and, backwards, the end).
const MOTION_RUN: usize = 5;

/// The four kernel parameters the action modulates.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct KernelParams {
    /// j_i: shoulder pan at the start (rad).
    pub pan_start: f64,
    /// j_f: shoulder pan at the end (rad).
    pub pan_end: f64,
    /// t_r: release time after the motion starts (s); always inside (0, θ).
    pub release_time: f64,
    /// θ: duration of the motion (s).
    pub duration: f64,
}

impl KernelParams {
    pub fn as_array(&self) -> [f64; 4] {
        [self.pan_start, self.pan_end, self.release_time, self.duration]
    }
}

#[derive(Debug, Clone, PartialEq)]
pub struct Kernel {
    /// The demonstration's own parameters.
    pub demo: KernelParams,
    /// Per knot: the pan's normalised progress (0 → 1) and the other five joints' positions.
    shape: Vec<[f64; 6]>,
    /// Per joint, the largest |d shape / ds| (pan: of the normalised profile).
    max_shape_rate: [f64; 6],
}

impl Kernel {
    /// Fits a kernel from a recorded demonstration (noise and dropped samples tolerated).
    pub fn fit(demo: &Demo) -> Result<Self> {
        let n = demo.t.len();
        let speed: Vec<f64> = (0..n).map(|i| local_speed(demo, i)).collect();
        let peak = speed.iter().cloned().fold(0.0, f64::max);
        let threshold = MOTION_SPEED_FLOOR.max(0.01 * peak);
        let moving = |i: usize| speed[i] > threshold;
        let Some(first) = (0..n.saturating_sub(MOTION_RUN)).find(|&i| (i..i + MOTION_RUN).all(moving)) else {
            bail!("the demonstration never moves (peak joint speed {peak:.3} rad/s)");
        };
        let last = (MOTION_RUN..n).rev().find(|&i| (i + 1 - MOTION_RUN..=i).all(moving)).unwrap_or(first);
        let (t0, t1) = (demo.t[first], demo.t[last]);
        let duration = t1 - t0;
        if duration < 0.05 {
            bail!("the demonstrated motion lasts only {duration:.3} s");
        }
        if first == 0 || last + 1 == n {
            bail!("the demonstration must start and end at rest (motion found at its very start or end)");
        }
        let mean = |range: std::ops::Range<usize>| -> [f64; 6] {
            let len = range.len() as f64;
            let mut m = [0.0; 6];
            for i in range {
                for k in 0..6 {
                    m[k] += demo.q[i][k] / len;
                }
            }
            m
        };
        let q_start = mean(0..first);
        let q_end = mean(last + 1..n);

        let Some(release_idx) = (first..n).find(|&i| demo.gripper[i] < 0.5) else {
            bail!("the gripper never opens during the demonstrated motion");
        };
        let release_time = demo.t[release_idx] - t0;
        if !(release_time > 0.0 && release_time < duration) {
            bail!("the demonstrated release at {release_time:.3} s is not inside the motion (0, {duration:.3}) s");
        }
        let pan_delta = q_end[0] - q_start[0];
        if pan_delta.abs() < 0.02 {
            bail!("the demonstrated pan moves only {pan_delta:.4} rad; its profile cannot be normalised");
        }

        let mut shape = Vec::with_capacity(KNOTS);
        for i in 0..KNOTS {
            let s = i as f64 / (KNOTS - 1) as f64;
            let q = if i == 0 {
                q_start
            } else if i == KNOTS - 1 {
                q_end
            } else {
                smoothed_sample(demo, t0 + s * duration, t0, t1)
            };
            let mut knot = q;
            knot[0] = (q[0] - q_start[0]) / pan_delta;
            shape.push(knot);
        }
        let demo_params = KernelParams { pan_start: q_start[0], pan_end: q_end[0], release_time, duration };
        Ok(Self::from_shape(demo_params, shape))
    }

    fn from_shape(demo: KernelParams, shape: Vec<[f64; 6]>) -> Self {
        let mut kernel = Self { demo, shape, max_shape_rate: [0.0; 6] };
        let samples = 20 * KNOTS;
        for j in 0..=samples {
            let (_, rate) = kernel.shape_at(j as f64 / samples as f64);
            for k in 0..6 {
                kernel.max_shape_rate[k] = kernel.max_shape_rate[k].max(rate[k].abs());
            }
        }
        kernel
    }

    /// Shape value and d/ds at phase s (clamped to [0, 1]).
    fn shape_at(&self, s: f64) -> ([f64; 6], [f64; 6]) {
        let segments = (KNOTS - 1) as f64;
        let x = s.clamp(0.0, 1.0) * segments;
        let i = (x.floor() as usize).min(KNOTS - 2);
        let u = x - i as f64;
        let tangent = |j: usize, k: usize| {
            if j == 0 || j == KNOTS - 1 { 0.0 } else { 0.5 * (self.shape[j + 1][k] - self.shape[j - 1][k]) }
        };
        let (u2, u3) = (u * u, u * u * u);
        let (h00, h10, h01, h11) = (2.0 * u3 - 3.0 * u2 + 1.0, u3 - 2.0 * u2 + u, -2.0 * u3 + 3.0 * u2, u3 - u2);
        let (d00, d10, d01, d11) = (6.0 * u2 - 6.0 * u, 3.0 * u2 - 4.0 * u + 1.0, -6.0 * u2 + 6.0 * u, 3.0 * u2 - 2.0 * u);
        let mut value = [0.0; 6];
        let mut rate = [0.0; 6];
        for k in 0..6 {
            let (p0, p1, m0, m1) = (self.shape[i][k], self.shape[i + 1][k], tangent(i, k), tangent(i + 1, k));
            value[k] = h00 * p0 + h10 * m0 + h01 * p1 + h11 * m1;
            rate[k] = (d00 * p0 + d10 * m0 + d01 * p1 + d11 * m1) * segments;
        }
        (value, rate)
    }

    /// Commanded joint positions and velocities at time t after the motion starts. Before 0 the
    /// arm holds the start pose, after θ the end pose.
    pub fn setpoint(&self, p: &KernelParams, t: f64) -> ([f64; 6], [f64; 6]) {
        let (value, rate) = self.shape_at(t / p.duration);
        let moving = t > 0.0 && t < p.duration;
        let span = p.pan_end - p.pan_start;
        let mut q = value;
        let mut qd = [0.0; 6];
        q[0] = p.pan_start + span * value[0];
        if moving {
            qd[0] = span * rate[0] / p.duration;
            for k in 1..6 {
                qd[k] = rate[k] / p.duration;
            }
        }
        (q, qd)
    }

    /// The start pose for parameters p.
    /// The knots of the normalised shape (pan as a 0→1 fraction of its sweep, other joints in
    /// rad), evenly spaced over the motion; `setpoint` interpolates them (cubic Hermite,
    /// central-difference tangents, zero at both ends).
    pub fn knots(&self) -> &[[f64; 6]] {
        &self.shape
    }

    pub fn start_pose(&self, p: &KernelParams) -> [f64; 6] {
        self.setpoint(p, 0.0).0
    }

    /// Upper bound on each joint's speed (rad/s) for parameters p.
    pub fn max_joint_speed(&self, p: &KernelParams) -> [f64; 6] {
        let mut v = self.max_shape_rate.map(|r| r / p.duration);
        v[0] *= (p.pan_end - p.pan_start).abs();
        v
    }

    /// Lowest and highest value each non-pan joint takes (the pan's range follows from j_i, j_f).
    pub fn joint_ranges(&self) -> [[f64; 2]; 6] {
        let mut r = [[f64::INFINITY, f64::NEG_INFINITY]; 6];
        for knot in &self.shape {
            for k in 0..6 {
                r[k][0] = r[k][0].min(knot[k]);
                r[k][1] = r[k][1].max(knot[k]);
            }
        }
        r
    }
}

/// Joint speed at sample i: the largest slope of a least-squares line through the samples
/// within ±SPEED_WINDOW (time-aware, so dropped samples do not bias it).
fn local_speed(demo: &Demo, i: usize) -> f64 {
    let t_i = demo.t[i];
    let lo = demo.t.partition_point(|&t| t < t_i - SPEED_WINDOW);
    let hi = demo.t.partition_point(|&t| t <= t_i + SPEED_WINDOW);
    let count = (hi - lo) as f64;
    if count < 3.0 {
        return 0.0;
    }
    let t_mean = demo.t[lo..hi].iter().sum::<f64>() / count;
    let stt: f64 = demo.t[lo..hi].iter().map(|t| (t - t_mean).powi(2)).sum();
    if stt <= 0.0 {
        return 0.0;
    }
    (0..6)
        .map(|k| {
            let q_mean = demo.q[lo..hi].iter().map(|q| q[k]).sum::<f64>() / count;
            let stq: f64 = (lo..hi).map(|j| (demo.t[j] - t_mean) * (demo.q[j][k] - q_mean)).sum();
            (stq / stt).abs()
        })
        .fold(0.0, f64::max)
}

/// Joint positions at time t, linearly interpolated between samples and averaged over a few
/// neighbouring instants (±4 ms) to damp sensor noise; instants are clamped into [lo, hi].
fn smoothed_sample(demo: &Demo, t: f64, lo: f64, hi: f64) -> [f64; 6] {
    const OFFSETS: [f64; 5] = [-0.004, -0.002, 0.0, 0.002, 0.004];
    let mut q = [0.0; 6];
    for dt in OFFSETS {
        let p = interpolate(demo, (t + dt).clamp(lo, hi));
        for k in 0..6 {
            q[k] += p[k] / OFFSETS.len() as f64;
        }
    }
    q
}

fn interpolate(demo: &Demo, t: f64) -> [f64; 6] {
    let j = demo.t.partition_point(|&x| x < t).clamp(1, demo.t.len() - 1);
    let (ta, tb) = (demo.t[j - 1], demo.t[j]);
    let w = ((t - ta) / (tb - ta)).clamp(0.0, 1.0);
    std::array::from_fn(|k| demo.q[j - 1][k] * (1.0 - w) + demo.q[j][k] * w)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::task::demo::SynthSpec;
    use rand::SeedableRng;

    fn fit(noise: f64, drop: f64, seed: u64) -> Kernel {
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(seed);
        Kernel::fit(&SynthSpec::shipped().sample(noise, drop, &mut rng)).unwrap()
    }

    #[test]
    fn clean_fit_recovers_the_made_parameters() {
        let spec = SynthSpec::shipped();
        let k = fit(0.0, 0.0, 0);
        assert!((k.demo.pan_start - spec.start[0]).abs() < 1e-3, "{:?}", k.demo);
        assert!((k.demo.pan_end - spec.end[0]).abs() < 1e-3, "{:?}", k.demo);
        // Speed thresholds trim the slow minimum-jerk tails a little.
        assert!((k.demo.duration - spec.duration).abs() < 0.06, "{:?}", k.demo);
        let release_in_motion = spec.release - (spec.duration - k.demo.duration) / 2.0;
        assert!((k.demo.release_time - release_in_motion).abs() < 0.01, "{:?}", k.demo);
        // Its commanded trajectory is the demonstrated one, shifted by the trimmed tail.
        let shift = (spec.duration - k.demo.duration) / 2.0;
        for i in 0..=50 {
            let t = i as f64 / 50.0 * k.demo.duration;
            let (q, _) = k.setpoint(&k.demo, t);
            let s = SynthSpec::phase((t + shift) / spec.duration);
            for j in 0..6 {
                let want = spec.start[j] + (spec.end[j] - spec.start[j]) * s;
                assert!((q[j] - want).abs() < 2e-3, "joint {j} at t={t}: {} vs {want}", q[j]);
            }
        }
    }

    #[test]
    fn noisy_rtde_recording_with_drops_fits_close_to_the_clean_kernel() {
        let clean = fit(0.0, 0.0, 0);
        let dir = std::env::temp_dir().join(format!("safethrow-rtde-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        for seed in 1..4 {
            // A 500 Hz RTDE-style file with joint noise and 10 % of the packets lost.
            let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(seed);
            let path = dir.join(format!("recording_{seed}.csv"));
            SynthSpec::shipped().sample(2e-4, 0.1, &mut rng).write(&path, "test recording").unwrap();
            let noisy = Kernel::fit(&Demo::read(&path).unwrap()).unwrap();
            let (a, b) = (clean.demo, noisy.demo);
            assert!((a.pan_start - b.pan_start).abs() < 2e-3 && (a.pan_end - b.pan_end).abs() < 2e-3, "{a:?} {b:?}");
            assert!((a.duration - b.duration).abs() < 0.02 && (a.release_time - b.release_time).abs() < 0.02, "{a:?} {b:?}");
            for i in 0..=100 {
                let t = i as f64 / 100.0 * a.duration;
                let (qa, _) = clean.setpoint(&a, t);
                let (qb, _) = noisy.setpoint(&a, t);
                for j in 0..6 {
                    assert!((qa[j] - qb[j]).abs() < 0.01, "seed {seed} joint {j} t {t}: {} vs {}", qa[j], qb[j]);
                }
            }
        }
    }

    #[test]
    fn setpoint_velocity_is_the_derivative_of_position() {
        let k = fit(0.0, 0.0, 0);
        let p = KernelParams { pan_start: -0.3, pan_end: 0.4, release_time: 0.3, duration: 0.6 };
        let h = 1e-6;
        for i in 1..20 {
            let t = i as f64 * 0.03;
            let (q1, _) = k.setpoint(&p, t - h);
            let (q2, _) = k.setpoint(&p, t + h);
            let (_, qd) = k.setpoint(&p, t);
            for j in 0..6 {
                let fd = (q2[j] - q1[j]) / (2.0 * h);
                assert!((fd - qd[j]).abs() < 1e-3 * (1.0 + fd.abs()), "joint {j} t {t}: {fd} vs {}", qd[j]);
            }
        }
    }

    #[test]
    fn a_still_demo_is_rejected() {
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(0);
        let mut spec = SynthSpec::shipped();
        spec.end = spec.start;
        let err = Kernel::fit(&spec.sample(0.0, 0.0, &mut rng)).unwrap_err();
        assert!(err.to_string().contains("never moves"), "{err}");
    }
}
