//! One MuJoCo model + data pair (each worker owns one), with the operations a throw needs.
use super::contact_gate::ContactGate;
use super::geometry::{Obb, Sphere, distance};
use super::ids::{GeomKind, SceneIds};
use super::object_variant::ObjectVariant;
use super::scene_model::{ContactFlags, SceneModel};
use anyhow::{Context, Result, bail};
use mujoco_rs::prelude::*;
use nalgebra::{Quaternion, UnitQuaternion, Vector3};
use std::path::Path;

/// The basket as mjcf/scene.xml models it: 0.45 m wide inside (half-width 0.225 m), 20 mm walls
/// and bottom, 0.25 m high inside.
pub const BASKET_INNER_HALF_WIDTH: f64 = 0.225;
pub const BASKET_WALL: f64 = 0.02;

/// Where the object sits in the gripper relative to the modelled grasp: a shift in the gripper's
/// frame (m; y is the fingers' closing axis, z the approach axis) and a tilt about the closing
/// axis (rad), the one rotation the flat finger pads leave free.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct GraspOffset {
    pub shift: [f64; 3],
    pub tilt: f64,
}

impl GraspOffset {
    pub const NONE: GraspOffset = GraspOffset { shift: [0.0; 3], tilt: 0.0 };
}

pub struct Simulator {
    scene: SceneModel,
    ids: SceneIds,
    /// A second data of the same model for kinematic checks (`arm_spheres`), so they leave the
    /// throw's own state alone.
    kinematic: MjData<Box<MjModel>>,
    grasp_relpos: Vector3<f64>,
    grasp_relquat: UnitQuaternion<f64>,
    /// The weld's relative pose as the model has it (relpos, relquat), restored for an
    /// unperturbed grasp so it is bit-identical to the model's.
    grasp_relpose: [f64; 7],
    /// Contact detection skipped where it provably finds nothing (`set_contact_gate`); whether
    /// the gate has read this scene's fixed geoms (false again after a reset or whenever the
    /// basket or an obstacle moves), and the steps it skipped since `reset`.
    gate: Option<ContactGate>,
    gate_on: bool,
    gate_ready: bool,
    skipped_detections: usize,
}

impl Simulator {
    /// Loads an MJCF file (a `throw_<object>.xml`) and resolves its names; `basket_scale` widens
    /// the basket (1 = as modelled).
    pub fn load(path: &Path, timestep: f64, basket_scale: f64) -> Result<Self> {
        if !path.is_file() {
            bail!("MJCF file {} not found", path.display());
        }
        let cannot = |e: &dyn std::fmt::Display| anyhow::anyhow!("cannot load MJCF {}: {e}", path.display());
        let mut model = if basket_scale == 1.0 {
            MjModel::from_xml(path).map_err(|e| cannot(&e))?
        } else {
            let mut spec = MjSpec::from_xml(path).map_err(|e| cannot(&e))?;
            widen_basket(&mut spec, basket_scale).with_context(|| format!("MJCF {}", path.display()))?;
            spec.compile().map_err(|e| cannot(&e))?
        };
        model.opt_mut().timestep = timestep;
        let ids = SceneIds::resolve(&model).with_context(|| format!("MJCF {}", path.display()))?;
        let eq = &model.eq_data()[ids.grasp_eq];
        // Weld eq_data layout: anchor (3), relpos (3), relquat (4, w first), torquescale.
        let grasp_relpos = Vector3::new(eq[3], eq[4], eq[5]);
        let grasp_relquat = UnitQuaternion::from_quaternion(Quaternion::new(eq[6], eq[7], eq[8], eq[9]));
        let grasp_relpose = std::array::from_fn(|i| eq[3 + i]);
        let kinematic = MjData::new(Box::new(model.clone()));
        // A model whose moving joints the gate cannot pose just detects on every step.
        let gate = ContactGate::new(&model).ok();
        let scene = SceneModel::new(model, ids.world.clone());
        Ok(Self { scene, ids, kinematic, grasp_relpos, grasp_relquat, grasp_relpose, gate, gate_on: false, gate_ready: false, skipped_detections: 0 })
    }

