//! Soft Actor-Critic losses, in Stable-Baselines3's order: the entropy coefficient first (with
//! the pre-update α used throughout), then the twin critics, then the actor against the updated
//! critic, then Polyak averaging of the critic target (taken in the critic's step, which leaves
//! the same target: the critic is not changed after it).
use super::agent::{Agent, UpdateStats};
use super::buffer::Batch;
use super::nets::{ActorNet, min_heads};
use super::params::{Polyak, Weights};
use anyhow::{Context, Result};
use candle_core::{D, Tensor};

/// SB3's epsilon in log(1 − tanh(u)² + ε).
const TANH_EPS: f64 = 1e-6;

/// A reparameterised sample of the squashed Gaussian: (a = tanh(u), log π(a)) with u = μ + σ·ε.
/// log π(a) = Σ log N(u; μ, σ) − Σ log(1 − tanh(u)² + ε); (u − μ)/σ is ε itself, so the Gaussian
/// term is −ε²/2 − log σ − log √(2π) per dimension.
pub fn squashed_sample(actor: &ActorNet, p: &Weights, obs: &Tensor, eps: &Tensor) -> Result<(Tensor, Tensor)> {
    squashed_from_head(actor.forward(p, obs)?, eps)
}

/// `squashed_sample` from the head's (μ, log σ).
fn squashed_from_head((mu, log_std): (Tensor, Option<Tensor>), eps: &Tensor) -> Result<(Tensor, Tensor)> {
    let log_std = log_std.context("SAC needs a Gaussian actor")?;
    let u = (mu + (log_std.exp()? * eps)?)?;
    let a = u.tanh()?;
    Ok((a.clone(), log_prob(&a, &log_std, eps)?))
}

/// log π of a squashed sample from its pieces: [B, 1].
pub fn log_prob(a: &Tensor, log_std: &Tensor, eps: &Tensor) -> Result<Tensor> {
    let half_ln_2pi = 0.5 * std::f64::consts::TAU.ln();
    let gauss = ((eps.sqr()? * -0.5)? - log_std)?.affine(1.0, -half_ln_2pi)?;
    let correction = (a.sqr()?.affine(-1.0, 1.0 + TANH_EPS))?.log()?;
    Ok((gauss - correction)?.sum_keepdim(D::Minus1)?)
}

pub fn update(agent: &mut Agent, batch: &Batch) -> Result<UpdateStats> {
    let rows = batch.obs.dim(0)?;
    let eps = agent.noise(rows, 1.0)?;
    // The critic's features of the batch (before its step) serve its loss, and with
    // `actor_reads_critic_encoder` the actor's sample too.
    let critic_live = agent.critic_p.live();
    let features = agent.critic.features(&critic_live, &batch.obs)?;
    let (act_pi, logp_pi) = squashed_from_head(agent.actor_head(&batch.obs, &features)?, &eps)?;

    // Entropy coefficient: loss −log α · (log π + target), α itself taken before this step.
    let entropy = agent.entropy.as_mut().context("SAC without an entropy coefficient")?;
    let alpha = entropy.alpha()?;
    let log_alpha = entropy.log_alpha.vars[0].as_tensor();
    let ent_loss = (log_alpha.broadcast_mul(&logp_pi.detach().affine(1.0, entropy.target)?)?.mean_all()? * -1.0)?;
    entropy.opt.minimize(&entropy.log_alpha, &ent_loss)?;

    let target = if agent.skips_targets(batch) {
        batch.rew.clone()
    } else {
        let eps_next = agent.target_noise(rows, 1.0)?;
        let (next_a, next_logp) = squashed_sample(&agent.actor, &agent.actor_p.detached(), &batch.next_obs, &eps_next)?;
        let next_q = min_heads(&agent.critic.q(&agent.critic_target, &batch.next_obs, &next_a)?)?;
        agent.bellman(batch, &(next_q - (next_logp * alpha)?)?)?
    };

    // Critics: ½ Σ_heads MSE(Q_i, y).
    let q = agent.critic.q_from_features(&critic_live, &features, &batch.act)?;
    let critic_loss = (q.broadcast_sub(&target)?.sqr()?.sum_keepdim(1)?.mean_all()? * 0.5)?;
    // The target is averaged in the step's own pass: the critic's θ is final once stepped.
    let average = Polyak { targets: &agent.critic_target, tau: agent.hp.tau };
    agent.critic_opt.minimize_averaging(&agent.critic_p, &critic_loss, Some(average))?;
    agent.share_critic_encoder()?;

    // Actor: mean(α log π − min_i Q_i(s, a_π)) through the updated, gradient-free critic.
    let (critic_view, features) = agent.critic_view_for_actor(&features, &batch.obs)?;
    let q_pi = min_heads(&agent.critic.q_from_features(&critic_view, &features, &act_pi)?)?;
    let actor_loss = ((logp_pi * alpha)? - q_pi)?.mean_all()?;
    agent.actor_opt.minimize(&agent.actor_p, &actor_loss)?;
    Ok(UpdateStats {
        critic_loss: critic_loss.to_scalar::<f32>()? as f64,
        actor_loss: Some(actor_loss.to_scalar::<f32>()? as f64),
        ent_coef: Some(alpha),
        ent_coef_loss: Some(ent_loss.to_scalar::<f32>()? as f64),
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use candle_core::Device;

    /// One dimension, μ = 0.3, log σ = −0.5, ε = 0.8: u = 0.3 + e^{−0.5}·0.8 = 0.785225,
    /// tanh u = 0.655695, log N = −0.32 + 0.5 − 0.918939 = −0.738939,
    /// log(1 − 0.655695² + 1e-6) = −0.562005, so log π = −0.738939 + 0.562005 = −0.176933.
    #[test]
    fn tanh_log_prob_matches_hand_value() -> Result<()> {
        let dev = &Device::Cpu;
        let eps = Tensor::new(&[[0.8f32]], dev)?;
        let log_std = Tensor::new(&[[-0.5f32]], dev)?;
        let u = 0.3 + (-0.5f64).exp() * 0.8;
        let a = Tensor::new(&[[u.tanh() as f32]], dev)?;
        let lp = log_prob(&a, &log_std, &eps)?.flatten_all()?.to_vec1::<f32>()?[0];
        assert!((lp as f64 - -0.176933).abs() < 2e-5, "log prob {lp}");
        Ok(())
    }
}
