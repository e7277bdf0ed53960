//! Learner hyperparameters. Defaults are the paper's table (Stable-Baselines3's semantics); keys
//! left unset (`null`) take the chosen algorithm's default when the config is resolved.
use super::precision::Precision;
use anyhow::{Result, ensure};
use serde::{Deserialize, Serialize};

#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord, Serialize, Deserialize, clap::ValueEnum)]
#[serde(rename_all = "lowercase")]
pub enum Algo {
    Sac,
    Td3,
    Ddpg,
}

impl Algo {
    pub fn name(self) -> &'static str {
        match self {
            Algo::Sac => "sac",
            Algo::Td3 => "td3",
            Algo::Ddpg => "ddpg",
        }
    }
}

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct LearnerConfig {
    pub algo: Algo,
    /// Hidden layers of the actor and critic MLPs.
    pub hidden: Vec<usize>,
    pub learning_rate: f64,
    /// SAC 256, TD3 and DDPG 100.
    pub batch_size: Option<usize>,
    pub buffer_size: usize,
    pub tau: f64,
    pub gamma: f64,
    /// Environment steps with uniform actions before the first update.
    pub learning_starts: usize,
    /// Gradient updates per environment step (the update-to-data ratio).
    pub updates_per_step: f64,
    /// TD3 2, DDPG 1 (SAC updates its actor every step).
    pub policy_delay: Option<u64>,
    /// TD3 0.2 / 0.5; DDPG 0 / 0.
    pub target_policy_noise: Option<f64>,
    pub target_noise_clip: Option<f64>,
    /// Std of the Gaussian exploration noise of TD3 and DDPG.
    pub exploration_noise: f64,
    /// SAC and TD3 2, DDPG 1.
    pub n_critics: Option<usize>,
    /// SAC's initial entropy coefficient (SB3's "auto" starts at 1).
    pub init_ent_coef: f64,
    /// SAC's target entropy; default −dim(A).
    pub target_entropy: Option<f64>,
    /// Skip the target networks when a whole batch is terminal (the target is then the reward).
    pub skip_terminal_targets: bool,
    /// The actor loss reads the critic's encoder features of the batch as computed for the
    /// critic loss (before that step) instead of encoding the batch again with the stepped
    /// encoder. Saves one encoder pass per update (a third of PFR's cost); EPR has no encoder,
    /// so there it changes nothing. false = Stable-Baselines3's order exactly.
    pub reuse_critic_features: bool,
    /// "bf16": the large products (PFR's second convolution and dense layer) read bf16
    /// operands, with f32 accumulation, master weights and Adam moments; refused where the CPU
    /// has no bf16 instructions ("bf16_emulated" runs the same rounding there, slowly; see
    /// `precision::check`). Written into a run's config only when not f32, so f32 runs (and
    /// sweep cell hashes) from before the option stay valid.
    #[serde(skip_serializing_if = "Precision::is_f32")]
    pub precision: Precision,
    /// Against saturating deterministic actors (README, "Deviations"): λ of a penalty
    /// λ · mean over the batch of Σ_j u_j² on the actor head's pre-tanh output u, added to TD3's
    /// and DDPG's actor loss, as rlkit's DDPG `policy_pre_activation_weight`. Unset (null), it is
    /// `PFR_PREACT_PENALTY` for TD3 and DDPG on the potential field, where without it their
    /// actors sit at the box edge (results/saturation/), and 0 (the paper's loss) for EPR; SAC,
    /// whose entropy term holds its mean back, never has one. The run's config.json writes the
    /// value used. (The extension keys are left out of a written config while unset or off, so
    /// runs and sweep cells made before they existed keep their configs and hashes.)
    #[serde(skip_serializing_if = "unset_or_zero")]
    pub actor_preact_penalty: Option<f64>,
    /// Extension: the actor reads the critic's encoder features with the gradient stopped, so
    /// the critic's loss alone trains the CNN (the practice of pixel-based DrQ-v2 and SAC-AE);
    /// the actor's own encoder weights are a copy of the critic's, refreshed after every critic
    /// step, so a policy file acts alone. PFR only (EPR has no encoder).
    #[serde(skip_serializing_if = "std::ops::Not::not")]
    pub actor_reads_critic_encoder: bool,
    /// Extension: the actor's Adam learning rate, when not `learning_rate`.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub actor_learning_rate: Option<f64>,
    /// The PFR encoder's layers (the paper's unless set; left out of a written config then).
    #[serde(skip_serializing_if = "EncoderSpec::is_paper")]
    pub encoder: EncoderSpec,
    /// Extension: a LayerNorm before each hidden ReLU of the actor's and critics' MLPs (as
    /// DroQ's and CrossQ's critics); off in the paper.
    #[serde(skip_serializing_if = "std::ops::Not::not")]
    pub layer_norm: bool,
}

