"""Adam's fused kernel against SB3's default (foreach) Adam: the time of a TD3 gradient step, side by side.

The recipe's networks ([64, 64] tanh, batch 256) on QuadTrack-v0's observation, one torch thread, after
a warm-up; the rounds alternate the two optimizers so that a load on the machine hits both alike. The
update rule is the same (torch's fused and foreach Adam agree to float rounding); only the kernel count
per step differs.

    python benchmarks/fused_adam.py            # prints ms per gradient step and the ratio
"""

from __future__ import annotations

import argparse
import time

import gymnasium as gym
import numpy as np
import torch as th
from stable_baselines3 import TD3
from stable_baselines3.common.logger import configure

import gym_quad_adv  # noqa: F401  (registers QuadTrack-v0)


def make_model(fused: bool) -> TD3:
    env = gym.make("QuadTrack-v0", backend="numpy")
    kwargs = {"fused": True} if fused else {}
    model = TD3(
        "MlpPolicy", env, learning_starts=0, batch_size=256, seed=0, device="cpu",
        policy_kwargs={"net_arch": [64, 64], "activation_fn": th.nn.Tanh, "optimizer_kwargs": kwargs},
    )  # fmt: skip
    model.set_logger(configure(folder=None, format_strings=[]))  # train() logs; nothing is written
    rng = np.random.default_rng(0)
    for _ in range(2_000):  # random transitions: the step's cost does not depend on their values
        obs = rng.standard_normal(env.observation_space.shape).astype(np.float32)
        action = rng.uniform(-1, 1, env.action_space.shape).astype(np.float32)
        model.replay_buffer.add(obs, obs, action, np.zeros(1), np.zeros(1), [{}])
    model.train(gradient_steps=50, batch_size=256)  # warm-up
    return model


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--steps", type=int, default=500, help="gradient steps per round")
    parser.add_argument("--rounds", type=int, default=4)
    args = parser.parse_args()
    th.set_num_threads(1)
    models = {"foreach (SB3's default)": make_model(False), "fused": make_model(True)}
    seconds = dict.fromkeys(models, 0.0)
    for _ in range(args.rounds):
        for name, model in models.items():
            start = time.perf_counter()
            model.train(gradient_steps=args.steps, batch_size=256)
            seconds[name] += time.perf_counter() - start
    per_step = {name: 1e3 * s / (args.steps * args.rounds) for name, s in seconds.items()}
    for name, ms in per_step.items():
        print(f"{name:>24}: {ms:.2f} ms per gradient step")
    default, fused = per_step.values()
    print(f"fused / foreach: {fused / default:.2f}")


if __name__ == "__main__":
    main()
