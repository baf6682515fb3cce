r"""A replay buffer for two-player games: it stores the joint action ``[u, w]`` and forms the game cost.

What is stored, per transition (SB3's layout, one row per step and env):

* ``actions``: the joint action ``[u, w]``, both normalized to ``[-1, 1]`` (``u`` by the user's
  ``action_space``, ``w`` by the channel's ``disturbance_space``). The ``w`` part is the disturbance the
  env *applied* (``info["disturbance"]``, contract item 4), not merely the one requested;
* ``rewards``: the env's original reward, the user's alone, :math:`r = -c_\text{user}`
  (under ``VecNormalize`` SB3 passes the unnormalized reward, as for any off-policy algorithm).

At sample time the buffer forms the game cost in physical units and only then applies ``VecNormalize``'s
reward scaling to the whole of it:

.. math::

    r_\text{game} = r + \eta^2 \lVert w\rVert^2 \;(\text{w in newtons}),\qquad
    c = -\operatorname{normalize}(r_\text{game})
      = -\operatorname{clip}\!\big(r_\text{game} / \sqrt{\sigma^2_R + \epsilon},\ \pm\text{clip\_reward}\big).

A sample's ``rewards`` is :math:`-c`, SB3's field with SB3's sign (the algorithms that learn a cost negate
it). So both terms of :math:`c = c_\text{user} - \eta^2\lVert w\rVert^2` get the same positive factor
:math:`1/\sqrt{\sigma^2_R+\epsilon}`, a rescaling of the cost that leaves the game's saddle point unchanged.
Scaling the user's reward alone and adding the unscaled :math:`\eta^2\lVert w\rVert^2` would instead change
the effective :math:`\eta` by that factor, and with it the game. The clip applies to the sum: raise
``clip_reward`` when the :math:`\eta` term is large. Without ``VecNormalize`` the cost is the physical one.

``eta`` is an attribute the algorithm owns and keeps in sync (``eta = 0`` gives the user's cost alone, for
baselines that do not penalize ``w``).
"""

from __future__ import annotations

from typing import Any, NamedTuple

import numpy as np
import torch as th
from gymnasium import spaces
from stable_baselines3.common.buffers import ReplayBuffer
from stable_baselines3.common.vec_env import VecNormalize

from sb3_robust.common.channel import check_disturbance_space, joint_action_space

__all__ = ["GameReplayBuffer", "GameReplayBufferSamples", "check_eta", "scale_to_unit", "unscale_from_unit"]

#: the largest game cost the critics can hold: the buffer hands them float32 rewards
_FLOAT32_MAX = float(np.finfo(np.float32).max)


def check_eta(
    value: Any,
    name: str = "eta",
    *,
    zero_allowed: bool = False,
    disturbance_space: spaces.Box | None = None,
) -> float:
    r"""Return ``value`` as a float if it is a usable attenuation level; raise ``ValueError`` naming ``name``.

    Usable means a real number, ``> 0`` (``>= 0`` with ``zero_allowed``), finite, and finite in use: the
    game cost takes :math:`\eta^2` (a Python float's square raises ``OverflowError`` past about
    ``1.3e154``), and with ``disturbance_space`` the penalty :math:`\eta^2\lVert w\rVert^2` at the box's
    corner must fit the float32 rewards the critics learn from (past it the reward is ``inf``, and the
    run would stop later as a "diverged" training, blaming the learning rates for a bad input).
    """
    if isinstance(value, bool) or not isinstance(value, (int, float, np.integer, np.floating)):
        raise ValueError(f"{name} must be a finite number, got {value!r}")
    if not np.isfinite(value):
        raise ValueError(f"{name} must be a finite number, got {value!r}")
    if value < 0 or (value == 0 and not zero_allowed):
        bound = ">= 0" if zero_allowed else "> 0"
        raise ValueError(f"{name}={value!r} must be a finite number {bound}")
    value = float(value)
    # numpy's float64 arithmetic, not Python's ** on floats (which raises OverflowError): inf is the answer
    with np.errstate(over="ignore"):
        square = np.float64(value) * np.float64(value)
    if not np.isfinite(square):
        raise ValueError(
            f"{name}={value!r} is too large: its square overflows (inf), so the game cost "
            "c_user - eta^2 ||w||^2 cannot be formed; pass a finite number whose square is finite too "
            "(the paper: 10)"
        )
    if disturbance_space is not None:
        with np.errstate(over="ignore"):
            corner = np.maximum(
                np.square(disturbance_space.low, dtype=np.float64),
                np.square(disturbance_space.high, dtype=np.float64),
            )
            penalty = square * np.sum(corner)
        if not penalty <= _FLOAT32_MAX:
            raise ValueError(
                f"{name}={value!r} is too large for the disturbance box {disturbance_space}: "
                f"eta^2 ||w||^2 at its corner ({penalty:.3g}) overflows the float32 rewards the critics "
                f"learn from (at most {_FLOAT32_MAX:.3g}); lower it (the paper: 10) or the disturbance bound"
            )
    return value


