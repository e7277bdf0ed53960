//! policy.safetensors: the actor's weights, with the network spec they belong to (`NetSpec`, as
//! JSON in the header's `__metadata__`), so loading into a different representation, grid or
//! algorithm fails with a sentence instead of a shape dump, and the Python package builds the
//! network from the file alone. critic.safetensors: the critic's, the same way (the
//! throw-or-hand-over decision reads it).
use super::atomic_file::replace_atomically;
use crate::learning::{agent::Agent, net_spec::NetSpec};
use crate::learning::nets::{ActorNet, CriticNet};
use crate::learning::params::ParamBuilder;
use crate::learning::policy::{Critic, Policy};
use crate::learning::precision::Precision;
use anyhow::{Context, Result, bail};
use candle_core::{Device, Tensor};
use rand::SeedableRng;
use std::collections::HashMap;
use std::path::Path;

/// The header metadata key of the network spec (JSON).
pub const SPEC_METADATA: &str = "safethrow.net_spec";
/// Where files written before the spec moved into the metadata keep it: a tensor of JSON bytes.
const OLD_SPEC_TENSOR: &str = "policy.spec";

/// Writes `tensors` to `path` through a temporary file, so the file is whole or absent.
pub fn save_atomic(tensors: &HashMap<String, Tensor>, path: &Path) -> Result<()> {
    save_with_metadata(tensors, None, path)
}

fn save_with_metadata(tensors: &HashMap<String, Tensor>, metadata: Option<HashMap<String, String>>, path: &Path) -> Result<()> {
    replace_atomically(path, |tmp| Ok(safetensors::serialize_to_file(tensors, metadata.clone(), tmp)?))
}

pub fn load_tensors(path: &Path, what: &str) -> Result<HashMap<String, Tensor>> {
    Ok(load_with_metadata(path, what)?.0)
}

/// A safetensors file's tensors and header metadata.
fn load_with_metadata(path: &Path, what: &str) -> Result<(HashMap<String, Tensor>, HashMap<String, String>)> {
    if !path.exists() {
        bail!("{what} {} does not exist", path.display());
    }
    let bytes = std::fs::read(path).with_context(|| format!("cannot read {what} {}", path.display()))?;
    let corrupt = |e: &dyn std::fmt::Display| anyhow::anyhow!("{what} {} is corrupt or truncated ({e})", path.display());
    let tensors = candle_core::safetensors::load_buffer(&bytes, &Device::Cpu).map_err(|e| corrupt(&e))?;
    let (_, header) = safetensors::SafeTensors::read_metadata(&bytes).map_err(|e| corrupt(&e))?;
    Ok((tensors, header.metadata().clone().unwrap_or_default()))
}

pub fn json_tensor<T: serde::Serialize>(value: &T) -> Result<Tensor> {
    let bytes = serde_json::to_vec(value)?;
    Ok(Tensor::from_vec(bytes.clone(), bytes.len(), &Device::Cpu)?)
}

/// A record stored as a tensor of JSON bytes (a checkpoint's trainer state, a best record).
pub fn tensor_json<T: serde::de::DeserializeOwned>(t: &Tensor) -> Result<T> {
    crate::config::parse_json(&String::from_utf8_lossy(&t.to_vec1::<u8>()?), "a record stored as JSON")
}

pub fn save_policy(agent: &Agent, path: &Path) -> Result<()> {
    save_net(&agent.actor_p.names, &agent.actor_p.live(), &agent.spec, path)
}

pub fn save_critic(agent: &Agent, path: &Path) -> Result<()> {
    save_net(&agent.critic_p.names, &agent.critic_p.live(), &agent.spec, path)
}

/// A network's named tensors with the spec they belong to (a policy or critic file).
pub fn save_net(names: &[String], tensors: &[Tensor], spec: &NetSpec, path: &Path) -> Result<()> {
    let map: HashMap<String, Tensor> = names.iter().cloned().zip(tensors.iter().cloned()).collect();
    save_with_metadata(&map, Some(HashMap::from([(SPEC_METADATA.to_string(), serde_json::to_string(spec)?)])), path)
}

/// The spec a policy or critic file was written with (from its metadata, or from the tensor
/// older files kept it in), and its tensors.
pub fn read_net(path: &Path, what: &str) -> Result<(NetSpec, HashMap<String, Tensor>)> {
    let (mut map, metadata) = load_with_metadata(path, what)?;
    let unreadable = format!("{what} {} has an unreadable network spec", path.display());
    let spec: NetSpec = match (metadata.get(SPEC_METADATA), map.remove(OLD_SPEC_TENSOR)) {
        (Some(json), _) => crate::config::parse_json(json, &unreadable)?,
        (None, Some(t)) => crate::config::parse_json(&String::from_utf8_lossy(&t.to_vec1::<u8>()?), &unreadable)?,
        (None, None) => bail!("{what} {} has no network spec: is it a safethrow {what} file?", path.display()),
    };
    spec.validate().with_context(|| format!("{what} {} has an invalid network spec", path.display()))?;
    Ok((spec, map))
}

/// The spec and tensors of a policy or critic file, once its network is the one `expected`
/// describes.
fn load_checked(path: &Path, what: &str, expected: &NetSpec) -> Result<(NetSpec, HashMap<String, Tensor>)> {
    let (spec, map) = read_net(path, what)?;
    if !spec.fits(expected) {
        bail!("{what} {} is {}, but this run needs {}", path.display(), spec.describe(), expected.describe());
    }
    Ok((spec, map))
}

/// Loads a critic from `critic` (critic.safetensors). A run trained before critics were saved on
/// their own has it only in its `checkpoint`: then it is taken from there and written to `critic`
/// once, so the run folder can be kept (or committed) without the checkpoint.
pub fn load_critic(critic: &Path, checkpoint: &Path, expected: &NetSpec) -> Result<Critic> {
    let from_checkpoint = !critic.exists() && checkpoint.exists();
    let (spec, map) = if from_checkpoint { (expected.clone(), load_tensors(checkpoint, "checkpoint")?) } else { load_checked(critic, "critic", expected)? };
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(0);
    let mut pb = ParamBuilder::new("critic", &mut rng);
    let net = CriticNet::new(&mut pb, &spec, Precision::F32)?;
    let fresh = pb.build()?;
    let params = fresh.take_like(&map, "")?;
    if from_checkpoint {
        save_net(&fresh.names, &params, &spec, critic)?;
    }
    Ok(Critic { net, params: params.into() })
}

/// Loads a policy, checking that it was trained for the network `expected` describes.
pub fn load_policy(path: &Path, expected: &NetSpec) -> Result<Policy> {
    let (spec, map) = load_checked(path, "policy", expected)?;
    // Build the actor's structure (its initial values are discarded), then take the saved weights.
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(0);
    let mut pb = ParamBuilder::new("actor", &mut rng);
    let actor = ActorNet::new(&mut pb, &spec, Precision::F32)?;
    let fresh = pb.build()?;
    let params = fresh.take_like(&map, "")?;
    Ok(Policy { actor, params: params.into(), version: 0 })
}
