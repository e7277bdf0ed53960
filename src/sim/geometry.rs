//! Conservative distances for the fast path's checks: points, spheres and boxes, each in closed
//! form. A check that uses them may say "may touch" where nothing touches, never the other way
//! round.

/// A ball that holds a geom of the arm, and how far joint errors can move it (see
/// `Simulator::arm_spheres`).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Sphere {
    pub centre: [f64; 3],
    pub radius: f64,
    /// The centre's distance from each arm joint's anchor (m): errors of e_k rad move it at most
    /// Σ e_k·lever_k.
    pub levers: [f64; 6],
    /// The geom rides on a finger (which also slides).
    pub finger: bool,
    /// The geom's own bounding box there.
    pub obb: Obb,
}

/// An oriented box: its centre, its axes (unit columns) and half-sizes along them.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Obb {
    pub centre: [f64; 3],
    pub axes: [[f64; 3]; 3],
    pub half: [f64; 3],
}

fn dot(a: &[f64; 3], b: &[f64; 3]) -> f64 {
    a[0] * b[0] + a[1] * b[1] + a[2] * b[2]
}

/// Distance between two points.
pub(super) fn distance(a: &[f64; 3], b: &[f64; 3]) -> f64 {
    ((a[0] - b[0]).powi(2) + (a[1] - b[1]).powi(2) + (a[2] - b[2]).powi(2)).sqrt()
}

fn cross(a: &[f64; 3], b: &[f64; 3]) -> [f64; 3] {
    [a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0]]
}

impl Obb {
    /// A geom's box from MuJoCo's pose (`geom_xpos`, `geom_xmat`) and its `geom_aabb` (centre
    /// offset and half-sizes in the geom's frame): exact for a box, bounding for other primitives.
    pub fn of_geom(xpos: &[f64; 3], xmat: &[f64; 9], aabb: &[f64; 6]) -> Obb {
        let axes = std::array::from_fn(|k| [xmat[k], xmat[3 + k], xmat[6 + k]]);
        let centre = std::array::from_fn(|i| xpos[i] + (0..3).map(|k| xmat[3 * i + k] * aabb[k]).sum::<f64>());
        Obb { centre, axes, half: [aabb[3], aabb[4], aabb[5]] }
    }

    /// Distance from point `p` to the box (0 inside).
    pub fn distance(&self, p: &[f64; 3]) -> f64 {
        let d = [p[0] - self.centre[0], p[1] - self.centre[1], p[2] - self.centre[2]];
        (0..3).map(|k| (dot(&d, &self.axes[k]).abs() - self.half[k]).max(0.0).powi(2)).sum::<f64>().sqrt()
    }

    /// Whether the two boxes lie more than `gap` apart along some axis of the separating-axis
    /// test (their 6 face normals and 9 edge crossings): then no point of one comes within
    /// `gap` of the other. False may also mean "apart, but not along one of these axes".
    pub fn apart(&self, other: &Obb, gap: f64) -> bool {
        self.separation(other) > gap
    }

    /// The widest gap between the boxes along an axis of the separating-axis test: a lower
    /// bound on their distance when positive (negative: no such axis separates them).
    pub fn separation(&self, other: &Obb) -> f64 {
        let d = [other.centre[0] - self.centre[0], other.centre[1] - self.centre[1], other.centre[2] - self.centre[2]];
        let reach = |b: &Obb, axis: &[f64; 3]| (0..3).map(|k| b.half[k] * dot(&b.axes[k], axis).abs()).sum::<f64>();
        let gap_along = |axis: [f64; 3]| {
            let n = dot(&axis, &axis).sqrt();
            if n < 1e-9 {
                return f64::NEG_INFINITY; // parallel edges: the face normals decide
            }
            let axis = axis.map(|x| x / n);
            dot(&d, &axis).abs() - reach(self, &axis) - reach(other, &axis)
        };
        let faces = self.axes.iter().chain(other.axes.iter()).map(|a| gap_along(*a));
        let edges = self.axes.iter().flat_map(|a| other.axes.iter().map(move |b| cross(a, b))).map(gap_along);
        faces.chain(edges).fold(f64::NEG_INFINITY, f64::max)
    }
}

