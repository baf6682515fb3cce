"""gym_quad_adv: a Crazyflie 2.0 tracking environment with a disturbance channel, and a linear game.

Importing the package registers ``QuadTrack-v0`` and ``LinearGame-v0`` with gymnasium. Both come wrapped in
:class:`gym_quad_adv.wrappers.DisturbanceChannel`, so ``gymnasium.make(...)`` offers the channel.
"""

from __future__ import annotations

from typing import Any

import gymnasium as gym
import numpy as np
from gymnasium.wrappers import TimeLimit

from gym_quad_adv.wrappers import DisturbanceChannel, FlatFrameStack

DEFAULT_EPISODE_STEPS = 480  # QuadTrack-v0's max_episode_steps: 10 s at 48 Hz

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
    episode_steps: int | None = None,
    observe_force: bool = False,
    force_time_constant: float = 0.1,
    **kwargs: Any,
) -> gym.Env:
    """Entry point of ``QuadTrack-v0``: the env, its 4-frame stack (flattened), in the disturbance channel.

    The frame stack is :class:`~gym_quad_adv.wrappers.FlatFrameStack`, the observations of gymnasium's
    ``FrameStackObservation(env, frame_stack, padding_type="reset")`` then ``FlattenObservation`` at a
    fraction of their cost; ``frame_stack=1`` gives the plain 13-vector. ``disturbance_bound`` defaults
    to the paper's training bound, 0.1 N; its evaluation uses ``disturbance="uniform",
    disturbance_bound=0.2``. ``gymnasium.make`` adds its ``TimeLimit`` (``max_episode_steps``, 480 by
    default) outside; ``episode_steps`` (the older name) adds one more inside, so it can only shorten
    episodes. ``observe_force=True`` puts the disturbance observer's estimate of the force in front of
    the frames, ``[w_hat, frames]`` (:class:`~gym_quad_adv.force_observer.ForceObservation`, low-passed
    with ``force_time_constant`` s). The other keywords go to :class:`gym_quad_adv.quad_track.QuadTrackEnv`.
    """
    from gym_quad_adv.quad_track import QuadTrackEnv

    if int(frame_stack) != frame_stack or frame_stack < 1:
        raise ValueError(f"frame_stack must be a positive integer, got {frame_stack!r}")
    if not isinstance(observe_force, (bool, np.bool_)):
        raise ValueError(f"observe_force must be True or False, got {observe_force!r}")
    if episode_steps is not None and (int(episode_steps) != episode_steps or episode_steps < 1):
        raise ValueError(f"episode_steps must be a positive integer, got {episode_steps!r}")
    if episode_steps is not None and episode_steps > DEFAULT_EPISODE_STEPS:
        gym.logger.warn(
            f"episode_steps={episode_steps} only shortens episodes; gymnasium's TimeLimit ends them at "
            f"max_episode_steps ({DEFAULT_EPISODE_STEPS} unless given): pass max_episode_steps="
            f"{episode_steps}"
        )
    env: gym.Env = QuadTrackEnv(**kwargs)
    try:
        if frame_stack > 1:
            env = FlatFrameStack(env, int(frame_stack))
        if observe_force:
            from gym_quad_adv.force_observer import ForceObservation

            env = ForceObservation(env, force_time_constant)
        env = DisturbanceChannel(env, disturbance, disturbance_bound, disturbance_kwargs=disturbance_kwargs)
    except Exception:
        env.close()
        raise
    return env if episode_steps is None else TimeLimit(env, int(episode_steps))


if "QuadTrack-v0" not in gym.registry:
    gym.register(
        "QuadTrack-v0", entry_point="gym_quad_adv:make_quad_track", max_episode_steps=DEFAULT_EPISODE_STEPS
    )

if "LinearGame-v0" not in gym.registry:
    gym.register("LinearGame-v0", entry_point="gym_quad_adv:make_linear_game", max_episode_steps=100)
