//! Small statistics shared by reports.

/// Wilson score interval (95 %) for `successes` out of `n` trials.
pub fn wilson95(successes: usize, n: usize) -> [f64; 2] {
    if n == 0 {
        return [0.0, 1.0];
    }
    let z = 1.959_963_984_540_054;
    let (n, p) = (n as f64, successes as f64 / n as f64);
    let denom = 1.0 + z * z / n;
    let centre = (p + z * z / (2.0 * n)) / denom;
    let half = z * ((p * (1.0 - p) / n + z * z / (4.0 * n * n)).sqrt()) / denom;
    [(centre - half).max(0.0), (centre + half).min(1.0)]
}

/// Nearest-rank percentiles (each p in [0, 1]) of the finite values; NaN where there are none.
pub fn percentiles<const N: usize>(values: &[f64], ps: [f64; N]) -> [f64; N] {
    let mut v: Vec<f64> = values.iter().copied().filter(|x| !x.is_nan()).collect();
    if v.is_empty() {
        return [f64::NAN; N];
    }
    v.sort_by(f64::total_cmp);
    ps.map(|p| v[((v.len() - 1) as f64 * p).round() as usize])
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn wilson_matches_hand_computed_values() {
        // 8 of 10: p = 0.8, z²/n = 0.384146; centre = (0.8 + 0.192073) / 1.384146 = 0.716739,
        // half = 1.959964·sqrt(0.016 + 0.0096037)/1.384146 = 0.226604 → [0.490, 0.943].
        let [lo, hi] = wilson95(8, 10);
        assert!((lo - 0.4902).abs() < 1e-3 && (hi - 0.9433).abs() < 1e-3, "{lo} {hi}");
        assert_eq!(wilson95(0, 0), [0.0, 1.0]);
        let [lo, hi] = wilson95(0, 50);
        assert!(lo < 1e-12 && (hi - 0.0713).abs() < 1e-3, "{lo} {hi}");
    }

    #[test]
    fn percentiles_are_nearest_rank() {
        let v = [5.0, 1.0, f64::NAN, 3.0, 2.0, 4.0];
        assert_eq!(percentiles(&v, [0.0, 0.5, 1.0]), [1.0, 3.0, 5.0]);
        assert!(percentiles(&[], [0.5])[0].is_nan());
    }
}
