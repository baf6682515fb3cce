"""The training step's cost under the levers of a faster path, against today's recipe, side by side.

Every model is RDDPG with the default yml's settings (``hyperparams/rddpg.yml``: [64, 64] tanh networks,
batch 256, 20 batched drones, 2 gradient steps per step of the batch, the actors every second update) on
``QuadTrackVecEnv``, except for what its lever changes:

* ``today``: the yml as it is (0.1 updates of 256 per env step);
* ``relu``: ReLU hidden layers instead of tanh (the same cadence);
* ``batch_1024``: 40 drones and one update of 1024 per step of the batch (0.025 updates of 1024 per env
  step: the same samples per env step in a quarter of the updates);
* ``relu_batch_1024``: both.

After a warm-up past ``learning_starts``, the models take turns: each round trains every model for
``--steps`` env steps (``learn(..., reset_num_timesteps=False)``), so that a load on the machine falls on
all of them alike. It prints each lever's median microseconds per env step and the median over rounds of
its ratio to ``today``. Whether a lever still learns is a separate question (its learning test is the
study ``studies/train_at_the_floor``).

    python benchmarks/fast_path_levers.py                 # 5 rounds of 4 000 env steps
    python benchmarks/fast_path_levers.py --rounds 3 --steps 2000
"""

from __future__ import annotations

import argparse
import statistics
import time
from typing import Any

import torch as th
from stable_baselines3.common.env_util import make_vec_env
from stable_baselines3.common.logger import configure

import gym_quad_adv  # noqa: F401  (registers QuadTrack-v0)
from gym_quad_adv.training import FlightReward
from gym_quad_adv.vector_env import QuadTrackVecEnv
from sb3_robust import RDDPG

#: what each lever changes in the default yml's settings
LEVERS: dict[str, dict[str, Any]] = {
    "today": {},
    "relu": {"activation_fn": th.nn.ReLU},
    "batch_1024": {"n_envs": 40, "batch_size": 1024, "gradient_steps": 1},
    "relu_batch_1024": {"activation_fn": th.nn.ReLU, "n_envs": 40, "batch_size": 1024, "gradient_steps": 1},
}


def make_model(lever: dict[str, Any], learning_starts: int, seed: int) -> RDDPG:
    """RDDPG on the default yml's batched env and reward, with ``lever``'s changes."""
    settings = {"activation_fn": th.nn.Tanh, "n_envs": 20, "batch_size": 256, "gradient_steps": 2} | lever
    env = make_vec_env(
        "QuadTrack-v0", n_envs=settings["n_envs"], seed=seed, vec_env_cls=QuadTrackVecEnv.from_env_fns,
        env_kwargs={"max_position_error": 1.0, "disturbance_bound": 0.15}, wrapper_class=FlightReward,
        wrapper_kwargs={"bonus": 2.0, "cost_scale": 0.25, "position_weight": 2.0, "shape": "linear"},
    )  # fmt: skip
    model = RDDPG(
        "MlpPolicy", env, learning_rate=3e-4, adversary_learning_rate=1e-3, critic_learning_rate=1e-3,
        eta=5.0, target_aggregation="max_cost", batch_size=settings["batch_size"], action_noise=0.1,
        adversary_noise=0.1, learning_starts=learning_starts, train_freq=1,
        gradient_steps=settings["gradient_steps"], policy_delay=2, seed=seed, device="cpu",
        policy_kwargs={"net_arch": [64, 64], "activation_fn": settings["activation_fn"]},
    )  # fmt: skip
    model.set_logger(configure(folder=None, format_strings=[]))  # train() logs; nothing is written
    return model


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--rounds", type=int, default=5)
    parser.add_argument("--steps", type=int, default=4000, help="env steps per model and round")
    parser.add_argument("--learning-starts", type=int, default=5000)
    parser.add_argument("--seed", type=int, default=0)
    args = parser.parse_args()
    th.set_num_threads(1)
    models = {name: make_model(lever, args.learning_starts, args.seed) for name, lever in LEVERS.items()}
    for model in models.values():  # the warm-up: past learning_starts, so that every round trains
        model.learn(args.learning_starts + args.steps)
    per_step: dict[str, list[float]] = {name: [] for name in models}
    for _ in range(args.rounds):
        for name, model in models.items():
            start = time.perf_counter()
            model.learn(args.steps, reset_num_timesteps=False)
            per_step[name].append(1e6 * (time.perf_counter() - start) / args.steps)
    print(f"{args.rounds} rounds of {args.steps} env steps, one torch thread")
    print("| lever | us per env step (median) | ratio to today (median over rounds) | 450 000 steps |")
    print("|---|---|---|---|")
    for name, times in per_step.items():
        ratio = statistics.median(t / today for t, today in zip(times, per_step["today"], strict=True))
        median = statistics.median(times)
        print(f"| {name} | {median:.0f} | {ratio:.2f} | {450_000 * median / 1e6:.0f} s |")


if __name__ == "__main__":
    main()
