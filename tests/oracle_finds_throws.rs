//! The oracle finds a safe successful throw on a small fixed set of scenes.
mod common;
use safethrow::experiments::oracle::{OracleSettings, solve};
use safethrow::task::objects::ObjectKind;

#[test]
fn oracle_solves_fixed_scenes() {
    let mut env = common::env();
    for (seed, k) in [(0u64, 0usize), (1, 0), (2, 1), (4, 3), (8, 5)] {
        env.reset(seed, ObjectKind::Milk, k).unwrap();
        let scene = env.scene().unwrap().clone();
        let r = solve(&mut env, ObjectKind::Milk, &scene, OracleSettings::default(), seed).unwrap();
        assert!(r.solvable, "scene {seed} with {k} obstacles: best reward {} after {} throws", r.best_reward, r.throws);
        // Its action really is a safe success when replayed.
        env.reset_to_scene(ObjectKind::Milk, scene).unwrap();
        let o = env.step(&r.action, false).unwrap();
        assert!(o.success && !o.collision);
    }
}