    pub fn timestep(&self) -> f64 {
        self.scene.timestep()
    }

    pub fn time(&self) -> f64 {
        self.scene.time()
    }

    /// Sets the timestep of the steps that follow (s).
    pub fn set_timestep(&mut self, dt: f64) {
        self.scene.set_timestep(dt);
    }

    /// Clears all state (including solver warm starts) so episodes are independent and reproducible.
    pub fn reset(&mut self) {
        self.scene.reset();
        self.gate_ready = false;
        self.skipped_detections = 0;
    }

    /// With the gate on, each step first lets `ContactGate` pose the moving geoms where the step
    /// will find them and skips contact detection if it proves every pair apart: the same
    /// physics, bit for bit, for the cost of its checks. Off (the default), every step detects.
    pub fn set_contact_gate(&mut self, on: bool) {
        self.gate_on = on;
        if !on {
            self.scene.set_contact_detection(true);
        }
    }

    /// Steps since `reset` on which the gate skipped contact detection.
    pub fn skipped_detections(&self) -> usize {
        self.skipped_detections
    }

    /// Puts the arm at rest at `q` with the fingers at `finger` (m) and the setpoints holding there.
    pub fn set_arm_at_rest(&mut self, q: &[f64; 6], finger: f64) {
        let ids = &self.ids;
        let qpos = self.scene.data.qpos_mut();
        for k in 0..6 {
            qpos[ids.arm_qpos[k]] = q[k];
        }
        for k in 0..2 {
            qpos[ids.finger_qpos[k]] = finger;
        }
        let qvel = self.scene.data.qvel_mut();
        for k in 0..6 {
            qvel[ids.arm_dof[k]] = 0.0;
        }
        for k in 0..2 {
            qvel[ids.finger_dof[k]] = 0.0;
        }
        self.set_setpoints(q, &[0.0; 6]);
        self.set_fingers(finger);
    }

    /// Joint position and velocity setpoints of the throwing arm.
    pub fn set_setpoints(&mut self, q: &[f64; 6], qd: &[f64; 6]) {
        let ids = &self.ids;
        let ctrl = self.scene.data.ctrl_mut();
        for k in 0..6 {
            ctrl[ids.arm_pos_actuator[k]] = q[k];
            ctrl[ids.arm_vel_actuator[k]] = qd[k];
        }
    }

    pub fn set_fingers(&mut self, opening: f64) {
        let ids = &self.ids;
        let ctrl = self.scene.data.ctrl_mut();
        for k in 0..2 {
            ctrl[ids.finger_actuator[k]] = opening;
        }
    }

    /// Places the object where the grasp weld holds it, at rest, and switches the weld on.
    /// Call after posing the arm.
    pub fn grasp_object(&mut self) {
        self.grasp_object_offset(&GraspOffset::NONE);
    }

