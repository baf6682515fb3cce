"""Exploration noise for the two players (Algorithm 1's ``e_1`` for the user and ``e_2`` for the adversary).

Both are SB3 :class:`~stable_baselines3.common.noise.ActionNoise` objects acting on the *normalized*
action in ``[-1, 1]`` (as SB3's ``action_noise``), so a standard deviation of 0.2 means 20 % of the
half-width of the box, for ``u`` and for ``w`` alike. :func:`smooth_target_action` is TD3's target policy
smoothing (the paper's ``epsilon_1``, ``epsilon_2``), in the same normalized units.
"""

from __future__ import annotations

import numpy as np
import torch as th
from stable_baselines3.common.noise import ActionNoise, NormalActionNoise, VectorizedActionNoise

__all__ = ["check_noise_scales", "make_noise", "smooth_target_action"]


def make_noise(noise: ActionNoise | float | None, dim: int, name: str) -> ActionNoise | None:
    """Turn a noise argument into an ``ActionNoise`` (or ``None``), rejecting negative scales.

    :param noise: ``None`` or ``0`` for no noise; a float ``sigma`` for i.i.d. Gaussian noise
        ``N(0, sigma^2)`` per component in normalized units; or any ``ActionNoise``, used as is.
    :param dim: number of components of the action the noise is added to.
    :param name: the argument's name, for the error message.
    """
    if noise is None:
        return None
    if isinstance(noise, ActionNoise):
        inner = noise.base_noise if isinstance(noise, VectorizedActionNoise) else noise
        sigma = getattr(inner, "_sigma", None)
        if sigma is not None and (not np.all(np.isfinite(sigma)) or np.any(np.asarray(sigma) < 0)):
            raise ValueError(
                f"{name} has a negative or non-finite standard deviation {sigma}; use sigma >= 0"
            )
        return noise
    if isinstance(noise, (int, float, np.floating)) and not isinstance(noise, bool):
        sigma = float(noise)
        if not np.isfinite(sigma) or sigma < 0:
            raise ValueError(
                f"{name}={noise}: the exploration standard deviation must be a finite number >= 0"
            )
        if sigma == 0:
            return None
        return NormalActionNoise(mean=np.zeros(dim), sigma=sigma * np.ones(dim))
    raise ValueError(f"{name} must be None, a float standard deviation or an ActionNoise, got {noise!r}")


def smooth_target_action(action: th.Tensor, std: float, clip: float) -> th.Tensor:
    """TD3's target smoothing: ``a + clip(eps, -clip, clip)``, ``eps ~ N(0, std^2)``, kept in ``[-1, 1]``."""
    noise = th.empty_like(action).normal_(0.0, std).clamp_(-clip, clip)  # as SB3's TD3 draws it
    return (action + noise).clamp(-1, 1)


def check_noise_scales(**scales: float) -> None:
    """Raise ``ValueError`` naming the first scale (std or clip) that is negative or not finite."""
    for name, value in scales.items():
        if isinstance(value, bool) or not isinstance(value, (int, float, np.floating)):
            raise ValueError(f"{name}={value!r} must be a number")
        if not (np.isfinite(value) and value >= 0):
            raise ValueError(f"{name}={value}: noise scales must be finite and >= 0")
