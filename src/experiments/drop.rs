//! `safethrow bench drop`: do the objects meet surfaces as real ones do? On the unchanged
//! `throw_<object>.xml` scenes, each object is dropped and thrown onto the basket floor and onto
//! the floor at the speeds throws reach, in several orientations; and the same statistics are
//! gathered over real random throws (`ThrowEnv::step`). Each impact is checked against targets:
//! peak penetration at most one timestep's travel at that impact's speed, resting penetration
//! at most 2 mm, never through a surface, at rest within 1.5 s of landing in the basket, and a
//! rebound ratio inside the range stated for the object's material (`mjcf/README.md`).
use crate::pipeline::stats::percentiles;
use crate::config::Config;
use crate::sim::Simulator;
use crate::task::env::{ThrowEnv, finger_closed};
use crate::task::impact::{ImpactStats, ImpactTracker};
use crate::task::objects::ObjectKind;
use crate::task::scene::{BASKET_FLOOR_Z, BASKET_OUTER_HALF, Scene};
use anyhow::Result;
use nalgebra::UnitQuaternion;
use rand::{Rng, SeedableRng};
use serde::Serialize;

/// Resting penetration allowed (m).
pub const MAX_REST_PENETRATION: f64 = crate::task::impact::PENETRATION_FLOOR;
/// Landed in the basket, an object must be at rest within this long (s).
pub const MAX_BASKET_SETTLE: f64 = 1.5;
/// Speeds into the surface (m/s) and entry angles below horizontal (90 = straight down; real
/// throws enter the basket 61–81° below horizontal).
pub const SPEEDS: [f64; 4] = [3.0, 4.5, 6.0, 7.0];
pub const ANGLES_DEG: [f64; 2] = [90.0, 70.0];
/// Simulated time allowed after the first touch (s).
const AFTER_TOUCH: f64 = 3.0;
/// Where drops aim (base frame, m): inside the basket's range, clear of the robot.
const TARGET_XY: [f64; 2] = [1.4, 0.3];
/// Height of the centre above the surface a drop starts from (m): above the basket's rim by more
/// than any object's half-length, so no drop starts touching a wall. (The slowest arrival is
/// then about 3 m/s.)
const START_HEIGHT: f64 = 0.45;
const GRAVITY: f64 = 9.81;

#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum Surface {
    BasketFloor,
    Floor,
}

impl Surface {
    pub const ALL: [Surface; 2] = [Surface::BasketFloor, Surface::Floor];

    fn top(self) -> f64 {
        match self {
            Surface::BasketFloor => BASKET_FLOOR_Z,
            Surface::Floor => 0.0,
        }
    }
}

/// Orientations of the object frame (x along the object's length, roll-pitch-yaw in degrees):
/// lying along x, lying along y, standing on an end, and a tilted corner-first impact. The first
/// two are centric impacts (the centre above the contact patch), where the centre's rebound is
/// the material's coefficient of restitution; on an end or a corner part of the energy goes into
/// rotation, so the rebound there is reported but not held to the material's range.
pub const ORIENTATIONS: [(&str, [f64; 3]); 4] =
    [("flat", [0.0, 0.0, 0.0]), ("flat_turned", [0.0, 0.0, 90.0]), ("upright", [0.0, 90.0, 0.0]), ("tilted", [25.0, 35.0, 10.0])];
const CENTRIC_ORIENTATIONS: usize = 2;
/// The rebound is held to the material's range on straight-down centric drops up to this speed
/// (m/s). Angled drops let friction turn the bounce into a slide or a roll, and at 7 m/s one 2 ms
/// step carries the object 14 mm, most of the banana's 17 mm radius, so the contact is resolved
/// in a step or two and loses most of its bounce: both are reported, not held to the range.
pub const REBOUND_CHECK_MAX_SPEED: f64 = 6.0;

