"""Closed-loop episodes the env tests compare against stored totals, and the vec env's records that they
compare single envs against."""

from __future__ import annotations

import gymnasium as gym
import numpy as np

from gym_quad_adv.controllers import CascadedController
from gym_quad_adv.vector_env import QuadTrackVecEnv


def controller_episode(**kwargs) -> tuple[np.ndarray, float]:
    """The controller's Traj (1) episode, seed 7, under +-0.2 N: its observations and total cost."""
    env = gym.make("QuadTrack-v0", trajectory="traj1", disturbance="uniform", disturbance_bound=0.2, **kwargs)
    controller, total, done, observations = CascadedController(), 0.0, False, []
    obs, _ = env.reset(seed=7)
    while not done:
        obs, _, terminated, truncated, info = env.step(controller.predict(obs)[0])
        observations.append(obs)
        total, done = total + info["cost_user"], terminated or truncated
    env.close()
    return np.array(observations), total


def vec_env_records(actions: np.ndarray, episode: int, seed: int = 10, **kwargs) -> dict[str, list]:
    """``QuadTrackVecEnv`` on Traj (1) (``kwargs`` its options) stepped through ``actions`` (steps, n, 4).

    Every slot's episode ends together, every ``episode`` steps (asserted). Returns ``obs`` (the reset's
    first), ``rewards`` and ``speeds`` (the rotor speeds) after each step, and ``models`` (the drones'
    models, :attr:`drone_models`) at the reset and after each step.
    """
    steps, n = actions.shape[:2]
    venv = QuadTrackVecEnv(n, trajectory="traj1", seed=seed, episode_steps=episode, **kwargs)
    records: dict[str, list] = {"obs": [venv.reset()], "rewards": [], "speeds": [], "models": []}
    records["models"].append(venv.backend.drone_models)
    for t in range(steps):
        o, r, d, _ = venv.step(actions[t])
        assert d.all() == ((t + 1) % episode == 0) and d.all() == d.any()
        records["obs"].append(o), records["rewards"].append(r)
        (
            records["speeds"].append(venv.backend.rotor_speed),
            records["models"].append(venv.backend.drone_models),
        )
    venv.close()
    return records
