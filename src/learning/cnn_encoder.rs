//! The PFR encoder's CNN (conv1 → conv2 → dense, a ReLU after each) as one autograd node.
//!
//! As three nodes, candle's backward met each convolution's output gradient (at grid 15 and
//! batch 256: 2.8 and 4 MB) with a fresh zero tensor and an add pass before handing it on:
//! serial work on every encoder backward, which the second learner thread waits out. Here the
//! activations stay inside the op and each layer's backward hands its input gradient straight
//! to the layer below. The layers compute exactly what they computed as separate nodes (the
//! same `Conv3x3` and `LinearOp` passes, in the same order; 0 + g is g), so results are the
//! same bits.
//!
//! The op's inputs are the grid and the dense layer's weights, so candle tracks it and hands
//! the dense gradients on as any fused layer's. The convolutions' weights are held by the op,
//! out of candle's sight: their gradients can only land in the update's buffers
//! (`param_grads`), and a backward without them is an error rather than a silent gap.
use super::conv::Conv3x3;
use super::fused::LinearOp;
use super::inplace::{slice, with_data};
use super::scratch;
use candle_core::{CpuStorage, CustomOp3, Layout, Shape, Tensor};
use std::sync::Mutex;

pub struct CnnEncoderOp {
    conv1: Conv3x3,
    conv2: Conv3x3,
    dense: LinearOp,
    /// conv1's weights and bias, then conv2's.
    conv_params: [Tensor; 4],
    /// The two convolutions' outputs, kept from the forward for the backward.
    acts: Mutex<Option<(Vec<f32>, Vec<f32>)>>,
}

impl CnnEncoderOp {
    /// The op over these layers; the convolution parameters must all track gradients or none
    /// (live weights or a detached view), as the dense ones the op is applied to.
    pub fn new(conv1: Conv3x3, conv2: Conv3x3, dense: LinearOp, conv_params: [Tensor; 4]) -> Self {
        Self { conv1, conv2, dense, conv_params, acts: Mutex::new(None) }
    }
}

impl Drop for CnnEncoderOp {
    /// The activations go back for the next forward's (see `scratch`).
    fn drop(&mut self) {
        if let Some((h1, h2)) = self.acts.get_mut().unwrap_or_else(|e| e.into_inner()).take() {
            scratch::give(h1);
            scratch::give(h2);
        }
    }
}

/// A convolution gradient candle was handed back means no `ParamGrads` backward was running.
fn landed(grads: [Option<Tensor>; 2]) -> candle_core::Result<()> {
    if grads.iter().any(Option::is_some) {
        candle_core::bail!("the CNN encoder's convolution gradients need an optimizer's buffers (a ParamGrads backward)");
    }
    Ok(())
}

