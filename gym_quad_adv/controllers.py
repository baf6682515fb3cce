r"""A classical cascaded controller for ``QuadTrack-v0``: geometric position and attitude loops.

It flies from the observation alone (the newest 13-vector frame ``[e_p, e_v, q, omega]``), so it needs no
access to the simulator, and it offers Stable-Baselines3's ``predict`` so the evaluation can treat it
like a trained policy.

Outer loop (position, world frame):

.. math::

    a_\text{des} = K_p\,e_p + K_d\,e_v + g\,e_z, \qquad F_\text{des} = m\,a_\text{des},

with the horizontal part of ``a_des`` limited so the commanded tilt stays below ``max_tilt``. Inner loop
(attitude on SO(3), after Lee, Leok and McClamroch, *Geometric tracking control of a quadrotor UAV on
SE(3)*, 2010): the desired body z axis is ``b3d = F_des / |F_des|``, the desired heading is yaw 0, and

.. math::

    T = F_\text{des}\cdot R e_z, \qquad
    e_R = \tfrac12 (R_d^\top R - R^\top R_d)^\vee, \qquad
    \tau = J\,(-K_R\,e_R - K_\omega\,\omega) + \omega \times J\omega .

The wrench ``[T, tau]`` goes through the inverse of the rotor map of
:func:`gym_quad_adv.crazyflie.rotor_wrench` (motor speeds squared clipped to ``[0, MAX_RPM^2]``) and
back to a normalized action with :func:`gym_quad_adv.quad_track.rpm_to_action`. There is no integral
term: the controller is stateless, like the policies it is compared with.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from gymnasium import spaces

from gym_quad_adv.crazyflie import CF2X, MAX_RPM, CrazyflieParams, rotor_wrench
from gym_quad_adv.force_observer import FORCE_DIM, reads_force
from gym_quad_adv.physics.base import STATE_DIM, quat_to_matrix
from gym_quad_adv.quad_track import rpm_to_action

__all__ = ["CascadedController", "ControllerGains", "DisturbanceObserverController"]


@dataclass(frozen=True)
class ControllerGains:
    """Gains of :class:`CascadedController` (tuned on the nominal ``traj1`` and ``traj2``).

    The defaults assume motors that follow their commands at once (``QuadTrack-v0``'s default);
    :meth:`for_rotor_lag` is the set for the env's ``rotor_time_constants`` (a real Crazyflie's motors).

    :param kp_xy: horizontal position gain ``K_p`` (1/s^2).
    :param kp_z: vertical position gain (1/s^2).
    :param kd_xy: horizontal velocity gain ``K_d`` (1/s).
    :param kd_z: vertical velocity gain (1/s).
    :param k_attitude: attitude gain ``K_R`` (1/s^2, scaled by the inertia ``J``).
    :param k_rate: body-rate gain ``K_omega`` (1/s, scaled by ``J``).
    :param k_attitude_yaw: ``K_R`` for yaw (1/s^2).
    :param k_rate_yaw: ``K_omega`` for yaw (1/s).
    :param max_tilt: largest commanded tilt (rad).
    """

    kp_xy: float = 25.0
    kp_z: float = 25.0
    kd_xy: float = 9.0
    kd_z: float = 9.0
    k_attitude: float = 900.0
    k_rate: float = 55.0
    k_attitude_yaw: float = 100.0
    k_rate_yaw: float = 15.0
    max_tilt: float = 0.8

    @classmethod
    def for_rotor_lag(cls) -> ControllerGains:
        """The second gain set: for rotors that lag their commands, such as Learning to Fly's Crazyflie.

        The default gains (attitude loop near 30 rad/s) assume a motor reaches its commanded speed at
        once; with ``rotor_time_constants=(0.055, 0.249)`` (55 ms rising, 249 ms falling, Learning to
        Fly's identified motors) they crash within half a second. These are a third as fast (attitude
        ``K_R = 150``, ``K_omega = 40``: about 12 rad/s, damped; position ``K_p = K_d = 7``), found by a
        grid search on Traj (1) under +-0.2 N forces with that lag. Measured over 50 episodes a cell
        (``QuadTrackVecEnv``, seeds 0 to 49), total ``c_user`` per 10 s episode, no failure in any cell:

        ===========================  ==================  ==============  ==================  ==============
        rotor lag (rise, fall)       traj1, nominal      traj1, +-0.2 N  traj2, nominal      traj2, +-0.2 N
        ===========================  ==================  ==============  ==================  ==============
        (0.055, 0.249)               29.9                391             45.3                418
        none                         29.2                289             45.0                312
        (0.1, 0.3)                   71.6                596             89.5                614
        ===========================  ==================  ==============  ==================  ==============

        The default gains, on the same episodes: without a lag 10.1, 108, 13.4, 113; with the
        (0.055, 0.249) lag every episode fails, the first after 0.19 s. So without a lag the default set
        stays the better one.
        """
        return cls(
            kp_xy=7.0,
            kp_z=7.0,
            kd_xy=7.0,
            kd_z=7.0,
            k_attitude=150.0,
            k_rate=40.0,
            k_attitude_yaw=40.0,
            k_rate_yaw=20.0,
            max_tilt=0.8,
        )


class CascadedController:
    """Position and attitude loops on the observation, with Stable-Baselines3's ``predict`` interface.

    :param gains: the loop gains (:class:`ControllerGains`).
    :param params: the drone model the controller assumes (the nominal Crazyflie by default).

    ``predict`` accepts one observation of shape ``(13 k,)`` (``k`` stacked frames, the newest last) or a
    batch ``(n, 13 k)``, and returns actions of shape ``(4,)`` or ``(n, 4)`` in ``[-1, 1]``.
    """

    def __init__(self, gains: ControllerGains | None = None, params: CrazyflieParams = CF2X) -> None:
        self.gains = gains or ControllerGains()
        self.params = params
        unit = np.eye(4)  # rotor_wrench is linear in rpm^2: read its matrix off unit inputs
        force, torque = rotor_wrench(unit, params)
        mixer = np.stack([force[:, 2], torque[:, 0], torque[:, 1], torque[:, 2]])  # [T, tau] = mixer @ rpm^2
        self._unmix = np.linalg.inv(mixer)
        self._inertia = np.asarray(params.inertia, dtype=np.float64)

    def predict(
        self,
        observation: np.ndarray,
        state: object = None,
        episode_start: np.ndarray | None = None,
        deterministic: bool = True,
    ) -> tuple[np.ndarray, None]:
        """The action(s) for ``observation``; ``state``, ``episode_start``, ``deterministic`` are ignored."""
        obs = self._checked(observation)
        action = self._act(*self._split(np.atleast_2d(obs)))
        return (action[0] if obs.ndim == 1 else action), None

    __call__ = predict

    def commanded_acceleration(self, observation: np.ndarray) -> np.ndarray:
        """The outer loop's ``a_des`` (world frame, m/s², after the limits) for ``observation``.

        The acceleration whose ``m a_des`` the inner loop turns into thrust and attitude; shape ``(3,)`` or
        ``(n, 3)`` as the observation is one or a batch.
        """
        obs = self._checked(observation)
        acc = self._acceleration(*self._split(np.atleast_2d(obs)))
        return acc[0] if obs.ndim == 1 else acc

    def _checked(self, observation: np.ndarray) -> np.ndarray:
        obs = np.asarray(observation, dtype=np.float64)
        # k stacked frames, behind the force estimate of observe_force (3 + 13 k values), which it ignores
        width = obs.shape[-1] if obs.ndim else 0
        if obs.ndim not in (1, 2) or width % STATE_DIM not in (0, FORCE_DIM) or width < STATE_DIM:
            raise ValueError(
                "observation must have shape (13 k,) or (n, 13 k) (k stacked frames), or 3 + 13 k values "
                f"with the force estimate in front, got {obs.shape}"
            )
        if not np.all(np.isfinite(obs)):
            raise ValueError("observation contains NaN or infinite values")
        return obs

    def _split(self, obs: np.ndarray) -> tuple[np.ndarray, np.ndarray | None]:
        """``(newest frame, world-frame acceleration to cancel or None)`` of a batch of observations."""
        return obs[:, -STATE_DIM:], None

    def _act(self, x: np.ndarray, cancel: np.ndarray | None = None) -> np.ndarray:
        return self._attitude_loop(x, self._acceleration(x, cancel))

    def _acceleration(self, x: np.ndarray, cancel: np.ndarray | None = None) -> np.ndarray:
        """The outer loop: ``a_des`` minus ``cancel`` (world frame, m/s²), then the limits."""
        g, p = self.gains, self.params
        e_p, e_v = x[:, 0:3], x[:, 3:6]
        acc = np.empty_like(e_p)
        acc[:, :2] = g.kp_xy * e_p[:, :2] + g.kd_xy * e_v[:, :2]
        acc[:, 2] = g.kp_z * e_p[:, 2] + g.kd_z * e_v[:, 2] + p.gravity
        if cancel is not None:
            acc -= cancel
        acc[:, 2] = np.maximum(acc[:, 2], 0.2 * p.gravity)
        horizontal = np.linalg.norm(acc[:, :2], axis=1)
        limit = acc[:, 2] * np.tan(g.max_tilt)
        acc[:, :2] *= np.minimum(1.0, limit / np.maximum(horizontal, 1e-9))[:, None]
        return acc

    def _attitude_loop(self, x: np.ndarray, acc: np.ndarray) -> np.ndarray:
        """The inner loop and the rotor map: ``F = m a_des`` to a normalized action."""
        g, p = self.gains, self.params
        q, omega = x[:, 6:10], x[:, 10:13]
        q = q / np.linalg.norm(q, axis=1, keepdims=True)
        force = p.mass * acc

        # inner loop: attitude error on SO(3) towards b3d = F/|F| with yaw 0
        rotation = quat_to_matrix(q)
        b3 = rotation[:, :, 2]
        thrust = np.sum(force * b3, axis=1)
        b3d = force / np.linalg.norm(force, axis=1, keepdims=True)
        b2d = np.cross(b3d, np.array([1.0, 0.0, 0.0]))
        b2d /= np.linalg.norm(b2d, axis=1, keepdims=True)
        b1d = np.cross(b2d, b3d)
        rotation_d = np.stack([b1d, b2d, b3d], axis=2)
        error_matrix = np.einsum("nji,njk->nik", rotation_d, rotation)  # R_d^T R
        skew = 0.5 * (error_matrix - np.transpose(error_matrix, (0, 2, 1)))
        e_r = np.stack([skew[:, 2, 1], skew[:, 0, 2], skew[:, 1, 0]], axis=1)
        k_att = np.array([g.k_attitude, g.k_attitude, g.k_attitude_yaw])
        k_rate = np.array([g.k_rate, g.k_rate, g.k_rate_yaw])
        torque = self._inertia * (-k_att * e_r - k_rate * omega) + np.cross(omega, self._inertia * omega)

        wrench = np.concatenate([np.maximum(thrust, 0.0)[:, None], torque], axis=1)
        rpm_sq = np.clip(wrench @ self._unmix.T, 0.0, MAX_RPM**2)
        return rpm_to_action(np.sqrt(rpm_sq)).astype(np.float32)


class DisturbanceObserverController(CascadedController):
    r"""The cascaded controller with the disturbance observer's estimate fed forward (a DOB controller).

    :mod:`gym_quad_adv.force_observer` estimates the external force :math:`\hat w` (body frame, N) from the
    velocity, the attitude and the commanded motor speeds, low-passed with :math:`\tau = 0.1` s; the
    observation of ``observe_force=True`` holds :math:`\hat w / m` (m/s²) in front of the frames. This
    controller rotates it to the world frame with the newest frame's attitude :math:`R` and subtracts it
    from the outer loop's acceleration, before the limits, so that the rotors cancel the push:

    .. math::

        a_\text{des} = K_p\,e_p + K_d\,e_v + g\,e_z - R\,\frac{\hat w}{m},
        \qquad F_\text{des} = m\,a_\text{des},

    and the inner loop is :class:`CascadedController`'s. With :math:`\hat w = 0` its action is the plain
    controller's, bit for bit. With a push that holds, the estimate converges to it and the drone's
    acceleration is :math:`a_\text{des}` again: the steady offset :math:`R w / (m K_p)` of the stateless
    controller (0.15 m for 0.1 N) goes. It adds no integrator on the tracking error: its one state is the
    observer's first-order filter.

    **Why it reads the estimate from the observation.** A controller that ran its own observer would
    need the drone's velocity :math:`v_k`, and the observation holds :math:`e_v = v_\text{target} - v`:
    the target's acceleration, which the observation does not carry, would be read as a force. The env's
    ``observe_force=True`` runs the observer on the simulator's state, as the state estimator on board
    would (:class:`~gym_quad_adv.force_observer.ForceObservation`, and
    :class:`~gym_quad_adv.vector_env.QuadTrackVecEnv` for the batched evaluation). The controller's
    ``observation_space`` (``3 + 13`` values) says that it reads the estimate, so
    :func:`~sb3_robust.evaluation.protocol.make_env_for` makes the evaluation's env with
    ``observe_force=True`` and every other policy of the comparison reads the same episodes' frames
    without it: the estimate is only an observation, the forces and the flight are the same. The policy
    spec is ``controller_dob`` (``python -m sb3_robust.benchmark controller controller_dob``).

    **Measured** (the evaluation guide's section "The observer-fed controller", ``docs/guide/evaluation.md``,
    holds both tables in full): mean cost on Traj (1) / Traj (2), no episode failing, from

    * ``python -m sb3_robust.evaluation.wind controller controller_dob --bound 0.1 --episodes 10
      --out runs/dob_wind`` (the flown mean cost, 10 episodes a cell) and
    * ``python -m sb3_robust.benchmark controller controller_dob --episodes 100 --studies nominal
      --out runs/dob_protocol --no-progress`` (100 episodes a cell).

    ========================  ==================  ====================  =======
    forces                    the controller      this controller       ratio
    ========================  ==================  ====================  =======
    none (nominal)            11.31 / 14.61       11.30 / 14.60         1.00
    constant, 0.1 N           187 / 191           69.3 / 73.0           0.38
    gusts 0.5 s, 0.1 N        194 / 201           117 / 121             0.61
    gusts 2 s, 0.1 N          171 / 175           75.9 / 81.4           0.45
    sine 0.2 Hz, 0.1 N        259 / 262           97.8 / 103            0.38
    sine 1 Hz, 0.1 N          363 / 367           377 / 383             1.04
    sine 2 Hz, 0.1 N          216 / 219           313 / 316             1.44
    i.i.d., 0.1 N             35.5 / 39.3         41.1 / 44.8           1.15
    i.i.d., 0.2 N (paper's)   108.5 / 111.9       129.1 / 132.7         1.19
    ========================  ==================  ====================  =======

    It pays where the force persists, and costs where the force changes within the filter's time (the
    estimate lags it by :math:`\tau` and a step).

    ``predict`` accepts ``3 + 13 k`` values (the estimate in front of ``k`` stacked frames) or a batch of
    them; a plain frame stack raises ``ValueError`` naming ``observe_force=True``.

    :param gains: the loop gains (:class:`ControllerGains`).
    :param params: the drone model the controller assumes; its mass turns the estimate into a force.
    """

    def __init__(self, gains: ControllerGains | None = None, params: CrazyflieParams = CF2X) -> None:
        super().__init__(gains, params)
        width = FORCE_DIM + STATE_DIM  # the estimate and one frame: make_env_for reads the width
        self.observation_space = spaces.Box(-np.inf, np.inf, (width,), dtype=np.float32)

    def _checked(self, observation: np.ndarray) -> np.ndarray:
        obs = super()._checked(observation)
        if not reads_force(obs.shape[-1]):
            raise ValueError(
                f"DisturbanceObserverController reads the force estimate in front of the frames (3 + 13 k "
                f"values), got {obs.shape[-1]} values of frames alone: make the env with "
                "gymnasium.make('QuadTrack-v0', observe_force=True)"
            )
        return obs

    def _split(self, obs: np.ndarray) -> tuple[np.ndarray, np.ndarray | None]:
        x = obs[:, -STATE_DIM:]
        q = x[:, 6:10] / np.linalg.norm(x[:, 6:10], axis=1, keepdims=True)
        per_mass = obs[:, :FORCE_DIM]  # w_hat / m, body frame (m/s^2)
        return x, np.einsum("nij,nj->ni", quat_to_matrix(q), per_mass)  # R w_hat / m, world frame