# SB3's BasePolicy.scale_action and unscale_action on a Box, for the buffer, which has no policy: SB3 builds
# a replay buffer from the spaces alone and saves it apart from the model (save_replay_buffer), so it
# cannot call the adversary's. The algorithms call the adversary's own (ChannelTD3._joint_action); the
# formulas are SB3's, in its order of operations, so both give the same bits.
def scale_to_unit(value: np.ndarray, space: spaces.Box) -> np.ndarray:
    """Map ``[low, high]`` to ``[-1, 1]`` (as SB3's ``BasePolicy.scale_action``)."""
    low, high = space.low, space.high
    return 2.0 * ((value - low) / (high - low)) - 1.0


def unscale_from_unit(value: np.ndarray, space: spaces.Box) -> np.ndarray:
    """Map ``[-1, 1]`` back to ``[low, high]`` (as SB3's ``BasePolicy.unscale_action``)."""
    low, high = space.low, space.high
    return low + (0.5 * (value + 1.0) * (high - low))


class GameReplayBufferSamples(NamedTuple):
    """A mini-batch: SB3's ``ReplayBufferSamples`` fields, with the game reward and the disturbance.

    ``actions`` is the normalized joint ``[u, w]`` (the critic's input).
    """

    observations: th.Tensor
    actions: th.Tensor
    next_observations: th.Tensor
    dones: th.Tensor
    #: the game reward ``-c = -(c_user - eta^2 ||w||^2)``, after VecNormalize's reward scaling if any
    rewards: th.Tensor
    #: the applied disturbance ``w`` in physical units (for logging and for algorithms that need it)
    disturbances: th.Tensor


