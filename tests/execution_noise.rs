//! Execution errors (`execution`, the lab-workspace preset) act on every scene `reset` draws —
//! training and evaluation alike — repeat exactly per seed, move the release off its command by
//! the drawn offset, and stay out of the oracle's noise-free search.
mod common;
use safethrow::task::execution;
use safethrow::task::objects::ObjectKind;

const ACTION: [f64; 4] = [0.2, -0.1, 0.1, 0.0];

#[test]
fn each_scene_is_thrown_with_its_own_errors_and_repeats_them() {
    let mut env = common::env_from("configs/lab_workspace.json");
    let cfg = env.config().execution.clone();
    assert!(!cfg.is_off(), "the preset sets execution errors");
    let dt = env.config().sim.timestep;
    let mut offsets = Vec::new();
    for seed in 0..12u64 {
        env.reset(seed, ObjectKind::Milk, 0).unwrap();
        let first = env.step(&ACTION, false).unwrap();
        env.reset(seed, ObjectKind::Milk, 0).unwrap();
        let again = env.step(&ACTION, false).unwrap();
        assert_eq!(first.final_pos, again.final_pos, "seed {seed}: the same scene throws the same");
        let drawn = execution::draw(&cfg, seed);
        let late = first.release.t - first.params.release_time;
        assert!((late - drawn.release_offset).abs() <= dt, "seed {seed}: released {late} s off the command, drawn {}", drawn.release_offset);
        offsets.push(late);
        // The oracle's search throws the same scene exactly as commanded.
        let scene = env.scene().unwrap().clone();
        env.reset_to_scene(ObjectKind::Milk, scene).unwrap();
        let exact = env.step(&ACTION, false).unwrap();
        assert!((exact.release.t - exact.params.release_time).abs() <= dt, "seed {seed}: the noise-free throw releases on command");
    }
    assert!(offsets.iter().any(|&o| o > dt) && offsets.iter().any(|&o| o < -dt), "releases both early and late: {offsets:?}");
}

#[test]
fn the_errors_change_where_the_object_lands() {
    let mut noisy = common::env_from("configs/lab_workspace.json");
    let mut exact_cfg = noisy.config().clone();
    exact_cfg.execution = Default::default();
    let mut exact = safethrow::task::env::ThrowEnv::new(&exact_cfg).unwrap();
    let mut moved = Vec::new();
    for seed in 0..12u64 {
        noisy.reset(seed, ObjectKind::Milk, 0).unwrap();
        exact.reset(seed, ObjectKind::Milk, 0).unwrap();
        assert_eq!(noisy.scene().unwrap(), exact.scene().unwrap(), "the errors leave the scene's draw alone");
        let (a, b) = (noisy.step(&ACTION, false).unwrap(), exact.step(&ACTION, false).unwrap());
        moved.push((a.final_pos[0] - b.final_pos[0]).hypot(a.final_pos[1] - b.final_pos[1]));
    }
    moved.sort_by(f64::total_cmp);
    // A 5 ms release error at ~3 m/s with a grasp a few mm off moves a landing by centimetres.
    assert!(moved[6] > 0.005 && moved[11] < 0.5, "landing moved by {moved:?} m");
}

/// The search for a throw with margin never ends below the oracle's first success on its own
/// draws (that success is its first candidate), and on scenes where that success is fragile it
/// finds throws that succeed more often.
#[test]
fn the_throw_with_margin_succeeds_at_least_as_often_as_the_first_success() {
    use safethrow::experiments::oracle::{OracleSettings, solve};
    use safethrow::experiments::robust_throw::{RobustSettings, robust_action, search_score};
    let mut env = common::env_from("configs/lab_workspace.json");
    let settings = RobustSettings { population: 8, generations: 2, rethrows: 6, ..RobustSettings::default() };
    let (mut scenes, mut better) = (0, 0);
    for seed in 10_000..10_030u64 {
        env.reset(seed, ObjectKind::Milk, 3).unwrap();
        let scene = env.scene().unwrap().clone();
        let found = solve(&mut env, ObjectKind::Milk, &scene, OracleSettings { budget: 300, ..OracleSettings::default() }, seed).unwrap();
        if !found.solvable {
            continue;
        }
        let start = search_score(&mut env, ObjectKind::Milk, &scene, &found.action, settings.rethrows, seed).unwrap();
        if start.0 == settings.rethrows {
            continue;
        }
        let a = robust_action(&mut env, ObjectKind::Milk, &scene, found.action, settings, seed).unwrap();
        let end = search_score(&mut env, ObjectKind::Milk, &scene, &a, settings.rethrows, seed).unwrap();
        assert!(end >= start, "seed {seed}: the throw with margin scores {end:?}, the first success {start:?}");
        scenes += 1;
        better += usize::from(end.0 > start.0);
    }
    assert!(scenes >= 3 && better * 2 >= scenes, "more successes in {better} of {scenes} scenes with a fragile first success");
}
