//! One-step tasks as the learner sees them: reset writes an observation row, step takes an action
//! in [-1, 1]^A and returns its reward. `ThrowTask` adapts the MuJoCo throwing env (EPR or PFR
//! rows); `QuadraticBandit` is a known-optimum task for tests of the learners and the pipeline.
use super::settings::{MIXED_MAX, Obstacles, Repr};
use crate::config::Config;
use crate::learning::net_spec::InputSpec;
use crate::task::env::ThrowEnv;
use crate::task::objects::ObjectKind;
use crate::task::observation;
use crate::task::failure::{Failure, classify};
use crate::task::outcome::ThrowOutcome;
use anyhow::{Result, bail};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct StepResult {
    pub reward: f64,
    pub success: bool,
    pub collision: bool,
    /// False when the simulator could not score the throw (a MuJoCo warning): never learned from.
    pub valid: bool,
    /// Why it failed (None for a success, and for tasks that do not say).
    pub failure: Option<Failure>,
}

pub trait Task {
    fn input(&self) -> InputSpec;
    fn act_dim(&self) -> usize;
    /// Starts the episode whose scene is drawn from `scene_seed`, writing its observation.
    fn reset(&mut self, scene_seed: u64, obs: &mut Vec<f32>) -> Result<()>;
    fn step(&mut self, action: &[f32]) -> Result<StepResult>;
    /// Training tasks draw a new object per episode where the config asks for it; evaluation
    /// tasks never call this and throw the object as modelled.
    fn randomize_object(&mut self, _on: bool) {}
}

impl<T: Task + ?Sized> Task for Box<T> {
    fn input(&self) -> InputSpec {
        (**self).input()
    }
    fn act_dim(&self) -> usize {
        (**self).act_dim()
    }
    fn reset(&mut self, scene_seed: u64, obs: &mut Vec<f32>) -> Result<()> {
        (**self).reset(scene_seed, obs)
    }
    fn step(&mut self, action: &[f32]) -> Result<StepResult> {
        (**self).step(action)
    }
    fn randomize_object(&mut self, on: bool) {
        (**self).randomize_object(on)
    }
}

/// The observation layout of a representation.
pub fn input_spec(cfg: &Config, repr: Repr, obstacles: Obstacles) -> Result<InputSpec> {
    Ok(match (repr, obstacles) {
        (Repr::Epr, Obstacles::Fixed(k)) => InputSpec::Flat { dim: observation::epr_len(k, cfg.scene.random_obstacle_sizes.is_some()) },
        (Repr::Epr, Obstacles::Mixed) => bail!("EPR needs a fixed obstacle count"),
        // The leading values of the EPR row (`config::PfrState`).
        (Repr::Pfr, _) => InputSpec::Grid { side: cfg.pfr.grid, extra: cfg.pfr.state.extra() },
    })
}

pub struct ThrowTask {
    env: ThrowEnv,
    repr: Repr,
    object: ObjectKind,
    obstacles: Obstacles,
    input: InputSpec,
    action: [f64; 4],
    /// This episode's obstacle count (drawn per scene when the setting is mixed).
    count: usize,
}

impl ThrowTask {
    pub fn new(cfg: &Config, repr: Repr, object: ObjectKind, obstacles: Obstacles) -> Result<Self> {
        let input = input_spec(cfg, repr, obstacles)?;
        Ok(Self { env: ThrowEnv::new(cfg)?, repr, object, obstacles, input, action: [0.0; 4], count: 0 })
    }

    pub fn env(&self) -> &ThrowEnv {
        &self.env
    }

    pub fn object(&self) -> ObjectKind {
        self.object
    }

    /// The obstacle count of the current episode.
    pub fn episode_obstacles(&self) -> usize {
        self.count
    }

    /// One throw with the whole outcome (landing, release, end), for callers that report more
    /// than the learner's reward (the Python binding, per-episode evaluation output).
    pub fn throw(&mut self, action: &[f32]) -> Result<ThrowOutcome> {
        if action.len() != 4 {
            bail!("an action has 4 components, got {}", action.len());
        }
        for (a, &v) in self.action.iter_mut().zip(action) {
            *a = v as f64;
        }
        self.env.step(&self.action, false)
    }
}

impl Task for ThrowTask {
    fn input(&self) -> InputSpec {
        self.input
    }

    fn act_dim(&self) -> usize {
        4
    }

