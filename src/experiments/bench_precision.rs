//! bf16 against f32 on the same batches: an f32 learner, a bf16 learner that starts every
//! update from the f32 learner's exact state (the error of one update alone), and a bf16 learner
//! that keeps its own weights from the same start (the drift a run accumulates). For scale, an
//! f32 learner whose start differs by one unit in the last place of every weight: how far any
//! perturbation that small drifts over the same updates. The batches come from a buffer of real
//! throws at training scenes, uniform actions.
use crate::config::Config;
use crate::learning::agent::{Agent, UpdateStats};
use crate::learning::buffer::{ReplayBuffer, Transition};
use crate::learning::net_spec::InputSpec;
use crate::learning::precision::Precision;
use crate::pipeline::settings::{Obstacles, Repr};
use crate::pipeline::learner_task::{Task, ThrowTask};
use crate::pipeline::trainer::train_scene_seed;
use crate::task::objects::ObjectKind;
use anyhow::{Context, Result};
use rand::{Rng, SeedableRng};
use serde::Serialize;

/// One update of the four learners.
#[derive(Debug, Clone, Serialize)]
pub struct PrecisionRow {
    pub update: u64,
    pub critic_loss_f32: f64,
    pub critic_loss_bf16_same: f64,
    pub critic_loss_bf16_own: f64,
    pub actor_loss_f32: f64,
    pub actor_loss_bf16_same: f64,
    pub actor_loss_bf16_own: f64,
    pub critic_grad_norm_f32: f64,
    pub critic_grad_norm_bf16_same: f64,
    pub critic_grad_norm_bf16_own: f64,
    pub actor_grad_norm_f32: f64,
    pub actor_grad_norm_bf16_same: f64,
    pub actor_grad_norm_bf16_own: f64,
    pub critic_loss_f32_nudged: f64,
    pub actor_loss_f32_nudged: f64,
    pub critic_grad_norm_f32_nudged: f64,
    pub actor_grad_norm_f32_nudged: f64,
}

/// Relative differences |bf16 − f32| / |f32| of one quantity over the updates.
#[derive(Debug, Clone, Serialize)]
pub struct RelativeDifference {
    pub quantity: String,
    pub median: f64,
    pub p95: f64,
    pub max: f64,
}

#[derive(Debug, Clone, Serialize)]
pub struct PrecisionSummary {
    pub algo: &'static str,
    pub input: InputSpec,
    pub batch_size: usize,
    pub updates: u64,
    pub transitions: usize,
    /// The CPU's bf16 instructions; empty where MKL emulates bf16 (same rounding, no speed).
    pub cpu_bf16_instructions: Vec<&'static str>,
    pub same_weights: Vec<RelativeDifference>,
    pub own_weights: Vec<RelativeDifference>,
    /// f32 from a start one ulp away, against f32: the drift of the smallest perturbation.
    pub f32_nudged: Vec<RelativeDifference>,
}

/// A buffer of `n` real throws (training scenes of `seed`, uniform actions).
fn real_throws(cfg: &Config, repr: Repr, obstacles: Obstacles, object: ObjectKind, n: usize, seed: u64) -> Result<ReplayBuffer> {
    let mut task = ThrowTask::new(cfg, repr, object, obstacles)?;
    let mut buffer = ReplayBuffer::new(n, task.input().dim(), 4)?;
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(seed ^ 0xb16);
    let mut obs = Vec::new();
    for i in 0..n as u64 {
        task.reset(train_scene_seed(seed, i), &mut obs)?;
        let act: Vec<f32> = (0..4).map(|_| rng.gen_range(-1.0..1.0)).collect();
        let step = task.step(&act)?;
        buffer.push(&Transition { obs: &obs, act: &act, reward: step.reward as f32, next_obs: &obs, done: true })?;
    }
    Ok(buffer)
}

/// The L2 norm over every gradient the optimizer last stepped on, summed in name order (a
/// map's own order changes from process to process, and with it the last bits).
fn grad_norm(grads: Option<&std::collections::HashMap<String, Vec<f32>>>) -> f64 {
    let Some(g) = grads else { return f64::NAN };
    let mut names: Vec<&String> = g.keys().collect();
    names.sort();
    names.iter().flat_map(|n| &g[*n]).map(|&v| (v as f64) * (v as f64)).sum::<f64>().sqrt()
}

struct Measured {
    stats: UpdateStats,
    critic_norm: f64,
    actor_norm: f64,
}

/// One update, with the gradient norms it stepped on (numerics only: speed is `bench learner`'s).
fn step(agent: &mut Agent, batch: &crate::learning::buffer::Batch) -> Result<Measured> {
    let stats = agent.update(batch)?;
    Ok(Measured { stats, critic_norm: grad_norm(agent.critic_opt.last_grads.as_ref()), actor_norm: grad_norm(agent.actor_opt.last_grads.as_ref()) })
}

fn learner(cfg: &Config, input: InputSpec, precision: Precision, seed: u64) -> Result<Agent> {
    let mut hp = cfg.learner.clone();
    hp.precision = precision;
    let mut agent = Agent::new(&hp, input, 4, seed)?;
    agent.critic_opt.last_grads = Some(Default::default());
    agent.actor_opt.last_grads = Some(Default::default());
    Ok(agent)
}

