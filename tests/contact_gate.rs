//! The contact gate (`sim.contact_gate`, on the fast path): the full model's steps skip contact
//! detection only where it would find nothing, so a throw is the same bit for bit with the gate
//! and without it, and a scene where the arm or the held object meets something during the
//! swing still sees the contact.
mod common;
use safethrow::config::Config;
use safethrow::task::env::ThrowEnv;
use safethrow::task::objects::ObjectKind;
use safethrow::task::outcome::ThrowOutcome;
use safethrow::task::scene::{Obstacle, Scene};

/// The fast path with the gate and without it.
fn envs() -> (ThrowEnv, ThrowEnv) {
    let gated = Config::default();
    assert!(gated.sim.fast_path && gated.sim.contact_gate, "the defaults gate");
    let mut plain = Config::default();
    plain.sim.contact_gate = false;
    (ThrowEnv::new(&plain).unwrap(), ThrowEnv::new(&gated).unwrap())
}

fn same_bits(x: &ThrowOutcome, y: &ThrowOutcome, what: &str) {
    assert_eq!(x.final_pos.map(f64::to_bits), y.final_pos.map(f64::to_bits), "{what}: final position");
    assert_eq!(x.reward.to_bits(), y.reward.to_bits(), "{what}: reward");
    assert_eq!((x.success, x.collision, x.landed, x.end, x.steps, x.full_steps, x.impact), (y.success, y.collision, y.landed, y.end, y.steps, y.full_steps, y.impact), "{what}");
    assert_eq!(x.max_tracking_error.to_bits(), y.max_tracking_error.to_bits(), "{what}: tracking");
}

/// Random throws of every object at 0, 3 and 5 obstacles: identical to the last bit, and the
/// gate skipped detection on most of the full model's steps (else the check would be empty).
#[test]
fn the_gate_changes_no_bit_of_a_throw() {
    let (mut plain, mut gated) = envs();
    let mut rng = common::rng(21);
    let (mut skipped, mut full) = (0, 0);
    for object in ObjectKind::ALL {
        for obstacles in [0, 3, 5] {
            for i in 0..25u64 {
                let a = common::random_action(&mut rng);
                let seed = 31_000 + 100 * obstacles as u64 + i;
                plain.reset(seed, object, obstacles).unwrap();
                gated.reset(seed, object, obstacles).unwrap();
                let (x, y) = (plain.step(&a, false).unwrap(), gated.step(&a, false).unwrap());
                same_bits(&x, &y, &format!("{object} at {obstacles} obstacles, scene {seed}"));
                assert_eq!(x.skipped_detections, 0, "without the gate every step detects");
                skipped += y.skipped_detections;
                full += y.full_steps;
            }
        }
    }
    assert!(skipped * 2 > full, "the gate skipped detection on only {skipped} of {full} full-model steps");
}

/// An obstacle where the hand passes in the middle of the swing, long before the release: the
/// arm runs into it in the full simulation, and with the gate it must too, step for step.
#[test]
fn an_obstacle_in_the_swing_is_met_with_the_gate_on() {
    let (mut plain, mut gated) = envs();
    let mut rng = common::rng(22);
    let mut hits = 0;
    for i in 0..5u64 {
        let a = common::random_action(&mut rng);
        plain.reset(9100 + i, ObjectKind::Milk, 0).unwrap();
        let basket = plain.scene().unwrap().basket;
        let hand = common::hand_at(&mut plain, ObjectKind::Milk, &a, |p| 0.5 * p.release_time);
        let scene = Scene::new(basket, vec![Obstacle { centre: [hand[0] + 0.06, hand[1], hand[2]], half_size: [0.04, 0.04, 0.04] }]);
        plain.reset_to_scene(ObjectKind::Milk, scene.clone()).unwrap();
        gated.reset_to_scene(ObjectKind::Milk, scene).unwrap();
        let (x, y) = (plain.step(&a, false).unwrap(), gated.step(&a, false).unwrap());
        same_bits(&x, &y, &format!("throw {i}"));
        hits += (x.collision && x.first_obstacle_contact.is_none()) as usize;
    }
    assert!(hits >= 3, "only {hits} arm hits in 5 throws: the box is not in the swing's way");
}
