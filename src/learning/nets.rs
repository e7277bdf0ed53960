//! The actor and critic networks a `NetSpec` describes (the paper's table by default): an encoder
//! (EPR: the observation as is; PFR: 3×3 convolutions over the M×M grid, a dense layer, then the
//! kernel block appended) followed by ReLU MLPs (with a LayerNorm before each ReLU when the spec
//! says so). Parameters live outside (see `params`), so `forward` takes them.
use super::chain::{ChainOp, Layer};
use super::conv::{self, Conv3x3};
use super::dense::LinearOp;
use super::layer_norm::LayerNormOp;
use super::hyperparams::EncoderSpec;
use super::net_spec::{InputSpec, NetSpec};
use super::params::{ParamBuilder, Weights};
use super::precision::Precision;
use anyhow::{Context, Result};
use candle_core::{D, Tensor};

/// y = x·W + b with W stored [in, out], initialised as PyTorch's nn.Linear.
#[derive(Debug, Clone)]
pub struct Linear {
    w: usize,
    b: usize,
}

impl Linear {
    pub fn new(pb: &mut ParamBuilder, name: &str, fan_in: usize, fan_out: usize) -> Result<Self> {
        let bound = 1.0 / (fan_in as f64).sqrt();
        let w = pb.uniform(&format!("{name}.weight"), &[fan_in, fan_out], bound)?;
        let b = pb.uniform(&format!("{name}.bias"), &[fan_out], bound)?;
        Ok(Self { w, b })
    }

    pub fn forward(&self, p: &Weights, x: &Tensor) -> Result<Tensor> {
        self.apply(p, x, false, Precision::F32)
    }

    /// This layer as the convolution `op` on `b` images, in bf16 where `precision` puts a
    /// product of its size.
    fn conv_op(&self, p: &Weights, b: usize, op: Conv3x3, precision: Precision) -> Result<Conv3x3> {
        let (k, o) = p[self.w].dims2()?;
        let pixels = b * conv::out_side(op.h) * conv::out_side(op.w);
        Ok(Conv3x3 { bf16: precision.bf16_for(2 * pixels * k * o), ..op })
    }

    /// This layer as a fused dense layer on `rows` inputs.
    fn linear_op(&self, p: &Weights, rows: usize, relu: bool, precision: Precision) -> Result<LinearOp> {
        let (fan_in, fan_out) = p[self.w].dims2()?;
        Ok(LinearOp { relu, bf16: precision.bf16_for(2 * rows * fan_in * fan_out) })
    }

    /// Its weights and bias, contiguous.
    fn params(&self, p: &Weights) -> Result<[Tensor; 2]> {
        Ok([p[self.w].contiguous()?, p[self.b].contiguous()?])
    }

    /// act(x·W + b) as one fused node (see `dense`); its products in bf16 when `precision` says
    /// so for their size.
    pub fn apply(&self, p: &Weights, x: &Tensor, relu: bool, precision: Precision) -> Result<Tensor> {
        let op = self.linear_op(p, x.dim(0)?, relu, precision)?;
        chain(&x.contiguous()?, vec![Layer::Dense(op)], vec![self.params(p)?], p)
    }
}

/// `layers` applied to x as one node (`chain`), `params` each layer's weights and bias, taken
/// from `from` (whose sink the op carries). All must track gradients alike: the op shows candle
/// the last layer's only.
fn chain(x: &Tensor, layers: Vec<Layer>, mut params: Vec<[Tensor; 2]>, from: &Weights) -> Result<Tensor> {
    let [w, b] = params.pop().context("a chain of no layers")?;
    anyhow::ensure!(params.iter().flatten().chain([&b]).all(|t| t.track_op() == w.track_op()), "a layer chain's parameters are partly detached");
    Ok(x.apply_op3(&w, &b, ChainOp::new(layers, params, from.sink().cloned())?)?)
}

/// torch.nn.LayerNorm's scale γ (ones) and shift β (zeros) over `width` features.
#[derive(Debug, Clone)]
pub struct Norm {
    gamma: usize,
    beta: usize,
}

