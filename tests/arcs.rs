//! The arc study locates an obstacle contact along the obstacle-free arc: a thin, tall obstacle
//! placed across the demonstration's arc at a chosen point of it is hit there.
use safethrow::config::Config;
use safethrow::experiments::arcs::{arc_study, throw_with_and_without};
use safethrow::task::env::ThrowEnv;
use safethrow::task::objects::ObjectKind;
use safethrow::task::scene::Obstacle;

#[test]
fn a_wall_across_the_arc_is_hit_where_it_stands() {
    let mut env = ThrowEnv::new(&Config::default()).unwrap();
    env.reset(5, ObjectKind::Milk, 0).unwrap();
    let free_scene = env.scene().unwrap().clone();
    let a = [0.0; 4];
    let free = env.step(&a, false).unwrap();
    let (r, l) = (free.release.pos, free.landing);
    for at in [0.3, 0.6, 0.9] {
        // A 4 m tall, 2 cm thick wall across the arc, `at` of the way from release to landing.
        let c = [r[0] + at * (l[0] - r[0]), r[1] + at * (l[1] - r[1]), 2.0];
        let mut scene = free_scene.clone();
        scene.obstacles = vec![Obstacle { centre: c, half_size: [0.01, 0.6, 2.0] }];
        let t = throw_with_and_without(&mut env, ObjectKind::Milk, &scene, &a).unwrap();
        let f = t.fraction.unwrap_or_else(|| panic!("the wall at {at} was not hit"));
        // The object's centre stops short of the wall by its half-length at most (0.1 m of a
        // ~1.3 m arc) and never beyond it.
        assert!(f <= at + 0.02 && f >= at - 0.12, "wall at {at} of the arc, contact at {f}");
        assert!((t.arc_length - ((l[0] - r[0]).hypot(l[1] - r[1]))).abs() < 1e-9);
    }
}

#[test]
fn the_study_counts_every_throw_once() {
    let s = arc_study(&Config::default(), ObjectKind::Milk, 3, 24, 50_000, 2).unwrap();
    assert!(s.object_hits + s.arm_only_hits <= 24);
    assert!(s.object_hits > 0, "no throw of 24 touched an obstacle: {s:?}");
    let f = s.contact_fraction_p10_p25_p50_p75_p90;
    assert!(f.windows(2).all(|w| w[0] <= w[1]) && f[0] >= 0.0, "{f:?}");
    assert!((0.0..=1.0).contains(&s.share_before_early));
}

/// The shipped task (underarm demonstration, 0.7 m obstacles): arcs rise from below the obstacle
/// tops, so most first obstacle contacts come before 70 % of the obstacle-free arc (0.64 over
/// 400 scenes, `bench arcs`; the issue asks ≥ 0.5), and the throws stay inside the UR5e's limits.
#[test]
fn obstacles_cut_the_shipped_arcs_in_flight() {
    let s = arc_study(&Config::default(), ObjectKind::Milk, 3, 120, 50_000, 2).unwrap();
    assert!(s.object_hits >= 40, "{s:?}");
    assert!(s.share_before_early >= 0.5, "{} of first contacts before 70 % of the arc", s.share_before_early);
    assert!(s.release_height_p10_p50_p90[2] < 2.0 * Config::default().scene.obstacle_half_size[2], "{s:?}");
    assert!(s.peak_joint_speed_p50_p99_max[2] <= std::f64::consts::PI * 1.001, "{s:?}");
    assert_eq!(s.saturated_share, 0.0, "a servo saturated: {s:?}");
}

/// The lab-workspace preset's wider box, thrown in simulation, stays inside the UR5e's limits
/// too: the commanded check at the box's corner is not enough on its own, since the servo
/// overshoots a fast command (with θ down to demo − 0.25 s the simulated joints reached
/// 3.61 rad/s and 13.5 % of throws saturated a servo; the preset keeps demo ± 0.15 s).
#[test]
fn the_lab_workspace_throws_stay_inside_the_ur5e_limits() {
    let cfg = Config::from_file(&Config::locate(std::path::Path::new("configs/lab_workspace.json"))).unwrap();
    let s = arc_study(&cfg, ObjectKind::Milk, 3, 200, 50_000, 2).unwrap();
    assert!(s.peak_joint_speed_p50_p99_max[2] <= std::f64::consts::PI * 1.001, "{s:?}");
    assert_eq!(s.saturated_share, 0.0, "a servo saturated: {s:?}");
}

/// The first demonstration, kept as a named alternative, shows the fault it was replaced for:
/// released 2.1 m high, its object is above every obstacle until the end of its arc.
#[test]
fn the_overhand_alternative_is_cut_only_near_its_landing() {
    let cfg = Config::from_file(&Config::locate(std::path::Path::new("configs/overhand_high_release.json"))).unwrap();
    let s = arc_study(&cfg, ObjectKind::Milk, 3, 120, 50_000, 2).unwrap();
    assert!(s.object_hits >= 20, "{s:?}");
    assert!(s.share_before_early < 0.1, "{s:?}");
    assert!(s.release_height_p10_p50_p90[0] > 2.0, "{s:?}");
}

/// Obstacles matter to the demonstration itself: its success falls as they are added.
#[test]
fn the_demonstration_kernel_fails_more_among_more_obstacles() {
    let cells = safethrow::experiments::baseline::survey(&Config::default(), &[ObjectKind::Milk], &[0, 5], 200, 0, 2).unwrap();
    let (clear, cluttered) = (&cells[0], &cells[1]);
    assert!(cluttered.success_rate + 0.05 < clear.success_rate, "0 obstacles {} vs 5 obstacles {}", clear.success_rate, cluttered.success_rate);
}