impl CustomOp3 for CnnEncoderOp {
    fn name(&self) -> &'static str {
        "cnn_encoder"
    }

    fn cpu_fwd(&self, xs: &CpuStorage, xl: &Layout, ws: &CpuStorage, wl: &Layout, bs: &CpuStorage, bl: &Layout) -> candle_core::Result<(CpuStorage, Shape)> {
        let (&[b, _], &[fan_in, fan_out]) = (xl.dims(), wl.dims()) else { candle_core::bail!("cnn encoder: the grid must be [B, M·M] and the dense W [in, out]") };
        let [w1, b1, w2, b2] = &self.conv_params;
        let grid = slice(xs, xl, "grid")?;
        let h1 = with_data(w1, |w| with_data(b1, |bias| self.conv1.forward_slices(grid, w, bias, b, bias.len())))?;
        let h2 = with_data(w2, |w| with_data(b2, |bias| self.conv2.forward_slices(&h1, w, bias, b, bias.len())))?;
        if h2.len() != b * fan_in || bl.dims() != [fan_out] {
            candle_core::bail!("cnn encoder: {} conv features per image, dense W {:?} and b {:?}", h2.len() / b.max(1), wl.dims(), bl.dims());
        }
        let f = self.dense.forward_slices(&h2, slice(ws, wl, "W")?, slice(bs, bl, "b")?, b, fan_in, fan_out)?;
        *self.acts.lock().unwrap_or_else(|e| e.into_inner()) = Some((h1, h2));
        Ok((CpuStorage::F32(f), Shape::from((b, fan_out))))
    }

    fn bwd(&self, grid: &Tensor, w: &Tensor, b: &Tensor, res: &Tensor, grad: &Tensor) -> candle_core::Result<(Option<Tensor>, Option<Tensor>, Option<Tensor>)> {
        let acts = self.acts.lock().unwrap_or_else(|e| e.into_inner());
        let Some((h1, h2)) = acts.as_ref() else { candle_core::bail!("cnn encoder: backward without its forward's activations") };
        let [w1, b1, w2, b2] = &self.conv_params;
        let convs_learn = w1.track_op() || w2.track_op();
        let (dh2, dw, db) = with_data(res, |f| with_data(grad, |g| self.dense.backward_slices(h2, w, b, f, g, convs_learn)))?;
        if let Some(dh2) = dh2 {
            let (dh1, dw2, db2) = self.conv2.backward_slices(h1, w2, b2, h2, &dh2, w1.track_op())?;
            scratch::give(dh2);
            landed([dw2, db2])?;
            if let Some(dh1) = dh1 {
                let (_, dw1, db1) = with_data(grid, |x| self.conv1.backward_slices(x, w1, b1, h1, &dh1, false))?;
                landed([dw1, db1])?;
            }
        }
        Ok((None, dw, db))
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::learning::conv::out_side;
    use crate::learning::param_grads::ParamGrads;
    use anyhow::{Context, Result};
    use candle_core::{Device, Var};

    fn ramp(n: usize, s: f32) -> Vec<f32> {
        (0..n).map(|i| ((i * 37 % 23) as f32 - 11.0) * s).collect()
    }

    /// One op gives the values, and the six parameter gradients, of the three layers as separate
    /// nodes, bit for bit (on 1 and 2 threads, and with conv2 on the direct kernels where the
    /// CPU has them); outside an optimizer's backward it refuses rather than drop conv gradients.
    #[test]
    fn equals_its_three_layers_as_separate_nodes() -> Result<()> {
        let dev = &Device::Cpu;
        let (b, side) = (24, 9);
        let (s1, s2) = (out_side(side), out_side(out_side(side)));
        let shapes: [&[usize]; 6] = [&[9, 16], &[16], &[144, 32], &[32], &[s2 * s2 * 32, 24], &[24]];
        let vars: Vec<Var> = shapes.iter().enumerate().map(|(i, s)| Var::from_vec(ramp(s.iter().product(), 0.02 + 0.01 * i as f32), *s, dev)).collect::<candle_core::Result<_>>()?;
        let t: Vec<&Tensor> = vars.iter().map(|v| v.as_tensor()).collect();
        let grid = Tensor::from_vec(ramp(b * side * side, 0.1), (b, side * side), dev)?;
        let weights = Tensor::from_vec(ramp(b * 24, 0.3), (b, 24), dev)?;
        let dense = LinearOp { relu: true, bf16: false };
        for threads in [1, 2] {
            let conv1 = Conv3x3 { h: side, w: side, c: 1, relu: true, threads, bf16: false };
            let conv2 = Conv3x3 { h: s1, w: s1, c: 16, relu: true, threads, bf16: false };
            let layered = grid.apply_op3(t[0], t[1], conv1)?.apply_op3(t[2], t[3], conv2)?.apply_op3(t[4], t[5], dense)?;
            let op = CnnEncoderOp::new(conv1, conv2, dense, [t[0].clone(), t[1].clone(), t[2].clone(), t[3].clone()]);
            let fused = grid.apply_op3(t[4], t[5], op)?;
            assert_eq!(fused.flatten_all()?.to_vec1::<f32>()?, layered.flatten_all()?.to_vec1::<f32>()?, "{threads} threads: values");
            let grads = |f: &Tensor| -> Result<Vec<Vec<f32>>> {
                let mut g = ParamGrads::new(&vars);
                g.backward(&(f * &weights)?.sum_all()?)?;
                (0..6).map(|i| g.get(i).map(<[f32]>::to_vec).with_context(|| format!("parameter {i} has no gradient"))).collect()
            };
            let (want, got) = (grads(&layered)?, grads(&fused)?);
            for (i, (w, g)) in want.iter().zip(&got).enumerate() {
                assert!(w.iter().any(|v| *v != 0.0), "parameter {i}: zero gradient proves nothing");
                assert_eq!(g, w, "{threads} threads: parameter {i}'s gradient");
            }
            let err = (fused * &weights)?.sum_all()?.backward().err().context("a plain backward must fail")?;
            assert!(err.to_string().contains("ParamGrads"), "{err}");
        }
        Ok(())
    }
}