impl Norm {
    pub fn new(pb: &mut ParamBuilder, name: &str, width: usize) -> Result<Self> {
        let gamma = pb.push(&format!("{name}.weight"), Tensor::ones(width, candle_core::DType::F32, &candle_core::Device::Cpu)?)?;
        let beta = pb.push(&format!("{name}.bias"), Tensor::zeros(width, candle_core::DType::F32, &candle_core::Device::Cpu)?)?;
        Ok(Self { gamma, beta })
    }

    fn params(&self, p: &Weights) -> Result<[Tensor; 2]> {
        Ok([p[self.gamma].contiguous()?, p[self.beta].contiguous()?])
    }
}

/// Linear layers with ReLU between them (and after the last one if `relu_out`), run as one
/// chain; with `layer_norm`, each layer followed by a ReLU normalises its output first
/// (dense → LayerNorm → ReLU, its γ and β named `<layer>.norm`).
#[derive(Debug, Clone)]
pub struct Mlp {
    layers: Vec<Linear>,
    norms: Vec<Option<Norm>>,
    relu_out: bool,
    precision: Precision,
}

impl Mlp {
    pub fn new(pb: &mut ParamBuilder, name: &str, sizes: &[usize], relu_out: bool, layer_norm: bool, precision: Precision) -> Result<Self> {
        let n = sizes.len().saturating_sub(1);
        let mut layers = Vec::new();
        let mut norms = Vec::new();
        for (i, w) in sizes.windows(2).enumerate() {
            layers.push(Linear::new(pb, &format!("{name}.{i}"), w[0], w[1])?);
            let activated = relu_out || i + 1 < n;
            norms.push((layer_norm && activated).then(|| Norm::new(pb, &format!("{name}.{i}.norm"), w[1])).transpose()?);
        }
        Ok(Self { layers, norms, relu_out, precision })
    }

    pub fn forward(&self, p: &Weights, x: &Tensor) -> Result<Tensor> {
        let rows = x.dim(0)?;
        let relu = |i: usize| self.relu_out || i + 1 < self.layers.len();
        let (mut layers, mut params) = (Vec::new(), Vec::new());
        for (i, (l, norm)) in self.layers.iter().zip(&self.norms).enumerate() {
            layers.push(Layer::Dense(l.linear_op(p, rows, relu(i) && norm.is_none(), self.precision)?));
            params.push(l.params(p)?);
            if let Some(norm) = norm {
                layers.push(Layer::Norm(LayerNormOp { relu: true }));
                params.push(norm.params(p)?);
            }
        }
        chain(&x.contiguous()?, layers, params, p)
    }
}

#[derive(Debug, Clone)]
pub enum Encoder {
    Flat { dim: usize },
    /// `convs[i]` has `channels[i]` outputs; `dense` reads the last one's map flattened.
    Cnn { side: usize, extra: usize, convs: Vec<Linear>, channels: Vec<usize>, dense: Linear, features: usize, precision: Precision },
}

impl Encoder {
    /// Parameters `encoder.conv1` … `encoder.convN`, `encoder.dense` (weight and bias each).
    pub fn new(pb: &mut ParamBuilder, input: InputSpec, spec: &EncoderSpec, precision: Precision) -> Result<Self> {
        Ok(match input {
            InputSpec::Flat { dim } => Encoder::Flat { dim },
            InputSpec::Grid { side, extra } => {
                let map = spec.map_side(side).with_context(|| format!("a {side}×{side} grid is too small for {} convolutions", spec.channels.len()))?;
                let mut c_in = 1;
                let mut convs = Vec::new();
                for (i, &c) in spec.channels.iter().enumerate() {
                    convs.push(Linear::new(pb, &format!("encoder.conv{}", i + 1), conv::K * conv::K * c_in, c)?);
                    c_in = c;
                }
                let dense = Linear::new(pb, "encoder.dense", map * map * c_in, spec.features)?;
                Encoder::Cnn { side, extra, convs, channels: spec.channels.clone(), dense, features: spec.features, precision }
            }
        })
    }

