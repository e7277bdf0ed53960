//! Deterministic evaluation of a policy on held-out scenes: episode j throws at the scene drawn
//! from `seed + j`, across threads each owning a task; results do not depend on the thread count.
use super::learner_task::{StepResult, Task};
use crate::pipeline::parallel::map_with_state;
use crate::pipeline::stats::wilson95;
use crate::learning::policy::{Critic, Policy};
use anyhow::Result;
use crate::task::failure::Failure;
use serde::Serialize;
use std::collections::BTreeMap;

#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct EvalSummary {
    pub episodes: usize,
    pub success_rate: f64,
    pub ci95: [f64; 2],
    pub collision_rate: f64,
    pub mean_reward: f64,
    /// Throws the simulator could not score (counted as failures).
    pub invalid: usize,
    /// Failed throws per cause (`task::failure`), every cause listed.
    pub failures: BTreeMap<&'static str, usize>,
    /// The share of throws with some action component at the box edge (`share_at_edge`) ...
    pub at_edge: f64,
    /// ... and the mean |u| of the actor's pre-tanh outputs over every throw and component
    /// (NaN for actors that have none: the demonstration, an oracle).
    pub mean_abs_pre_tanh: f64,
}

pub fn evaluate<T: Task>(
    policy: &Policy,
    make_task: impl Fn() -> Result<T> + Sync,
    episodes: usize,
    seed: u64,
    threads: usize,
) -> Result<EvalSummary> {
    Ok(summarize(&evaluate_policy_episodes(policy, None, make_task, episodes, seed, threads)?))
}

/// The policy's throws; with a critic, each carries the critic's value of the chosen action.
pub fn evaluate_policy_episodes<T: Task>(
    policy: &Policy,
    critic: Option<&Critic>,
    make_task: impl Fn() -> Result<T> + Sync,
    episodes: usize,
    seed: u64,
    threads: usize,
) -> Result<Vec<Episode>> {
    let act = |obs: &[f32]| policy.act_with_pre_tanh(obs, 1).map(|(a, u)| (a, Some(u)));
    let judge = |obs: &[f32], a: &[f32]| critic.map(|c| Ok(c.value(obs, a, 1)?[0])).transpose();
    run_episodes(&act, &judge, make_task, episodes, seed, threads)
}

/// One evaluation throw: the scene, the action the actor chose there (and the pre-tanh values
/// it came from, for a network actor), what it did, and the critic's value of that action when
/// a critic judged it.
#[derive(Debug, Clone, PartialEq)]
pub struct Episode {
    pub scene_seed: u64,
    pub action: Vec<f32>,
    pub pre_tanh: Option<Vec<f32>>,
    pub result: StepResult,
    pub value: Option<f32>,
}

/// The same protocol for any deterministic actor (the demonstration kernel is `|_| a = 0`).
pub fn evaluate_actor<T: Task>(
    act: &(dyn Fn(&[f32]) -> Result<Vec<f32>> + Sync),
    make_task: impl Fn() -> Result<T> + Sync,
    episodes: usize,
    seed: u64,
    threads: usize,
) -> Result<EvalSummary> {
    Ok(summarize(&evaluate_episodes(act, make_task, episodes, seed, threads)?))
}

/// Every throw of the protocol, in scene order.
pub fn evaluate_episodes<T: Task>(
    act: &(dyn Fn(&[f32]) -> Result<Vec<f32>> + Sync),
    make_task: impl Fn() -> Result<T> + Sync,
    episodes: usize,
    seed: u64,
    threads: usize,
) -> Result<Vec<Episode>> {
    run_episodes(&|obs: &[f32]| Ok((act(obs)?, None)), &|_, _| Ok(None), make_task, episodes, seed, threads)
}

type Judge<'a> = dyn Fn(&[f32], &[f32]) -> Result<Option<f32>> + Sync + 'a;
/// An actor as evaluation runs it: the action and, for a network, its pre-tanh values.
type Act<'a> = dyn Fn(&[f32]) -> Result<(Vec<f32>, Option<Vec<f32>>)> + Sync + 'a;

