//! One throw, step by step, to its verdict. The swing, the release and the first moments after
//! it run in the full dual-arm model. With `sim.fast_path`, once the object is out of the hand's
//! reach and the commanded follow-through provably stays clear of every obstacle
//! (`fast_path::ArmSweep`), the throw goes on in a model of the object and the static scene alone
//! (`sim::ObjectSim`); should the commanded arm come near the flying object after all, the throw
//! goes back to the full model from the state it left, as if it had never left. On the fast path
//! the full model's steps also skip contact detection wherever it provably finds nothing
//! (`sim::ContactGate`, `sim.contact_gate`), which changes no bit.
use super::action_box::MAX_JOINT_SPEED;
use super::fast_path::{ArmSweep, FINGER_REBOUND, HANDOFF_CLEARANCE};
use super::impact::ImpactTracker;
use super::kernel::{Kernel, KernelParams};
use super::outcome::{Release, ThrowOutcome, TracePoint};
use super::reward;
use super::scene::Scene;
use crate::config::SimConfig;
use crate::sim::{ContactFlags, GraspOffset, Obb, ObjectSim, ObjectVariant, Simulator};

/// Trace sampling interval (s).
const TRACE_DT: f64 = 0.01;
/// A follow-through not certified clear of the obstacles is tried again after this many steps.
const RECERTIFY_STEPS: usize = 25;
/// A coarse swing (`sim.swing_timestep_factor`) goes back to the model's timestep this long
/// before the release (s), so the release itself and the servos' last approach to it step as in
/// the full simulation.
const SWING_FINE_LEAD: f64 = 0.02;

/// What a throw is: its scene, where and how the object is held, the object as thrown.
pub struct ThrowSetup<'a> {
    pub scene: &'a Scene,
    pub grasp: &'a GraspOffset,
    pub variant: &'a ObjectVariant,
    /// Finger opening while holding, and when released (m).
    pub finger_closed: f64,
    pub finger_open: f64,
    /// Gripper latency added to the release (s).
    pub release_delay: f64,
    pub object_start: [f64; 3],
}

/// Everything a throw accumulates step by step; cloned at a handoff so that a return to the
/// full model starts from the same record.
#[derive(Clone)]
struct Tally {
    release: Option<Release>,
    landing: Option<([f64; 3], f64)>,
    collision: bool,
    arm_contact: f64,
    tracking: f64,
    peak_speed: f64,
    peak_torque: f64,
    impact: ImpactTracker,
    inside: bool,
    basket_entry_t: Option<f64>,
    first_obstacle_contact: Option<TracePoint>,
    steps: usize,
    trace: Option<Vec<TracePoint>>,
    next_trace: f64,
}

/// The object's state after a step, in whichever model it is.
struct ObjectNow {
    t: f64,
    pos: [f64; 3],
    vel: [f64; 3],
    point_speed: f64,
    flags: ContactFlags,
}

impl Tally {
    /// Records a step after the release and says whether the throw ends here, and why.
    fn observe(&mut self, o: &ObjectNow, scene: &Scene, p: &KernelParams, cfg: &SimConfig) -> Option<&'static str> {
        let (t, pos, flags) = (o.t, o.pos, &o.flags);
        let rel_t = self.release.as_ref().map_or(t, |r| r.t);
        if flags.object_obstacle && self.first_obstacle_contact.is_none() {
            self.first_obstacle_contact = Some(TracePoint { t, pos });
        }
        if flags.object_arm {
            self.arm_contact = self.arm_contact.max(t - rel_t);
        }
        if self.landing.is_none() && flags.object_touch {
            self.landing = Some((pos, t));
        }
        self.impact.observe(t, pos, o.vel, o.point_speed, flags, flags.object_touch);
        let now_inside = scene.inside_basket(pos);
        if now_inside && !self.inside {
            self.basket_entry_t = Some(t);
        }
        self.inside = now_inside;
        if let Some(tr) = self.trace.as_mut()
            && t >= self.next_trace
        {
            tr.push(TracePoint { t, pos });
            self.next_trace = t + TRACE_DT;
        }
        if t < p.duration {
            return None; // the follow-through can still hit an obstacle
        }
        if self.collision {
            return Some("collision");
        }
        if self.impact.at_rest() {
            return Some("rest");
        }
        if flags.object_on_floor && !scene.over_basket(pos) {
            return Some("floor"); // it cannot land any more
        }
        if (0..3).any(|i| pos[i] < cfg.workspace_min[i] || pos[i] > cfg.workspace_max[i]) {
            return Some("left_workspace");
        }
        if t - rel_t >= cfg.post_release_cap {
            return Some("time_cap");
        }
        None
    }
}

/// What the fast path keeps from throw to throw (so a throw allocates nothing once grown): the
/// object alone, the arm's sweep, the full model's state where the throw left it, the object's
/// boxes.
pub struct FastPath {
    pub object_sim: ObjectSim,
    sweep: ArmSweep,
    state: Vec<f64>,
    boxes: Vec<Obb>,
}

