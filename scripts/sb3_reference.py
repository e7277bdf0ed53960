#!/usr/bin/env python3
"""Reference values for safethrow's learner-fidelity test, computed with Stable-Baselines3.

One SAC update and two TD3 updates (the second one updates the actor and the targets: policy
delay 2) of a small MLP (3 inputs, 2 actions, hidden [8, 8]) on a fixed, fully terminal batch,
starting from SB3's own seeded initial weights. Writes the weights before and after, the losses
and SAC's Gaussian noise to tests/fixtures/sb3_reference.json, in safethrow's naming and layout
(weights [in, out]). Run once; the Rust test `tests/sb3_fidelity.rs` compares against the file,
so CI needs no Python:

    python3 -m venv /tmp/sb3env && /tmp/sb3env/bin/pip install torch==2.15.0 stable-baselines3==2.9.2
    /tmp/sb3env/bin/python scripts/sb3_reference.py
"""
import json
import pathlib

import gymnasium as gym
import numpy as np
import stable_baselines3
import torch
from stable_baselines3 import SAC, TD3
from stable_baselines3.common.type_aliases import ReplayBufferSamples

OBS, ACT, HIDDEN, BATCH = 3, 2, [8, 8], 6
OUT = pathlib.Path(__file__).resolve().parent.parent / "tests" / "fixtures" / "sb3_reference.json"


class Box1Step(gym.Env):
    observation_space = gym.spaces.Box(-1.0, 1.0, (OBS,), np.float32)
    action_space = gym.spaces.Box(-1.0, 1.0, (ACT,), np.float32)

    def reset(self, seed=None, options=None):
        return np.zeros(OBS, np.float32), {}

    def step(self, action):
        return np.zeros(OBS, np.float32), 0.0, True, False, {}


def batch():
    obs = np.array([[(i * 7 % 5) / 5 - 0.4, (i * 3 % 7) / 7 - 0.5, 0.1 * i - 0.2] for i in range(BATCH)], np.float32)
    act = np.array([[0.3 * np.sin(i), 0.5 * np.cos(2 * i)] for i in range(BATCH)], np.float32)
    rew = np.array([[0.2 + 0.1 * i] for i in range(BATCH)], np.float32)
    t = lambda a: torch.as_tensor(a)
    return obs, act, rew, ReplayBufferSamples(t(obs), t(act), t(obs), t(np.ones((BATCH, 1), np.float32)), t(rew))


def linear_names(prefix, ours, module, indices):
    """Pairs (our name, torch Linear) for a Sequential whose Linear layers sit at `indices`."""
    return [(f"{ours}.{k}", module[i]) for k, i in enumerate(indices)]


def dump(pairs):
    out = {}
    for name, lin in pairs:
        out[f"{name}.weight"] = lin.weight.detach().numpy().T.astype(float).tolist()
        out[f"{name}.bias"] = lin.bias.detach().numpy().astype(float).tolist()
    return out


def recorder(model):
    from stable_baselines3.common.logger import Logger
    model.set_logger(Logger(folder=None, output_formats=[]))
    values = {}
    original = model.logger.record
    model.logger.record = lambda key, value, exclude=None: (values.__setitem__(key, float(value)), original(key, value, exclude))
    return values


def sac_case():
    torch.manual_seed(0)
    model = SAC("MlpPolicy", Box1Step(), learning_rate=3e-4, batch_size=BATCH, tau=0.005, gamma=0.99,
                policy_kwargs=dict(net_arch=HIDDEN), seed=0, device="cpu")
    a, c, ct = model.actor, model.critic, model.critic_target
    def pairs(critic_prefix, critic):
        p = linear_names("", "actor.latent_pi", a.latent_pi, [0, 2]) + [("actor.mu", a.mu), ("actor.log_std", a.log_std)]
        for h, q in enumerate(critic.q_networks):
            p += linear_names("", f"{critic_prefix}.qf{h}", q, [0, 2, 4])
        return p
    before = dump(pairs("critic", c))
    obs, act, rew, samples = batch()
    model.replay_buffer.sample = lambda batch_size, env=None: samples
    noise = []
    rsample = torch.distributions.Normal.rsample
    def recording(self, sample_shape=torch.Size()):
        x = rsample(self, sample_shape)
        noise.append(((x - self.loc) / self.scale).detach().numpy().astype(float).tolist())
        return x
    torch.distributions.Normal.rsample = recording
    logged = recorder(model)
    model.train(gradient_steps=1, batch_size=BATCH)
    torch.distributions.Normal.rsample = rsample
    after = dump(pairs("critic", c))
    after.update({k.replace("critic.", "target.critic.", 1): v for k, v in dump(pairs("critic", ct)).items() if k.startswith("critic.")})
    return dict(obs=obs.tolist(), act=act.tolist(), rew=rew.tolist(), noise=noise[0], before=before, after=after,
                critic_loss=logged["train/critic_loss"], actor_loss=logged["train/actor_loss"],
                ent_coef_loss=logged["train/ent_coef_loss"], ent_coef=logged["train/ent_coef"],
                log_ent_coef_after=float(model.log_ent_coef.detach().numpy()[0]))


def td3_case():
    torch.manual_seed(1)
    model = TD3("MlpPolicy", Box1Step(), learning_rate=3e-4, batch_size=BATCH, tau=0.005, gamma=0.99,
                policy_delay=2, target_policy_noise=0.2, target_noise_clip=0.5,
                policy_kwargs=dict(net_arch=HIDDEN), seed=1, device="cpu")
    a, at, c, ct = model.actor, model.actor_target, model.critic, model.critic_target
    def pairs(actor_prefix, actor, critic_prefix, critic):
        p = linear_names("", f"{actor_prefix}.latent_pi", actor.mu, [0, 2]) + [(f"{actor_prefix}.mu", actor.mu[4])]
        for h, q in enumerate(critic.q_networks):
            p += linear_names("", f"{critic_prefix}.qf{h}", q, [0, 2, 4])
        return p
    before = dump(pairs("actor", a, "critic", c))
    obs, act, rew, samples = batch()
    model.replay_buffer.sample = lambda batch_size, env=None: samples
    logged = recorder(model)
    model.train(gradient_steps=2, batch_size=BATCH)
    after = dump(pairs("actor", a, "critic", c))
    after.update({"target." + k: v for k, v in dump(pairs("actor", at, "critic", ct)).items()})
    # SB3 logs the mean over the two gradient steps for the critic, the one actor loss for the actor.
    return dict(obs=obs.tolist(), act=act.tolist(), rew=rew.tolist(), before=before, after=after,
                mean_critic_loss=logged["train/critic_loss"], actor_loss=logged["train/actor_loss"])


if __name__ == "__main__":
    ref = dict(sb3_version=stable_baselines3.__version__, torch_version=torch.__version__,
               obs_dim=OBS, act_dim=ACT, hidden=HIDDEN, learning_rate=3e-4, sac=sac_case(), td3=td3_case())
    OUT.write_text(json.dumps(ref, indent=1) + "\n")
    print(f"wrote {OUT}")