fn run_episodes<T: Task>(
    act: &Act,
    judge: &Judge,
    make_task: impl Fn() -> Result<T> + Sync,
    episodes: usize,
    seed: u64,
    threads: usize,
) -> Result<Vec<Episode>> {
    map_with_state(threads, episodes, || Ok((make_task()?, Vec::new())), |(task, obs), j| {
        let scene_seed = seed + j as u64;
        task.reset(scene_seed, obs)?;
        let (action, pre_tanh) = act(obs)?;
        let value = judge(obs, &action)?;
        let result = task.step(&action)?;
        Ok(Episode { scene_seed, action, pre_tanh, result, value })
    })
}

/// An action component this close to ±1 sits where tanh's slope is below 2e-3: a deterministic
/// actor that puts its actions there has mostly stopped learning (TD3- and DDPG-PFR, README).
pub const AT_EDGE: f32 = 0.999;

/// The share of throws with some action component at the box edge (|a| ≥ `AT_EDGE`).
pub fn share_at_edge(episodes: &[Episode]) -> f64 {
    let n = episodes.iter().filter(|e| e.action.iter().any(|a| a.abs() >= AT_EDGE)).count();
    n as f64 / episodes.len().max(1) as f64
}

pub fn summarize(episodes: &[Episode]) -> EvalSummary {
    let n = episodes.len();
    let results = episodes.iter().map(|e| e.result);
    let successes = results.clone().filter(|r| r.valid && r.success).count();
    EvalSummary {
        episodes: n,
        success_rate: successes as f64 / n.max(1) as f64,
        ci95: wilson95(successes, n),
        collision_rate: results.clone().filter(|r| r.collision).count() as f64 / n.max(1) as f64,
        mean_reward: results.clone().map(|r| if r.valid { r.reward } else { 0.0 }).sum::<f64>() / n.max(1) as f64,
        invalid: results.clone().filter(|r| !r.valid).count(),
        failures: Failure::ALL.iter().map(|&f| (f.name(), results.clone().filter(|r| r.failure == Some(f)).count())).collect(),
        at_edge: share_at_edge(episodes),
        mean_abs_pre_tanh: mean_abs_pre_tanh(episodes),
    }
}

/// The mean |u| over every pre-tanh value of the throws; NaN when any throw has none.
pub fn mean_abs_pre_tanh(episodes: &[Episode]) -> f64 {
    if episodes.is_empty() || episodes.iter().any(|e| e.pre_tanh.is_none()) {
        return f64::NAN;
    }
    let (sum, n) = episodes.iter().flat_map(|e| e.pre_tanh.iter().flatten()).fold((0.0, 0usize), |(s, n), u| (s + u.abs() as f64, n + 1));
    sum / n.max(1) as f64
}

#[cfg(test)]
mod edge_tests {
    use super::*;

    #[test]
    fn a_throw_is_at_the_edge_when_any_component_is() {
        let throw = |action: Vec<f32>| Episode { scene_seed: 0, action, pre_tanh: None, result: StepResult::default(), value: None };
        let throws = [throw(vec![0.0, 0.5, -0.99, 0.2]), throw(vec![0.0, 1.0, 0.0, 0.0]), throw(vec![-0.9995, 0.0, 0.0, 0.0]), throw(vec![0.3; 4])];
        assert_eq!(share_at_edge(&throws), 0.5);
        assert_eq!(share_at_edge(&[]), 0.0);
    }

    #[test]
    fn the_mean_pre_tanh_reads_every_component_and_needs_every_throw() {
        let throw = |u: Option<Vec<f32>>| Episode { scene_seed: 0, action: vec![0.0; 2], pre_tanh: u, result: StepResult::default(), value: None };
        assert_eq!(mean_abs_pre_tanh(&[throw(Some(vec![1.0, -3.0])), throw(Some(vec![0.0, 4.0]))]), 2.0);
        assert!(mean_abs_pre_tanh(&[throw(Some(vec![1.0])), throw(None)]).is_nan());
        assert!(mean_abs_pre_tanh(&[]).is_nan());
    }
}
