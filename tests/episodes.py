"""Closed-loop episodes the env tests compare against stored totals."""

from __future__ import annotations

import gymnasium as gym
import numpy as np

from gym_quad_adv.controllers import CascadedController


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
