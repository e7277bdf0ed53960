//! When a throw may leave the full model (`sim.fast_path`): after the release, the arm's
//! follow-through is known as commanded (the kernel's setpoints through the rate limit), and the
//! servos keep the real arm within a small angle of it. `ArmSweep` poses the commanded arm from
//! the release to θ, as bounding spheres grown by that angle and by the motion between two
//! poses, each times the sphere's lever about each joint; a throw goes on with the object alone
//! only if no grown sphere reaches an obstacle, and only while none reaches the object
//! (`near_object`, checked on every step, sends the throw back to the full model from where it
//! left).
use super::action_box::MAX_JOINT_SPEED;
use super::kernel::{Kernel, KernelParams};
use super::scene::Scene;
use crate::sim::{Obb, Simulator};

/// Bound on each joint's gap between commanded and actual angle after the release (rad, pan
/// first). Measured over random throws of every object with the full model (`safethrow bench
/// tracking`): at most 0.0072, 0.0167, 0.0088, 0.0160, 0.0082 and 0.0001 rad; the bounds are
/// 2.5 times those (the wrist-3 one raised to 1 mrad). Against obstacles they decide a verdict
/// (an arm collision), so they are generous.
pub const TRACKING_BOUND: [f64; 6] = [0.018, 0.042, 0.022, 0.040, 0.021, 0.001];
/// The same, for the guard between the arm and the flying object, 1.5 times the measured
/// maxima: a touch there sends the throw back to the full model (no verdict rests on the guard
/// alone), so it can be tighter.
pub const OBJECT_TRACKING_BOUND: [f64; 6] = [0.011, 0.025, 0.013, 0.024, 0.012, 0.001];
/// Commanded poses are sampled every this many steps.
const SAMPLE_STEPS: usize = 5;
/// Added to every distance test (m).
const SLACK: f64 = 0.005;
/// A throw leaves the full model only with this much more room between the commanded arm and
/// the object than the guard asks for afterwards (m): without it, a hand still closing in on the
/// object trips the guard a few steps later (measured: 0.19 of milk throws at 0 obstacles came
/// back; none with 1 cm).
pub const HANDOFF_CLEARANCE: f64 = 0.01;
/// At least this much finger travel is assumed left (m): a finger that reaches its stop
/// rebounds a little.
pub const FINGER_REBOUND: f64 = 0.003;

/// One arm geom of one sample: its bounding sphere and box, and how far each may grow.
#[derive(Debug, Clone, Copy)]
struct Grown {
    centre: [f64; 3],
    radius: f64,
    obb: Obb,
    /// Growth against obstacles (a finger's travel included), and against the object (without
    /// it: `near_object` adds the travel left then).
    grow_obstacle: f64,
    grow_object: f64,
    finger: bool,
}

/// The sweep of one throw; its buffers are kept from throw to throw, sized once for the longest
/// motion, so a throw allocates nothing.
pub struct ArmSweep {
    t0: f64,
    sample_dt: f64,
    geoms: usize,
    /// Spheres of every sample, `geoms` per sample; the last sample is the end pose, held after
    /// the motion.
    spheres: Vec<Grown>,
    poses: Vec<[f64; 6]>,
    scratch: Vec<crate::sim::Sphere>,
}

impl ArmSweep {
    /// Buffers for motions up to `max_duration` (s) at timestep `dt`, of an arm of `geoms` geoms.
    pub fn new(max_duration: f64, dt: f64, geoms: usize) -> Self {
        let samples = (max_duration / (SAMPLE_STEPS as f64 * dt)).ceil() as usize + 2;
        ArmSweep { t0: 0.0, sample_dt: 0.0, geoms: 0, spheres: Vec::with_capacity(samples * geoms), poses: Vec::with_capacity(samples), scratch: Vec::with_capacity(geoms) }
    }

