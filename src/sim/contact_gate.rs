//! Contact detection skipped on steps of the full model where it provably finds nothing. A step
//! whose detection finds no contact goes on exactly as one whose detection is switched off
//! (`mjDSBL_CONTACT`): no contact, no constraint row, the same arithmetic after. So before a step
//! the gate poses the moving geoms as the step will see them (`ChainKinematics` at the state it
//! starts from; the fixed ones stay where the scene put them) and lets detection be skipped only
//! if every pair MuJoCo could test lies apart by more than its margin. A pair it cannot prove
//! apart means detection runs.
//!
//! Proving every pair apart on every step would cost about what detection does, so the gate
//! keeps budgets: when it measures a pair (bounding spheres, then the geoms' boxes) it notes the
//! room left, a lower bound on their distance less the margin; between two steps each moving
//! geom's points move at most |Δ centre| + radius·‖Δ rotation‖ (from the exact poses of both
//! steps), and while a pair's travel since its measurement stays below its room it needs no new
//! measurement. Most of a throw's swing is far from everything, so most of its steps skip a third
//! of their cost and change no bit.
use super::chain_kinematics::ChainKinematics;
use super::geometry::{Aabb, Obb, distance};
use anyhow::Result;
use mujoco_rs::prelude::*;

/// Added to every gap (m): the poses are MuJoCo's to rounding (`ChainKinematics`), so this
/// covers only rounding.
const SLACK: f64 = 1e-4;
/// A pair whose bounding spheres leave less room than this (m) is measured by its boxes too,
/// which bound it more tightly (and cost more).
const BOX_BELOW: f64 = 0.02;

/// A geom on a body that moves (the throwing arm and the object). Its size is read from the
/// model on every check: the object's variant may scale it between throws.
#[derive(Debug, Clone, Copy)]
struct Moving {
    geom: usize,
    margin: f64,
    /// How far from the root body's origin any point of the geom can be, whatever the joints
    /// do (`chain_reach`); None for a geom below a free joint (the object), which instead is
    /// kept on a leash checked every step.
    reach: Option<f64>,
    /// Per throw: its pose at the last step, the distance its points may have travelled since
    /// the throw began (a running sum), and the budget against the fixed geoms: their smallest
    /// room at the last measurement and the travel then.
    centre: [f64; 3],
    rot: [f64; 9],
    travel: f64,
    fixed_room: f64,
    fixed_measured_at: f64,
}

/// A pair of moving geoms (indices into `moving`), its margin, and its budget: the room at the
/// last measurement, each geom's travel then, and where `a` lay in `b`'s frame then (their
/// distance depends on that relative pose alone, so a pair that moves together, such as the
/// held object and the fingers, keeps its room however fast the hand goes).
#[derive(Debug, Clone, Copy)]
struct MovingPair {
    a: usize,
    b: usize,
    margin: f64,
    room: f64,
    measured_at: (f64, f64),
    relative: ([f64; 3], [f64; 9]),
}

/// A geom that stays put for the whole throw, at its pose when the throw was prepared.
#[derive(Debug, Clone, Copy)]
enum Fixed {
    Box { aabb: Aabb, obb: Obb },
    /// A plane, as a half-space: its point and unit normal.
    Plane { point: [f64; 3], normal: [f64; 3] },
}

/// Which pairs the gate must prove apart (built once per model) and their budgets (per throw).
pub struct ContactGate {
    moving: Vec<Moving>,
    /// Poses the moving geoms, in `moving`'s order.
    kinematics: ChainKinematics,
    moving_pairs: Vec<MovingPair>,
    /// Pairs of a moving geom and a fixed one (index into `moving`, geom id, margin).
    fixed_pairs: Vec<(usize, usize, f64)>,
    /// Explicit pairs of two fixed geoms (MuJoCo tests those whatever the bodies): a scene
    /// where one touches makes every step detect (`always_detect`).
    fixed_explicit: Vec<(usize, usize, f64)>,
    always_detect: bool,
    /// The static body the moving chains hang from (the arm's base), and the largest reach of
    /// a chained geom from it.
    root: usize,
    max_reach: f64,
    /// Per throw: the fixed geoms' shapes where the scene put them (by geom id); the pairs whose
    /// fixed geom lies within the moving geom's reach, grouped by moving geom (`near_range`);
    /// the root's position; the leash of the free geoms (they must stay this close to the root
    /// for the kept pairs to be all); and whether no step has been measured yet.
    fixed: Vec<Option<Fixed>>,
    near_pairs: Vec<(usize, f64)>,
    near_range: Vec<std::ops::Range<usize>>,
    root_pos: [f64; 3],
    leash: f64,
    fresh: bool,
}

