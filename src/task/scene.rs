//! Random scenes: a basket placed uniformly in its region and 0–N box obstacles on the floor,
//! none overlapping another, the basket, the held object, the robot or the table.
use crate::config::SceneConfig;
use crate::sim::{BASKET_INNER_HALF_WIDTH, BASKET_WALL, OBSTACLE_SLOTS};
use anyhow::{Result, bail};
use rand::Rng;
use serde::{Deserialize, Serialize};

/// Inner half-size of the model's basket (mjcf/scene.xml): 0.45 x 0.45 x 0.25 m inside; the
/// outer half-footprint adds one wall.
pub const BASKET_INNER_HALF: [f64; 3] = [BASKET_INNER_HALF_WIDTH, BASKET_INNER_HALF_WIDTH, 0.125];
pub const BASKET_OUTER_HALF: f64 = BASKET_INNER_HALF_WIDTH + BASKET_WALL;
/// Height of the basket's inner floor (top of its 20 mm bottom plate) and rim.
pub const BASKET_FLOOR_Z: f64 = 0.02;
pub const BASKET_RIM_Z: f64 = 0.27;
/// Footprints (x_min, x_max, y_min, y_max) of what stands on the floor already: the table, the
/// torso, and the static right arm's reach (mjcf/scene.xml, mjcf/dual_ur5e.xml).
const FIXTURES: [[f64; 4]; 3] = [[0.35, 0.75, -1.0, -0.5], [-0.12, 0.12, -0.15, 0.15], [-0.1, 0.6, -0.5, -0.05]];
/// Where the throwing arm stands: the left arm's base (mjcf/dual_ur5e.xml, `left_base`).
pub const THROWING_ARM_BASE: [f64; 2] = [0.0, 0.25];
/// An obstacle "on the line" stands this far along it from the arm to the basket, within
/// ±ON_LINE_SPREAD on each axis (the predecessor paper's single-obstacle scenes).
const ON_LINE_FRACTION: f64 = 2.0 / 3.0;
const ON_LINE_SPREAD: f64 = 0.05;
/// Radius of a sphere that contains any held object around its centre (m).
const HELD_OBJECT_RADIUS: f64 = 0.16;
const TRIES_PER_OBSTACLE: usize = 1_000;
const RESTARTS: usize = 1_000;
/// Restarts after which the basket is drawn again: a scene that needed this many is no longer
/// drawn from the uniform basket distribution the policy saw.
pub const BASKET_REDRAW_EVERY: usize = 100;

#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Obstacle {
    pub centre: [f64; 3],
    pub half_size: [f64; 3],
}

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Scene {
    /// Basket position: the centre of its floor footprint, on the floor (z = 0).
    pub basket: [f64; 3],
    pub obstacles: Vec<Obstacle>,
    /// The basket's width relative to the model's 0.45 m (`scene.basket_scale`; its height stays).
    #[serde(default = "unit_scale")]
    pub basket_scale: f64,
}

fn unit_scale() -> f64 {
    1.0
}

impl Scene {
    /// A scene with no obstacles yet and room for every slot, so later draws do not allocate.
    pub fn empty() -> Scene {
        Scene { basket: [0.0; 3], obstacles: Vec::with_capacity(OBSTACLE_SLOTS), basket_scale: 1.0 }
    }

    /// A scene of the model's own basket.
    pub fn new(basket: [f64; 3], obstacles: Vec<Obstacle>) -> Scene {
        Scene { basket, obstacles, basket_scale: 1.0 }
    }

    /// The basket's inner half-size (m): its width scaled, its height as modelled.
    pub fn basket_inner_half(&self) -> [f64; 3] {
        [BASKET_INNER_HALF[0] * self.basket_scale, BASKET_INNER_HALF[1] * self.basket_scale, BASKET_INNER_HALF[2]]
    }

    /// The basket's outer half-footprint (m), walls included.
    pub fn basket_outer_half(&self) -> f64 {
        BASKET_INNER_HALF[0] * self.basket_scale + BASKET_WALL
    }

    /// True if the point lies inside the basket's inner box.
    pub fn inside_basket(&self, p: [f64; 3]) -> bool {
        let inner = self.basket_inner_half();
        (p[0] - self.basket[0]).abs() <= inner[0]
            && (p[1] - self.basket[1]).abs() <= inner[1]
            && p[2] >= BASKET_FLOOR_Z
            && p[2] <= BASKET_RIM_Z
    }

    /// True if the point lies over the basket's outer footprint.
    pub fn over_basket(&self, p: [f64; 3]) -> bool {
        let outer = self.basket_outer_half();
        (p[0] - self.basket[0]).abs() <= outer && (p[1] - self.basket[1]).abs() <= outer
    }

