//! One MuJoCo model + data pair (each worker owns one), with the operations a throw needs.
use super::ids::{GeomKind, OBSTACLE_SLOTS, SceneIds};
use super::object_variant::{NominalObject, ObjectVariant};
use anyhow::{Context, Result, bail};
use mujoco_rs::prelude::*;
use nalgebra::{Quaternion, UnitQuaternion, Vector3};
use std::path::Path;

/// Where unused obstacle slots and, during kinematic checks, the basket wait: under the floor,
/// far away. Mocap bodies collide with nothing static, so parked bodies cost no contacts.
const PARKED_Z: f64 = -5.0;
/// The basket as mjcf/scene.xml models it: 0.45 m wide inside (half-width 0.225 m), 20 mm walls
/// and bottom, 0.25 m high inside.
pub const BASKET_INNER_HALF_WIDTH: f64 = 0.225;
pub const BASKET_WALL: f64 = 0.02;
const PARKED_X: f64 = 20.0;

/// What the contacts of the current step show.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct ContactFlags {
    /// The object or the throwing arm touches an obstacle ...
    pub obstacle_hit: bool,
    /// ... the object itself does.
    pub object_obstacle: bool,
    /// The object touches anything but the gripper that holds it.
    pub object_touch: bool,
    /// The object touches the floor (outside the basket: the basket has its own bottom).
    pub object_on_floor: bool,
    /// The object touches the throwing arm or its gripper.
    pub object_arm: bool,
    /// The deepest penetration of the object into anything but the arm (m, ≥ 0).
    pub object_penetration: f64,
    /// The vertical component of that contact's normal (±1 on a floor, 0 on a wall).
    pub object_normal_z: f64,
}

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
    data: MjData<Box<MjModel>>,
    ids: SceneIds,
    grasp_relpos: Vector3<f64>,
    grasp_relquat: UnitQuaternion<f64>,
    /// The weld's relative pose as the model has it (relpos, relquat), restored for an
    /// unperturbed grasp so it is bit-identical to the model's.
    grasp_relpose: [f64; 7],
    nominal_object: NominalObject,
    /// The object the model holds now (`set_object_variant`).
    object_variant: ObjectVariant,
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
        let nominal_object = NominalObject::capture(&model, &ids);
        let data = MjData::new(Box::new(model));
        Ok(Self { data, ids, grasp_relpos, grasp_relquat, grasp_relpose, nominal_object, object_variant: ObjectVariant::NOMINAL })
    }

    pub fn timestep(&self) -> f64 {
        self.data.model().opt().timestep
    }

    pub fn time(&self) -> f64 {
        self.data.time()
    }

    /// Clears all state (including solver warm starts) so episodes are independent and reproducible.
    pub fn reset(&mut self) {
        self.data.reset();
    }

    /// Puts the arm at rest at `q` with the fingers at `finger` (m) and the setpoints holding there.
    pub fn set_arm_at_rest(&mut self, q: &[f64; 6], finger: f64) {
        let ids = &self.ids;
        let qpos = self.data.qpos_mut();
        for k in 0..6 {
            qpos[ids.arm_qpos[k]] = q[k];
        }
        for k in 0..2 {
            qpos[ids.finger_qpos[k]] = finger;
        }
        let qvel = self.data.qvel_mut();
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
        let ctrl = self.data.ctrl_mut();
        for k in 0..6 {
            ctrl[ids.arm_pos_actuator[k]] = q[k];
            ctrl[ids.arm_vel_actuator[k]] = qd[k];
        }
    }

    pub fn set_fingers(&mut self, opening: f64) {
        let ids = &self.ids;
        let ctrl = self.data.ctrl_mut();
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
        let model = unsafe { self.data.model_mut() };
        let eq = unsafe { &mut model.eq_data_mut()[self.ids.grasp_eq] };
        eq[3..10].copy_from_slice(&relpose);
        self.data.kinematics();
        let g = self.ids.gripper_body;
        let gp = self.data.xpos()[g];
        let gq = self.data.xquat()[g];
        let grip = UnitQuaternion::from_quaternion(Quaternion::new(gq[0], gq[1], gq[2], gq[3]));
        let pos = Vector3::new(gp[0], gp[1], gp[2]) + grip * relpos;
        let rot = grip * relquat;
        let a = self.ids.object_qpos;
        let qpos = self.data.qpos_mut();
        qpos[a..a + 3].copy_from_slice(pos.as_slice());
        let q = rot.quaternion();
        qpos[a + 3..a + 7].copy_from_slice(&[q.w, q.i, q.j, q.k]);
        let d = self.ids.object_dof;
        self.data.qvel_mut()[d..d + 6].fill(0.0);
        self.data.eq_active_mut()[self.ids.grasp_eq] = true;
        self.data.kinematics();
    }

    /// Makes the object `v` for the throws that follow (`ObjectVariant::NOMINAL`: as modelled,
    /// bit for bit). Call before `reset`: the model's derived constants are recomputed.
    pub fn set_object_variant(&mut self, v: &ObjectVariant) -> Result<()> {
        if *v == self.object_variant {
            return Ok(());
        }
        // SAFETY: see `NominalObject::apply`; `set_const` then recomputes what MuJoCo derives
        // from masses (inverse weights, subtree masses, the solver's inertia scale).
        let model = unsafe { self.data.model_mut() };
        self.nominal_object.apply(model, v)?;
        self.data.set_const();
        self.object_variant = *v;
        Ok(())
    }

    /// Switches the grasp weld off and opens the fingers.
    pub fn release(&mut self, open: f64) {
        self.data.eq_active_mut()[self.ids.grasp_eq] = false;
        self.set_fingers(open);
    }

    pub fn set_basket(&mut self, pos: [f64; 3]) {
        self.data.mocap_pos_mut()[self.ids.basket_mocap] = pos;
    }

    pub fn park_basket(&mut self) {
        self.data.mocap_pos_mut()[self.ids.basket_mocap] = [PARKED_X, -10.0, PARKED_Z];
    }

    /// Puts obstacle slot `slot` at `centre` with half-size `half`. A new size is written into
    /// the model together with everything MuJoCo's collision pipeline caches from it: the geom's
    /// bounding sphere and box (broad phase) and the body's bounding-volume node (mid phase,
    /// used against multi-geom objects such as the banana).
    pub fn set_obstacle(&mut self, slot: usize, centre: [f64; 3], half: [f64; 3]) {
        let g = self.ids.obstacle_geom[slot];
        if self.data.model().geom_size()[g] != half {
            let body = self.ids.obstacle_body[slot];
            let aabb = [0.0, 0.0, 0.0, half[0], half[1], half[2]];
            // SAFETY: these are plain numbers read by the next collision pass; nothing else derives
            // from them (obstacles are mocap bodies, so mass and inertia do not matter). The
            // obstacle geom is centred on its body and axis-aligned with it, so its box in the body
            // frame is `aabb`; the node indices come from the model's own tables.
            let model = unsafe { self.data.model_mut() };
            model.geom_size_mut()[g] = half;
            model.geom_rbound_mut()[g] = (half[0] * half[0] + half[1] * half[1] + half[2] * half[2]).sqrt();
            model.geom_aabb_mut()[g] = aabb;
            let first = model.body_bvhadr()[body];
            let count = model.body_bvhnum()[body];
            if first >= 0 {
                for node in first as usize..(first + count) as usize {
                    if model.bvh_nodeid()[node] == g as i32 {
                        let raw = unsafe { model.ffi_mut() };
                        for (k, v) in aabb.iter().enumerate() {
                            unsafe { *raw.bvh_aabb.add(node * 6 + k) = *v };
                        }
                    }
                }
            }
        }
        self.data.mocap_pos_mut()[self.ids.obstacle_mocap[slot]] = centre;
    }

    pub fn park_obstacle(&mut self, slot: usize) {
        self.data.mocap_pos_mut()[self.ids.obstacle_mocap[slot]] = [PARKED_X, slot as f64, PARKED_Z];
    }

    pub fn park_all_obstacles(&mut self) {
        for slot in 0..OBSTACLE_SLOTS {
            self.park_obstacle(slot);
        }
    }

    pub fn step(&mut self) {
        self.data.step();
    }

    pub fn arm_qpos(&self) -> [f64; 6] {
        let qpos = self.data.qpos();
        std::array::from_fn(|k| qpos[self.ids.arm_qpos[k]])
    }

    /// The arm's largest joint speed (rad/s) and largest actuator force as a fraction of its
    /// joint's limit (MuJoCo clamps the force there, gravity compensation included, so 1 means
    /// the servo saturated).
    pub fn arm_effort(&self) -> (f64, f64) {
        let (qvel, force) = (self.data.qvel(), self.data.qfrc_actuator());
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
        let a = self.ids.object_qpos;
        let qpos = self.data.qpos();
        [qpos[a], qpos[a + 1], qpos[a + 2]]
    }

    /// Sets the object free (no grasp) at `pos` with orientation `quat` (w first) and linear
    /// velocity `vel`, not spinning: the start of a drop test.
    pub fn set_object_free(&mut self, pos: [f64; 3], quat: [f64; 4], vel: [f64; 3]) {
        self.data.eq_active_mut()[self.ids.grasp_eq] = false;
        let a = self.ids.object_qpos;
        let qpos = self.data.qpos_mut();
        qpos[a..a + 3].copy_from_slice(&pos);
        qpos[a + 3..a + 7].copy_from_slice(&quat);
        let d = self.ids.object_dof;
        let qvel = self.data.qvel_mut();
        qvel[d..d + 3].copy_from_slice(&vel);
        qvel[d + 3..d + 6].fill(0.0);
        self.data.kinematics();
    }

    /// An upper bound on the speed of any point of the object: |v| of its origin plus
    /// |ω|·(its farthest point from the origin). A tumbling object meets a surface faster than
    /// its centre moves.
    pub fn object_point_speed_bound(&self) -> f64 {
        let d = self.ids.object_dof;
        let qvel = self.data.qvel();
        let n = |v: &[f64]| v.iter().map(|x| x * x).sum::<f64>().sqrt();
        n(&qvel[d..d + 3]) + n(&qvel[d + 3..d + 6]) * self.ids.object_radius * self.object_variant.size_scale
    }

    /// Linear velocity of the object's body origin (world frame).
    pub fn object_vel(&self) -> [f64; 3] {
        let d = self.ids.object_dof;
        let qvel = self.data.qvel();
        [qvel[d], qvel[d + 1], qvel[d + 2]]
    }

    /// Scans this step's contacts.
    pub fn contact_flags(&self) -> ContactFlags {
        let kinds = &self.ids.geom_kind;
        let mut flags = ContactFlags::default();
        for c in self.data.contact() {
            let a = kinds[c.geom[0] as usize];
            let b = kinds[c.geom[1] as usize];
            let pair = |x: GeomKind, y: GeomKind| (a == x && b == y) || (a == y && b == x);
            if pair(GeomKind::Obstacle, GeomKind::Object) {
                flags.obstacle_hit = true;
                flags.object_obstacle = true;
            } else if pair(GeomKind::Obstacle, GeomKind::Arm) {
                flags.obstacle_hit = true;
            }
            if (a == GeomKind::Object || b == GeomKind::Object) && !pair(GeomKind::Object, GeomKind::Arm) {
                flags.object_touch = true;
            }
            if pair(GeomKind::Object, GeomKind::Floor) {
                flags.object_on_floor = true;
            }
            if pair(GeomKind::Object, GeomKind::Arm) {
                flags.object_arm = true;
            } else if (a == GeomKind::Object || b == GeomKind::Object) && -c.dist > flags.object_penetration {
                flags.object_penetration = -c.dist;
                flags.object_normal_z = c.frame[2];
            }
        }
        flags
    }

    /// Total count of MuJoCo warnings raised since the last reset.
    pub fn warning_count(&self) -> i64 {
        self.data.warning().iter().map(|w| w.number as i64).sum()
    }

    /// Kinematics only (no dynamics): poses the arm at `q` with the object in the grasp and
    /// returns the first pair of geoms where the arm or held object touches the arm itself, the
    /// torso, the table or the right arm. Obstacles and basket are parked for the check.
    pub fn kinematic_collision(&mut self, q: &[f64; 6], finger: f64) -> Option<(String, String)> {
        self.park_all_obstacles();
        self.park_basket();
        self.set_arm_at_rest(q, finger);
        self.grasp_object();
        self.data.collision();
        let kinds = &self.ids.geom_kind;
        let moving = |k: GeomKind| matches!(k, GeomKind::Arm | GeomKind::Object);
        let hit = self.data.contact().iter().find(|c| {
            let a = kinds[c.geom[0] as usize];
            let b = kinds[c.geom[1] as usize];
            let against = |k: GeomKind| matches!(k, GeomKind::Arm | GeomKind::Fixture | GeomKind::Object);
            (moving(a) && against(b)) || (moving(b) && against(a))
        })?;
        let name = |g: i32| {
            self.data.model().id_to_name(MjtObjBase::mjOBJ_GEOM, g as usize).unwrap_or("unnamed geom").to_string()
        };
        Some((name(hit.geom[0]), name(hit.geom[1])))
    }
}

/// Scales the basket's width in the model before it is compiled (so MuJoCo derives bounding
/// volumes and inertias itself): the inner box grows by `scale`, walls stay 20 mm thick and
/// 0.25 m high (mjcf/scene.xml's layout: a bottom plate and four walls around it).
fn widen_basket(spec: &mut MjSpec, scale: f64) -> Result<()> {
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