impl ContactGate {
    /// Every pair of geoms, one of them moving, that MuJoCo's collision filters let through:
    /// the contype/conaffinity bitmask, different weld bodies, no parent-child relation between
    /// them (unless `mjDSBL_FILTERPARENT`), not excluded; and every explicit `<pair>`. An error
    /// if the moving bodies have a joint `ChainKinematics` does not model.
    pub fn new(model: &MjModel) -> Result<Self> {
        let (weld, parent, mocap) = (model.body_weldid(), model.body_parentid(), model.body_mocapid());
        let body = model.geom_bodyid();
        let weld_of = |g: usize| weld[body[g] as usize] as usize;
        let moves = |g: usize| {
            let w = weld_of(g);
            w != 0 && mocap[w] < 0
        };
        let (contype, conaffinity, margin) = (model.geom_contype(), model.geom_conaffinity(), model.geom_margin());
        let filter_parent = model.opt().disableflags & mujoco_rs::mujoco_c::mjtDisableBit::mjDSBL_FILTERPARENT as i32 == 0;
        let excluded: Vec<(usize, usize)> =
            model.exclude_signature().iter().map(|&s| ((s >> 16) as usize, (s & 0xffff) as usize)).collect();
        let is_excluded = |a: usize, b: usize| excluded.iter().any(|&(x, y)| (x == a && y == b) || (x == b && y == a));
        let explicit: Vec<(usize, usize, f64)> = (0..model.npair() as usize)
            .map(|p| (model.pair_geom1()[p] as usize, model.pair_geom2()[p] as usize, model.pair_margin()[p]))
            .collect();
        let ngeom = model.ngeom() as usize;
        let moving_ids: Vec<usize> = (0..ngeom).filter(|&g| moves(g)).collect();
        let reach_of = |g: usize| chain_reach(model, g).map(|(root, r)| (root, r + norm(&model.geom_pos()[g]) + model.geom_rbound()[g]));
        let moving: Vec<Moving> = moving_ids
            .iter()
            .map(|&g| Moving { geom: g, margin: margin[g], reach: reach_of(g).map(|r| r.1), centre: [0.0; 3], rot: [0.0; 9], travel: 0.0, fixed_room: 0.0, fixed_measured_at: 0.0 })
            .collect();
        let (root, max_reach) = moving_ids.iter().filter_map(|&g| reach_of(g)).fold((0, 0.0), |best, r| if r.1 > best.1 { r } else { best });
        let index_of = |g: usize| moving_ids.iter().position(|&m| m == g);
        let mut moving_pairs = Vec::new();
        let mut fixed_pairs = Vec::new();
        let mut fixed_explicit = Vec::new();
        let mut push = |a: usize, b: usize, m: f64| match (index_of(a), index_of(b)) {
            (Some(a), Some(b)) => moving_pairs.push(MovingPair { a, b, margin: m, room: 0.0, measured_at: (0.0, 0.0), relative: ([0.0; 3], [0.0; 9]) }),
            (Some(i), None) => fixed_pairs.push((i, b, m)),
            (None, Some(j)) => fixed_pairs.push((j, a, m)),
            (None, None) => fixed_explicit.push((a, b, m)),
        };
        for a in 0..ngeom {
            for b in a + 1..ngeom {
                if let Some(&(_, _, m)) = explicit.iter().find(|&&(x, y, _)| (x == a && y == b) || (x == b && y == a)) {
                    push(a, b, m);
                    continue;
                }
                // Of the other pairs, MuJoCo never tests two fixed geoms (the same weld body, or
                // two bodies without degrees of freedom).
                if !(moves(a) || moves(b)) {
                    continue;
                }
                if contype[a] & conaffinity[b] == 0 && contype[b] & conaffinity[a] == 0 {
                    continue;
                }
                let (wa, wb) = (weld_of(a), weld_of(b));
                if wa == wb {
                    continue;
                }
                let weld_parent = |w: usize| weld[parent[w] as usize] as usize;
                if filter_parent && wa != 0 && wb != 0 && (wa == weld_parent(wb) || wb == weld_parent(wa)) {
                    continue;
                }
                let (ba, bb) = (body[a] as usize, body[b] as usize);
                if is_excluded(ba, bb) || is_excluded(wa, wb) {
                    continue;
                }
                push(a, b, margin[a].max(margin[b]));
            }
        }
        fixed_pairs.sort_by_key(|p| p.0);
        let fixed = vec![None; ngeom];
        let kinematics = ChainKinematics::new(model, &moving_ids)?;
        Ok(ContactGate { moving, kinematics, moving_pairs, fixed_pairs, fixed_explicit, always_detect: false, root, max_reach, fixed, near_pairs: Vec::new(), near_range: Vec::new(), root_pos: [0.0; 3], leash: 0.0, fresh: true })
    }

