//! Adam without weight decay, as torch.optim.Adam (β = (0.9, 0.999), ε = 1e-8): the update runs in
//! one fused pass over each parameter, in place, and its moments are plain state that checkpoints
//! save. It owns its parameters' gradient buffers (`param_grads`), which the fused layers write,
//! and lends its step to the backward for the gradients made in pieces (`StepInBackward`).
use super::param_grads::{ParamGrads, StepInBackward};
use super::params::{ParamSet, Polyak, averaged, polyak, polyak_weights};
use super::{blas, tensor_storage, vector_loops};
use rayon::prelude::*;
use anyhow::{Context, Result};
use candle_core::backprop::GradStore;
use candle_core::{Device, Tensor};
use std::collections::HashMap;
use std::sync::Arc;

const BETA1: f64 = 0.9;
const BETA2: f64 = 0.999;
const EPS: f64 = 1e-8;
/// Parameters per piece when a large tensor's step is shared over the learner's threads.
const PAR_CHUNK: usize = 64 * 1024;

/// One step's scalars, shared by every element.
#[derive(Clone, Copy)]
struct StepConstants {
    step_size: f32,
    bc2_sqrt: f32,
    b1: f32,
    b2: f32,
    eps: f32,
    /// The Polyak average's weights, (1 − τ, τ), when this step averages.
    keep: f32,
    take: f32,
}

impl StepConstants {
    fn new(lr: f64, step: u64, tau: f64) -> Self {
        let bc1 = 1.0 - BETA1.powi(step as i32);
        let bc2 = 1.0 - BETA2.powi(step as i32);
        let (keep, take) = polyak_weights(tau);
        Self { step_size: (lr / bc1) as f32, bc2_sqrt: bc2.sqrt() as f32, b1: BETA1 as f32, b2: BETA2 as f32, eps: EPS as f32, keep, take }
    }

    /// `step`, or `step_averaging` when handed a target, at AVX2 width where the CPU has it.
    fn run(self, theta: &mut [f32], m: &mut [f32], v: &mut [f32], g: &[f32], target: Option<&mut [f32]>) {
        match target {
            None => vector_loops::run(|| self.step(theta, m, v, g)),
            Some(a) => vector_loops::run(|| self.step_averaging(theta, m, v, g, a)),
        }
    }

    /// `step`, then in the same pass the Polyak average target ← keep·target + take·θ on the
    /// new θ (`params::averaged`, `polyak`'s own expression: the same bits as averaging after).
    #[inline(always)]
    fn step_averaging(self, theta: &mut [f32], m: &mut [f32], v: &mut [f32], g: &[f32], target: &mut [f32]) {
        let (keep, take) = (self.keep, self.take);
        for ((((t, m), v), &g), a) in theta.iter_mut().zip(m.iter_mut()).zip(v.iter_mut()).zip(g).zip(target.iter_mut()) {
            self.element(t, m, v, g);
            *a = averaged(*a, *t, keep, take);
        }
    }

    #[inline(always)]
    fn step(self, theta: &mut [f32], m: &mut [f32], v: &mut [f32], g: &[f32]) {
        // Zipped iterators carry no bounds checks, so this loop vectorises.
        for (((t, m), v), &g) in theta.iter_mut().zip(m.iter_mut()).zip(v.iter_mut()).zip(g) {
            self.element(t, m, v, g);
        }
    }

    /// torch's update of one element: m ← β₁m + (1−β₁)g, v ← β₂v + (1−β₂)g²,
    /// θ ← θ − step·m / (√v / √(1−β₂ᵗ) + ε).
    #[inline(always)]
    fn element(self, t: &mut f32, m: &mut f32, v: &mut f32, g: f32) {
        let Self { step_size, bc2_sqrt, b1, b2, eps, .. } = self;
        *m = b1 * *m + (1.0 - b1) * g;
        *v = b2 * *v + (1.0 - b2) * g * g;
        *t -= step_size * *m / (v.sqrt() / bc2_sqrt + eps);
    }
}