class GameReplayBuffer(ReplayBuffer):
    """SB3's :class:`~stable_baselines3.common.buffers.ReplayBuffer` for ``[u, w]`` and the game cost.

    :param buffer_size: maximum number of transitions (over all envs).
    :param observation_space: observation space.
    :param action_space: the user's action space (``u``).
    :param disturbance_space: the channel's ``disturbance_space`` (``w``, physical units).
    :param device: PyTorch device of the sampled tensors.
    :param n_envs: number of parallel environments.
    :param optimize_memory_usage: SB3's memory-saving layout (next observations not stored twice).
    :param handle_timeout_termination: treat ``TimeLimit`` truncation as non-terminal (bootstrap).
    :param eta: the attenuation level of the game cost, ``eta >= 0``.
    """

    def __init__(
        self,
        buffer_size: int,
        observation_space: spaces.Space,
        action_space: spaces.Box,
        device: th.device | str = "auto",
        n_envs: int = 1,
        optimize_memory_usage: bool = False,
        handle_timeout_termination: bool = True,
        disturbance_space: spaces.Box | None = None,
        eta: float = 0.0,
    ) -> None:
        if disturbance_space is None:
            raise ValueError("GameReplayBuffer needs disturbance_space (the channel's Box of w)")
        if isinstance(observation_space, spaces.Dict):
            raise ValueError(
                "GameReplayBuffer does not support Dict observation spaces; flatten the observation"
            )
        if not isinstance(action_space, spaces.Box):
            raise ValueError(f"GameReplayBuffer needs a Box user action space, got {action_space}")
        self.user_action_space = action_space
        self.disturbance_space = check_disturbance_space(disturbance_space, source="GameReplayBuffer")
        self.user_dim = int(np.prod(action_space.shape))
        self.eta = eta
        super().__init__(
            buffer_size,
            observation_space,
            joint_action_space(action_space, self.disturbance_space),
            device=device,
            n_envs=n_envs,
            optimize_memory_usage=optimize_memory_usage,
            handle_timeout_termination=handle_timeout_termination,
        )

    @property
    def eta(self) -> float:
        return self._eta

    @eta.setter
    def eta(self, value: float) -> None:
        # checked on every change (EtaSchedule sets it as training goes): a game cost that overflows is
        # named here, not met as an inf reward in the critics' loss
        self._eta = check_eta(value, zero_allowed=True, disturbance_space=self.disturbance_space)

    def add(
        self,
        obs: np.ndarray,
        next_obs: np.ndarray,
        action: np.ndarray,
        reward: np.ndarray,
        done: np.ndarray,
        infos: list[dict[str, Any]],
    ) -> None:
        """Store a step; ``action`` is the normalized joint ``[u, w]`` of shape ``(n_envs, m + d)``."""
        action = np.array(action, dtype=np.float32).reshape((self.n_envs, self.action_dim))
        # Store the w the env applied (contract item 4): it differs from the request only if the env clipped.
        for i, info in enumerate(infos):
            applied = info.get("disturbance")
            if applied is not None:
                action[i, self.user_dim :] = scale_to_unit(
                    np.asarray(applied, dtype=np.float32).reshape(-1), self.disturbance_space
                )
        super().add(obs, next_obs, action, reward, done, infos)

    def game_reward(self, user_reward: np.ndarray, disturbance: np.ndarray) -> np.ndarray:
        """``r + eta^2 ||w||^2`` in physical units: the negated game cost, before any normalization."""
        return user_reward + self.eta**2 * np.sum(np.square(disturbance), axis=-1, keepdims=True)

    def _get_samples(
        self, batch_inds: np.ndarray, env: VecNormalize | None = None
    ) -> GameReplayBufferSamples:  # type: ignore[override]
        env_indices = np.random.randint(0, high=self.n_envs, size=(len(batch_inds),))
        if self.optimize_memory_usage:
            next_obs = self.observations[(batch_inds + 1) % self.buffer_size, env_indices, :]
        else:
            next_obs = self.next_observations[batch_inds, env_indices, :]
        actions = self.actions[batch_inds, env_indices, :]
        w = unscale_from_unit(actions[:, self.user_dim :], self.disturbance_space).astype(np.float32)
        reward = self.game_reward(self.rewards[batch_inds, env_indices].reshape(-1, 1), w)
        data = (
            self._normalize_obs(self.observations[batch_inds, env_indices, :], env),
            actions,
            self._normalize_obs(next_obs, env),
            # Only terminations end the bootstrap, not TimeLimit truncations
            (self.dones[batch_inds, env_indices] * (1 - self.timeouts[batch_inds, env_indices])).reshape(
                -1, 1
            ),
            # Scale the whole game reward, eta term included (see the module docstring)
            self._normalize_reward(reward.astype(np.float32), env),
            w,
        )
        # Every array above is new (fancy indexing or arithmetic): wrap it instead of copying it again
        return GameReplayBufferSamples(*(self.to_torch(array, copy=False) for array in data))
