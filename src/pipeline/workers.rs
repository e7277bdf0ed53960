//! The worker pool: W threads, each owning a task (its own MjData), act with the newest actor
//! snapshot the learner published and send finished episodes through a crossbeam channel; the
//! learner (this thread) stores them, updates, and publishes a snapshot every `publish_every`
//! updates, in the one-thread loop's order (`Trainer::finish_episode`). The update-to-data ratio
//! holds because each side waits for the other: the learner blocks when it owes no update, and a
//! worker may not start an episode more than `max_lead` beyond the one the learner's next update
//! waits for.
use super::learner_task::StepResult;
use super::trainer::{MakeTask, Trainer, train_scene_seed, splitmix64};
use crate::learning::policy::{Explore, Policy, warmup_action};
use anyhow::{Result, anyhow};
use crossbeam::channel::{self, RecvTimeoutError};
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use std::sync::atomic::{AtomicBool, AtomicU64, Ordering};
use std::sync::{Arc, Mutex};
use std::time::Duration;

/// What every worker needs to know of the run, fixed for its whole length.
#[derive(Clone, Copy)]
struct Plan {
    explore: Explore,
    warmup_noise: f64,
    act_dim: usize,
    total: u64,
    learning_starts: u64,
    seed: u64,
    /// The step the run (re)started at: workers' noise streams differ per start.
    start: u64,
}

struct Finished {
    obs: Vec<f32>,
    act: Vec<f32>,
    result: StepResult,
}

/// What the learner shares with the workers.
struct Shared {
    policy: Mutex<Arc<Policy>>,
    version: AtomicU64,
    next_episode: AtomicU64,
    /// Episodes allowed to start (see `allowed_episodes`).
    allowed: AtomicU64,
    stop: AtomicBool,
}

impl Trainer {
    pub fn run_workers(&mut self, make_task: MakeTask, workers: usize, interrupt: &AtomicBool) -> Result<()> {
        crate::learning::denormals::flush_denormals_on_this_thread();
        let total = self.cfg.train.steps;
        let shared = Shared {
            policy: Mutex::new(Arc::new(self.agent.policy()?)),
            version: AtomicU64::new(self.agent.updates),
            next_episode: AtomicU64::new(self.env_steps),
            allowed: AtomicU64::new(self.allowed_episodes()),
            stop: AtomicBool::new(false),
        };
        let plan = Plan {
            explore: self.agent.explore(),
            warmup_noise: self.agent.warmup_noise_std(),
            act_dim: self.agent.spec.act_dim,
            total,
            learning_starts: self.cfg.learner.learning_starts as u64,
            seed: self.cfg.train.seed,
            start: self.env_steps,
        };
        let (tx, rx) = channel::bounded::<Finished>(4 * workers.max(1));
        let publish_every = self.cfg.train.publish_every;

        std::thread::scope(|s| -> Result<()> {
            let handles: Vec<_> = (0..workers)
                .map(|w| {
                    let tx = tx.clone();
                    let shared = &shared;
                    s.spawn(move || -> Result<()> {
                        let r = worker(w, shared, tx, make_task, plan);
                        if r.is_err() {
                            shared.stop.store(true, Ordering::Relaxed);
                        }
                        r
                    })
                })
                .collect();
            drop(tx);

            let learner = (|| -> Result<()> {
                let republish = |t: &Trainer| -> Result<()> {
                    shared.allowed.store(t.allowed_episodes(), Ordering::Release);
                    if t.agent.updates.is_multiple_of(publish_every) {
                        *shared.policy.lock().map_err(|_| anyhow!("policy lock poisoned"))? = Arc::new(t.agent.policy()?);
                        shared.version.store(t.agent.updates, Ordering::Release);
                    }
                    Ok(())
                };
                while self.env_steps < total {
                    if interrupt.load(Ordering::Relaxed) || shared.stop.load(Ordering::Relaxed) {
                        return Ok(());
                    }
                    match rx.recv_timeout(Duration::from_millis(50)) {
                        Ok(f) => {
                            self.finish_episode(&f.obs, &f.act, &f.result, make_task, workers, republish)?;
                            // An episode that owed no update (warm-up, an invalid throw, a UTD
                            // below 1) still moves the allowance on.
                            shared.allowed.store(self.allowed_episodes(), Ordering::Release);
                        }
                        Err(RecvTimeoutError::Timeout) => {}
                        Err(RecvTimeoutError::Disconnected) => {
                            return Err(anyhow!("the workers stopped after {} of {total} episodes", self.env_steps));
                        }
                    }
                }
                Ok(())
            })();
            shared.stop.store(true, Ordering::Relaxed);
            drop(rx);
            let mut first_err = learner.err();
            for h in handles {
                let r = h.join().unwrap_or_else(|_| Err(anyhow!("a worker thread panicked")));
                if let (Err(e), None) = (r, first_err.as_ref()) {
                    first_err = Some(e);
                }
            }
            first_err.map_or(Ok(()), Err)
        })?;
        if interrupt.load(Ordering::Relaxed) {
            self.checkpoint()?;
        }
        Ok(())
    }

    /// Episodes the workers may have started: all those the learner can take in before it owes
    /// its next update (it then waits for that episode, so at least one more must be allowed,
    /// whatever `max_lead` is), plus the invalid ones (they owe nothing), plus `max_lead`.
    fn allowed_episodes(&self) -> u64 {
        self.next_update_due(self.agent.updates) + self.invalid + self.cfg.train.max_lead
    }
}

fn worker(w: usize, shared: &Shared, tx: channel::Sender<Finished>, make_task: MakeTask, plan: Plan) -> Result<()> {
    let Plan { explore, warmup_noise, act_dim, total, learning_starts, seed, start } = plan;
    let mut task = make_task()?;
    task.randomize_object(true);
    let mut rng = ChaCha8Rng::seed_from_u64(splitmix64(seed ^ splitmix64(w as u64 + 1) ^ start));
    let mut policy = shared.policy.lock().map_err(|_| anyhow!("policy lock poisoned"))?.clone();
    loop {
        if shared.stop.load(Ordering::Relaxed) {
            return Ok(());
        }
        // Claim an episode only when the update-to-data ratio allows it.
        let next = shared.next_episode.load(Ordering::Acquire);
        if next >= total {
            return Ok(());
        }
        if next >= shared.allowed.load(Ordering::Acquire) {
            std::thread::sleep(Duration::from_micros(200));
            continue;
        }
        if shared.next_episode.compare_exchange(next, next + 1, Ordering::AcqRel, Ordering::Relaxed).is_err() {
            continue;
        }
        if shared.version.load(Ordering::Acquire) != policy.version {
            policy = shared.policy.lock().map_err(|_| anyhow!("policy lock poisoned"))?.clone();
        }
        let mut obs = Vec::new();
        task.reset(train_scene_seed(seed, next), &mut obs)?;
        let act = if next < learning_starts {
            warmup_action(act_dim, warmup_noise, &mut rng)
        } else {
            policy.act(&obs, 1, explore, &mut rng)?
        };
        let result = task.step(&act)?;
        if tx.send(Finished { obs, act, result }).is_err() {
            return Ok(()); // the learner has stopped
        }
    }
}