    /// Reads the fixed geoms where the scene has put them, mocap poses included: call after a
    /// kinematics pass of the placed scene, before the throw's first gated step.
    pub fn prepare(&mut self, data: &MjData<Box<MjModel>>) {
        let model = data.model();
        self.kinematics.read_statics(data);
        let (xpos, xmat, aabb) = (data.geom_xpos(), data.geom_xmat(), model.geom_aabb());
        let fixed_ids = self.fixed_pairs.iter().map(|p| p.1).chain(self.fixed_explicit.iter().flat_map(|p| [p.0, p.1]));
        for g in fixed_ids {
            self.fixed[g] = Some(if model.geom_type()[g] == MjtGeomBase::mjGEOM_PLANE {
                let x = &xmat[g];
                Fixed::Plane { point: xpos[g], normal: [x[2], x[5], x[8]] }
            } else {
                Fixed::Box { aabb: Aabb::of_box(&xpos[g], &xmat[g], &aabb[g]), obb: Obb::of_geom(&xpos[g], &xmat[g], &aabb[g]) }
            });
        }
        // Two fixed geoms of an explicit pair: apart by their boxes, or every step detects (a
        // plane is not proven apart from anything).
        self.always_detect = self.fixed_explicit.iter().any(|&(a, b, margin)| match (self.fixed[a], self.fixed[b]) {
            (Some(Fixed::Box { obb: x, .. }), Some(Fixed::Box { obb: y, .. })) => x.separation(&y) <= margin + SLACK,
            _ => true,
        });
        // A free geom (the held object) is leashed to the hand's reach plus its own size twice
        // over; every step checks it still is.
        self.root_pos = data.xpos()[self.root];
        let rbound = model.geom_rbound();
        let free_size = self.moving.iter().filter(|m| m.reach.is_none()).map(|m| rbound[m.geom]).fold(0.0, f64::max);
        self.leash = self.max_reach + 2.0 * free_size;
        self.near_pairs.clear();
        self.near_range.clear();
        for (i, m) in self.moving.iter().enumerate() {
            let first = self.near_pairs.len();
            for &(_, g, margin) in self.fixed_pairs.iter().filter(|p| p.0 == i) {
                let reach = m.reach.unwrap_or(self.leash) + margin.max(m.margin) + SLACK;
                let far = match self.fixed[g] {
                    Some(Fixed::Plane { point, normal }) => dot_sub(&self.root_pos, &point, &normal) > reach,
                    Some(Fixed::Box { aabb: world, .. }) => world.distance(&self.root_pos) > reach,
                    None => false,
                };
                if !far {
                    self.near_pairs.push((g, margin));
                }
            }
            self.near_range.push(first..self.near_pairs.len());
        }
        self.fresh = true;
    }

