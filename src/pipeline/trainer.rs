//! A training run: the agent, its replay buffer and the counters, driven either in one thread
//! (`sync`: act, step, update, in order, reproducible from the seed) or by a worker pool
//! (`workers.rs`). Both modes share the bookkeeping here: what is due after each environment
//! step (updates at the configured update-to-data ratio, log rows, evaluations, checkpoints).
use super::best_policy::{BestPolicy, BestRecord};
use super::evaluate::{EvalSummary, evaluate};
use super::policy_file::{json_tensor, load_tensors, save_atomic, save_critic, save_policy, tensor_json};
use super::run_log::{EvalRow, ProgressRow, RunLog};
use super::learner_task::{StepResult, Task};
use crate::config::Config;
use crate::learning::agent::{Agent, UpdateStats};
use crate::learning::buffer::{ReplayBuffer, Transition};
use crate::learning::net_spec::InputSpec;
use crate::learning::policy::{Policy, warmup_action};
use anyhow::{Context, Result};
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use serde::{Deserialize, Serialize};
use std::collections::VecDeque;
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicBool, Ordering};
use std::time::Instant;

/// Builds one task instance (one per worker thread, one per evaluation thread).
pub type MakeTask<'a> = &'a (dyn Fn() -> Result<Box<dyn Task + Send>> + Sync);

pub const CHECKPOINT: &str = "checkpoint.safetensors";
pub const POLICY: &str = "policy.safetensors";
pub const CRITIC: &str = "critic.safetensors";

/// The scene seed of training episode i: a hash of (run seed, i), far from evaluation seeds.
pub fn train_scene_seed(seed: u64, episode: u64) -> u64 {
    splitmix64(splitmix64(seed.wrapping_add(0x7261_696e)) ^ episode)
}

