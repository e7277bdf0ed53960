//! policy.safetensors: the actor's weights plus the network spec they belong to, so loading into
//! a different representation, grid or algorithm fails with a sentence instead of a shape dump.
use super::atomic_file::replace_atomically;
use crate::learning::agent::{Agent, NetSpec};
use crate::learning::nets::ActorNet;
use crate::learning::params::ParamBuilder;
use crate::learning::policy::Policy;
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
    let mut map = HashMap::new();
    agent.actor_p.insert_into(&mut map);
    map.insert(SPEC_KEY.into(), json_tensor(&agent.spec)?);
    save_atomic(&map, path)
}

/// Loads a policy, checking that it was trained for the network `expected` describes.
pub fn load_policy(path: &Path, expected: &NetSpec) -> Result<Policy> {
    let map = load_tensors(path, "policy")?;
    let spec: NetSpec = tensor_json(map.get(SPEC_KEY).with_context(|| format!("policy {} has no spec", path.display()))?)?;
    if spec.input != expected.input || spec.algo != expected.algo || spec.act_dim != expected.act_dim || spec.hidden != expected.hidden {
        bail!("policy {} is {}, but this run needs {}", path.display(), spec.describe(), expected.describe());
    }
    // Build the actor's structure (its initial values are discarded), then take the saved weights.
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(0);
    let mut pb = ParamBuilder::new("actor", &mut rng);
    let actor = ActorNet::new(&mut pb, spec.input, &spec.hidden, spec.act_dim, spec.algo == crate::learning::hyper::Algo::Sac)?;
    let fresh = pb.build()?;
    let params = fresh.take_like(&map, "")?;
    Ok(Policy { actor, params, version: 0 })
}
