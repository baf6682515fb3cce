"""The cascaded controller's episode cost on Traj (1) and Traj (2): ``python benchmarks/controller_costs.py``.

Episodes of ``QuadTrack-v0`` (10 s, the default random start), nominal and under the paper's uniform
+-0.2 N forces; prints the mean and standard deviation of the total ``c_user`` per episode, each term's
mean, and the failure count.
"""

from __future__ import annotations

import argparse

import gymnasium as gym
import numpy as np

import gym_quad_adv  # noqa: F401
from gym_quad_adv.controllers import CascadedController

TERMS = ("cost_position", "cost_velocity", "cost_angle", "cost_penalty")


def episode_costs(trajectory: str, disturbance: str, bound: float, seeds: range) -> dict[str, np.ndarray]:
    env = gym.make("QuadTrack-v0", trajectory=trajectory, disturbance=disturbance, disturbance_bound=bound)
    controller = CascadedController()
    rows = []
    for seed in seeds:
        obs, _ = env.reset(seed=seed)
        totals, done = dict.fromkeys(TERMS, 0.0), False
        while not done:
            obs, _, terminated, truncated, info = env.step(controller.predict(obs)[0])
            for name in TERMS:
                totals[name] += info[name]
            done = terminated or truncated
        rows.append([*totals.values(), float(terminated)])
    env.close()
    table = np.array(rows)
    return {**{name: table[:, i] for i, name in enumerate(TERMS)}, "failed": table[:, -1]}


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--episodes", type=int, default=20)
    args = parser.parse_args()
    print("| trajectory | forces | c_user per episode (mean ± std) | position | velocity | angle | fails |")
    print("| --- | --- | --- | --- | --- | --- | --- |")
    for trajectory in ("traj1", "traj2"):
        for disturbance, bound, label in (("none", 0.1, "none"), ("uniform", 0.2, "uniform ±0.2 N")):
            costs = episode_costs(trajectory, disturbance, bound, range(args.episodes))
            total = sum(costs[name] for name in TERMS)
            print(
                f"| {trajectory} | {label} | {total.mean():.1f} ± {total.std():.1f} | "
                f"{costs['cost_position'].mean():.1f} | {costs['cost_velocity'].mean():.1f} | "
                f"{costs['cost_angle'].mean():.1f} | {int(costs['failed'].sum())}/{args.episodes} |"
            )


if __name__ == "__main__":
    main()
