//! A fused dense layer y = act(x·W + b) as one autograd node with its own backward, calling the
//! matrix kernels directly (`blas`: MKL if installed, else gemm). candle's composed version (matmul, broadcast add, ReLU) records
//! three nodes, and its backward allocates a zero tensor per edge and always computes every
//! gradient; this one skips dx when x is data and dW, db when the weights are a detached view
//! (the actor loss reads the critic that way), which halves the critic's share of that loss.
//! With `bf16`, its three products read bf16 copies of their operands (f32 accumulation).
//! The networks run it inside a `chain` (several layers as one node) through its passes on slices.
use super::blas::{self, Operand, matmul_in};
use super::tensor_storage::{candle_err, with_data};
use super::param_grads::{self, GradSink, LayerGrads};
use super::{scratch, vector_loops};
use candle_core::Tensor;

#[derive(Debug, Clone, Copy)]
pub struct LinearOp {
    pub relu: bool,
    pub bf16: bool,
}

impl LinearOp {
    /// y = act(x·W + b) for x [rows, fan_in] and W [fan_in, fan_out].
    pub fn forward_slices(&self, x: &[f32], w: &[f32], b: &[f32], rows: usize, fan_in: usize, fan_out: usize) -> candle_core::Result<Vec<f32>> {
        if x.len() != rows * fan_in || w.len() != fan_in * fan_out || b.len() != fan_out {
            candle_core::bail!("fused linear: {} inputs, {} weights and {} biases for {rows} × {fan_in} → {fan_out}", x.len(), w.len(), b.len());
        }
        // β = 0 writes every value.
        let mut y = scratch::take(rows * fan_out);
        matmul_in(self.bf16, &mut y, rows, fan_out, fan_in, Operand { data: x, rs: fan_in, cs: 1 }, Operand { data: w, rs: fan_out, cs: 1 }, false).map_err(candle_err)?;
        vector_loops::run(|| y.chunks_exact_mut(fan_out).for_each(|row| vector_loops::add_bias(row, b, self.relu)));
        Ok(y)
    }

    /// The backward from the input x, the output y and its gradient: dx when `want_dx`; dW and
    /// db when `w` tracks gradients, into the update's buffers when `sink` holds them (then
    /// None), else as tensors for candle.
    #[allow(clippy::too_many_arguments)]
    pub fn backward_slices(&self, x: &[f32], w: &Tensor, b: &Tensor, y: &[f32], grad: &[f32], want_dx: bool, sink: Option<&GradSink>) -> candle_core::Result<LayerGrads> {
        let (fan_in, fan_out) = w.dims2()?;
        let rows = grad.len() / fan_out.max(1);
        if grad.len() != rows * fan_out || x.len() != rows * fan_in || y.len() != grad.len() {
            candle_core::bail!("fused linear backward: {} inputs, {} outputs and {} gradients for W {fan_in} × {fan_out}", x.len(), y.len(), grad.len());
        }
        let mut masked = Vec::new();
        let g = match self.relu {
            false => grad,
            true => {
                masked.reserve_exact(grad.len());
                vector_loops::run(|| vector_loops::relu_masked_into(&mut masked, grad, y));
                &masked
            }
        };
        let dx = if want_dx {
            let mut dx = scratch::take(rows * fan_in);
            // dx = g·Wᵀ: Wᵀ(j, i) = W[i·out + j].
            with_data(w, |wv| matmul_in(self.bf16, &mut dx, rows, fan_in, fan_out, Operand { data: g, rs: fan_out, cs: 1 }, Operand { data: wv, rs: 1, cs: fan_out }, false).map_err(candle_err))?;
            Some(dx)
        } else {
            None
        };
        if !w.track_op() {
            return Ok((dx, None, None));
        }
        // dW = xᵀ·g: xᵀ(i, r) = x[r·in + i]; into the update's gradient buffer when one runs.
        let dw_into = |dw: &mut [f32], accumulate: bool| matmul_in(self.bf16, dw, fan_in, fan_out, rows, Operand { data: x, rs: 1, cs: fan_in }, Operand { data: g, rs: fan_out, cs: 1 }, accumulate).map_err(candle_err);
        let dev = w.device();
        let landed = if self.bf16 { param_grads::write(sink, w, dw_into)? } else { self.weight_grad_in_pieces(sink, x, g, w, (rows, fan_in, fan_out))? };
        let dw = if landed {
            None
        } else {
            let mut dw = vec![0.0f32; fan_in * fan_out];
            dw_into(&mut dw, false)?;
            Some(Tensor::from_vec(dw, (fan_in, fan_out), dev)?)
        };
        let mut db = vec![0.0f32; fan_out];
        blas::add_row_sums(&mut db, g);
        let db = if param_grads::write_slice(sink, b, &db)? { None } else { Some(Tensor::from_vec(db, fan_out, dev)?) };
        Ok((dx, dw, db))
    }
}

