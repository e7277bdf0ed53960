//! Training-time object randomization: the object's size, friction and mass really change in the
//! physics, evaluations (randomization off) throw the object as modelled bit for bit, and the
//! policy's observation is not told.
use safethrow::config::{Config, ObjectRandomization};
use safethrow::sim::{ObjectVariant, Simulator};
use safethrow::task::env::ThrowEnv;
use safethrow::task::objects::ObjectKind;
use std::path::Path;

fn milk() -> Simulator {
    Simulator::load(&Path::new(env!("CARGO_MANIFEST_DIR")).join("mjcf/throw_milk.xml"), 0.002, 1.0).unwrap()
}

fn variant(mass_scale: f64, size_scale: f64, friction_scale: f64) -> ObjectVariant {
    ObjectVariant { mass_scale, size_scale, com_shift: [0.0; 3], friction_scale }
}

/// The milk box lying on the floor (its long x axis horizontal) after `seconds`, started at
/// `height` with horizontal speed `vx`: where it ends up.
fn settle(sim: &mut Simulator, height: f64, vx: f64, seconds: f64) -> [f64; 3] {
    sim.reset();
    sim.park_basket();
    sim.park_all_obstacles();
    sim.set_object_free([2.0, -1.5, height], [1.0, 0.0, 0.0, 0.0], [vx, 0.0, 0.0]);
    for _ in 0..(seconds / sim.timestep()) as usize {
        sim.step();
    }
    sim.object_pos()
}

#[test]
fn size_and_friction_change_the_physics_and_nominal_restores_it() {
    let mut sim = milk();
    // Box half-height 0.0325 m: it rests with its centre there, scaled.
    let z = settle(&mut sim, 0.1, 0.0, 1.0)[2];
    assert!((z - 0.0325).abs() < 0.002, "rests at {z}");
    sim.set_object_variant(&variant(1.0, 1.2, 1.0)).unwrap();
    let z_big = settle(&mut sim, 0.1, 0.0, 1.0)[2];
    assert!((z_big - 0.0325 * 1.2).abs() < 0.002, "the 1.2x box rests at {z_big}");
    // Sliding at 1.5 m/s: half the friction slides about twice as far.
    sim.set_object_variant(&ObjectVariant::NOMINAL).unwrap();
    let x0 = settle(&mut sim, 0.0326, 1.5, 1.5)[0] - 2.0;
    sim.set_object_variant(&variant(1.0, 1.0, 0.5)).unwrap();
    let x_slippery = settle(&mut sim, 0.0326, 1.5, 1.5)[0] - 2.0;
    assert!(x_slippery > 1.6 * x0, "slid {x_slippery} m with half the friction, {x0} m as modelled");
    // Back to the model: bit for bit what a freshly loaded one does.
    sim.set_object_variant(&ObjectVariant::NOMINAL).unwrap();
    assert_eq!(settle(&mut sim, 0.0326, 1.5, 1.5), settle(&mut milk(), 0.0326, 1.5, 1.5));
}

fn randomized() -> Config {
    Config {
        object_randomization: Some(ObjectRandomization { mass: [0.3, 2.0], size: [0.85, 1.15], com_shift: 0.02, friction: [0.6, 1.4] }),
        ..Config::default()
    }
}

#[test]
fn training_draws_a_new_object_and_evaluation_throws_the_model() {
    let a = [0.1, -0.2, 0.0, 0.3];
    let mut plain = ThrowEnv::new(&Config::default()).unwrap();
    let mut train = ThrowEnv::new(&randomized()).unwrap();
    train.randomize_object(true);
    let mut moved = 0;
    for seed in 0..8 {
        plain.reset(seed, ObjectKind::Milk, 0).unwrap();
        train.reset(seed, ObjectKind::Milk, 0).unwrap();
        assert_eq!(plain.epr().unwrap(), train.epr().unwrap(), "the policy is not told");
        let (p, t) = (plain.step(&a, false).unwrap(), train.step(&a, false).unwrap());
        assert!(t.valid, "seed {seed}: {}", t.end);
        moved += usize::from(p.final_pos != t.final_pos);
        // A heavier object loads the arm more during the same swing.
        assert!(t.peak_torque_fraction > 0.0);
    }
    assert!(moved >= 7, "only {moved} of 8 randomized throws landed elsewhere");
    // Randomization off (what evaluations do), the same environment throws as modelled.
    train.randomize_object(false);
    for seed in 0..3 {
        plain.reset(seed, ObjectKind::Milk, 0).unwrap();
        train.reset(seed, ObjectKind::Milk, 0).unwrap();
        assert_eq!(plain.step(&a, false).unwrap().final_pos, train.step(&a, false).unwrap().final_pos, "seed {seed}");
    }
}

#[test]
fn a_heavier_object_needs_more_torque() {
    let a = [0.0; 4];
    let torque = |mass: f64| {
        let cfg = Config { object_randomization: Some(ObjectRandomization { mass: [mass, mass], size: [1.0, 1.0], com_shift: 0.0, friction: [1.0, 1.0] }), ..Config::default() };
        let mut env = ThrowEnv::new(&cfg).unwrap();
        env.randomize_object(true);
        env.reset(5, ObjectKind::Milk, 0).unwrap();
        env.step(&a, false).unwrap().peak_torque_fraction
    };
    let (light, heavy) = (torque(0.5), torque(2.0));
    assert!(heavy > light * 1.05, "peak torque fraction {heavy} at 2x the mass, {light} at 0.5x");
}

#[test]
fn bad_ranges_are_named() {
    let mut cfg = randomized();
    cfg.object_randomization.as_mut().unwrap().size = [0.5, 1.0];
    let err = cfg.validate().unwrap_err().to_string();
    assert!(err.contains("object_randomization.size"), "{err}");
}
