//! Parameters as an ordered list of named tensors. Networks hold indices into such a list and take
//! the tensors at call time, so one network definition serves the trained weights (`Var`s, with
//! gradients), detached views of them, Polyak targets, and the frozen snapshots workers act with.
use super::param_grads::GradSink;
use anyhow::{Context, Result, bail};
use candle_core::{DType, Device, Tensor, Var};
use rand::Rng;
use rand_chacha::ChaCha8Rng;
use std::collections::HashMap;

/// The names and initial values of a network's parameters, drawn from a seeded RNG (candle's own
/// CPU RNG cannot be seeded).
pub struct ParamBuilder<'r> {
    prefix: String,
    names: Vec<String>,
    values: Vec<Tensor>,
    rng: &'r mut ChaCha8Rng,
}

impl<'r> ParamBuilder<'r> {
    pub fn new(prefix: &str, rng: &'r mut ChaCha8Rng) -> Self {
        Self { prefix: prefix.to_string(), names: Vec::new(), values: Vec::new(), rng }
    }

    /// A tensor drawn from U(-bound, bound): PyTorch's default for Linear and Conv2d weights and
    /// biases is bound = 1/sqrt(fan_in) (kaiming_uniform with a = sqrt(5)).
    pub fn uniform(&mut self, name: &str, shape: &[usize], bound: f64) -> Result<usize> {
        let n: usize = shape.iter().product();
        let data: Vec<f32> = (0..n).map(|_| self.rng.gen_range(-bound..bound) as f32).collect();
        self.push(name, Tensor::from_vec(data, shape, &Device::Cpu)?)
    }

    pub fn push(&mut self, name: &str, value: Tensor) -> Result<usize> {
        let full = format!("{}.{name}", self.prefix);
        if self.names.contains(&full) {
            bail!("duplicate parameter name {full}");
        }
        self.names.push(full);
        self.values.push(value);
        Ok(self.values.len() - 1)
    }

    pub fn build(self) -> Result<ParamSet> {
        let vars = self.values.iter().map(Var::from_tensor).collect::<candle_core::Result<Vec<_>>>()?;
        Ok(ParamSet { names: self.names, vars, sink: GradSink::default() })
    }
}

/// Trainable parameters, and the sink their fused layers' gradients go to while this set's
/// optimizer runs a backward (`Adam::minimize` opens it; see `param_grads`).
pub struct ParamSet {
    pub names: Vec<String>,
    pub vars: Vec<Var>,
    pub sink: GradSink,
}

/// A network's parameter tensors as a forward reads them, in their set's order, with the sink
/// the ops built from them write their weights' gradients to: live weights carry their set's,
/// detached views, Polyak targets and snapshots none (their ops hand candle what they compute).
#[derive(Debug, Clone, Default)]
pub struct Weights {
    tensors: Vec<Tensor>,
    sink: Option<GradSink>,
}

impl Weights {
    pub fn sink(&self) -> Option<&GradSink> {
        self.sink.as_ref()
    }
}

impl From<Vec<Tensor>> for Weights {
    fn from(tensors: Vec<Tensor>) -> Self {
        Self { tensors, sink: None }
    }
}

impl<'a> IntoIterator for &'a Weights {
    type Item = &'a Tensor;
    type IntoIter = std::slice::Iter<'a, Tensor>;
    fn into_iter(self) -> Self::IntoIter {
        self.tensors.iter()
    }
}

impl std::ops::Deref for Weights {
    type Target = [Tensor];
    fn deref(&self) -> &[Tensor] {
        &self.tensors
    }
}

impl std::ops::DerefMut for Weights {
    fn deref_mut(&mut self) -> &mut [Tensor] {
        &mut self.tensors
    }
}

impl ParamSet {
    /// The live tensors: gradients flow into the vars (through the sink, for the fused layers).
    pub fn live(&self) -> Weights {
        Weights { tensors: self.vars.iter().map(|v| v.as_tensor().clone()).collect(), sink: Some(self.sink.clone()) }
    }

    /// The same storage without gradient tracking (a critic read by the actor loss).
    pub fn detached(&self) -> Weights {
        self.vars.iter().map(|v| v.as_detached_tensor()).collect::<Vec<_>>().into()
    }

