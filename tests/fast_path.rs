//! The fast path (`sim.fast_path`) against the full simulation: the same verdicts, the object's
//! path to the millimetre, and no handoff for a throw whose arm can still reach an obstacle.
mod common;
use safethrow::config::Config;
use safethrow::task::env::ThrowEnv;
use safethrow::task::objects::ObjectKind;
use safethrow::task::scene::{Obstacle, Scene};

fn envs() -> (ThrowEnv, ThrowEnv) {
    let mut full = Config::default();
    full.sim.fast_path = false;
    let mut fast = Config::default();
    fast.sim.fast_path = true;
    (ThrowEnv::new(&full).unwrap(), ThrowEnv::new(&fast).unwrap())
}

/// Random throws at 3 obstacles: every verdict the same, the final positions of nearly all
/// within a millimetre (the object's equations are the same in both models), and most throws
/// leave the full model (or the check would be empty).
#[test]
fn the_fast_path_gives_the_full_simulations_outcomes() {
    let (mut full, mut fast) = envs();
    let mut rng = common::rng(11);
    let (mut close, mut handoffs, n) = (0, 0, 60);
    for i in 0..n {
        let a = common::random_action(&mut rng);
        full.reset(5000 + i, ObjectKind::Milk, 3).unwrap();
        fast.reset(5000 + i, ObjectKind::Milk, 3).unwrap();
        let (x, y) = (full.step(&a, false).unwrap(), fast.step(&a, false).unwrap());
        assert_eq!((x.success, x.collision, x.landed), (y.success, y.collision, y.landed), "scene {}: {} against {}", 5000 + i, x.end, y.end);
        assert_eq!(x.handoff_t, None, "the full simulation never leaves the full model");
        let d: f64 = (0..3).map(|k| (x.final_pos[k] - y.final_pos[k]).powi(2)).sum::<f64>().sqrt();
        close += (d < 1e-3) as usize;
        handoffs += y.handoff_t.is_some() as usize;
    }
    assert!(close >= n as usize * 9 / 10, "{close} of {n} final positions within 1 mm");
    assert!(handoffs >= n as usize / 3, "{handoffs} of {n} throws left the full model");
}

/// An obstacle where the hand ends its follow-through: no random throw of the default task
/// puts the arm into an obstacle after the release (none in 600 at 5 obstacles), so the test
/// builds one. The fast path must keep such a throw in the full model and see the arm's hit.
#[test]
fn an_arm_that_can_reach_an_obstacle_keeps_the_throw_in_the_full_model() {
    let (mut full, mut fast) = envs();
    let mut rng = common::rng(12);
    let mut arm_hits = 0;
    for i in 0..5u64 {
        let a = common::random_action(&mut rng);
        full.reset(9000 + i, ObjectKind::Milk, 0).unwrap();
        let basket = full.scene().unwrap().basket;
        // The hand's place at the end of the motion, as commanded.
        let hand = common::hand_at(&mut full, ObjectKind::Milk, &a, |p| p.duration);
        // A box in the hand's way there, on the side away from the robot.
        let centre = [hand[0] + 0.08, hand[1], hand[2]];
        let scene = Scene::new(basket, vec![Obstacle { centre, half_size: [0.05, 0.05, 0.05] }]);
        full.reset_to_scene(ObjectKind::Milk, scene.clone()).unwrap();
        fast.reset_to_scene(ObjectKind::Milk, scene).unwrap();
        let (x, y) = (full.step(&a, false).unwrap(), fast.step(&a, false).unwrap());
        assert_eq!(y.handoff_t, None, "throw {i}: left the full model with an obstacle beside the hand's path");
        assert_eq!((x.success, x.collision, x.landed), (y.success, y.collision, y.landed), "throw {i}");
        arm_hits += (x.collision && x.first_obstacle_contact.is_none()) as usize;
    }
    assert!(arm_hits >= 2, "only {arm_hits} of 5 arms hit the box: it is not in their way");
}

/// A throw that comes back to the full model (the commanded arm neared the object in flight)
/// goes on from the state it left, as if it never had: its outcome is the full simulation's, bit
/// for bit. About 1 in 200 random throws at 5 obstacles comes back; the test searches for some.
#[test]
fn a_throw_that_comes_back_ends_as_the_full_simulation_ends_it() {
    let (mut full, mut fast) = envs();
    let mut rng = common::rng(13);
    let mut back = 0;
    for i in 0..3000u64 {
        let a = common::random_action(&mut rng);
        fast.reset(20_000 + i, ObjectKind::Milk, 5).unwrap();
        let y = fast.step(&a, false).unwrap();
        if !y.fell_back {
            continue;
        }
        full.reset(20_000 + i, ObjectKind::Milk, 5).unwrap();
        let x = full.step(&a, false).unwrap();
        assert_eq!(x.final_pos.map(f64::to_bits), y.final_pos.map(f64::to_bits), "scene {}: final position", 20_000 + i);
        assert_eq!((x.success, x.collision, x.landed, x.end, x.steps, x.impact), (y.success, y.collision, y.landed, y.end, y.steps, y.impact), "scene {}", 20_000 + i);
        back += 1;
        if back == 3 {
            break;
        }
    }
    assert!(back >= 1, "no throw came back in 3000: the test checks nothing");
}

/// `sim.swing_timestep_factor` 2: the swing steps at twice the timestep, yet the object is let
/// go at the same instant as in the full simulation (the last 20 ms before the release step at
/// the model's timestep, on the same grid), in fewer full-model steps, and the model's own
/// timestep is back after every throw.
#[test]
fn a_coarse_swing_releases_on_the_full_simulations_grid_and_restores_the_timestep() {
    let (mut full, _) = envs();
    let mut cfg = Config::default();
    cfg.sim.swing_timestep_factor = 2;
    let mut coarse = ThrowEnv::new(&cfg).unwrap();
    let mut rng = common::rng(14);
    for i in 0..8u64 {
        let a = common::random_action(&mut rng);
        full.reset(7000 + i, ObjectKind::Milk, 0).unwrap();
        coarse.reset(7000 + i, ObjectKind::Milk, 0).unwrap();
        let (x, y) = (full.step(&a, false).unwrap(), coarse.step(&a, false).unwrap());
        assert_eq!(x.release.t, y.release.t, "throw {i}: released at another instant");
        let moved: f64 = (0..3).map(|k| (x.release.pos[k] - y.release.pos[k]).powi(2)).sum::<f64>().sqrt();
        assert!(moved < 0.01, "throw {i}: released {moved} m from the full simulation's release point");
        assert!(y.full_steps + 60 < x.full_steps, "throw {i}: {} full-model steps against {}", y.full_steps, x.full_steps);
        assert_eq!(coarse.sim(ObjectKind::Milk).unwrap().timestep(), cfg.sim.timestep, "throw {i} left its coarse timestep behind");
    }
}
