//! A fused dense layer y = act(x·W + b) as one autograd node with its own backward, calling the
//! matrix kernels directly (`blas`: MKL if installed, else gemm). candle's composed version (matmul, broadcast add, ReLU) records
//! three nodes, and its backward allocates a zero tensor per edge and always computes every
//! gradient; this one skips dx when x is data and dW, db when the weights are a detached view
//! (the actor loss reads the critic that way), which halves the critic's share of that loss.
use super::blas::{Operand, matmul};
use super::inplace::{slice, with_data};
use candle_core::{CpuStorage, CustomOp3, Layout, Shape, Tensor};

#[derive(Debug, Clone, Copy)]
pub struct LinearOp {
    pub relu: bool,
}

impl CustomOp3 for LinearOp {
    fn name(&self) -> &'static str {
        if self.relu { "linear_relu" } else { "linear" }
    }

    fn cpu_fwd(&self, xs: &CpuStorage, xl: &Layout, ws: &CpuStorage, wl: &Layout, bs: &CpuStorage, bl: &Layout) -> candle_core::Result<(CpuStorage, Shape)> {
        let (&[rows, fan_in], &[w_in, fan_out]) = (xl.dims(), wl.dims()) else { candle_core::bail!("fused linear: x must be [B, in] and W [in, out]") };
        if w_in != fan_in || bl.dims() != [fan_out] {
            candle_core::bail!("fused linear: x {:?}, W {:?}, b {:?} do not fit", xl.dims(), wl.dims(), bl.dims());
        }
        let (x, w, b) = (slice(xs, xl, "x")?, slice(ws, wl, "W")?, slice(bs, bl, "b")?);
        let mut y = vec![0.0f32; rows * fan_out];
        matmul(&mut y, rows, fan_out, fan_in, Operand { data: x, rs: fan_in, cs: 1 }, Operand { data: w, rs: fan_out, cs: 1 });
        for row in y.chunks_exact_mut(fan_out) {
            for (v, bias) in row.iter_mut().zip(b) {
                *v += bias;
            }
            if self.relu {
                for v in row.iter_mut() {
                    *v = v.max(0.0);
                }
            }
        }
        Ok((CpuStorage::F32(y), Shape::from((rows, fan_out))))
    }

    fn bwd(&self, x: &Tensor, w: &Tensor, _b: &Tensor, res: &Tensor, grad: &Tensor) -> candle_core::Result<(Option<Tensor>, Option<Tensor>, Option<Tensor>)> {
        let (rows, fan_in) = x.dims2()?;
        let fan_out = w.dim(1)?;
        let mut g = with_data(grad, |g| Ok(g.to_vec()))?;
        if self.relu {
            // ReLU passes the gradient where its output was positive.
            with_data(res, |y| {
                // A select, not a branch: this loop runs over every activation of every update.
                for (gv, yv) in g.iter_mut().zip(y) {
                    *gv = if *yv > 0.0 { *gv } else { 0.0 };
                }
                Ok(())
            })?;
        }
        let dev = x.device();
        let dx = if x.track_op() {
            let mut dx = vec![0.0f32; rows * fan_in];
            // dx = g·Wᵀ: Wᵀ(j, i) = W[i·out + j].
            with_data(w, |wv| {
                matmul(&mut dx, rows, fan_in, fan_out, Operand { data: &g, rs: fan_out, cs: 1 }, Operand { data: wv, rs: 1, cs: fan_out });
                Ok(())
            })?;
            Some(Tensor::from_vec(dx, (rows, fan_in), dev)?)
        } else {
            None
        };
        let (dw, db) = if w.track_op() {
            let mut dw = vec![0.0f32; fan_in * fan_out];
            // dW = xᵀ·g: xᵀ(i, r) = x[r·in + i].
            with_data(x, |xv| {
                matmul(&mut dw, fan_in, fan_out, rows, Operand { data: xv, rs: 1, cs: fan_in }, Operand { data: &g, rs: fan_out, cs: 1 });
                Ok(())
            })?;
            let mut db = vec![0.0f32; fan_out];
            for row in g.chunks_exact(fan_out) {
                for (d, v) in db.iter_mut().zip(row) {
                    *d += v;
                }
            }
            (Some(Tensor::from_vec(dw, (fan_in, fan_out), dev)?), Some(Tensor::from_vec(db, fan_out, dev)?))
        } else {
            (None, None)
        };
        Ok((dx, dw, db))
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use candle_core::{Device, Var};

    fn ramp(n: usize, s: f32) -> Vec<f32> {
        (0..n).map(|i| ((i * 53 % 17) as f32 - 8.0) * s).collect()
    }

    /// Values and all three gradients equal candle's composed matmul + bias + ReLU.
    #[test]
    fn matches_composed_candle_ops() -> candle_core::Result<()> {
        let dev = &Device::Cpu;
        let (r, i, o) = (5, 7, 3);
        for relu in [false, true] {
            let x = Var::from_vec(ramp(r * i, 0.1), (r, i), dev)?;
            let w = Var::from_vec(ramp(i * o, 0.05), (i, o), dev)?;
            let b = Var::from_vec(ramp(o, 0.2), o, dev)?;
            let weights = Tensor::from_vec(ramp(r * o, 0.3), (r, o), dev)?;
            let ours = x.as_tensor().apply_op3(w.as_tensor(), b.as_tensor(), LinearOp { relu })?;
            let mut theirs = x.as_tensor().matmul(w.as_tensor())?.broadcast_add(b.as_tensor())?;
            if relu {
                theirs = theirs.relu()?;
            }
            let close = |a: &Tensor, b: &Tensor| -> candle_core::Result<f32> { (a - b)?.abs()?.flatten_all()?.max(0)?.to_scalar::<f32>() };
            assert!(close(&ours, &theirs)? < 1e-5);
            let g1 = (ours * &weights)?.sum_all()?.backward()?;
            let g2 = (theirs * &weights)?.sum_all()?.backward()?;
            for v in [&x, &w, &b] {
                let d = close(g1.get(v.as_tensor()).expect("grad"), g2.get(v.as_tensor()).expect("grad"))?;
                assert!(d < 1e-5, "relu {relu}: gradient differs by {d}");
            }
        }
        Ok(())
    }

    /// Detached weights get no gradient, data inputs get none either.
    #[test]
    fn skips_gradients_nobody_needs() -> candle_core::Result<()> {
        let dev = &Device::Cpu;
        let x = Var::from_vec(ramp(6, 0.1), (2, 3), dev)?;
        let w = Var::from_vec(ramp(6, 0.1), (3, 2), dev)?;
        let b = Var::from_vec(vec![0.1f32, -0.1], 2, dev)?;
        let y = x.as_tensor().apply_op3(&w.as_detached_tensor(), &b.as_detached_tensor(), LinearOp { relu: false })?;
        let g = y.sum_all()?.backward()?;
        assert!(g.get(x.as_tensor()).is_some());
        assert!(g.get(w.as_tensor()).is_none() && g.get(b.as_tensor()).is_none());
        Ok(())
    }
}
