"""The pybullet backend (the default, as in the paper): one Crazyflie in a DIRECT-mode pybullet world.

The world holds the drone alone (no ground plane, free space), with gravity ``-g e_z``, a fixed time step
of 1/240 s and no internal substeps. The body is ``assets/cf2x.urdf``, loaded with
``URDF_USE_INERTIA_FROM_FILE``; its mass and inertia are then set from the
:class:`~gym_quad_adv.crazyflie.CrazyflieParams` and read back, so a scaled model (``params.scaled``) is
simulated as given (and :meth:`~gym_quad_adv.physics.base.PhysicsBackend.set_model` sets them again
for a randomised model). pybullet's default damping is switched off (``linearDamping = angularDamping = 0``),
sleeping is disabled, and the multibody velocity clamp (100 rad/s by default) is lifted, so the only
forces are the model's (see :mod:`gym_quad_adv.physics.base`).

Frames, as verified by ``tests/test_crazyflie.py`` (for the multibody base this backend uses;
pybullet's maximal-coordinates bodies treat ``LINK_FRAME`` torques differently, which is one reason they
are not used): ``applyExternalForce(..., posObj=(0, 0, 0), flags=LINK_FRAME)`` applies a body-frame force
at the centre of mass, and ``applyExternalTorque(..., flags=LINK_FRAME)`` a body-frame torque.

Speed: the rotor map and the drag are linear in ``rpm**2`` and in ``(sum rpm) v_body``, so the backend
evaluates :func:`~gym_quad_adv.crazyflie.rotor_wrench` and :func:`~gym_quad_adv.crazyflie.rotor_drag` once
on unit inputs at construction and applies them in plain Python floats in the substep loop (numpy's
per-call overhead on 3-vectors is larger than the arithmetic). ``tests/test_crazyflie.py`` checks that the
applied wrench equals the two functions' output.
"""

from __future__ import annotations

import math
from importlib import resources
from typing import Any

import numpy as np
import pybullet

from gym_quad_adv.checks import all_finite
from gym_quad_adv.crazyflie import CF2X, CrazyflieParams, rotor_drag, rotor_wrench
from gym_quad_adv.physics.base import PHYSICS_HZ, STATE_DIM, PhysicsBackend, rotate

__all__ = ["CF2X_URDF", "PyBulletBackend"]

#: the drone's URDF, shipped in ``gym_quad_adv/assets``
CF2X_URDF = str(resources.files("gym_quad_adv") / "assets" / "cf2x.urdf")

_LINK_FRAME = pybullet.LINK_FRAME
_ORIGIN = (0.0, 0.0, 0.0)


def _rotor_mixer(params: CrazyflieParams) -> np.ndarray:
    """``(6, 4)`` matrix ``M`` with ``[force; torque] = M @ rpm**2``, read off :func:`rotor_wrench`."""
    unit = np.eye(4)  # rpm = e_i, so rpm**2 = e_i
    force, torque = rotor_wrench(unit, params)
    return np.concatenate([force, torque], axis=1).T


def _drag_gain(params: CrazyflieParams) -> tuple[float, float, float]:
    """Per-axis ``c`` with ``rotor_drag(rpm, v_b) = c * sum(rpm) * v_b``, read off :func:`rotor_drag`."""
    gain = rotor_drag(np.array([1.0, 0.0, 0.0, 0.0]), np.ones(3), params)
    return float(gain[0]), float(gain[1]), float(gain[2])


