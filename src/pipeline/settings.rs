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

/// The paper's names: EPR, PFR.
impl fmt::Display for Repr {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(match self {
            Repr::Epr => "EPR",
            Repr::Pfr => "PFR",
        })
    }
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
    /// Simulation worker threads; 0 = chosen for the representation (see `TrainConfig::threads`).
    pub workers: usize,
    /// Threads for the learner's matrix arithmetic; 0 = chosen for the representation.
    pub learner_threads: usize,
    /// Allow workers + learner threads given by hand to exceed the machine's cores.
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
            learner_threads: 0,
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
        ensure!(self.publish_every > 0 && self.checkpoint_every > 0 && self.log_every > 0, "train.publish_every, checkpoint_every and log_every must be positive");
        ensure!(self.eval_episodes > 0, "train.eval_episodes must be positive");
        ensure!(self.recent_window > 0, "train.recent_window must be positive");
        Ok(())
    }

    /// The thread plan on the cores this process may use (`available_cores`).
    pub fn threads(&self) -> Threads {
        self.threads_on(available_cores())
    }

    /// The thread plan on `cores`. What is given is kept; what is 0 is chosen for the
    /// representation from `docs/performance.md`'s real runs. A PFR update is large and a throw
    /// needs a tenth of a core at its pace, so the learner takes every core and one worker runs
    /// beside it (SAC-PFR15 on 2 cores: 20.1 steps/s, against 12.6 with one learner thread). An
    /// EPR update is small (a second learner thread gained nothing: 123 → 120 steps/s) and a throw
    /// needs most of a core, so one learner thread and a worker on every other core.
    pub fn threads_on(&self, cores: usize) -> Threads {
        let cores = cores.max(1);
        if self.sync {
            return Threads { workers: 0, learner_threads: 1, chosen: false, beside: false, cores };
        }
        let chosen = self.workers == 0 || self.learner_threads == 0;
        let (workers, learner_threads) = match self.repr {
            Repr::Pfr => (pick(self.workers, 1), pick(self.learner_threads, cores)),
            Repr::Epr => {
                let learner = pick(self.learner_threads, 1);
                (pick(self.workers, cores.saturating_sub(learner).max(1)), learner)
            }
        };
        let beside = self.repr == Repr::Pfr && workers == 1 && self.learner_threads == 0;
        Threads { workers, learner_threads, chosen, beside, cores }
    }

    /// Refuses a plan given by hand that is larger than the machine unless asked to
    /// oversubscribe (a chosen plan oversubscribes only where it means to: PFR's worker, one core).
    pub fn check_thread_budget(&self) -> Result<()> {
        self.check_threads(self.threads())
    }

    /// `check_thread_budget` on a plan already resolved.
    pub fn check_threads(&self, t: Threads) -> Result<()> {
        if t.cpus() > t.cores && !self.oversubscribe && !t.oversubscribes_by_design() {
            bail!(
                "{} workers + {} learner threads exceed the {} cores this process may use (pass --oversubscribe to allow it)",
                t.workers,
                t.learner_threads,
                t.cores
            );
        }
        Ok(())
    }

    /// This config with its thread plan written in, as a run records it.
    pub fn with_threads(&self) -> TrainConfig {
        self.with_threads_of(self.threads())
    }

    /// `with_threads` with a plan already resolved.
    pub fn with_threads_of(&self, t: Threads) -> TrainConfig {
        let mut c = self.clone();
        if !self.sync {
            (c.workers, c.learner_threads) = (t.workers, t.learner_threads);
            c.oversubscribe |= t.oversubscribes_by_design();
        }
        c
    }
}

fn pick(given: usize, otherwise: usize) -> usize {
    if given > 0 { given } else { otherwise }
}

/// A run's threads: simulation workers (0 under `sync`) and learner threads, whether any of it was
/// chosen rather than given, whether the one worker rides beside a learner on every core (PFR),
/// and the cores it was chosen for.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Threads {
    pub workers: usize,
    pub learner_threads: usize,
    pub chosen: bool,
    pub beside: bool,
    pub cores: usize,
}