/// A box fixed in the world, as its axis-aligned bounds (min, max).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Aabb {
    pub min: [f64; 3],
    pub max: [f64; 3],
}

impl Aabb {
    /// The world-axis bounds of a geom's box: its pose (`geom_xpos`, row-major `geom_xmat`) and
    /// MuJoCo's `geom_aabb` in its own frame (centre offset, then half-sizes).
    pub fn of_box(centre: &[f64; 3], xmat: &[f64; 9], aabb: &[f64; 6]) -> Aabb {
        let mut min = [0.0; 3];
        let mut max = [0.0; 3];
        for i in 0..3 {
            // Row i of xmat maps the local frame onto world axis i.
            let c = centre[i] + (0..3).map(|k| xmat[3 * i + k] * aabb[k]).sum::<f64>();
            let h: f64 = (0..3).map(|k| xmat[3 * i + k].abs() * aabb[3 + k]).sum();
            min[i] = c - h;
            max[i] = c + h;
        }
        Aabb { min, max }
    }

    pub fn distance(&self, p: &[f64; 3]) -> f64 {
        let mut sq = 0.0;
        for k in 0..3 {
            let out = (self.min[k] - p[k]).max(p[k] - self.max[k]).max(0.0);
            sq += out * out;
        }
        sq.sqrt()
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    const I: [f64; 9] = [1.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 1.0];

    #[test]
    fn boxes_are_apart_only_beyond_the_gap() {
        let a = Obb { centre: [0.0; 3], axes: [[1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]], half: [0.5; 3] };
        let mut b = a;
        b.centre = [1.2, 0.0, 0.0];
        assert!(a.apart(&b, 0.1) && !a.apart(&b, 0.3));
        // Turned 45° about z, the second box reaches 0.5·√2 ≈ 0.707 towards the first: at 1.3
        // they are 0.093 apart.
        let h = std::f64::consts::FRAC_1_SQRT_2;
        b.axes = [[h, h, 0.0], [-h, h, 0.0], [0.0, 0.0, 1.0]];
        b.centre = [1.3, 0.0, 0.0];
        assert!(a.apart(&b, 0.05) && !a.apart(&b, 0.15));
        b.centre = [1.15, 0.0, 0.0];
        assert!(!a.apart(&b, 0.0));
        assert!((a.distance(&[0.0, 0.0, 2.0]) - 1.5).abs() < 1e-12);
    }

    #[test]
    fn a_point_beside_a_turned_box_is_as_far_as_geometry_says() {
        // A 2 x 1 x 1 box (half-sizes 1, 0.5, 0.5) turned 90° about z: its long axis lies along y.
        let rz = [0.0, -1.0, 0.0, 1.0, 0.0, 0.0, 0.0, 0.0, 1.0];
        let aabb = [0.0, 0.0, 0.0, 1.0, 0.5, 0.5];
        let obb = Obb::of_geom(&[0.0; 3], &rz, &aabb);
        assert!((obb.distance(&[2.0, 0.0, 0.0]) - 1.5).abs() < 1e-12);
        assert!((obb.distance(&[0.0, 2.0, 0.0]) - 1.0).abs() < 1e-12);
        assert_eq!(obb.distance(&[0.1, 0.9, 0.0]), 0.0);
        let world = Aabb::of_box(&[0.0; 3], &rz, &aabb);
        assert_eq!(world, Aabb { min: [-0.5, -1.0, -0.5], max: [0.5, 1.0, 0.5] });
        assert!((Aabb::of_box(&[1.0, 0.0, 0.0], &I, &aabb).distance(&[0.0, 0.0, 2.0]) - 1.5).abs() < 1e-12);
    }
}
