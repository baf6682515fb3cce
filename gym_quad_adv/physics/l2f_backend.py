r"""The ``l2f`` backend: the Crazyflie of *Learning to Fly in Seconds*, simulated by its own simulator.

`l2f <https://pypi.org/project/l2f/>`_ (2.0.18) is the Python binding of rl-tools' L2F simulator. This
backend hands it the dynamics and keeps everything else of :class:`~gym_quad_adv.quad_track.QuadTrackEnv`
ours: the observation, the action contract (normalised commands -> our RPM,
:func:`~gym_quad_adv.quad_track.action_to_rpm`), the trajectories, the disturbance force, the
termination and the cost. Install it with ``pip install l2f==2.0.18`` (``pip install -e .[l2f]``);
it builds from its sdist in a few minutes.

What is L2F's and what is ours
------------------------------
* **Dynamics** (L2F's): one ``l2f.step`` per substep of ``1/240`` s (its ``integration.dt`` is set to our
  substep), an RK4 integration of the rigid body with its rotor thrust curve, its yaw torque constant,
  its rotor positions, mass and inertia, in single precision. ``model="crazyflie"`` (the default) is
  its identified Crazyflie (:attr:`L2FBackend.l2f_model` holds the values read from the package);
  ``model="ours"`` loads L2F's integrator with our ``params`` (mass, inertia, thrust and yaw torque
  coefficients, arm), which checks this adapter against our numpy backend (``tests/test_l2f_backend.py``).
* **Commands**: each motor's commanded RPM becomes the thrust it gives in *our* model,
  ``f = K_F rpm^2`` (:mod:`gym_quad_adv.crazyflie`), and that thrust is inverted through L2F's thrust
  curve ``f(x) = c_0 + c_1 x + c_2 x^2`` to its normalised rotor speed ``x``, clipped to L2F's
  ``[0, 1]``. A policy thus asks for the same thrust on either simulator; what differs is the drone
  (heavier, less thrust: a command above L2F's maximum saturates at ``x = 1``).
* **Disturbance** (ours): L2F's Python binding has no force input, so the body-frame force ``w`` enters
  as a velocity kick ``R(q) w / m`` (``m`` the simulated mass), half before and half after each substep
  (a symmetric splitting: exact for a force constant in the world frame over the substep, position
  included, where a single kick would add ``R w / m h^2 / 2`` too much or too little).
* **Rotor dynamics**: ``rotor_time_constants=None`` pins L2F's rotor speed to the command (set before
  each substep; its lag derivative is then zero), our no-lag model. ``(rise_s, fall_s)`` gives L2F's
  own first-order rotor model those time constants (on ``x``, integrated by its RK4); ``"l2f"`` (direct
  construction only: the env checks a pair) takes the package's identified ones, 55 ms rising and
  249 ms falling, the same as ``rotor_time_constants=(0.0555, 0.2494)`` through
  ``gym.make("QuadTrack-v0", backend="l2f", rotor_time_constants=...)``. RK4 on the lag diverges for
  time constants near the substep, so shorter ones than :data:`MIN_TIME_CONSTANT` are refused;
  ``(0, 0)`` is the same as ``None``.
* **No rotor drag**: L2F's Crazyflie has none. ``drag=True`` (the env's default) is accepted with
  ``model="crazyflie"`` and simulates none (:attr:`drag` reads ``False``); ``model="ours"`` refuses it,
  since its purpose is to be our model exactly.

Parameters are read and written only through ``l2f.parameters_to_json`` / ``parameters_from_json``.
The first prints 6 decimals and the second parses full precision, so a printed value written back
replaces the compiled one: the inertia ``J`` is written as the inverse of ``J_inv`` (``9.4e-6`` prints
as ``0.000009``, ``J_inv`` keeps its digits), the rest as printed (the thrust curve
``0.00352526, 0.01437313, 0.09223048`` becomes ``0.003525, 0.014373, 0.09223``: 1e-5 of the hover
thrust). What L2F then integrates is read back once more (:attr:`L2FBackend.l2f_model`) and the
command map inverts that curve, so that a command gives exactly the thrust asked for.
"""

