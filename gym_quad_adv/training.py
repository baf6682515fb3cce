r"""Training-side options for ``QuadTrack-v0``: named wrappers that change what the learner sees, not the env.

The paper's environment and cost stay the evaluation's (``gymnasium.make("QuadTrack-v0")`` with its
defaults). A training recipe may add, around the disturbance channel, in this order:

* :class:`FlightReward`: a reward that stays positive while the drone flies and is 0 on the failing step,
  so that ending an episode never pays better than flying on (with the paper's ``-c_user`` and gamma 0.99,
  crashing is cheaper than flying at more than 10 per step);
* :class:`DisturbanceRamp`: the adversary's force scaled from 0 up to its full bound over the first
  training steps, so that the user first learns to fly.

Neither changes what a policy needs at deployment: the observation and the action are the env's own, so
a model trained behind them is evaluated on the plain env as it is. The training env's failure radius is
the env's own ``max_position_error`` argument (the recipe uses 1 m: the drone is never useful farther out,
and short failing episodes give the critic the ends it must learn).
"""

from __future__ import annotations

import math
from typing import Any

import gymnasium as gym
import numpy as np

__all__ = ["DisturbanceRamp", "FlightReward"]


def _finite(value: Any, name: str, minimum: float | None = 0.0) -> float:
    if isinstance(value, bool) or not isinstance(value, (int, float)) or not math.isfinite(value):
        raise ValueError(f"{name} must be a finite number, got {value!r}")
    if minimum is not None and value < minimum:
        raise ValueError(f"{name} must be >= {minimum}, got {value!r}")
    return float(value)


class FlightReward(gym.Wrapper):
    r"""A reward that is positive while flying and 0 on the failing step.

    .. math::

        r = \begin{cases}
            b - s\,(c_\text{user} - c_\text{tr}) - k\,\lVert e_p\rVert^2 & \text{while flying}\\
            0 & \text{on the step that fails}
        \end{cases}

    with ``c_user`` the env's per-step cost (``info["cost_user"]``) and ``c_tr`` its failure penalty
    (``info["cost_penalty"]``), both read from ``info``. A policy that keeps
    ``s (c_user - c_tr) + k ||e_p||^2 < b`` earns more by flying on than by ending the episode.

    The game's ``eta^2 ||w||^2`` is added by the robust algorithms' replay buffer to this reward, so the
    cost scale ``s`` scales the user's side of the game alone: train with ``eta * sqrt(s)`` to keep the
    paper's game ``c_user - eta^2 ||w||^2`` up to the factor ``s`` (the recipe's yml files do).

    :param env: a ``QuadTrack-v0`` env (its ``info`` carries the cost terms and ``failure``).
    :param bonus: ``b``, the reward for a step flown with zero cost.
    :param cost_scale: ``s``, the weight of the env's own per-step cost.
    :param position_weight: ``k``, an extra weight on the squared position error ``||e_p||^2`` (m^2).
    """

    def __init__(
        self, env: gym.Env, bonus: float = 2.0, cost_scale: float = 0.5, position_weight: float = 2.0
    ) -> None:
        super().__init__(env)
        self.bonus = _finite(bonus, "bonus")
        self.cost_scale = _finite(cost_scale, "cost_scale")
        self.position_weight = _finite(position_weight, "position_weight")

    def flight_reward(self, info: dict[str, Any]) -> float:
        """The reward of one step from its ``info`` (the cost terms, ``failure`` and both positions)."""
        if info["failure"]:
            return 0.0
        error = np.asarray(info["target_position"], dtype=np.float64) - np.asarray(info["position"])
        running_cost = info["cost_user"] - info["cost_penalty"]
        return self.bonus - self.cost_scale * running_cost - self.position_weight * float(error @ error)

    def step(self, action: Any) -> tuple[Any, float, bool, bool, dict[str, Any]]:
        obs, _reward, terminated, truncated, info = self.env.step(action)
        return obs, self.flight_reward(info), terminated, truncated, info


class DisturbanceRamp(gym.Wrapper):
    r"""Scale an adversary's force ``w`` by ``k(t)``, ramped linearly from 0 to 1 over training steps.

    ``k(t) = clip((t - start) / length, 0, 1)`` with ``t`` the steps this wrapper has taken. It acts on
    joint actions ``[u, w]`` (those of a robust algorithm's adversary); a plain ``u`` passes untouched, so
    the env's own disturbance model is never scaled. The channel reports the force it applied in
    ``info["disturbance"]``, and the robust algorithms store that one, so their critics learn on the
    forces that really acted.

    Why: against a fresh critic the adversary runs to its bound at once, pushes the drone out of the
    training ball within a second, and the user never sees a long flight. Ramped, the user first learns
    to fly, and the game's full bound holds for the rest of training.

    :param env: an env that offers the disturbance channel.
    :param start: steps with no adversarial force at all.
    :param length: steps over which ``k`` grows from 0 to 1 after ``start`` (0: a step at ``start``).
    """

    def __init__(self, env: gym.Env, start: int = 0, length: int = 50_000) -> None:
        super().__init__(env)
        for name, value in (("start", start), ("length", length)):
            if isinstance(value, bool) or int(value) != value or value < 0:
                raise ValueError(f"{name} must be an integer number of steps >= 0, got {value!r}")
        self.start, self.length = int(start), int(length)
        self.user_dim = int(np.prod(env.action_space.shape))
        self.steps = 0

    @property
    def scale(self) -> float:
        """``k(t)`` for the next step."""
        if self.steps < self.start:
            return 0.0
        if self.length == 0:
            return 1.0
        return min(1.0, (self.steps - self.start) / self.length)

    def step(self, action: Any) -> tuple[Any, float, bool, bool, dict[str, Any]]:
        array = np.asarray(action)
        if array.ndim == 1 and array.shape[0] > self.user_dim:
            array = array.astype(np.float64, copy=True)
            array[self.user_dim :] *= self.scale
            action = array
        self.steps += 1
        return self.env.step(action)