    /// Whether MuJoCo's detection could find a contact at the state of `data` (its `qpos`, as
    /// the next step starts from it): false only if every pair is proven apart. Call before
    /// every step of the throw (the budgets count the motion between consecutive calls).
    pub fn may_contact(&mut self, data: &MjData<Box<MjModel>>) -> bool {
        self.kinematics.pose(data.qpos());
        let (centre, rot) = (&self.kinematics.centre, &self.kinematics.rot);
        let model = data.model();
        // The object's size may change between throws (its variant): read radii afresh.
        let (rbound, aabb) = (model.geom_rbound(), model.geom_aabb());
        if self.always_detect {
            return true;
        }
        let fresh = std::mem::replace(&mut self.fresh, false);
        let mut off_leash = false;
        for (m, (&c, &r)) in self.moving.iter_mut().zip(centre.iter().zip(rot)) {
            if !fresh {
                m.travel += shift((&m.centre, &m.rot), (&c, &r), rbound[m.geom]);
            }
            (m.centre, m.rot) = (c, r);
            // Off the leash, the pairs left out at `prepare` may matter.
            off_leash |= m.reach.is_none() && distance(&c, &self.root_pos) + rbound[m.geom] > self.leash;
        }
        if off_leash {
            return true;
        }
        let obb = |m: &Moving| Obb::of_geom(&m.centre, &m.rot, &aabb[m.geom]);
        let mut may = false;
        for (i, m) in self.moving.iter_mut().enumerate() {
            if !fresh && m.travel - m.fixed_measured_at < m.fixed_room {
                continue;
            }
            // Measure: the smallest room to a fixed geom within reach.
            let (c, radius) = (&m.centre, rbound[m.geom]);
            let mut room = f64::INFINITY;
            for &(g, margin) in &self.near_pairs[self.near_range[i].clone()] {
                let lower = match self.fixed[g] {
                    Some(Fixed::Plane { point, normal }) => dot_sub(c, &point, &normal) - radius,
                    Some(Fixed::Box { aabb: world, obb: b }) => {
                        let sphere = world.distance(c) - radius;
                        if sphere < BOX_BELOW { sphere.max(obb(m).separation(&b)) } else { sphere }
                    }
                    None => f64::NEG_INFINITY,
                };
                room = room.min(lower - margin.max(m.margin) - SLACK);
            }
            (m.fixed_room, m.fixed_measured_at) = (room, m.travel);
            may |= room <= 0.0;
        }
        for p in self.moving_pairs.iter_mut() {
            let (a, b) = (&self.moving[p.a], &self.moving[p.b]);
            if !fresh && (a.travel - p.measured_at.0) + (b.travel - p.measured_at.1) < p.room {
                continue;
            }
            // Both may have moved far, but together: how far `a` moved in `b`'s frame.
            let relative = relative_pose(a, b);
            if !fresh && p.room > 0.0 && shift((&p.relative.0, &p.relative.1), (&relative.0, &relative.1), rbound[a.geom]) < p.room {
                continue;
            }
            let sphere = distance(&a.centre, &b.centre) - rbound[a.geom] - rbound[b.geom];
            let lower = if sphere < BOX_BELOW { sphere.max(obb(a).separation(&obb(b))) } else { sphere };
            (p.room, p.measured_at, p.relative) = (lower - p.margin.max(a.margin).max(b.margin) - SLACK, (a.travel, b.travel), relative);
            may |= p.room <= 0.0;
        }
        may
    }

    /// How many pairs the gate keeps for this throw.
    pub fn pair_count(&self) -> usize {
        self.near_pairs.len() + self.moving_pairs.len()
    }
}

