//! An obstacle in the object's path is seen as a collision (and zeroes the reward); the same
//! obstacle far away is not.
mod common;
use safethrow::task::objects::ObjectKind;
use safethrow::task::scene::{Obstacle, Scene};

#[test]
fn an_obstacle_in_the_flight_path_is_a_collision() {
    let mut env = common::env();
    env.reset(0, ObjectKind::Milk, 0).unwrap();
    let basket = env.scene().unwrap().basket;
    let free = env.step(&[0.0; 4], true).unwrap();
    let trace = free.trace.unwrap();
    // Put a box where the object is halfway through its flight.
    let mid = trace[trace.len() / 4].pos;
    let wall = Obstacle { centre: mid, half_size: [0.1, 0.3, 0.1] };
    env.reset_to_scene(ObjectKind::Milk, Scene::new(basket, vec![wall])).unwrap();
    let hit = env.step(&[0.0; 4], false).unwrap();
    assert!(hit.collision && hit.reward == 0.0 && !hit.success, "{hit:?}");
    let far = Obstacle { centre: [2.2, -0.4, 0.6], half_size: [0.1, 0.1, 0.6] };
    env.reset_to_scene(ObjectKind::Milk, Scene::new(basket, vec![far])).unwrap();
    let clear = env.step(&[0.0; 4], false).unwrap();
    assert!(!clear.collision, "{clear:?}");
    assert_eq!(clear.landed, free.landed);
}

/// Resized obstacles (the random-size extension) must collide at their new size with every
/// object, including multi-geom ones, which MuJoCo tests through each body's bounding-volume tree.
#[test]
fn resized_obstacles_collide_at_their_new_size() {
    let mut env = common::env();
    for object in ObjectKind::ALL {
        env.reset(0, object, 0).unwrap();
        let basket = env.scene().unwrap().basket;
        let free = env.step(&[0.0; 4], true).unwrap();
        let trace = free.trace.unwrap();
        let mid = trace[trace.len() / 4].pos;
        // Centred 0.5 m beside the path: only a box wider than 0.5 m reaches it.
        let beside = [mid[0], mid[1] + 0.5, mid[2]];
        for (half_y, should_hit) in [(0.05, false), (0.6, true), (0.05, false)] {
            let wall = Obstacle { centre: beside, half_size: [0.1, half_y, 0.15] };
            env.reset_to_scene(object, Scene::new(basket, vec![wall])).unwrap();
            let o = env.step(&[0.0; 4], false).unwrap();
            assert_eq!(o.collision, should_hit, "{object}: obstacle half-width {half_y} m");
        }
    }
}