impl FastPath {
    /// For throws up to `max_duration` (s) with the arm of `sim`.
    pub fn new(object_sim: ObjectSim, sim: &Simulator, max_duration: f64) -> Self {
        let mut state = Vec::new();
        sim.save_state(&mut state);
        let sweep = ArmSweep::new(max_duration, sim.timestep(), sim.arm_geom_count());
        Self { object_sim, sweep, state, boxes: Vec::with_capacity(8) }
    }
}

/// Where a throw left the full model.
struct Handoff {
    tally: Tally,
    q_cmd: [f64; 6],
    finger_travel: f64,
}

/// Poses the scene and runs one throw to its end, on the fast path if one is given (else the
/// full model throughout).
pub fn run_throw(sim: &mut Simulator, mut fast: Option<&mut FastPath>, kernel: &Kernel, p: &KernelParams, setup: &ThrowSetup<'_>, cfg: &SimConfig, want_trace: bool) -> ThrowOutcome {
    let scene = setup.scene;
    sim.reset();
    sim.set_contact_gate(fast.is_some() && cfg.contact_gate);
    sim.place(scene.basket, scene.obstacles.iter().map(|o| (o.centre, o.half_size)));
    // The repositioning to j_i is not part of the throw: the arm starts at rest there.
    let mut q_cmd = kernel.start_pose(p);
    sim.set_arm_at_rest(&q_cmd, setup.finger_closed);
    sim.grasp_object_offset(setup.grasp);
    let d_g_start = scene.basket_distance(setup.object_start);

    let dt = sim.timestep();
    let coarse_dt = cfg.swing_timestep_factor as f64 * dt;
    let coarse_until = p.release_time + setup.release_delay - SWING_FINE_LEAD;
    let mut tally = Tally {
        release: None,
        landing: None,
        collision: false,
        arm_contact: 0.0,
        tracking: 0.0,
        peak_speed: 0.0,
        peak_torque: 0.0,
        impact: ImpactTracker::new(cfg.rest_speed, cfg.rest_time, dt),
        inside: false,
        basket_entry_t: None,
        first_obstacle_contact: None,
        steps: 0,
        trace: want_trace.then(Vec::new),
        next_trace: 0.0,
    };
    // The fast path: whether the follow-through is certified clear (at the release or a retry),
    // and whether the saved state could not be put back (then the throw is not scored).
    let mut certified = false;
    let mut lost_state = false;
    let mut handoff_t = None;
    let mut fell_back = false;
    let mut full_steps = 0usize;
    let end;
    'full: loop {
        // The full model: the swing, the release, and the follow-through while the arm may
        // still matter.
        loop {
            let t = sim.time();
            // On the fast path the swing may step coarser until shortly before the release.
            let h = if fast.is_some() && tally.release.is_none() && coarse_dt > dt && t + coarse_dt <= coarse_until { coarse_dt } else { dt };
            if h != sim.timestep() {
                sim.set_timestep(h);
            }
            let max_step = MAX_JOINT_SPEED * h;
            let (q, qd) = kernel.setpoint(p, t);
            // MuJoCo does not enforce joint speed limits: rate-limit the setpoints.
            for k in 0..6 {
                q_cmd[k] += (q[k] - q_cmd[k]).clamp(-max_step, max_step);
            }
            sim.set_setpoints(&q_cmd, &qd.map(|v| v.clamp(-MAX_JOINT_SPEED, MAX_JOINT_SPEED)));
            let releasing = tally.release.is_none() && t >= p.release_time + setup.release_delay - 0.5 * dt;
            if releasing {
                tally.release = Some(Release { t, pos: sim.object_pos(), vel: sim.object_vel() });
                sim.release(setup.finger_open);
            }
            sim.step();
            tally.steps += 1;
            full_steps += 1;
            let t = sim.time();
            if t <= p.duration {
                let q_now = sim.arm_qpos();
                for k in 0..6 {
                    tally.tracking = tally.tracking.max((q_now[k] - q_cmd[k]).abs());
                }
                let (speed, torque) = sim.arm_effort();
                tally.peak_speed = tally.peak_speed.max(speed);
                tally.peak_torque = tally.peak_torque.max(torque);
            }
            if sim.warning_count() > 0 {
                end = "mujoco_warning"; // MuJoCo may have reset the state: nothing after this is physics
                break 'full;
            }
            let flags = sim.contact_flags();
            tally.collision |= flags.obstacle_hit;
            if tally.release.is_none() {
                continue;
            }
            // Certify at the release, and while that fails again every RECERTIFY_STEPS steps:
            // the rest of the follow-through is shorter each time.
            let since_release = ((t - tally.release.as_ref().map_or(t, |r| r.t)) / dt).round() as usize;
            if !certified
                && !fell_back
                && since_release.is_multiple_of(RECERTIFY_STEPS)
                && let Some(f) = fast.as_deref_mut()
            {
                certified = f.sweep.certify(sim, kernel, p, (t, q_cmd), scene, setup.finger_open);
            }
            let now = ObjectNow { t, pos: sim.object_pos(), vel: sim.object_vel(), point_speed: sim.object_point_speed_bound(), flags };
            if let Some(e) = tally.observe(&now, scene, p, cfg) {
                end = e;
                break 'full;
            }
            // Leave once the commanded arm is out of the object's reach (whatever else it touches:
            // the object alone has the same contacts).
            let Some(f) = fast.as_deref_mut().filter(|_| certified && !fell_back) else { continue };
            if flags.object_arm {
                continue;
            }
            let travel = (setup.finger_open - sim.finger_opening()).abs().max(FINGER_REBOUND);
            sim.object_boxes(&mut f.boxes);
            if f.sweep.near_object(t, travel, now.point_speed * dt + HANDOFF_CLEARANCE, &f.boxes) {
                continue;
            }
            break;
        }
        let Some(f) = fast.as_deref_mut() else { unreachable!("the full model is left on the fast path only") };
        sim.save_state(&mut f.state);
        // The fingers stay between where they are now and fully open.
        let travel = (setup.finger_open - sim.finger_opening()).abs().max(FINGER_REBOUND);
        let handoff = Handoff { tally: tally.clone(), q_cmd, finger_travel: travel };
        handoff_t = Some(sim.time());
        let osim = &mut f.object_sim;
        // The object alone, from the full model's state.
        osim.reset();
        osim.place(scene.basket, scene.obstacles.iter().map(|o| (o.centre, o.half_size)));
        let (qpos, qvel, warm) = sim.object_state();
        osim.start(&qpos, &qvel, &warm, sim.time());
        loop {
            osim.step();
            tally.steps += 1;
            if osim.warning_count() > 0 {
                end = "mujoco_warning";
                break 'full;
            }
            let flags = osim.contact_flags();
            tally.collision |= flags.obstacle_hit;
            let now = ObjectNow { t: osim.time(), pos: osim.object_pos(), vel: osim.object_vel(), point_speed: osim.object_point_speed_bound(), flags };
            osim.object_boxes(&mut f.boxes);
            if f.sweep.near_object(now.t, handoff.finger_travel, now.point_speed * dt, &f.boxes) {
                // Back to the full model, from where the throw left it.
                if sim.restore_state(&f.state).is_err() {
                    (end, lost_state) = ("lost_state", true);
                    break 'full;
                }
                tally = handoff.tally;
                q_cmd = handoff.q_cmd;
                fell_back = true;
                handoff_t = None;
                continue 'full;
            }
            if let Some(e) = tally.observe(&now, scene, p, cfg) {
                end = e;
                break 'full;
            }
        }
    }
    // A throw that ended during a coarse swing leaves the model's own timestep behind it.
    sim.set_timestep(dt);
    let skipped_detections = sim.skipped_detections();
    sim.set_contact_gate(false);
    let (final_pos, sim_time, warnings) = match (handoff_t, fast.as_deref()) {
        (Some(_), Some(f)) => (f.object_sim.object_pos(), f.object_sim.time(), f.object_sim.warning_count()),
        _ => (sim.object_pos(), sim.time(), sim.warning_count()),
    };
    let valid = warnings == 0 && !lost_state;
    // Inside the basket's inner box when the episode ends, at rest or rolling at the cap alike.
    let landed = valid && scene.inside_basket(final_pos);
    let d_g = scene.basket_distance(final_pos);
    let reward = reward::reward(tally.collision, landed, d_g, d_g_start);
    ThrowOutcome {
        reward,
        success: landed && !tally.collision,
        collision: tally.collision,
        valid,
        landed,
        d_g,
        d_g_start,
        d_r: reward::d_r(d_g, d_g_start),
        max_tracking_error: tally.tracking,
        arm_contact_after_release: tally.arm_contact,
        peak_joint_speed: tally.peak_speed,
        peak_torque_fraction: tally.peak_torque,
        landing: tally.landing.map_or(final_pos, |l| l.0),
        landing_t: tally.landing.map_or(sim_time, |l| l.1),
        final_pos,
        release: tally.release.unwrap_or(Release { t: f64::NAN, pos: final_pos, vel: [0.0; 3] }),
        params: *p,
        end,
        sim_time,
        steps: tally.steps,
        full_steps,
        skipped_detections,
        handoff_t,
        fell_back,
        warnings,
        impact: tally.impact.finish(final_pos),
        basket_entry_t: tally.basket_entry_t,
        first_obstacle_contact: tally.first_obstacle_contact,
        trace: tally.trace,
    }
}
