//! The one-step throwing environment: `reset` draws a scene (the arm at the demonstration's start
//! pose with the object grasped), `step` runs one throw and scores it.
use super::action_box::{ActionBox, MAX_JOINT_SPEED};
use super::demo::Demo;
use super::kernel::{Kernel, KernelParams};
use super::objects::ObjectKind;
use super::observation;
use super::impact::ImpactTracker;
use super::outcome::{Release, ThrowOutcome, TracePoint};
use super::perturb;
use super::reward;
use super::scene::{self, Scene};
use crate::config::{Config, ObjectRandomization};
use crate::sim::{GraspOffset, OBSTACLE_SLOTS, ObjectVariant, Simulator};
use anyhow::{Context, Result};
use rand::{Rng, SeedableRng};

/// Finger opening when released (m): the gripper's full stroke.
pub const FINGER_OPEN: f64 = 0.07;
/// Finger clearance to the object while holding (m): the weld holds, the fingers only frame it.
const FINGER_CLEARANCE: f64 = 0.003;
/// Inner face of a finger at zero opening (mjcf/dual_ur5e.xml).
const FINGER_FACE_AT_ZERO: f64 = 0.01;
/// Trace sampling interval (s).
const TRACE_DT: f64 = 0.01;

pub fn finger_closed(object: ObjectKind) -> f64 {
    finger_closed_on(object, 1.0)
}

/// The same for the object scaled by `size_scale` (a randomized training object).
fn finger_closed_on(object: ObjectKind, size_scale: f64) -> f64 {
    object.grip_half_width() * size_scale - FINGER_FACE_AT_ZERO + FINGER_CLEARANCE
}

/// Keeps the object randomization's stream apart from the scene's and the perturbation's.
const OBJECT_SALT: u64 = 0x6f62_6a65_6374;

/// One draw of the training object from the configured ranges.
fn draw_object(r: &ObjectRandomization, seed: u64) -> ObjectVariant {
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(seed ^ OBJECT_SALT);
    let mut within = |[lo, hi]: [f64; 2]| if lo < hi { rng.gen_range(lo..=hi) } else { lo };
    let (mass_scale, size_scale, friction_scale) = (within(r.mass), within(r.size), within(r.friction));
    let com_shift = std::array::from_fn(|_| within([-r.com_shift, r.com_shift]));
    ObjectVariant { mass_scale, size_scale, com_shift, friction_scale }
}

#[derive(Debug, Clone)]
struct Episode {
    object: ObjectKind,
    scene: Scene,
    /// The scene as the policy observes it: the true one unless `perturb` adds camera noise.
    observed: Scene,
    /// Gripper latency added to this episode's release (s) and the object's offset from the
    /// modelled grasp (`perturb`).
    release_delay: f64,
    grasp: GraspOffset,
    /// The object as thrown: as modelled unless training randomizes it.
    variant: ObjectVariant,
    object_start: [f64; 3],
}

pub struct ThrowEnv {
    cfg: Config,
    mjcf_dir: std::path::PathBuf,
    kernel: Kernel,
    action_box: ActionBox,
    sims: Vec<Option<Simulator>>,
    /// Per object: where it waits in the gripper at the demonstration's start pose.
    held_positions: Vec<Option<[f64; 3]>>,
    episode: Option<Episode>,
    /// Draw the object anew each reset (`randomize_object`; training tasks only).
    randomize_object: bool,
}

impl ThrowEnv {
    pub fn new(cfg: &Config) -> Result<Self> {
        cfg.validate()?;
        let demo_file = Config::locate(&cfg.demo_file);
        let (demo, _) = Demo::read_with(&demo_file, &cfg.demo)?;
        let kernel = Kernel::fit(&demo).with_context(|| format!("fitting the kernel from {}", demo_file.display()))?;
        let action_box = ActionBox::new(&kernel, &cfg.action_box)?;
        let mjcf_dir = Config::locate(&cfg.mjcf_dir);
        let sims = (0..ObjectKind::ALL.len()).map(|_| None).collect();
        let held_positions = vec![None; ObjectKind::ALL.len()];
        Ok(Self { cfg: cfg.clone(), mjcf_dir, kernel, action_box, sims, held_positions, episode: None, randomize_object: false })
    }

    /// With `on`, every later reset draws the object from the config's `object_randomization`
    /// (nothing changes without one). Training turns it on; evaluations never do.
    pub fn randomize_object(&mut self, on: bool) {
        self.randomize_object = on;
    }

    pub fn config(&self) -> &Config {
        &self.cfg
    }

    pub fn kernel(&self) -> &Kernel {
        &self.kernel
    }

    pub fn action_box(&self) -> &ActionBox {
        &self.action_box
    }