/// Per-object rebound ratio range (stated with its sources in mjcf/README.md).
pub fn rebound_range(object: ObjectKind) -> [f64; 2] {
    match object {
        ObjectKind::Milk => [0.0, 0.25],
        ObjectKind::CokeCan => [0.0, 0.3],
        ObjectKind::Banana => [0.2, 0.6],
        ObjectKind::Sneaker => [0.15, 0.5],
    }
}

#[derive(Debug, Clone, Serialize)]
pub struct DropResult {
    pub object: ObjectKind,
    pub surface: Surface,
    pub speed: f64,
    pub angle_deg: f64,
    pub orientation: &'static str,
    /// Lying flat and straight down at most 6 m/s: the rebound is the material's restitution
    /// and is held to its range.
    pub centric: bool,
    pub stats: ImpactStats,
    /// The centre went below the surface's top at some time.
    pub through: bool,
    /// Basket drops: the centre ended inside the basket's inner box.
    pub ended_in_basket: bool,
    pub checks: Checks,
}

/// Each target, met or not, for one impact.
#[derive(Debug, Clone, Copy, Serialize)]
pub struct Checks {
    /// Peak penetration over one timestep's travel at the impact's speed: at most 1.
    pub penetration_ratio: f64,
    pub penetration_ok: bool,
    pub rest_penetration_ok: bool,
    pub not_through: bool,
    /// Basket impacts: at rest within 1.5 s of the first touch.
    pub settles_ok: bool,
    /// A centric first touch on a floor or basket bottom: rebound inside the object's range.
    pub rebound_ok: bool,
}

impl Checks {
    pub fn all(&self) -> bool {
        self.penetration_ok && self.rest_penetration_ok && self.not_through && self.settles_ok && self.rebound_ok
    }
}

fn checks(object: ObjectKind, s: &ImpactStats, centric: bool, in_basket: bool, through: bool) -> Checks {
    let [lo, hi] = rebound_range(object);
    Checks {
        penetration_ratio: s.peak_penetration_ratio,
        penetration_ok: s.peak_penetration_ratio <= 1.0,
        rest_penetration_ok: s.rest_penetration.is_nan() || s.rest_penetration <= MAX_REST_PENETRATION,
        not_through: !through,
        settles_ok: !in_basket || (s.time_to_rest.is_finite() && s.time_to_rest <= MAX_BASKET_SETTLE),
        rebound_ok: !(centric && s.first_touch_horizontal) || (lo..=hi).contains(&s.rebound_ratio),
    }
}

