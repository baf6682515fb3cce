"""The vectorized numpy backend: ``N`` Crazyflies stepped at once with the pybullet backend's model.

Each control step runs ``substeps`` physics substeps over the whole batch: the same forces (rotor thrust
and torque, rotor drag, body-frame disturbance), the same semi-implicit Euler integration and the same
exponential-map attitude update as :func:`gym_quad_adv.physics.base.reference_substep`, which the
pybullet backend matches. :func:`fused_substeps` writes that substep on the components as ``(N,)``
arrays, with the model's own :func:`~gym_quad_adv.crazyflie.rotor_wrench` (hoisted out of the substeps:
it depends on the motor speeds alone) and :func:`~gym_quad_adv.crazyflie.rotor_drag`.
``tests/test_backends.py`` checks it against ``reference_substep`` (to 1e-12) and against the pybullet
backend.

With ``num_drones=1`` it is a drop-in single-drone backend for :class:`~gym_quad_adv.quad_track.QuadTrackEnv`
(``backend="numpy"``): arrays then have shapes ``(13,)``, ``(4,)`` and ``(3,)``.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np

from gym_quad_adv.crazyflie import CF2X, CrazyflieParams, rotor_drag, rotor_wrench
from gym_quad_adv.physics.base import (
    PHYSICS_HZ,
    QUATERNION,
    STATE_DIM,
    PhysicsBackend,
    canonical_quaternion,
    rotate,
)

__all__ = ["DroneModels", "NumpyBackend", "fused_substeps"]


@dataclass
class DroneModels:
    """The parameters of ``N`` drones that each have their own model (:meth:`NumpyBackend.set_model`).

    What :func:`fused_substeps` reads of a :class:`~gym_quad_adv.crazyflie.CrazyflieParams`, with the
    randomised quantities as one entry per drone: ``mass``, ``k_f`` and ``k_m`` of shape ``(N,)``, and
    ``inertia`` of shape ``(3, N)`` (so that ``ix, iy, iz = inertia`` unpacks three ``(N,)`` rows); the
    others are shared floats.
    """

    mass: np.ndarray
    k_f: np.ndarray
    k_m: np.ndarray
    inertia: np.ndarray
    arm_length: float
    drag_xy: float
    drag_z: float
    gravity: float

    @classmethod
    def of(cls, params: CrazyflieParams, num_drones: int) -> DroneModels:
        """``num_drones`` copies of ``params``."""
        ones = np.ones(num_drones)
        return cls(
            mass=params.mass * ones,
            k_f=params.k_f * ones,
            k_m=params.k_m * ones,
            inertia=np.asarray(params.inertia, dtype=np.float64)[:, None] * ones,
            arm_length=params.arm_length,
            drag_xy=params.drag_xy,
            drag_z=params.drag_z,
            gravity=params.gravity,
        )

    def set(self, index: Any, params: CrazyflieParams) -> None:
        """Give the drones ``index`` (``None``: all) the mass, inertia and coefficients of ``params``."""
        rows = slice(None) if index is None else index
        self.mass[rows], self.k_f[rows], self.k_m[rows] = params.mass, params.k_f, params.k_m
        self.inertia[:, rows] = np.asarray(params.inertia, dtype=np.float64)[:, None]


def fused_substeps(
    state: np.ndarray,
    rpm: np.ndarray,
    w_body: np.ndarray,
    substeps: int,
    h: float,
    params: CrazyflieParams | DroneModels = CF2X,
    drag: bool = True,
) -> np.ndarray:
    """``substeps`` applications of :func:`reference_substep` to an ``(N, 13)`` batch, fused.

    ``params`` is one drone's for all, or :class:`DroneModels` (one mass, inertia and pair of coefficients
    per drone); the arithmetic is the same, element by element.

    The forces are :func:`~gym_quad_adv.crazyflie.rotor_wrench` and
    :func:`~gym_quad_adv.crazyflie.rotor_drag`, both evaluated once per control step: the wrench
    depends on ``rpm`` alone, and the drag is linear in the body velocity, so ``rotor_drag(rpm, (1, 1,
    1))`` is its per-axis gain. The rotations are :func:`~gym_quad_adv.physics.base.rotate`, on the
    state's components as ``(N,)`` arrays.

    :return: the new ``(N, 13)`` state (quaternion normalized, sign not canonicalized).
    """
    rotor_force, torque = rotor_wrench(rpm, params)  # body frame, constant over the control step
    force_x, force_y, force_z = (rotor_force + w_body).T  # + the disturbance
    gain_x, gain_y, gain_z = rotor_drag(rpm, np.ones(3), params).T  # drag = gain * v_body, per axis
    ix, iy, iz = params.inertia
    tx, ty, tz = torque[:, 0] / ix, torque[:, 1] / iy, torque[:, 2] / iz
    inv_mass, gravity = 1.0 / params.mass, params.gravity
    px, py, pz, vx, vy, vz, qw, qx, qy, qz, ox, oy, oz = np.array(state, dtype=np.float64).T.copy()
    for _ in range(substeps):
        q = (qw, qx, qy, qz)
        fx, fy, fz = force_x, force_y, force_z
        if drag:  # + rotor drag at the body-frame velocity R^T v
            bx, by, bz = rotate(q, (vx, vy, vz), inverse=True)
            fx, fy, fz = fx + gain_x * bx, fy + gain_y * by, fz + gain_z * bz
        # v <- v + h (R F / m - g e_z);  omega <- omega + h J^-1 (tau - omega x J omega)
        ax, ay, az = rotate(q, (fx, fy, fz))
        vx, vy, vz = vx + h * inv_mass * ax, vy + h * inv_mass * ay, vz + h * (inv_mass * az - gravity)
        ox, oy, oz = (
            ox + h * (tx - oy * oz * (iz - iy) / ix),
            oy + h * (ty - oz * ox * (ix - iz) / iy),
            oz + h * (tz - ox * oy * (iy - ix) / iz),
        )
        px, py, pz = px + h * vx, py + h * vy, pz + h * vz
        # q <- q (x) exp(omega h / 2), then normalize
        angle = np.sqrt(ox * ox + oy * oy + oz * oz) * h
        half = 0.5 * angle
        scale = np.where(angle > 1e-12, np.sin(half) / np.maximum(angle, 1e-300), 0.5) * h
        bw, bx, by, bz = np.cos(half), scale * ox, scale * oy, scale * oz
        qw, qx, qy, qz = (
            qw * bw - qx * bx - qy * by - qz * bz,
            qw * bx + qx * bw + qy * bz - qz * by,
            qw * by - qx * bz + qy * bw + qz * bx,
            qw * bz + qx * by - qy * bx + qz * bw,
        )
        norm = 1.0 / np.sqrt(qw * qw + qx * qx + qy * qy + qz * qz)
        qw, qx, qy, qz = qw * norm, qx * norm, qy * norm, qz * norm
    return np.stack([px, py, pz, vx, vy, vz, qw, qx, qy, qz, ox, oy, oz], axis=1)


class NumpyBackend(PhysicsBackend):
    """``num_drones`` drones integrated together in numpy (see the module docstring).

    :param params: the drones' parameters (one set for all).
    :param drag: apply the rotor drag.
    :param num_drones: batch size ``N``; ``1`` gives the single-drone shapes.
    :param rotor_time_constants: ``None`` (no rotor dynamics) or ``(rise_s, fall_s)``: each motor's speed
        follows its command with a first-order lag, updated exactly at every substep
        (:class:`~gym_quad_adv.physics.base.RotorLag`); the forces of a substep are then those of the
        lagged speeds, so :func:`fused_substeps` runs one substep at a time.

    :meth:`~gym_quad_adv.physics.base.PhysicsBackend.set_model` gives some drones models of their own
    (:class:`DroneModels`, read by :attr:`drone_models`); a batch then steps every drone with its own
    mass, inertia and coefficients, element by element as a single drone with that model.
    """

    def __init__(
        self,
        params: CrazyflieParams = CF2X,
        drag: bool = True,
        num_drones: int = 1,
        rotor_time_constants: tuple[float, float] | None = None,
    ) -> None:
        if int(num_drones) != num_drones or num_drones < 1:
            raise ValueError(f"num_drones must be a positive integer, got {num_drones!r}")
        self.num_drones = int(num_drones)  # before the base class sizes the rotor state
        super().__init__(params=params, drag=drag, rotor_time_constants=rotor_time_constants)
        self._single = self.num_drones == 1
        self._state = np.zeros((self.num_drones, STATE_DIM))
        self._state[:, QUATERNION.start] = 1.0
        self._models: DroneModels | None = None  # each drone's own model, after set_model

    def _set_params(self, params: CrazyflieParams, index: Any) -> None:
        if self._models is None:
            self._models = DroneModels.of(self.params, self.num_drones)
        self._models.set(index, params)

    @property
    def drone_models(self) -> DroneModels | None:
        """Each drone's model after :meth:`set_model` (a copy), or ``None``: all fly ``params``."""
        if self._models is None:
            return None
        m = self._models
        return DroneModels(
            m.mass.copy(), m.k_f.copy(), m.k_m.copy(), m.inertia.copy(), m.arm_length, m.drag_xy,
            m.drag_z, m.gravity,
        )  # fmt: skip

    def _batch(self, array: np.ndarray, width: int, name: str) -> np.ndarray:
        array = np.asarray(array, dtype=np.float64)
        expected = (self.num_drones, width)
        if array.shape == (width,) and self._single:
            array = array[None]
        if array.shape != expected:
            raise ValueError(
                f"{name} must have shape {expected if not self._single else (width,)}, got {array.shape}"
            )
        return array

    def reset(self, state: np.ndarray) -> None:
        state = self._batch(state, STATE_DIM, "state").copy()
        norm = np.linalg.norm(state[:, QUATERNION], axis=-1, keepdims=True)
        if not np.all(np.isfinite(state)) or np.any(norm == 0):
            raise ValueError("the state must be finite with a non-zero quaternion")
        state[:, QUATERNION] /= norm
        self._state = state
        if self._rotors is not None:
            self._rotors.reset()

    def reset_drones(self, index: np.ndarray, states: np.ndarray) -> None:
        """Put only the drones ``index`` in ``states`` (shape ``(len(index), 13)``), e.g. at auto-reset.

        With rotor dynamics, their motors are put back at the hover speed too, as :meth:`reset` does.
        """
        states = np.array(states, dtype=np.float64).reshape(-1, STATE_DIM)
        states[:, QUATERNION] /= np.linalg.norm(states[:, QUATERNION], axis=-1, keepdims=True)
        self._state[index] = states
        if self._rotors is not None:
            self._rotors.reset(index)

    def step(self, rpm: np.ndarray, w_body: np.ndarray) -> None:
        rpm = self._batch(rpm, 4, "rpm")
        w_body = self._batch(w_body, 3, "w_body")
        h = 1.0 / PHYSICS_HZ
        params = self.params if self._models is None else self._models
        if self._rotors is None:  # the motors run at the command: one fused call for all substeps
            self._state = fused_substeps(self._state, rpm, w_body, self.substeps, h, params, self.drag)
            return
        state = self._state
        for _ in range(self.substeps):  # the speeds change at every substep, and with them the forces
            state = fused_substeps(state, self._rotors.substep(rpm), w_body, 1, h, params, self.drag)
        self._state = state

    @property
    def state(self) -> np.ndarray:
        state = self._state.copy()
        state[:, QUATERNION] = canonical_quaternion(state[:, QUATERNION])
        return state[0] if self._single else state