impl LinearOp {
    /// dW = xᵀ·g (f32) into the update's buffers, in pieces of W's rows as MKL would make it
    /// (`blas::piece_bounds`), so that an optimizer lent to the backward steps each piece while
    /// it is in cache; false when `sink` holds no buffers.
    fn weight_grad_in_pieces(&self, sink: Option<&GradSink>, x: &[f32], g: &[f32], w: &Tensor, (rows, fan_in, fan_out): (usize, usize, usize)) -> candle_core::Result<bool> {
        let xt = |from: usize| Operand { data: &x[from..], rs: 1, cs: fan_in };
        let g = Operand { data: g, rs: fan_out, cs: 1 };
        let bounds = if fan_in >= fan_out { blas::piece_bounds(fan_in, fan_out, rows) } else { vec![0, fan_in] };
        let landed = param_grads::write_rows(sink, w, fan_out, &bounds, &|dst, w_rows, accumulate, threads| {
            blas::product(dst, fan_out, w_rows.len(), fan_out, rows, xt(w_rows.start), g, accumulate, threads);
            Ok(())
        })?;
        if landed {
            blas::record_matmul(fan_in, fan_out, rows, &xt(0), &g);
        }
        Ok(landed)
    }
}

/// The layer as a node of its own: the reference the tests compare it and the chain against. The
/// networks build layers only inside chains (`chain.rs`), which carry their set's gradient sink.
#[cfg(test)]
mod node {
    use super::LinearOp;
    use crate::learning::tensor_storage::{slice, with_data};
    use candle_core::{CpuStorage, CustomOp3, Layout, Shape, Tensor};

    impl CustomOp3 for LinearOp {
        fn name(&self) -> &'static str {
            if self.relu { "linear_relu" } else { "linear" }
        }

        fn cpu_fwd(&self, xs: &CpuStorage, xl: &Layout, ws: &CpuStorage, wl: &Layout, bs: &CpuStorage, bl: &Layout) -> candle_core::Result<(CpuStorage, Shape)> {
            let (&[rows, fan_in], &[w_in, fan_out]) = (xl.dims(), wl.dims()) else { candle_core::bail!("fused linear: x must be [B, in] and W [in, out]") };
            if w_in != fan_in || bl.dims() != [fan_out] {
                candle_core::bail!("fused linear: x {:?}, W {:?}, b {:?} do not fit", xl.dims(), wl.dims(), bl.dims());
            }
            let y = self.forward_slices(slice(xs, xl, "x")?, slice(ws, wl, "W")?, slice(bs, bl, "b")?, rows, fan_in, fan_out)?;
            Ok((CpuStorage::F32(y), Shape::from((rows, fan_out))))
        }

        fn bwd(&self, x: &Tensor, w: &Tensor, b: &Tensor, res: &Tensor, grad: &Tensor) -> candle_core::Result<(Option<Tensor>, Option<Tensor>, Option<Tensor>)> {
            let (dx, dw, db) = with_data(x, |xv| with_data(res, |y| with_data(grad, |g| self.backward_slices(xv, w, b, y, g, x.track_op(), None))))?;
            let dx = dx.map(|dx| Tensor::from_vec(dx, x.dims(), x.device())).transpose()?;
            Ok((dx, dw, db))
        }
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
            let ours = x.as_tensor().apply_op3(w.as_tensor(), b.as_tensor(), LinearOp { relu, bf16: false })?;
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

