r"""The physics-backend interface, the state layout, and the model every backend integrates.

State layout
------------
A drone's state is one flat ``float64`` vector of 13 numbers (a batch of ``N`` drones: shape ``(N, 13)``):

=========  ===========  ====================================================  =========
slice      name         meaning                                               unit
=========  ===========  ====================================================  =========
``0:3``    ``p``        position of the centre of mass, world frame (z up)    m
``3:6``    ``v``        linear velocity, world frame                          m/s
``6:10``   ``q``        attitude quaternion ``(w, x, y, z)``, body to world   --
``10:13``  ``omega``    body rates (angular velocity in the body frame, FLU)  rad/s
=========  ===========  ====================================================  =========

Note the quaternion order: ours is ``(w, x, y, z)``; pybullet and :mod:`scipy.spatial.transform` use
``(x, y, z, w)``. :func:`quat_wxyz_to_xyzw` and :func:`quat_xyzw_to_wxyz` convert. Backends report the
quaternion with ``w >= 0`` (:func:`canonical_quaternion`): ``q`` and ``-q`` are the same attitude, and the
fixed sign keeps the observation continuous around the hover attitude.

The model (what every backend must do in one control step)
-----------------------------------------------------------
``step(rpm, w_body)`` advances one control period ``dt = 1/48`` s as ``substeps = 5`` physics steps of
``1/240`` s. The motor speeds ``rpm`` and the disturbance ``w_body`` are held for the whole control step.
At **every** substep, from the state at the start of that substep:

.. math::

    F_b &= F_\text{rotor}(rpm) + F_\text{drag}(rpm, R^\top v) + w_b, \qquad
    \tau_b = \tau_\text{rotor}(rpm), \\
    v &\leftarrow v + h\,(R F_b / m - g\,e_z), \qquad
    \omega \leftarrow \omega + h\,J^{-1}(\tau_b - \omega\times J\omega), \\
    p &\leftarrow p + h\,v, \qquad R \leftarrow R\,\exp([\omega]_\times h),

with ``h = 1/240`` s, ``F_rotor, tau_rotor`` from :func:`gym_quad_adv.crazyflie.rotor_wrench`,
``F_drag`` from :func:`gym_quad_adv.crazyflie.rotor_drag` (zero when drag is switched off), and the
updated velocities used in the position and attitude updates (semi-implicit Euler with an exact
exponential map for the attitude). This is what pybullet's multibody integrator does for a single free
body: :func:`reference_substep` implements it in vectorized numpy, and ``tests/test_crazyflie.py``
checks that the pybullet backend agrees with it to about 1e-12 over 2 s of random inputs. A vectorized
backend that loops :func:`reference_substep` is therefore the same model as the pybullet one.

Rotor dynamics (optional, off by default)
-----------------------------------------
Without them (``rotor_time_constants=None``, the paper's model) a motor reaches the commanded speed at
once: ``rpm`` above is the command. With ``rotor_time_constants=(rise_s, fall_s)`` every backend keeps
each motor's speed ``n`` (RPM) as a state, a first-order lag on the command ``n_cmd`` with a time
constant ``tau = rise_s`` while the motor speeds up (``n_cmd > n``) and ``tau = fall_s`` while it slows
down. Over each substep the command is held, so the lag's exact discrete solution is

.. math::

    n \leftarrow n + (n_\text{cmd} - n)\,(1 - e^{-h/\tau}),

evaluated at the start of the substep (:class:`RotorLag`), and the substep's forces and torques are
those of the updated speeds ``n`` in place of ``rpm``. A time constant of 0 is no lag in that direction
(``n = n_cmd`` exactly). ``reset`` puts every motor at the hover speed of the simulated drone,
``params.hover_rpm`` (thrust equal to weight), so an episode starts with the rotors in hover, not at
rest; :meth:`PhysicsBackend.set_rotor_speed` sets other speeds.

Model randomisation (optional)
------------------------------
:meth:`PhysicsBackend.set_model` changes the simulated mass, inertia, thrust and torque coefficients and
rotor time constants of some or all drones before a reset (a batch gives each drone its own); the env's
``model_randomisation`` draws them (:mod:`gym_quad_adv.model_randomisation`). Without a call the backend
simulates the ``params`` it was built with, on the same code as before the option existed.

The backend interface
---------------------
:class:`PhysicsBackend` is what :class:`gym_quad_adv.quad_track.QuadTrackEnv` talks to: ``reset(state)``,
``step(rpm, w_body)`` and ``close()``, plus the read-only ``state`` (and ``state_list()``, the same as
plain floats). Shapes are ``(13,)``,
``(4,)`` and ``(3,)`` for a single-drone backend (``num_drones == 1``, pybullet), or with a leading
``(N,)`` for a batched one.
"""