    /// Horizontal distance from a point to the basket centre (the paper's d_g, as in the EPR's d).
    pub fn basket_distance(&self, p: [f64; 3]) -> f64 {
        (p[0] - self.basket[0]).hypot(p[1] - self.basket[1])
    }

    /// The same basket with no obstacles.
    pub fn without_obstacles(&self) -> Scene {
        Scene { basket: self.basket, obstacles: Vec::new(), basket_scale: self.basket_scale }
    }
}

fn overlap(a: [f64; 4], b: [f64; 4], gap: f64) -> bool {
    a[0] < b[1] + gap && b[0] < a[1] + gap && a[2] < b[3] + gap && b[2] < a[3] + gap
}

fn footprint(centre: [f64; 3], half: [f64; 3]) -> [f64; 4] {
    [centre[0] - half[0], centre[0] + half[0], centre[1] - half[1], centre[1] + half[1]]
}

/// Draws a scene with `n` obstacles. `held_object` is where the object waits in the gripper.
pub fn sample(cfg: &SceneConfig, n: usize, held_object: [f64; 3], rng: &mut impl Rng) -> Result<Scene> {
    let mut scene = Scene::empty();
    sample_into(cfg, n, held_object, rng, &mut scene)?;
    Ok(scene)
}

/// As [`sample`], reusing `scene`'s storage (no allocation once it holds OBSTACLE_SLOTS).
/// Returns how many times the placement started over (0: the first try placed every obstacle).
pub fn sample_into(cfg: &SceneConfig, n: usize, held_object: [f64; 3], rng: &mut impl Rng, scene: &mut Scene) -> Result<usize> {
    if n > OBSTACLE_SLOTS {
        bail!("{n} obstacles requested but the scene has only {OBSTACLE_SLOTS} obstacle slots");
    }
    // Greedy placement can paint itself into a corner; then start the obstacles over, and now and
    // then draw the basket again too (a few basket positions leave no room for many obstacles).
    scene.basket_scale = cfg.basket_scale;
    for attempt in 0..RESTARTS {
        if attempt % BASKET_REDRAW_EVERY == 0 {
            scene.basket = [rng.gen_range(cfg.basket_x[0]..=cfg.basket_x[1]), rng.gen_range(cfg.basket_y[0]..=cfg.basket_y[1]), 0.0];
        }
        if place_obstacles(cfg, n, held_object, rng, scene) {
            return Ok(attempt);
        }
    }
    bail!("could not place {n} obstacles without overlaps in {RESTARTS} attempts: region too small")
}