    /// The simulator for an object, loaded on first use (one model + data per object).
    pub fn sim(&mut self, object: ObjectKind) -> Result<&mut Simulator> {
        let slot = &mut self.sims[object.index()];
        if slot.is_none() {
            *slot = Some(Simulator::load(&object.mjcf_file(&self.mjcf_dir), self.cfg.sim.timestep, self.cfg.scene.basket_scale)?);
        }
        Ok(slot.as_mut().expect("loaded above"))
    }

    /// Where the object waits in the gripper at the demonstration's start pose (computed once).
    pub fn held_object_position(&mut self, object: ObjectKind) -> Result<[f64; 3]> {
        if let Some(p) = self.held_positions[object.index()] {
            return Ok(p);
        }
        let start = self.kernel.start_pose(&self.kernel.demo);
        let sim = self.sim(object)?;
        sim.reset();
        sim.set_arm_at_rest(&start, finger_closed(object));
        sim.grasp_object();
        let p = sim.object_pos();
        self.held_positions[object.index()] = Some(p);
        Ok(p)
    }

    /// Draws a new scene from `seed` with `n_obstacles` obstacles. Reuses the previous episode's
    /// storage, so a reset allocates nothing after the first.
    pub fn reset(&mut self, seed: u64, object: ObjectKind, n_obstacles: usize) -> Result<()> {
        let held = self.held_object_position(object)?;
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(seed);
        let mut episode =
            self.episode.take().unwrap_or_else(|| Episode { object, scene: Scene::empty(), observed: Scene::empty(), release_delay: 0.0, grasp: GraspOffset::NONE, variant: ObjectVariant::NOMINAL, object_start: held });
        scene::sample_into(&self.cfg.scene, n_obstacles, held, &mut rng, &mut episode.scene)?;
        let drawn = perturb::draw(&self.cfg.perturb, seed, &episode.scene, &mut episode.observed);
        (episode.release_delay, episode.grasp) = (drawn.release_delay, drawn.grasp);
        episode.variant = match (&self.cfg.object_randomization, self.randomize_object) {
            (Some(r), true) => draw_object(r, seed),
            _ => ObjectVariant::NOMINAL,
        };
        episode.object = object;
        episode.object_start = held;
        self.episode = Some(episode);
        Ok(())
    }

    /// Starts an episode on a given scene (the oracle re-throws one scene many times), observed
    /// as it is and released without latency: perturbations apply to the scenes `reset` draws.
    pub fn reset_to_scene(&mut self, object: ObjectKind, scene: Scene) -> Result<()> {
        anyhow::ensure!(scene.obstacles.len() <= OBSTACLE_SLOTS, "{} obstacles but only {OBSTACLE_SLOTS} slots", scene.obstacles.len());
        let held = self.held_object_position(object)?;
        self.episode = Some(Episode { object, observed: scene.clone(), scene, release_delay: 0.0, grasp: GraspOffset::NONE, variant: ObjectVariant::NOMINAL, object_start: held });
        Ok(())
    }

    fn current(&self) -> Result<&Episode> {
        self.episode.as_ref().context("step or observation before reset")
    }

    pub fn scene(&self) -> Result<&Scene> {
        Ok(&self.current()?.scene)
    }

    pub fn epr(&self) -> Result<Vec<f64>> {
        let e = self.current()?;
        Ok(observation::epr(&self.kernel.demo, e.object_start, &e.observed, self.cfg.scene.random_obstacle_sizes.is_some()))
    }

    pub fn pfr(&self) -> Result<Vec<Vec<f64>>> {
        Ok(observation::pfr(&self.cfg.pfr, &self.cfg.scene, &self.current()?.observed))
    }

    /// One throw with action a ∈ [-1, 1]^4. The episode's scene stays, so it can be re-thrown.
    /// Allocates nothing unless a trace is asked for.
    pub fn step(&mut self, action: &[f64; 4], trace: bool) -> Result<ThrowOutcome> {
        let params = self.action_box.params(action)?;
        let Self { cfg, kernel, sims, episode, .. } = self;
        let episode = episode.as_ref().context("step before reset")?;
        // reset() loaded this object's simulator.
        let sim = sims[episode.object.index()].as_mut().context("step before reset")?;
        sim.set_object_variant(&episode.variant).with_context(|| format!("randomizing the {}", episode.object.name()))?;
        Ok(run_throw(sim, kernel, &params, episode, &cfg.sim, trace))
    }
}

