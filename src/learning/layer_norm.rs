//! Layer normalisation over each row's features, y = act(γ · (x − mean) / √(var + ε) + β), as
//! torch.nn.LayerNorm (biased variance, ε = 1e-5, γ = 1 and β = 0 at first) followed by the
//! layer's activation: one layer of a `chain` (a hidden layer of an MLP with
//! `learner.layer_norm`, between its dense product and its ReLU), with its own backward.
use super::param_grads::{self, GradSink, LayerGrads};
use super::tensor_storage::with_data;
use candle_core::Tensor;

pub const EPS: f32 = 1e-5;

#[derive(Debug, Clone, Copy)]
pub struct LayerNormOp {
    pub relu: bool,
}

/// A row's mean and 1/√(var + ε), accumulated in f64 so that wide rows round as torch's f32
/// two-pass version does, to an ulp.
fn moments(row: &[f32]) -> (f32, f32) {
    let n = row.len().max(1) as f64;
    let mean = row.iter().map(|&v| v as f64).sum::<f64>() / n;
    let var = row.iter().map(|&v| (v as f64 - mean).powi(2)).sum::<f64>() / n;
    (mean as f32, (1.0 / (var + EPS as f64).sqrt()) as f32)
}

impl LayerNormOp {
    /// y for x [rows, width], γ and β [width].
    pub fn forward_slices(&self, x: &[f32], gamma: &[f32], beta: &[f32], rows: usize) -> candle_core::Result<Vec<f32>> {
        let width = gamma.len();
        if x.len() != rows * width || beta.len() != width || width == 0 {
            candle_core::bail!("layer norm: {} inputs, {} scales and {} shifts for {rows} rows", x.len(), gamma.len(), beta.len());
        }
        let mut y = vec![0.0f32; x.len()];
        for (xr, yr) in x.chunks_exact(width).zip(y.chunks_exact_mut(width)) {
            let (mean, rstd) = moments(xr);
            for (((o, &v), &g), &b) in yr.iter_mut().zip(xr).zip(gamma).zip(beta) {
                let z = g * ((v - mean) * rstd) + b;
                *o = if self.relu { z.max(0.0) } else { z };
            }
        }
        Ok(y)
    }

    /// dx (when wanted), dγ and dβ (when γ tracks gradients; into the update's buffers when a
    /// `sink` holds them) from the input, the output and its gradient.
    #[allow(clippy::too_many_arguments)]
    pub fn backward_slices(&self, x: &[f32], gamma: &Tensor, beta: &Tensor, y: &[f32], grad: &[f32], want_dx: bool, sink: Option<&GradSink>) -> candle_core::Result<LayerGrads> {
        let width = gamma.elem_count();
        let rows = x.len() / width.max(1);
        if x.len() != rows * width || y.len() != x.len() || grad.len() != x.len() {
            candle_core::bail!("layer norm backward: {} inputs, {} outputs and {} gradients of width {width}", x.len(), y.len(), grad.len());
        }
        let want_params = gamma.track_op();
        let mut dx = if want_dx { vec![0.0f32; x.len()] } else { Vec::new() };
        let (mut dgamma, mut dbeta) = (vec![0.0f32; width], vec![0.0f32; width]);
        with_data(gamma, |g| {
            let mut gz = vec![0.0f32; width];
            let mut xhat = vec![0.0f32; width];
            for r in 0..rows {
                let span = r * width..(r + 1) * width;
                let (xr, yr, gr) = (&x[span.clone()], &y[span.clone()], &grad[span.clone()]);
                let (mean, rstd) = moments(xr);
                for j in 0..width {
                    xhat[j] = (xr[j] - mean) * rstd;
                    // ReLU passes the gradient where its output is positive.
                    gz[j] = if self.relu && yr[j] <= 0.0 { 0.0 } else { gr[j] };
                }
                if want_params {
                    for j in 0..width {
                        dgamma[j] += gz[j] * xhat[j];
                        dbeta[j] += gz[j];
                    }
                }
                if want_dx {
                    // dx = rstd · (ĝ − mean(ĝ) − x̂ · mean(ĝ · x̂)), ĝ = γ · dz.
                    let n = width as f32;
                    let (mut s, mut sx) = (0.0f32, 0.0f32);
                    for j in 0..width {
                        let gh = g[j] * gz[j];
                        s += gh;
                        sx += gh * xhat[j];
                    }
                    let (s, sx) = (s / n, sx / n);
                    for j in 0..width {
                        dx[span.start + j] = rstd * (g[j] * gz[j] - s - xhat[j] * sx);
                    }
                }
            }
            Ok(())
        })?;
        let dx = want_dx.then_some(dx);
        if !want_params {
            return Ok((dx, None, None));
        }
        let dev = gamma.device();
        let dgamma = if param_grads::write_slice(sink, gamma, &dgamma)? { None } else { Some(Tensor::from_vec(dgamma, width, dev)?) };
        let dbeta = if param_grads::write_slice(sink, beta, &dbeta)? { None } else { Some(Tensor::from_vec(dbeta, width, dev)?) };
        Ok((dx, dgamma, dbeta))
    }
}