class PyBulletBackend(PhysicsBackend):
    """One Crazyflie simulated by pybullet in DIRECT mode (see the module docstring).

    :param params: the drone's parameters (mass and inertia override the URDF's).
    :param drag: apply the rotor drag at every substep.
    :param urdf_path: the body's URDF; default :data:`CF2X_URDF`.
    :param rotor_time_constants: ``None`` (no rotor dynamics) or ``(rise_s, fall_s)``: each motor's speed
        follows its command with a first-order lag, updated exactly before every substep
        (:class:`~gym_quad_adv.physics.base.RotorLag`), and that substep's wrench is the lagged speeds'.
    """

    num_drones = 1

    def __init__(
        self,
        params: CrazyflieParams = CF2X,
        drag: bool = True,
        urdf_path: str | None = None,
        rotor_time_constants: tuple[float, float] | None = None,
    ) -> None:
        super().__init__(params, drag, rotor_time_constants)
        self._client = -1
        self._client = pybullet.connect(pybullet.DIRECT)
        if self._client < 0:  # pragma: no cover - pybullet failure
            raise RuntimeError("pybullet could not start a DIRECT physics server")
        c = self._client
        pybullet.resetSimulation(physicsClientId=c)
        pybullet.setGravity(0.0, 0.0, -params.gravity, physicsClientId=c)
        pybullet.setPhysicsEngineParameter(
            fixedTimeStep=1.0 / PHYSICS_HZ, numSubSteps=0, deterministicOverlappingPairs=1, physicsClientId=c
        )
        self._body = pybullet.loadURDF(
            urdf_path or CF2X_URDF,
            (0.0, 0.0, 1.0),
            flags=pybullet.URDF_USE_INERTIA_FROM_FILE,
            physicsClientId=c,
        )
        pybullet.changeDynamics(
            self._body,
            -1,
            linearDamping=0.0,
            angularDamping=0.0,
            maxJointVelocity=1e6,
            activationState=pybullet.ACTIVATION_STATE_DISABLE_SLEEPING,
            physicsClientId=c,
        )
        self._set_params(params, None)
        self._pos: tuple[float, ...] = (0.0, 0.0, 1.0)
        self._orn: tuple[float, ...] = (0.0, 0.0, 0.0, 1.0)  # pybullet's (x, y, z, w)
        self._lin: tuple[float, ...] = (0.0, 0.0, 0.0)
        self._ang: tuple[float, ...] = (0.0, 0.0, 0.0)  # world frame, as pybullet reports it
        self._read()

    def _set_params(self, params: CrazyflieParams, index: Any) -> None:
        """The body's mass and inertia and the rotor map of ``params`` (at construction, and by set_model)."""
        if index is not None:
            raise ValueError(
                f"the pybullet backend simulates one drone: set_model takes no index, got {index!r}"
            )
        c = self._client
        pybullet.changeDynamics(
            self._body, -1, mass=params.mass, localInertiaDiagonal=list(params.inertia), physicsClientId=c
        )
        info = pybullet.getDynamicsInfo(self._body, -1, physicsClientId=c)
        if not (np.isclose(info[0], params.mass) and np.allclose(info[2], params.inertia)):
            raise RuntimeError(f"pybullet loaded mass {info[0]} and inertia {info[2]}, not the model's")
        self._mixer = _rotor_mixer(params)
        self._mixer_rows = [tuple(float(x) for x in row) for row in self._mixer]
        self._thrust_along_z = not self._mixer[:2].any()  # then the x and y force rows are skipped
        self._drag_gain = _drag_gain(params)

    # -- the interface --------------------------------------------------------------------------------
    def reset(self, state: np.ndarray) -> None:
        try:
            values = (
                [float(v) for v in state] if isinstance(state, list) else np.asarray(state, float).tolist()
            )
        except (TypeError, ValueError):
            values = []
        if len(values) != STATE_DIM or not all_finite(values):
            raise ValueError(f"a state must be a finite vector of shape ({STATE_DIM},), got {state!r}")
        px, py, pz, vx, vy, vz, w, x, y, z, ox, oy, oz = values
        norm = math.sqrt(w * w + x * x + y * y + z * z)
        if not norm > 1e-9:
            raise ValueError(f"the state's quaternion must be nonzero, got {(w, x, y, z)}")
        q = (w / norm, x / norm, y / norm, z / norm)
        orn = (*q[1:], q[0])  # pybullet's (x, y, z, w)
        angular_world = rotate(q, (ox, oy, oz))  # omega = R omega_b
        c = self._client
        pybullet.resetBasePositionAndOrientation(self._body, (px, py, pz), orn, physicsClientId=c)
        pybullet.resetBaseVelocity(self._body, (vx, vy, vz), angular_world, physicsClientId=c)
        self._read()
        if self._rotors is not None:
            self._rotors.reset()

    def step(self, rpm: np.ndarray, w_body: np.ndarray) -> None:
        if self._rotors is None:  # the motors run at the command, held for all substeps
            self._step_held(rpm, w_body, self.substeps)
            return
        command = np.asarray(rpm, dtype=np.float64).reshape(1, 4)
        for _ in range(self.substeps):  # the speeds change at every substep, and with them the wrench
            self._step_held(self._rotors.substep(command)[0].tolist(), w_body, 1)

    def _step_held(self, rpm: np.ndarray | list[float], w_body: np.ndarray, substeps: int) -> None:
        """``substeps`` physics steps with the motor speeds ``rpm`` and the force ``w_body`` held."""
        r0, r1, r2, r3 = rpm.tolist() if isinstance(rpm, np.ndarray) else rpm  # a sequence of numbers
        wx, wy, wz = w_body.tolist() if isinstance(w_body, np.ndarray) else w_body
        s0, s1, s2, s3 = r0 * r0, r1 * r1, r2 * r2, r3 * r3
        # rotor wrench (exactly rotor_wrench(rpm), see _rotor_mixer) plus the disturbance
        (m0, m1, m2, m3, m4, m5) = self._mixer_rows
        if self._thrust_along_z:  # the rotors push along the body z axis only (every Crazyflie model)
            fx, fy = wx, wy
        else:
            fx = m0[0] * s0 + m0[1] * s1 + m0[2] * s2 + m0[3] * s3 + wx
            fy = m1[0] * s0 + m1[1] * s1 + m1[2] * s2 + m1[3] * s3 + wy
        fz = m2[0] * s0 + m2[1] * s1 + m2[2] * s2 + m2[3] * s3 + wz
        torque = (
            m3[0] * s0 + m3[1] * s1 + m3[2] * s2 + m3[3] * s3,
            m4[0] * s0 + m4[1] * s1 + m4[2] * s2 + m4[3] * s3,
            m5[0] * s0 + m5[1] * s1 + m5[2] * s2 + m5[3] * s3,
        )
        body, c = self._body, self._client
        apply_force, apply_torque = pybullet.applyExternalForce, pybullet.applyExternalTorque
        step_simulation = pybullet.stepSimulation
        if self.drag:
            rpm_sum = r0 + r1 + r2 + r3
            cx, cy, cz = self._drag_gain
            gx, gy, gz = cx * rpm_sum, cy * rpm_sum, cz * rpm_sum
            get_pose, get_velocity = pybullet.getBasePositionAndOrientation, pybullet.getBaseVelocity
            pos, orn, lin, ang = self._pos, self._orn, self._lin, self._ang
            for _ in range(substeps):
                # rotor drag from the body-frame velocity v_b = R^T v at the start of the substep
                x, y, z, w = orn
                bx, by, bz = rotate((w, x, y, z), lin, inverse=True)
                force = (fx + gx * bx, fy + gy * by, fz + gz * bz)
                apply_force(body, -1, force, _ORIGIN, _LINK_FRAME, c)
                apply_torque(body, -1, torque, _LINK_FRAME, c)
                step_simulation(c)
                pos, orn = get_pose(body, c)
                lin, ang = get_velocity(body, c)
            self._pos, self._orn, self._lin, self._ang = pos, orn, lin, ang
        else:
            force = (fx, fy, fz)
            for _ in range(substeps):
                apply_force(body, -1, force, _ORIGIN, _LINK_FRAME, c)
                apply_torque(body, -1, torque, _LINK_FRAME, c)
                step_simulation(c)
            self._read()

    @property
    def state(self) -> np.ndarray:
        return np.array(self.state_list())

    def state_list(self) -> list[float]:
        px, py, pz = self._pos
        x, y, z, w = self._orn
        if w < 0.0:  # report the quaternion with w >= 0 (q and -q are the same attitude)
            x, y, z, w = -x, -y, -z, -w
        # body rates omega_b = R^T omega (the sign of q does not matter: it appears twice in every term)
        return [px, py, pz, *self._lin, w, x, y, z, *rotate((w, x, y, z), self._ang, inverse=True)]

    def close(self) -> None:
        if self._client >= 0:
            try:
                pybullet.disconnect(physicsClientId=self._client)
            except pybullet.error:  # pragma: no cover - already gone
                pass
            self._client = -1

    def __del__(self) -> None:
        # a dropped env should not leak a physics server; errors at interpreter exit are irrelevant
        try:
            self.close()
        except Exception:  # pragma: no cover
            pass

    # -- helpers --------------------------------------------------------------------------------------
    @property
    def body_id(self) -> int:
        """pybullet's id of the drone body (for tests and extensions)."""
        return self._body

    @property
    def client_id(self) -> int:
        """pybullet's physics client id."""
        return self._client

    def _read(self) -> None:
        c = self._client
        self._pos, self._orn = pybullet.getBasePositionAndOrientation(self._body, c)
        self._lin, self._ang = pybullet.getBaseVelocity(self._body, c)
