"""Reading the disturbance channel from an environment, through its documented contract only.

The contract (``docs/guide/disturbance_channel.md``): ``disturbance_space`` is a bounded
:class:`gymnasium.spaces.Box` in physical units reachable with ``get_wrapper_attr`` (``get_attr`` on a
VecEnv); ``action_space`` is the user's alone; ``step(np.concatenate([u, w]))`` applies ``w``;
``info["disturbance"]`` is the ``w`` actually applied; the reward is ``-c_user`` (the algorithm adds
the ``eta^2 ||w||^2`` term itself). Nothing in ``sb3_robust`` imports the environment package.
"""

from __future__ import annotations

import gymnasium as gym
import numpy as np
from gymnasium import spaces
from stable_baselines3.common.vec_env import VecEnv

__all__ = ["CHANNEL_CONTRACT", "check_disturbance_space", "get_disturbance_space", "joint_action_space"]

CHANNEL_CONTRACT = (
    "the disturbance channel contract: env.get_wrapper_attr('disturbance_space') (VecEnv: "
    "get_attr('disturbance_space')[0]) is a bounded gymnasium.spaces.Box in physical units, and "
    "env.step(np.concatenate([u, w])) applies the adversary's w (see docs/guide/disturbance_channel.md; "
    "gym_quad_adv.wrappers.DisturbanceChannel wraps any env that has an external-input hook)"
)


def check_disturbance_space(space: object, source: str = "the environment") -> spaces.Box:
    """Return ``space`` if it is a bounded, finite, 1-D float Box; raise ``ValueError`` naming the problem."""
    if not isinstance(space, spaces.Box):
        raise ValueError(
            f"disturbance_space of {source} is {space!r}, not a gymnasium.spaces.Box: the robust algorithms "
            f"need continuous disturbances. Required by {CHANNEL_CONTRACT}"
        )
    if len(space.shape) != 1:
        raise ValueError(f"disturbance_space of {source} has shape {space.shape}; it must be 1-D (dim,)")
    if not (np.all(np.isfinite(space.low)) and np.all(np.isfinite(space.high))):
        raise ValueError(
            f"disturbance_space of {source} is unbounded ({space}); the adversary is tanh-bounded and "
            "rescaled to the box, so give the channel a finite disturbance_bound"
        )
    if np.any(space.high <= space.low):
        raise ValueError(
            f"disturbance_space of {source} is empty or degenerate: low={space.low}, high={space.high}"
        )
    return space


def get_disturbance_space(env: gym.Env | VecEnv) -> spaces.Box:
    """The channel's ``disturbance_space`` of a gymnasium env or a VecEnv (VecNormalize included).

    Raises ``ValueError`` naming the contract when the env does not offer the channel.
    """
    name = type(env).__name__
    try:
        if isinstance(env, VecEnv):
            if not env.has_attr("disturbance_space"):
                raise AttributeError
            space = env.get_attr("disturbance_space")[0]
        else:
            space = env.get_wrapper_attr("disturbance_space")
    except AttributeError:
        raise ValueError(
            f"{name} does not offer the disturbance channel (no attribute disturbance_space). "
            f"A robust algorithm needs {CHANNEL_CONTRACT}"
        ) from None
    space = check_disturbance_space(space, source=name)
    if not isinstance(env.action_space, spaces.Box):
        raise ValueError(
            f"{name} has action space {env.action_space}; the channel needs a Box user action space"
        )
    return space


def joint_action_space(action_space: spaces.Box, disturbance_space: spaces.Box) -> spaces.Box:
    """The critic's input space ``[u, w]``, both normalized to ``[-1, 1]`` (the replay buffer's action)."""
    dim = int(np.prod(action_space.shape)) + int(disturbance_space.shape[0])
    return spaces.Box(-1.0, 1.0, shape=(dim,), dtype=np.float32)