    /// Poses the commanded arm from `t0` (the current time; `q_cmd` the command then) to the
    /// end of the motion. False if a grown sphere reaches an obstacle: the arm might still hit
    /// one, so the throw stays in the full model.
    pub fn certify(&mut self, sim: &mut Simulator, kernel: &Kernel, p: &KernelParams, (t0, mut q_cmd): (f64, [f64; 6]), scene: &Scene, finger_open: f64) -> bool {
        let dt = sim.timestep();
        let max_step = MAX_JOINT_SPEED * dt;
        // The commanded poses, every SAMPLE_STEPS steps and at the end of the motion.
        let poses = &mut self.poses;
        poses.clear();
        poses.push(q_cmd);
        let mut n = 0usize;
        while t0 + n as f64 * dt < p.duration {
            n += 1;
            let (q, _) = kernel.setpoint(p, t0 + n as f64 * dt);
            for k in 0..6 {
                q_cmd[k] += (q[k] - q_cmd[k]).clamp(-max_step, max_step);
            }
            if n.is_multiple_of(SAMPLE_STEPS) || t0 + n as f64 * dt >= p.duration {
                poses.push(q_cmd);
            }
        }
        // The fingers open after the release: a finger may sit anywhere between where it is now
        // and fully open (posed open, grown by the travel left).
        let finger_travel = (finger_open - sim.finger_opening()).abs();
        (self.t0, self.sample_dt, self.geoms) = (t0, SAMPLE_STEPS as f64 * dt, 0);
        self.spheres.clear();
        let spheres = &mut self.scratch;
        for (i, q) in poses.iter().enumerate() {
            // Between two samples a point moves at most half the way to one of them.
            let motion: [f64; 6] = std::array::from_fn(|k| {
                let before = if i > 0 { (q[k] - poses[i - 1][k]).abs() } else { 0.0 };
                let after = poses.get(i + 1).map_or(0.0, |n| (n[k] - q[k]).abs());
                before.max(after) / 2.0
            });
            sim.arm_spheres(q, finger_open, spheres);
            self.geoms = spheres.len();
            for s in spheres.iter() {
                let grow = |bound: &[f64; 6]| -> f64 { (0..6).map(|k| (bound[k] + motion[k]) * s.levers[k]).sum::<f64>() + SLACK };
                let travel = if s.finger { finger_travel } else { 0.0 };
                let g = Grown { centre: s.centre, radius: s.radius, obb: s.obb, grow_obstacle: grow(&TRACKING_BOUND) + travel, grow_object: grow(&OBJECT_TRACKING_BOUND), finger: s.finger };
                if reaches_obstacle(&g, scene) {
                    return false;
                }
                self.spheres.push(g);
            }
        }
        true
    }

    /// Whether the arm, as commanded at time `t` (within the samples around it), may come within
    /// reach of the object's boxes `object`, which may lag the state by `lag` (m); the fingers
    /// may still be `finger_travel` from fully open (m).
    pub fn near_object(&self, t: f64, finger_travel: f64, lag: f64, object: &[Obb]) -> bool {
        let samples = self.spheres.len() / self.geoms.max(1);
        if samples == 0 {
            return false; // an arm without collision geoms reaches nothing
        }
        let k = (((t - self.t0) / self.sample_dt).floor().max(0.0) as usize).min(samples - 1);
        let next = (k + 1).min(samples - 1);
        [k, next].iter().any(|&i| {
            self.spheres[i * self.geoms..(i + 1) * self.geoms].iter().any(|s| {
                let gap = s.grow_object + lag + if s.finger { finger_travel } else { 0.0 };
                // The sphere first (cheap), then the geom's own box.
                object.iter().any(|o| o.distance(&s.centre) <= s.radius + gap && !s.obb.apart(o, gap))
            })
        })
    }
}

fn reaches_obstacle(s: &Grown, scene: &Scene) -> bool {
    scene.obstacles.iter().any(|o| {
        let d: f64 = (0..3).map(|k| ((s.centre[k] - o.centre[k]).abs() - o.half_size[k]).max(0.0).powi(2)).sum::<f64>().sqrt();
        d <= s.radius + s.grow_obstacle
    })
}