from __future__ import annotations

import abc
import math
from collections.abc import Iterable
from typing import Any

import numpy as np
from scipy.spatial.transform import Rotation

from gym_quad_adv.crazyflie import CF2X, CrazyflieParams, rotor_drag, rotor_wrench

__all__ = [
    "BODY_RATES",
    "CONTROL_HZ",
    "DIVERGED",
    "PHYSICS_HZ",
    "POSITION",
    "QUATERNION",
    "STATE_DIM",
    "SUBSTEPS",
    "VELOCITY",
    "PhysicsBackend",
    "RotorLag",
    "body_wrench",
    "canonical_quaternion",
    "check_rotor_time_constants",
    "diverged",
    "euler_angles",
    "euler_to_quat",
    "make_state",
    "quat_to_euler",
    "quat_to_matrix",
    "quat_wxyz_to_xyzw",
    "quat_xyzw_to_wxyz",
    "reference_substep",
    "rotate",
]

PHYSICS_HZ = 240
CONTROL_HZ = 48
SUBSTEPS = PHYSICS_HZ // CONTROL_HZ  # 5

STATE_DIM = 13
POSITION = slice(0, 3)
VELOCITY = slice(3, 6)
QUATERNION = slice(6, 10)
BODY_RATES = slice(10, 13)
#: beyond this magnitude (m, m/s, rad/s) no state is a flight: a simulation that gets there has diverged, and
#: its float32 observation would soon overflow
DIVERGED = 1e6


