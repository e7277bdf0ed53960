//! Every scene/object combination loads and steps under the kernel with no MuJoCo warning.
mod common;
use mujoco_rs::prelude::*;
use safethrow::task::objects::ObjectKind;

#[test]
fn every_scene_rests_at_its_home_keyframe() {
    let files = ["scene.xml", "throw_milk.xml", "throw_banana.xml", "throw_coke_can.xml", "throw_sneaker.xml"];
    for file in files {
        let model = MjModel::from_xml(format!("mjcf/{file}")).unwrap();
        let mut data = MjData::new(&model);
        data.reset_keyframe(0).unwrap();
        let q0 = data.qpos().to_vec();
        for _ in 0..500 {
            data.step();
        }
        assert!(data.warning().iter().all(|w| w.number == 0), "{file}: MuJoCo warned");
        // Arm and fingers (the first 8 coordinates) hold; a held object sags a few mm at most.
        let drift = q0.iter().zip(data.qpos()).map(|(a, b)| (a - b).abs()).fold(0.0, f64::max);
        assert!(drift < 0.01, "{file}: home keyframe drifts by {drift} in 1 s");
    }
}

#[test]
fn every_object_throws_without_warnings() {
    let mut env = common::env();
    let mut rng = common::rng(3);
    for object in ObjectKind::ALL {
        for (i, k) in [0usize, 1, 3, 5].into_iter().enumerate() {
            env.reset(40 + i as u64, object, k).unwrap();
            for a in [[0.0; 4], common::random_action(&mut rng), common::random_action(&mut rng)] {
                let o = env.step(&a, false).unwrap();
                assert!(o.valid && o.warnings == 0, "{object} with {k} obstacles, action {a:?}: {} warnings", o.warnings);
                assert!(o.release.t > 0.0 && o.release.t < o.params.duration);
                // The position servos track the kernel closely (1.6° at the box's corners).
                assert!(o.max_tracking_error < 0.05, "{object} {a:?}: tracking error {} rad", o.max_tracking_error);
            }
        }
    }
}

#[test]
fn the_demonstration_lands_somewhere_in_front() {
    let mut env = common::env();
    env.reset(0, ObjectKind::Milk, 0).unwrap();
    let o = env.step(&[0.0; 4], false).unwrap();
    assert!(o.landing[0] > 0.9 && o.landing[0] < 2.2, "landing {:?}", o.landing);
    // Released at speed, forward and upward, from the hand.
    assert!(o.release.vel[0] > 1.0 && o.release.vel[2] > 0.0, "release {:?}", o.release);
}
