r"""Training-side options for ``QuadTrack-v0``: named wrappers that change what the learner sees, not the env.

The paper's environment and cost stay the evaluation's (``gymnasium.make("QuadTrack-v0")`` with its
defaults). A training recipe may add, around the disturbance channel, in this order:

* :class:`FlightReward`: a reward that stays positive while the drone flies and is 0 on the failing step,
  so that ending an episode never pays better than flying on (with the paper's ``-c_user`` and gamma 0.99,
  crashing is cheaper than flying at more than 10 per step);
* :class:`DisturbanceRamp`: the adversary's force scaled from 0 up to its full bound over the first
  training steps, so that the user first learns to fly.

The env itself takes one more training-side option, ``model_randomisation`` (an ``env_kwargs`` entry, as
TD3-DR's training ``disturbance``): a new drone model drawn at every reset, within stated ranges
(:mod:`gym_quad_adv.model_randomisation`, its recommended ``CRAZYFLIE_RANGES``).

Neither wrapper changes what a policy needs at deployment: the observation and the action are the env's
own, so a model trained behind them is evaluated on the plain env as it is. The training env's failure
radius is the env's own ``max_position_error`` argument (the recipe uses 1 m: the drone is never useful
farther out, and short failing episodes give the critic the ends it must learn).
"""

from __future__ import annotations

import math
from typing import Any

import gymnasium as gym
import numpy as np
from stable_baselines3.common.vec_env import VecEnv, VecEnvWrapper
from stable_baselines3.common.vec_env.base_vec_env import VecEnvObs, VecEnvStepReturn

__all__ = ["SHAPES", "DisturbanceRamp", "FlightReward", "VecFlightReward", "flight_reward"]


def _finite(value: Any, name: str, minimum: float | None = 0.0) -> float:
    if isinstance(value, bool) or not isinstance(value, (int, float)) or not math.isfinite(value):
        raise ValueError(f"{name} must be a finite number, got {value!r}")
    if minimum is not None and value < minimum:
        raise ValueError(f"{name} must be >= {minimum}, got {value!r}")
    return float(value)


SHAPES = ("exp", "linear")


def flight_reward(running_cost: np.ndarray, failure: np.ndarray, bonus: float, shape: str) -> np.ndarray:
    """``r`` of a batch of steps: ``b + exp(-c^)`` or ``b - c^`` while flying, 0 where the step failed."""
    flying = bonus + (np.exp(-running_cost) if shape == "exp" else -running_cost)
    return np.where(failure, 0.0, flying)


class _FlightRewardTerms:
    """The arguments and the running cost of :class:`FlightReward`, shared with :class:`VecFlightReward`."""

    def _set_terms(self, bonus: float, cost_scale: float, position_weight: float, shape: str) -> None:
        if shape not in SHAPES:
            raise ValueError(f"shape must be one of {SHAPES}, got {shape!r}")
        self.bonus = _finite(bonus, "bonus")
        self.cost_scale = _finite(cost_scale, "cost_scale")
        self.position_weight = _finite(position_weight, "position_weight")
        self.shape = shape

    @property
    def terms(self) -> dict[str, Any]:
        """The wrapper's arguments, as its constructor takes them."""
        return dict(
            bonus=self.bonus,
            cost_scale=self.cost_scale,
            position_weight=self.position_weight,
            shape=self.shape,
        )

    def running_cost(self, user_cost: np.ndarray, position_error: np.ndarray) -> np.ndarray:
        """``c^ = s (c_user - c_tr) + k ||e_p||^2`` of a batch of steps.

        :param user_cost: ``c_user - c_tr`` of each step, shape ``(n,)``.
        :param position_error: ``e_p`` of each step in m, shape ``(n, 3)``.
        """
        squared_error = np.sum(position_error * position_error, axis=-1)
        return self.cost_scale * user_cost + self.position_weight * squared_error

    def batch_reward(
        self, user_cost: np.ndarray, position_error: np.ndarray, failure: np.ndarray
    ) -> np.ndarray:
        """The rewards of a batch of steps (the one computation of the single and the batched wrapper)."""
        return flight_reward(self.running_cost(user_cost, position_error), failure, self.bonus, self.shape)


