//! Physics sanity: free flight is a parabola with g = 9.81, results are deterministic, and the
//! chosen timestep agrees with a 1 ms reference.
mod common;
use safethrow::experiments::fidelity::compare_timesteps;
use safethrow::task::objects::ObjectKind;

/// Least-squares fit z(t) = a + b t + c t²; returns c.
fn quadratic_coefficient(t: &[f64], z: &[f64]) -> f64 {
    let n = t.len() as f64;
    let mean = |v: &[f64]| v.iter().sum::<f64>() / n;
    let t0 = mean(t);
    let ts: Vec<f64> = t.iter().map(|x| x - t0).collect();
    let (s2, s3, s4) = (
        ts.iter().map(|x| x * x).sum::<f64>(),
        ts.iter().map(|x| x.powi(3)).sum::<f64>(),
        ts.iter().map(|x| x.powi(4)).sum::<f64>(),
    );
    let (sz, stz, st2z) = (z.iter().sum::<f64>(), ts.iter().zip(z).map(|(a, b)| a * b).sum::<f64>(), ts.iter().zip(z).map(|(a, b)| a * a * b).sum::<f64>());
    // Normal equations for [a, b, c] with Σt = 0.
    let m = [[n, 0.0, s2], [0.0, s2, s3], [s2, s3, s4]];
    let r = [sz, stz, st2z];
    let det = |m: [[f64; 3]; 3]| {
        m[0][0] * (m[1][1] * m[2][2] - m[1][2] * m[2][1]) - m[0][1] * (m[1][0] * m[2][2] - m[1][2] * m[2][0])
            + m[0][2] * (m[1][0] * m[2][1] - m[1][1] * m[2][0])
    };
    let mut mc = m;
    for i in 0..3 {
        mc[i][2] = r[i];
    }
    det(mc) / det(m)
}

#[test]
fn free_flight_after_release_is_a_parabola_with_g() {
    let mut env = common::env();
    let mut rng = common::rng(5);
    let mut fitted = 0;
    for i in 0..20 {
        env.reset(100 + i, ObjectKind::Milk, 0).unwrap();
        let o = env.step(&common::random_action(&mut rng), true).unwrap();
        if o.arm_contact_after_release > 0.0 {
            continue;
        }
        let trace = o.trace.unwrap();
        // Flight: from 30 ms after release (fingers clear) until 20 ms before the first touch.
        let flight: Vec<_> = trace.iter().filter(|p| p.t > o.release.t + 0.03 && p.t < o.landing_t - 0.02).collect();
        if flight.len() < 20 {
            continue;
        }
        let t: Vec<f64> = flight.iter().map(|p| p.t).collect();
        let z: Vec<f64> = flight.iter().map(|p| p.pos[2]).collect();
        let g = -2.0 * quadratic_coefficient(&t, &z);
        assert!((g - 9.81).abs() < 0.02 * 9.81, "throw {i}: fitted g = {g}");
        fitted += 1;
    }
    assert!(fitted >= 10, "only {fitted} throws had a long enough free flight");
}

#[test]
fn same_seed_and_action_give_identical_results() {
    let mut a = common::env();
    let mut b = common::env();
    for seed in [1u64, 2, 3] {
        a.reset(seed, ObjectKind::Milk, 3).unwrap();
        b.reset(seed, ObjectKind::Milk, 3).unwrap();
        let action = [0.3, -0.2, 0.1, -0.4];
        let first = a.step(&action, true).unwrap();
        assert_eq!(first, b.step(&action, true).unwrap());
        // Re-throwing in the same environment repeats itself too (state is fully reset).
        assert_eq!(first, a.step(&action, true).unwrap());
        assert_eq!(a.epr().unwrap(), b.epr().unwrap());
    }
}

#[test]
fn chosen_timestep_matches_a_one_millisecond_reference() {
    let cfg = safethrow::config::Config::default();
    assert!(cfg.sim.timestep > 0.001);
    let r = compare_timesteps(&cfg, 0.001, 200, 500).unwrap();
    println!("{r:?}");
    assert!(r.verdict_agreement >= 0.95, "landed verdicts agree on only {:.3}", r.verdict_agreement);
    assert!(r.median_landing_difference <= 0.02, "median landing-point difference {:.4} m", r.median_landing_difference);
}

#[test]
fn the_training_object_leaves_the_hand_cleanly() {
    // The fingers open sideways at release and the hand is braking by then, so the object must
    // not touch the gripper again (the sneaker, 100 mm wide in a 140 mm stroke, sometimes does).
    let mut env = common::env();
    let mut rng = common::rng(6);
    let n = 300;
    let mut touched = 0;
    for i in 0..n {
        env.reset(200 + i, ObjectKind::Milk, 0).unwrap();
        touched += (env.step(&common::random_action(&mut rng), false).unwrap().arm_contact_after_release > 0.0) as usize;
    }
    assert!(touched * 100 <= 3 * n as usize, "{touched} of {n} throws touched the gripper after release");
}
