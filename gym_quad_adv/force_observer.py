r"""An estimate of the external force from what the drone measures: a disturbance observer.

A stateless policy sees 63 ms of frames and no motor command, so it cannot tell a persistent push from
its own manoeuvre. Adaptive learned controllers give the policy an estimate of the force instead. The
estimate here needs only what a Crazyflie measures or commands: its velocity and attitude (the state
estimator) and the motor speeds it commanded.

Over one control step of ``dt`` the model of :mod:`gym_quad_adv.physics.base` gives

.. math::

    m \frac{v_{k+1} - v_k}{dt} = \bar R \left(f_\text{rotor}(u_k)
        + f_\text{drag}(u_k, \bar R^\top \bar v) + w\right) - m g e_z,

so the force the rotors and the drag do not explain is

.. math::

    \tilde w_k = \bar R^\top \left(m \frac{v_{k+1} - v_k}{dt} + m g e_z\right)
        - f_\text{rotor}(u_k) - f_\text{drag}(u_k, \bar R^\top \bar v),

with :math:`\bar R` the attitude half way through the step (the normalised sum of the two quaternions,
which is their slerp midpoint) and :math:`\bar v` the mean velocity. It is exact while the attitude
holds still; the rotation within a step makes it approximate. The observation is its first-order
low-pass, :math:`\hat w_k = \hat w_{k-1} + a (\tilde w_k - \hat w_{k-1})` with
:math:`a = dt / (\tau + dt)` and :math:`\hat w_0 = 0`: a persistent force shows, an i.i.d. one averages out.
The policy reads it as an acceleration, :math:`\hat w / m` in m/s² (0.1 N is 3.7 m/s² on the 27 g
Crazyflie), so that it is of the order of the other observations.

:class:`ForceObserver` holds the estimate for a batch of drones; ``QuadTrack-v0`` (``observe_force=True``,
through :class:`ForceObservation`) and :class:`~gym_quad_adv.vector_env.QuadTrackVecEnv` share it. The
estimate comes first in the observation: ``[w_hat, frame_1, ..., frame_k]``, ``3 + 13 k`` values, so that
the newest frame stays last and a policy of plain frames reads its part from the end.

| index | observation | unit |
| --- | --- | --- |
| 0-2 | ``w_hat / m``, the estimated force per unit mass (body frame) | m/s² |
| 3- | the ``k`` stacked frames ``[e_p, e_v, q, omega]`` of ``QuadTrack-v0`` | |
"""

from __future__ import annotations

import math
from typing import Any

import gymnasium as gym
import numpy as np
from gymnasium import spaces

from gym_quad_adv.crazyflie import CF2X, CrazyflieParams, rotor_drag, rotor_wrench
from gym_quad_adv.physics.base import QUATERNION, STATE_DIM, VELOCITY, quat_to_matrix
from gym_quad_adv.quad_track import action_to_rpm

__all__ = [
    "DEFAULT_TIME_CONSTANT",
    "FORCE_DIM",
    "ForceObservation",
    "ForceObserver",
    "force_residual",
    "reads_force",
]

#: components of the estimate at the front of the observation (the body-frame force, N)
FORCE_DIM = 3
#: the low-pass filter's time constant (s): 0.1 s, about 5 control steps
DEFAULT_TIME_CONSTANT = 0.1


def reads_force(width: int) -> bool:
    """Whether a flat observation of ``width`` values is ``[w_hat, frames]`` (``3 + 13 k``)."""
    return width % STATE_DIM == FORCE_DIM


def force_residual(
    state_before: np.ndarray,
    state_after: np.ndarray,
    rpm: np.ndarray,
    dt: float,
    params: CrazyflieParams = CF2X,
    drag: bool = True,
) -> np.ndarray:
    """The body-frame force (N) that the rotors and the drag do not explain over one step (module docstring).

    :param state_before: the states ``[p, v, q, omega]`` at the step's start, shape ``(..., 13)``.
    :param state_after: the states at its end.
    :param rpm: the motor speeds applied during the step, shape ``(..., 4)``.
    :param dt: the step's duration (s).
    """
    before, after = np.asarray(state_before, dtype=np.float64), np.asarray(state_after, dtype=np.float64)
    q0, q1 = before[..., QUATERNION], after[..., QUATERNION]
    q1 = np.where(np.sum(q0 * q1, axis=-1, keepdims=True) < 0, -q1, q1)  # the same hemisphere
    midpoint = (q0 + q1) / np.linalg.norm(q0 + q1, axis=-1, keepdims=True)
    rotation = quat_to_matrix(midpoint)  # body to world
    specific = params.mass * (after[..., VELOCITY] - before[..., VELOCITY]) / dt
    specific[..., 2] += params.mass * params.gravity
    explained, _ = rotor_wrench(rpm, params)
    if drag:
        mean_velocity = 0.5 * (before[..., VELOCITY] + after[..., VELOCITY])
        velocity_body = np.einsum("...ji,...j->...i", rotation, mean_velocity)
        explained = explained + rotor_drag(rpm, velocity_body, params)
    return np.einsum("...ji,...j->...i", rotation, specific) - explained


