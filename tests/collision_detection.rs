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
    env.reset_to_scene(ObjectKind::Milk, Scene { basket, obstacles: vec![wall] }).unwrap();
    let hit = env.step(&[0.0; 4], false).unwrap();
    assert!(hit.collision && hit.reward == 0.0 && !hit.success, "{hit:?}");
    let far = Obstacle { centre: [2.2, -0.4, 0.6], half_size: [0.1, 0.1, 0.6] };
    env.reset_to_scene(ObjectKind::Milk, Scene { basket, obstacles: vec![far] }).unwrap();
    let clear = env.step(&[0.0; 4], false).unwrap();
    assert!(!clear.collision, "{clear:?}");
    assert_eq!(clear.landed, free.landed);
}