    /// As [`grasp_object`](Self::grasp_object), with the object held `offset` away from the
    /// modelled grasp: the weld's relative pose in the model is rewritten for this episode, so the
    /// weld holds the object there until release.
    pub fn grasp_object_offset(&mut self, offset: &GraspOffset) {
        let relpos = self.grasp_relpos + Vector3::from(offset.shift);
        let relquat = UnitQuaternion::from_axis_angle(&Vector3::y_axis(), offset.tilt) * self.grasp_relquat;
        let q = relquat.quaternion();
        let relpose = if *offset == GraspOffset::NONE { self.grasp_relpose } else { [relpos.x, relpos.y, relpos.z, q.w, q.i, q.j, q.k] };
        // SAFETY: a weld's eq_data is read by the constraint pass only ("safe with mj_setConst");
        // nothing in the model is derived from it, and these are numbers, not indices.
        let model = unsafe { self.scene.data.model_mut() };
        let eq = unsafe { &mut model.eq_data_mut()[self.ids.grasp_eq] };
        eq[3..10].copy_from_slice(&relpose);
        self.scene.data.kinematics();
        let g = self.ids.gripper_body;
        let gp = self.scene.data.xpos()[g];
        let gq = self.scene.data.xquat()[g];
        let grip = UnitQuaternion::from_quaternion(Quaternion::new(gq[0], gq[1], gq[2], gq[3]));
        let pos = Vector3::new(gp[0], gp[1], gp[2]) + grip * relpos;
        let rot = grip * relquat;
        let a = self.ids.world.object_qpos;
        let qpos = self.scene.data.qpos_mut();
        qpos[a..a + 3].copy_from_slice(pos.as_slice());
        let q = rot.quaternion();
        qpos[a + 3..a + 7].copy_from_slice(&[q.w, q.i, q.j, q.k]);
        let d = self.ids.world.object_dof;
        self.scene.data.qvel_mut()[d..d + 6].fill(0.0);
        self.scene.data.eq_active_mut()[self.ids.grasp_eq] = true;
        self.scene.data.kinematics();
    }

    /// Makes the object `v` for the throws that follow (`ObjectVariant::NOMINAL`: as modelled,
    /// bit for bit). Call before `reset`: the model's derived constants are recomputed.
    pub fn set_object_variant(&mut self, v: &ObjectVariant) -> Result<()> {
        self.scene.set_object_variant(v)
    }

    /// Switches the grasp weld off and opens the fingers.
    pub fn release(&mut self, open: f64) {
        self.scene.data.eq_active_mut()[self.ids.grasp_eq] = false;
        self.set_fingers(open);
    }

    pub fn set_basket(&mut self, pos: [f64; 3]) {
        self.scene.set_basket(pos);
        self.gate_ready = false;
    }

    pub fn park_basket(&mut self) {
        self.scene.park_basket();
        self.gate_ready = false;
    }

    /// Puts obstacle slot `slot` at `centre` with half-size `half` (`SceneModel::set_obstacle`).
    pub fn set_obstacle(&mut self, slot: usize, centre: [f64; 3], half: [f64; 3]) {
        self.scene.set_obstacle(slot, centre, half);
        self.gate_ready = false;
    }

    pub fn park_obstacle(&mut self, slot: usize) {
        self.scene.park_obstacle(slot);
        self.gate_ready = false;
    }

    pub fn park_all_obstacles(&mut self) {
        self.scene.park_all_obstacles();
        self.gate_ready = false;
    }

    /// The basket and the obstacles (centre, half-size) of a scene (`SceneModel::place`).
    pub fn place(&mut self, basket: [f64; 3], obstacles: impl Iterator<Item = ([f64; 3], [f64; 3])>) {
        self.scene.place(basket, obstacles);
        self.gate_ready = false;
    }

    pub fn step(&mut self) {
        if let Some(gate) = self.gate.as_mut().filter(|_| self.gate_on) {
            if !self.gate_ready {
                // Where the scene put the fixed geoms (the step computes the same poses again).
                self.scene.data.kinematics();
                gate.prepare(&self.scene.data);
                self.gate_ready = true;
            }
            let detect = gate.may_contact(&self.scene.data);
            self.skipped_detections += !detect as usize;
            self.scene.set_contact_detection(detect);
        }
        self.scene.step();
    }

    pub fn arm_qpos(&self) -> [f64; 6] {
        let qpos = self.scene.data.qpos();
        std::array::from_fn(|k| qpos[self.ids.arm_qpos[k]])
    }

    /// The arm's largest joint speed (rad/s) and largest actuator force as a fraction of its
    /// joint's limit (MuJoCo clamps the force there, gravity compensation included, so 1 means
    /// the servo saturated).
    pub fn arm_effort(&self) -> (f64, f64) {
        let (qvel, force) = (self.scene.data.qvel(), self.scene.data.qfrc_actuator());
        let mut speed = 0.0f64;
        let mut torque = 0.0f64;
        for k in 0..6 {
            let d = self.ids.arm_dof[k];
            speed = speed.max(qvel[d].abs());
            torque = torque.max(force[d].abs() / self.ids.arm_force_limit[k]);
        }
        (speed, torque)
    }

