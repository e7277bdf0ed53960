//! Forward kinematics of the moving bodies alone, from `qpos`: the poses MuJoCo's
//! `mj_kinematics` gives their geoms, equal to rounding (the same formulas: a body's offset from
//! its parent, then its joints in order, hinge angles and slide travel measured from `qpos0`),
//! for a fraction of its cost, since the static bodies, sites and inertial frames are left out.
//! `ContactGate` poses the arm and the object this way before every step.
use anyhow::{Result, bail};
use mujoco_rs::prelude::*;
use nalgebra::{Quaternion, Unit, UnitQuaternion, Vector3};

#[derive(Debug, Clone, Copy)]
enum Joint {
    Hinge { qpos: usize, zero: f64, anchor: Vector3<f64>, axis: Unit<Vector3<f64>> },
    Slide { qpos: usize, zero: f64, axis: Vector3<f64> },
    Free { qpos: usize },
}

/// Where a body hangs: from another moving body (index into `bodies`) or a static one (id).
#[derive(Debug, Clone, Copy)]
enum Parent {
    Moving(usize),
    Static(usize),
}

#[derive(Debug, Clone)]
struct Link {
    parent: Parent,
    offset: Vector3<f64>,
    turn: UnitQuaternion<f64>,
    joints: Vec<Joint>,
}

pub struct ChainKinematics {
    links: Vec<Link>,
    /// Per geom posed: its link and its offset in the body's frame.
    geoms: Vec<(usize, Vector3<f64>, UnitQuaternion<f64>)>,
    /// Poses of the static bodies the chains hang from (read by `read_statics`), by body id.
    statics: Vec<(Vector3<f64>, UnitQuaternion<f64>)>,
    poses: Vec<(Vector3<f64>, UnitQuaternion<f64>)>,
    /// The geoms' poses after `pose`: centre and row-major rotation, as MuJoCo's `geom_xpos`
    /// and `geom_xmat`.
    pub centre: Vec<[f64; 3]>,
    pub rot: Vec<[f64; 9]>,
}

fn v3(a: &[f64; 3]) -> Vector3<f64> {
    Vector3::new(a[0], a[1], a[2])
}

fn quat(q: &[f64; 4]) -> UnitQuaternion<f64> {
    UnitQuaternion::from_quaternion(Quaternion::new(q[0], q[1], q[2], q[3]))
}

impl ChainKinematics {
    /// For the geoms `geoms`, each on a body that moves (below a joint). A ball joint or a
    /// body's mocap pose is not modelled: an error.
    pub fn new(model: &MjModel, geoms: &[usize]) -> Result<Self> {
        let (parent, weld) = (model.body_parentid(), model.body_weldid());
        let (jadr, jnum) = (model.body_jntadr(), model.body_jntnum());
        let geom_body = model.geom_bodyid();
        // Every body from each geom's up to its static ancestor, in tree order (a parent's id
        // is below its child's).
        let mut wanted: Vec<usize> = Vec::new();
        for &g in geoms {
            let mut b = geom_body[g] as usize;
            while weld[b] != 0 {
                if model.body_mocapid()[b] >= 0 {
                    bail!("body {b} is a mocap body: not a moving chain");
                }
                wanted.push(b);
                b = parent[b] as usize;
            }
        }
        wanted.sort_unstable();
        wanted.dedup();
        let index_of = |b: usize| wanted.iter().position(|&w| w == b);
        let mut links = Vec::with_capacity(wanted.len());
        for &b in &wanted {
            let p = parent[b] as usize;
            let mut joints = Vec::new();
            for j in jadr[b].max(0) as usize..(jadr[b].max(0) + jnum[b]) as usize {
                let qpos = model.jnt_qposadr()[j] as usize;
                let zero = model.qpos0()[qpos];
                joints.push(match model.jnt_type()[j] {
                    MjtJoint::mjJNT_HINGE => Joint::Hinge { qpos, zero, anchor: v3(&model.jnt_pos()[j]), axis: Unit::new_normalize(v3(&model.jnt_axis()[j])) },
                    MjtJoint::mjJNT_SLIDE => Joint::Slide { qpos, zero, axis: v3(&model.jnt_axis()[j]) },
                    MjtJoint::mjJNT_FREE => Joint::Free { qpos },
                    other => bail!("joint {j} is of type {other:?}, which the gate's kinematics does not model"),
                });
            }
            let parent = index_of(p).map_or(Parent::Static(p), Parent::Moving);
            links.push(Link { parent, offset: v3(&model.body_pos()[b]), turn: quat(&model.body_quat()[b]), joints });
        }
        let geoms: Vec<_> = geoms
            .iter()
            .map(|&g| (index_of(geom_body[g] as usize).expect("every geom's body is wanted"), v3(&model.geom_pos()[g]), quat(&model.geom_quat()[g])))
            .collect();
        let n = geoms.len();
        let identity = (Vector3::zeros(), UnitQuaternion::identity());
        Ok(ChainKinematics { poses: vec![identity; links.len()], links, geoms, statics: vec![identity; model.nbody() as usize], centre: vec![[0.0; 3]; n], rot: vec![[0.0; 9]; n] })
    }

