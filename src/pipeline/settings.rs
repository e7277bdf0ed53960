//! Settings of a training run (`train` in the config): what is trained on, for how long, and how
//! the threads, evaluations and checkpoints are laid out.
use anyhow::{Result, bail, ensure};
use serde::{Deserialize, Serialize};
use std::fmt;
use std::str::FromStr;

use crate::task::objects::ObjectKind;

/// The state representation the policy reads.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, clap::ValueEnum)]
#[serde(rename_all = "lowercase")]
pub enum Repr {
    /// Explicit obstacle poses: 13 + 6K values, so a policy is tied to its obstacle count.
    Epr,
    /// The M×M potential field (plus the kernel block), read by the CNN: any obstacle count.
    Pfr,
}

/// How many obstacles each training scene has: a fixed count, or drawn from 0–5 per episode.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(try_from = "String", into = "String")]
pub enum Obstacles {
    Fixed(usize),
    Mixed,
}

/// The counts `mixed` draws from.
pub const MIXED_MAX: usize = 5;
/// Obstacle slots in the scene model.
pub const MAX_OBSTACLES: usize = crate::sim::OBSTACLE_SLOTS;

impl FromStr for Obstacles {
    type Err = anyhow::Error;
    fn from_str(s: &str) -> Result<Self> {
        if s == "mixed" {
            return Ok(Obstacles::Mixed);
        }
        match s.parse::<usize>() {
            Ok(k) if k <= MAX_OBSTACLES => Ok(Obstacles::Fixed(k)),
            _ => bail!("obstacles must be a count 0..={MAX_OBSTACLES} or 'mixed', got '{s}'"),
        }
    }
}

impl TryFrom<String> for Obstacles {
    type Error = anyhow::Error;
    fn try_from(s: String) -> Result<Self> {
        s.parse()
    }
}

impl From<Obstacles> for String {
    fn from(o: Obstacles) -> String {
        o.to_string()
    }
}

impl fmt::Display for Obstacles {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Obstacles::Fixed(k) => write!(f, "{k}"),
            Obstacles::Mixed => f.write_str("mixed"),
        }
    }
}

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct TrainConfig {
    pub repr: Repr,
    pub obstacles: Obstacles,
    pub object: ObjectKind,
    /// Total environment steps (= episodes: every episode is one throw).
    pub steps: u64,
    pub seed: u64,
    /// Simulation worker threads; 0 = the cores left after the learner's.
    pub workers: usize,
    /// Threads for the learner's matrix arithmetic.
    pub learner_threads: usize,
    /// Allow workers + learner threads to exceed the machine's cores.
    pub oversubscribe: bool,
    /// One thread, in order, bit-for-bit reproducible from the seed.
    pub sync: bool,
    /// The learner publishes a fresh actor snapshot to the workers every this many updates.
    pub publish_every: u64,
    /// Episodes a worker may start beyond the one the learner's next update waits for (async
    /// mode; 0 = lock-step).
    pub max_lead: u64,
    /// Evaluate every this many environment steps (0: only at the end).
    pub eval_every: u64,
    pub eval_episodes: usize,
    /// First scene seed of the held-out evaluation scenes (training scenes never use these).
    pub eval_seed: u64,
    pub checkpoint_every: u64,
    /// A progress.csv row every this many environment steps.
    pub log_every: u64,
    /// Episodes the "recent" training success rate and reward average over.
    pub recent_window: usize,
}

impl Default for TrainConfig {
    fn default() -> Self {
        Self {
            repr: Repr::Epr,
            obstacles: Obstacles::Fixed(0),
            object: ObjectKind::Milk,
            steps: 100_000,
            seed: 0,
            workers: 0,
            learner_threads: 1,
            oversubscribe: false,
            sync: false,
            publish_every: 50,
            max_lead: 8,
            eval_every: 10_000,
            eval_episodes: 500,
            eval_seed: 900_000_000,
            checkpoint_every: 5_000,
            log_every: 1_000,
            recent_window: 1_000,
        }
    }
}

impl TrainConfig {
    pub fn validate(&self) -> Result<()> {
        ensure!(self.steps > 0, "train.steps must be positive (--steps 0 trains nothing)");
        if self.repr == Repr::Epr && self.obstacles == Obstacles::Mixed {
            bail!("EPR grows with the obstacle count, so it cannot train on mixed counts: use --repr pfr");
        }
        ensure!(self.learner_threads > 0, "train.learner_threads must be at least 1");
        ensure!(self.publish_every > 0 && self.checkpoint_every > 0 && self.log_every > 0, "train.publish_every, checkpoint_every and log_every must be positive");
        ensure!(self.eval_episodes > 0, "train.eval_episodes must be positive");
        ensure!(self.recent_window > 0, "train.recent_window must be positive");
        Ok(())
    }

    /// Worker threads: as asked, else the cores the learner leaves (at least one).
    pub fn resolved_workers(&self) -> usize {
        if self.workers > 0 {
            return self.workers;
        }
        default_workers().saturating_sub(self.learner_threads).max(1)
    }

    /// Refuses a thread plan larger than the machine unless asked to oversubscribe.
    pub fn check_thread_budget(&self) -> Result<()> {
        let cores = default_workers();
        let want = if self.sync { 1 } else { self.resolved_workers() + self.learner_threads };
        if want > cores && !self.oversubscribe {
            bail!(
                "{} workers + {} learner threads exceed this machine's {cores} cores (pass --oversubscribe to allow it)",
                self.resolved_workers(),
                self.learner_threads
            );
        }
        Ok(())
    }
}

/// Threads to use when the user did not say: the machine's cores.
pub fn default_workers() -> usize {
    std::thread::available_parallelism().map(|n| n.get()).unwrap_or(1)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn obstacle_counts_parse_and_round_trip() {
        assert_eq!("3".parse::<Obstacles>().unwrap(), Obstacles::Fixed(3));
        assert_eq!("mixed".parse::<Obstacles>().unwrap(), Obstacles::Mixed);
        assert!("nine".parse::<Obstacles>().unwrap_err().to_string().contains("'nine'"));
        assert!("9".parse::<Obstacles>().is_err());
        let json = serde_json::to_string(&Obstacles::Mixed).unwrap();
        assert_eq!(serde_json::from_str::<Obstacles>(&json).unwrap(), Obstacles::Mixed);
    }

    #[test]
    fn epr_cannot_mix_counts_and_zero_steps_is_refused() {
        let c = TrainConfig { obstacles: Obstacles::Mixed, ..Default::default() };
        assert!(c.validate().unwrap_err().to_string().contains("pfr"));
        let c = TrainConfig { steps: 0, ..Default::default() };
        assert!(c.validate().unwrap_err().to_string().contains("--steps 0"));
    }
}
