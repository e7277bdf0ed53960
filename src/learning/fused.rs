//! A fused dense layer y = act(x·W + b) as one autograd node with its own backward, calling the
//! `gemm` kernels directly. candle's composed version (matmul, broadcast add, ReLU) records
//! three nodes, and its backward allocates a zero tensor per edge and always computes every
//! gradient; this one skips dx when x is data and dW, db when the weights are a detached view
//! (the actor loss reads the critic that way), which halves the critic's share of that loss.
use candle_core::{CpuStorage, CustomOp3, Layout, Shape, Storage, Tensor};
use gemm::Parallelism;

#[derive(Debug, Clone, Copy)]
pub struct LinearOp {
    pub relu: bool,
}

fn slice<'a>(s: &'a CpuStorage, l: &Layout, what: &str) -> candle_core::Result<&'a [f32]> {
    let CpuStorage::F32(v) = s else { candle_core::bail!("fused linear: {what} must be f32") };
    let Some((a, b)) = l.contiguous_offsets() else { candle_core::bail!("fused linear: {what} must be contiguous") };
    Ok(&v[a..b])
}

fn parallelism(flops: usize) -> Parallelism {
    let threads = candle_core::utils::get_num_threads();
    // Splitting small products costs more in synchronisation than it saves.
    if threads > 1 && flops > 4_000_000 { Parallelism::Rayon(threads) } else { Parallelism::None }
}

/// dst[m×n] = lhs·rhs with explicit (row, column) strides for each operand.
#[allow(clippy::too_many_arguments)]
fn matmul(dst: &mut [f32], m: usize, n: usize, k: usize, lhs: &[f32], lhs_rs: usize, lhs_cs: usize, rhs: &[f32], rhs_rs: usize, rhs_cs: usize) {
    debug_assert!(dst.len() >= m * n);
    // SAFETY: every index i·rs + j·cs stays inside the slices for the shapes passed (checked by
    // the callers' shape checks), and dst does not alias the operands.
    unsafe {
        gemm::gemm(
            m, n, k,
            dst.as_mut_ptr(), 1, n as isize, false,
            lhs.as_ptr(), lhs_cs as isize, lhs_rs as isize,
            rhs.as_ptr(), rhs_cs as isize, rhs_rs as isize,
            0.0, 1.0, false, false, false,
            parallelism(2 * m * n * k),
        );
    }
}

fn read(t: &Tensor) -> candle_core::Result<Vec<f32>> {
    let t = t.contiguous()?;
    let (storage, layout) = t.storage_and_layout();
    let Storage::Cpu(s) = &*storage else { candle_core::bail!("fused linear runs on the CPU") };
    Ok(slice(s, layout, "tensor")?.to_vec())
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
        matmul(&mut y, rows, fan_out, fan_in, x, fan_in, 1, w, fan_out, 1);
        for row in y.chunks_exact_mut(fan_out) {
            for (v, bias) in row.iter_mut().zip(b) {
                *v += bias;
                if self.relu && *v < 0.0 {
                    *v = 0.0;
                }
            }
        }
        Ok((CpuStorage::F32(y), Shape::from((rows, fan_out))))
    }

    fn bwd(&self, x: &Tensor, w: &Tensor, _b: &Tensor, res: &Tensor, grad: &Tensor) -> candle_core::Result<(Option<Tensor>, Option<Tensor>, Option<Tensor>)> {
        let (rows, fan_in) = x.dims2()?;
        let fan_out = w.dim(1)?;
        let mut g = read(grad)?;
        if self.relu {
            // ReLU passes the gradient where its output was positive.
            for (gv, yv) in g.iter_mut().zip(read(res)?) {
                if yv <= 0.0 {
                    *gv = 0.0;
                }
            }
        }
        let dev = x.device();
        let dx = if x.track_op() {
            let wv = read(w)?;
            let mut dx = vec![0.0f32; rows * fan_in];
            // dx = g·Wᵀ: Wᵀ(j, i) = W[i·out + j].
            matmul(&mut dx, rows, fan_in, fan_out, &g, fan_out, 1, &wv, 1, fan_out);
            Some(Tensor::from_vec(dx, (rows, fan_in), dev)?)
        } else {
            None
        };
        let (dw, db) = if w.track_op() {
            let xv = read(x)?;
            let mut dw = vec![0.0f32; fan_in * fan_out];
            // dW = xᵀ·g: xᵀ(i, r) = x[r·in + i].
            matmul(&mut dw, fan_in, fan_out, rows, &xv, 1, fan_in, &g, fan_out, 1);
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
