//! A chain of layers (convolutions, dense layers and layer norms, each with its activation) as
//! one autograd node: the PFR encoder's convolutions → dense, and each MLP (the actor's trunk,
//! every Q-head).
//!
//! As one node per layer, candle's backward met each inner activation's gradient with a fresh
//! zero tensor and an add pass before handing it on (at batch 256: 2.8 and 4 MB for the two
//! convolution outputs, 256 KB for each hidden layer): serial work on every backward. Here the
//! activations stay inside the op and each layer's backward hands its input gradient straight
//! to the layer below. The layers compute exactly what they computed as separate nodes (the
//! same `Conv3x3` and `LinearOp` passes, in the same order; 0 + g is g), so results are the
//! same bits.
//!
//! The op's inputs are the chain's input and the last layer's weights, so candle tracks it and
//! hands the input's and the last layer's gradients on as any fused layer's. The inner layers'
//! weights are held by the op, out of candle's sight: their gradients can only land in the
//! update's buffers (`param_grads`), and a backward without them is an error rather than a
//! silent gap.
use super::conv::Conv3x3;
use super::dense::LinearOp;
use super::layer_norm::LayerNormOp;
use super::tensor_storage::{slice, with_data};
use super::param_grads::{GradSink, LayerGrads};
use super::scratch;
use candle_core::{CpuStorage, CustomOp3, Layout, Shape, Tensor};
use std::sync::Mutex;

/// One layer of a chain, with its activation.
#[derive(Debug, Clone, Copy)]
pub enum Layer {
    Conv(Conv3x3),
    Dense(LinearOp),
    /// Its "weights and bias" are γ and β.
    Norm(LayerNormOp),
}

impl Layer {
    /// Its output for `rows` inputs, from weights w and bias b (b's length is its width).
    fn forward(&self, x: &[f32], w: &[f32], b: &[f32], rows: usize) -> candle_core::Result<Vec<f32>> {
        match self {
            Layer::Conv(c) => c.forward_slices(x, w, b, rows, b.len()),
            // forward_slices checks every length against these.
            Layer::Dense(d) => d.forward_slices(x, w, b, rows, x.len() / rows.max(1), b.len()),
            Layer::Norm(n) => n.forward_slices(x, w, b, rows),
        }
    }

    #[allow(clippy::too_many_arguments)]
    fn backward(&self, x: &[f32], w: &Tensor, b: &Tensor, y: &[f32], g: &[f32], want_dx: bool, sink: Option<&GradSink>) -> candle_core::Result<LayerGrads> {
        match self {
            Layer::Conv(c) => c.backward_slices(x, w, b, y, g, want_dx, sink),
            Layer::Dense(d) => d.backward_slices(x, w, b, y, g, want_dx, sink),
            Layer::Norm(n) => n.backward_slices(x, w, b, y, g, want_dx, sink),
        }
    }
}

pub struct ChainOp {
    layers: Vec<Layer>,
    /// Weights and bias of every layer but the last (whose are the op's inputs).
    held: Vec<[Tensor; 2]>,
    /// Every layer's output but the last's, kept from the forward for the backward.
    acts: Mutex<Option<Vec<Vec<f32>>>>,
    /// Where the weights' gradients go when their optimizer's backward runs (live weights).
    sink: Option<GradSink>,
}

impl ChainOp {
    /// The op over `layers` (at least one); `held` are the parameters of all but the last, which
    /// must track gradients alike with the last layer's (live weights or a detached view), and
    /// `sink` is their parameter set's when they are live.
    pub fn new(layers: Vec<Layer>, held: Vec<[Tensor; 2]>, sink: Option<GradSink>) -> candle_core::Result<Self> {
        if layers.is_empty() || held.len() + 1 != layers.len() {
            candle_core::bail!("layer chain: {} layers with {} held parameter pairs", layers.len(), held.len());
        }
        Ok(Self { layers, held, acts: Mutex::new(None), sink })
    }
}

impl Drop for ChainOp {
    /// The activations go back for the next forward's (see `scratch`).
    fn drop(&mut self) {
        for a in self.acts.get_mut().unwrap_or_else(|e| e.into_inner()).take().unwrap_or_default() {
            scratch::give(a);
        }
    }
}

/// A held layer's gradient candle was handed back means no optimizer's backward was running
/// on its parameters (the op has no sink, or the sink was closed).
fn landed(grads: [Option<Tensor>; 2]) -> candle_core::Result<()> {
    if grads.iter().any(Option::is_some) {
        candle_core::bail!("a layer chain's inner gradients need an optimizer's buffers (a ParamGrads backward)");
    }
    Ok(())
}