fn unset_or_zero(v: &Option<f64>) -> bool {
    v.is_none_or(|v| v == 0.0)
}

/// The pre-tanh penalty TD3 and DDPG take on the potential field unless told otherwise: rlkit's
/// DDPG default `policy_pre_activation_weight`, as the saturation issue proposed it (not tuned).
pub const PFR_PREACT_PENALTY: f64 = 1e-3;

impl Default for LearnerConfig {
    fn default() -> Self {
        Self {
            algo: Algo::Sac,
            hidden: vec![256, 256],
            learning_rate: 3e-4,
            batch_size: None,
            buffer_size: 50_000,
            tau: 0.005,
            gamma: 0.99,
            learning_starts: 100,
            updates_per_step: 1.0,
            policy_delay: None,
            target_policy_noise: None,
            target_noise_clip: None,
            exploration_noise: 0.1,
            n_critics: None,
            init_ent_coef: 1.0,
            target_entropy: None,
            skip_terminal_targets: true,
            reuse_critic_features: true,
            precision: Precision::F32,
            actor_preact_penalty: None,
            actor_reads_critic_encoder: false,
            actor_learning_rate: None,
            encoder: EncoderSpec::default(),
            layer_norm: false,
        }
    }
}

impl LearnerConfig {
    pub fn batch_size(&self) -> usize {
        self.batch_size.unwrap_or(if self.algo == Algo::Sac { 256 } else { 100 })
    }
    pub fn policy_delay(&self) -> u64 {
        self.policy_delay.unwrap_or(if self.algo == Algo::Td3 { 2 } else { 1 })
    }
    pub fn target_policy_noise(&self) -> f64 {
        self.target_policy_noise.unwrap_or(if self.algo == Algo::Td3 { 0.2 } else { 0.0 })
    }
    pub fn target_noise_clip(&self) -> f64 {
        self.target_noise_clip.unwrap_or(if self.algo == Algo::Td3 { 0.5 } else { 0.0 })
    }
    pub fn n_critics(&self) -> usize {
        self.n_critics.unwrap_or(if self.algo == Algo::Ddpg { 1 } else { 2 })
    }
    /// λ of the pre-tanh penalty for networks with (`encoder`: PFR) or without an encoder.
    pub fn actor_preact_penalty(&self, encoder: bool) -> f64 {
        match (self.algo, self.actor_preact_penalty) {
            (Algo::Sac, _) => 0.0,
            (_, Some(l)) => l,
            (_, None) => if encoder { PFR_PREACT_PENALTY } else { 0.0 },
        }
    }
    pub fn actor_learning_rate(&self) -> f64 {
        self.actor_learning_rate.unwrap_or(self.learning_rate)
    }
    pub fn target_entropy(&self, act_dim: usize) -> f64 {
        self.target_entropy.unwrap_or(-(act_dim as f64))
    }