def diverged(state: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Which rows of ``state`` (shape ``(n, 13)``) have diverged (a NaN, or a magnitude of :data:`DIVERGED`
    or more: a numerical blow-up, not a drone), and ``state`` with those rows held finite: clipped to
    :data:`DIVERGED`, NaN as 0, a zero quaternion as the identity. The other rows are left as they are."""
    lost = ~np.all(np.abs(state) < DIVERGED, axis=1)
    if not lost.any():
        return lost, state
    held = state.copy()
    finite = np.clip(np.nan_to_num(state[lost]), -DIVERGED, DIVERGED)
    quaternion = finite[:, QUATERNION]
    finite[:, QUATERNION] = np.where(np.any(quaternion != 0, axis=1, keepdims=True), quaternion, (1, 0, 0, 0))
    held[lost] = finite
    return lost, held


# ----------------------------------------------------------------------------------------------------
# Quaternions (w, x, y, z), vectorized over leading dimensions
#
# Off the hot path the package uses scipy.spatial.transform.Rotation (the reference model below, the
# renderer). The helpers here stay because they run on every step of a batch of drones (quat_to_euler
# in the batched env's cost, quat_to_matrix in the controller's) or at every env's reset (euler_to_quat),
# where scipy's Rotation costs 3 to 20 times as much. Measured on a batch of 1024 (scipy 1.16, numpy 2,
# one busy core): quat_to_matrix 264 us, scipy from_quat().as_matrix() 866 us; quat_to_euler 181 us,
# as_euler("xyz") 1072 us; euler_to_quat 151 us, from_euler().as_quat() 2846 us, and on one list of
# three floats 2.4 us against 47 us. tests/test_crazyflie.py holds them equal to scipy's to 1e-12.
# ----------------------------------------------------------------------------------------------------
def quat_wxyz_to_xyzw(q: np.ndarray) -> np.ndarray:
    """``(w, x, y, z)`` -> ``(x, y, z, w)`` (pybullet's and scipy's order)."""
    q = np.asarray(q, dtype=np.float64)
    return np.concatenate([q[..., 1:], q[..., :1]], axis=-1)


def quat_xyzw_to_wxyz(q: np.ndarray) -> np.ndarray:
    """``(x, y, z, w)`` -> ``(w, x, y, z)`` (our order)."""
    q = np.asarray(q, dtype=np.float64)
    return np.concatenate([q[..., 3:], q[..., :3]], axis=-1)


def canonical_quaternion(q: np.ndarray) -> np.ndarray:
    """``q`` or ``-q``, whichever has ``w >= 0`` (the sign every backend reports)."""
    q = np.asarray(q, dtype=np.float64)
    return np.where(q[..., :1] < 0.0, -q, q)


def rotate(q: tuple, v: tuple, inverse: bool = False) -> tuple:
    """``R(q) v``, or ``R(q)^T v`` with ``inverse=True``, on components: the one rotation of the package.

    :param q: the unit quaternion's components ``(w, x, y, z)``: floats for one vector, arrays for a batch.
    :param v: the vector's components ``(v_x, v_y, v_z)``, likewise.
    :return: the rotated vector's three components. With ``r = (x, y, z)`` and ``t = 2 r x v``:
        ``R v = v + w t + r x t``; the inverse rotation is the conjugate ``(w, -r)``, the same rotation as
        ``(-w, r)``: ``R^T v = v - w t + r x t``.
    """
    w, x, y, z = q
    if inverse:
        w = -w
    vx, vy, vz = v
    tx, ty, tz = 2.0 * (y * vz - z * vy), 2.0 * (z * vx - x * vz), 2.0 * (x * vy - y * vx)
    return vx + w * tx + (y * tz - z * ty), vy + w * ty + (z * tx - x * tz), vz + w * tz + (x * ty - y * tx)


def quat_to_matrix(q: np.ndarray) -> np.ndarray:
    """Rotation matrix (body to world) of a unit ``(w, x, y, z)`` quaternion; shape ``(..., 3, 3)``.

    Its columns are the body axes in the world frame, :func:`rotate` applied to ``e_x``, ``e_y``, ``e_z``.
    """
    components = tuple(np.moveaxis(np.asarray(q, dtype=np.float64), -1, 0))
    zero, one = np.zeros_like(components[0]), np.ones_like(components[0])
    axes = ((one, zero, zero), (zero, one, zero), (zero, zero, one))
    return np.stack([np.stack(rotate(components, axis), axis=-1) for axis in axes], axis=-1)


def euler_angles(w: float, x: float, y: float, z: float) -> tuple:
    """``(roll, pitch, yaw)`` (rad) of a unit quaternion's components (floats, or arrays for a batch).

    ``R = Rz(yaw) Ry(pitch) Rx(roll)``, the convention of pybullet's ``getEulerFromQuaternion`` (and scipy's
    ``as_euler("xyz")``, whose extrinsic x-y-z is the intrinsic z-y'-x''): roll and yaw in
    ``(-pi, pi]``, pitch in ``[-pi/2, pi/2]``. One quaternion of floats is evaluated with :mod:`math`'s
    functions (numpy's cost per call on a scalar is several times the arithmetic).
    """
    atan2, asin, clip = _SCALAR_OPS if isinstance(w, float) else _ARRAY_OPS
    roll = atan2(2 * (w * x + y * z), 1 - 2 * (x * x + y * y))
    pitch = asin(clip(2 * (w * y - x * z)))
    yaw = atan2(2 * (w * z + x * y), 1 - 2 * (y * y + z * z))
    return roll, pitch, yaw


def _clip_unit(value: float) -> float:
    return -1.0 if value < -1.0 else 1.0 if value > 1.0 else value


_SCALAR_OPS = (math.atan2, math.asin, _clip_unit)
_ARRAY_OPS = (np.arctan2, np.arcsin, lambda value: np.clip(value, -1.0, 1.0))


def quat_to_euler(q: np.ndarray) -> np.ndarray:
    """:func:`euler_angles` of ``(w, x, y, z)`` quaternions, stacked: shape ``(..., 3)``."""
    return np.stack(euler_angles(*np.moveaxis(np.asarray(q, dtype=np.float64), -1, 0)), axis=-1)


def euler_to_quat(rpy: np.ndarray) -> np.ndarray:
    """Unit ``(w, x, y, z)`` quaternion of ``(roll, pitch, yaw)``, the inverse of :func:`quat_to_euler`.

    An array of shape ``(..., 3)`` gives an array of shape ``(..., 4)``; a list or tuple of three floats
    gives a list, computed with :mod:`math`'s functions (as :func:`euler_angles` does for one quaternion).
    """
    one = isinstance(rpy, (list, tuple))
    cos, sin = (math.cos, math.sin) if one else (np.cos, np.sin)
    roll, pitch, yaw = (0.5 * a for a in rpy) if one else np.moveaxis(0.5 * np.asarray(rpy, float), -1, 0)
    cr, sr, cp, sp, cy, sy = cos(roll), sin(roll), cos(pitch), sin(pitch), cos(yaw), sin(yaw)
    q = [
        cr * cp * cy + sr * sp * sy,
        sr * cp * cy - cr * sp * sy,
        cr * sp * cy + sr * cp * sy,
        cr * cp * sy - sr * sp * cy,
    ]
    return q if one else np.stack(q, axis=-1)


def _attitude(q: np.ndarray) -> Rotation:
    """scipy's ``Rotation`` of ``(w, x, y, z)`` quaternions of any leading shape, as one flat stack."""
    return Rotation.from_quat(np.reshape(q, (-1, 4)), scalar_first=True)


def _rotation_matrix(attitude: Rotation, batch_shape: tuple[int, ...]) -> np.ndarray:
    """The body-to-world matrices of :func:`_attitude`'s stack, shape ``(*batch_shape, 3, 3)``."""
    return attitude.as_matrix().reshape(*batch_shape, 3, 3)


def make_state(
    position: np.ndarray = (0.0, 0.0, 0.0),
    velocity: np.ndarray = (0.0, 0.0, 0.0),
    quaternion: np.ndarray = (1.0, 0.0, 0.0, 0.0),
    body_rates: np.ndarray = (0.0, 0.0, 0.0),
) -> np.ndarray:
    """Pack ``(p, v, q (w, x, y, z), omega)`` into the 13-vector layout (broadcast over a batch)."""
    parts = [np.asarray(x, dtype=np.float64) for x in (position, velocity, quaternion, body_rates)]
    batch = np.broadcast_shapes(*(x.shape[:-1] for x in parts))
    parts = [np.broadcast_to(x, (*batch, x.shape[-1])) for x in parts]
    state = np.concatenate(parts, axis=-1)
    if state.shape[-1] != STATE_DIM:
        raise ValueError(f"a state has 3 + 3 + 4 + 3 components, got {[x.shape[-1] for x in parts]}")
    state[..., QUATERNION] /= np.linalg.norm(state[..., QUATERNION], axis=-1, keepdims=True)
    return state


# ----------------------------------------------------------------------------------------------------
# The model: forces and one integration substep
# ----------------------------------------------------------------------------------------------------
def body_wrench(
    state: np.ndarray,
    rpm: np.ndarray,
    w_body: np.ndarray,
    params: CrazyflieParams = CF2X,
    drag: bool = True,
) -> tuple[np.ndarray, np.ndarray]:
    """Total body-frame force and torque on the drone at ``state``: rotors + rotor drag + disturbance.

    :return: ``(force, torque)`` in the body frame, N and N m, shape ``(..., 3)`` each. Gravity is not
        included (it acts in the world frame).
    """
    state = np.asarray(state, dtype=np.float64)
    force, torque = rotor_wrench(rpm, params)
    force = force + np.asarray(w_body, dtype=np.float64)
    if drag:
        rotation = _rotation_matrix(_attitude(state[..., QUATERNION]), state.shape[:-1])
        velocity_body = np.einsum("...ji,...j->...i", rotation, state[..., VELOCITY])
        force = force + rotor_drag(rpm, velocity_body, params)
    return force, torque


def reference_substep(
    state: np.ndarray,
    rpm: np.ndarray,
    w_body: np.ndarray,
    h: float = 1.0 / PHYSICS_HZ,
    params: CrazyflieParams = CF2X,
    drag: bool = True,
) -> np.ndarray:
    """One physics substep of the model (see the module docstring), vectorized over a leading batch.

    Semi-implicit Euler with the gyroscopic term and an exact exponential map for the attitude: the
    integration pybullet's multibody solver performs for one free body, so a vectorized backend that
    loops this function reproduces the pybullet backend. Its rotations are scipy's ``Rotation``, apart
    from the hot path's :func:`rotate`, so the fused backend's test checks one against the other.
    """
    state = np.asarray(state, dtype=np.float64)
    force_b, torque_b = body_wrench(state, rpm, w_body, params, drag)
    inertia = np.asarray(params.inertia, dtype=np.float64)
    q = state[..., QUATERNION]
    omega = state[..., BODY_RATES]
    attitude = _attitude(q)
    rotation = _rotation_matrix(attitude, q.shape[:-1])
    acceleration = np.einsum("...ij,...j->...i", rotation, force_b) / params.mass
    acceleration[..., 2] -= params.gravity
    omega_dot = (torque_b - np.cross(omega, inertia * omega)) / inertia
    velocity = state[..., VELOCITY] + h * acceleration
    omega = omega + h * omega_dot
    position = state[..., POSITION] + h * velocity
    # R <- R exp([omega]x h): right-multiply by the body-frame rotation of angle |omega| h.
    angle = np.linalg.norm(omega, axis=-1, keepdims=True) * h
    half = 0.5 * angle
    axis_scale = np.where(angle > 1e-12, np.sin(half) / np.maximum(angle, 1e-300), 0.5) * h
    delta = np.concatenate([np.cos(half), axis_scale * omega], axis=-1)
    q = (attitude * _attitude(delta)).as_quat(scalar_first=True).reshape(delta.shape)
    q /= np.linalg.norm(q, axis=-1, keepdims=True)
    return np.concatenate([position, velocity, q, omega], axis=-1)


# ----------------------------------------------------------------------------------------------------
# Rotor dynamics (optional)
# ----------------------------------------------------------------------------------------------------
_TIME_CONSTANTS_FIX = (
    "rotor_time_constants must be None (no rotor dynamics, the default) or (rise_s, fall_s): two finite "
    "time constants in seconds, each >= 0, such as (0.055, 0.249) for Learning to Fly's Crazyflie"
)


def check_rotor_time_constants(value: Any) -> tuple[float, float] | None:
    """``rotor_time_constants`` as ``(rise_s, fall_s)`` floats, or ``None``; anything else: ``ValueError``."""
    if value is None:
        return None
    if isinstance(value, (str, bytes)) or not isinstance(value, Iterable):
        raise ValueError(f"{_TIME_CONSTANTS_FIX}; got {value!r}")
    values = list(value)
    if len(values) != 2:
        raise ValueError(f"{_TIME_CONSTANTS_FIX}; got {len(values)} values: {value!r}")
    numbers = (int, float, np.integer, np.floating)
    if not all(isinstance(v, numbers) and not isinstance(v, (bool, np.bool_)) for v in values):
        raise ValueError(f"{_TIME_CONSTANTS_FIX}; got values that are not numbers: {value!r}")
    rise, fall = float(values[0]), float(values[1])
    if not (math.isfinite(rise) and math.isfinite(fall)):
        raise ValueError(f"{_TIME_CONSTANTS_FIX}; got a non-finite time constant: {value!r}")
    if rise < 0 or fall < 0:
        raise ValueError(f"{_TIME_CONSTANTS_FIX}; got a negative time constant: {value!r}")
    return rise, fall


def _decay(tau: float, h: float) -> float:
    """``exp(-h / tau)``, the share of the speed error left after one substep (0 for ``tau = 0``)."""
    return math.exp(-h / tau) if tau > 0 else 0.0


class RotorLag:
    """The rotor speeds of ``num_drones`` drones, first-order lags on their commands (module docstring).

    :param time_constants: ``(rise_s, fall_s)``, as :func:`check_rotor_time_constants` accepts them.
    :param h: the substep over which a command is held (s).
    :param num_drones: batch size ``N``; :attr:`speed` has shape ``(N, 4)``.
    :param hover_rpm: the speed every motor starts at and :meth:`reset` puts it back to (RPM).
    """

    def __init__(
        self, time_constants: tuple[float, float], h: float, num_drones: int, hover_rpm: float
    ) -> None:
        checked = check_rotor_time_constants(time_constants)
        if checked is None:
            raise ValueError(_TIME_CONSTANTS_FIX)
        self.time_constants = checked
        self.h = float(h)
        # floats shared by every drone, or (N, 1) columns once set_drones gives drones their own
        self.rise_decay: float | np.ndarray = _decay(checked[0], h)
        self.fall_decay: float | np.ndarray = _decay(checked[1], h)
        self.hover_rpm: float | np.ndarray = float(hover_rpm)
        self.speed = np.full((int(num_drones), 4), self.hover_rpm)

    def set_drones(self, index: Any, time_constants: tuple[float, float] | None, hover_rpm: float) -> None:
        """Give the drones ``index`` (``None``: all) their own time constants and hover speed.

        :param time_constants: ``(rise_s, fall_s)``, or ``None`` to keep theirs.
        :param hover_rpm: the speed :meth:`reset` puts their motors at (RPM).
        """
        if not isinstance(self.hover_rpm, np.ndarray):  # from now on one row per drone
            column = np.ones((self.speed.shape[0], 1))
            self.rise_decay, self.fall_decay = column * self.rise_decay, column * self.fall_decay
            self.hover_rpm = column * self.hover_rpm
        rows = slice(None) if index is None else index
        checked = check_rotor_time_constants(time_constants)
        if checked is not None:
            self.rise_decay[rows] = _decay(checked[0], self.h)
            self.fall_decay[rows] = _decay(checked[1], self.h)
        self.hover_rpm[rows] = float(hover_rpm)

    def reset(self, index: Any = None) -> None:
        """Put the motors of the drones ``index`` (``None``: all) at the hover speed."""
        rows = slice(None) if index is None else index
        hover = self.hover_rpm
        self.speed[rows] = hover[rows] if isinstance(hover, np.ndarray) else hover

    def substep(self, command: np.ndarray) -> np.ndarray:
        """Advance the speeds one substep towards ``command`` (RPM, ``(N, 4)``); return them (a fresh array).

        ``n <- n_cmd + (n - n_cmd) exp(-h / tau)``: the lag's exact solution for a held command, the same as
        ``n + (n_cmd - n)(1 - exp(-h / tau))``, written so that ``tau = 0`` gives ``n_cmd`` exactly.
        """
        command = np.asarray(command, dtype=np.float64)
        decay = np.where(command > self.speed, self.rise_decay, self.fall_decay)
        self.speed = command + (self.speed - command) * decay
        return self.speed.copy()


def checked_rotor_speed(rpm: Any, has_dynamics: bool) -> np.ndarray:
    """``rpm`` for ``set_rotor_speed``: finite and >= 0 RPM, on a backend with rotor dynamics.

    :raises ValueError: naming the problem (no rotor dynamics, or a bad speed).
    """
    if not has_dynamics:
        raise ValueError("set_rotor_speed needs rotor dynamics: build the backend with rotor_time_constants")
    rpm = np.asarray(rpm, dtype=np.float64)
    if not np.all(np.isfinite(rpm)) or np.any(rpm < 0):
        raise ValueError(f"rotor speeds must be finite and >= 0 (RPM), got {rpm!r}")
    return rpm


# ----------------------------------------------------------------------------------------------------
# The interface
# ----------------------------------------------------------------------------------------------------
class PhysicsBackend(abc.ABC):
    """What :class:`~gym_quad_adv.quad_track.QuadTrackEnv` needs from a physics engine.

    A backend simulates ``num_drones`` Crazyflies with the model of this module. Arrays have a leading
    ``(num_drones,)`` dimension unless ``num_drones == 1`` and the backend is a single-drone one (then
    ``state`` is ``(13,)``, ``rpm`` ``(4,)`` and ``w_body`` ``(3,)``).

    :param params: the drone's parameters.
    :param drag: apply the rotor drag :func:`~gym_quad_adv.crazyflie.rotor_drag` (``True``) or not.
    :param rotor_time_constants: ``None`` (the default: a motor runs at the commanded speed at once) or
        ``(rise_s, fall_s)``, the time constants of the first-order rotor dynamics (module docstring).
    """

    #: control frequency (Hz): one :meth:`step` advances ``1 / control_hz`` seconds
    control_hz: int = CONTROL_HZ
    #: physics frequency (Hz)
    physics_hz: int = PHYSICS_HZ
    #: physics substeps per control step
    substeps: int = SUBSTEPS
    #: number of drones simulated together
    num_drones: int = 1

    def __init__(
        self,
        params: CrazyflieParams = CF2X,
        drag: bool = True,
        rotor_time_constants: tuple[float, float] | None = None,
    ) -> None:
        self.params = params
        self.drag = bool(drag)
        time_constants = check_rotor_time_constants(rotor_time_constants)
        #: ``(rise_s, fall_s)`` of the rotor dynamics, or ``None`` (none: the motors follow the command)
        self.rotor_time_constants = time_constants
        self._rotors: RotorLag | None = None  # one row per drone: set num_drones before this __init__
        if time_constants is not None:
            h = 1.0 / self.physics_hz
            self._rotors = RotorLag(time_constants, h, self.num_drones, params.hover_rpm)

    def set_model(
        self,
        params: CrazyflieParams,
        rotor_time_constants: tuple[float, float] | None = None,
        index: Any = None,
    ) -> None:
        """Simulate the drones ``index`` (``None``: all) with ``params`` from now on (model randomisation).

        Only the mass, the inertia and the thrust and torque coefficients may differ from the backend's
        ``params``; the arm, the drag coefficients and gravity are the backend's (``ValueError``
        otherwise). The drones' rotor dynamics take ``rotor_time_constants`` (``None``: they keep theirs;
        a backend built without them gains them), and :meth:`reset` puts their motors at the new
        ``params.hover_rpm``. Call it before :meth:`reset`. With ``index=None`` the backend's ``params``
        becomes ``params``; with an ``index`` it stays the shared one the backend was built with.
        ``gym_quad_adv.model_randomisation`` draws the models.
        """
        if not isinstance(params, CrazyflieParams):
            raise ValueError(f"set_model needs a gym_quad_adv.crazyflie.CrazyflieParams, got {params!r}")
        for name in ("arm_length", "drag_xy", "drag_z", "gravity"):
            if getattr(params, name) != getattr(self.params, name):
                raise ValueError(
                    f"set_model changes the mass, the inertia and the thrust and torque coefficients only; "
                    f"{name} is {getattr(params, name)!r}, the backend's {getattr(self.params, name)!r}: "
                    "build a backend with those params instead"
                )
        time_constants = check_rotor_time_constants(rotor_time_constants)
        if time_constants is not None and self._rotors is None:
            h = 1.0 / self.physics_hz
            self._rotors = RotorLag(time_constants, h, self.num_drones, self.params.hover_rpm)
        self._set_params(params, index)
        if self._rotors is not None:
            self._rotors.set_drones(index, time_constants, params.hover_rpm)
        if index is None:
            self.params = params

    def _set_params(self, params: CrazyflieParams, index: Any) -> None:
        """The backend's part of :meth:`set_model`: simulate the drones ``index`` with ``params``."""
        raise NotImplementedError(
            f"{type(self).__name__} cannot change its drone's model: model randomisation needs a backend "
            "with _set_params (the numpy and pybullet backends have it)"
        )

    @property
    def rotor_speed(self) -> np.ndarray | None:
        """The motors' current speeds (RPM; ``(4,)`` or ``(N, 4)``), or ``None`` without rotor dynamics."""
        if self._rotors is None:
            return None
        speed = self._rotors.speed.copy()
        return speed[0] if self.num_drones == 1 else speed

    def set_rotor_speed(self, rpm: np.ndarray, index: Any = None) -> None:
        """Set the motor speeds (RPM) of the drones ``index`` (``None``: all); ``reset`` sets the hover speed.

        Only with rotor dynamics: without them a motor has no speed of its own (``ValueError``).
        """
        rotors = self._rotors
        rpm = checked_rotor_speed(rpm, has_dynamics=rotors is not None)
        assert rotors is not None
        rotors.speed[slice(None) if index is None else index] = rpm

    @property
    def dt(self) -> float:
        """Control period in s (1/48)."""
        return 1.0 / self.control_hz

    @abc.abstractmethod
    def reset(self, state: np.ndarray) -> None:
        """Put the drone(s) in ``state`` (the 13-vector layout; the quaternion is normalized)."""

    @abc.abstractmethod
    def step(self, rpm: np.ndarray, w_body: np.ndarray) -> None:
        """Advance one control step with motor speeds ``rpm`` (RPM) and body-frame force ``w_body`` (N).

        Both are held for the ``substeps`` physics steps; all forces are applied at every substep. Read
        the result from :attr:`state` (or :meth:`state_list`).
        """

    @property
    @abc.abstractmethod
    def state(self) -> np.ndarray:
        """The current state (a fresh array), 13-vector layout, quaternion with ``w >= 0``."""

    def state_list(self) -> list:
        """:attr:`state` as (nested) Python lists; single-drone backends override it to skip numpy."""
        return self.state.tolist()

    def close(self) -> None:  # noqa: B027 - optional for backends without resources
        """Release the engine's resources. Safe to call twice."""