from __future__ import annotations

import json
import math
from dataclasses import dataclass
from typing import Any

import numpy as np

from gym_quad_adv.crazyflie import CF2X, MOTOR_SIGNS_X, MOTOR_SIGNS_Y, YAW_REACTION, CrazyflieParams
from gym_quad_adv.physics.base import (
    PHYSICS_HZ,
    QUATERNION,
    STATE_DIM,
    PhysicsBackend,
    canonical_quaternion,
    check_rotor_time_constants,
    checked_rotor_speed,
    rotate,
)

__all__ = ["L2F_VERSION", "MIN_TIME_CONSTANT", "MODELS", "L2FBackend", "L2FModel"]

#: the l2f release this backend was written and tested against
L2F_VERSION = "2.0.18"
#: what the backend simulates: L2F's identified Crazyflie, or L2F's integrator with our ``params``
MODELS = ("crazyflie", "ours")
#: shortest rotor time constant (s) accepted for L2F's rotor model. RK4 on ``dx/dt = (x_cmd - x) / tau``
#: multiplies the speed error by ``1 - z + z^2/2 - z^3/6 + z^4/24`` per substep (``z = h / tau``): more
#: than 1 in size, so diverging (into L2F's clamp to ``[0, 1]``), for ``tau < 1.5`` ms at ``h = 1/240`` s,
#: 0.36 instead of ``exp(-z) = 0.12`` at 2 ms; at 10 ms it is within 1e-4 of ``exp(-z)``
MIN_TIME_CONSTANT = 0.01

_INSTALL_FIX = (
    f"the l2f physics backend needs Learning to Fly's simulator, the l2f package: "
    f"pip install l2f=={L2F_VERSION} (or pip install -e .[l2f] in this repository)"
)


@dataclass(frozen=True)
class L2FModel:
    """The dynamics parameters an L2F backend integrates, as read back from the l2f package (SI units).

    :ivar mass: kg.
    :ivar inertia: the diagonal of ``J`` (kg m^2), rebuilt from ``J_inv`` (see the module docstring).
    :ivar thrust_curve: ``(c_0, c_1, c_2)``: one rotor's thrust ``c_0 + c_1 x + c_2 x^2`` in N at the
        normalised rotor speed ``x`` in ``[0, 1]``.
    :ivar torque_constant: yaw torque per newton of thrust (m).
    :ivar rotor_positions: ``(4, 3)`` rotor positions in the body frame (m), FLU.
    :ivar yaw_directions: each rotor's yaw-torque sign (the z of its torque direction).
    :ivar time_constants: ``(rise_s, fall_s)`` of L2F's rotor model, as set.
    """

    mass: float
    inertia: tuple[float, float, float]
    thrust_curve: tuple[float, float, float]
    torque_constant: float
    rotor_positions: tuple[tuple[float, float, float], ...]
    yaw_directions: tuple[float, float, float, float]
    time_constants: tuple[float, float]

    @property
    def arm_length(self) -> float:
        """Distance of a rotor from the centre of mass (m)."""
        return float(np.mean(np.linalg.norm(np.asarray(self.rotor_positions)[:, :2], axis=1)))

    def thrust(self, x: np.ndarray) -> np.ndarray:
        """One rotor's thrust (N) at the normalised rotor speed ``x``."""
        c0, c1, c2 = self.thrust_curve
        x = np.asarray(x, dtype=np.float64)
        return c0 + c1 * x + c2 * x * x

    @property
    def max_thrust(self) -> float:
        """One rotor's thrust at ``x = 1`` (N)."""
        return float(self.thrust(1.0))

    def rotor_speed_for(self, thrust: np.ndarray) -> np.ndarray:
        """The normalised rotor speed ``x`` in ``[0, 1]`` that gives ``thrust`` (N); clipped at both ends.

        The larger root of ``c_2 x^2 + c_1 x + (c_0 - f) = 0`` (the curve rises on ``[0, 1]``); a thrust
        below ``f(0)`` or above ``f(1)`` is out of L2F's range and gives 0 or 1.
        """
        c0, c1, c2 = self.thrust_curve
        f = np.asarray(thrust, dtype=np.float64)
        if c2 == 0.0:
            x = (f - c0) / c1
        else:
            x = (-c1 + np.sqrt(np.maximum(c1 * c1 - 4.0 * c2 * (c0 - f), 0.0))) / (2.0 * c2)
        return np.clip(x, 0.0, 1.0)

    def hover_rotor_speed(self, gravity: float) -> float:
        """The ``x`` at which four rotors carry the mass: ``f(x) = m g / 4`` (not L2F's
        ``hovering_throttle_relative``, 0.726 for its Crazyflie, at which it sinks: its hover is 0.806)."""
        return float(self.rotor_speed_for(self.mass * gravity / 4.0))