    /// Deep copies outside the autograd graph: safe to hand to another thread while the learner
    /// keeps updating. (A copy of the var itself would be a graph node holding its source, and
    /// Polyak updates built on such nodes would chain every past target together.)
    pub fn snapshot(&self) -> Result<Weights> {
        Ok(self.vars.iter().map(|v| v.as_detached_tensor().copy()).collect::<candle_core::Result<Vec<_>>>()?.into())
    }

    pub fn count(&self) -> usize {
        self.vars.iter().map(|v| v.elem_count()).sum()
    }

    /// Overwrites every var from `values` (same order and shapes).
    pub fn assign(&self, values: &[Tensor]) -> Result<()> {
        anyhow::ensure!(values.len() == self.vars.len(), "{} values for {} parameters", values.len(), self.vars.len());
        for ((v, t), name) in self.vars.iter().zip(values).zip(&self.names) {
            v.set(t).with_context(|| format!("parameter {name}"))?;
        }
        Ok(())
    }

    pub fn insert_into(&self, map: &mut HashMap<String, Tensor>) {
        for (name, v) in self.names.iter().zip(&self.vars) {
            map.insert(name.clone(), v.as_tensor().clone());
        }
    }

    /// Loads every parameter by name; a missing name or a shape mismatch is an error naming it.
    pub fn load_from(&self, map: &HashMap<String, Tensor>) -> Result<()> {
        self.assign(&self.take_like(map, "")?)
    }

    /// Tensors shaped like these parameters, looked up in a loaded file as `prefix` + name
    /// (targets are saved as "target." + name); a missing name or another shape is an error.
    /// Deep copies: targets are averaged in place, and must not write into the caller's map.
    pub fn take_like(&self, map: &HashMap<String, Tensor>, prefix: &str) -> Result<Vec<Tensor>> {
        self.names
            .iter()
            .zip(&self.vars)
            .map(|(name, var)| {
                let key = format!("{prefix}{name}");
                let t = map.get(&key).with_context(|| format!("parameter {key} is missing"))?;
                if t.dims() != var.dims() {
                    bail!("parameter {key} has shape {:?}, the network needs {:?}", t.dims(), var.dims());
                }
                Ok(t.to_dtype(DType::F32)?.copy()?)
            })
            .collect()
    }
}

/// The Polyak average's weights in f32, (keep, take) = (1 − τ, τ).
pub fn polyak_weights(tau: f64) -> (f32, f32) {
    ((1.0 - tau) as f32, tau as f32)
}

/// One element of the Polyak average: the expression both `polyak` and Adam's averaging step
/// (`Adam::minimize_averaging`) use, so that the two give the same bits.
#[inline(always)]
pub fn averaged(target: f32, online: f32, keep: f32, take: f32) -> f32 {
    keep * target + take * online
}

#[inline(always)]
fn average_into(target: &mut [f32], online: &[f32], keep: f32, take: f32) {
    for (t, o) in target.iter_mut().zip(online) {
        *t = averaged(*t, *o, keep, take);
    }
}

/// A network's Polyak targets and τ, for an optimizer that averages in its step's own pass
/// (`Adam::minimize_averaging`), as `polyak` would after it.
#[derive(Clone, Copy)]
pub struct Polyak<'a> {
    pub targets: &'a [Tensor],
    pub tau: f64,
}

/// Polyak averaging, target ← (1 − τ)·target + τ·online, as Stable-Baselines3's polyak_update.
/// In place: the targets are deep copies nothing else holds (see `snapshot`).
pub fn polyak(target: &mut [Tensor], online: &[Tensor], tau: f64) -> Result<()> {
    let (keep, take) = polyak_weights(tau);
    for (t, o) in target.iter_mut().zip(online) {
        anyhow::ensure!(t.elem_count() == o.elem_count(), "polyak: target and online sizes differ");
        super::tensor_storage::read(o, |o| super::tensor_storage::rewrite(t, |t| super::vector_loops::run(|| average_into(t, o, keep, take))))??;
    }
    Ok(())
}
