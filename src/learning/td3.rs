//! TD3 losses (and DDPG's, which are TD3's with one critic, policy delay 1 and no target
//! smoothing): clipped double-Q targets from the target actor with smoothing noise, the critics
//! every update, the actor (−Q1) and both Polyak updates every `policy_delay` updates. Two
//! extensions against a saturated actor, both off by default: a penalty on the pre-tanh output
//! (`actor_preact_penalty`) and the actor reading the critic's encoder (`actor_reads_critic_encoder`).
use super::agent::{Agent, UpdateStats};
use super::buffer::Batch;
use super::nets::min_heads;
use super::params::Polyak;
use anyhow::Result;

pub fn update(agent: &mut Agent, batch: &Batch) -> Result<UpdateStats> {
    let rows = batch.obs.dim(0)?;
    let target = if agent.skips_targets(batch) {
        batch.rew.clone()
    } else {
        let actor_target = agent.actor_target.clone().expect("TD3/DDPG always have an actor target");
        let (next_a, _) = agent.actor.forward(&actor_target, &batch.next_obs)?;
        let noise = agent.hp.target_policy_noise();
        let next_a = if noise > 0.0 {
            let clip = agent.hp.target_noise_clip();
            (next_a + smoothing_noise(agent, rows, noise, clip)?)?.clamp(-1.0, 1.0)?
        } else {
            next_a
        };
        let next_q = min_heads(&agent.critic.q(&agent.critic_target, &batch.next_obs, &next_a)?)?;
        agent.bellman(batch, &next_q)?
    };

    // Critics: Σ_heads MSE(Q_i, y) (no ½, as SB3's TD3). On the updates that step the actor,
    // both targets are averaged in the steps' own passes (the critic's θ is final once stepped:
    // the actor loss reads it without changing it).
    let delayed = agent.updates.is_multiple_of(agent.hp.policy_delay());
    let tau = agent.hp.tau;
    let critic_live = agent.critic_p.live();
    let features = agent.critic.features(&critic_live, &batch.obs)?;
    let q = agent.critic.q_from_features(&critic_live, &features, &batch.act)?;
    let critic_loss = q.broadcast_sub(&target)?.sqr()?.sum_keepdim(1)?.mean_all()?;
    agent.critic_opt.minimize_averaging(&agent.critic_p, &critic_loss, delayed.then_some(Polyak { targets: &agent.critic_target, tau }))?;
    agent.share_critic_encoder()?;

    let mut actor_loss = None;
    if delayed {
        let (critic_view, features) = agent.critic_view_for_actor(&features, &batch.obs)?;
        let (u, _) = agent.actor_head(&batch.obs, &features)?;
        let (a_pi, _) = agent.actor.squash((u.clone(), None))?;
        let mut loss = (agent.critic.q1_from_features(&critic_view, &features, &a_pi)?.mean_all()? * -1.0)?;
        let lambda = agent.hp.actor_preact_penalty.unwrap_or(0.0);
        if lambda > 0.0 {
            loss = (loss + (u.sqr()?.sum_keepdim(1)?.mean_all()? * lambda)?)?;
        }
        let actor_target = agent.actor_target.as_deref().map(|targets| Polyak { targets, tau });
        agent.actor_opt.minimize_averaging(&agent.actor_p, &loss, actor_target)?;
        actor_loss = Some(loss.to_scalar::<f32>()? as f64);
    }
    Ok(UpdateStats { critic_loss: critic_loss.to_scalar::<f32>()? as f64, actor_loss, ent_coef: None, ent_coef_loss: None })
}

/// Target policy smoothing: N(0, σ²) clipped to [−c, c].
pub fn smoothing_noise(agent: &mut Agent, rows: usize, std: f64, clip: f64) -> Result<candle_core::Tensor> {
    Ok(agent.target_noise(rows, std)?.clamp(-clip, clip)?)
}
