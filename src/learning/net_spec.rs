//! The one description of a network pair: what the actor and critic read, their encoder (the
//! convolutions' channels and kernel, the dense layer's width), the MLP widths and activation.
//! Built once from the learner's settings, handed whole to `ActorNet` and `CriticNet`, written
//! into every policy and critic file's safetensors metadata, and read back by the Python package,
//! which builds its numpy and Stable-Baselines3 networks from it. A new layer kind is a field
//! here (and in the learner's settings, `hyperparams`) and its layer code; nothing else
//! describes a network.
use super::hyperparams::{Algo, EncoderSpec, LearnerConfig, MAX_WIDTH};
use anyhow::{Result, ensure};
use serde::{Deserialize, Serialize};

/// What the networks read: the layout of one observation row.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case", tag = "kind")]
pub enum InputSpec {
    /// A flat vector (EPR).
    Flat { dim: usize },
    /// A side×side grid (row-major) followed by `extra` values (PFR + the kernel block).
    Grid { side: usize, extra: usize },
}

impl InputSpec {
    pub fn dim(&self) -> usize {
        match *self {
            InputSpec::Flat { dim } => dim,
            InputSpec::Grid { side, extra } => side * side + extra,
        }
    }
}

/// The hidden layers' activation (and the encoder's). Only ReLU is built.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Activation {
    #[default]
    Relu,
}

/// What a network pair is; a policy file loads only into the network its spec describes.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct NetSpec {
    pub algo: Algo,
    pub input: InputSpec,
    pub act_dim: usize,
    pub hidden: Vec<usize>,
    pub n_critics: usize,
    /// The PFR encoder (unused for EPR). Files written before it was stored have the paper's.
    #[serde(default)]
    pub encoder: EncoderSpec,
    #[serde(default)]
    pub activation: Activation,
    /// Each MLP layer followed by the activation normalises its output first (dense → LayerNorm
    /// → ReLU). Files written before it was stored have none.
    #[serde(default)]
    pub layer_norm: bool,
}

impl NetSpec {
    /// The networks `learner` asks for on `input`.
    pub fn new(learner: &LearnerConfig, input: InputSpec, act_dim: usize) -> Self {
        Self { algo: learner.algo, input, act_dim, hidden: learner.hidden.clone(), n_critics: learner.n_critics(), encoder: learner.encoder.clone(), activation: Activation::Relu, layer_norm: learner.layer_norm }
    }

    pub fn gaussian_actor(&self) -> bool {
        self.algo == Algo::Sac
    }

    /// The encoder, where the input is a grid; None for EPR.
    pub fn cnn(&self) -> Option<(&EncoderSpec, usize, usize)> {
        match self.input {
            InputSpec::Grid { side, extra } => Some((&self.encoder, side, extra)),
            InputSpec::Flat { .. } => None,
        }
    }

    /// Whether a file written with this spec builds the network `other` describes (SAC and TD3
    /// actors alike; the critic count matters only to the critic).
    pub fn fits(&self, other: &NetSpec) -> bool {
        let encoders = self.cnn().is_none() || self.encoder == other.encoder;
        self.algo == other.algo && self.input == other.input && self.act_dim == other.act_dim && self.hidden == other.hidden && encoders && self.activation == other.activation && self.layer_norm == other.layer_norm
    }

    pub fn validate(&self) -> Result<()> {
        ensure!(self.act_dim > 0 && self.act_dim <= MAX_WIDTH, "a network spec with {} actions", self.act_dim);
        ensure!(!self.hidden.is_empty() && self.hidden.iter().all(|&h| (1..=MAX_WIDTH).contains(&h)), "hidden widths must be 1 to {MAX_WIDTH}, got {:?}", self.hidden);
        ensure!((1..=8).contains(&self.n_critics), "a network spec with {} critics", self.n_critics);
        if let Some((encoder, side, _)) = self.cnn() {
            encoder.validate()?;
            ensure!(encoder.map_side(side).is_some(), "a {side}×{side} grid is too small for {} {}×{} convolutions", encoder.channels.len(), encoder.kernel, encoder.kernel);
        }
        Ok(())
    }

    pub fn describe(&self) -> String {
        let input = match self.input {
            InputSpec::Flat { dim } => format!("EPR with {dim} inputs"),
            InputSpec::Grid { side, extra } => format!("PFR grid {side}×{side} + {extra} values, convolutions {:?} → {}", self.encoder.channels, self.encoder.features),
        };
        format!("{} on {input}, hidden {:?}{}", self.algo.name(), self.hidden, if self.layer_norm { " with layer norms" } else { "" })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A spec written before the encoder was stored reads as the paper's network.
    #[test]
    fn an_old_spec_is_the_papers_network() {
        let old = r#"{"algo":"sac","input":{"kind":"grid","side":15,"extra":13},"act_dim":4,"hidden":[256,256],"n_critics":2}"#;
        let spec: NetSpec = serde_json::from_str(old).unwrap();
        assert!(spec.encoder.is_paper() && spec.activation == Activation::Relu && !spec.layer_norm);
        spec.validate().unwrap();
    }

    #[test]
    fn a_grid_too_small_for_the_convolutions_is_refused() {
        let mut spec: NetSpec = serde_json::from_str(r#"{"algo":"td3","input":{"kind":"grid","side":7,"extra":3},"act_dim":4,"hidden":[8],"n_critics":2}"#).unwrap();
        spec.encoder.channels = vec![4, 4, 4];
        spec.validate().unwrap();
        assert_eq!(spec.encoder.map_side(7), Some(1));
        spec.encoder.channels.push(4);
        let err = spec.validate().unwrap_err().to_string();
        assert!(err.contains("too small for 4 3×3 convolutions"), "{err}");
    }
}