/// `k.run` on one parameter, split over the learner's threads when it is large (element by
/// element, so the split changes no bit).
fn step_parameter(k: StepConstants, theta: &mut [f32], m: &mut [f32], v: &mut [f32], g: &[f32], target: Option<&mut [f32]>) {
    if blas::threads() <= 1 || theta.len() < 2 * PAR_CHUNK {
        return k.run(theta, m, v, g, target);
    }
    let parts = theta.par_chunks_mut(PAR_CHUNK).zip(m.par_chunks_mut(PAR_CHUNK)).zip(v.par_chunks_mut(PAR_CHUNK)).zip(g.par_chunks(PAR_CHUNK));
    match target {
        None => parts.for_each(|(((t, m), v), g)| k.run(t, m, v, g, None)),
        Some(a) => parts.zip(a.par_chunks_mut(PAR_CHUNK)).for_each(|((((t, m), v), g), a)| k.run(t, m, v, g, Some(a))),
    }
}

pub struct Adam {
    pub lr: f64,
    step: u64,
    /// Per parameter: its first and second moments.
    moments: Vec<[Vec<f32>; 2]>,
    grads: ParamGrads,
    /// When set, each step replaces it with the gradients it stepped on, by parameter name
    /// (the fidelity test compares them with Stable-Baselines3's before Adam reshapes them). The
    /// step is the same with or without it: the pieces stepped in the backward are copied out.
    pub last_grads: Option<HashMap<String, Vec<f32>>>,
    /// Step the gradients made in pieces inside the backward (always, but in the tests that
    /// show it equals stepping after on the whole gradient).
    in_backward: bool,
}

impl Adam {
    pub fn new(params: &ParamSet, lr: f64) -> Self {
        let zeros = |v: &candle_core::Var| vec![0.0f32; v.elem_count()];
        Self { lr, step: 0, moments: params.vars.iter().map(|v| [zeros(v), zeros(v)]).collect(), grads: ParamGrads::new(&params.vars), last_grads: None, in_backward: true }
    }

    /// Backpropagates `loss` and takes one step on `params` (those this optimizer was made for):
    /// in the backward for the gradients made in pieces, after it for the rest.
    pub fn minimize(&mut self, params: &ParamSet, loss: &Tensor) -> Result<()> {
        self.minimize_averaging(params, loss, None)
    }

    /// `minimize`, and with `average` each parameter averaged into its Polyak target after its
    /// step, in the step's own pass (the new θ is still in registers; read again for a pass of
    /// its own it was a third of the average's memory traffic).
    pub fn minimize_averaging(&mut self, params: &ParamSet, loss: &Tensor, average: Option<Polyak>) -> Result<()> {
        if let Some(p) = average {
            anyhow::ensure!(p.targets.len() == params.vars.len(), "{} Polyak targets for {} parameters", p.targets.len(), params.vars.len());
        }
        self.step += 1;
        let k = StepConstants::new(self.lr, self.step, average.map_or(0.0, |p| p.tau));
        let lend = self.in_backward.then(|| StepInBackward {
            step: Arc::new(move |t, m, v, g, a| k.run(t, m, v, g, a)),
            state: std::mem::take(&mut self.moments),
            targets: average.map(|p| p.targets.to_vec()),
            record: self.last_grads.is_some(),
        });
        let (store, lent) = self.grads.backward_stepping(&params.sink, loss, lend);
        if let Some(lent) = lent {
            self.moments = lent.state;
        }
        self.step_the_rest(params, &store?, k, average)
    }