    /// Where its weights sit in the network's parameter list: each convolution, then the dense
    /// layer (w, b each).
    pub fn param_indices(&self) -> Vec<usize> {
        match self {
            Encoder::Flat { .. } => Vec::new(),
            Encoder::Cnn { convs, dense, .. } => convs.iter().chain([dense]).flat_map(|l| [l.w, l.b]).collect(),
        }
    }

    pub fn out_dim(&self) -> usize {
        match self {
            Encoder::Flat { dim } => *dim,
            Encoder::Cnn { extra, features, .. } => features + extra,
        }
    }

    /// Features of a batch of observation rows [B, input dim]. The observation itself never needs
    /// a gradient, so the first convolution computes none for its input.
    pub fn forward(&self, p: &Weights, obs: &Tensor) -> Result<Tensor> {
        match self {
            Encoder::Flat { .. } => Ok(obs.clone()),
            Encoder::Cnn { side, extra, convs, channels, dense, precision, .. } => {
                let threads = super::blas::threads();
                let grid = obs.narrow(1, 0, side * side)?.contiguous()?.detach();
                let b = grid.dim(0)?;
                let (mut s, mut c) = (*side, 1);
                let mut layers = Vec::new();
                for (conv, &out) in convs.iter().zip(channels) {
                    layers.push(Layer::Conv(conv.conv_op(p, b, Conv3x3 { h: s, w: s, c, relu: true, threads, bf16: false }, *precision)?));
                    (s, c) = (conv::out_side(s), out);
                }
                layers.push(Layer::Dense(dense.linear_op(p, b, true, *precision)?));
                let params = convs.iter().chain([dense]).map(|l| l.params(p)).collect::<Result<_>>()?;
                let f = chain(&grid, layers, params, p)?;
                Ok(Tensor::cat(&[&f, &obs.narrow(1, side * side, *extra)?], 1)?)
            }
        }
    }
}

/// The actor: SAC's Gaussian head (mean and log-std) or TD3/DDPG's deterministic tanh head.
#[derive(Debug, Clone)]
pub struct ActorNet {
    encoder: Encoder,
    trunk: Mlp,
    mu: Linear,
    log_std: Option<Linear>,
}

impl ActorNet {
    /// The actor `spec` describes: Gaussian for SAC, deterministic for TD3 and DDPG.
    pub fn new(pb: &mut ParamBuilder, spec: &NetSpec, precision: Precision) -> Result<Self> {
        let encoder = Encoder::new(pb, spec.input, &spec.encoder, precision)?;
        let mut sizes = vec![encoder.out_dim()];
        sizes.extend_from_slice(&spec.hidden);
        let trunk = Mlp::new(pb, "latent_pi", &sizes, true, spec.layer_norm, precision)?;
        let last = *sizes.last().unwrap_or(&encoder.out_dim());
        let mu = Linear::new(pb, "mu", last, spec.act_dim)?;
        let log_std = if spec.gaussian_actor() { Some(Linear::new(pb, "log_std", last, spec.act_dim)?) } else { None };
        Ok(Self { encoder, trunk, mu, log_std })
    }

    /// SAC: (mean, log_std) before squashing; TD3/DDPG: (tanh(out), None).
    pub fn forward(&self, p: &Weights, obs: &Tensor) -> Result<(Tensor, Option<Tensor>)> {
        self.squash(self.head(p, obs)?)
    }

    /// The head's outputs before any squashing: (mean or pre-tanh output u, log_std for SAC).
    pub fn head(&self, p: &Weights, obs: &Tensor) -> Result<(Tensor, Option<Tensor>)> {
        self.head_from_features(p, &self.encoder.forward(p, obs)?)
    }