def _import_l2f() -> Any:
    """The ``l2f`` module, or an ``ImportError`` that says how to install it."""
    try:
        import l2f
    except ImportError as error:
        raise ImportError(_INSTALL_FIX) from error
    return l2f


def _diagonal_from_inverse(j_inv: list[list[float]]) -> np.ndarray:
    """``J`` from ``J_inv``: the printed ``J`` keeps 1 or 2 digits of a Crazyflie's, ``J_inv`` 11."""
    return np.linalg.inv(np.asarray(j_inv, dtype=np.float64))


def _ours_dynamics(dynamics: dict[str, Any], params: CrazyflieParams) -> None:
    """Write our ``params`` into L2F's dynamics (in place): ``x = rpm / max_rpm`` gives ``K_F rpm^2``."""
    half_arm = params.arm_length / math.sqrt(2.0)
    c2 = params.k_f * params.max_rpm**2  # the thrust at x = 1
    dynamics["mass"] = params.mass
    dynamics["J"] = np.diag(params.inertia).tolist()
    dynamics["J_inv"] = np.diag(1.0 / np.asarray(params.inertia, dtype=np.float64)).tolist()
    dynamics["rotor_thrust_coefficients"] = [[0.0, 0.0, c2] for _ in range(4)]
    dynamics["rotor_torque_constants"] = [params.k_m / params.k_f] * 4
    dynamics["rotor_positions"] = [
        [half_arm * sx, half_arm * sy, 0.0] for sx, sy in zip(MOTOR_SIGNS_X, MOTOR_SIGNS_Y, strict=True)
    ]
    dynamics["rotor_thrust_directions"] = [[0.0, 0.0, 1.0] for _ in range(4)]
    dynamics["rotor_torque_directions"] = [[0.0, 0.0, float(s)] for s in YAW_REACTION]


def _check_layout(dynamics: dict[str, Any]) -> None:
    """Refuse a rotor layout other than ours: motor ``i`` in our quadrant, thrust up, our yaw sign.

    Our commands are per motor, so a permuted or mirrored L2F layout would fly a different drone
    without any error; an l2f release that reorders its rotors fails here instead.
    """
    positions = np.asarray(dynamics["rotor_positions"], dtype=np.float64)
    thrust = np.asarray(dynamics["rotor_thrust_directions"], dtype=np.float64)
    torque = np.asarray(dynamics["rotor_torque_directions"], dtype=np.float64)
    same = (
        np.array_equal(np.sign(positions[:, 0]), MOTOR_SIGNS_X)
        and np.array_equal(np.sign(positions[:, 1]), MOTOR_SIGNS_Y)
        and np.allclose(thrust, [0.0, 0.0, 1.0])
        and np.allclose(torque[:, :2], 0.0)
        and np.array_equal(np.sign(torque[:, 2]), YAW_REACTION)
    )
    if not same:
        raise RuntimeError(
            "l2f's rotor layout differs from gym_quad_adv.crazyflie's (motor 0 front-right "
            f"counter-clockwise, X layout): positions {positions.tolist()}, thrust directions "
            f"{thrust.tolist()}, torque directions {torque.tolist()}; this backend is written for "
            f"l2f=={L2F_VERSION}"
        )


