//! Adam without weight decay, as torch.optim.Adam (β = (0.9, 0.999), ε = 1e-8): the update runs in
//! one fused pass over each parameter, in place, and its moments are plain state that checkpoints
//! save. It owns its parameters' gradient buffers (`param_grads`), which the fused layers write.
use super::param_grads::ParamGrads;
use super::params::ParamSet;
use super::{blas, inplace, wide};
use rayon::prelude::*;
use anyhow::{Context, Result};
use candle_core::backprop::GradStore;
use candle_core::{Device, Tensor};
use std::collections::HashMap;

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
}

impl StepConstants {
    fn new(lr: f64, step: u64) -> Self {
        let bc1 = 1.0 - BETA1.powi(step as i32);
        let bc2 = 1.0 - BETA2.powi(step as i32);
        Self { step_size: (lr / bc1) as f32, bc2_sqrt: bc2.sqrt() as f32, b1: BETA1 as f32, b2: BETA2 as f32, eps: EPS as f32 }
    }

    /// torch's update, element by element: m ← β₁m + (1−β₁)g, v ← β₂v + (1−β₂)g²,
    /// θ ← θ − step·m / (√v / √(1−β₂ᵗ) + ε).
    #[inline(always)]
    fn step(self, theta: &mut [f32], m: &mut [f32], v: &mut [f32], g: &[f32]) {
        let Self { step_size, bc2_sqrt, b1, b2, eps } = self;
        // Zipped iterators carry no bounds checks, so this loop vectorises.
        for (((t, m), v), &g) in theta.iter_mut().zip(m.iter_mut()).zip(v.iter_mut()).zip(g) {
            *m = b1 * *m + (1.0 - b1) * g;
            *v = b2 * *v + (1.0 - b2) * g * g;
            *t -= step_size * *m / (v.sqrt() / bc2_sqrt + eps);
        }
    }
}

pub struct Adam {
    pub lr: f64,
    step: u64,
    m: Vec<Vec<f32>>,
    v: Vec<Vec<f32>>,
    grads: ParamGrads,
    /// When set, each step replaces it with the gradients it stepped on, by parameter name
    /// (the fidelity test compares them with Stable-Baselines3's before Adam reshapes them).
    pub last_grads: Option<HashMap<String, Vec<f32>>>,
}

impl Adam {
    pub fn new(params: &ParamSet, lr: f64) -> Self {
        let zeros = || params.vars.iter().map(|v| vec![0.0f32; v.elem_count()]).collect();
        Self { lr, step: 0, m: zeros(), v: zeros(), grads: ParamGrads::new(&params.vars), last_grads: None }
    }

    /// Backpropagates `loss` and takes one step on `params` (those this optimizer was made for).
    pub fn minimize(&mut self, params: &ParamSet, loss: &Tensor) -> Result<()> {
        let store = self.grads.backward(loss)?;
        self.step(params, &store)
    }

    /// One step on every parameter that has a gradient (a parameter the loss never touched keeps
    /// its value and moments, as torch skips parameters whose grad is None).
    fn step(&mut self, params: &ParamSet, grads: &GradStore) -> Result<()> {
        self.step += 1;
        let k = StepConstants::new(self.lr, self.step);
        if let Some(seen) = self.last_grads.as_mut() {
            seen.clear();
        }
        for (i, var) in params.vars.iter().enumerate() {
            // The fused layers' gradients are in the buffers, any other op's in candle's store;
            // a parameter read by both (none of the networks' is) gets their sum.
            let stored = grads.get(var.as_tensor()).map(|g| inplace::read(g, |g| g.to_vec())).transpose()?;
            let summed;
            let g: &[f32] = match (self.grads.get(i), &stored) {
                (None, None) => continue,
                (Some(d), None) => d,
                (None, Some(s)) => s,
                (Some(d), Some(s)) => {
                    summed = d.iter().zip(s).map(|(a, b)| a + b).collect::<Vec<f32>>();
                    &summed
                }
            };
            let (m, v) = (&mut self.m[i], &mut self.v[i]);
            if let Some(seen) = self.last_grads.as_mut() {
                seen.insert(params.names[i].clone(), g.to_vec());
            }
            anyhow::ensure!(g.len() == m.len() && var.elem_count() == m.len(), "gradient and parameter sizes differ");
            inplace::rewrite(var.as_tensor(), |theta| {
                // Element by element, so splitting it over the learner's threads changes no bit.
                if blas::threads() > 1 && theta.len() >= 2 * PAR_CHUNK {
                    let parts = theta.par_chunks_mut(PAR_CHUNK).zip(m.par_chunks_mut(PAR_CHUNK)).zip(v.par_chunks_mut(PAR_CHUNK)).zip(g.par_chunks(PAR_CHUNK));
                    parts.for_each(|(((t, m), v), g)| wide::run(|| k.step(t, m, v, g)));
                } else {
                    wide::run(|| k.step(theta, m, v, g));
                }
            })?;
        }
        Ok(())
    }

    pub fn save_into(&self, prefix: &str, params: &ParamSet, map: &mut HashMap<String, Tensor>) -> Result<()> {
        for (i, name) in params.names.iter().enumerate() {
            map.insert(format!("{prefix}.m.{name}"), Tensor::from_slice(&self.m[i], self.m[i].len(), &Device::Cpu)?);
            map.insert(format!("{prefix}.v.{name}"), Tensor::from_slice(&self.v[i], self.v[i].len(), &Device::Cpu)?);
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
            let len = self.m[i].len();
            self.m[i] = get(format!("{prefix}.m.{name}"), len)?;
            self.v[i] = get(format!("{prefix}.v.{name}"), len)?;
        }
        self.step = get(format!("{prefix}.step"), 1)?[0] as u64;
        Ok(())
    }
}
