"""gym_quad_adv: a Crazyflie 2.0 tracking environment with a disturbance channel, and a linear game.

Importing the package registers ``QuadTrack-v0`` and ``LinearGame-v0`` with gymnasium. Both come wrapped in
:class:`gym_quad_adv.wrappers.DisturbanceChannel`, so ``gymnasium.make(...)`` offers the channel.
"""

from __future__ import annotations

from typing import Any

import gymnasium as gym

from gym_quad_adv.wrappers import DisturbanceChannel

__all__ = ["DisturbanceChannel", "make_linear_game"]


def make_linear_game(
    disturbance: str = "none",
    disturbance_bound: float = 1.0,
    disturbance_kwargs: dict[str, Any] | None = None,
    **kwargs: Any,
) -> gym.Env:
    """Entry point of ``LinearGame-v0``: the game wrapped in its disturbance channel."""
    from gym_quad_adv.linear_game import LinearGameEnv

    return DisturbanceChannel(
        LinearGameEnv(**kwargs), disturbance, disturbance_bound, disturbance_kwargs=disturbance_kwargs
    )


if "LinearGame-v0" not in gym.registry:
    gym.register("LinearGame-v0", entry_point="gym_quad_adv:make_linear_game", max_episode_steps=100)