pub fn splitmix64(mut x: u64) -> u64 {
    x = x.wrapping_add(0x9E37_79B9_7F4A_7C15);
    x = (x ^ (x >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
    x = (x ^ (x >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
    x ^ (x >> 31)
}

/// Counters a checkpoint carries besides tensors.
#[derive(Debug, Clone, Default, Serialize, Deserialize)]
struct SavedState {
    env_steps: u64,
    /// Checkpoints written before invalid throws were counted apart have none.
    #[serde(default)]
    invalid: u64,
    wall_s: f64,
    sample_rng_pos: f64,
    act_rng_pos: f64,
    recent: Vec<(bool, bool, f32)>,
}

/// Loss averages since the last log row.
#[derive(Default)]
struct LossWindow {
    critic: f64,
    actor: f64,
    actor_n: u64,
    n: u64,
    ent_coef: f64,
}

pub struct Trainer {
    pub cfg: Config,
    pub agent: Agent,
    pub buffer: ReplayBuffer,
    pub env_steps: u64,
    /// Episodes the simulator could not score (a MuJoCo warning): never stored, owed no update,
    /// kept out of the training statistics.
    pub invalid: u64,
    sample_rng: ChaCha8Rng,
    act_rng: ChaCha8Rng,
    recent: VecDeque<(bool, bool, f32)>,
    losses: LossWindow,
    wall_before: f64,
    started: Instant,
    last_log: (f64, u64, u64),
    dir: Option<PathBuf>,
    log: Option<RunLog>,
    pub last_eval: Option<EvalSummary>,
    /// The best policy on the validation scenes so far (`best_policy`).
    pub best: BestPolicy,
}

impl Trainer {
    /// A fresh run; `dir` (if any) receives logs, checkpoints and the policy.
    pub fn new(cfg: &Config, input: InputSpec, act_dim: usize, dir: Option<&Path>) -> Result<Self> {
        cfg.train.validate()?;
        let seed = cfg.train.seed;
        let agent = Agent::new(&cfg.learner, input, act_dim, seed)?;
        let buffer = ReplayBuffer::new(cfg.learner.buffer_size, input.dim(), act_dim)?;
        let log = dir.map(|d| RunLog::open(d, 0)).transpose()?;
        Ok(Self {
            cfg: cfg.clone(),
            agent,
            buffer,
            env_steps: 0,
            invalid: 0,
            sample_rng: ChaCha8Rng::seed_from_u64(splitmix64(seed ^ 0x5a3b1e)),
            act_rng: ChaCha8Rng::seed_from_u64(splitmix64(seed ^ 0xac7)),
            recent: VecDeque::new(),
            losses: LossWindow::default(),
            wall_before: 0.0,
            started: Instant::now(),
            last_log: (0.0, 0, 0),
            dir: dir.map(Path::to_path_buf),
            log,
            last_eval: None,
            best: BestPolicy::default(),
        })
    }

    /// How many environment steps the checkpoint in `dir` holds.
    pub fn checkpointed_steps(dir: &Path) -> Result<u64> {
        let map = load_tensors(&dir.join(CHECKPOINT), "checkpoint")?;
        let s: SavedState = tensor_json(map.get("trainer.state").context("checkpoint lacks trainer.state")?)?;
        Ok(s.env_steps)
    }

    /// Continues the run checkpointed in `dir`.
    pub fn resume(cfg: &Config, input: InputSpec, act_dim: usize, dir: &Path) -> Result<Self> {
        let mut t = Self::new(cfg, input, act_dim, None)?;
        let map = load_tensors(&dir.join(CHECKPOINT), "checkpoint")?;
        t.agent.load_state(&map).context("checkpoint does not match this run's networks")?;
        let get = |name: &str| map.get(name).cloned().with_context(|| format!("checkpoint lacks {name}"));
        t.buffer = ReplayBuffer::from_tensors(cfg.learner.buffer_size, input.dim(), act_dim, get)?;
        let s: SavedState = tensor_json(&get("trainer.state")?)?;
        t.env_steps = s.env_steps;
        t.invalid = s.invalid;
        t.wall_before = s.wall_s;
        t.sample_rng.set_word_pos(s.sample_rng_pos as u128);
        t.act_rng.set_word_pos(s.act_rng_pos as u128);
        t.recent = s.recent.into_iter().collect();
        t.last_log = (s.wall_s, s.env_steps, t.agent.updates);
        t.log = Some(RunLog::open(dir, s.env_steps)?);
        t.dir = Some(dir.to_path_buf());
        // The best as of the checkpoint; files a crashed run wrote after it are replaced.
        t.best = BestPolicy::from_checkpoint(&t.agent, &map)?;
        t.best.write(&t.agent, dir)?;
        Ok(t)
    }

    pub fn wall_s(&self) -> f64 {
        self.wall_before + self.started.elapsed().as_secs_f64()
    }

    /// Updates owed after `valid` scored episodes: none before learning_starts, then the UTD
    /// ratio.
    pub fn target_updates(&self, valid: u64) -> u64 {
        let ls = self.cfg.learner.learning_starts as u64;
        (valid.saturating_sub(ls) as f64 * self.cfg.learner.updates_per_step).floor() as u64
    }

    pub fn updates_owed(&self) -> bool {
        self.agent.updates < self.target_updates(self.env_steps - self.invalid)
    }

    /// The number of valid episodes after which the learner owes an update beyond `updates`:
    /// the smallest v with target_updates(v) > updates. Until then it waits for data.
    pub fn next_update_due(&self, updates: u64) -> u64 {
        let ls = self.cfg.learner.learning_starts as u64;
        let utd = self.cfg.learner.updates_per_step;
        // (v − ls)·utd ≥ updates + 1, then corrected for floating-point rounding either way.
        let mut v = ls + ((updates + 1) as f64 / utd).ceil() as u64;
        while v > ls && self.target_updates(v - 1) > updates {
            v -= 1;
        }
        while self.target_updates(v) <= updates {
            v += 1;
        }
        v
    }

    pub fn warming_up(&self, episode: u64) -> bool {
        episode < self.cfg.learner.learning_starts as u64
    }

    /// One gradient step on a fresh minibatch.
    pub fn update(&mut self) -> Result<UpdateStats> {
        let batch = self.buffer.sample(self.cfg.learner.batch_size(), &mut self.sample_rng)?;
        let s = self.agent.update(&batch)?;
        self.losses.critic += s.critic_loss;
        self.losses.n += 1;
        if let Some(a) = s.actor_loss {
            self.losses.actor += a;
            self.losses.actor_n += 1;
        }
        if let Some(e) = s.ent_coef {
            self.losses.ent_coef = e;
        }
        Ok(s)
    }

    /// Stores one finished episode. An invalid throw is only counted: it is not stored, owes no
    /// update and stays out of the success, collision and reward statistics.
    pub fn ingest(&mut self, obs: &[f32], act: &[f32], r: &StepResult) -> Result<()> {
        self.env_steps += 1;
        if !r.valid {
            self.invalid += 1;
            return Ok(());
        }
        // One-step episodes: the next observation is irrelevant (done = true); store obs.
        self.buffer.push(&Transition { obs, act, reward: r.reward as f32, next_obs: obs, done: true })?;
        self.recent.push_back((r.success, r.collision, r.reward as f32));
        while self.recent.len() > self.cfg.train.recent_window {
            self.recent.pop_front();
        }
        Ok(())
    }

    /// One finished episode, in the same order in both loops: store it, make the updates it is
    /// owed (`after_update` runs after each: the worker pool republishes there), then the log
    /// rows, evaluations and checkpoints due at this step.
    pub fn finish_episode(
        &mut self,
        obs: &[f32],
        act: &[f32],
        r: &StepResult,
        make_task: MakeTask,
        eval_threads: usize,
        mut after_update: impl FnMut(&Self) -> Result<()>,
    ) -> Result<()> {
        self.ingest(obs, act, r)?;
        while self.updates_owed() {
            self.update()?;
            after_update(self)?;
        }
        self.after_step(make_task, eval_threads)
    }

    /// Log rows, evaluations and checkpoints due at the current step.
    pub fn after_step(&mut self, make_task: MakeTask, eval_threads: usize) -> Result<()> {
        let tc = &self.cfg.train;
        let step = self.env_steps;
        let last = step == tc.steps;
        let (log, eval) = (step.is_multiple_of(tc.log_every), tc.eval_every > 0 && step.is_multiple_of(tc.eval_every));
        let checkpoint = step.is_multiple_of(tc.checkpoint_every);
        if log || last {
            self.log_progress()?;
        }
        if eval || last {
            self.evaluate_now(make_task, eval_threads)?;
        }
        if checkpoint || last {
            self.checkpoint()?;
        }
        Ok(())
    }

    fn log_progress(&mut self) -> Result<()> {
        let wall = self.wall_s();
        let (t0, s0, u0) = self.last_log;
        let dt = (wall - t0).max(1e-9);
        // Rates over the valid throws of the window; NaN while it has none.
        let n = if self.recent.is_empty() { f64::NAN } else { self.recent.len() as f64 };
        let l = std::mem::take(&mut self.losses);
        let ent = l.ent_coef;
        let row = ProgressRow {
            step: self.env_steps,
            wall_s: wall,
            episodes: self.env_steps,
            invalid: self.invalid,
            updates: self.agent.updates,
            success_rate: self.recent.iter().filter(|r| r.0).count() as f64 / n,
            collision_rate: self.recent.iter().filter(|r| r.1).count() as f64 / n,
            mean_reward: self.recent.iter().map(|r| r.2 as f64).sum::<f64>() / n,
            critic_loss: if l.n > 0 { l.critic / l.n as f64 } else { f64::NAN },
            actor_loss: if l.actor_n > 0 { l.actor / l.actor_n as f64 } else { f64::NAN },
            ent_coef: if self.agent.entropy.is_some() && l.n > 0 { ent } else { f64::NAN },
            throws_per_s: (self.env_steps - s0) as f64 / dt,
            updates_per_s: (self.agent.updates - u0) as f64 / dt,
        };
        self.last_log = (wall, self.env_steps, self.agent.updates);
        if let Some(log) = self.log.as_mut() {
            log.progress(&row)?;
        }
        // A run with a folder is a user's run: it shows progress. Tests and benches pass none.
        if self.dir.is_some() {
            super::progress_bar::show(&row, self.cfg.train.steps, self.last_eval.as_ref());
        }
        Ok(())
    }

    pub fn evaluate_now(&mut self, make_task: MakeTask, threads: usize) -> Result<EvalSummary> {
        let tc = &self.cfg.train;
        let e = evaluate(&self.agent.policy()?, make_task, tc.eval_episodes, tc.eval_seed, threads)?;
        let row = EvalRow::new(self.env_steps, self.wall_s(), &e);
        if let Some(log) = self.log.as_mut() {
            log.eval(&row)?;
        }
        let record = BestRecord { step: self.env_steps, success_rate: e.success_rate, episodes: e.episodes };
        if self.best.offer(&self.agent, record)?
            && let Some(dir) = &self.dir
        {
            self.best.write(&self.agent, dir)?;
        }
        self.last_eval = Some(e.clone());
        Ok(e)
    }

    /// Writes the full checkpoint, the critic and the policy, each through a temporary file.
    pub fn checkpoint(&mut self) -> Result<()> {
        let Some(dir) = self.dir.clone() else { return Ok(()) };
        let mut map = self.agent.state_tensors()?;
        for (name, t) in self.buffer.to_tensors()? {
            map.insert(name.to_string(), t);
        }
        let state = SavedState {
            env_steps: self.env_steps,
            invalid: self.invalid,
            wall_s: self.wall_s(),
            sample_rng_pos: self.sample_rng.get_word_pos() as f64,
            act_rng_pos: self.act_rng.get_word_pos() as f64,
            recent: self.recent.iter().copied().collect(),
        };
        map.insert("trainer.state".into(), json_tensor(&state)?);
        self.best.insert_into(&self.agent, &mut map)?;
        save_atomic(&map, &dir.join(CHECKPOINT))?;
        save_critic(&self.agent, &dir.join(CRITIC))?;
        save_policy(&self.agent, &dir.join(POLICY))
    }

    /// The one-thread loop: act with the current actor, step, store, update, in order.
    pub fn run_sync(&mut self, make_task: MakeTask, stop: &AtomicBool) -> Result<()> {
        crate::learning::denormals::flush_denormals_on_this_thread();
        let mut task = make_task()?;
        task.randomize_object(true);
        let mut obs = Vec::new();
        let act_dim = self.agent.spec.act_dim;
        let explore = self.agent.explore();
        let warmup_noise = self.agent.warmup_noise_std();
        while self.env_steps < self.cfg.train.steps {
            if stop.load(Ordering::Relaxed) {
                return self.checkpoint();
            }
            let episode = self.env_steps;
            task.reset(train_scene_seed(self.cfg.train.seed, episode), &mut obs)?;
            let action = if self.warming_up(episode) {
                warmup_action(act_dim, warmup_noise, &mut self.act_rng)
            } else {
                // The live actor's own storage: no copy is needed when nothing runs alongside.
                let live = Policy { actor: self.agent.actor.clone(), params: self.agent.actor_p.detached(), version: self.agent.updates };
                live.act(&obs, 1, explore, &mut self.act_rng)?
            };
            let r = task.step(&action)?;
            self.finish_episode(&obs, &action, &r, make_task, 1, |_| Ok(()))?;
        }
        Ok(())
    }

}
