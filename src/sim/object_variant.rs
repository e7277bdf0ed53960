//! Another instance of the thrown object, made by editing the compiled model in place: its mass,
//! its size (every geom of the object scaled about the body origin), where its centre of mass
//! sits, and its sliding friction. The model's own values are kept, and the nominal variant
//! writes them back bit for bit, so an evaluation after randomized training throws the object
//! as modelled.
use anyhow::{Result, bail};
use mujoco_rs::prelude::*;

/// Multipliers and an offset relative to the modelled object.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ObjectVariant {
    pub mass_scale: f64,
    /// Every length of the object (geom sizes and offsets) times this.
    pub size_scale: f64,
    /// Centre of mass moved by this in the object's frame (m).
    pub com_shift: [f64; 3],
    /// Sliding friction of every contact the object makes, times this.
    pub friction_scale: f64,
}

impl ObjectVariant {
    pub const NOMINAL: ObjectVariant = ObjectVariant { mass_scale: 1.0, size_scale: 1.0, com_shift: [0.0; 3], friction_scale: 1.0 };
}

/// One object geom's id, size, offset, bounding radius and box, and friction.
type GeomValues = (usize, [f64; 3], [f64; 3], f64, [f64; 6], [f64; 3]);

/// The compiled model's values of everything a variant changes.
#[derive(Debug, Clone)]
pub struct NominalObject {
    body: usize,
    mass: f64,
    inertia: [f64; 3],
    ipos: [f64; 3],
    geoms: Vec<GeomValues>,
    /// The object body's bounding-volume nodes (mid phase) and their boxes.
    bvh: Vec<(usize, [f64; 6])>,
    /// Explicit contact pairs with an object geom, and their friction.
    pairs: Vec<(usize, [f64; 5])>,
    /// Every object geom is a primitive whose size MuJoCo reads from geom_size (not a mesh).
    scalable: bool,
    /// The compiler's shortcuts for a body whose inertia frame is its own frame (`sameframe`,
    /// `simple`, and the run of "simple" dofs): a moved centre of mass voids them.
    sameframe: u8,
    simple: u8,
    dof_simplenum: Vec<i32>,
    dofs: std::ops::Range<usize>,
}

impl NominalObject {
    pub fn capture(model: &MjModel, body: usize) -> Self {
        let geom_ids: Vec<usize> = model.geom_bodyid().iter().enumerate().filter(|&(_, &b)| b as usize == body).map(|(g, _)| g).collect();
        let geoms = geom_ids
            .iter()
            .map(|&g| (g, model.geom_size()[g], model.geom_pos()[g], model.geom_rbound()[g], model.geom_aabb()[g], model.geom_friction()[g]))
            .collect();
        let scalable = geom_ids.iter().all(|&g| model.geom_type()[g] != MjtGeomBase::mjGEOM_MESH);
        let (first, count) = (model.body_bvhadr()[body], model.body_bvhnum()[body]);
        let raw = model.ffi();
        let bvh = if first >= 0 {
            (first as usize..(first + count) as usize).map(|n| (n, std::array::from_fn(|k| unsafe { *raw.bvh_aabb.add(n * 6 + k) }))).collect()
        } else {
            Vec::new()
        };
        let pairs = (0..model.pair_geom1().len())
            .filter(|&p| geom_ids.contains(&(model.pair_geom1()[p] as usize)) || geom_ids.contains(&(model.pair_geom2()[p] as usize)))
            .map(|p| (p, model.pair_friction()[p]))
            .collect();
        let (sameframe, simple) = unsafe { (*raw.body_sameframe.add(body), *raw.body_simple.add(body)) };
        let dof_simplenum = model.dof_simplenum().to_vec();
        let first = model.body_dofadr()[body].max(0) as usize;
        let dofs = first..first + model.body_dofnum()[body] as usize;
        Self {
            body,
            mass: model.body_mass()[body],
            inertia: model.body_inertia()[body],
            ipos: model.body_ipos()[body],
            geoms,
            bvh,
            pairs,
            scalable,
            sameframe,
            simple,
            dof_simplenum,
            dofs,
        }
    }

    /// Writes the variant into the model. The caller recomputes the model's derived constants
    /// (`mj_setConst`) afterwards: constraint softness depends on the bodies' inverse weights.
    pub fn apply(&self, model: &mut MjModel, v: &ObjectVariant) -> Result<()> {
        if v.size_scale != 1.0 && !self.scalable {
            bail!("this object is a mesh: its size cannot be randomized (randomize mass, centre of mass and friction only)");
        }
        let (m, s, f) = (v.mass_scale, v.size_scale, v.friction_scale);
        let b = self.body;
        let nominal = *v == ObjectVariant::NOMINAL;
        model.body_mass_mut()[b] = if nominal { self.mass } else { self.mass * m };
        // A body scaled by s with mass times m: every moment of inertia times m·s².
        model.body_inertia_mut()[b] = if nominal { self.inertia } else { self.inertia.map(|i| i * m * s * s) };
        model.body_ipos_mut()[b] = if nominal { self.ipos } else { std::array::from_fn(|k| self.ipos[k] * s + v.com_shift[k]) };
        for &(g, size, pos, rbound, aabb, friction) in &self.geoms {
            model.geom_size_mut()[g] = if nominal { size } else { size.map(|x| x * s) };
            model.geom_pos_mut()[g] = if nominal { pos } else { pos.map(|x| x * s) };
            model.geom_rbound_mut()[g] = if nominal { rbound } else { rbound * s };
            model.geom_aabb_mut()[g] = if nominal { aabb } else { aabb.map(|x| x * s) };
            let mut fr = friction;
            if !nominal {
                fr[0] *= f;
            }
            model.geom_friction_mut()[g] = fr;
        }
        // SAFETY: bounding boxes are plain numbers in the body's frame, read by the next collision
        // pass; scaling every geom about the body origin scales each box the same way.
        let raw = unsafe { model.ffi_mut() };
        for &(n, aabb) in &self.bvh {
            for (k, x) in aabb.iter().enumerate() {
                unsafe { *raw.bvh_aabb.add(n * 6 + k) = if nominal { *x } else { x * s } };
            }
        }
        // A centre of mass off the body origin: no frame shortcut holds for this body any more,
        // and its dofs (and any run of simple dofs reaching into them) are not simple.
        let moved = !nominal && v.com_shift != [0.0; 3];
        unsafe {
            *raw.body_sameframe.add(b) = if moved { 0 } else { self.sameframe };
            *raw.body_simple.add(b) = if moved { 0 } else { self.simple };
            for (i, &n) in self.dof_simplenum.iter().enumerate() {
                let cut = if self.dofs.contains(&i) {
                    0
                } else if i < self.dofs.start {
                    n.min((self.dofs.start - i) as i32)
                } else {
                    n
                };
                *raw.dof_simplenum.add(i) = if moved { cut } else { n };
            }
        }
        for &(p, friction) in &self.pairs {
            let mut fr = friction;
            if !nominal {
                fr[0] *= f;
                fr[1] *= f;
            }
            model.pair_friction_mut()[p] = fr;
        }
        Ok(())
    }
}
