"""Trained safethrow policies in numpy: ``load(path)`` reads a run's ``policy.safetensors`` (the
actor's weights, and in the header's metadata the network spec they belong to) and returns an
actor, built from that spec, that maps an observation to its deterministic action, as
``safethrow eval`` throws it."""
from __future__ import annotations

import json
import os
import struct

import numpy as np
from numpy.lib.stride_tricks import sliding_window_view

SPEC_METADATA = "safethrow.net_spec"
OLD_SPEC_TENSOR = "policy.spec"  # where files written before the metadata kept the spec
DTYPES = {"F32": np.float32, "F64": np.float64, "U8": np.uint8}
# What a spec written before the encoder and activation were stored means: the paper's network.
PAPER_ENCODER = {"channels": [16, 32], "kernel": 3, "features": 256}


def read_safetensors(path) -> tuple[dict, dict]:
    """(tensors, header metadata) of a safetensors file (8-byte little-endian header length,
    JSON header, data)."""
    with open(path, "rb") as f:
        raw = f.read()
    if len(raw) < 8:
        raise ValueError(f"policy {path} is too short to be a safetensors file")
    (n,) = struct.unpack("<Q", raw[:8])
    try:
        header = json.loads(raw[8 : 8 + n])
    except (ValueError, UnicodeDecodeError) as e:
        raise ValueError(f"policy {path} has an unreadable header ({e})") from None
    if not isinstance(header, dict):
        raise ValueError(f"policy {path} has an unreadable header (not a JSON object)")
    data = raw[8 + n :]
    out = {}
    metadata = header.get("__metadata__") or {}
    if not isinstance(metadata, dict):
        raise ValueError(f"policy {path} has an unreadable header (__metadata__ is not an object)")
    for name, info in header.items():
        if name == "__metadata__":
            continue
        if info["dtype"] not in DTYPES:
            raise ValueError(f"policy {path}: tensor {name} has dtype {info['dtype']}, not one safethrow writes")
        lo, hi = info["data_offsets"]
        if hi > len(data):
            raise ValueError(f"policy {path} is truncated (tensor {name} ends past the file)")
        out[name] = np.frombuffer(data[lo:hi], dtype=DTYPES[info["dtype"]]).reshape(info["shape"]).copy()
    return out, metadata


def read_policy(path) -> tuple[dict, dict]:
    """(spec, tensors) of a policy file. The spec (``NetSpec`` in ``src/learning/net_spec.rs``)
    says the algorithm, the input layout, the encoder's convolutions and dense width, the hidden
    widths and the activation."""
    path = os.fspath(path)
    if not os.path.exists(path):
        raise FileNotFoundError(f"policy {path} does not exist")
    t, metadata = read_safetensors(path)
    if SPEC_METADATA in metadata:
        try:
            spec = json.loads(metadata[SPEC_METADATA])
        except (TypeError, ValueError) as e:
            raise ValueError(f"policy {path} has an unreadable network spec ({e})") from None
    elif OLD_SPEC_TENSOR in t:
        spec = json.loads(t.pop(OLD_SPEC_TENSOR).tobytes())
    else:
        raise ValueError(f"policy {path} has no network spec: is it a safethrow policy.safetensors?")
    spec.setdefault("encoder", dict(PAPER_ENCODER))
    spec.setdefault("activation", "relu")
    if spec["activation"] != "relu" or spec["encoder"]["kernel"] != 3:
        raise ValueError(f"policy {path} has a network this package cannot build (activation {spec['activation']}, kernel {spec['encoder']['kernel']})")
    return spec, t


def map_sides(spec: dict) -> list[int]:
    """The grid's side, then the side after each convolution of the spec's encoder."""
    sides = [spec["input"]["side"]]
    for _ in spec["encoder"]["channels"]:
        sides.append(sides[-1] - (spec["encoder"]["kernel"] - 1))
    return sides


def relu(x):
    return np.maximum(x, 0.0)