def _time_constants(value: Any, dynamics: dict[str, Any]) -> tuple[float, float] | None:
    """``rotor_time_constants`` as L2F's ``(rise_s, fall_s)``, or ``None`` (pinned rotors)."""
    if isinstance(value, str) and value == "l2f":
        return float(dynamics["rotor_time_constants_rising"][0]), float(
            dynamics["rotor_time_constants_falling"][0]
        )
    checked = check_rotor_time_constants(value)
    if checked is None or checked == (0.0, 0.0):
        return None
    if min(checked) < MIN_TIME_CONSTANT:
        raise ValueError(
            f"the l2f backend integrates the rotor lag with L2F's RK4, which diverges for short time "
            f"constants: give each >= {MIN_TIME_CONSTANT} s, None or (0, 0) for no rotor lag (the rotor "
            f"speed pinned to the command), or 'l2f' for L2F's own; got {value!r}"
        )
    return checked


class L2FBackend(PhysicsBackend):
    """``num_drones`` Crazyflies stepped by L2F's simulator (see the module docstring).

    :param params: our drone's parameters: the command map's ``K_F`` (RPM -> thrust), and with
        ``model="ours"`` the simulated drone too.
    :param drag: L2F has no rotor drag. ``model="crazyflie"`` accepts ``True`` (the env's default) and
        simulates none; ``model="ours"`` needs ``False``.
    :param rotor_time_constants: ``None`` (rotor speed pinned to the command), ``(rise_s, fall_s)`` for
        L2F's rotor model with those constants (each >= :data:`MIN_TIME_CONSTANT`), or ``"l2f"`` for
        the package's own.
    :param model: ``"crazyflie"`` (L2F's identified Crazyflie) or ``"ours"`` (``params`` in L2F).
    :param num_drones: batch size ``N``; ``1`` gives the single-drone shapes ``(13,)``, ``(4,)``, ``(3,)``.
    """

    def __init__(
        self,
        params: CrazyflieParams = CF2X,
        drag: bool = True,
        rotor_time_constants: tuple[float, float] | str | None = None,
        model: str = "crazyflie",
        num_drones: int = 1,
    ) -> None:
        if model not in MODELS:
            raise ValueError(f"model must be one of {MODELS}, got {model!r}")
        if not isinstance(params, CrazyflieParams):
            raise ValueError(f"params must be a gym_quad_adv.crazyflie.CrazyflieParams, got {params!r}")
        if model == "ours" and drag:
            raise ValueError(
                "L2F simulates no rotor drag: model='ours' (our drone in L2F's integrator) needs drag=False"
            )
        if isinstance(num_drones, bool) or int(num_drones) != num_drones or num_drones < 1:
            raise ValueError(f"num_drones must be a positive integer, got {num_drones!r}")
        l2f = _import_l2f()
        self.num_drones = int(num_drones)
        super().__init__(params=params, drag=False, rotor_time_constants=None)  # no RotorLag of ours
        self.model_name = model
        self._l2f = l2f
        self._device, self._env, self._rng = l2f.Device(), l2f.Environment(), l2f.Rng()
        l2f.initialize_environment(self._device, self._env)
        l2f.initialize_rng(self._device, self._rng, 0)
        self._parameters = l2f.Parameters()
        l2f.initial_parameters(self._device, self._env, self._parameters)
        time_constants = self._configure(rotor_time_constants)
        #: ``(rise_s, fall_s)`` of L2F's rotor model, or ``None`` (rotor speed pinned to the command)
        self.rotor_time_constants = time_constants
        self.l2f_model = self._read_model(time_constants)
        self._hover_x = self.l2f_model.hover_rotor_speed(self.params.gravity)
        self._states = [l2f.State() for _ in range(self.num_drones)]
        self._next = l2f.State()
        for state in self._states:
            l2f.initial_state(self._device, self._env, self._parameters, state)
        self._x = np.full((self.num_drones, 4), self._hover_x)  # the rotor speeds with a lag (x)

    # -- parameters ----------------------------------------------------------------------------------
    def _json(self) -> dict[str, Any]:
        return json.loads(self._l2f.parameters_to_json(self._device, self._env, self._parameters))

    def _configure(self, rotor_time_constants: Any) -> tuple[float, float] | None:
        """Set L2F's dynamics (model, substep, gravity, rotor model) and return the time constants."""
        values = self._json()
        dynamics = values["dynamics"]
        dynamics["J"] = _diagonal_from_inverse(dynamics["J_inv"]).tolist()  # the printed J has lost digits
        if self.model_name == "ours":
            _ours_dynamics(dynamics, self.params)
        _check_layout(dynamics)
        time_constants = _time_constants(rotor_time_constants, dynamics)
        if time_constants is not None:
            dynamics["rotor_time_constants_rising"] = [time_constants[0]] * 4
            dynamics["rotor_time_constants_falling"] = [time_constants[1]] * 4
        dynamics["gravity"] = [0.0, 0.0, -self.params.gravity]
        dynamics["action_limit"] = {"min": 0.0, "max": 1.0}
        values["integration"]["dt"] = 1.0 / PHYSICS_HZ
        values["mdp"]["action_noise"]["normalized_rpm"] = 0.0
        self._l2f.parameters_from_json(self._device, self._env, json.dumps(values), self._parameters)
        return time_constants

    def _read_model(self, time_constants: tuple[float, float] | None) -> L2FModel:
        """What L2F now integrates, read back (the command map inverts this thrust curve)."""
        values = self._json()
        dynamics = values["dynamics"]
        if not math.isclose(values["integration"]["dt"], 1.0 / PHYSICS_HZ, rel_tol=1e-4):
            raise RuntimeError(f"l2f kept its integration dt {values['integration']['dt']}, not 1/240 s")
        curves = {tuple(c) for c in dynamics["rotor_thrust_coefficients"]}
        constants = set(dynamics["rotor_torque_constants"])
        if len(curves) != 1 or len(constants) != 1:
            raise RuntimeError("this backend needs one thrust curve and one torque constant for all rotors")
        return L2FModel(
            mass=float(dynamics["mass"]),
            inertia=tuple(np.diag(_diagonal_from_inverse(dynamics["J_inv"])).tolist()),
            thrust_curve=tuple(float(c) for c in curves.pop()),
            torque_constant=float(constants.pop()),
            rotor_positions=tuple(tuple(float(v) for v in p) for p in dynamics["rotor_positions"]),
            yaw_directions=tuple(float(t[2]) for t in dynamics["rotor_torque_directions"]),
            time_constants=(
                float(dynamics["rotor_time_constants_rising"][0]),
                float(dynamics["rotor_time_constants_falling"][0]),
            ),
        )

    def set_model(self, params: CrazyflieParams, rotor_time_constants: Any = None, index: Any = None) -> None:
        """Not available: L2F's model is fixed at construction (build another backend instead)."""
        raise NotImplementedError(
            "the l2f backend simulates the model it was built with: model randomisation needs the numpy or "
            "pybullet backend"
        )

    # -- the command map -----------------------------------------------------------------------------
    def rotor_command(self, rpm: np.ndarray) -> np.ndarray:
        """L2F's normalised rotor speeds ``x`` for our commanded ``rpm``: same thrust, ``K_F rpm^2``."""
        rpm = np.asarray(rpm, dtype=np.float64)
        return self.l2f_model.rotor_speed_for(self.params.k_f * rpm * rpm)

    def _rpm_of(self, x: np.ndarray) -> np.ndarray:
        """Our RPM whose thrust ``K_F rpm^2`` equals L2F's at ``x`` (the inverse of :meth:`rotor_command`)."""
        return np.sqrt(np.maximum(self.l2f_model.thrust(x), 0.0) / self.params.k_f)

    @property
    def rotor_speed(self) -> np.ndarray | None:
        """L2F's rotor speeds as our RPM of the same thrust (``(4,)`` or ``(N, 4)``); ``None`` when pinned."""
        if self.rotor_time_constants is None:
            return None
        rpm = self._rpm_of(self._x)
        return rpm[0] if self.num_drones == 1 else rpm

    def set_rotor_speed(self, rpm: np.ndarray, index: Any = None) -> None:
        """Set the rotor speeds (our RPM, mapped to L2F's ``x`` by thrust); needs L2F's rotor model."""
        rpm = checked_rotor_speed(rpm, has_dynamics=self.rotor_time_constants is not None)
        self._x[slice(None) if index is None else index] = self.rotor_command(rpm)

    # -- the interface -------------------------------------------------------------------------------
    def _batch(self, array: Any, width: int, name: str) -> np.ndarray:
        array = np.asarray(array, dtype=np.float64)
        if array.shape == (width,) and self.num_drones == 1:
            array = array[None]
        expected = (self.num_drones, width)
        if array.shape != expected:
            shape = (width,) if self.num_drones == 1 else expected
            raise ValueError(f"{name} must have shape {shape}, got {array.shape}")
        if not np.all(np.isfinite(array)):
            raise ValueError(f"{name} must be finite, got {array.tolist()}")
        return array

    def reset(self, state: np.ndarray) -> None:
        states = self._batch(state, STATE_DIM, "state")
        norms = np.linalg.norm(states[:, QUATERNION], axis=1)
        if np.any(norms < 1e-9):
            raise ValueError("the state's quaternion must be nonzero")
        l2f = self._l2f
        for row, norm, l2f_state in zip(states, norms, self._states, strict=True):
            l2f.initial_state(self._device, self._env, self._parameters, l2f_state)
            l2f_state.position = row[0:3].tolist()
            l2f_state.linear_velocity = row[3:6].tolist()
            l2f_state.orientation = (row[QUATERNION] / norm).tolist()
            l2f_state.angular_velocity = row[10:13].tolist()
        self._x[:] = self._hover_x  # rotors at the simulated drone's hover speed, as every backend

    def step(self, rpm: np.ndarray, w_body: np.ndarray) -> None:
        command = self.rotor_command(self._batch(rpm, 4, "rpm"))
        w_body = self._batch(w_body, 3, "w_body")
        for i in range(self.num_drones):
            self._step_drone(i, command[i], w_body[i])

    def _step_drone(self, i: int, x_command: np.ndarray, w_body: np.ndarray) -> None:
        """``substeps`` L2F steps of drone ``i`` with the rotor command ``x`` and the force ``w`` held."""
        l2f, state, nxt = self._l2f, self._states[i], self._next
        action = (2.0 * x_command - 1.0).tolist()  # [0, 1] -> L2F's [-1, 1] (its action_limit is [0, 1])
        pinned = self.rotor_time_constants is None
        half_kick = (0.5 / PHYSICS_HZ / self.l2f_model.mass) * w_body if np.any(w_body) else None
        x = x_command.tolist() if pinned else self._x[i].tolist()
        for _ in range(self.substeps):
            state.rpm = x  # pinned: the lag's derivative is zero, the speed stays at the command
            if half_kick is not None:
                _kick(state, half_kick)
            l2f.step(self._device, self._env, self._parameters, state, action, nxt, self._rng)
            state, nxt = nxt, state
            if half_kick is not None:
                _kick(state, half_kick)
            if not pinned:
                x = state.rpm.tolist()
        self._states[i], self._next = state, nxt
        if not pinned:
            self._x[i] = x

    @property
    def state(self) -> np.ndarray:
        rows = np.array([_read(s) for s in self._states])
        rows[:, QUATERNION] = canonical_quaternion(rows[:, QUATERNION])
        return rows[0] if self.num_drones == 1 else rows


def _kick(state: Any, half_kick: np.ndarray) -> None:
    """``v <- v + R(q) a`` for the body-frame velocity change ``a`` (half a substep's ``w / m``)."""
    q = tuple(state.orientation.tolist())
    dv = rotate(q, tuple(half_kick.tolist()))
    v = state.linear_velocity.tolist()
    state.linear_velocity = [v[0] + dv[0], v[1] + dv[1], v[2] + dv[2]]


def _read(state: Any) -> list[float]:
    """An L2F state in our 13-vector layout (float64), quaternion ``(w, x, y, z)`` as L2F keeps it."""
    return [
        *state.position.tolist(),
        *state.linear_velocity.tolist(),
        *state.orientation.tolist(),
        *state.angular_velocity.tolist(),
    ]
