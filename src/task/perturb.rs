//! The real robot's error sources, applied per episode when the config's `perturb` section sets
//! them (the paper's Table II in simulation): the camera's depth noise on where the policy sees
//! the basket and the obstacles (the physics keeps the true scene), and the gripper's release
//! latency. Each level comes from a cited source (`configs/perturb/README.md`), never from
//! matching the paper. Everything is drawn from the scene's seed, so a perturbed evaluation is
//! as reproducible as a plain one.
use super::scene::Scene;
use crate::config::PerturbConfig;
use rand::{Rng, SeedableRng};

/// Keeps the perturbation's stream apart from the scene's own draws.
const SALT: u64 = 0x7065_7274_7572_62;

/// Standard normal draw (Box–Muller); u1 in (0, 1] keeps the log finite.
pub fn standard_normal(rng: &mut impl Rng) -> f64 {
    let u1 = 1.0 - rng.r#gen::<f64>();
    let u2 = rng.r#gen::<f64>();
    (-2.0 * u1.ln()).sqrt() * (std::f64::consts::TAU * u2).cos()
}

/// What one episode's perturbation drew: the scene as the camera reports it and the release
/// latency (s).
pub fn draw(cfg: &PerturbConfig, seed: u64, scene: &Scene, observed: &mut Scene) -> f64 {
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(seed ^ SALT);
    // Copy in place: a reset allocates nothing once the scene holds every slot.
    observed.basket = scene.basket;
    observed.basket_scale = scene.basket_scale;
    observed.obstacles.clear();
    observed.obstacles.extend_from_slice(&scene.obstacles);
    if cfg.depth_noise_per_m2 > 0.0 {
        observed.basket = seen_at(cfg, observed.basket, &mut rng);
        for o in &mut observed.obstacles {
            o.centre = seen_at(cfg, o.centre, &mut rng);
        }
    }
    cfg.release_delay + cfg.release_jitter * rng.r#gen::<f64>()
}

/// A point as a depth camera locates it: displaced along the line of sight by a Gaussian error
/// of standard deviation k·r² (the structured-light error model), then put back on its known
/// height (basket and obstacles stand on the floor, so only where they stand is uncertain).
fn seen_at(cfg: &PerturbConfig, p: [f64; 3], rng: &mut impl Rng) -> [f64; 3] {
    let ray: [f64; 3] = std::array::from_fn(|i| p[i] - cfg.camera[i]);
    let r = ray.iter().map(|x| x * x).sum::<f64>().sqrt();
    if r < 1e-9 {
        return p;
    }
    let e = cfg.depth_noise_per_m2 * r * r * standard_normal(rng);
    [p[0] + ray[0] / r * e, p[1] + ray[1] / r * e, p[2]]
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::task::scene::Obstacle;

    fn scene() -> Scene {
        Scene::new([1.7, 0.4, 0.0], vec![Obstacle { centre: [1.2, 0.0, 0.35], half_size: [0.2, 0.2, 0.35] }])
    }

    #[test]
    fn off_by_default_sees_the_true_scene() {
        let mut seen = Scene::empty();
        let delay = draw(&PerturbConfig::default(), 3, &scene(), &mut seen);
        assert_eq!(seen, scene());
        assert_eq!(delay, 0.0);
    }

    #[test]
    fn depth_noise_has_the_stated_spread_along_the_line_of_sight() {
        let cfg = PerturbConfig { depth_noise_per_m2: 0.002, ..Default::default() };
        let truth = scene();
        let r = truth.basket.iter().zip(cfg.camera).map(|(p, c)| (p - c).powi(2)).sum::<f64>().sqrt();
        let (mut sum2, n) = (0.0, 4000);
        let mut seen = Scene::empty();
        for seed in 0..n {
            draw(&cfg, seed, &truth, &mut seen);
            let d = [seen.basket[0] - truth.basket[0], seen.basket[1] - truth.basket[1]];
            assert_eq!(seen.basket[2], truth.basket[2], "heights stay known");
            assert_eq!(seen.obstacles[0].half_size, truth.obstacles[0].half_size);
            // Along the camera's horizontal bearing: the cross product with it vanishes.
            let bearing = [truth.basket[0] - cfg.camera[0], truth.basket[1] - cfg.camera[1]];
            assert!((d[0] * bearing[1] - d[1] * bearing[0]).abs() < 1e-12);
            sum2 += d[0] * d[0] + d[1] * d[1];
        }
        // Horizontal part of an error of σ = k r² along the ray.
        let horizontal = ((truth.basket[0] - cfg.camera[0]).powi(2) + (truth.basket[1] - cfg.camera[1]).powi(2)).sqrt() / r;
        let expected = cfg.depth_noise_per_m2 * r * r * horizontal;
        let measured = (sum2 / n as f64).sqrt();
        assert!((measured / expected - 1.0).abs() < 0.05, "spread {measured} vs {expected}");
    }

    #[test]
    fn release_latency_lies_in_its_window_and_follows_the_seed() {
        let cfg = PerturbConfig { release_delay: 0.02, release_jitter: 0.01, ..Default::default() };
        let mut seen = Scene::empty();
        let delays: Vec<f64> = (0..500).map(|s| draw(&cfg, s, &scene(), &mut seen)).collect();
        assert!(delays.iter().all(|d| (0.02..=0.03).contains(d)));
        assert!(delays.iter().cloned().fold(f64::INFINITY, f64::min) < 0.0205 && delays.iter().cloned().fold(0.0, f64::max) > 0.0295);
        assert_eq!(draw(&cfg, 7, &scene(), &mut seen), delays[7]);
    }
}
