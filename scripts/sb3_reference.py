#!/usr/bin/env python3
"""Reference updates for safethrow's learner-fidelity test, computed with Stable-Baselines3.

Four cases, each a run of consecutive SB3 `train()` updates from SB3's own seeded initial
weights: SAC and TD3 on a small MLP (3 inputs), SAC and TD3 on the paper's CNN over a 6×6 grid
(+ 3 values; `sb3_nets.PfrCnn`). Every batch is different and mixes terminal and non-terminal
rows (so γ, the target networks, target smoothing and SAC's next-state entropy term all count);
SAC starts from α = 0.5 (log α ≠ 0). Per update the file holds the state before and after
(weights, targets, log α; state k is the state before update k), the batch, the noise SB3 drew, the losses, and the
gradient each optimizer stepped on (read before its step). The settings make every piece
visible: τ = 0.25 (target changes far above f32 rounding), γ = 0.9, lr 3e-3, a smoothing clip
of 0.15 (most smoothing draws are clipped). Writes tests/fixtures/sb3_reference.safetensors,
in safethrow's parameter names and layout. Run once; CI needs no Python:

    python3 -m venv /tmp/sb3env && /tmp/sb3env/bin/pip install torch==2.15.0 stable-baselines3==2.9.2 safetensors
    /tmp/sb3env/bin/python scripts/sb3_reference.py
"""
import json
import pathlib
import sys

import numpy as np
import stable_baselines3
import torch
from safetensors.numpy import save_file
from stable_baselines3 import SAC, TD3
from stable_baselines3.common.logger import Logger
from stable_baselines3.common.type_aliases import ReplayBufferSamples

sys.path.insert(0, str(pathlib.Path(__file__).resolve().parent))
from sb3_nets import PfrCnn, named_modules, one_step_env, to_ours  # noqa: E402

OUT = pathlib.Path(__file__).resolve().parent.parent / "tests" / "fixtures" / "sb3_reference.safetensors"
ACT, HIDDEN, BATCH = 2, [8, 8], 8
SETTINGS = dict(learning_rate=3e-3, tau=0.25, gamma=0.9, batch_size=BATCH)
SAC_SETTINGS = dict(ent_coef="auto_0.5")
TD3_SETTINGS = dict(policy_delay=2, target_policy_noise=0.2, target_noise_clip=0.15)
DONE = np.array([[1], [0], [0], [1], [0], [1], [0], [0]], np.float32)
CASES = {
    # name: (algorithm, observation, updates)
    "sac_epr": ("sac", dict(flat=3), 3),
    "td3_epr": ("td3", dict(flat=3), 4),
    "sac_pfr": ("sac", dict(side=6, extra=3), 3),
    "td3_pfr": ("td3", dict(side=6, extra=3), 2),
}


def obs_dim(spec):
    return spec["flat"] if "flat" in spec else spec["side"] ** 2 + spec["extra"]


def build(algo, spec, seed):
    torch.manual_seed(seed)
    kwargs = dict(net_arch=HIDDEN)
    if "side" in spec:
        kwargs.update(features_extractor_class=PfrCnn, features_extractor_kwargs=dict(side=spec["side"], extra=spec["extra"]))
    cls, extra = (SAC, SAC_SETTINGS) if algo == "sac" else (TD3, TD3_SETTINGS)
    model = cls("MlpPolicy", one_step_env(ACT, obs_dim(spec)), policy_kwargs=kwargs, seed=seed, device="cpu", **SETTINGS, **extra)
    model.set_logger(Logger(folder=None, output_formats=[]))
    return model


def layers(model, algo):
    """(our name, torch parameter, kind) for every parameter and every target, in our names."""
    a, c = model.actor, model.critic
    if algo == "sac":
        actor_linears = [("latent_pi.0", a.latent_pi[0]), ("latent_pi.1", a.latent_pi[2]), ("mu", a.mu), ("log_std", a.log_std)]
    else:
        actor_linears = [("latent_pi.0", a.mu[0]), ("latent_pi.1", a.mu[2]), ("mu", a.mu[4])]

    def critic_linears(critic):
        return [(f"qf{h}.{k}", q[i]) for h, q in enumerate(critic.q_networks) for k, i in enumerate([0, 2, 4])]

    groups = {"actor": named_modules("actor", a.features_extractor, actor_linears),
              "critic": named_modules("critic", c.features_extractor, critic_linears(c))}
    targets = named_modules("target.critic", model.critic_target.features_extractor, critic_linears(model.critic_target))
    if algo == "td3":
        at = model.actor_target
        targets += named_modules("target.actor", at.features_extractor, [("latent_pi.0", at.mu[0]), ("latent_pi.1", at.mu[2]), ("mu", at.mu[4])])
    params = {g: [(f"{n}.{p}", getattr(m, p), kind) for n, m, kind in mods for p in ("weight", "bias")] for g, mods in groups.items()}
    params["target"] = [(f"{n}.{p}", getattr(m, p), kind) for n, m, kind in targets for p in ("weight", "bias")]
    return params


