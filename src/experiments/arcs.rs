//! `safethrow bench arcs`: do obstacles cut the arcs in flight, or only where the basket is?
//! Random actions in the box are thrown at random scenes of the training distribution; for every
//! throw whose object touches an obstacle after its release, the same action is thrown again at
//! the same scene without obstacles, and the contact is located as a fraction of that
//! obstacle-free arc's horizontal length (release → first touch). The paper's first failure mode,
//! "shallow parabolic arcs" clipping obstacles on the way, shows as contacts early in the arc.
use crate::pipeline::parallel::map_with_envs;
use crate::pipeline::stats::percentiles;
use crate::config::Config;
use crate::task::env::ThrowEnv;
use crate::task::objects::ObjectKind;
use crate::task::scene::Scene;
use anyhow::Result;
use rand::{Rng, SeedableRng};
use serde::Serialize;

/// The share of first obstacle contacts before this fraction of the arc is what the task-fidelity
/// issue targets (≥ 50 %).
pub const EARLY: f64 = 0.7;
/// An actuator force this close to its limit counts as saturated (MuJoCo clamps at the limit).
const SATURATED: f64 = 0.999;

#[derive(Debug, Clone, Serialize)]
pub struct ArcStudy {
    pub object: ObjectKind,
    pub obstacles: usize,
    pub scenes: usize,
    pub seed: u64,
    /// Throws whose object touched an obstacle after release, and those where only the arm did.
    pub object_hits: usize,
    pub arm_only_hits: usize,
    /// Where along the obstacle-free arc the first contact happened (fraction of its horizontal
    /// length): p10, p25, p50, p75, p90.
    pub contact_fraction_p10_p25_p50_p75_p90: [f64; 5],
    /// Share of those contacts before 70 % of the arc.
    pub share_before_early: f64,
    /// Height of the contact point's object centre (m): p10, p50, p90.
    pub contact_height_p10_p50_p90: [f64; 3],
    /// Release height (m) and the arc's descent angle below horizontal at its first touch
    /// (degrees), over every throw: p10, p50, p90.
    pub release_height_p10_p50_p90: [f64; 3],
    pub descent_deg_p10_p50_p90: [f64; 3],
    /// Obstacle-free arcs' horizontal length (m): p10, p50, p90.
    pub arc_length_p10_p50_p90: [f64; 3],
    /// Release speed (m/s) and angle above horizontal (degrees): p10, p50, p90.
    pub release_speed_p10_p50_p90: [f64; 3],
    pub release_angle_deg_p10_p50_p90: [f64; 3],
    /// How close the throws run to the UR5e's limits: the fastest joint (rad/s, limit π) and the
    /// largest actuator force as a fraction of its joint's limit, p50, p99 and max over the
    /// obstacle-free throws, and the share of throws in which a servo saturated.
    pub peak_joint_speed_p50_p99_max: [f64; 3],
    pub peak_torque_fraction_p50_p99_max: [f64; 3],
    pub saturated_share: f64,
}

/// One action thrown at a scene with and without its obstacles.
#[derive(Debug, Clone, Copy)]
pub struct ArcThrow {
    /// The object's first obstacle contact as a fraction of the obstacle-free arc.
    pub fraction: Option<f64>,
    pub contact_height: Option<f64>,
    /// A collision of the arm alone.
    pub arm_only: bool,
    pub release_height: f64,
    pub descent_deg: f64,
    pub arc_length: f64,
    pub release_speed: f64,
    pub release_angle_deg: f64,
    pub peak_joint_speed: f64,
    pub peak_torque_fraction: f64,
}

fn horizontal(a: [f64; 3], b: [f64; 3]) -> f64 {
    (a[0] - b[0]).hypot(a[1] - b[1])
}

