//! The object and the static scene alone: the full MJCF with the throwing arm, its actuators, the
//! grasp and the keyframes taken out. Once the object has left the hand and the arm can no
//! longer reach anything, a throw goes on here: the object's own dynamics are those of the full
//! model (the free body's equations do not couple to the arm's without a contact), at a fraction
//! of the cost. Contact detection runs only on the steps where the object's bounding sphere
//! reaches a geom's bounding box: on every other step MuJoCo would find no contact, so skipping
//! it changes nothing.
use super::geometry::{Aabb, Obb};
use super::ids::{GeomKind, WorldIds};
use super::object_variant::ObjectVariant;
use super::scene_model::{ContactFlags, SceneModel};
use super::simulator::widen_basket;
use anyhow::{Context, Result, bail};
use mujoco_rs::prelude::*;
use std::path::Path;

/// Slack on the contact gate (m): MuJoCo makes a contact below a geom pair's margin (0 in this
/// scene); a millimetre more covers rounding.
const GATE_SLACK: f64 = 1e-3;

pub struct ObjectSim {
    scene: SceneModel,
    /// World bounds of every geom the object can touch (all but its own and the floor), taken
    /// by `prepare` once the scene is placed.
    statics: Vec<Aabb>,
    /// Height of the floor plane.
    floor_z: f64,
    floor_geom: usize,
    /// Steps on which contact detection ran, since `start`.
    pub detected_steps: usize,
}

impl ObjectSim {
    pub fn load(path: &Path, timestep: f64, basket_scale: f64) -> Result<Self> {
        let cannot = |e: &dyn std::fmt::Display| anyhow::anyhow!("cannot load MJCF {} for the object alone: {e}", path.display());
        let mut spec = MjSpec::from_xml(path).map_err(|e| cannot(&e))?;
        // SAFETY (every delete): each handle is fetched afresh, deleted once and dropped.
        unsafe { spec.body_mut("left_base").context("the MJCF model has no body named 'left_base'")?.delete() }.map_err(|e| cannot(&e))?;
        while let Some(e) = spec.equality_iter_mut().next() {
            unsafe { e.delete() }.map_err(|e| cannot(&e))?;
        }
        while let Some(a) = spec.actuator_iter_mut().next() {
            unsafe { a.delete() }.map_err(|e| cannot(&e))?;
        }
        while let Some(x) = spec.exclude_iter_mut().next() {
            unsafe { x.delete() }.map_err(|e| cannot(&e))?;
        }
        while let Some(k) = spec.key_iter_mut().next() {
            unsafe { k.delete() }.map_err(|e| cannot(&e))?;
        }
        if basket_scale != 1.0 {
            widen_basket(&mut spec, basket_scale).with_context(|| format!("MJCF {}", path.display()))?;
        }
        let mut model = spec.compile().map_err(|e| cannot(&e))?;
        model.opt_mut().timestep = timestep;
        if model.nv() != 6 {
            bail!("MJCF {}: the object alone should have 6 degrees of freedom, not {}", path.display(), model.nv());
        }
        let world = WorldIds::resolve(&model, None).with_context(|| format!("MJCF {}", path.display()))?;
        let floor_geom = world.geom_kind.iter().position(|k| *k == GeomKind::Floor).context("no floor geom")?;
        Ok(Self { scene: SceneModel::new(model, world), statics: Vec::new(), floor_z: 0.0, floor_geom, detected_steps: 0 })
    }

    pub fn set_object_variant(&mut self, v: &ObjectVariant) -> Result<()> {
        self.scene.set_object_variant(v)
    }

    pub fn reset(&mut self) {
        self.scene.reset();
    }

    /// The basket and the obstacles (centre, half-size) of a scene (`SceneModel::place`).
    pub fn place(&mut self, basket: [f64; 3], obstacles: impl Iterator<Item = ([f64; 3], [f64; 3])>) {
        self.scene.place(basket, obstacles);
    }

    /// Takes the object's state (free joint position and velocity, and the solver's warm start
    /// for it) at simulated time `time`, with the scene as placed since the last `reset`, and
    /// reads the static geoms' bounds.
    pub fn start(&mut self, qpos: &[f64; 7], qvel: &[f64; 6], warm_start: &[f64; 6], time: f64) {
        let d = &mut self.scene.data;
        let (a, v) = (self.scene.world.object_qpos, self.scene.world.object_dof);
        d.qpos_mut()[a..a + 7].copy_from_slice(qpos);
        d.qvel_mut()[v..v + 6].copy_from_slice(qvel);
        d.qacc_warmstart_mut()[v..v + 6].copy_from_slice(warm_start);
        d.set_time(time);
        d.kinematics();
        self.statics.clear();
        let (xpos, xmat) = (d.geom_xpos(), d.geom_xmat());
        let model = d.model();
        for (g, kind) in self.scene.world.geom_kind.iter().enumerate() {
            let collides = model.geom_contype()[g] != 0 || model.geom_conaffinity()[g] != 0;
            match kind {
                GeomKind::Object => {}
                GeomKind::Floor => self.floor_z = xpos[g][2],
                _ if collides || pair_with_object(model, g) => self.statics.push(Aabb::of_box(&xpos[g], &xmat[g], &model.geom_aabb()[g])),
                _ => {}
            }
        }
        debug_assert_eq!(model.geom_type()[self.floor_geom], MjtGeomBase::mjGEOM_PLANE);
        self.detected_steps = 0;
    }

    /// Whether MuJoCo could find a contact at the current state: the object's bounding sphere
    /// within the slack of the floor or of some static geom's box.
    fn may_touch(&self) -> bool {
        let c = self.scene.object_pos();
        let r = self.scene.object_radius() + GATE_SLACK;
        c[2] - r <= self.floor_z || self.statics.iter().any(|b| b.distance(&c) <= r)
    }

    /// One step, with contact detection only where a contact is possible.
    pub fn step(&mut self) {
        let detect = self.may_touch();
        self.detected_steps += detect as usize;
        self.scene.set_contact_detection(detect);
        self.scene.step();
    }

    pub fn time(&self) -> f64 {
        self.scene.time()
    }

    pub fn object_pos(&self) -> [f64; 3] {
        self.scene.object_pos()
    }

    pub fn object_vel(&self) -> [f64; 3] {
        self.scene.object_vel()
    }

    pub fn object_radius(&self) -> f64 {
        self.scene.object_radius()
    }

    pub fn object_point_speed_bound(&self) -> f64 {
        self.scene.object_point_speed_bound()
    }

    pub fn object_boxes(&self, out: &mut Vec<Obb>) {
        self.scene.object_boxes(out);
    }

    pub fn contact_flags(&self) -> ContactFlags {
        self.scene.contact_flags()
    }

    pub fn warning_count(&self) -> i64 {
        self.scene.warning_count()
    }
}

/// Whether geom `g` is in an explicit contact pair (those collide whatever contype says).
fn pair_with_object(model: &MjModel, g: usize) -> bool {
    (0..model.npair() as usize).any(|p| model.pair_geom1()[p] as usize == g || model.pair_geom2()[p] as usize == g)
}