class ForceObserver:
    """The low-pass estimate ``w_hat`` (N, body frame) of ``num_drones`` drones (the module docstring).

    :param num_drones: the batch.
    :param dt: the control step (s).
    :param time_constant: the filter's ``tau`` (s); 0 gives the raw residual.
    :param params: the model's parameters: the nominal drone, as a controller on board would know it.
    :param drag: whether the model explains the rotor drag.
    """

    def __init__(
        self,
        num_drones: int,
        dt: float,
        time_constant: float = DEFAULT_TIME_CONSTANT,
        params: CrazyflieParams = CF2X,
        drag: bool = True,
    ) -> None:
        if not (math.isfinite(time_constant) and time_constant >= 0):
            raise ValueError(
                f"force_time_constant must be a finite number of seconds >= 0, got {time_constant!r}"
            )
        self.dt, self.params, self.drag = float(dt), params, bool(drag)
        self.gain = self.dt / (float(time_constant) + self.dt)
        self.estimate = np.zeros((int(num_drones), FORCE_DIM))

    def reset(self, index: Any = None) -> None:
        """Forget the estimate of the drones in ``index`` (all by default): episodes start at 0."""
        self.estimate[slice(None) if index is None else index] = 0.0

    def observation(self, index: Any = None) -> np.ndarray:
        """What the policy reads: ``w_hat / m`` (m/s², body frame) of the drones in ``index``, float32."""
        estimate = self.estimate[slice(None) if index is None else index]
        return (estimate / self.params.mass).astype(np.float32)

    def update(self, state_before: np.ndarray, state_after: np.ndarray, rpm: np.ndarray) -> np.ndarray:
        """Take one step's measurements (shapes ``(N, 13)``, ``(N, 13)``, ``(N, 4)``); return ``w_hat``."""
        residual = force_residual(state_before, state_after, rpm, self.dt, self.params, self.drag)
        self.estimate += self.gain * (residual - self.estimate)
        return self.estimate


class ForceObservation(gym.Wrapper):
    """Put the estimated force in front of a ``QuadTrackEnv`` observation: ``[w_hat, obs]``.

    ``gymnasium.make("QuadTrack-v0", observe_force=True)`` wraps the frame stack in it (inside the
    disturbance channel, whose ``w`` it estimates). It reads the drone's state before and after each step
    and the commanded motor speeds; ``info["force_estimate"]`` holds ``w_hat`` in N.

    :param env: the (frame-stacked) ``QuadTrackEnv``.
    :param time_constant: the filter's ``tau`` (s).
    """

    def __init__(self, env: gym.Env, time_constant: float = DEFAULT_TIME_CONSTANT) -> None:
        super().__init__(env)
        base = env.unwrapped
        self._observer = ForceObserver(1, base.dt, time_constant, base.params, base.backend.drag)
        space = env.observation_space
        if not isinstance(space, spaces.Box) or len(space.shape) != 1:
            raise ValueError(f"ForceObservation needs a 1-D Box observation space, got {space}")
        self.observation_space = spaces.Box(
            np.concatenate([np.full(FORCE_DIM, -np.inf), space.low]).astype(space.dtype),
            np.concatenate([np.full(FORCE_DIM, np.inf), space.high]).astype(space.dtype),
            dtype=space.dtype,
        )

    def _with_estimate(self, observation: np.ndarray) -> np.ndarray:
        return np.concatenate([self._observer.observation(0), observation])

    def reset(
        self, *, seed: int | None = None, options: dict[str, Any] | None = None
    ) -> tuple[np.ndarray, dict[str, Any]]:
        observation, info = self.env.reset(seed=seed, options=options)
        self._observer.reset()
        return self._with_estimate(observation), info

    def step(self, action: np.ndarray) -> tuple[np.ndarray, float, bool, bool, dict[str, Any]]:
        before = self.env.unwrapped.state
        observation, reward, terminated, truncated, info = self.env.step(action)
        rpm = action_to_rpm(np.asarray(action, dtype=np.float64))  # clipped to [0, MAX_RPM] as the env does
        after = self.env.unwrapped.state
        info["force_estimate"] = self._observer.update(before[None], after[None], rpm[None])[0].copy()
        return self._with_estimate(observation), reward, terminated, truncated, info
