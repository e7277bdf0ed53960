//! What every model of the throwing scene shares, with the arm or without it: a MuJoCo model and
//! data, the world's ids, the thrown object's variant, basket and obstacle placement, the
//! object's state and the contact scan.
use super::geometry::Obb;
use super::ids::{GeomKind, OBSTACLE_SLOTS, WorldIds};
use super::object_variant::{NominalObject, ObjectVariant};
use anyhow::Result;
use mujoco_rs::mujoco_c::mjtDisableBit;
use mujoco_rs::prelude::*;

/// Where unused obstacle slots and, during kinematic checks, the basket wait: under the floor,
/// far away. Mocap bodies collide with nothing static, so parked bodies cost no contacts.
const PARKED_Z: f64 = -5.0;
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

pub struct SceneModel {
    pub(super) data: MjData<Box<MjModel>>,
    pub(super) world: WorldIds,
    nominal_object: NominalObject,
    /// The object the model holds now (`set_object_variant`).
    object_variant: ObjectVariant,
}

impl SceneModel {
    pub fn new(model: MjModel, world: WorldIds) -> Self {
        let nominal_object = NominalObject::capture(&model, world.object_body);
        Self { data: MjData::new(Box::new(model)), world, nominal_object, object_variant: ObjectVariant::NOMINAL }
    }

    pub fn timestep(&self) -> f64 {
        self.data.model().opt().timestep
    }

    pub fn set_timestep(&mut self, dt: f64) {
        // SAFETY: `opt.timestep` is a plain option read by the next step.
        unsafe { self.data.model_mut() }.opt_mut().timestep = dt;
    }

    pub fn time(&self) -> f64 {
        self.data.time()
    }

    pub fn reset(&mut self) {
        self.data.reset();
    }

    pub fn step(&mut self) {
        self.data.step();
    }

    /// Switches MuJoCo's contact detection for the steps that follow. Off, a step finds no
    /// contact: callers switch it off only where detection provably would find none.
    pub fn set_contact_detection(&mut self, on: bool) {
        // SAFETY: `disableflags` is a plain option read by the next step.
        let opt = unsafe { self.data.model_mut() }.opt_mut();
        let bit = mjtDisableBit::mjDSBL_CONTACT as i32;
        opt.disableflags = if on { opt.disableflags & !bit } else { opt.disableflags | bit };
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

    pub fn set_basket(&mut self, pos: [f64; 3]) {
        self.data.mocap_pos_mut()[self.world.basket_mocap] = pos;
    }

    pub fn park_basket(&mut self) {
        self.data.mocap_pos_mut()[self.world.basket_mocap] = [PARKED_X, -10.0, PARKED_Z];
    }

    /// Puts obstacle slot `slot` at `centre` with half-size `half`. A new size is written into
    /// the model together with everything MuJoCo's collision pipeline caches from it: the geom's
    /// bounding sphere and box (broad phase) and the body's bounding-volume node (mid phase,
    /// used against multi-geom objects such as the banana).
    pub fn set_obstacle(&mut self, slot: usize, centre: [f64; 3], half: [f64; 3]) {
        let g = self.world.obstacle_geom[slot];
        if self.data.model().geom_size()[g] != half {
            let body = self.world.obstacle_body[slot];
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
        self.data.mocap_pos_mut()[self.world.obstacle_mocap[slot]] = centre;
    }

    pub fn park_obstacle(&mut self, slot: usize) {
        self.data.mocap_pos_mut()[self.world.obstacle_mocap[slot]] = [PARKED_X, slot as f64, PARKED_Z];
    }

    /// The basket at `basket` and the given obstacles (centre, half-size) in the first slots,
    /// the other slots parked.
    pub fn place(&mut self, basket: [f64; 3], obstacles: impl Iterator<Item = ([f64; 3], [f64; 3])>) {
        self.set_basket(basket);
        let mut used = 0;
        for (slot, (centre, half)) in obstacles.take(OBSTACLE_SLOTS).enumerate() {
            self.set_obstacle(slot, centre, half);
            used = slot + 1;
        }
        for slot in used..OBSTACLE_SLOTS {
            self.park_obstacle(slot);
        }
    }

    pub fn park_all_obstacles(&mut self) {
        for slot in 0..OBSTACLE_SLOTS {
            self.park_obstacle(slot);
        }
    }

    pub fn object_pos(&self) -> [f64; 3] {
        let a = self.world.object_qpos;
        let qpos = self.data.qpos();
        [qpos[a], qpos[a + 1], qpos[a + 2]]
    }

    /// Linear velocity of the object's body origin (world frame).
    pub fn object_vel(&self) -> [f64; 3] {
        let d = self.world.object_dof;
        let qvel = self.data.qvel();
        [qvel[d], qvel[d + 1], qvel[d + 2]]
    }

    /// The object's free-joint state: position and orientation (7), velocity (6), and the
    /// constraint solver's warm start for its dofs (6).
    pub fn object_state(&self) -> ([f64; 7], [f64; 6], [f64; 6]) {
        let (a, d) = (self.world.object_qpos, self.world.object_dof);
        let dofs = |v: &[f64]| std::array::from_fn(|k| v[d + k]);
        (std::array::from_fn(|k| self.data.qpos()[a + k]), dofs(self.data.qvel()), dofs(self.data.qacc_warmstart()))
    }

    /// The object's radius as thrown (the variant may scale it).
    pub fn object_radius(&self) -> f64 {
        self.world.object_radius * self.object_variant.size_scale
    }

    /// An upper bound on the speed of any point of the object: |v| of its origin plus
    /// |ω|·(its farthest point from the origin). A tumbling object meets a surface faster than
    /// its centre moves.
    pub fn object_point_speed_bound(&self) -> f64 {
        let d = self.world.object_dof;
        let qvel = self.data.qvel();
        let n = |v: &[f64]| v.iter().map(|x| x * x).sum::<f64>().sqrt();
        n(&qvel[d..d + 3]) + n(&qvel[d + 3..d + 6]) * self.object_radius()
    }

    /// The object's geoms as boxes (exact for a box, bounding for other primitives), at the
    /// poses of the last kinematics pass (a step computes them before it integrates, so they lag
    /// the state by one step).
    pub fn object_boxes(&self, out: &mut Vec<Obb>) {
        let d = &self.data;
        let (xpos, xmat, aabb) = (d.geom_xpos(), d.geom_xmat(), d.model().geom_aabb());
        out.clear();
        out.extend(self.world.object_geoms.iter().map(|&g| Obb::of_geom(&xpos[g], &xmat[g], &aabb[g])));
    }

    /// Scans this step's contacts.
    pub fn contact_flags(&self) -> ContactFlags {
        let kinds = &self.world.geom_kind;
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
}