/// One drop of `object` onto `surface`.
/// `arm` is where the arm waits (the demonstration's start pose), far from the drop.
#[allow(clippy::too_many_arguments)]
pub fn drop_once(sim: &mut Simulator, arm: &[f64; 6], object: ObjectKind, surface: Surface, speed: f64, angle_deg: f64, orientation: usize, cfg: &Config) -> DropResult {
    let dt = sim.timestep();
    sim.reset();
    sim.park_all_obstacles();
    let basket = [TARGET_XY[0], TARGET_XY[1], 0.0];
    match surface {
        Surface::BasketFloor => sim.set_basket(basket),
        Surface::Floor => sim.park_basket(),
    }
    sim.set_arm_at_rest(arm, finger_closed(object));
    // Normal and horizontal speed at arrival; start higher with what gravity will add removed.
    let angle = angle_deg.to_radians();
    let (vz, vx) = (speed * angle.sin(), speed * angle.cos());
    let vz0 = (vz * vz - 2.0 * GRAVITY * (START_HEIGHT - 0.08)).max(0.0).sqrt();
    let fall_time = (vz - vz0) / GRAVITY;
    let pos = [TARGET_XY[0] - vx * fall_time, TARGET_XY[1], surface.top() + START_HEIGHT];
    let [r, p, y] = ORIENTATIONS[orientation].1.map(f64::to_radians);
    let q = UnitQuaternion::from_euler_angles(r, p, y);
    sim.set_object_free(pos, [q.w, q.i, q.j, q.k], [vx, 0.0, -vz0]);
    let mut tracker = ImpactTracker::new(cfg.sim.rest_speed, cfg.sim.rest_time, dt);
    let mut through = false;
    loop {
        sim.step();
        let t = sim.time();
        let (p, v) = (sim.object_pos(), sim.object_vel());
        let flags = sim.contact_flags();
        tracker.observe(t, p, v, sim.object_point_speed_bound(), &flags, flags.object_touch);
        if let Some(touched) = tracker.first_touch() {
            // Below the surface's top while over it (a bounce out of the basket onto the floor is
            // no tunnelling).
            let over = surface == Surface::Floor || ((p[0] - basket[0]).abs() < BASKET_OUTER_HALF && (p[1] - basket[1]).abs() < BASKET_OUTER_HALF);
            through |= over && p[2] < surface.top();
            if tracker.at_rest() || t - touched > AFTER_TOUCH || p[2] < -0.5 {
                break;
            }
        } else if t > 2.0 {
            break; // never arrived: reported with NaN statistics
        }
    }
    let final_pos = sim.object_pos();
    let stats = tracker.finish(final_pos);
    let centric = orientation < CENTRIC_ORIENTATIONS && angle_deg == 90.0 && speed <= REBOUND_CHECK_MAX_SPEED;
    let mut scene = Scene::empty();
    scene.basket = basket;
    let ended_in_basket = surface == Surface::BasketFloor && scene.inside_basket(final_pos);
    let in_basket = surface == Surface::BasketFloor;
    DropResult {
        object,
        surface,
        speed,
        angle_deg,
        orientation: ORIENTATIONS[orientation].0,
        centric,
        checks: checks(object, &stats, centric, in_basket && ended_in_basket, through),
        stats,
        through,
        ended_in_basket,
    }
}

/// Every drop of the grid for one object.
pub fn drop_grid(cfg: &Config, object: ObjectKind) -> Result<Vec<DropResult>> {
    let mut env = ThrowEnv::new(cfg)?;
    let arm = env.kernel().start_pose(&env.kernel().demo);
    let sim = env.sim(object)?;
    let mut out = Vec::new();
    for surface in Surface::ALL {
        for speed in SPEEDS {
            for angle in ANGLES_DEG {
                for o in 0..ORIENTATIONS.len() {
                    out.push(drop_once(sim, &arm, object, surface, speed, angle, o, cfg));
                }
            }
        }
    }
    Ok(out)
}

/// What real random throws (0 obstacles, uniform actions in the box) do on arrival.
#[derive(Debug, Clone, Serialize)]
pub struct EpisodeSummary {
    pub object: ObjectKind,
    pub throws: usize,
    pub landed: usize,
    /// Share of throws that ended on the time cap (goal: at most 2 %).
    pub time_cap_share: f64,
    pub max_peak_penetration: f64,
    /// Throws with a contact deeper than one step's travel at its speed, the worst ratio, and
    /// the first few of them (scene seed, action, where it first touched, penetration, speed).
    pub penetration_over_bound: usize,
    pub max_penetration_ratio: f64,
    pub over_bound_examples: Vec<String>,
    pub max_rest_penetration: f64,
    /// Landed throws whose object ended below the basket floor's top (through it).
    pub through_basket_floor: usize,
    /// Landed throws not at rest within 1.5 s of entering the basket, and the first few.
    pub slow_to_settle: usize,
    pub slow_examples: Vec<String>,
    /// Rebound after a first touch on a floor or basket bottom. Real throws arrive tumbling and
    /// at an angle, so most impacts are eccentric and this is no restitution: reported only.
    pub rebound_ratio_p10_p50_p90: [f64; 3],
    pub rebounds_measured: usize,
    /// From entering the basket to rest (s).
    pub time_to_rest_in_basket_p50_p90_max: [f64; 3],
    pub rolled_in_basket_p50_p90_max: [f64; 3],
}