/// Poses the scene and runs one throw to its end.
fn run_throw(
    sim: &mut Simulator,
    kernel: &Kernel,
    p: &KernelParams,
    episode: &Episode,
    cfg: &crate::config::SimConfig,
    want_trace: bool,
) -> ThrowOutcome {
    let scene = &episode.scene;
    sim.reset();
    sim.set_basket(scene.basket);
    for slot in 0..OBSTACLE_SLOTS {
        match scene.obstacles.get(slot) {
            Some(o) => sim.set_obstacle(slot, o.centre, o.half_size),
            None => sim.park_obstacle(slot),
        }
    }
    // The repositioning to j_i is not part of the throw: the arm starts at rest there.
    let mut q_cmd = kernel.start_pose(p);
    sim.set_arm_at_rest(&q_cmd, finger_closed_on(episode.object, episode.variant.size_scale));
    sim.grasp_object_offset(&episode.grasp);
    let d_g_start = scene.basket_distance(episode.object_start);

    let dt = sim.timestep();
    let max_step = MAX_JOINT_SPEED * dt;
    let mut release: Option<Release> = None;
    let mut landing: Option<([f64; 3], f64)> = None;
    let mut collision = false;
    let mut arm_contact = 0.0f64;
    let mut tracking = 0.0f64;
    let (mut peak_speed, mut peak_torque) = (0.0f64, 0.0f64);
    let mut impact = ImpactTracker::new(cfg.rest_speed, cfg.rest_time, dt);
    let (mut inside, mut basket_entry_t) = (false, None);
    let mut first_obstacle_contact = None;
    let mut steps = 0usize;
    let mut trace = want_trace.then(Vec::new);
    let mut next_trace = 0.0;
    let end = loop {
        let t = sim.time();
        let (q, qd) = kernel.setpoint(p, t);
        // MuJoCo does not enforce joint speed limits: rate-limit the setpoints.
        for k in 0..6 {
            q_cmd[k] += (q[k] - q_cmd[k]).clamp(-max_step, max_step);
        }
        sim.set_setpoints(&q_cmd, &qd.map(|v| v.clamp(-MAX_JOINT_SPEED, MAX_JOINT_SPEED)));
        if release.is_none() && t >= p.release_time + episode.release_delay - 0.5 * dt {
            release = Some(Release { t, pos: sim.object_pos(), vel: sim.object_vel() });
            sim.release(FINGER_OPEN);
        }
        sim.step();
        steps += 1;
        let t = sim.time();
        if t <= p.duration {
            let q_now = sim.arm_qpos();
            for k in 0..6 {
                tracking = tracking.max((q_now[k] - q_cmd[k]).abs());
            }
            let (speed, torque) = sim.arm_effort();
            peak_speed = peak_speed.max(speed);
            peak_torque = peak_torque.max(torque);
        }
        if sim.warning_count() > 0 {
            break "mujoco_warning"; // MuJoCo may have reset the state: nothing after this is physics
        }
        let flags = sim.contact_flags();
        collision |= flags.obstacle_hit;
        let Some(rel) = &release else { continue };
        let pos = sim.object_pos();
        if flags.object_obstacle && first_obstacle_contact.is_none() {
            first_obstacle_contact = Some(TracePoint { t, pos });
        }
        if flags.object_arm {
            arm_contact = arm_contact.max(t - rel.t);
        }
        if landing.is_none() && flags.object_touch {
            landing = Some((pos, t));
        }
        impact.observe(t, pos, sim.object_vel(), sim.object_point_speed_bound(), &flags, flags.object_touch);
        let now_inside = scene.inside_basket(pos);
        if now_inside && !inside {
            basket_entry_t = Some(t);
        }
        inside = now_inside;
        if let Some(tr) = trace.as_mut()
            && t >= next_trace {
                tr.push(TracePoint { t, pos });
                next_trace = t + TRACE_DT;
            }
        if t < p.duration {
            continue; // the follow-through can still hit an obstacle
        }
        if collision {
            break "collision";
        }
        if impact.at_rest() {
            break "rest";
        }
        if flags.object_on_floor && !scene.over_basket(pos) {
            break "floor"; // it cannot land any more
        }
        if (0..3).any(|i| pos[i] < cfg.workspace_min[i] || pos[i] > cfg.workspace_max[i]) {
            break "left_workspace";
        }
        if t - rel.t >= cfg.post_release_cap {
            break "time_cap";
        }
    };
    let final_pos = sim.object_pos();
    let warnings = sim.warning_count();
    let valid = warnings == 0;
    // Inside the basket's inner box when the episode ends, at rest or rolling at the cap alike.
    let landed = valid && scene.inside_basket(final_pos);
    let d_g = scene.basket_distance(final_pos);
    let reward = reward::reward(collision, landed, d_g, d_g_start);
    ThrowOutcome {
        reward,
        success: landed && !collision,
        collision,
        valid,
        landed,
        d_g,
        d_g_start,
        d_r: reward::d_r(d_g, d_g_start),
        max_tracking_error: tracking,
        arm_contact_after_release: arm_contact,
        peak_joint_speed: peak_speed,
        peak_torque_fraction: peak_torque,
        landing: landing.map_or(final_pos, |l| l.0),
        landing_t: landing.map_or(sim.time(), |l| l.1),
        final_pos,
        release: release.unwrap_or(Release { t: f64::NAN, pos: final_pos, vel: [0.0; 3] }),
        params: *p,
        end,
        sim_time: sim.time(),
        steps,
        warnings,
        impact: impact.finish(final_pos),
        basket_entry_t,
        first_obstacle_contact,
        trace,
    }
}
