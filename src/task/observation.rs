//! Observations of one scene, both from the same state (robot base frame: x forward, y left, z up).
//!
//! EPR (explicit pose representation), as the paper: the kernel block (j_i, j_f, t_r, θ of the
//! demonstration), object position, basket position, (d, d_x, d_y) object → basket: 13 values;
//! then per obstacle, ordered by d from the robot base, its centre (x, y, z) and (d, d_x, d_y)
//! from the base: 13 + 6K. With random obstacle sizes each obstacle also carries its half-size
//! (13 + 9K), a documented deviation that keeps the EPR-vs-PFR comparison fair.
//!
//! PFR (potential field representation): an M×M grid over the placement region, rows along x,
//! columns along y, cell value at the cell centre c:
//!   U(c) = exp(−|c − b|² / (2 ℓ_b²)) − Σ_k a_k · w(dist(c, F_k) / R)
//! with b the basket centre, F_k obstacle k's footprint (distance 0 inside it), w(u) = (1 − u²)²
//! for u < 1 and 0 beyond (smooth, and exactly zero past the reach R, so an obstacle never shifts
//! the basket's peak), a_k = ½ + ½·h_k / h_ref (repulsion grows with height), ℓ_b =
//! `pfr.basket_length_scale` (0.25 m), R = `pfr.obstacle_reach` (0.12 m), h_ref =
//! `pfr.reference_height` (0.7 m, the default obstacle's height).
//! Its size never depends on K; the kernel block rides beside it.
use super::kernel::KernelParams;
use super::scene::Scene;
use crate::config::{PfrConfig, SceneConfig};

pub const EPR_BASE_LEN: usize = 13;

pub fn epr_len(n_obstacles: usize, with_sizes: bool) -> usize {
    EPR_BASE_LEN + n_obstacles * if with_sizes { 9 } else { 6 }
}

pub fn epr(kernel: &KernelParams, object: [f64; 3], scene: &Scene, with_sizes: bool) -> Vec<f64> {
    let mut v = Vec::with_capacity(epr_len(scene.obstacles.len(), with_sizes));
    v.extend_from_slice(&kernel.as_array());
    v.extend_from_slice(&object);
    v.extend_from_slice(&scene.basket);
    let (dx, dy) = (scene.basket[0] - object[0], scene.basket[1] - object[1]);
    v.extend_from_slice(&[dx.hypot(dy), dx, dy]);
    let mut obstacles: Vec<_> = scene.obstacles.iter().collect();
    obstacles.sort_by(|a, b| a.centre[0].hypot(a.centre[1]).total_cmp(&b.centre[0].hypot(b.centre[1])));
    for o in obstacles {
        let [x, y, z] = o.centre;
        v.extend_from_slice(&[x, y, z, x.hypot(y), x, y]);
        if with_sizes {
            v.extend_from_slice(&o.half_size);
        }
    }
    v
}

/// Centre of cell (row, col) of the M×M grid over the placement region.
pub fn cell_centre(scene_cfg: &SceneConfig, m: usize, row: usize, col: usize) -> [f64; 2] {
    let (x0, x1) = (scene_cfg.region_x[0], scene_cfg.region_x[1]);
    let (y0, y1) = (scene_cfg.region_y[0], scene_cfg.region_y[1]);
    [x0 + (row as f64 + 0.5) * (x1 - x0) / m as f64, y0 + (col as f64 + 0.5) * (y1 - y0) / m as f64]
}

/// The cell that contains a point (clamped to the grid).
pub fn cell_of(scene_cfg: &SceneConfig, m: usize, p: [f64; 2]) -> (usize, usize) {
    let frac = |v: f64, r: [f64; 2]| ((v - r[0]) / (r[1] - r[0]) * m as f64).floor().clamp(0.0, (m - 1) as f64) as usize;
    (frac(p[0], scene_cfg.region_x), frac(p[1], scene_cfg.region_y))
}