pub fn episode_summary(cfg: &Config, object: ObjectKind, throws: usize, seed: u64) -> Result<EpisodeSummary> {
    let mut env = ThrowEnv::new(cfg)?;
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(seed);
    let mut s = EpisodeSummary {
        object,
        throws,
        landed: 0,
        time_cap_share: 0.0,
        max_peak_penetration: 0.0,
        penetration_over_bound: 0,
        max_penetration_ratio: 0.0,
        over_bound_examples: Vec::new(),
        max_rest_penetration: 0.0,
        through_basket_floor: 0,
        slow_to_settle: 0,
        slow_examples: Vec::new(),
        rebound_ratio_p10_p50_p90: [f64::NAN; 3],
        rebounds_measured: 0,
        time_to_rest_in_basket_p50_p90_max: [f64::NAN; 3],
        rolled_in_basket_p50_p90_max: [f64::NAN; 3],
    };
    let (mut caps, mut rebounds, mut rests, mut rolls) = (0usize, Vec::new(), Vec::new(), Vec::new());
    for i in 0..throws {
        env.reset(seed.wrapping_add(i as u64), object, 0)?;
        let a: [f64; 4] = std::array::from_fn(|_| rng.gen_range(-1.0..=1.0));
        let o = env.step(&a, false)?;
        let m = &o.impact;
        caps += (o.end == "time_cap") as usize;
        s.max_peak_penetration = s.max_peak_penetration.max(m.peak_penetration);
        s.max_penetration_ratio = s.max_penetration_ratio.max(m.peak_penetration_ratio);
        if m.peak_penetration_ratio > 1.0 {
            s.penetration_over_bound += 1;
            note(&mut s.over_bound_examples, || {
                format!(
                    "seed {} action {a:?}: first touch at {:.3?} ({}), {:.1} mm deep, {:.2}× a step's travel, first touch at {:.2} m/s (points ≤ {:.2}), end {}",
                    seed.wrapping_add(i as u64),
                    o.landing,
                    if m.first_touch_horizontal { "horizontal" } else { "wall" },
                    m.peak_penetration * 1e3,
                    m.peak_penetration_ratio,
                    m.impact_speed,
                    m.impact_point_speed,
                    o.end
                )
            });
        }
        if m.rest_penetration.is_finite() {
            s.max_rest_penetration = s.max_rest_penetration.max(m.rest_penetration);
        }
        if m.first_touch_horizontal && m.rebound_ratio.is_finite() {
            rebounds.push(m.rebound_ratio);
        }
        if o.landed {
            s.landed += 1;
            s.through_basket_floor += (o.final_pos[2] < BASKET_FLOOR_Z) as usize;
            // Entering the basket may come after touching a rim or the table: count from there.
            let settle = m.rest_start_t - o.basket_entry_t.unwrap_or(f64::NAN);
            let settled = settle.is_finite() && settle <= MAX_BASKET_SETTLE;
            if !settled {
                s.slow_to_settle += 1;
                note(&mut s.slow_examples, || {
                    format!(
                        "seed {} action {a:?}: first touch at {:.3?}, at rest {:.2} s after entering the basket, end {}",
                        seed.wrapping_add(i as u64),
                        o.landing,
                        settle,
                        o.end
                    )
                });
            }
            rests.push(if settle.is_finite() { settle } else { f64::INFINITY });
            rolls.push(m.rolled);
        }
    }
    s.time_cap_share = caps as f64 / throws.max(1) as f64;
    s.rebounds_measured = rebounds.len();
    s.rebound_ratio_p10_p50_p90 = percentiles(&rebounds, [0.1, 0.5, 0.9]);
    s.time_to_rest_in_basket_p50_p90_max = percentiles(&rests, [0.5, 0.9, 1.0]);
    s.rolled_in_basket_p50_p90_max = percentiles(&rolls, [0.5, 0.9, 1.0]);
    Ok(s)
}

/// Keeps the first few examples of a finding (formatted only when kept).
fn note(examples: &mut Vec<String>, example: impl FnOnce() -> String) {
    if examples.len() < 5 {
        examples.push(example());
    }
}
