"""Does Stable-Baselines3's own TD3 (or DDPG, SAC) saturate its actor on the PFR task as ours does,
and does the same remedy help it?

SB3 trains on safethrow's vector env (one environment, mixed 0-5 obstacles, milk, PFR grid 15,
`PfrCnn`) with the paper's hyperparameters and the same exploration noise as our TD3 and DDPG
(Gaussian, sd 0.1), on the task a safethrow config file describes (`--config`, e.g. one of
configs/saturation/*.json: its `pfr.state` sets what rides beside the grid). Two of its learner
keys are carried over to SB3 by small patches, so a variant means the same on both sides:
  - `actor_preact_penalty` λ: the actor loss −mean Q1 gains λ·mean Σ_j u_j² on the pre-tanh output
    (TD3/DDPG: SB3's actor loss is −mean(critic.q1_forward(s, actor(s))), so q1_forward is wrapped
    to subtract λ·Σ u² of the actor's last forward);
  - `actor_reads_critic_encoder`: the actor reads the critic's features extractor with the gradient
    stopped (the actor's extractor is replaced by a view of the critic's under no_grad).
Every `--every` steps its deterministic actor acts on `--scenes` validation scenes (from
900,000,000): the share of throws with some component at |a| ≥ 0.999 (as `safethrow` counts it),
the share of components, the mean |pre-tanh|, and the success of those throws; beside them the
critic's MSE against the rewards of 256 replayed throws and the training throws' success over
SB3's last 100 episodes. One JSON line per check to stdout.

    target/pyvenv/bin/python scripts/sb3_saturation_check.py --algo td3 --config configs/saturation/b_paper_state.json > out.jsonl
"""
import argparse
import json
import time

import numpy as np
import torch
from stable_baselines3 import DDPG, SAC, TD3
from stable_baselines3.common.noise import NormalActionNoise

import safethrow
from safethrow.sb3 import PfrCnn, ThrowVecEnv

VALIDATION_SEED = 900_000_000
AT_EDGE = 0.999


def pre_tanh(model, batch) -> torch.Tensor:
    """The deterministic actor's output before tanh (SAC: the mean)."""
    actor = model.actor
    if isinstance(model, SAC):
        mean, _, _ = actor.get_action_dist_params(batch)
        return mean
    features = actor.extract_features(batch, actor.features_extractor)
    return actor.mu[:-1](features)  # the layers before the final tanh


def check(model, scenes: int, config) -> dict:
    env = safethrow.ThrowEnv(obstacles="mixed", repr="pfr", config=config)
    edge_throws, edge_components, pre, success = [], [], [], []
    for i in range(scenes):
        obs, _ = env.reset(seed=VALIDATION_SEED + i)
        batch = {k: torch.as_tensor(v[None]) for k, v in obs.items()}
        with torch.no_grad():
            raw = pre_tanh(model, batch).numpy()[0]
        a = np.tanh(raw).astype(np.float32)
        edge_throws.append(np.any(np.abs(a) >= AT_EDGE))
        edge_components.append(np.mean(np.abs(a) >= AT_EDGE))
        pre.append(np.mean(np.abs(raw)))
        _, _, _, _, info = env.step(a)
        success.append(info["success"])
    out = {
        "at_edge_throws": float(np.mean(edge_throws)),
        "at_edge_components": float(np.mean(edge_components)),
        "mean_abs_pre_tanh": float(np.mean(pre)),
        "success": float(np.mean(success)),
        "scenes": scenes,
    }
    if model.replay_buffer is not None and model.replay_buffer.size() > 0:
        data = model.replay_buffer.sample(256)
        with torch.no_grad():
            qs = model.critic(data.observations, data.actions)
        out["critic_loss"] = float(sum(torch.mean((q - data.rewards) ** 2) for q in qs))
    if model.ep_success_buffer:
        out["train_success"] = float(np.mean(model.ep_success_buffer))
    return out


def add_preact_penalty(model, lam: float) -> None:
    """TD3/DDPG's actor loss −mean Q1(s, π(s)) becomes −mean Q1 + λ·mean Σ_j u_j²."""
    actor, critic = model.actor, model.critic
    original_q1 = critic.q1_forward
    last = {}

    def forward(obs):
        features = actor.extract_features(obs, actor.features_extractor)
        u = actor.mu[:-1](features)
        last["u"] = u
        return torch.tanh(u)

    def q1_forward(obs, actions):
        q = original_q1(obs, actions)
        u = last.pop("u", None)
        return q if u is None else q - lam * (u**2).sum(dim=1, keepdim=True)

    assert isinstance(actor.mu[-1], torch.nn.Tanh), "SB3's TD3 actor ends in tanh"
    actor.forward, critic.q1_forward = forward, q1_forward


class CriticFeatures(torch.nn.Module):
    """The critic's features extractor seen through a stopped gradient: the actor reads it, only
    the critic's loss trains it."""

    def __init__(self, critic_extractor):
        super().__init__()
        self.__dict__["source"] = critic_extractor  # not a submodule: no parameters of its own
        self.features_dim = critic_extractor.features_dim

    def forward(self, obs):
        with torch.no_grad():
            return self.source(obs)


def read_critic_encoder(model) -> None:
    model.actor.features_extractor = CriticFeatures(model.critic.features_extractor)
    if getattr(model, "actor_target", None) is not None:
        model.actor_target.features_extractor = CriticFeatures(model.critic_target.features_extractor)


def main() -> None:
    p = argparse.ArgumentParser()
    p.add_argument("--algo", choices=["td3", "ddpg", "sac"], default="td3")
    p.add_argument("--config", default=None, help="a safethrow config file: the task, and the two learner keys above")
    p.add_argument("--steps", type=int, default=6000)
    p.add_argument("--every", type=int, default=1000)
    p.add_argument("--scenes", type=int, default=100)
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--threads", type=int, default=1)
    args = p.parse_args()
    torch.set_num_threads(args.threads)
    learner = json.load(open(args.config)).get("learner", {}) if args.config else {}
    env = ThrowVecEnv(1, obstacles="mixed", repr="pfr", config=args.config)
    env.seed(args.seed * 1_000_003)
    common = dict(learning_rate=3e-4, buffer_size=50_000, learning_starts=100, tau=0.005, gamma=0.99,
                  train_freq=1, gradient_steps=1, device="cpu", seed=args.seed,
                  policy_kwargs=dict(features_extractor_class=PfrCnn, net_arch=[256, 256]))
    if args.algo == "sac":
        model = SAC("MultiInputPolicy", env, batch_size=256, **common)
    else:
        noise = NormalActionNoise(np.zeros(4), 0.1 * np.ones(4))
        algo = TD3 if args.algo == "td3" else DDPG
        model = algo("MultiInputPolicy", env, batch_size=100, action_noise=noise, **common)
    lam = float(learner.get("actor_preact_penalty", 0.0))
    if lam > 0 and args.algo != "sac":
        add_preact_penalty(model, lam)
    if learner.get("actor_reads_critic_encoder", False):
        read_critic_encoder(model)
    start = time.time()
    head = {"algo": args.algo, "seed": args.seed, "config": args.config}
    print(json.dumps({"step": 0, **head, **check(model, args.scenes, args.config)}), flush=True)
    done = 0
    while done < args.steps:
        model.learn(total_timesteps=args.every, reset_num_timesteps=False)
        done += args.every
        print(json.dumps({"step": done, **head, "wall_s": round(time.time() - start, 1), **check(model, args.scenes, args.config)}), flush=True)


if __name__ == "__main__":
    main()
