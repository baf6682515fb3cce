"""gym_quad_adv: a Crazyflie 2.0 tracking environment with a disturbance channel, and a linear game.

Importing the package registers ``QuadTrack-v0`` and ``LinearGame-v0`` with gymnasium. Both come wrapped in
:class:`gym_quad_adv.wrappers.DisturbanceChannel`, so ``gymnasium.make(...)`` offers the channel.
"""

from __future__ import annotations

from typing import Any

import gymnasium as gym

from gym_quad_adv.wrappers import DisturbanceChannel

__all__ = ["DisturbanceChannel", "make_linear_game", "make_quad_track"]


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


def make_quad_track(
    disturbance: str = "none",
    disturbance_bound: float = 0.1,
    disturbance_kwargs: dict[str, Any] | None = None,
    frame_stack: int = 4,
    **kwargs: Any,
) -> gym.Env:
    """Entry point of ``QuadTrack-v0``: the env, its 4-frame stack (flattened), in the disturbance channel.

    ``disturbance_bound`` defaults to the paper's training bound, 0.1 N; its evaluation uses
    ``disturbance="uniform", disturbance_bound=0.2``. ``frame_stack=1`` gives the plain 13-vector.
    The other keywords go to :class:`gym_quad_adv.quad_track.QuadTrackEnv`.
    """
    from gym_quad_adv.quad_track import QuadTrackEnv

    env: gym.Env = QuadTrackEnv(frame_stack=frame_stack, **kwargs)
    try:
        return DisturbanceChannel(env, disturbance, disturbance_bound, disturbance_kwargs=disturbance_kwargs)
    except Exception:
        env.close()
        raise


if "QuadTrack-v0" not in gym.registry:
    # No OrderEnforcing and no PassiveEnvChecker layer: each costs a Python call per step, QuadTrackEnv
    # enforces reset-before-step itself, and the tests run gymnasium's and SB3's env checkers on it.
    gym.register(
        "QuadTrack-v0",
        entry_point="gym_quad_adv:make_quad_track",
        order_enforce=False,
        disable_env_checker=True,
    )

if "LinearGame-v0" not in gym.registry:
    gym.register("LinearGame-v0", entry_point="gym_quad_adv:make_linear_game", max_episode_steps=100)