pub fn pfr(cfg: &PfrConfig, scene_cfg: &SceneConfig, scene: &Scene) -> Vec<Vec<f64>> {
    let m = cfg.grid;
    let two_lb2 = 2.0 * cfg.basket_length_scale.powi(2);
    (0..m)
        .map(|row| {
            (0..m)
                .map(|col| {
                    let [x, y] = cell_centre(scene_cfg, m, row, col);
                    let db2 = (x - scene.basket[0]).powi(2) + (y - scene.basket[1]).powi(2);
                    let mut u = (-db2 / two_lb2).exp();
                    for o in &scene.obstacles {
                        let ex = ((x - o.centre[0]).abs() - o.half_size[0]).max(0.0);
                        let ey = ((y - o.centre[1]).abs() - o.half_size[1]).max(0.0);
                        let reach = (ex * ex + ey * ey).sqrt() / cfg.obstacle_reach;
                        if reach < 1.0 {
                            let amplitude = 0.5 + 0.5 * (2.0 * o.half_size[2]) / cfg.reference_height;
                            u -= amplitude * (1.0 - reach * reach).powi(2);
                        }
                    }
                    u
                })
                .collect()
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::task::scene::{Obstacle, sample};
    use rand::SeedableRng;

    const HELD: [f64; 3] = [-0.72, 0.46, 1.63];
    const DEMO: KernelParams = KernelParams { pan_start: -0.1, pan_end: 0.1, release_time: 0.4, duration: 0.7 };

    #[test]
    fn epr_length_is_13_plus_6k() {
        for k in [0, 1, 3, 5] {
            let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(k as u64);
            let scene = sample(&SceneConfig::default(), k, HELD, &mut rng).unwrap();
            assert_eq!(epr(&DEMO, HELD, &scene, false).len(), 13 + 6 * k);
            assert_eq!(epr(&DEMO, HELD, &scene, true).len(), 13 + 9 * k);
        }
    }

    #[test]
    fn epr_orders_obstacles_by_distance_from_the_base() {
        let o = |x: f64, y: f64| Obstacle { centre: [x, y, 0.3], half_size: [0.1, 0.1, 0.3] };
        let scene = Scene::new([1.5, 0.3, 0.0], vec![o(2.0, 0.0), o(1.0, 0.2), o(1.5, -0.4)]);
        let v = epr(&DEMO, HELD, &scene, false);
        let d: Vec<f64> = (0..3).map(|k| v[13 + 6 * k + 3]).collect();
        assert!(d[0] < d[1] && d[1] < d[2], "{d:?}");
        assert!((v[10] - (1.5 - HELD[0]).hypot(0.3 - HELD[1])).abs() < 1e-12);
    }

    #[test]
    fn pfr_shape_peak_at_basket_and_negative_on_obstacles() {
        let scene_cfg = SceneConfig::default();
        for m in [10, 15, 20, 30] {
            let cfg = PfrConfig { grid: m, ..PfrConfig::default() };
            for seed in 0..50u64 {
                let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(seed);
                let scene = sample(&scene_cfg, 5, HELD, &mut rng).unwrap();
                let field = pfr(&cfg, &scene_cfg, &scene);
                assert_eq!(field.len(), m);
                assert!(field.iter().all(|r| r.len() == m));
                let (mut best, mut at) = (f64::NEG_INFINITY, (0, 0));
                for (r, row) in field.iter().enumerate() {
                    for (c, &v) in row.iter().enumerate() {
                        if v > best {
                            (best, at) = (v, (r, c));
                        }
                    }
                }
                assert_eq!(at, cell_of(&scene_cfg, m, [scene.basket[0], scene.basket[1]]), "M={m} seed={seed}");
                for o in &scene.obstacles {
                    let (r, c) = cell_of(&scene_cfg, m, [o.centre[0], o.centre[1]]);
                    assert!(field[r][c] < 0.0, "M={m} seed={seed}: {} at an obstacle", field[r][c]);
                }
            }
        }
    }
}