    /// With bf16 operands, values and gradients stay within what rounding both operands of each
    /// product to bf16 implies, and differ from f32 (so the bf16 path ran). Rounding each operand
    /// to bf16 (8 significant bits, unit roundoff u = 2⁻⁸) moves a term x·w by at most (2u + u²)
    /// |x||w|; both sums add f32's accumulation error, k·2⁻²⁴ of Σ|x||w| each. So an entry of
    /// the product of A [m×k] and B [k×n] moves by at most that factor times (|A|·|B|) there.
    #[test]
    fn bf16_stays_within_its_rounding_bound() -> candle_core::Result<()> {
        if !crate::learning::blas::has_bf16() {
            eprintln!("MKL's bf16 product is not loaded: bf16 layer check skipped");
            return Ok(());
        }
        let dev = &Device::Cpu;
        let (r, i, o) = (33, 70, 21);
        let x = Var::from_vec(ramp(r * i, 0.113), (r, i), dev)?;
        let w = Var::from_vec(ramp(i * o, 0.0517), (i, o), dev)?;
        let b = Var::from_vec(ramp(o, 0.2), o, dev)?;
        let g = Tensor::from_vec(ramp(r * o, 0.31), (r, o), dev)?;
        let run = |bf16| -> candle_core::Result<(Tensor, candle_core::backprop::GradStore)> {
            let y = x.as_tensor().apply_op3(w.as_tensor(), b.as_tensor(), LinearOp { relu: false, bf16 })?;
            let grads = (&y * &g)?.sum_all()?.backward()?;
            Ok((y, grads))
        };
        let ((y32, g32), (y16, g16)) = (run(false)?, run(true)?);
        let u = 2f32.powi(-8);
        let factor = |k: usize| 2.0 * u + u * u + 2.0 * k as f32 * 2f32.powi(-24) * (1.0 + u).powi(2);
        let check = |what: &str, a: &Tensor, b: &Tensor, abs_product: Tensor, k: usize| -> candle_core::Result<()> {
            let excess = ((a - b)?.abs()? - (abs_product * factor(k) as f64)?)?.flatten_all()?.max(0)?.to_scalar::<f32>()?;
            let moved = (a - b)?.abs()?.flatten_all()?.max(0)?.to_scalar::<f32>()?;
            assert!(excess <= 0.0, "{what}: beyond the bf16 rounding bound by {excess}");
            assert!(moved > 0.0, "{what}: identical to f32, so bf16 was not used");
            Ok(())
        };
        let (xa, wa, ga) = (x.as_tensor().abs()?, w.as_tensor().abs()?, g.abs()?);
        check("y", &y16, &y32, xa.matmul(&wa)?, i)?;
        let grad = |store: &candle_core::backprop::GradStore, v: &Var| store.get(v.as_tensor()).cloned().expect("grad");
        check("dx", &grad(&g16, &x), &grad(&g32, &x), ga.matmul(&wa.t()?)?, o)?;
        check("dW", &grad(&g16, &w), &grad(&g32, &w), xa.t()?.matmul(&ga)?, r)?;
        Ok(())
    }

    /// Detached weights get no gradient, data inputs get none either.
    #[test]
    fn skips_gradients_nobody_needs() -> candle_core::Result<()> {
        let dev = &Device::Cpu;
        let x = Var::from_vec(ramp(6, 0.1), (2, 3), dev)?;
        let w = Var::from_vec(ramp(6, 0.1), (3, 2), dev)?;
        let b = Var::from_vec(vec![0.1f32, -0.1], 2, dev)?;
        let y = x.as_tensor().apply_op3(&w.as_detached_tensor(), &b.as_detached_tensor(), LinearOp { relu: false, bf16: false })?;
        let g = y.sum_all()?.backward()?;
        assert!(g.get(x.as_tensor()).is_some());
        assert!(g.get(w.as_tensor()).is_none() && g.get(b.as_tensor()).is_none());
        Ok(())
    }
}
