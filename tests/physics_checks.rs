//! Physics sanity: free flight is a parabola with g = 9.81, results are deterministic, and the
//! chosen timestep agrees with a 1 ms reference.
mod common;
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
        let touch_t = trace.iter().find(|p| p.pos == o.landing).map(|p| p.t).unwrap_or(f64::INFINITY);
        let flight: Vec<_> = trace.iter().filter(|p| p.t > o.release.t + 0.03 && p.t < touch_t - 0.02).collect();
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
    let mut fast = common::env();
    let mut reference = common::env_with_timestep(0.001);
    assert!(fast.config().sim.timestep > 0.001);
    let mut rng = common::rng(9);
    let (mut same_verdict, mut diffs) = (0, Vec::new());
    let n = 200;
    for i in 0..n {
        let a = common::random_action(&mut rng);
        fast.reset(500 + i, ObjectKind::Milk, 0).unwrap();
        reference.reset(500 + i, ObjectKind::Milk, 0).unwrap();
        let (x, y) = (fast.step(&a, false).unwrap(), reference.step(&a, false).unwrap());
        same_verdict += (x.landed == y.landed) as usize;
        diffs.push(((x.landing[0] - y.landing[0]).powi(2) + (x.landing[1] - y.landing[1]).powi(2)).sqrt());
    }
    diffs.sort_by(f64::total_cmp);
    let median = diffs[n as usize / 2];
    let agreement = same_verdict as f64 / n as f64;
    println!("timestep {} s vs 1 ms over {n} throws: landed verdict agrees on {agreement:.3}, median landing difference {median:.4} m", fast.config().sim.timestep);
    assert!(agreement >= 0.95, "landed verdicts agree on only {agreement:.3}");
    assert!(median <= 0.02, "median landing-point difference {median:.4} m");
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