    pub fn object_pos(&self) -> [f64; 3] {
        self.scene.object_pos()
    }

    /// Sets the object free (no grasp) at `pos` with orientation `quat` (w first) and linear
    /// velocity `vel`, not spinning: the start of a drop test.
    pub fn set_object_free(&mut self, pos: [f64; 3], quat: [f64; 4], vel: [f64; 3]) {
        self.scene.data.eq_active_mut()[self.ids.grasp_eq] = false;
        let a = self.ids.world.object_qpos;
        let qpos = self.scene.data.qpos_mut();
        qpos[a..a + 3].copy_from_slice(&pos);
        qpos[a + 3..a + 7].copy_from_slice(&quat);
        let d = self.ids.world.object_dof;
        let qvel = self.scene.data.qvel_mut();
        qvel[d..d + 3].copy_from_slice(&vel);
        qvel[d + 3..d + 6].fill(0.0);
        self.scene.data.kinematics();
    }

    /// An upper bound on the speed of any point of the object (`SceneModel`'s).
    pub fn object_point_speed_bound(&self) -> f64 {
        self.scene.object_point_speed_bound()
    }

    /// Linear velocity of the object's body origin (world frame).
    pub fn object_vel(&self) -> [f64; 3] {
        self.scene.object_vel()
    }

    /// The object's free-joint state (position and quaternion, velocity, solver warm start).
    pub fn object_state(&self) -> ([f64; 7], [f64; 6], [f64; 6]) {
        self.scene.object_state()
    }

    /// The object's radius as thrown.
    pub fn object_radius(&self) -> f64 {
        self.scene.object_radius()
    }

    /// Scans this step's contacts.
    pub fn contact_flags(&self) -> ContactFlags {
        self.scene.contact_flags()
    }

    /// Total count of MuJoCo warnings raised since the last reset.
    pub fn warning_count(&self) -> i64 {
        self.scene.warning_count()
    }

    /// The whole physical state (MuJoCo's `mjSTATE_INTEGRATION`: time, positions, velocities,
    /// actuation, warm start, mocap poses, active constraints), into `buf`.
    pub fn save_state(&self, buf: &mut Vec<f64>) {
        let n = self.scene.data.model().state_size(STATE);
        buf.resize(n, 0.0);
        self.scene.data.read_state_into(STATE, buf);
    }

    /// Puts back a state `save_state` took: the simulation goes on from there bit for bit.
    pub fn restore_state(&mut self, buf: &[f64]) -> Result<()> {
        self.scene.data.set_state(buf, STATE).map_err(|e| anyhow::anyhow!("restoring a saved state: {e}"))
    }

    /// How many collision geoms the throwing arm has.
    pub fn arm_geom_count(&self) -> usize {
        self.ids.arm_geoms.len()
    }

    /// The throwing arm's collision geoms as spheres (their bounding spheres) with the arm posed
    /// at `q`, fingers at `finger`, each with its levers: its centre's distances from the six
    /// joint anchors, so joint errors e_k move no point of it more than Σ e_k·lever_k. Uses the
    /// kinematic data: the throw's own state is left alone.
    pub fn arm_spheres(&mut self, q: &[f64; 6], finger: f64, out: &mut Vec<Sphere>) {
        let ids = &self.ids;
        let qpos = self.kinematic.qpos_mut();
        for k in 0..6 {
            qpos[ids.arm_qpos[k]] = q[k];
        }
        for k in 0..2 {
            qpos[ids.finger_qpos[k]] = finger;
        }
        self.kinematic.kinematics();
        out.clear();
        let (xpos, xmat, anchor) = (self.kinematic.geom_xpos(), self.kinematic.geom_xmat(), self.kinematic.xanchor());
        let (rbound, aabb) = (self.kinematic.model().geom_rbound(), self.kinematic.model().geom_aabb());
        for (&g, &finger) in ids.arm_geoms.iter().zip(&ids.arm_geom_on_finger) {
            let c = xpos[g];
            let levers = ids.arm_joint.map(|j| distance(&c, &anchor[j]));
            out.push(Sphere { centre: c, radius: rbound[g], levers, finger, obb: Obb::of_geom(&c, &xmat[g], &aabb[g]) });
        }
    }

