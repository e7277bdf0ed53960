"""The paper's PFR encoder as a Stable-Baselines3 features extractor, and the weight-layout
conversions between torch modules and safethrow's parameter names.

The observation is one flat row, as safethrow lays it out: the M×M grid row-major, then `extra`
values (the kernel block and object position in the real task). The extractor is, by default,
the paper's conv16 3×3 → ReLU → conv32 3×3 → ReLU → flatten → Linear 256 → ReLU, with the extra
values appended.

Layouts (safethrow stores every dense weight as [in, out]):
- Linear: ours = torch.weight.T.
- Conv2d [out, in, ky, kx] → ours [(ky·3 + kx)·in + c, out] (safethrow's NHWC im2col columns).
- The dense layer after the convolutions reads the flattened feature map: torch flattens
  (c, y, x), safethrow (y, x, c), so its input rows are permuted.
"""
import gymnasium as gym
import numpy as np
import torch
from torch import nn
from stable_baselines3.common.torch_layers import BaseFeaturesExtractor

PAPER_CHANNELS = (16, 32)
PAPER_FEATURES = 256


def one_step_env(act, dim):
    """A stand-in Gymnasium env with this observation width and action count: SB3 reads only its
    spaces here (the updates are fed batches directly)."""
    class OneStep(gym.Env):
        observation_space = gym.spaces.Box(-1.0, 1.0, (dim,), np.float32)
        action_space = gym.spaces.Box(-1.0, 1.0, (act,), np.float32)

        def reset(self, seed=None, options=None):
            return np.zeros(dim, np.float32), {}

        def step(self, action):
            return np.zeros(dim, np.float32), 0.0, True, False, {}

    return OneStep()


class PfrCnn(BaseFeaturesExtractor):
    """3×3 convolutions of `channels` outputs, each with ReLU, then a dense layer of `features`
    with ReLU, the extra values appended (the paper's by default; safethrow's `EncoderSpec`)."""

    def __init__(self, observation_space, side: int, extra: int, channels=PAPER_CHANNELS, features: int = PAPER_FEATURES):
        super().__init__(observation_space, features_dim=features + extra)
        self.side, self.extra, self.channels = side, extra, list(channels)
        self.convs = nn.ModuleList()
        c_in = 1
        for c in self.channels:
            self.convs.append(nn.Conv2d(c_in, c, 3))
            c_in, side = c, side - 2
        self.map_side = side
        self.dense = nn.Linear(c_in * side * side, features)

    def forward(self, obs):
        b = obs.shape[0]
        h = obs[:, : self.side * self.side].reshape(b, 1, self.side, self.side)
        for conv in self.convs:
            h = torch.relu(conv(h))
        f = torch.relu(self.dense(h.flatten(1)))
        return torch.cat([f, obs[:, self.side * self.side :]], dim=1)


def conv_to_ours(w):
    """[out, in, ky, kx] → [(ky·3 + kx)·in + c, out]."""
    out, cin, k, _ = w.shape
    return np.ascontiguousarray(w.transpose(2, 3, 1, 0).reshape(k * k * cin, out))


def dense_to_ours(w, channels, side):
    """torch [out, (c, y, x)] → ours [(y, x, c), out]."""
    out = w.shape[0]
    return np.ascontiguousarray(w.reshape(out, channels, side, side).transpose(2, 3, 1, 0).reshape(side * side * channels, out))


def conv_from_ours(w, cin):
    k2_cin, out = w.shape
    k = int(round((k2_cin // cin) ** 0.5))
    return np.ascontiguousarray(w.reshape(k, k, cin, out).transpose(3, 2, 0, 1))


def dense_from_ours(w, channels, side):
    out = w.shape[1]
    return np.ascontiguousarray(w.reshape(side, side, channels, out).transpose(3, 2, 0, 1).reshape(out, channels * side * side))


def named_modules(prefix, extractor, linears):
    """(our name, module, kind) for an encoder (if a PfrCnn) followed by named Linear layers."""
    out = []
    if isinstance(extractor, PfrCnn):
        c_ins = [1] + extractor.channels[:-1]
        out += [(f"{prefix}.encoder.conv{i + 1}", conv, ("conv", c_in)) for i, (conv, c_in) in enumerate(zip(extractor.convs, c_ins))]
        out.append((f"{prefix}.encoder.dense", extractor.dense, ("dense", extractor.channels[-1], extractor.map_side)))
    out += [(f"{prefix}.{name}", m, "linear") for name, m in linears]
    return out


def to_ours(kind, name, tensor):
    """A torch parameter (weight or bias) in safethrow's layout."""
    a = tensor.detach().cpu().numpy().astype(np.float32)
    if name.endswith("bias"):
        return a
    if kind[0] == "conv":
        return conv_to_ours(a)
    if kind == "linear":
        return np.ascontiguousarray(a.T)
    _, channels, side = kind
    return dense_to_ours(a, channels, side)


def from_ours(kind, name, a):
    if name.endswith("bias"):
        return a
    if kind[0] == "conv":
        return conv_from_ours(a, kind[1])
    if kind == "linear":
        return np.ascontiguousarray(a.T)
    _, channels, side = kind
    return dense_from_ours(a, channels, side)
