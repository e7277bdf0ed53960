//! Reused f32 buffers for outputs that a kernel overwrites whole (a convolution's forward, a
//! product with β = 0). `vec![0.0; n]` zero-fills n floats that the kernel then overwrites: at
//! batch 256 the encoder's two activations and the dense layer's input gradient are 2.8–4 MB
//! each, zeroed serially on every pass. A buffer taken here holds an earlier pass's values
//! (initialised floats, which nothing reads before the kernel writes them); the CNN encoder
//! gives its activations back when its graph is dropped.
use std::sync::Mutex;

/// Buffers kept for reuse: the two encoders' (actor's and critic's) activations and input
/// gradient with room to spare.
const KEEP: usize = 8;

static POOL: Mutex<Vec<Vec<f32>>> = Mutex::new(Vec::new());

/// A buffer of exactly `n` values that the caller must overwrite whole: an earlier buffer of
/// that length if one was given back, else zeros.
pub fn take(n: usize) -> Vec<f32> {
    let mut pool = POOL.lock().unwrap_or_else(|e| e.into_inner());
    match pool.iter().position(|v| v.len() == n) {
        Some(i) => pool.swap_remove(i),
        None => vec![0.0; n],
    }
}

/// Keeps `v` for a later `take` (dropping the oldest beyond `KEEP`).
pub fn give(v: Vec<f32>) {
    if v.is_empty() {
        return;
    }
    let mut pool = POOL.lock().unwrap_or_else(|e| e.into_inner());
    if pool.len() >= KEEP {
        pool.remove(0);
    }
    pool.push(v);
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::learning::conv::Conv3x3;
    use crate::learning::dense::LinearOp;
    use candle_core::{Device, Tensor};

    fn ramp(n: usize, s: f32) -> Vec<f32> {
        (0..n).map(|i| ((i * 29 % 19) as f32 - 9.0) * s).collect()
    }

    /// The passes that take their output from here write every value of it: run on buffers
    /// full of NaN (no ReLU to hide one), they give what they give on fresh zeros. Covers a
    /// convolution through im2col (one input channel), one through the direct kernels (16, on
    /// a CPU that has them), and the dense layer's forward and input gradient.
    #[test]
    fn passes_overwrite_every_value_they_take() -> candle_core::Result<()> {
        let dev = &Device::Cpu;
        let b = 5;
        let conv1 = Conv3x3 { h: 9, w: 9, c: 1, relu: false, threads: 1, bf16: false };
        let conv2 = Conv3x3 { h: 7, w: 7, c: 16, relu: false, threads: 1, bf16: false };
        let dense = LinearOp { relu: false, bf16: false };
        let (x, w1, b1, w2, b2) = (ramp(b * 81, 0.1), ramp(9 * 16, 0.05), ramp(16, 0.1), ramp(144 * 32, 0.01), ramp(32, 0.1));
        let (wd, bd) = (Tensor::from_vec(ramp(800 * 6, 0.003), (800, 6), dev)?, Tensor::from_vec(ramp(6, 0.2), 6, dev)?);
        let run = || -> candle_core::Result<Vec<Vec<f32>>> {
            let h1 = conv1.forward_slices(&x, &w1, &b1, b, 16)?;
            let h2 = conv2.forward_slices(&h1, &w2, &b2, b, 32)?;
            let f = dense.forward_slices(&h2, &wd.flatten_all()?.to_vec1::<f32>()?, &bd.to_vec1::<f32>()?, b, 800, 6)?;
            let (dx, _, _) = dense.backward_slices(&h2, &wd, &bd, &f, &ramp(b * 6, 0.5), true, None)?;
            Ok(vec![h1, h2, f, dx.unwrap_or_default()])
        };
        let fresh = run()?;
        for v in &fresh {
            give(vec![f32::NAN; v.len()]);
        }
        let reused = run()?;
        for (i, (a, r)) in fresh.iter().zip(&reused).enumerate() {
            assert!(!a.is_empty() && a.iter().all(|v| v.is_finite()), "pass {i}");
            assert_eq!(a, r, "pass {i} left old values in its output");
        }
        Ok(())
    }
}