pub fn arc_study(cfg: &Config, object: ObjectKind, obstacles: usize, scenes: usize, seed: u64, workers: usize) -> Result<ArcStudy> {
    let throws = map_with_envs(cfg, workers, scenes, |env, i| {
        let scene_seed = seed.wrapping_add(i as u64);
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(scene_seed ^ 0xa5c5);
        let a: [f64; 4] = std::array::from_fn(|_| rng.gen_range(-1.0..=1.0));
        env.reset(scene_seed, object, obstacles)?;
        let scene = env.scene()?.clone();
        throw_with_and_without(env, object, &scene, &a)
    })?;
    let fractions: Vec<f64> = throws.iter().filter_map(|t| t.fraction).collect();
    let heights: Vec<f64> = throws.iter().filter_map(|t| t.contact_height).collect();
    let all = |f: fn(&ArcThrow) -> f64| throws.iter().map(f).collect::<Vec<_>>();
    Ok(ArcStudy {
        object,
        obstacles,
        scenes,
        seed,
        object_hits: fractions.len(),
        arm_only_hits: throws.iter().filter(|t| t.arm_only).count(),
        contact_fraction_p10_p25_p50_p75_p90: percentiles(&fractions, [0.1, 0.25, 0.5, 0.75, 0.9]),
        share_before_early: fractions.iter().filter(|&&f| f < EARLY).count() as f64 / fractions.len().max(1) as f64,
        contact_height_p10_p50_p90: percentiles(&heights, [0.1, 0.5, 0.9]),
        release_height_p10_p50_p90: percentiles(&all(|t| t.release_height), [0.1, 0.5, 0.9]),
        descent_deg_p10_p50_p90: percentiles(&all(|t| t.descent_deg), [0.1, 0.5, 0.9]),
        arc_length_p10_p50_p90: percentiles(&all(|t| t.arc_length), [0.1, 0.5, 0.9]),
        release_speed_p10_p50_p90: percentiles(&all(|t| t.release_speed), [0.1, 0.5, 0.9]),
        release_angle_deg_p10_p50_p90: percentiles(&all(|t| t.release_angle_deg), [0.1, 0.5, 0.9]),
        peak_joint_speed_p50_p99_max: percentiles(&all(|t| t.peak_joint_speed), [0.5, 0.99, 1.0]),
        peak_torque_fraction_p50_p99_max: percentiles(&all(|t| t.peak_torque_fraction), [0.5, 0.99, 1.0]),
        saturated_share: throws.iter().filter(|t| t.peak_torque_fraction >= SATURATED).count() as f64 / throws.len().max(1) as f64,
    })
}

/// Throws `a` at `scene`, then at the same scene without obstacles, and locates the object's
/// first obstacle contact along the obstacle-free arc.
pub fn throw_with_and_without(env: &mut ThrowEnv, object: ObjectKind, scene: &Scene, a: &[f64; 4]) -> Result<ArcThrow> {
    env.reset_to_scene(object, scene.clone())?;
    let cluttered = env.step(a, false)?;
    env.reset_to_scene(object, scene.without_obstacles())?;
    let free = env.step(a, true)?;
    let start = free.release.pos;
    let arc_length = horizontal(start, free.landing);
    // Descent angle from the last two traced points before the first touch.
    let descent_deg = free
        .trace
        .as_ref()
        .and_then(|tr| {
            let before: Vec<_> = tr.iter().filter(|p| p.t <= free.landing_t).collect();
            let (p, q) = (before.get(before.len().checked_sub(2)?)?, before.last()?);
            Some((p.pos[2] - q.pos[2]).atan2(horizontal(p.pos, q.pos)).to_degrees())
        })
        .unwrap_or(f64::NAN);
    let contact = cluttered.first_obstacle_contact;
    Ok(ArcThrow {
        fraction: contact.map(|c| horizontal(start, c.pos) / arc_length.max(1e-9)),
        contact_height: contact.map(|c| c.pos[2]),
        arm_only: cluttered.collision && contact.is_none(),
        release_height: start[2],
        descent_deg,
        arc_length,
        release_speed: free.release.vel.iter().map(|v| v * v).sum::<f64>().sqrt(),
        release_angle_deg: free.release.vel[2].atan2(free.release.vel[0].hypot(free.release.vel[1])).to_degrees(),
        peak_joint_speed: free.peak_joint_speed,
        peak_torque_fraction: free.peak_torque_fraction,
    })
}