impl Threads {
    /// Whether the plan was chosen to run more threads than cores on purpose: PFR's worker
    /// beside a learner on every core, or any plan on one core.
    pub fn oversubscribes_by_design(&self) -> bool {
        self.chosen && self.workers + self.learner_threads > self.cores && (self.beside || self.cores == 1)
    }

    /// The cores the plan occupies: a worker riding beside the learner takes none of its own.
    pub fn cpus(&self) -> usize {
        match (self.workers, self.beside) {
            (0, _) => 1,
            (_, true) => self.learner_threads,
            (w, false) => w + self.learner_threads,
        }
    }
}

impl fmt::Display for Threads {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        if self.workers == 0 {
            return write!(f, "one thread (sync)");
        }
        let how = if self.chosen { "chosen for the representation" } else { "as given" };
        let beside = if self.beside { " (the worker beside the learner)" } else { "" };
        write!(f, "{} simulation worker(s) + {} learner thread(s){beside}, {how}, on the {} core(s) this process may use", self.workers, self.learner_threads, self.cores)
    }
}

/// The cores this process may use: std's count honours the CPU affinity mask (taskset, SLURM's
/// binding) and cgroup CPU quotas (containers), not just the machine's cores.
pub fn available_cores() -> usize {
    std::thread::available_parallelism().map(|n| n.get()).unwrap_or(1)
}

/// Threads for parallel work (evaluation, oracle, benches) when the user did not say.
pub fn default_workers() -> usize {
    available_cores()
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
    fn the_thread_plan_is_chosen_per_representation_and_kept_where_given() {
        let pfr = TrainConfig { repr: Repr::Pfr, obstacles: Obstacles::Mixed, ..Default::default() };
        let epr = TrainConfig::default();
        let plan = |c: &TrainConfig, cores| {
            let t = c.threads_on(cores);
            (t.workers, t.learner_threads, t.cpus())
        };
        assert_eq!(plan(&pfr, 2), (1, 2, 2), "PFR: the learner on every core, one worker beside it");
        assert_eq!(plan(&pfr, 8), (1, 8, 8));
        assert_eq!(plan(&epr, 2), (1, 1, 2), "EPR: one learner thread, workers on the rest");
        assert_eq!(plan(&epr, 8), (7, 1, 8));
        assert_eq!(plan(&epr, 1), (1, 1, 2));
        assert_eq!(plan(&TrainConfig { sync: true, ..pfr.clone() }, 8), (0, 1, 1));
        assert_eq!(plan(&TrainConfig { workers: 3, learner_threads: 2, ..pfr.clone() }, 2), (3, 2, 5), "given numbers are kept");
        // A chosen plan passes the budget and is recorded as one that passes it again.
        for (c, cores) in [(&pfr, 2), (&epr, 2), (&epr, 1)] {
            let t = c.threads_on(cores);
            c.check_threads(t).unwrap();
            let recorded = c.with_threads_of(t);
            assert!(recorded.workers > 0 && recorded.learner_threads > 0);
            recorded.check_threads(recorded.threads_on(cores)).unwrap();
        }
        // A plan given by hand larger than the machine needs --oversubscribe.
        let big = TrainConfig { workers: 2, learner_threads: 2, ..epr.clone() };
        assert!(big.check_threads(big.threads_on(2)).unwrap_err().to_string().contains("--oversubscribe"));
        let allowed = TrainConfig { oversubscribe: true, ..big };
        allowed.check_threads(allowed.threads_on(2)).unwrap();
    }

    #[test]
    fn epr_cannot_mix_counts_and_zero_steps_is_refused() {
        let c = TrainConfig { obstacles: Obstacles::Mixed, ..Default::default() };
        assert!(c.validate().unwrap_err().to_string().contains("pfr"));
        let c = TrainConfig { steps: 0, ..Default::default() };
        assert!(c.validate().unwrap_err().to_string().contains("--steps 0"));
    }
}
