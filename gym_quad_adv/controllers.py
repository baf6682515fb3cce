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

from gym_quad_adv.crazyflie import CF2X, MAX_RPM, CrazyflieParams, rotor_wrench
from gym_quad_adv.force_observer import FORCE_DIM
from gym_quad_adv.physics.base import STATE_DIM, quat_to_matrix
from gym_quad_adv.quad_track import rpm_to_action

__all__ = ["CascadedController", "ControllerGains"]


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
        action = self._act(np.atleast_2d(obs)[:, -STATE_DIM:])
        return (action[0] if obs.ndim == 1 else action), None

    __call__ = predict

    def _act(self, x: np.ndarray) -> np.ndarray:
        g, p = self.gains, self.params
        e_p, e_v, q, omega = x[:, 0:3], x[:, 3:6], x[:, 6:10], x[:, 10:13]
        q = q / np.linalg.norm(q, axis=1, keepdims=True)

        # outer loop: desired acceleration, with the tilt limited
        acc = np.empty_like(e_p)
        acc[:, :2] = g.kp_xy * e_p[:, :2] + g.kd_xy * e_v[:, :2]
        acc[:, 2] = g.kp_z * e_p[:, 2] + g.kd_z * e_v[:, 2] + p.gravity
        acc[:, 2] = np.maximum(acc[:, 2], 0.2 * p.gravity)
        horizontal = np.linalg.norm(acc[:, :2], axis=1)
        limit = acc[:, 2] * np.tan(g.max_tilt)
        acc[:, :2] *= np.minimum(1.0, limit / np.maximum(horizontal, 1e-9))[:, None]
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
