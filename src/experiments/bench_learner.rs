//! Learner speed on synthetic minibatches of the real shapes: updates per second of one
//! algorithm and representation, with a stated thread count (the rest of the machine idle).
use crate::config::Config;
use crate::learning::agent::Agent;
use crate::learning::buffer::{ReplayBuffer, Transition};
use crate::learning::net_spec::InputSpec;
use anyhow::Result;
use rand::{Rng, SeedableRng};
use serde::Serialize;
use std::time::Instant;

#[derive(Debug, Clone, Serialize)]
pub struct LearnerBench {
    pub algo: &'static str,
    pub input: InputSpec,
    pub batch_size: usize,
    pub threads: usize,
    /// Where the dense layers' products ran: "mkl" (its sequential layer: one thread whatever
    /// `threads` says) or "gemm" (candle's kernels, on `threads` threads).
    pub blas: &'static str,
    pub parameters_actor: usize,
    pub parameters_critic: usize,
    pub updates: u64,
    pub seconds: f64,
    pub updates_per_s: f64,
    /// Mean over the whole run: what a training run gets, noise of the machine included.
    pub ms_per_update: f64,
    /// ms per update in the median and the fastest window of `WINDOW_CYCLES` actor cycles.
    /// The floor keeps each product's fastest call, so the fastest window is the like-for-like
    /// figure beside it on a machine whose speed wanders (this VM's does, by 10–60 %).
    pub median_window_ms: f64,
    pub best_window_ms: f64,
}

/// Actor cycles (`policy_delay` updates each) per timed window.
const WINDOW_CYCLES: u64 = 4;

/// Runs updates for `seconds` (whole windows) after a short warm-up, on a buffer of random
/// transitions.
pub fn bench_learner(cfg: &Config, input: InputSpec, threads: usize, seconds: f64) -> Result<LearnerBench> {
    let mut timer = LearnerTimer::new(cfg, input)?;
    timer.run(seconds)?;
    Ok(timer.report(threads))
}

/// An agent updating on random batches, timed in windows across any number of `run`s (`bench
/// floor` alternates them with its products, so both see the machine at the same times).
pub struct LearnerTimer<'a> {
    cfg: &'a Config,
    input: InputSpec,
    agent: Agent,
    buffer: ReplayBuffer,
    rng: rand_chacha::ChaCha8Rng,
    updates: u64,
    seconds: f64,
    windows_ms: Vec<f64>,
}

impl<'a> LearnerTimer<'a> {
    pub fn new(cfg: &'a Config, input: InputSpec) -> Result<Self> {
        let act_dim = 4;
        crate::learning::denormals::flush_denormals_on_this_thread();
        let mut agent = Agent::new(&cfg.learner, input, act_dim, 0)?;
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(1);
        let buffer = random_terminal_buffer(input, act_dim, 4096, &mut rng)?;
        for _ in 0..5 {
            agent.update(&buffer.sample(cfg.learner.batch_size(), &mut rng)?)?;
        }
        Ok(Self { cfg, input, agent, buffer, rng, updates: 0, seconds: 0.0, windows_ms: Vec::new() })
    }

    /// Updates for at least `seconds`, in whole windows of actor cycles (TD3 steps its actor
    /// every second update), so each window holds the same mix of updates.
    pub fn run(&mut self, seconds: f64) -> Result<()> {
        let window = WINDOW_CYCLES * self.cfg.learner.policy_delay();
        let start = Instant::now();
        while start.elapsed().as_secs_f64() < seconds {
            let t = Instant::now();
            for _ in 0..window {
                let batch = self.buffer.sample(self.cfg.learner.batch_size(), &mut self.rng)?;
                self.agent.update(&batch)?;
            }
            self.updates += window;
            self.windows_ms.push(1e3 * t.elapsed().as_secs_f64() / window as f64);
        }
        self.seconds += start.elapsed().as_secs_f64();
        Ok(())
    }

    pub fn report(&self, threads: usize) -> LearnerBench {
        let mut windows = self.windows_ms.clone();
        windows.sort_by(f64::total_cmp);
        LearnerBench {
            algo: self.cfg.learner.algo.name(),
            input: self.input,
            batch_size: self.cfg.learner.batch_size(),
            threads,
            blas: crate::learning::blas::backend(),
            parameters_actor: self.agent.actor_p.count(),
            parameters_critic: self.agent.critic_p.count(),
            updates: self.updates,
            seconds: self.seconds,
            updates_per_s: self.updates as f64 / self.seconds,
            ms_per_update: 1e3 * self.seconds / self.updates.max(1) as f64,
            median_window_ms: windows.get(windows.len() / 2).copied().unwrap_or(f64::NAN),
            best_window_ms: windows.first().copied().unwrap_or(f64::NAN),
        }
    }
}

/// `n` random one-step transitions of this layout (what training stores: all terminal).
pub fn random_terminal_buffer(input: InputSpec, act_dim: usize, n: usize, rng: &mut impl Rng) -> Result<ReplayBuffer> {
    let mut buffer = ReplayBuffer::new(n, input.dim(), act_dim)?;
    for _ in 0..n {
        let obs: Vec<f32> = (0..input.dim()).map(|_| rng.gen_range(-1.0..1.0)).collect();
        let act: Vec<f32> = (0..act_dim).map(|_| rng.gen_range(-1.0..1.0)).collect();
        buffer.push(&Transition { obs: &obs, act: &act, reward: rng.gen_range(0.0..1.0), next_obs: &obs, done: true })?;
    }
    Ok(buffer)
}
