//! The real robot's error sources, applied per episode when the config's `perturb` section sets
//! them (the paper's Table II in simulation): the camera's depth noise on where the policy sees
//! the basket and the obstacles (the physics keeps the true scene), the gripper's release
//! latency, and the object's pose in the gripper. Each level comes from a cited source (`configs/perturb/README.md`), never from
//! matching the paper. Everything is drawn from the scene's seed, so a perturbed evaluation is
//! as reproducible as a plain one.
use super::scene::Scene;
use crate::config::PerturbConfig;
use crate::learning::noise::standard_normal;
use crate::sim::GraspOffset;
use rand::{Rng, SeedableRng};

/// Keeps the perturbation's stream apart from the scene's own draws.
const SALT: u64 = 0x0070_6572_7475_7262;


/// What one episode's perturbation drew besides the observed scene.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Drawn {
    /// Release latency (s).
    pub release_delay: f64,
    pub grasp: GraspOffset,
}

/// Draws one episode's perturbation: writes the scene as the camera reports it into `observed`
/// and returns the latency and the grasp's offset. Each source draws after the ones before it,
/// so adding one leaves the others' draws as they were.
pub fn draw(cfg: &PerturbConfig, seed: u64, scene: &Scene, observed: &mut Scene) -> Drawn {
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
    let release_delay = cfg.release_delay + cfg.release_jitter * rng.r#gen::<f64>();
    let mut grasp = GraspOffset::NONE;
    if cfg.grasp_shift_sd > 0.0 || cfg.grasp_tilt_sd_deg > 0.0 {
        // Gripper frame: y closes the fingers (they centre the object there), z approaches.
        grasp.shift = [cfg.grasp_shift_sd * standard_normal(&mut rng), 0.0, cfg.grasp_shift_sd * standard_normal(&mut rng)];
        grasp.tilt = cfg.grasp_tilt_sd_deg.to_radians() * standard_normal(&mut rng);
    }
    Drawn { release_delay, grasp }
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
        let drawn = draw(&PerturbConfig::default(), 3, &scene(), &mut seen);
        assert_eq!(seen, scene());
        assert_eq!(drawn, Drawn { release_delay: 0.0, grasp: GraspOffset::NONE });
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
        let delays: Vec<f64> = (0..500).map(|s| draw(&cfg, s, &scene(), &mut seen).release_delay).collect();
        assert!(delays.iter().all(|d| (0.02..=0.03).contains(d)));
        assert!(delays.iter().cloned().fold(f64::INFINITY, f64::min) < 0.0205 && delays.iter().cloned().fold(0.0, f64::max) > 0.0295);
        assert_eq!(draw(&cfg, 7, &scene(), &mut seen).release_delay, delays[7]);
    }

    #[test]
    fn grasp_offsets_have_the_stated_spread_and_leave_the_other_draws() {
        let base = PerturbConfig { depth_noise_per_m2: 0.0016, release_delay: 0.02, release_jitter: 0.01, ..Default::default() };
        let cfg = PerturbConfig { grasp_shift_sd: 0.004, grasp_tilt_sd_deg: 3.0, ..base.clone() };
        let (mut seen, mut seen_base) = (Scene::empty(), Scene::empty());
        let (mut sx, mut sz, mut st, n) = (0.0, 0.0, 0.0, 4000);
        for seed in 0..n {
            let d = draw(&cfg, seed, &scene(), &mut seen);
            let b = draw(&base, seed, &scene(), &mut seen_base);
            assert_eq!((d.release_delay, &seen), (b.release_delay, &seen_base), "seed {seed}: camera and latency draws unchanged");
            assert_eq!(d.grasp.shift[1], 0.0, "the fingers centre the object along their closing axis");
            sx += d.grasp.shift[0].powi(2);
            sz += d.grasp.shift[2].powi(2);
            st += d.grasp.tilt.powi(2);
        }
        let rms = |s: f64| (s / n as f64).sqrt();
        assert!((rms(sx) / 0.004 - 1.0).abs() < 0.05 && (rms(sz) / 0.004 - 1.0).abs() < 0.05, "{} {}", rms(sx), rms(sz));
        assert!((rms(st) / 3f64.to_radians() - 1.0).abs() < 0.05, "{}", rms(st));
    }
}