class FlightReward(_FlightRewardTerms, gym.Wrapper):
    r"""A reward that is positive while flying and 0 on the failing step.

    With the running cost :math:`\hat c = s\,(c_\text{user} - c_\text{tr}) + k\,\lVert e_p\rVert^2`,

    .. math::

        r = \begin{cases}
            b + \exp(-\hat c) & \text{while flying, } \texttt{shape="exp"}\\
            b - \hat c & \text{while flying, } \texttt{shape="linear"}\\
            0 & \text{on the step that fails}
        \end{cases}

    ``c_user`` is the env's per-step cost (``info["cost_user"]``) and ``c_tr`` its failure penalty
    (``info["cost_penalty"]``), both read from ``info``.

    * ``"exp"`` (the recipe's): the reward lies in ``(b, b + 1]``, so flying always beats failing, and
      it is most sensitive where a good policy flies (its slope is -1 at zero cost). Near zero cost
      ``exp(-c) ~ 1 - c``: the shaping keeps the cost's scale ``s`` there.
    * ``"linear"``: the form of Learning to Fly in Seconds. Flying beats failing only while
      ``c^ < b``, and with a bonus large enough for that the critic's values are dominated by it.

    The robust algorithms' replay buffer adds the game's ``eta^2 ||w||^2`` to this reward, so the cost
    scale ``s`` scales the user's side of the game alone: train with ``eta * sqrt(s)`` to keep the paper's
    game ``c_user - eta^2 ||w||^2`` up to the factor ``s`` (the recipe trains at ``s = 2`` with the
    paper's eta = 10, the game of eta = 7.1).

    :class:`VecFlightReward` is the same reward on a batch of drones
    (:class:`~gym_quad_adv.vector_env.QuadTrackVecEnv`), computed by the same function.

    :param env: a ``QuadTrack-v0`` env (its ``info`` carries the cost terms and ``failure``).
    :param bonus: ``b``, the reward of surviving a step, whatever its cost.
    :param cost_scale: ``s``, the weight of the env's own per-step cost.
    :param position_weight: ``k``, an extra weight on the squared position error ``||e_p||^2`` (m^2).
    :param shape: ``"exp"`` or ``"linear"``.
    """

    def __init__(
        self,
        env: gym.Env,
        bonus: float = 0.5,
        cost_scale: float = 1.0,
        position_weight: float = 0.0,
        shape: str = "exp",
    ) -> None:
        gym.Wrapper.__init__(self, env)
        self._set_terms(bonus, cost_scale, position_weight, shape)

    def flight_reward(self, info: dict[str, Any]) -> float:
        """The reward of one step from its ``info`` (the cost terms, ``failure`` and both positions)."""
        error = np.asarray(info["target_position"], dtype=np.float64) - np.asarray(info["position"])
        user_cost = np.array([info["cost_user"] - info["cost_penalty"]])
        return float(self.batch_reward(user_cost, error[None], np.array([info["failure"]]))[0])

    def step(self, action: Any) -> tuple[Any, float, bool, bool, dict[str, Any]]:
        obs, _reward, terminated, truncated, info = self.env.step(action)
        return obs, self.flight_reward(info), terminated, truncated, info

    def batched(self, venv: VecEnv) -> VecFlightReward:
        """The same reward around a batch of drones (used by ``QuadTrackVecEnv.from_env_fns``)."""
        return VecFlightReward(venv, **self.terms)


class VecFlightReward(_FlightRewardTerms, VecEnvWrapper):
    """:class:`FlightReward` on :class:`~gym_quad_adv.vector_env.QuadTrackVecEnv`: the N drones' rewards in
    one call, from the batch's cost terms (``last_costs``) and position errors (``last_position_error``).

    The parameters are :class:`FlightReward`'s, with ``venv`` (a ``QuadTrackVecEnv``, possibly under
    ``VecMonitor``) in place of ``env``.
    """

    def __init__(
        self,
        venv: VecEnv,
        bonus: float = 0.5,
        cost_scale: float = 1.0,
        position_weight: float = 0.0,
        shape: str = "exp",
    ) -> None:
        if not hasattr(venv.unwrapped, "last_costs"):
            raise ValueError(
                f"VecFlightReward needs a QuadTrackVecEnv (it reads the batch's cost terms), got "
                f"{type(venv.unwrapped).__name__}; wrap a single QuadTrack-v0 env in FlightReward instead"
            )
        VecEnvWrapper.__init__(self, venv)
        self._set_terms(bonus, cost_scale, position_weight, shape)

    def reset(self) -> VecEnvObs:
        return self.venv.reset()

    def step_wait(self) -> VecEnvStepReturn:
        obs, _reward, dones, infos = self.venv.step_wait()
        batch = self.venv.unwrapped
        costs = batch.last_costs
        user_cost = costs["cost_user"] - costs["cost_penalty"]
        reward = self.batch_reward(user_cost, batch.last_position_error, costs["failure"])
        return obs, reward.astype(np.float32), dones, infos


class DisturbanceRamp(gym.Wrapper):
    r"""Scale an adversary's force ``w`` by ``k(t)``, ramped linearly from 0 to 1 over training steps.

    ``k(t) = clip((t - start) / length, 0, 1)`` with ``t`` the steps this wrapper has taken. It acts on
    joint actions ``[u, w]`` (those of a robust algorithm's adversary); a plain ``u`` passes untouched, so
    the env's own disturbance model is never scaled. The channel reports the force it applied in
    ``info["disturbance"]``, and the robust algorithms store that one, so their critics learn on the
    forces that really acted.

    Why one would: against a fresh critic the adversary runs to its bound at once, pushes the drone out
    of the training ball within a second, and the user never sees a long flight. The catch: the critics
    only see the scaled forces, while the adversary's own update asks them about the unscaled ``mu(x)``,
    where they have no data. In the learning-to-fly exploration (docs/guide/learning_to_fly.md, runs F
    and H to J) it did worse than no schedule at all; it is kept as a named option, not in the recipe.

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
