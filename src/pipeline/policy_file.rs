//! policy.safetensors: the actor's weights plus the network spec they belong to, so loading into
//! a different representation, grid or algorithm fails with a sentence instead of a shape dump.
//! critic.safetensors: the critic's, the same way (the throw-or-hand-over decision reads it).
use super::atomic_file::replace_atomically;
use crate::learning::agent::{Agent, NetSpec};
use crate::learning::nets::{ActorNet, CriticNet};
use crate::learning::params::ParamBuilder;
use crate::learning::policy::{Critic, Policy};
use crate::learning::precision::Precision;
use anyhow::{Context, Result, bail};
use candle_core::{Device, Tensor};
use rand::SeedableRng;
use std::collections::HashMap;
use std::path::Path;

const SPEC_KEY: &str = "policy.spec";

/// Writes `tensors` to `path` through a temporary file, so the file is whole or absent.
pub fn save_atomic(tensors: &HashMap<String, Tensor>, path: &Path) -> Result<()> {
    replace_atomically(path, |tmp| Ok(candle_core::safetensors::save(tensors, tmp)?))
}

pub fn load_tensors(path: &Path, what: &str) -> Result<HashMap<String, Tensor>> {
    if !path.exists() {
        bail!("{what} {} does not exist", path.display());
    }
    candle_core::safetensors::load(path, &Device::Cpu).map_err(|e| anyhow::anyhow!("{what} {} is corrupt or truncated ({e})", path.display()))
}

pub fn json_tensor<T: serde::Serialize>(value: &T) -> Result<Tensor> {
    let bytes = serde_json::to_vec(value)?;
    Ok(Tensor::from_vec(bytes.clone(), bytes.len(), &Device::Cpu)?)
}

pub fn tensor_json<T: for<'de> serde::Deserialize<'de>>(t: &Tensor) -> Result<T> {
    Ok(serde_json::from_slice(&t.to_vec1::<u8>()?)?)
}

pub fn save_policy(agent: &Agent, path: &Path) -> Result<()> {
    save_net(&agent.actor_p.names, &agent.actor_p.live(), &agent.spec, path)
}

pub fn save_critic(agent: &Agent, path: &Path) -> Result<()> {
    save_net(&agent.critic_p.names, &agent.critic_p.live(), &agent.spec, path)
}

/// A network's named tensors with the spec they belong to (a policy or critic file).
pub fn save_net(names: &[String], tensors: &[Tensor], spec: &NetSpec, path: &Path) -> Result<()> {
    let mut map: HashMap<String, Tensor> = names.iter().cloned().zip(tensors.iter().cloned()).collect();
    map.insert(SPEC_KEY.into(), json_tensor(spec)?);
    save_atomic(&map, path)
}

/// The tensors of a policy or critic file, once its spec matches `expected`.
fn load_checked(path: &Path, what: &str, expected: &NetSpec) -> Result<HashMap<String, Tensor>> {
    let map = load_tensors(path, what)?;
    let spec: NetSpec = tensor_json(map.get(SPEC_KEY).with_context(|| format!("{what} {} has no spec", path.display()))?)?;
    if spec.input != expected.input || spec.algo != expected.algo || spec.act_dim != expected.act_dim || spec.hidden != expected.hidden {
        bail!("{what} {} is {}, but this run needs {}", path.display(), spec.describe(), expected.describe());
    }
    Ok(map)
}

/// Loads a critic from `critic` (critic.safetensors). A run trained before critics were saved on
/// their own has it only in its `checkpoint`: then it is taken from there and written to `critic`
/// once, so the run folder can be kept (or committed) without the checkpoint.
pub fn load_critic(critic: &Path, checkpoint: &Path, expected: &NetSpec) -> Result<Critic> {
    let from_checkpoint = !critic.exists() && checkpoint.exists();
    let map = if from_checkpoint { load_tensors(checkpoint, "checkpoint")? } else { load_checked(critic, "critic", expected)? };
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(0);
    let mut pb = ParamBuilder::new("critic", &mut rng);
    let net = CriticNet::new(&mut pb, expected.input, &expected.hidden, expected.act_dim, expected.n_critics, Precision::F32)?;
    let fresh = pb.build()?;
    let params = fresh.take_like(&map, "")?;
    if from_checkpoint {
        let mut out: HashMap<String, Tensor> = fresh.names.iter().cloned().zip(params.iter().cloned()).collect();
        out.insert(SPEC_KEY.into(), json_tensor(expected)?);
        save_atomic(&out, critic)?;
    }
    Ok(Critic { net, params })
}

/// Loads a policy, checking that it was trained for the network `expected` describes.
pub fn load_policy(path: &Path, expected: &NetSpec) -> Result<Policy> {
    let map = load_checked(path, "policy", expected)?;
    // Build the actor's structure (its initial values are discarded), then take the saved weights.
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(0);
    let mut pb = ParamBuilder::new("actor", &mut rng);
    let actor = ActorNet::new(&mut pb, expected.input, &expected.hidden, expected.act_dim, expected.algo == crate::learning::hyperparams::Algo::Sac, Precision::F32)?;
    let fresh = pb.build()?;
    let params = fresh.take_like(&map, "")?;
    Ok(Policy { actor, params, version: 0 })
}
