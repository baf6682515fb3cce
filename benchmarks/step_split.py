"""Where a training step's time goes, for each recipe of ``time_to_fly.py``: collection (the env's step),
predict (both players' actions), buffer (storing the transition) and update (the gradient steps).

Each model has the recipe's networks, batch size, cadence and env (20 numpy drones, or one pybullet env),
warms up past ``learning_starts``, then trains ``--steps`` env steps with a timer around each of the four
parts (``time.perf_counter`` sums; everything else, SB3's loop and the callbacks, is "other").
Printed per env step, in microseconds, side by side for the recipes.

    python benchmarks/step_split.py [--algos td3 rddpg] [--steps 20000]
"""

from __future__ import annotations

import argparse
import time
from collections import defaultdict
from collections.abc import Callable
from typing import Any

import numpy as np
import pandas as pd
import torch as th
from stable_baselines3 import TD3
from stable_baselines3.common.env_util import make_vec_env
from stable_baselines3.common.noise import NormalActionNoise

import gym_quad_adv  # noqa: F401  (registers QuadTrack-v0)
from gym_quad_adv.training import FlightReward
from gym_quad_adv.vector_env import QuadTrackVecEnv
from sb3_robust import RDDPG

CADENCE = {"single": (1, 10, 1), "batched": (20, 1, 2)}  # n_envs, train_freq, gradient_steps


def make_model(algo: str, recipe: str) -> Any:
    n_envs, train_freq, gradient_steps = CADENCE[recipe]
    env = make_vec_env(
        "QuadTrack-v0",
        n_envs=n_envs,
        seed=1,
        env_kwargs={"max_position_error": 1.0},
        wrapper_class=FlightReward,
        wrapper_kwargs={"bonus": 0.5, "cost_scale": 2.0},
        vec_env_cls=QuadTrackVecEnv.from_env_fns if recipe == "batched" else None,
    )
    common: dict[str, Any] = dict(
        learning_starts=15_000,
        train_freq=train_freq,
        gradient_steps=gradient_steps,
        batch_size=256,
        policy_delay=2,
        seed=1,
        policy_kwargs={"net_arch": [64, 64], "activation_fn": th.nn.Tanh},
    )
    if algo == "td3":
        return TD3("MlpPolicy", env, action_noise=NormalActionNoise(np.zeros(4), 0.1 * np.ones(4)), **common)
    return RDDPG("MlpPolicy", env, eta=5.0, action_noise=0.1, adversary_noise=0.1, **common)


def _timed(totals: dict[str, float], part: str, function: Callable) -> Callable:
    def timed(*args: Any, **kwargs: Any) -> Any:
        start = time.perf_counter()
        try:
            return function(*args, **kwargs)
        finally:
            totals[part] += time.perf_counter() - start

    return timed


def split(algo: str, recipe: str, steps: int) -> dict[str, float]:
    """Microseconds per env step of each part, over ``steps`` env steps after the warm-up."""
    th.set_num_threads(1)
    model = make_model(algo, recipe)
    model.learn(15_000)
    totals: dict[str, float] = defaultdict(float)
    model.env.step_wait = _timed(totals, "collection", model.env.step_wait)
    model._sample_action = _timed(totals, "predict", model._sample_action)
    model.replay_buffer.add = _timed(totals, "buffer", model.replay_buffer.add)
    model.train = _timed(totals, "update", model.train)
    start = time.perf_counter()
    model.learn(steps, reset_num_timesteps=False)
    total = time.perf_counter() - start
    parts = {part: totals[part] for part in ("collection", "predict", "buffer", "update")}
    parts["other"] = total - sum(parts.values())
    return {part: seconds / steps * 1e6 for part, seconds in parts.items()} | {"total": total / steps * 1e6}


def main(algos: list[str], recipes: list[str], steps: int = 20_000) -> pd.DataFrame:
    rows = [{"algo": a, "recipe": r, **split(a, r, steps)} for a in algos for r in recipes]
    table = pd.DataFrame(rows)
    print(
        f"microseconds per env step ({steps} env steps after the warm-up, torch {th.__version__}, 1 thread)"
    )
    print(table.to_markdown(index=False, floatfmt=".0f"))
    return table


if __name__ == "__main__":
    parser = argparse.ArgumentParser(
        description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter
    )
    parser.add_argument("--algos", nargs="+", default=["td3", "rddpg"])
    parser.add_argument("--recipes", nargs="+", default=list(CADENCE), choices=list(CADENCE))
    parser.add_argument("--steps", type=int, default=20_000)
    arguments = parser.parse_args()
    main(arguments.algos, arguments.recipes, arguments.steps)