    /// The object's geoms as boxes (`SceneModel::object_boxes`).
    pub fn object_boxes(&self, out: &mut Vec<Obb>) {
        self.scene.object_boxes(out);
    }

    /// The current opening of the fingers (m).
    pub fn finger_opening(&self) -> f64 {
        self.scene.data.qpos()[self.ids.finger_qpos[0]]
    }

    /// Kinematics only (no dynamics): poses the arm at `q` with the object in the grasp and
    /// returns the first pair of geoms where the arm or held object touches the arm itself, the
    /// torso, the table or the right arm. Obstacles and basket are parked for the check.
    pub fn kinematic_collision(&mut self, q: &[f64; 6], finger: f64) -> Option<(String, String)> {
        self.park_all_obstacles();
        self.park_basket();
        self.set_arm_at_rest(q, finger);
        self.grasp_object();
        self.scene.data.collision();
        let kinds = &self.ids.world.geom_kind;
        let moving = |k: GeomKind| matches!(k, GeomKind::Arm | GeomKind::Object);
        let hit = self.scene.data.contact().iter().find(|c| {
            let a = kinds[c.geom[0] as usize];
            let b = kinds[c.geom[1] as usize];
            let against = |k: GeomKind| matches!(k, GeomKind::Arm | GeomKind::Fixture | GeomKind::Object);
            (moving(a) && against(b)) || (moving(b) && against(a))
        })?;
        let name = |g: i32| {
            self.scene.data.model().id_to_name(MjtObjBase::mjOBJ_GEOM, g as usize).unwrap_or("unnamed geom").to_string()
        };
        Some((name(hit.geom[0]), name(hit.geom[1])))
    }
}

/// Scales the basket's width in the model before it is compiled (so MuJoCo derives bounding
/// volumes and inertias itself): the inner box grows by `scale`, walls stay 20 mm thick and
/// 0.25 m high (mjcf/scene.xml's layout: a bottom plate and four walls around it).
pub(super) fn widen_basket(spec: &mut MjSpec, scale: f64) -> Result<()> {
    // Half the wall's thickness: geom sizes are half-sizes.
    const WALL: f64 = BASKET_WALL / 2.0;
    let inner = BASKET_INNER_HALF_WIDTH * scale;
    // (geom, its new half-size in x and y, the axis its centre moves along and its new offset)
    let layout = [
        ("basket_bottom", [inner + 2.0 * WALL, inner + 2.0 * WALL], None),
        ("basket_wall_px", [WALL, inner + 2.0 * WALL], Some((0, inner + WALL))),
        ("basket_wall_nx", [WALL, inner + 2.0 * WALL], Some((0, -(inner + WALL)))),
        ("basket_wall_py", [inner, WALL], Some((1, inner + WALL))),
        ("basket_wall_ny", [inner, WALL], Some((1, -(inner + WALL)))),
    ];
    for (name, [hx, hy], moved) in layout {
        let geom = spec.geom_mut(name).with_context(|| format!("no basket geom '{name}'"))?;
        let size = geom.size_mut();
        size[0] = hx;
        size[1] = hy;
        if let Some((axis, offset)) = moved {
            geom.pos_mut()[axis] = offset;
        }
    }
    Ok(())
}

/// What `save_state` keeps: everything the next step reads.
const STATE: u32 = mujoco_rs::mujoco_c::mjtState::mjSTATE_INTEGRATION as u32;
