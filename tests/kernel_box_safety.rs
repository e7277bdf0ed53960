//! The action box is safe by construction: for 10,000 random actions the commanded trajectory,
//! posed kinematically at sampled instants with the object in the hand, touches neither the
//! torso, the table, the right arm nor the arm itself.
mod common;
use safethrow::task::env::finger_closed;
use safethrow::task::objects::ObjectKind;

#[test]
fn ten_thousand_random_actions_stay_clear_of_the_robot_and_table() {
    stays_clear(common::env());
}

/// The lab-workspace preset's wider box (pan ±1 rad, its sweep set relative to it) too.
#[test]
fn the_lab_workspace_box_stays_clear_of_the_robot_and_table() {
    stays_clear(common::env_from("configs/lab_workspace.json"));
}

fn stays_clear(mut env: safethrow::task::env::ThrowEnv) {
    let kernel = env.kernel().clone();
    let action_box = env.action_box().clone();
    let mut rng = common::rng(11);
    for object in [ObjectKind::Milk, ObjectKind::Sneaker] {
        let finger = finger_closed(object);
        let sim = env.sim(object).unwrap();
        let actions = if object == ObjectKind::Milk { 10_000 } else { 2_000 };
        for n in 0..actions {
            let a = common::random_action(&mut rng);
            let p = action_box.params(&a).unwrap();
            for i in 0..=12 {
                let t = p.duration * i as f64 / 12.0;
                let (q, _) = kernel.setpoint(&p, t);
                if let Some((g1, g2)) = sim.kinematic_collision(&q, finger) {
                    panic!("{object} action #{n} {a:?} at t = {t:.3} s: {g1} touches {g2}");
                }
            }
        }
    }
}

#[test]
fn the_kinematic_check_sees_a_pose_that_hits_the_robot() {
    // Arm stretched sideways across the torso at shoulder height: it passes through the head.
    let mut env = common::env();
    let sim = env.sim(ObjectKind::Milk).unwrap();
    let w = -std::f64::consts::FRAC_PI_2;
    let across = [w, 0.0, 0.0, w, w, w];
    let hit = sim.kinematic_collision(&across, finger_closed(ObjectKind::Milk));
    assert!(hit.is_some(), "no contact found for a pose through the head");
    let demo_start = env.kernel().start_pose(&env.kernel().demo);
    let sim = env.sim(ObjectKind::Milk).unwrap();
    assert_eq!(sim.kinematic_collision(&demo_start, finger_closed(ObjectKind::Milk)), None);
}