    /// Reads the poses of the static bodies the chains hang from (after a kinematics pass).
    pub fn read_statics(&mut self, data: &MjData<Box<MjModel>>) {
        for link in &self.links {
            if let Parent::Static(b) = link.parent {
                self.statics[b] = (v3(&data.xpos()[b]), quat(&data.xquat()[b]));
            }
        }
    }

    /// Poses every geom at `qpos` (into `centre`, `rot`).
    pub fn pose(&mut self, qpos: &[f64]) {
        for (k, link) in self.links.iter().enumerate() {
            let (pp, pq) = match link.parent {
                Parent::Moving(i) => self.poses[i],
                Parent::Static(b) => self.statics[b],
            };
            let mut pos = pp + pq * link.offset;
            let mut q = pq * link.turn;
            for joint in &link.joints {
                match *joint {
                    Joint::Hinge { qpos: a, zero, anchor, axis } => {
                        let at = pos + q * anchor;
                        q *= UnitQuaternion::from_axis_angle(&axis, qpos[a] - zero);
                        pos = at - q * anchor;
                    }
                    Joint::Slide { qpos: a, zero, axis } => pos += (q * axis) * (qpos[a] - zero),
                    Joint::Free { qpos: a } => {
                        pos = Vector3::new(qpos[a], qpos[a + 1], qpos[a + 2]);
                        q = quat(&[qpos[a + 3], qpos[a + 4], qpos[a + 5], qpos[a + 6]]);
                    }
                }
            }
            self.poses[k] = (pos, q);
        }
        for (n, (link, offset, turn)) in self.geoms.iter().enumerate() {
            let (pos, q) = self.poses[*link];
            let c = pos + q * offset;
            self.centre[n] = [c.x, c.y, c.z];
            let m = (q * turn).to_rotation_matrix();
            let m = m.matrix();
            self.rot[n] = std::array::from_fn(|k| m[(k / 3, k % 3)]);
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::{Rng, SeedableRng};

    /// At random joint angles, finger openings and object poses, every moving geom sits where
    /// MuJoCo's own kinematics puts it, to rounding.
    #[test]
    fn the_chains_are_posed_as_mujoco_poses_them() {
        let model = MjModel::from_xml(std::path::Path::new("mjcf/throw_banana.xml")).unwrap();
        let weld = model.body_weldid();
        let moving: Vec<usize> = (0..model.ngeom() as usize).filter(|&g| weld[model.geom_bodyid()[g] as usize] != 0 && model.body_mocapid()[weld[model.geom_bodyid()[g] as usize] as usize] < 0).collect();
        let mut kin = ChainKinematics::new(&model, &moving).unwrap();
        let mut data = MjData::new(Box::new(model.clone()));
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(3);
        let mut worst = 0.0f64;
        for _ in 0..50 {
            let qpos = data.qpos_mut();
            for q in qpos.iter_mut() {
                *q = rng.gen_range(-2.0..2.0);
            }
            data.kinematics();
            kin.read_statics(&data);
            kin.pose(data.qpos());
            for (n, &g) in moving.iter().enumerate() {
                for k in 0..3 {
                    worst = worst.max((kin.centre[n][k] - data.geom_xpos()[g][k]).abs());
                }
                for k in 0..9 {
                    worst = worst.max((kin.rot[n][k] - data.geom_xmat()[g][k]).abs());
                }
            }
        }
        assert!(moving.len() >= 13, "{} moving geoms", moving.len());
        assert!(worst < 1e-12, "largest difference from mj_kinematics {worst:e}");
    }
}