def state(model, algo, params):
    """The weights an update starts from, in safethrow's checkpoint names. Adam's moments are left
    out (they would double the file): the test's optimizer keeps its own, from gradients that
    match SB3's, and starts from zero as SB3 does."""
    out = {}
    for group in ("actor", "critic", "target"):
        for name, p, kind in params[group]:
            out[name] = to_ours(kind, name, p)
    if algo == "sac":
        out["ent.log_alpha"] = model.log_ent_coef.detach().numpy().astype(np.float32).reshape(1)
    out["updates"] = np.array([float(model._n_updates)], np.float32)
    return out


def batch(rng, dim):
    obs = rng.uniform(-1, 1, (BATCH, dim)).astype(np.float32)
    next_obs = rng.uniform(-1, 1, (BATCH, dim)).astype(np.float32)
    act = rng.uniform(-0.9, 0.9, (BATCH, ACT)).astype(np.float32)
    rew = rng.uniform(0, 1, (BATCH, 1)).astype(np.float32)
    return dict(obs=obs, act=act, rew=rew, next_obs=next_obs, done=DONE)


class Recorder:
    """Captures, during one train() call, the noise SB3 draws, each optimizer's gradient just
    before its step, and the logged losses."""

    def __init__(self, model, algo, params):
        self.noise, self.grads, self.logged = [], {}, {}
        self.model, self.algo = model, algo
        opts = {"actor": model.actor.optimizer, "critic": model.critic.optimizer}
        if algo == "sac":
            opts["ent"] = model.ent_coef_optimizer
        names = {id(p): (name, kind) for g in ("actor", "critic") for name, p, kind in params[g]}
        names[id(getattr(model, "log_ent_coef", None))] = ("ent.log_alpha", "linear")
        for label, opt in opts.items():
            self.wrap(label, opt, names)
        original = model.logger.record
        model.logger.record = lambda key, value, exclude=None: (self.logged.__setitem__(key, float(value)), original(key, value, exclude))

    def wrap(self, label, opt, names):
        step = opt.step

        def recording(*args, **kwargs):
            for group in opt.param_groups:
                for p in group["params"]:
                    if p.grad is not None:
                        name, kind = names[id(p)]
                        g = to_ours(kind, name, p.grad) if name != "ent.log_alpha" else p.grad.numpy().astype(np.float32)
                        self.grads[f"{label}/{name}"] = g
            return step(*args, **kwargs)

        opt.step = recording

    def run(self, samples):
        self.noise.clear(), self.grads.clear(), self.logged.clear()
        self.model.replay_buffer.sample = lambda batch_size, env=None: samples
        # Every Gaussian draw of an update goes through Tensor.normal_: SAC's rsample fills its ε
        # with it, TD3 draws its smoothing noise with it.
        normal_, noise = torch.Tensor.normal_, self.noise

        def recording_normal(t, mean=0.0, std=1.0, **kw):
            out = normal_(t, mean, std, **kw)
            noise.append(((out - mean) / std).detach().numpy().astype(np.float32))
            return out

        torch.Tensor.normal_ = recording_normal
        try:
            self.model.train(gradient_steps=1, batch_size=BATCH)
        finally:
            torch.Tensor.normal_ = normal_


def run_case(name, algo, spec, updates, seed):
    model = build(algo, spec, seed)
    params = layers(model, algo)
    rec = Recorder(model, algo, params)
    rng = np.random.default_rng(1000 + seed)
    out = {}
    def save_state(k):
        for key, v in state(model, algo, params).items():
            out[f"{name}/state/{k}/{key}"] = v

    save_state(0)
    for k in range(updates):
        prefix = f"{name}/{k}"
        b = batch(rng, obs_dim(spec))
        t = lambda a: torch.as_tensor(a)
        rec.run(ReplayBufferSamples(t(b["obs"]), t(b["act"]), t(b["next_obs"]), t(b["done"]), t(b["rew"])))
        for key, v in b.items():
            out[f"{prefix}/batch/{key}"] = v
        for i, n in enumerate(rec.noise):
            out[f"{prefix}/noise/{i}"] = n
        for key, v in rec.grads.items():
            out[f"{prefix}/grad/{key}"] = v
        for key, v in rec.logged.items():
            if key.startswith("train/") and key != "train/n_updates":
                out[f"{prefix}/loss/{key[len('train/'):]}"] = np.array([v], np.float64)
        save_state(k + 1)
    return out


if __name__ == "__main__":
    tensors = {}
    for i, (name, (algo, spec, updates)) in enumerate(CASES.items()):
        tensors.update(run_case(name, algo, spec, updates, seed=i))
    meta = dict(sb3_version=stable_baselines3.__version__, torch_version=torch.__version__, act_dim=ACT, hidden=HIDDEN,
                settings=SETTINGS, sac=SAC_SETTINGS, td3=TD3_SETTINGS,
                cases={n: dict(algo=a, obs=s, updates=u) for n, (a, s, u) in CASES.items()})
    save_file({k: np.ascontiguousarray(v) for k, v in tensors.items()}, str(OUT), metadata={"reference": json.dumps(meta)})
    print(f"wrote {OUT} ({len(tensors)} tensors, {OUT.stat().st_size} bytes)")