fn place_obstacles(cfg: &SceneConfig, n: usize, held_object: [f64; 3], rng: &mut impl Rng, scene: &mut Scene) -> bool {
    let outer = scene.basket_outer_half();
    let basket_fp = footprint(scene.basket, [outer, outer, 0.0]);
    scene.obstacles.clear();
    // The draw is made only when the share is set, so scenes without it stay as they were.
    let mut on_line = n == 1 && cfg.on_line_share > 0.0 && rng.r#gen::<f64>() < cfg.on_line_share;
    for _ in 0..n {
        let mut placed = false;
        for _ in 0..TRIES_PER_OBSTACLE {
            let half = match cfg.random_obstacle_sizes {
                Some([lo, hi]) => std::array::from_fn(|i| rng.gen_range(lo[i]..=hi[i])),
                None => cfg.obstacle_half_size,
            };
            let (x, y) = if on_line {
                let along = |k: usize| THROWING_ARM_BASE[k] + ON_LINE_FRACTION * (scene.basket[k] - THROWING_ARM_BASE[k]);
                (along(0) + rng.gen_range(-ON_LINE_SPREAD..=ON_LINE_SPREAD), along(1) + rng.gen_range(-ON_LINE_SPREAD..=ON_LINE_SPREAD))
            } else {
                (rng.gen_range(cfg.region_x[0] + half[0]..=cfg.region_x[1] - half[0]), rng.gen_range(cfg.region_y[0] + half[1]..=cfg.region_y[1] - half[1]))
            };
            // One try on the line: where it does not fit (a near basket), the obstacle is placed
            // at random like any other.
            let was_on_line = std::mem::replace(&mut on_line, false);
            let centre = [x, y, half[2]];
            let fp = footprint(centre, half);
            let clear_of_object = {
                let d: f64 = (0..3).map(|i| ((held_object[i] - centre[i]).abs() - half[i]).max(0.0).powi(2)).sum();
                d.sqrt() > HELD_OBJECT_RADIUS
            };
            let inside_region = !was_on_line || (fp[0] >= cfg.region_x[0] && fp[1] <= cfg.region_x[1] && fp[2] >= cfg.region_y[0] && fp[3] <= cfg.region_y[1]);
            if overlap(fp, basket_fp, cfg.basket_gap)
                || FIXTURES.iter().any(|f| overlap(fp, *f, cfg.obstacle_gap))
                || scene.obstacles.iter().any(|o| overlap(fp, footprint(o.centre, o.half_size), cfg.obstacle_gap))
                || !clear_of_object
                || !inside_region
            {
                continue;
            }
            scene.obstacles.push(Obstacle { centre, half_size: half });
            placed = true;
            break;
        }
        if !placed {
            return false;
        }
    }
    true
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::SeedableRng;

    const HELD: [f64; 3] = [-0.72, 0.46, 1.63];

    #[test]
    fn no_overlaps_over_a_thousand_resets() {
        let cfg = SceneConfig::default();
        for seed in 0..1000u64 {
            let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(seed);
            let scene = sample(&cfg, 5, HELD, &mut rng).unwrap();
            let b = scene.basket;
            assert!((cfg.basket_x[0]..=cfg.basket_x[1]).contains(&b[0]) && (cfg.basket_y[0]..=cfg.basket_y[1]).contains(&b[1]));
            let basket_fp = footprint(b, [BASKET_OUTER_HALF, BASKET_OUTER_HALF, 0.0]);
            for (i, o) in scene.obstacles.iter().enumerate() {
                let fp = footprint(o.centre, o.half_size);
                assert!(!overlap(fp, basket_fp, 0.0), "seed {seed}: obstacle {i} overlaps the basket");
                for f in FIXTURES {
                    assert!(!overlap(fp, f, 0.0), "seed {seed}: obstacle {i} overlaps a fixture");
                }
                for o2 in &scene.obstacles[i + 1..] {
                    assert!(!overlap(fp, footprint(o2.centre, o2.half_size), 0.0), "seed {seed}: obstacles overlap");
                }
                assert!(fp[0] >= cfg.region_x[0] && fp[1] <= cfg.region_x[1] && fp[2] >= cfg.region_y[0] && fp[3] <= cfg.region_y[1]);
                assert_eq!(o.centre[2], o.half_size[2], "obstacles stand on the floor");
            }
        }
    }

    #[test]
    fn a_share_of_single_obstacles_stands_on_the_line_to_the_basket() {
        // configs/lab_workspace.json's regions.
        let cfg = SceneConfig { basket_x: [1.0, 2.4], basket_y: [-0.55, 1.05], region_x: [1.0, 2.6], region_y: [-0.85, 1.35], on_line_share: 0.5, ..SceneConfig::default() };
        let (mut on_line, n) = (0, 2000);
        for seed in 0..n {
            let scene = sample(&cfg, 1, HELD, &mut rand_chacha::ChaCha8Rng::seed_from_u64(seed)).unwrap();
            let o = scene.obstacles[0].centre;
            let target: [f64; 2] = std::array::from_fn(|k| THROWING_ARM_BASE[k] + ON_LINE_FRACTION * (scene.basket[k] - THROWING_ARM_BASE[k]));
            if (0..2).all(|k| (o[k] - target[k]).abs() <= ON_LINE_SPREAD) {
                on_line += 1;
            }
        }
        // Half are asked for; those whose spot overlaps a near basket fall back to random
        // placement, and a random one lands near the spot now and then.
        let share = on_line as f64 / n as f64;
        println!("one-obstacle scenes with the obstacle on the line: {share:.3}");
        assert!((0.15..=0.5).contains(&share), "share on the line {share}");
        let random = SceneConfig { on_line_share: 0.0, ..cfg };
        let near = (0..n).filter(|&seed| {
            let scene = sample(&random, 1, HELD, &mut rand_chacha::ChaCha8Rng::seed_from_u64(seed)).unwrap();
            let target: [f64; 2] = std::array::from_fn(|k| THROWING_ARM_BASE[k] + ON_LINE_FRACTION * (scene.basket[k] - THROWING_ARM_BASE[k]));
            (0..2).all(|k| (scene.obstacles[0].centre[k] - target[k]).abs() <= ON_LINE_SPREAD)
        });
        assert!(near.count() < n as usize / 50, "without the share, hardly any obstacle stands there");
    }

    #[test]
    fn more_obstacles_than_slots_is_an_error() {
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(0);
        let err = sample(&SceneConfig::default(), 9, HELD, &mut rng).unwrap_err().to_string();
        assert!(err.contains("only 8 obstacle slots"), "{err}");
    }

    #[test]
    fn same_seed_same_scene() {
        let draw = |s| sample(&SceneConfig::default(), 3, HELD, &mut rand_chacha::ChaCha8Rng::seed_from_u64(s)).unwrap();
        assert_eq!(draw(5), draw(5));
        assert_ne!(draw(5), draw(6));
    }
}