    /// The step (and average) on every parameter that was not stepped in the backward. One the
    /// loss never touched keeps its value and moments, as torch skips parameters whose grad is
    /// None, and is still averaged.
    fn step_the_rest(&mut self, params: &ParamSet, grads: &GradStore, k: StepConstants, average: Option<Polyak>) -> Result<()> {
        anyhow::ensure!(self.moments.len() == params.vars.len(), "Adam's moments were lost in a failed backward");
        if let Some(seen) = self.last_grads.as_mut() {
            seen.clear();
        }
        for (i, var) in params.vars.iter().enumerate() {
            let target = average.map(|p| &p.targets[i]);
            if self.grads.stepped(i) {
                if let Some(seen) = self.last_grads.as_mut() {
                    seen.insert(params.names[i].clone(), self.grads.get(i).context("a gradient stepped in the backward was not recorded")?.to_vec());
                }
                anyhow::ensure!(grads.get(var.as_tensor()).is_none(), "parameter {} was stepped in the backward and also has a gradient from candle", params.names[i]);
                continue;
            }
            // The fused layers' gradients are in the buffers, any other op's in candle's store;
            // a parameter read by both (none of the networks' is) gets their sum.
            let stored = grads.get(var.as_tensor()).map(|g| tensor_storage::read(g, |g| g.to_vec())).transpose()?;
            let summed;
            let g: &[f32] = match (self.grads.get(i), &stored) {
                (None, None) => {
                    if let (Some(t), Some(p)) = (target, average) {
                        polyak(&mut [t.clone()], &[var.as_tensor().clone()], p.tau)?;
                    }
                    continue;
                }
                (Some(d), None) => d,
                (None, Some(s)) => s,
                (Some(d), Some(s)) => {
                    summed = d.iter().zip(s).map(|(a, b)| a + b).collect::<Vec<f32>>();
                    &summed
                }
            };
            let [m, v] = &mut self.moments[i];
            if let Some(seen) = self.last_grads.as_mut() {
                seen.insert(params.names[i].clone(), g.to_vec());
            }
            anyhow::ensure!(g.len() == m.len() && var.elem_count() == m.len() && target.is_none_or(|t| t.elem_count() == m.len()), "gradient, parameter and target sizes differ");
            let mut averaged = Ok(());
            tensor_storage::rewrite(var.as_tensor(), |theta| match target {
                None => step_parameter(k, theta, m, v, g, None),
                Some(t) => averaged = tensor_storage::rewrite(t, |a| step_parameter(k, theta, m, v, g, Some(a))),
            })?;
            averaged?;
        }
        Ok(())
    }

    pub fn save_into(&self, prefix: &str, params: &ParamSet, map: &mut HashMap<String, Tensor>) -> Result<()> {
        anyhow::ensure!(self.moments.len() == params.names.len(), "Adam's moments were lost in a failed backward");
        for (i, name) in params.names.iter().enumerate() {
            let [m, v] = &self.moments[i];
            map.insert(format!("{prefix}.m.{name}"), Tensor::from_slice(m, m.len(), &Device::Cpu)?);
            map.insert(format!("{prefix}.v.{name}"), Tensor::from_slice(v, v.len(), &Device::Cpu)?);
        }
        map.insert(format!("{prefix}.step"), Tensor::new(&[self.step as f32], &Device::Cpu)?);
        Ok(())
    }