    /// `head` on encoder features computed elsewhere (the critic's, with
    /// `learner.actor_reads_critic_encoder`).
    pub fn head_from_features(&self, p: &Weights, features: &Tensor) -> Result<(Tensor, Option<Tensor>)> {
        let latent = self.trunk.forward(p, features)?;
        let mu = self.mu.forward(p, &latent)?;
        match &self.log_std {
            Some(ls) => Ok((mu, Some(ls.forward(p, &latent)?.clamp(LOG_STD_MIN, LOG_STD_MAX)?))),
            None => Ok((mu, None)),
        }
    }

    /// `forward`'s output from `head`'s: TD3/DDPG's action is tanh(u); SAC's pair passes as is.
    pub fn squash(&self, (mu, log_std): (Tensor, Option<Tensor>)) -> Result<(Tensor, Option<Tensor>)> {
        match log_std {
            Some(ls) => Ok((mu, Some(ls))),
            None => Ok((mu.tanh()?, None)),
        }
    }

    /// Indices of the encoder's parameters in this network's list (none for EPR), in the
    /// order `CriticNet::encoder_params` gives the critic's.
    pub fn encoder_params(&self) -> Vec<usize> {
        self.encoder.param_indices()
    }

    pub fn is_gaussian(&self) -> bool {
        self.log_std.is_some()
    }

    /// The same network with every product in f32 (what workers and evaluation act with).
    pub fn in_f32(&self) -> Self {
        let mut net = self.clone();
        net.trunk.precision = Precision::F32;
        if let Encoder::Cnn { precision, .. } = &mut net.encoder {
            *precision = Precision::F32;
        }
        net
    }
}

/// Stable-Baselines3's clamp of the SAC actor's log-std.
pub const LOG_STD_MIN: f64 = -20.0;
pub const LOG_STD_MAX: f64 = 2.0;

/// Twin (or single) Q-heads over one shared encoder, as SB3's ContinuousCritic.
#[derive(Debug, Clone)]
pub struct CriticNet {
    encoder: Encoder,
    heads: Vec<Mlp>,
}

impl CriticNet {
    /// The critic `spec` describes: `n_critics` Q-heads.
    pub fn new(pb: &mut ParamBuilder, spec: &NetSpec, precision: Precision) -> Result<Self> {
        let encoder = Encoder::new(pb, spec.input, &spec.encoder, precision)?;
        let mut sizes = vec![encoder.out_dim() + spec.act_dim];
        sizes.extend_from_slice(&spec.hidden);
        sizes.push(1);
        let heads = (0..spec.n_critics).map(|i| Mlp::new(pb, &format!("qf{i}"), &sizes, false, spec.layer_norm, precision)).collect::<Result<_>>()?;
        Ok(Self { encoder, heads })
    }

    pub fn features(&self, p: &Weights, obs: &Tensor) -> Result<Tensor> {
        self.encoder.forward(p, obs)
    }

    /// Indices of the encoder's parameters (see `ActorNet::encoder_params`).
    pub fn encoder_params(&self) -> Vec<usize> {
        self.encoder.param_indices()
    }

    /// Q-values [B, heads] from precomputed features.
    pub fn q_from_features(&self, p: &Weights, features: &Tensor, act: &Tensor) -> Result<Tensor> {
        let x = Tensor::cat(&[features, act], 1)?;
        let qs = self.heads.iter().map(|h| h.forward(p, &x)).collect::<Result<Vec<_>>>()?;
        Ok(Tensor::cat(&qs, 1)?)
    }

    pub fn q(&self, p: &Weights, obs: &Tensor, act: &Tensor) -> Result<Tensor> {
        self.q_from_features(p, &self.features(p, obs)?, act)
    }

    /// The first head only (TD3's actor loss reads Q1).
    pub fn q1_from_features(&self, p: &Weights, features: &Tensor, act: &Tensor) -> Result<Tensor> {
        self.heads[0].forward(p, &Tensor::cat(&[features, act], 1)?)
    }

    pub fn n_heads(&self) -> usize {
        self.heads.len()
    }
}

/// Row-wise minimum over the heads: [B, heads] → [B, 1].
pub fn min_heads(q: &Tensor) -> Result<Tensor> {
    Ok(q.min_keepdim(D::Minus1)?)
}