/// The layer as a node of its own: the reference the tests compare it and the chain against. The
/// networks build layers only inside chains (`chain.rs`), which carry their set's gradient sink.
#[cfg(test)]
mod node {
    use super::LayerNormOp;
    use crate::learning::tensor_storage::{slice, with_data};
    use candle_core::{CpuStorage, CustomOp3, Layout, Shape, Tensor};

    impl CustomOp3 for LayerNormOp {
        fn name(&self) -> &'static str {
            if self.relu { "layer_norm_relu" } else { "layer_norm" }
        }

        fn cpu_fwd(&self, xs: &CpuStorage, xl: &Layout, gs: &CpuStorage, gl: &Layout, bs: &CpuStorage, bl: &Layout) -> candle_core::Result<(CpuStorage, Shape)> {
            let &[rows, width] = xl.dims() else { candle_core::bail!("layer norm: x must be [B, features]") };
            if gl.dims() != [width] || bl.dims() != [width] {
                candle_core::bail!("layer norm: x {:?}, γ {:?}, β {:?} do not fit", xl.dims(), gl.dims(), bl.dims());
            }
            let y = self.forward_slices(slice(xs, xl, "x")?, slice(gs, gl, "γ")?, slice(bs, bl, "β")?, rows)?;
            Ok((CpuStorage::F32(y), Shape::from((rows, width))))
        }

        fn bwd(&self, x: &Tensor, gamma: &Tensor, beta: &Tensor, res: &Tensor, grad: &Tensor) -> candle_core::Result<(Option<Tensor>, Option<Tensor>, Option<Tensor>)> {
            let (dx, dg, db) = with_data(x, |xv| with_data(res, |y| with_data(grad, |g| self.backward_slices(xv, gamma, beta, y, g, x.track_op(), None))))?;
            let dx = dx.map(|dx| Tensor::from_vec(dx, x.dims(), x.device())).transpose()?;
            Ok((dx, dg, db))
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use candle_core::{D, Device, Var};

    fn ramp(n: usize, s: f32) -> Vec<f32> {
        (0..n).map(|i| ((i * 37 % 23) as f32 - 11.0) * s).collect()
    }

    fn flat(t: &Tensor) -> Vec<f32> {
        t.flatten_all().unwrap().to_vec1::<f32>().unwrap()
    }

    /// Values and all three gradients equal candle's composition of the same formula (mean,
    /// biased variance, ε, affine, ReLU) through its autograd, to f32 rounding.
    #[test]
    fn matches_candles_composition_and_its_gradients() -> candle_core::Result<()> {
        let dev = &Device::Cpu;
        let (rows, width) = (6, 10);
        let x = Var::from_vec(ramp(rows * width, 0.3), (rows, width), dev)?;
        let gamma = Var::from_vec(ramp(width, 0.1).iter().map(|v| 1.0 + v).collect(), width, dev)?;
        let beta = Var::from_vec(ramp(width, 0.05), width, dev)?;
        let weights = Tensor::from_vec(ramp(rows * width, 0.7), (rows, width), dev)?;
        for relu in [false, true] {
            let ours = x.as_tensor().apply_op3(gamma.as_tensor(), beta.as_tensor(), LayerNormOp { relu })?;
            let mean = x.as_tensor().mean_keepdim(D::Minus1)?;
            let centred = x.as_tensor().broadcast_sub(&mean)?;
            let var = centred.sqr()?.mean_keepdim(D::Minus1)?;
            let z = centred.broadcast_div(&(var + EPS as f64)?.sqrt()?)?.broadcast_mul(gamma.as_tensor())?.broadcast_add(beta.as_tensor())?;
            let theirs = if relu { z.relu()? } else { z };
            let close = |a: &[f32], b: &[f32], what: &str| {
                let worst = a.iter().zip(b).map(|(p, q)| (p - q).abs()).fold(0.0f32, f32::max);
                assert!(worst < 2e-5, "{what} (relu {relu}): off by {worst}");
                assert!(b.iter().any(|v| *v != 0.0), "{what}: all zero proves nothing");
            };
            close(&flat(&ours), &flat(&theirs), "values");
            let (go, gt) = ((&ours * &weights)?.sum_all()?.backward()?, (&theirs * &weights)?.sum_all()?.backward()?);
            for (v, what) in [(&x, "dx"), (&gamma, "dγ"), (&beta, "dβ")] {
                close(&flat(go.get(v.as_tensor()).unwrap()), &flat(gt.get(v.as_tensor()).unwrap()), what);
            }
        }
        Ok(())
    }
}
