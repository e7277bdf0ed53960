//! The real robot's error sources (`perturb`): the camera's noise changes what the policy sees and
//! nothing the physics does; the gripper's latency moves the release.
use safethrow::config::{Config, PerturbConfig};
use safethrow::task::env::ThrowEnv;
use safethrow::task::objects::ObjectKind;

fn env(p: PerturbConfig) -> ThrowEnv {
    let cfg = Config { perturb: p, ..Config::default() };
    ThrowEnv::new(&cfg).unwrap()
}

#[test]
fn camera_noise_moves_the_observation_not_the_scene() {
    let mut plain = env(PerturbConfig::default());
    let mut noisy = env(PerturbConfig { depth_noise_per_m2: 0.0016, ..Default::default() });
    let a = [0.3, -0.2, 0.1, 0.4];
    let mut moved = 0;
    for seed in 0..20 {
        plain.reset(seed, ObjectKind::Milk, 3).unwrap();
        noisy.reset(seed, ObjectKind::Milk, 3).unwrap();
        assert_eq!(plain.scene().unwrap(), noisy.scene().unwrap(), "the true scene is the same");
        let (o1, o2) = (plain.epr().unwrap(), noisy.epr().unwrap());
        // The basket's observed x, y (EPR indices 7, 8) move by millimetres, its height not.
        let d = (o1[7] - o2[7]).hypot(o1[8] - o2[8]);
        assert!(d < 0.05, "seed {seed}: basket seen {d} m off");
        assert_eq!(o1[9], o2[9]);
        moved += (d > 1e-4) as usize;
        assert_ne!(plain.pfr().unwrap(), noisy.pfr().unwrap());
        // The same action throws the same in both.
        let (r1, r2) = (plain.step(&a, false).unwrap(), noisy.step(&a, false).unwrap());
        assert_eq!((r1.reward, r1.final_pos), (r2.reward, r2.final_pos));
    }
    assert!(moved >= 15, "only {moved} of 20 observations moved");
}

#[test]
fn gripper_latency_delays_the_release() {
    let mut plain = env(PerturbConfig::default());
    let mut late = env(PerturbConfig { release_delay: 0.03, release_jitter: 0.01, ..Default::default() });
    let a = [0.0; 4];
    for seed in 0..5 {
        plain.reset(seed, ObjectKind::Milk, 0).unwrap();
        late.reset(seed, ObjectKind::Milk, 0).unwrap();
        let (r1, r2) = (plain.step(&a, false).unwrap(), late.step(&a, false).unwrap());
        let dt = r2.release.t - r1.release.t;
        // Released on the first 2 ms step at or after t_r + delay.
        assert!((0.03 - 0.002..=0.04 + 0.002).contains(&dt), "seed {seed}: release {dt} s later");
        assert!(r2.release.pos[2] > r1.release.pos[2], "later in the upswing is higher");
    }
}

#[test]
fn a_latency_beyond_any_gripper_is_refused() {
    let cfg = Config { perturb: PerturbConfig { release_delay: 0.6, ..Default::default() }, ..Config::default() };
    let err = cfg.validate().unwrap_err().to_string();
    assert!(err.contains("perturb"), "{err}");
}

#[test]
fn a_grasp_offset_moves_the_held_object_not_the_observation() {
    let mut plain = env(PerturbConfig::default());
    let mut off = env(PerturbConfig { grasp_shift_sd: 0.01, grasp_tilt_sd_deg: 5.0, ..Default::default() });
    let a = [0.0; 4];
    for seed in 0..5 {
        plain.reset(seed, ObjectKind::Milk, 0).unwrap();
        off.reset(seed, ObjectKind::Milk, 0).unwrap();
        assert_eq!(plain.epr().unwrap(), off.epr().unwrap(), "the policy is not told");
        let (r1, r2) = (plain.step(&a, false).unwrap(), off.step(&a, false).unwrap());
        assert_eq!(r1.release.t, r2.release.t);
        let d: f64 = (0..3).map(|i| (r1.release.pos[i] - r2.release.pos[i]).powi(2)).sum::<f64>().sqrt();
        assert!((1e-4..0.08).contains(&d), "seed {seed}: released {d} m from the plain grasp's release point");
    }
    // Back on the modelled grasp (a given scene is thrown unperturbed), the simulator that held
    // an offset grasp throws bit for bit as the plain one.
    plain.reset(3, ObjectKind::Milk, 0).unwrap();
    let scene = plain.scene().unwrap().clone();
    off.reset(3, ObjectKind::Milk, 0).unwrap();
    off.step(&a, false).unwrap();
    off.reset_to_scene(ObjectKind::Milk, scene).unwrap();
    assert_eq!(plain.step(&a, false).unwrap().final_pos, off.step(&a, false).unwrap().final_pos);
}
