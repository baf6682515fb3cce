"""Evaluation speed: the paper's protocol, batched vs sequential, and throughput against batch size.

Prints, from one run on this machine:

1. the paper's protocol for one policy (Traj (1) and Traj (2), 500 episodes each, i.i.d. uniform
   +-0.2 N, total c_user per episode) with the batched backend: its wall-clock time (goal: <= 30 s);
2. the sequential pybullet evaluation's time per episode, measured on a few episodes, and the ratio;
3. evaluation throughput (env steps/s, including the batched policy forward) against batch size
   N = 1 ... 1024, for the numpy backend (QuadTrackVecEnv) and the pybullet backend (N envs in a
   DummyVecEnv), written to docs/_static/evaluation_scaling.png.

The policy flies like a good controller and costs like a network: at every step it runs an SB3 TD3
actor ([256, 256], the hyperparameter files' size) on the batch and returns the cascaded controller's
action (an untrained actor would crash within a few steps and make the episodes unrealistically short).
Run: ``python benchmarks/evaluation_speed.py [--quick]``.
"""

from __future__ import annotations

import argparse
import os
import platform
import time

import gymnasium as gym
import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt
import numpy as np
import torch
from stable_baselines3 import TD3
from stable_baselines3.common.vec_env import DummyVecEnv

import gym_quad_adv  # noqa: F401
from gym_quad_adv.controllers import CascadedController
from gym_quad_adv.vector_env import QuadTrackVecEnv
from sb3_robust.evaluation import draw_scenarios, rollout

FIGURE = os.path.join(os.path.dirname(__file__), "..", "docs", "_static", "evaluation_scaling.png")


class NetworkCostController:
    """The controller's actions at a network's cost: both run on every (batched) observation."""

    def __init__(self) -> None:
        env = gym.make("QuadTrack-v0")
        self.network = TD3("MlpPolicy", env, policy_kwargs={"net_arch": [256, 256]}, seed=0, device="cpu")
        self.controller = CascadedController()

    def predict(self, observation: np.ndarray, deterministic: bool = True) -> tuple[np.ndarray, None]:
        self.network.predict(observation, deterministic=True)
        return self.controller.predict(observation, deterministic=True)


def make_policy() -> NetworkCostController:
    return NetworkCostController()


def protocol_time(policy: NetworkCostController, episodes: int) -> float:
    start = time.perf_counter()
    for trajectory in ("traj1", "traj2"):
        env = gym.make("QuadTrack-v0", trajectory=trajectory, disturbance_bound=0.2)
        scenarios = draw_scenarios(episodes, horizon=480, bound=0.2, seed=0)
        rollout(policy, env, scenarios, backend="batched")
    return time.perf_counter() - start


def sequential_time_per_episode(policy: NetworkCostController, episodes: int) -> float:
    env = gym.make("QuadTrack-v0", trajectory="traj1", disturbance_bound=0.2)
    scenarios = draw_scenarios(episodes, horizon=480, bound=0.2, seed=0)
    start = time.perf_counter()
    result = rollout(policy, env, scenarios)
    elapsed = time.perf_counter() - start
    return elapsed / episodes, float(result.length.mean())


def throughput(policy: NetworkCostController, backend: str, n: int, seconds: float) -> float:
    if backend == "numpy":
        venv = QuadTrackVecEnv(n, trajectory="traj1", disturbance="uniform", disturbance_bound=0.2, seed=0)
    else:
        venv = DummyVecEnv(
            [
                lambda: gym.make(
                    "QuadTrack-v0", trajectory="traj1", disturbance="uniform", disturbance_bound=0.2
                )
            ]
            * n
        )
    obs = venv.reset()
    steps, start = 0, time.perf_counter()
    while time.perf_counter() - start < seconds:
        action, _ = policy.predict(obs, deterministic=True)
        obs, *_ = venv.step(action)
        steps += n
    rate = steps / (time.perf_counter() - start)
    venv.close()
    return rate


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--quick", action="store_true", help="smaller sizes, for a smoke run")
    args = parser.parse_args()
    torch.set_num_threads(1)
    policy = make_policy()
    episodes = 50 if args.quick else 500
    print(f"machine: {platform.processor() or platform.machine()}, {os.cpu_count()} cores, torch threads 1")

    batched = protocol_time(policy, episodes)
    per_episode, mean_length = sequential_time_per_episode(policy, 3 if args.quick else 10)
    sequential = 2 * episodes * per_episode
    print(f"paper protocol, 2 x {episodes} episodes, batched (numpy backend): {batched:.1f} s")
    print(
        f"sequential pybullet: {per_episode:.2f} s/episode (mean length {mean_length:.0f} steps) -> "
        f"{sequential:.0f} s for the protocol; batched speed-up {sequential / batched:.1f}x"
    )

    sizes = [1, 4, 16, 64, 256, 1024] if not args.quick else [1, 16, 256]
    rows = {"numpy": [], "pybullet": []}
    for n in sizes:
        for backend in rows:
            if backend == "pybullet" and n > 64:
                rows[backend].append(np.nan)  # N pybullet clients in one process: memory, not insight
                continue
            rows[backend].append(throughput(policy, backend, n, 1.0 if args.quick else 2.0))
        print(
            f"N={n:5d}: numpy {rows['numpy'][-1]:10.0f} steps/s, pybullet {rows['pybullet'][-1]:8.0f} steps/s"
        )

    fig, ax = plt.subplots(figsize=(6, 4))
    for backend, rates in rows.items():
        ax.loglog(sizes, rates, marker="o", label=f"{backend} backend")
    ax.set_xlabel("batch size N (episodes stepping together)")
    ax.set_ylabel("evaluation throughput (env steps/s, policy included)")
    ax.set_title("Evaluation throughput against batch size")
    ax.grid(True, which="both", alpha=0.3)
    ax.legend()
    fig.tight_layout()
    fig.savefig(FIGURE, dpi=120, metadata={"Software": None})
    print(f"figure: {os.path.normpath(FIGURE)}")


if __name__ == "__main__":
    main()
