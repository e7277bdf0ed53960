//! A frozen actor for acting: the network plus a deep copy of its weights, cheap to send to a
//! worker thread. Exploration follows each algorithm: SAC samples its squashed Gaussian, TD3 and
//! DDPG add Gaussian noise to the deterministic action; evaluation is deterministic.
use super::nets::ActorNet;
use super::noise::normal_tensor;
use super::params::Weights;
use anyhow::Result;
use candle_core::{Device, Tensor};
use rand::Rng;

#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Explore {
    Deterministic,
    /// SAC: a sample of the policy; TD3/DDPG: the action plus N(0, σ²), clipped to [-1, 1].
    Stochastic { noise_std: f64 },
}

#[derive(Clone)]
pub struct Policy {
    pub actor: ActorNet,
    pub params: Weights,
    /// The learner's update count when this snapshot was taken.
    pub version: u64,
}

impl Policy {
    /// Actions in [-1, 1] for `rows` observations laid out row after row.
    pub fn act(&self, obs: &[f32], rows: usize, explore: Explore, rng: &mut impl Rng) -> Result<Vec<f32>> {
        let obs = Tensor::from_slice(obs, (rows, obs.len() / rows.max(1)), &Device::Cpu)?;
        let (out, log_std) = self.actor.forward(&self.params, &obs)?;
        let act_dim = out.dim(1)?;
        let action = match (explore, log_std) {
            (Explore::Deterministic, Some(_)) => out.tanh()?,
            (Explore::Deterministic, None) => out,
            (Explore::Stochastic { .. }, Some(log_std)) => {
                let eps = normal_tensor(rng, rows, act_dim, 1.0)?;
                (out + (log_std.exp()? * eps)?)?.tanh()?
            }
            (Explore::Stochastic { noise_std }, None) => {
                let eps = normal_tensor(rng, rows, act_dim, noise_std)?;
                (out + eps)?.clamp(-1.0, 1.0)?
            }
        };
        Ok(action.flatten_all()?.to_vec1::<f32>()?)
    }

    /// The deterministic actions (as `act` gives them) and the pre-tanh values u they are
    /// tanh(u) of (SAC: the mean), row after row: how far into tanh's flat tails the actor sits.
    pub fn act_with_pre_tanh(&self, obs: &[f32], rows: usize) -> Result<(Vec<f32>, Vec<f32>)> {
        let obs = Tensor::from_slice(obs, (rows, obs.len() / rows.max(1)), &Device::Cpu)?;
        let (u, _) = self.actor.head(&self.params, &obs)?;
        Ok((u.tanh()?.flatten_all()?.to_vec1::<f32>()?, u.flatten_all()?.to_vec1::<f32>()?))
    }
}

/// A warm-up action, as SB3 draws it during `learning_starts`: uniform over the whole box
/// [-1, 1]^A, plus the algorithm's action noise N(0, σ²) clipped back into the box (σ = 0 for
/// SAC, which has no action noise).
pub fn warmup_action(act_dim: usize, noise_std: f64, rng: &mut impl Rng) -> Vec<f32> {
    let a: Vec<f32> = (0..act_dim).map(|_| rng.gen_range(-1.0f32..1.0)).collect();
    if noise_std == 0.0 {
        return a;
    }
    let noise = super::noise::normal_vec(rng, act_dim, noise_std);
    a.iter().zip(noise).map(|(x, n)| (x + n).clamp(-1.0, 1.0)).collect()
}

/// A frozen critic for judging throws: the value min_i Q_i(s, a) of an action, as the learner's
/// targets read it (the throw-or-hand-over decision thresholds it).
#[derive(Clone)]
pub struct Critic {
    pub net: super::nets::CriticNet,
    pub params: Weights,
}

impl Critic {
    /// The value of each (observation, action) row pair.
    pub fn value(&self, obs: &[f32], act: &[f32], rows: usize) -> Result<Vec<f32>> {
        let obs = Tensor::from_slice(obs, (rows, obs.len() / rows.max(1)), &Device::Cpu)?;
        let act = Tensor::from_slice(act, (rows, act.len() / rows.max(1)), &Device::Cpu)?;
        let q = super::nets::min_heads(&self.net.q(&self.params, &obs, &act)?)?;
        Ok(q.flatten_all()?.to_vec1::<f32>()?)
    }
}