    fn reset(&mut self, scene_seed: u64, obs: &mut Vec<f32>) -> Result<()> {
        let k = match self.obstacles {
            Obstacles::Fixed(k) => k,
            // The count comes from its own stream so that it never correlates with the layout.
            Obstacles::Mixed => ChaCha8Rng::seed_from_u64(scene_seed ^ 0x00b5_7ac1e5).gen_range(0..=MIXED_MAX),
        };
        self.env.reset(scene_seed, self.object, k)?;
        self.count = k;
        obs.clear();
        let epr = self.env.epr()?;
        match self.repr {
            Repr::Epr => obs.extend(epr.iter().map(|&v| v as f32)),
            Repr::Pfr => {
                for row in self.env.pfr()? {
                    obs.extend(row.iter().map(|&v| v as f32));
                }
                // The rest of the row: the EPR row's leading values (`config::PfrState`).
                let extra = self.input.dim() - obs.len();
                obs.extend(epr[..extra].iter().map(|&v| v as f32));
            }
        }
        debug_assert_eq!(obs.len(), self.input.dim());
        Ok(())
    }

    fn randomize_object(&mut self, on: bool) {
        self.env.randomize_object(on);
    }

    fn step(&mut self, action: &[f32]) -> Result<StepResult> {
        let o = self.throw(action)?;
        let failure = classify(&o, self.env.scene()?);
        Ok(StepResult { reward: o.reward, success: o.success, collision: o.collision, valid: o.valid, failure })
    }
}

/// A contextual bandit with a known optimum: the observation s ∈ [-1, 1]^d is drawn per episode,
/// the best action is a*(s) = 0.6·tanh(W s) for a fixed W, and the reward is 1 − |a − a*|².
/// "Success" means reward > 0.98.
pub struct QuadraticBandit {
    obs_dim: usize,
    act_dim: usize,
    w: Vec<f64>,
    obs: Vec<f64>,
}

impl QuadraticBandit {
    pub fn new(obs_dim: usize, act_dim: usize) -> Self {
        let mut rng = ChaCha8Rng::seed_from_u64(77);
        let w = (0..obs_dim * act_dim).map(|_| rng.gen_range(-1.0..1.0)).collect();
        Self { obs_dim, act_dim, w, obs: vec![0.0; obs_dim] }
    }

    pub fn optimum(&self) -> Vec<f64> {
        (0..self.act_dim).map(|j| 0.6 * (0..self.obs_dim).map(|i| self.w[j * self.obs_dim + i] * self.obs[i]).sum::<f64>().tanh()).collect()
    }
}

impl Task for QuadraticBandit {
    fn input(&self) -> InputSpec {
        InputSpec::Flat { dim: self.obs_dim }
    }

    fn act_dim(&self) -> usize {
        self.act_dim
    }

    fn reset(&mut self, scene_seed: u64, obs: &mut Vec<f32>) -> Result<()> {
        let mut rng = ChaCha8Rng::seed_from_u64(scene_seed);
        for v in self.obs.iter_mut() {
            *v = rng.gen_range(-1.0..1.0);
        }
        obs.clear();
        obs.extend(self.obs.iter().map(|&v| v as f32));
        Ok(())
    }

    fn step(&mut self, action: &[f32]) -> Result<StepResult> {
        let err: f64 = self.optimum().iter().zip(action).map(|(o, &a)| (o - a as f64).powi(2)).sum();
        let reward = 1.0 - err;
        Ok(StepResult { reward, success: reward > 0.98, collision: false, valid: true, failure: None })
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::config::PfrState;

    /// Beside the grid: the EPR row's first 13 values (the paper's state: kernel block, object,
    /// basket, d, d_x, d_y) by default, its first 7 with `kernel_object`.
    #[test]
    fn the_pfr_row_ends_with_the_configured_state() {
        for (state, extra) in [(PfrState::Paper, 13), (PfrState::KernelObject, 7)] {
            let mut cfg = Config::default();
            cfg.pfr.state = state;
            let mut task = ThrowTask::new(&cfg, Repr::Pfr, ObjectKind::Milk, Obstacles::Fixed(2)).unwrap();
            let mut obs = Vec::new();
            task.reset(17, &mut obs).unwrap();
            let cells = cfg.pfr.grid * cfg.pfr.grid;
            assert_eq!(obs.len(), cells + extra);
            assert_eq!(task.input(), InputSpec::Grid { side: cfg.pfr.grid, extra });
            let epr: Vec<f32> = task.env().epr().unwrap().iter().map(|&v| v as f32).collect();
            assert_eq!(&obs[cells..], &epr[..extra], "{state:?}");
        }
    }
}