/// The static body geom `g`'s chain of bodies hangs from, and a bound on how far the origin of
/// `g`'s body can be from that body's origin: each body's offset from its parent, plus twice
/// each hinge or ball joint's anchor offset (a rotation about the anchor moves the origin by at
/// most that) and each slide joint's travel. None below a free or unlimited slide joint.
fn chain_reach(model: &MjModel, g: usize) -> Option<(usize, f64)> {
    let (parent, weld) = (model.body_parentid(), model.body_weldid());
    let (jadr, jnum) = (model.body_jntadr(), model.body_jntnum());
    let mut b = model.geom_bodyid()[g] as usize;
    let mut reach = 0.0;
    while weld[b] != 0 {
        reach += norm(&model.body_pos()[b]);
        for j in jadr[b].max(0) as usize..(jadr[b].max(0) + jnum[b]) as usize {
            reach += match model.jnt_type()[j] {
                MjtJoint::mjJNT_FREE => return None,
                MjtJoint::mjJNT_SLIDE => {
                    if !model.jnt_limited()[j] {
                        return None;
                    }
                    let (r, q0) = (model.jnt_range()[j], model.qpos0()[model.jnt_qposadr()[j] as usize]);
                    (r[0] - q0).abs().max((r[1] - q0).abs())
                }
                _ => 2.0 * norm(&model.jnt_pos()[j]),
            };
        }
        b = parent[b] as usize;
    }
    Some((b, reach))
}

fn sub(a: &[f64; 3], b: &[f64; 3]) -> [f64; 3] {
    [a[0] - b[0], a[1] - b[1], a[2] - b[2]]
}

/// How far any point within `radius` of a frame's origin moves when the frame goes from pose
/// (c0, R0) to (c1, R1), rotations row-major: |c1 − c0| + radius·‖R1 − R0‖ (Frobenius, which
/// bounds the rotation's largest stretch).
fn shift((c0, r0): (&[f64; 3], &[f64; 9]), (c1, r1): (&[f64; 3], &[f64; 9]), radius: f64) -> f64 {
    distance(c0, c1) + radius * (0..9).map(|k| (r1[k] - r0[k]).powi(2)).sum::<f64>().sqrt()
}

/// Where `a` lies in `b`'s frame: its centre and rotation there (row-major), Rbᵀ(ca − cb) and
/// RbᵀRa.
fn relative_pose(a: &Moving, b: &Moving) -> ([f64; 3], [f64; 9]) {
    let (rb, ra) = (&b.rot, &a.rot);
    let d = sub(&a.centre, &b.centre);
    let centre = std::array::from_fn(|i| (0..3).map(|k| rb[3 * k + i] * d[k]).sum());
    let rot = std::array::from_fn(|n| {
        let (i, j) = (n / 3, n % 3);
        (0..3).map(|k| rb[3 * k + i] * ra[3 * k + j]).sum()
    });
    (centre, rot)
}

/// (a − b)·n.
fn dot_sub(a: &[f64; 3], b: &[f64; 3], n: &[f64; 3]) -> f64 {
    (a[0] - b[0]) * n[0] + (a[1] - b[1]) * n[1] + (a[2] - b[2]) * n[2]
}

fn norm(a: &[f64; 3]) -> f64 {
    (a[0] * a[0] + a[1] * a[1] + a[2] * a[2]).sqrt()
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A hinged rod beside two fixed boxes tied by an explicit pair, `gap` (m) apart.
    fn scene(gap: f64) -> MjData<Box<MjModel>> {
        let xml = format!(
            r#"<mujoco><worldbody>
              <geom name="a" type="box" size="0.1 0.1 0.1" pos="2 0 0"/>
              <geom name="b" type="box" size="0.1 0.1 0.1" pos="{x} 0 0"/>
              <body name="arm" pos="0 0 1"><joint type="hinge" axis="0 0 1"/>
                <geom type="capsule" fromto="0 0 0 0.5 0 0" size="0.05"/></body>
            </worldbody><contact><pair geom1="a" geom2="b"/></contact></mujoco>"#,
            x = 2.2 + gap
        );
        let model = MjModel::from_xml_string(&xml).unwrap();
        let mut data = MjData::new(Box::new(model));
        data.kinematics();
        data
    }

    /// Two fixed geoms of an explicit pair that touch make every step detect (MuJoCo tests
    /// that pair whatever the bodies); apart, the rod far from both skips detection.
    #[test]
    fn touching_fixed_geoms_of_an_explicit_pair_keep_detection_on() {
        for (gap, touching) in [(0.0, true), (0.3, false)] {
            let data = scene(gap);
            let mut gate = ContactGate::new(data.model()).unwrap();
            gate.prepare(&data);
            assert_eq!(gate.may_contact(&data), touching, "boxes {gap} m apart");
        }
    }
}