def layer_norm(x, gamma, beta, eps=1e-5):
    """torch.nn.LayerNorm over the last axis (biased variance), as safethrow's layer."""
    mean = x.mean(axis=-1, keepdims=True, dtype=np.float64)
    var = ((x - mean) ** 2).mean(axis=-1, keepdims=True)
    return (((x - mean) / np.sqrt(var + eps)).astype(np.float32) * gamma + beta).astype(np.float32)


def im2col(x: np.ndarray, k: int) -> np.ndarray:
    """[B, H, W, C] → [B, H−k+1, W−k+1, k·k·C], columns ordered (ky, kx, c) as safethrow's weights."""
    win = sliding_window_view(x, (k, k), axis=(1, 2))  # [B, H-k+1, W-k+1, C, ky, kx]
    b, h, w, c = win.shape[:4]
    return win.transpose(0, 1, 2, 4, 5, 3).reshape(b, h, w, k * k * c)


class Actor:
    """The deterministic actor of a safethrow policy (float32 arithmetic, as the Rust actor)."""

    def __init__(self, spec: dict, tensors: dict):
        self.spec = spec
        self.t = tensors
        self.input = spec["input"]
        self.algo = spec["algo"]
        self.hidden = spec["hidden"]

    @property
    def obs_dim(self) -> int:
        i = self.input
        return i["dim"] if i["kind"] == "flat" else i["side"] ** 2 + i["extra"]

    def _linear(self, name, x, act=True):
        y = x @ self.t[f"actor.{name}.weight"] + self.t[f"actor.{name}.bias"]
        return relu(y) if act else y

    def _hidden(self, name, x):
        """A hidden layer of the MLP: dense, then (with ``layer_norm``) LayerNorm, then ReLU."""
        if not self.spec.get("layer_norm"):
            return self._linear(name, x)
        y = layer_norm(self._linear(name, x, act=False), self.t[f"actor.{name}.norm.weight"], self.t[f"actor.{name}.norm.bias"])
        return relu(y)

    def _encode(self, rows: np.ndarray) -> np.ndarray:
        if self.input["kind"] == "flat":
            return rows
        m, b = self.input["side"], rows.shape[0]
        h = rows[:, : m * m].reshape(b, m, m, 1)
        encoder = self.spec["encoder"]
        for i in range(len(encoder["channels"])):
            h = self._linear(f"encoder.conv{i + 1}", im2col(h, encoder["kernel"]))
        f = self._linear("encoder.dense", h.reshape(b, -1))
        return np.concatenate([f, rows[:, m * m :]], axis=1)

    def rows(self, obs) -> np.ndarray:
        """An observation (flat row, EPR vector, PFR dict; one or a batch) → float32 rows [B, D]."""
        if isinstance(obs, dict):
            grid = np.asarray(obs["grid"], np.float32)
            proprio = np.asarray(obs["proprio"], np.float32)
            if proprio.ndim == 1:
                grid, proprio = grid[None], proprio[None]
            rows = np.concatenate([grid.reshape(grid.shape[0], -1), proprio], axis=1)
        else:
            rows = np.asarray(obs, np.float32)
            rows = rows[None] if rows.ndim == 1 else rows
        if rows.shape[1] != self.obs_dim:
            raise ValueError(f"this policy reads {self.obs_dim} values per observation, got {rows.shape[1]}")
        return rows

    def __call__(self, obs) -> np.ndarray:
        """Deterministic actions in [-1, 1]: [4] for one observation, [B, 4] for a batch."""
        single = (isinstance(obs, dict) and np.ndim(obs["proprio"]) == 1) or (not isinstance(obs, dict) and np.ndim(obs) == 1)
        h = self._encode(self.rows(obs))
        for i in range(len(self.hidden)):
            h = self._hidden(f"latent_pi.{i}", h)
        a = np.tanh(self._linear("mu", h, act=False)).astype(np.float32)
        return a[0] if single else a


def load(path) -> Actor:
    spec, tensors = read_policy(path)
    return Actor(spec, tensors)