impl CustomOp3 for ChainOp {
    fn name(&self) -> &'static str {
        "layer_chain"
    }

    fn cpu_fwd(&self, xs: &CpuStorage, xl: &Layout, ws: &CpuStorage, wl: &Layout, bs: &CpuStorage, bl: &Layout) -> candle_core::Result<(CpuStorage, Shape)> {
        let &[rows, _] = xl.dims() else { candle_core::bail!("layer chain: the input must be [B, features]") };
        let input = slice(xs, xl, "x")?;
        let mut acts: Vec<Vec<f32>> = Vec::with_capacity(self.held.len());
        for (layer, [w, b]) in self.layers.iter().zip(&self.held) {
            let x = acts.last().map_or(input, Vec::as_slice);
            let y = with_data(w, |w| with_data(b, |b| layer.forward(x, w, b, rows)))?;
            acts.push(y);
        }
        let x = acts.last().map_or(input, Vec::as_slice);
        let last = self.layers[self.layers.len() - 1];
        let y = last.forward(x, slice(ws, wl, "W")?, slice(bs, bl, "b")?, rows)?;
        let width = y.len() / rows.max(1);
        *self.acts.lock().unwrap_or_else(|e| e.into_inner()) = Some(acts);
        Ok((CpuStorage::F32(y), Shape::from((rows, width))))
    }

    fn bwd(&self, x: &Tensor, w: &Tensor, b: &Tensor, res: &Tensor, grad: &Tensor) -> candle_core::Result<(Option<Tensor>, Option<Tensor>, Option<Tensor>)> {
        let acts = self.acts.lock().unwrap_or_else(|e| e.into_inner());
        let Some(acts) = acts.as_ref() else { candle_core::bail!("layer chain: backward without its forward's activations") };
        // Whether anything below layer i wants a gradient: the input, or a held layer's weights.
        let mut below = vec![x.track_op(); self.layers.len()];
        for i in 1..self.layers.len() {
            below[i] = below[i - 1] || self.held[i - 1][0].track_op();
        }
        let n = self.layers.len();
        with_data(x, |xv| {
            let input = |i: usize| if i == 0 { xv } else { acts[i - 1].as_slice() };
            let (mut g, dw, db) = with_data(res, |y| with_data(grad, |g| self.layers[n - 1].backward(input(n - 1), w, b, y, g, below[n - 1], self.sink.as_ref())))?;
            for i in (0..n - 1).rev() {
                let Some(gi) = g.take() else { break };
                let [wi, bi] = &self.held[i];
                let (dx, dwi, dbi) = self.layers[i].backward(input(i), wi, bi, &acts[i], &gi, below[i], self.sink.as_ref())?;
                scratch::give(gi);
                landed([dwi, dbi])?;
                g = dx;
            }
            let dx = g.map(|g| Tensor::from_vec(g, x.dims(), x.device())).transpose()?;
            Ok((dx, dw, db))
        })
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

    fn vars(shapes: &[&[usize]]) -> candle_core::Result<Vec<Var>> {
        shapes.iter().enumerate().map(|(i, s)| Var::from_vec(ramp(s.iter().product(), 0.02 + 0.01 * i as f32), *s, &Device::Cpu)).collect()
    }

    /// The chain's output, its parameters' gradients and the input's (when it has one), as the
    /// layers give them one node each (`layered`) and as one chain.
    fn compare(input: &Tensor, layers: &[Layer], params: &[Var], input_var: Option<&Var>) -> Result<()> {
        let t: Vec<&Tensor> = params.iter().map(|v| v.as_tensor()).collect();
        let mut layered = input.clone();
        for (l, pair) in layers.iter().zip(t.chunks(2)) {
            layered = match l {
                Layer::Conv(c) => layered.apply_op3(pair[0], pair[1], *c)?,
                Layer::Dense(d) => layered.apply_op3(pair[0], pair[1], *d)?,
                Layer::Norm(n) => layered.apply_op3(pair[0], pair[1], *n)?,
            };
        }
        let n = t.len();
        let held = t[..n - 2].chunks(2).map(|p| [p[0].clone(), p[1].clone()]).collect();
        let sink = GradSink::default();
        let chained = input.apply_op3(t[n - 2], t[n - 1], ChainOp::new(layers.to_vec(), held, Some(sink.clone()))?)?;
        assert_eq!(chained.flatten_all()?.to_vec1::<f32>()?, layered.flatten_all()?.to_vec1::<f32>()?, "values");
        let weights = Tensor::from_vec(ramp(chained.elem_count(), 0.3), chained.dims(), input.device())?;
        let flat = |g: Option<&Tensor>, what: String| -> Result<Vec<f32>> { Ok(g.with_context(|| format!("{what} has no gradient"))?.flatten_all()?.to_vec1::<f32>()?) };
        let dx_of = |store: &candle_core::backprop::GradStore| input_var.map(|x| flat(store.get(x.as_tensor()), "the input".into())).transpose();
        // The layers as nodes hand candle every gradient; the chain puts its parameters' into
        // the buffers its sink holds during the backward.
        let store = (&layered * &weights)?.sum_all()?.backward()?;
        let want: Vec<Vec<f32>> = params.iter().enumerate().map(|(i, v)| flat(store.get(v.as_tensor()), format!("parameter {i}"))).collect::<Result<_>>()?;
        let want_dx = dx_of(&store)?;
        let mut g = ParamGrads::new(params);
        let store = g.backward(&sink, &(&chained * &weights)?.sum_all()?)?;
        let got: Vec<Vec<f32>> = (0..n).map(|i| g.get(i).map(<[f32]>::to_vec).with_context(|| format!("parameter {i} has no gradient"))).collect::<Result<_>>()?;
        let got_dx = dx_of(&store)?;
        for (i, (w, g)) in want.iter().zip(&got).enumerate() {
            assert!(w.iter().any(|v| *v != 0.0), "parameter {i}: zero gradient proves nothing");
            assert_eq!(g, w, "parameter {i}'s gradient");
        }
        assert_eq!(got_dx, want_dx, "input gradient");
        let err = (chained * &weights)?.sum_all()?.backward().err().context("a plain backward must fail")?;
        assert!(err.to_string().contains("ParamGrads"), "{err}");
        Ok(())
    }

    /// The PFR encoder's chain (conv1 → conv2 → dense) on data, on 1 and 2 threads, with conv2
    /// on the direct kernels where the CPU has them.
    #[test]
    fn the_encoder_chain_equals_its_layers_as_nodes() -> Result<()> {
        let (b, side) = (24, 9);
        let (s1, s2) = (out_side(side), out_side(out_side(side)));
        let params = vars(&[&[9, 16], &[16], &[144, 32], &[32], &[s2 * s2 * 32, 24], &[24]])?;
        let grid = Tensor::from_vec(ramp(b * side * side, 0.1), (b, side * side), &Device::Cpu)?;
        for threads in [1, 2] {
            let conv1 = Conv3x3 { h: side, w: side, c: 1, relu: true, threads, bf16: false };
            let conv2 = Conv3x3 { h: s1, w: s1, c: 16, relu: true, threads, bf16: false };
            let layers = [Layer::Conv(conv1), Layer::Conv(conv2), Layer::Dense(LinearOp { relu: true, bf16: false })];
            compare(&grid, &layers, &params, None).with_context(|| format!("{threads} threads"))?;
        }
        Ok(())
    }

    /// A Q-head's chain (two ReLU layers and a linear output) on an input that wants its
    /// gradient (the action, in the actor loss).
    #[test]
    fn an_mlp_chain_equals_its_layers_as_nodes_and_passes_the_input_gradient() -> Result<()> {
        let params = vars(&[&[7, 12], &[12], &[12, 12], &[12], &[12, 1], &[1]])?;
        let x = Var::from_vec(ramp(9 * 7, 0.2), (9, 7), &Device::Cpu)?;
        let relu = |relu| Layer::Dense(LinearOp { relu, bf16: false });
        compare(x.as_tensor(), &[relu(true), relu(true), relu(false)], &params, Some(&x))
    }

    /// A hidden layer with a layer norm (dense → norm + ReLU, twice, then the output layer), as
    /// `learner.layer_norm` builds the MLPs.
    #[test]
    fn a_chain_with_layer_norms_equals_its_layers_as_nodes() -> Result<()> {
        let params = vars(&[&[7, 12], &[12], &[12], &[12], &[12, 10], &[10], &[10], &[10], &[10, 1], &[1]])?;
        let x = Var::from_vec(ramp(9 * 7, 0.2), (9, 7), &Device::Cpu)?;
        let dense = |relu| Layer::Dense(LinearOp { relu, bf16: false });
        let norm = Layer::Norm(LayerNormOp { relu: true });
        compare(x.as_tensor(), &[dense(false), norm, dense(false), norm, dense(false)], &params, Some(&x))
    }
}