    /// Every algorithm-dependent default written out, as it goes into a run's config.json
    /// (`encoder`: the networks have a CNN encoder, PFR).
    pub fn resolved(&self, act_dim: usize, encoder: bool) -> Self {
        Self {
            batch_size: Some(self.batch_size()),
            policy_delay: Some(self.policy_delay()),
            target_policy_noise: Some(self.target_policy_noise()),
            target_noise_clip: Some(self.target_noise_clip()),
            n_critics: Some(self.n_critics()),
            target_entropy: (self.algo == Algo::Sac).then(|| self.target_entropy(act_dim)),
            actor_preact_penalty: Some(self.actor_preact_penalty(encoder)),
            ..self.clone()
        }
    }

    pub fn validate(&self) -> Result<()> {
        ensure!(!self.hidden.is_empty() && self.hidden.iter().all(|&h| h > 0), "learner.hidden must list positive layer widths");
        ensure!(self.learning_rate > 0.0, "learner.learning_rate must be positive");
        ensure!(self.batch_size() > 0, "learner.batch_size must be positive");
        ensure!(self.buffer_size > 0, "learner.buffer_size must be positive");
        ensure!((0.0..=1.0).contains(&self.tau), "learner.tau must lie in [0, 1]");
        ensure!((0.0..=1.0).contains(&self.gamma), "learner.gamma must lie in [0, 1]");
        ensure!(self.updates_per_step > 0.0, "learner.updates_per_step must be positive");
        ensure!(self.policy_delay() > 0, "learner.policy_delay must be at least 1");
        ensure!((1..=8).contains(&self.n_critics()), "learner.n_critics must be 1 to 8");
        ensure!(self.target_policy_noise() >= 0.0 && self.target_noise_clip() >= 0.0, "target noise must be non-negative");
        ensure!(self.exploration_noise >= 0.0, "learner.exploration_noise must be non-negative");
        ensure!(self.init_ent_coef > 0.0, "learner.init_ent_coef must be positive");
        ensure!(self.actor_preact_penalty.is_none_or(|l| l >= 0.0 && l.is_finite()), "learner.actor_preact_penalty must be a finite non-negative number");
        ensure!(self.actor_learning_rate.is_none_or(|lr| lr > 0.0 && lr.is_finite()), "learner.actor_learning_rate must be positive");
        ensure!(self.hidden.iter().all(|&h| h <= MAX_WIDTH), "learner.hidden widths must be at most {MAX_WIDTH}");
        self.encoder.validate()
    }
}

/// The PFR encoder: 3×3 convolutions (valid padding, stride 1) with these output channels, each
/// followed by the activation, then a dense layer of `features` units, its output joined by the
/// values beside the grid. The paper's: 16 and 32 channels, 256 features.
#[derive(Debug, Clone, PartialEq, Eq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct EncoderSpec {
    pub channels: Vec<usize>,
    /// The convolutions' kernel side; the layer code has 3×3 only (`conv::K`).
    pub kernel: usize,
    pub features: usize,
}

impl Default for EncoderSpec {
    fn default() -> Self {
        Self { channels: vec![16, 32], kernel: super::conv::K, features: 256 }
    }
}

impl EncoderSpec {
    pub fn is_paper(&self) -> bool {
        *self == Self::default()
    }

    /// The side of the feature map after the convolutions, for a `side`×`side` grid.
    pub fn map_side(&self, side: usize) -> Option<usize> {
        side.checked_sub(self.channels.len() * (self.kernel - 1)).filter(|&s| s > 0)
    }

    pub fn validate(&self) -> Result<()> {
        ensure!(self.kernel == super::conv::K, "learner.encoder.kernel must be {} (the convolutions are {0}×{0}), got {}", super::conv::K, self.kernel);
        ensure!(!self.channels.is_empty() && self.channels.iter().all(|&c| (1..=MAX_WIDTH).contains(&c)), "learner.encoder.channels must list 1 to {MAX_WIDTH} channels per convolution, at least one convolution");
        ensure!((1..=MAX_WIDTH).contains(&self.features), "learner.encoder.features must be 1 to {MAX_WIDTH}");
        Ok(())
    }
}

/// The widest layer a spec may name (the paper's are 256): a bound, so that a mistyped width
/// is an error rather than gigabytes of weights.
pub const MAX_WIDTH: usize = 4096;