    pub fn load_from(&mut self, prefix: &str, params: &ParamSet, map: &HashMap<String, Tensor>) -> Result<()> {
        let get = |key: String, len: usize| -> Result<Vec<f32>> {
            let t = map.get(&key).with_context(|| format!("optimizer state {key} is missing"))?;
            let v = t.flatten_all()?.to_vec1::<f32>()?;
            anyhow::ensure!(v.len() == len, "optimizer state {key} has {} values, expected {len}", v.len());
            Ok(v)
        };
        for (i, name) in params.names.iter().enumerate() {
            let len = self.moments[i][0].len();
            self.moments[i] = [get(format!("{prefix}.m.{name}"), len)?, get(format!("{prefix}.v.{name}"), len)?];
        }
        self.step = get(format!("{prefix}.step"), 1)?[0] as u64;
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::learning::chain::{ChainOp, Layer};
    use crate::learning::dense::LinearOp;
    use crate::learning::params::ParamBuilder;
    use rand::SeedableRng;
    use rand_chacha::ChaCha8Rng;

    /// A dense layer's weight large enough to be made in pieces (`blas::piece_bounds`), and its
    /// bias, drawn the same from one seed.
    fn layer(fan_in: usize, fan_out: usize) -> Result<ParamSet> {
        let mut rng = ChaCha8Rng::seed_from_u64(7);
        let mut b = ParamBuilder::new("dense", &mut rng);
        b.uniform("w", &[fan_in, fan_out], 0.05)?;
        b.uniform("b", &[fan_out], 0.05)?;
        b.build()
    }

    fn values(p: &ParamSet) -> Result<Vec<Vec<f32>>> {
        p.vars.iter().map(|v| Ok(v.as_tensor().flatten_all()?.to_vec1::<f32>()?)).collect()
    }

    /// ½‖x·W + b‖², from each input in `xs` (a weight read twice when there are two), the
    /// layer built as the networks build it (a chain of one, with the set's sink).
    fn loss(p: &ParamSet, xs: &[&Tensor]) -> Result<Tensor> {
        let op = || ChainOp::new(vec![Layer::Dense(LinearOp { relu: false, bf16: false })], Vec::new(), Some(p.sink.clone()));
        let mut total = Tensor::zeros((), candle_core::DType::F32, &Device::Cpu)?;
        for x in xs {
            total = (total + (x.apply_op3(p.vars[0].as_tensor(), p.vars[1].as_tensor(), op()?)?.sqr()?.sum_all()? * 0.5)?)?;
        }
        Ok(total)
    }

    /// Stepped in the backward piece by piece as each piece of the gradient is made, Adam leaves
    /// the same parameters and moments, bit for bit, as stepping after the backward on the whole
    /// gradient, over three steps; recording the gradients (`last_grads`) changes no bit and
    /// records those of stepping after.
    #[test]
    fn stepping_in_the_backward_equals_stepping_after() -> Result<()> {
        let (rows, fan_in, fan_out) = (8, 1100, 256);
        assert!(blas::piece_bounds(fan_in, fan_out, rows).len() > 3, "the weight must be made in pieces");
        let (during, after) = (layer(fan_in, fan_out)?, layer(fan_in, fan_out)?);
        let (mut adam_during, mut adam_after) = (Adam::new(&during, 1e-3), Adam::new(&after, 1e-3));
        adam_after.in_backward = false;
        adam_during.last_grads = Some(HashMap::new());
        adam_after.last_grads = Some(HashMap::new());
        let x = Tensor::from_vec((0..rows * fan_in).map(|i| ((i * 37 % 29) as f32 - 14.0) * 0.01).collect(), (rows, fan_in), &Device::Cpu)?;
        let start = values(&during)?;
        for _ in 0..3 {
            adam_during.minimize(&during, &loss(&during, &[&x])?)?;
            adam_after.minimize(&after, &loss(&after, &[&x])?)?;
            assert!(adam_during.grads.stepped(0) && !adam_after.grads.stepped(0), "only the first steps the weight in the backward");
            assert_eq!(adam_during.last_grads, adam_after.last_grads, "recorded gradients");
        }
        assert_eq!(adam_during.last_grads.as_ref().map(HashMap::len), Some(2), "both gradients recorded");
        assert_ne!(values(&during)?[0], start[0], "the weight must move");
        assert_eq!(values(&during)?, values(&after)?, "parameters");
        assert_eq!(adam_during.moments, adam_after.moments, "moments");
        Ok(())
    }

    /// Averaged into Polyak targets in the step's own pass (in the backward for the weight made
    /// in pieces, after it when stepping in the backward is off), the parameters and
    /// targets are those of stepping first and then `params::polyak`, bit for bit; a parameter
    /// the loss never reads is averaged all the same.
    #[test]
    fn averaging_in_the_step_equals_averaging_after() -> Result<()> {
        let (rows, fan_in, fan_out) = (8, 1100, 256);
        let x = Tensor::from_vec((0..rows * fan_in).map(|i| ((i * 37 % 29) as f32 - 14.0) * 0.01).collect(), (rows, fan_in), &Device::Cpu)?;
        let with_spare = || -> Result<ParamSet> {
            let mut rng = ChaCha8Rng::seed_from_u64(7);
            let mut b = ParamBuilder::new("dense", &mut rng);
            b.uniform("w", &[fan_in, fan_out], 0.05)?;
            b.uniform("b", &[fan_out], 0.05)?;
            b.uniform("unread", &[5], 0.05)?;
            b.build()
        };
        let tau = 0.3;
        let mut ends = Vec::new();
        for variant in ["in the backward", "after the backward", "polyak after"] {
            let p = with_spare()?;
            let targets: Vec<Tensor> = p.vars.iter().map(|v| Ok((v.as_tensor() * 0.5)?.copy()?)).collect::<Result<_>>()?;
            let mut adam = Adam::new(&p, 1e-2);
            adam.in_backward = variant != "after the backward";
            for _ in 0..3 {
                let l = loss(&p, &[&x])?;
                if variant == "polyak after" {
                    adam.minimize(&p, &l)?;
                    polyak(&mut targets.clone(), &p.live(), tau)?;
                } else {
                    adam.minimize_averaging(&p, &l, Some(Polyak { targets: &targets, tau }))?;
                }
            }
            assert_eq!(adam.grads.stepped(0), variant != "after the backward", "{variant}");
            let t: Vec<Vec<f32>> = targets.iter().map(|t| Ok(t.flatten_all()?.to_vec1::<f32>()?)).collect::<Result<_>>()?;
            ends.push((variant, values(&p)?, t));
        }
        let (_, params, targets) = &ends[2];
        assert!(targets[2].iter().zip(&params[2]).all(|(t, p)| t != p) && targets[0] != params[0], "targets must trail the parameters");
        for (variant, p, t) in &ends[..2] {
            assert_eq!(p, params, "parameters, {variant}");
            assert_eq!(t, targets, "targets, {variant}");
        }
        Ok(())
    }

    /// A weight stepped in the backward cannot also take a second gradient (it would be stepped
    /// on half its gradient); stepping after, the two are summed.
    #[test]
    fn a_weight_read_twice_is_refused_in_the_backward_and_summed_after() -> Result<()> {
        let (rows, fan_in, fan_out) = (8, 1100, 256);
        let x = Tensor::from_vec((0..rows * fan_in).map(|i| ((i * 13 % 17) as f32 - 8.0) * 0.01).collect(), (rows, fan_in), &Device::Cpu)?;
        let x2 = (&x * 0.5)?;
        let p = layer(fan_in, fan_out)?;
        let err = Adam::new(&p, 1e-3).minimize(&p, &loss(&p, &[&x, &x2])?).err().context("a second gradient must be refused")?;
        assert!(format!("{err:#}").contains("second gradient"), "{err:#}");
        let p = layer(fan_in, fan_out)?;
        let plain = loss(&p, &[&x, &x2])?.backward()?;
        let want = plain.get(p.vars[0].as_tensor()).context("plain gradient")?.flatten_all()?.to_vec1::<f32>()?;
        let mut after = Adam::new(&p, 1e-3);
        after.in_backward = false;
        after.last_grads = Some(HashMap::new());
        after.minimize(&p, &loss(&p, &[&x, &x2])?)?;
        let got = &after.last_grads.as_ref().context("gradients kept")?["dense.w"];
        let worst = want.iter().zip(got).map(|(a, b)| (a - b).abs() / a.abs().max(1e-3)).fold(0.0f32, f32::max);
        assert!(worst < 1e-5, "summed gradient off by {worst}");
        Ok(())
    }
}