/// Moves every actor and critic weight by one unit in its last place.
fn nudge(agent: &Agent) -> Result<()> {
    for var in agent.actor_p.vars.iter().chain(&agent.critic_p.vars) {
        crate::learning::tensor_storage::rewrite(var.as_tensor(), |w| w.iter_mut().for_each(|v| *v = f32::from_bits(v.to_bits() + 1)))?;
    }
    Ok(())
}

fn relative(quantity: &str, pairs: impl Iterator<Item = (f64, f64)>) -> RelativeDifference {
    let mut d: Vec<f64> = pairs.filter(|(a, _)| a.is_finite() && *a != 0.0).map(|(a, b)| (b - a).abs() / a.abs()).collect();
    d.sort_by(f64::total_cmp);
    let at = |q: f64| d.get(((d.len().max(1) - 1) as f64 * q).round() as usize).copied().unwrap_or(f64::NAN);
    RelativeDifference { quantity: quantity.into(), median: at(0.5), p95: at(0.95), max: d.last().copied().unwrap_or(f64::NAN) }
}

/// `updates` updates of the three learners on the same batches of a `transitions`-throw buffer.
#[allow(clippy::too_many_arguments)]
pub fn compare_precisions(cfg: &Config, repr: Repr, obstacles: Obstacles, object: ObjectKind, updates: u64, transitions: usize, seed: u64) -> Result<(Vec<PrecisionRow>, PrecisionSummary)> {
    crate::learning::blas::bf16_kernel().context("bench precision")?;
    let input = crate::pipeline::learner_task::input_spec(cfg, repr, obstacles)?;
    let buffer = real_throws(cfg, repr, obstacles, object, transitions, seed)?;
    crate::learning::denormals::flush_denormals_on_this_thread();
    let mut f32_agent = learner(cfg, input, Precision::F32, seed)?;
    let mut same = learner(cfg, input, Precision::Bf16, seed)?;
    let mut own = learner(cfg, input, Precision::Bf16, seed)?;
    let mut nudged = learner(cfg, input, Precision::F32, seed)?;
    nudge(&nudged)?;
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(seed ^ 0xba7c);
    let batch_size = cfg.learner.batch_size();
    let mut rows = Vec::new();
    for update in 1..=updates {
        let batch = buffer.sample(batch_size, &mut rng)?;
        same.load_state(&f32_agent.state_tensors()?)?;
        let b_same = step(&mut same, &batch)?;
        let b_own = step(&mut own, &batch)?;
        let f = step(&mut f32_agent, &batch)?;
        let n = step(&mut nudged, &batch)?;
        let actor = |m: &Measured| m.stats.actor_loss.unwrap_or(f64::NAN);
        rows.push(PrecisionRow {
            update,
            critic_loss_f32: f.stats.critic_loss,
            critic_loss_bf16_same: b_same.stats.critic_loss,
            critic_loss_bf16_own: b_own.stats.critic_loss,
            actor_loss_f32: actor(&f),
            actor_loss_bf16_same: actor(&b_same),
            actor_loss_bf16_own: actor(&b_own),
            critic_grad_norm_f32: f.critic_norm,
            critic_grad_norm_bf16_same: b_same.critic_norm,
            critic_grad_norm_bf16_own: b_own.critic_norm,
            actor_grad_norm_f32: f.actor_norm,
            actor_grad_norm_bf16_same: b_same.actor_norm,
            actor_grad_norm_bf16_own: b_own.actor_norm,
            critic_loss_f32_nudged: n.stats.critic_loss,
            actor_loss_f32_nudged: actor(&n),
            critic_grad_norm_f32_nudged: n.critic_norm,
            actor_grad_norm_f32_nudged: n.actor_norm,
        });
    }
    type Pick = fn(&PrecisionRow) -> [f64; 4];
    let quantities: [(&str, Pick); 4] = [
        ("critic_loss", |r| [r.critic_loss_f32, r.critic_loss_bf16_same, r.critic_loss_bf16_own, r.critic_loss_f32_nudged]),
        ("actor_loss", |r| [r.actor_loss_f32, r.actor_loss_bf16_same, r.actor_loss_bf16_own, r.actor_loss_f32_nudged]),
        ("critic_grad_norm", |r| [r.critic_grad_norm_f32, r.critic_grad_norm_bf16_same, r.critic_grad_norm_bf16_own, r.critic_grad_norm_f32_nudged]),
        ("actor_grad_norm", |r| [r.actor_grad_norm_f32, r.actor_grad_norm_bf16_same, r.actor_grad_norm_bf16_own, r.actor_grad_norm_f32_nudged]),
    ];
    let against = |i: usize| -> Vec<RelativeDifference> { quantities.iter().map(|(q, pick)| relative(q, rows.iter().map(|r| (pick(r)[0], pick(r)[i])))).collect() };
    let summary = PrecisionSummary {
        algo: cfg.learner.algo.name(),
        input,
        batch_size,
        updates,
        transitions,
        cpu_bf16_instructions: crate::learning::precision::cpu_bf16_instructions(),
        same_weights: against(1),
        own_weights: against(2),
        f32_nudged: against(3),
    };
    Ok((rows, summary))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn relative_differences_ignore_zero_references() {
        let r = relative("x", [(1.0, 1.1), (2.0, 2.0), (0.0, 5.0), (-4.0, -3.0)].into_iter());
        assert!((r.max - 0.25).abs() < 1e-12 && (r.median - 0.1).abs() < 1e-12, "{r:?}");
    }
}
