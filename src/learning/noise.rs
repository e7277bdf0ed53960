//! Seeded Gaussian noise (candle's CPU RNG cannot be seeded, and `rand` 0.8 has no normal
//! distribution without rand_distr): Box–Muller on a ChaCha stream.
use rand::Rng;

pub fn standard_normal(rng: &mut impl Rng) -> f64 {
    // u1 in (0, 1] keeps the log finite.
    let u1 = 1.0 - rng.r#gen::<f64>();
    let u2 = rng.r#gen::<f64>();
    (-2.0 * u1.ln()).sqrt() * (std::f64::consts::TAU * u2).cos()
}

pub fn normal_vec(rng: &mut impl Rng, n: usize, std: f64) -> Vec<f32> {
    (0..n).map(|_| (standard_normal(rng) * std) as f32).collect()
}

/// A [rows, cols] tensor of N(0, std²) draws.
pub fn normal_tensor(rng: &mut impl Rng, rows: usize, cols: usize, std: f64) -> anyhow::Result<candle_core::Tensor> {
    Ok(candle_core::Tensor::from_vec(normal_vec(rng, rows * cols, std), (rows, cols), &candle_core::Device::Cpu)?)
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::SeedableRng;

    #[test]
    fn has_unit_variance() {
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(3);
        let v = normal_vec(&mut rng, 200_000, 1.0);
        let mean = v.iter().map(|&x| x as f64).sum::<f64>() / v.len() as f64;
        let var = v.iter().map(|&x| (x as f64 - mean).powi(2)).sum::<f64>() / v.len() as f64;
        assert!(mean.abs() < 0.01 && (var - 1.0).abs() < 0.01, "mean {mean} var {var}");
    }
}
