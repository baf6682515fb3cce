"""``QuadTrack-v0``: a Crazyflie 2.0 tracking a moving target, as in the paper's quadrotor application."""

from __future__ import annotations

import math
import os
import struct
from typing import Any

import gymnasium as gym
import numpy as np
from gymnasium import spaces
from gymnasium.error import ResetNeeded

from gym_quad_adv.checks import all_finite, check_options, check_seed
from gym_quad_adv.cost import PAPER_COST, CostWeights
from gym_quad_adv.crazyflie import CF2X, HOVER_RPM, MAX_RPM, CrazyflieParams
from gym_quad_adv.physics import CONTROL_HZ, STATE_DIM, PhysicsBackend, make_backend
from gym_quad_adv.trajectories import TRAJECTORIES, Trajectory, make_trajectory, random_trajectories

__all__ = [
    "DEFAULT_EPISODE_STEPS",
    "RESET_OPTIONS",
    "FlatFrameStack",
    "QuadTrackEnv",
    "action_to_rpm",
    "rpm_to_action",
]

#: default episode length: 480 control steps = 10 s at 48 Hz (one lap of Traj (1) and Traj (2))
DEFAULT_EPISODE_STEPS = 480
#: the keys ``reset(options=...)`` accepts
RESET_OPTIONS = ("trajectory", "position", "velocity", "attitude", "body_rates")
_RESET_OPTION_SET = frozenset(RESET_OPTIONS)
_NO_FORCE = (0.0, 0.0, 0.0)

_CHUNK = 48  # target evaluation chunk: 1 s of control steps
_CHUNK_STEPS = np.arange(_CHUNK)
# a pooled random target's first chunk: 0.5 s, which covers most episodes that end early (random actions,
# a failing policy); those that go on compute _CHUNK steps at a time (numpy's cost is mostly per call)
_FIRST_CHUNK_STEPS = np.arange(24)
_POOL = 64  # random targets drawn at once
_RING_ROWS = 64  # frames the observation ring holds beyond the stack
_FRAME = struct.Struct(f"{STATE_DIM}f")  # one frame, as the float32 observation holds it
_VECTORS = struct.Struct("9d")  # info's position, target position and disturbance
_VECTOR_ROWS = 64  # steps whose info vectors one block holds
_CACHE_STEPS = 4800  # fixed targets of episodes up to 100 s are evaluated once for the whole episode
_H = HOVER_RPM
_UP = MAX_RPM - HOVER_RPM


def action_to_rpm(action: np.ndarray) -> np.ndarray:
    """Map normalized actions in ``[-1, 1]`` to motor speeds, piecewise linearly (out-of-range is clipped).

    ``-1 -> 0``, ``0 -> HOVER_RPM`` (14475.8), ``1 -> MAX_RPM`` (21713.7): ``rpm = H (1 + a)`` for
    ``a <= 0`` and ``rpm = H + a (MAX - H)`` for ``a > 0``. Works on any shape.
    """
    a = np.clip(np.asarray(action, dtype=np.float64), -1.0, 1.0)
    return np.where(a <= 0.0, _H * (1.0 + a), _H + a * _UP)


def rpm_to_action(rpm: np.ndarray) -> np.ndarray:
    """The inverse of :func:`action_to_rpm` (speeds outside ``[0, MAX_RPM]`` are clipped)."""
    r = np.clip(np.asarray(rpm, dtype=np.float64), 0.0, MAX_RPM)
    return np.where(r <= _H, r / _H - 1.0, (r - _H) / _UP)


def _rpms(action: list[float]) -> list[float]:
    """:func:`action_to_rpm` on 4 plain floats (each clipped to ``[-1, 1]`` first), in one call.

    Written out per motor on purpose: a comprehension's frame costs more than the four expressions.
    """
    a0, a1, a2, a3 = action
    return [
        (_H * (1.0 + a0) if a0 > -1.0 else 0.0) if a0 <= 0.0 else (_H + a0 * _UP if a0 < 1.0 else MAX_RPM),
        (_H * (1.0 + a1) if a1 > -1.0 else 0.0) if a1 <= 0.0 else (_H + a1 * _UP if a1 < 1.0 else MAX_RPM),
        (_H * (1.0 + a2) if a2 > -1.0 else 0.0) if a2 <= 0.0 else (_H + a2 * _UP if a2 < 1.0 else MAX_RPM),
        (_H * (1.0 + a3) if a3 > -1.0 else 0.0) if a3 <= 0.0 else (_H + a3 * _UP if a3 < 1.0 else MAX_RPM),
    ]


def _quat_from_rpy(roll: float, pitch: float, yaw: float) -> list[float]:
    """:func:`gym_quad_adv.physics.base.euler_to_quat` on plain floats."""
    cr, sr = math.cos(0.5 * roll), math.sin(0.5 * roll)
    cp, sp = math.cos(0.5 * pitch), math.sin(0.5 * pitch)
    cy, sy = math.cos(0.5 * yaw), math.sin(0.5 * yaw)
    return [
        cr * cp * cy + sr * sp * sy,
        sr * cp * cy - cr * sp * sy,
        cr * sp * cy + sr * cp * sy,
        cr * cp * sy - sr * sp * cy,
    ]


def _add(a: list[float], b: list[float]) -> list[float]:
    return [a[0] + b[0], a[1] + b[1], a[2] + b[2]]


def _vector(value: Any, size: int, name: str) -> list[float]:
    array = np.asarray(value, dtype=np.float64)
    if array.shape != (size,) or not np.all(np.isfinite(array)):
        raise ValueError(f"reset option {name!r} must be a finite vector of shape ({size},), got {value!r}")
    return array.tolist()


def _attitude(value: Any) -> list[float]:
    """The ``attitude`` reset option, ``(roll, pitch, yaw)`` or ``(w, x, y, z)``, as a unit quaternion."""
    array = np.asarray(value, dtype=np.float64)
    if array.shape == (3,) and np.all(np.isfinite(array)):
        return _quat_from_rpy(*array.tolist())
    if array.shape == (4,) and np.all(np.isfinite(array)) and np.linalg.norm(array) > 1e-9:
        return (array / np.linalg.norm(array)).tolist()
    raise ValueError(
        "reset option 'attitude' must be (roll, pitch, yaw) in rad or a nonzero quaternion (w, x, y, z), "
        f"got {value!r}"
    )


class QuadTrackEnv(gym.Env):
    r"""A Crazyflie 2.0 quadrotor tracks a moving target under an external force.

    ## Description

    The quadrotor application of *Robust Deterministic Policy Gradient for Disturbance Attenuation and
    Its Application to Quadrotor Control*: a Crazyflie 2.0 (X configuration, 27 g) simulated by pybullet
    at 240 Hz must follow a target point moving along a smooth 3-D trajectory, commanding its four motor
    speeds at 48 Hz (5 physics substeps per action), while an external force ``w`` pushes it along its
    body axes. The world is free space (no ground). The model (thrust, yaw torque, rotor drag, gravity,
    disturbance) is documented in :mod:`gym_quad_adv.physics.base` and :mod:`gym_quad_adv.crazyflie`.

    ``gymnasium.make("QuadTrack-v0")`` returns this environment with ``frame_stack=4`` (the last 4
    observations, flattened: those of gymnasium's ``FrameStackObservation`` + ``FlattenObservation``),
    inside the :class:`~gym_quad_adv.wrappers.DisturbanceChannel` that offers ``disturbance_space`` and
    ``step([u, w])``. This class takes ``w`` through its hook :meth:`set_disturbance`, or through the
    channel's fused entry point :meth:`step_with_disturbance`. ``step()`` before the first ``reset()``
    raises ``gymnasium.error.ResetNeeded``.

    ## Action Space

    ``Box(-1, 1, (4,), float32)``: one normalized speed per motor, in the motor order of
    :mod:`gym_quad_adv.crazyflie` (0 front-right CCW, 1 back-right CW, 2 back-left CCW, 3 front-left CW).
    :meth:`action_to_rpm` maps it piecewise linearly onto the paper's range ``[0, MAX_RPM]``:

    | action ``a`` | motor speed (RPM) |
    | --- | --- |
    | -1 | 0 |
    | 0 | HOVER_RPM = 14475.8 (thrust = weight) |
    | 1 | MAX_RPM = 21713.7 (thrust-to-weight 2.25) |

    Out-of-range values are clipped to ``[-1, 1]``. A NaN or infinite value, or a wrong shape, raises
    ``ValueError``. :meth:`rpm_to_action` is the inverse.

    ## Observation Space

    This class: ``Box(-inf, inf, (13,), float32)``, the paper's state ``x_k``; ``gymnasium.make`` stacks
    the last 4 (oldest first, newest in ``obs[-13:]``) into ``(52,)``:

    | index | observation | unit |
    | --- | --- | --- |
    | 0-2 | ``e_p = p_target - p`` (world frame) | m |
    | 3-5 | ``e_v = v_target - v`` (world frame) | m/s |
    | 6-9 | attitude quaternion ``(w, x, y, z)``, body to world, ``w >= 0`` | -- |
    | 10-12 | body rates ``omega`` (body frame, FLU: roll, pitch, yaw rates) | rad/s |

    ## Rewards

    ``reward = -c_user`` with ``c_user = alpha ||e_p||^2 + beta ||e_v||^2 + epsilon ||(roll, pitch, yaw)||^2
    + c_tr`` evaluated on the state reached by the step (:mod:`gym_quad_adv.cost`; the paper's alpha = 10,
    beta = 1, epsilon = 1, zeta = 1000). ``info`` holds each term: ``cost_position``, ``cost_velocity``,
    ``cost_angle``, ``cost_penalty`` (``c_tr``) and ``cost_user`` (their sum), plus ``failure`` (bool),
    ``time`` (s), ``position`` and ``target_position`` (m), and after a step ``disturbance``, the force ``w``
    applied during it (N). The game's ``eta^2 ||w||^2`` is never added.

    ## Starting State

    The target is drawn (``trajectory="random"``) or fixed, and evaluated at ``t = 0``. The drone starts
    at the target's position and velocity plus ``U(-0.2, 0.2)`` m and m/s per axis, with roll, pitch and
    yaw ``U(-0.2, 0.2)`` rad and body rates ``U(-0.2, 0.2)`` rad/s, all ranges times
    ``reset_noise_scale``. ``reset(seed=..., options=...)`` can set any part exactly:

    | option | value |
    | --- | --- |
    | ``trajectory`` | a name (as for the ``trajectory`` argument) or a ``Trajectory`` |
    | ``position`` | ``(3,)`` m, world frame |
    | ``velocity`` | ``(3,)`` m/s, world frame |
    | ``attitude`` | ``(roll, pitch, yaw)`` in rad, or a quaternion ``(w, x, y, z)`` |
    | ``body_rates`` | ``(3,)`` rad/s, body frame |

    The same seed gives the same target, start and episode (the disturbance channel seeds its own draws
    from the same seed).

    ## Episode End

    ### Termination
    On failure: ``||e_p|| >= 5`` m, or ``|roll| >= pi/2`` or ``|pitch| >= pi/2`` (the body z axis points
    sideways or down). That step's cost includes the penalty ``zeta``.

    ### Truncation
    After ``episode_steps`` control steps (default 480 = 10 s).

    ## Arguments

    | argument | default | meaning |
    | --- | --- | --- |
    | ``trajectory`` | ``"random"`` | ``"random"``, ``"traj1"``, ``"traj2"``, ``"hover"``, a ``Trajectory`` |
    | ``episode_steps`` | 480 | control steps per episode (48 per second) |
    | ``drag`` | True | apply the rotor drag |
    | ``alpha``, ``beta``, ``epsilon``, ``zeta`` | 10, 1, 1, 1000 | cost weights |
    | ``max_position_error`` | 5.0 | failure threshold on ``||e_p||`` (m) |
    | ``reset_noise_scale`` | 1.0 | scale of the start's random perturbation |
    | ``hover_probability`` | 0.25 | share of hover points among random targets |
    | ``params`` | ``CF2X`` | the simulated drone's parameters (a changed copy models a mismatch) |
    | ``backend`` | ``"pybullet"`` | physics backend |
    | ``frame_stack`` | 1 | observations stacked, oldest first (``gymnasium.make`` passes 4) |
    | ``render_mode`` | None | ``"rgb_array"`` (frames for video), ``"human"`` (a window; needs a display) |
    | ``render_size`` | (480, 360) | frame width and height in pixels |
    | ``camera_distance`` | 1.0 | half-width of the view around the drone (m); the camera follows the drone |

    ``render()`` draws the drone's arms and rotors in their true attitude (4x life size), its thrust axis,
    the applied force, the target, the target's next 2 s and the flown path (:mod:`gym_quad_adv.rendering`,
    matplotlib from the state, so on either backend and without a display). With ``render_mode=None``
    nothing is kept or drawn per step.

    ``gymnasium.make("QuadTrack-v0", ...)`` also takes ``disturbance`` (``"none"``, ``"uniform"``,
    ``"constant"``, ``"gusts"``, ``"sinusoid"``; default ``"none"``), ``disturbance_bound`` (N, default
    0.1, the paper's training bound; its evaluation uses ``"uniform"`` with 0.2), ``disturbance_kwargs``
    and ``frame_stack`` (default 4; 1 gives the plain 13-vector). Invalid values raise ``ValueError``.

    ## Version History

    * v0: initial version.
    """

    metadata = {"render_modes": ["human", "rgb_array"], "render_fps": CONTROL_HZ}  # noqa: RUF012

    #: number of components of the external force ``w`` (body-frame x, y, z, in N)
    disturbance_dim = 3

    def __init__(
        self,
        trajectory: str | Trajectory = "random",
        episode_steps: int = DEFAULT_EPISODE_STEPS,
        drag: bool = True,
        alpha: float = PAPER_COST.alpha,
        beta: float = PAPER_COST.beta,
        epsilon: float = PAPER_COST.epsilon,
        zeta: float = PAPER_COST.zeta,
        max_position_error: float = PAPER_COST.max_position_error,
        reset_noise_scale: float = 1.0,
        hover_probability: float = 0.25,
        params: CrazyflieParams = CF2X,
        backend: str = "pybullet",
        frame_stack: int = 1,
        render_mode: str | None = None,
        render_size: tuple[int, int] = (480, 360),
        camera_distance: float = 1.0,
    ) -> None:
        if render_mode not in (None, *self.metadata["render_modes"]):
            raise ValueError(f"render_mode must be None, 'rgb_array' or 'human', got {render_mode!r}")
        self.render_mode = render_mode
        self._render_options = (render_size, camera_distance)
        self._renderer: Any = None
        self._window: Any = None  # the matplotlib image of render_mode="human"
        self._flown: list[list[float]] | None = None  # positions since reset, kept only when rendering
        self._last_force: list[float] | tuple[float, ...] = _NO_FORCE  # w of the last step
        if not (isinstance(trajectory, Trajectory) or trajectory in TRAJECTORIES):
            raise ValueError(
                f"unknown trajectory {trajectory!r}; choose one of {list(TRAJECTORIES)} or a Trajectory"
            )
        if isinstance(trajectory, Trajectory) and trajectory.batch_shape != ():
            raise ValueError(
                f"QuadTrackEnv flies one trajectory; got a batch of shape {trajectory.batch_shape}"
            )
        if int(episode_steps) != episode_steps or episode_steps < 1:
            raise ValueError(f"episode_steps must be a positive integer, got {episode_steps!r}")
        if not (math.isfinite(reset_noise_scale) and reset_noise_scale >= 0):
            raise ValueError(f"reset_noise_scale must be a finite number >= 0, got {reset_noise_scale!r}")
        if not 0.0 <= hover_probability <= 1.0:
            raise ValueError(f"hover_probability must be in [0, 1], got {hover_probability!r}")
        if int(frame_stack) != frame_stack or frame_stack < 1:
            raise ValueError(f"frame_stack must be a positive integer, got {frame_stack!r}")
        if not isinstance(drag, (bool, np.bool_)):
            raise ValueError(f"drag must be True or False, got {drag!r}")
        if not isinstance(params, CrazyflieParams):
            raise ValueError(
                f"params must be a gym_quad_adv.crazyflie.CrazyflieParams (CF2X, or a changed copy of it), "
                f"got {params!r}"
            )
        self.cost_weights = CostWeights(alpha, beta, epsilon, zeta, max_position_error)
        self.trajectory = trajectory
        self.episode_steps = int(episode_steps)
        self.reset_noise_scale = float(reset_noise_scale)
        self.hover_probability = float(hover_probability)
        self.params = params
        self.dt = 1.0 / CONTROL_HZ
        self.frame_stack = int(frame_stack)

        self.action_space = spaces.Box(-1.0, 1.0, shape=(4,), dtype=np.float32)
        self.observation_space = spaces.Box(
            -np.inf, np.inf, shape=(STATE_DIM * self.frame_stack,), dtype=np.float32
        )

        self.backend: PhysicsBackend = make_backend(backend, params=params, drag=drag)
        self._w: tuple[float, ...] | list[float] = _NO_FORCE
        self._step_index = 0
        self._state = [0.0] * STATE_DIM
        # The stacked frames live in a ring of rows, written in order, and the observation is a copy of the
        # last frame_stack rows (so a caller that edits it cannot change the next one). When the ring is
        # full, its newest frame_stack - 1 rows move to its start. Every view is made once: numpy's cost
        # is per call, and a ring saves shifting the stack at every step.
        n = self.frame_stack
        ring_rows = n - 1 + max(_RING_ROWS, n)
        ring = np.zeros((ring_rows, STATE_DIM), dtype=np.float32)
        flat = ring.reshape(-1)
        self._ring_rows = list(ring)  # row i: the frame written at slot i
        self._ring_windows = [flat[(i + 1 - n) * STATE_DIM : (i + 1) * STATE_DIM] for i in range(ring_rows)]
        self._ring_first = ring[:n]  # filled with the first frame at reset
        self._ring_bytes, self._ring_size = memoryview(ring).cast("B"), ring_rows  # frames are packed in
        self._ring_head, self._ring_tail = ring[: n - 1], ring[ring_rows - n + 1 :]
        self._ring_index = -1  # the newest frame's row; -1 until reset has filled the first window
        self._new_vector_block()
        # gymnasium.make's OrderEnforcing layer is switched off for QuadTrack-v0 (it costs a layer per
        # step); the environment enforces reset-before-step itself
        self._needs_reset = True
        self._closed = False
        self.current_trajectory: Trajectory | None = None
        # the target, 6 floats [p, v] per control step from step _table_start on (Trajectory.table)
        self._table_start = 0
        self._table: list[float] = []
        self._episode_table: tuple[Trajectory | None, list[float]] = (None, [])  # a fixed target's
        self._random_pool: list[tuple[Trajectory, list[float]]] = []
        self._pool_table: list[float] | None = None
        self._set_trajectory(make_trajectory("hover"))

    @property
    def cost_weights(self) -> CostWeights:
        """The weights and failure thresholds of ``c_user`` (settable)."""
        return self._cost_weights

    @cost_weights.setter
    def cost_weights(self, weights: CostWeights) -> None:
        if not isinstance(weights, CostWeights):
            raise ValueError(f"cost_weights must be a gym_quad_adv.cost.CostWeights, got {weights!r}")
        self._cost_weights = weights
        # the per-step path reads them as plain floats (attribute lookups cost per step)
        self._cost_terms = (
            weights.alpha, weights.beta, weights.epsilon, weights.zeta, weights.max_position_error,
            weights.max_tilt,
        )  # fmt: skip

    # -- the disturbance channel's hook ---------------------------------------------------------------
    def set_disturbance(self, w: np.ndarray) -> None:
        """Apply the body-frame force ``w`` (N, shape ``(3,)``) during the next :meth:`step` only.

        The :class:`~gym_quad_adv.wrappers.DisturbanceChannel` calls this before every step (and clips
        ``w`` to its bound first); without a call, the next step has no disturbance.
        """
        array = w if type(w) is np.ndarray else np.asarray(w, dtype=np.float64)
        values = array.tolist()
        if array.shape != (3,) or not all_finite(values):
            raise ValueError(f"the disturbance must be a finite vector of 3 forces (N), got {w!r}")
        self._w = values

    # -- action mapping -------------------------------------------------------------------------------
    @staticmethod
    def action_to_rpm(action: np.ndarray) -> np.ndarray:
        """Normalized action(s) to RPM: ``-1 -> 0``, ``0 -> HOVER_RPM``, ``1 -> MAX_RPM`` (clipped)."""
        return action_to_rpm(action)

    @staticmethod
    def rpm_to_action(rpm: np.ndarray) -> np.ndarray:
        """RPM to normalized action(s), the inverse of :meth:`action_to_rpm` (clipped to the range)."""
        return rpm_to_action(rpm)

    # -- gymnasium API --------------------------------------------------------------------------------
    def reset(
        self, *, seed: int | None = None, options: dict[str, Any] | None = None
    ) -> tuple[np.ndarray, dict[str, Any]]:
        check_seed(seed)
        if self._closed:
            raise RuntimeError("QuadTrackEnv: the env was closed; make a new one with gymnasium.make")
        check_options(options, example="{'position': [0, 0, 1]}")
        super().reset(seed=seed)
        options = options or {}
        if options and not set(options) <= _RESET_OPTION_SET:
            unknown = sorted(set(options) - _RESET_OPTION_SET)
            raise ValueError(f"unknown reset option(s) {unknown}; QuadTrackEnv accepts {list(RESET_OPTIONS)}")
        rng = self.np_random
        spec = options.get("trajectory", self.trajectory)
        if seed is not None:
            self._random_pool.clear()  # the pool came from the previous generator
        if spec == "random":
            trajectory = self._draw_random(rng)
        else:
            trajectory = make_trajectory(spec, rng)
            if trajectory.batch_shape != ():
                raise ValueError(
                    f"reset option 'trajectory' must be a single trajectory, got {trajectory.batch_shape}"
                )
        self._set_trajectory(trajectory)

        # the start's perturbation is always drawn, so an option does not shift the other draws
        scale = 0.4 * self.reset_noise_scale
        u = [scale * (x - 0.5) for x in rng.random(12).tolist()]  # U(-0.2, 0.2) * reset_noise_scale
        target = self._target(0)  # [p, v] at t = 0
        if "position" in options:
            position = _vector(options["position"], 3, "position")
        else:
            position = [target[0] + u[0], target[1] + u[1], target[2] + u[2]]
        if "velocity" in options:
            velocity = _vector(options["velocity"], 3, "velocity")
        else:
            velocity = [target[3] + u[3], target[4] + u[4], target[5] + u[5]]
        attitude = _attitude(options["attitude"]) if "attitude" in options else _quat_from_rpy(*u[6:9])
        rates = _vector(options["body_rates"], 3, "body_rates") if "body_rates" in options else u[9:12]

        self.backend.reset([*position, *velocity, *attitude, *rates])
        self._state = self.backend.state_list()
        if self.render_mode is not None:
            self._flown = [self._state[:3]]
            self._last_force = _NO_FORCE
        self._step_index = 0
        self._w = _NO_FORCE
        self._needs_reset = False
        self._ring_index = -1  # _observe fills the first window with the first frame
        observation, info = self._observe(_NO_FORCE)
        del info["disturbance"]  # no step, no force applied
        info["time"] = 0.0
        info["trajectory"] = trajectory.name
        return observation, info

    def step(self, action: np.ndarray) -> tuple[np.ndarray, float, bool, bool, dict[str, Any]]:
        if type(action) is np.ndarray and action.shape == (4,):
            values = action.tolist()
        else:
            array = np.asarray(action, dtype=np.float64)
            if array.shape != (4,):
                raise ValueError(
                    f"action must have shape (4,) (one value per motor), got shape {array.shape}"
                )
            values = array.tolist()
        if not all_finite(values):
            raise ValueError(f"action contains NaN or infinite values: {action!r}")
        return self.step_with_disturbance(values, self._w)

    def step_with_disturbance(
        self, action: list[float], w: list[float] | tuple[float, ...]
    ) -> tuple[np.ndarray, float, bool, bool, dict[str, Any]]:
        """:meth:`step` with the force ``w`` (N) for this step, both already checked: finite floats, ``w``
        in its bound.

        The disturbance channel's fused entry point (see :mod:`gym_quad_adv.wrappers`): it has validated
        and clipped both, so this path skips :meth:`set_disturbance` and the action checks.
        """
        if self._needs_reset:
            if self._closed:
                raise ResetNeeded("QuadTrackEnv: the env was closed; make a new one with gymnasium.make")
            raise ResetNeeded("QuadTrackEnv: call reset() before step()")
        self._w = _NO_FORCE  # a set_disturbance() pending from before is superseded by this w
        self.backend.step(_rpms(action), w)
        self._state = self.backend.state_list()
        if self._flown is not None:
            self._flown.append(self._state[:3])
            self._last_force = w
        self._step_index = k = self._step_index + 1
        observation, info = self._observe(w)
        info["time"] = k * self.dt
        return observation, -info["cost_user"], info["failure"], k >= self.episode_steps, info

    def render(self) -> np.ndarray | None:
        """The current frame: ``(H, W, 3)`` ``uint8`` for ``render_mode="rgb_array"``; a window for
        ``"human"`` (needs a display). See :mod:`gym_quad_adv.rendering` for what it shows."""
        if self.render_mode is None:
            gym.logger.warn(
                "render() called without a render_mode; make the env with render_mode='rgb_array'"
            )
            return None
        if (
            self.render_mode == "human"
            and not os.environ.get("DISPLAY")
            and not os.environ.get("WAYLAND_DISPLAY")
        ):
            raise RuntimeError(
                "render_mode='human' needs a display, and none is set (DISPLAY is empty); use "
                "render_mode='rgb_array' and save the frames (python -m sb3_robust.record_video: an mp4)"
            )
        if self._renderer is None:
            from gym_quad_adv.rendering import QuadRenderer

            (width, height), distance = self._render_options
            self._renderer = QuadRenderer(width=width, height=height, camera_distance=distance)
        assert self.current_trajectory is not None
        k = self._step_index
        ahead = self.current_trajectory.sample((k + np.arange(0, 97, 4)) * self.dt)[0]  # the next 2 s
        frame = self._renderer.render(
            np.asarray(self._state),
            target=np.asarray(self._target(k)[:3]),
            path_ahead=ahead,
            flown=np.asarray(self._flown) if self._flown else None,
            disturbance=np.asarray(self._last_force),
            title=f"t = {k * self.dt:.2f} s",
        )
        if self.render_mode == "rgb_array":
            return frame
        import matplotlib.pyplot as plt

        if self._window is None:
            self._window = plt.imshow(frame)
            plt.axis("off")
        else:
            self._window.set_data(frame)
        plt.pause(self.dt)
        return None

    def close(self) -> None:
        self.backend.close()
        self._closed = self._needs_reset = True
        if self._renderer is not None:
            self._renderer.close()
            self._renderer = None

    # -- internals ------------------------------------------------------------------------------------
    def _observe(self, w: list[float] | tuple[float, ...]) -> tuple[np.ndarray, dict[str, Any]]:
        """The observation (the last ``frame_stack`` frames ``[e_p, e_v, q, omega]``) and the ``info``.

        The per-step path, written for CPython's and numpy's per-call costs (numpy's cost on a 3-vector is
        its call, not the arithmetic, and the environment must keep half the bare-physics speed):
        the cost is :func:`~gym_quad_adv.cost.user_cost_scalar` and the angles
        :func:`~gym_quad_adv.physics.base.quat_to_euler`, inlined on plain floats (the tests check both
        against the vectorized :func:`~gym_quad_adv.cost.user_cost`); the new frame is packed into a
        ring of frames whose views are made once; and ``info``'s three vectors (the position, the
        target's position and the applied force ``w``) are one row of a block of fresh arrays
        (:meth:`_new_vector_block`).
        """
        px, py, pz, vx, vy, vz, qw, qx, qy, qz, ox, oy, oz = self._state
        j, table = 6 * (self._step_index - self._table_start), self._table
        if 0 <= j < len(table):  # the common case, inlined: _target costs a call
            tx, ty, tz, tvx, tvy, tvz = table[j : j + 6]
        else:
            tx, ty, tz, tvx, tvy, tvz = self._target(self._step_index)
        ex, ey, ez, evx, evy, evz = tx - px, ty - py, tz - pz, tvx - vx, tvy - vy, tvz - vz
        # roll, pitch, yaw of R = Rz(yaw) Ry(pitch) Rx(roll), as quat_to_euler (asin's argument clamped)
        sin_pitch = 2.0 * (qw * qy - qx * qz)
        roll = math.atan2(2.0 * (qw * qx + qy * qz), 1.0 - 2.0 * (qx * qx + qy * qy))
        pitch = math.asin(1.0 if sin_pitch > 1.0 else -1.0 if sin_pitch < -1.0 else sin_pitch)
        yaw = math.atan2(2.0 * (qw * qz + qx * qy), 1.0 - 2.0 * (qy * qy + qz * qz))
        # c_user = alpha |e_p|^2 + beta |e_v|^2 + epsilon |rpy|^2 + c_tr, as user_cost_scalar
        alpha, beta, epsilon, zeta, max_position_error, max_tilt = self._cost_terms
        position_sq = ex * ex + ey * ey + ez * ez
        failure = (
            math.sqrt(position_sq) >= max_position_error or abs(roll) >= max_tilt or abs(pitch) >= max_tilt
        )
        c_p = alpha * position_sq
        c_v = beta * (evx * evx + evy * evy + evz * evz)
        c_rho = epsilon * (roll * roll + pitch * pitch + yaw * yaw)
        c_tr = zeta if failure else 0.0
        i = self._ring_index + 1
        if i == 0:  # reset: every slot of the stack holds the first frame
            self._ring_first[...] = [ex, ey, ez, evx, evy, evz, qw, qx, qy, qz, ox, oy, oz]
            i = self.frame_stack - 1
        else:
            if i == self._ring_size:  # the ring is full: the newest frame_stack - 1 rows go to its start
                self._ring_head[...] = self._ring_tail
                i = self.frame_stack - 1
            try:
                _FRAME.pack_into(
                    self._ring_bytes, _FRAME.size * i, ex, ey, ez, evx, evy, evz, qw, qx, qy, qz, ox, oy, oz
                )
            except OverflowError:  # beyond float32's range: numpy's cast gives inf, as the space allows
                self._ring_rows[i][...] = [ex, ey, ez, evx, evy, evz, qw, qx, qy, qz, ox, oy, oz]
        self._ring_index = i
        # info's three vectors: fresh arrays, carved out of a block (numpy's cost is per array it creates)
        k = self._vectors_row
        if k == _VECTOR_ROWS:
            self._new_vector_block()
            k = 0
        self._vectors_row = k + 1
        _VECTORS.pack_into(self._vectors_bytes, _VECTORS.size * k, px, py, pz, tx, ty, tz, w[0], w[1], w[2])
        position, target_position, disturbance = self._vector_views[k]
        info = {
            "cost_position": c_p,
            "cost_velocity": c_v,
            "cost_angle": c_rho,
            "cost_penalty": c_tr,
            "cost_user": c_p + c_v + c_rho + c_tr,
            "failure": failure,
            "position": position,
            "target_position": target_position,
            "disturbance": disturbance,
        }
        return self._ring_windows[i].copy(), info

    def _new_vector_block(self) -> None:
        """A block of ``_VECTOR_ROWS`` rows of info's three 3-vectors, each row handed out once.

        No row is ever written twice, so an info array stays as the step left it, and one created by
        iterating the block costs a fraction of ``np.array``.
        """
        block = np.empty((3 * _VECTOR_ROWS, 3))
        views = iter(list(block))
        self._vector_views = list(zip(views, views, views, strict=True))
        self._vectors_bytes = memoryview(block).cast("B")
        self._vectors_row = 0

    def _draw_random(self, rng: np.random.Generator) -> Trajectory:
        """The next random target, from a pool drawn ``_POOL`` at a time with its first chunk evaluated.

        One batched draw and evaluation costs about as much numpy time as a single one, and random
        actions end episodes within a second: the pool keeps resets cheap. The targets are the same i.i.d.
        draws of :func:`~gym_quad_adv.trajectories.random_trajectories`, in a seeded, reproducible order.
        """
        if not self._random_pool:
            batch = random_trajectories(rng, n=_POOL, hover_probability=self.hover_probability)
            tables = batch.table(_FIRST_CHUNK_STEPS * self.dt)  # _POOL lists of _FIRST_CHUNK rows
            self._random_pool = list(zip(batch.split(), tables, strict=True))
            self._random_pool.reverse()  # pop() takes them in the batch's order
        trajectory, self._pool_table = self._random_pool.pop()
        return trajectory

    def _set_trajectory(self, trajectory: Trajectory) -> None:
        self.current_trajectory = trajectory
        self._table_start = 0
        if self._pool_table is not None:  # a pooled random target: its first chunk is ready
            self._table, self._pool_table = self._pool_table, None
        elif self._episode_table[0] is trajectory:  # the same fixed target as last episode: reuse it
            self._table = self._episode_table[1]
        elif trajectory.name != "random" and self.episode_steps <= _CACHE_STEPS:
            # a fixed target is evaluated once for the whole episode
            self._table = trajectory.table(np.arange(self.episode_steps + 1) * self.dt)
            self._episode_table = (trajectory, self._table)
        else:  # evaluated a chunk at a time by _target
            self._table = []

    def _target(self, k: int) -> list[float]:
        """Target ``[p, v]`` (6 floats) at control step ``k``, evaluated in chunks of ``_CHUNK`` steps.

        numpy's cost is per call rather than per element, so the episode's targets are computed
        ``_CHUNK`` steps at a time, when first needed (episodes that fail early pay for one chunk).
        """
        j = 6 * (k - self._table_start)
        if not 0 <= j < len(self._table):
            assert self.current_trajectory is not None
            self._table_start, j = k, 0
            self._table = self.current_trajectory.table((k + _CHUNK_STEPS) * self.dt)
        return self._table[j : j + 6]

    @property
    def state(self) -> np.ndarray:
        """The drone's current state ``[p, v, q (w, x, y, z), omega]`` (world position and velocity)."""
        return np.array(self._state)

    @property
    def time(self) -> float:
        """Seconds since the reset."""
        return self._step_index * self.dt


class FlatFrameStack(gym.Wrapper):
    """The last ``stack_size`` observations, oldest first, flattened into one vector.

    The same observations as gymnasium's ``FlattenObservation(FrameStackObservation(env, stack_size,
    padding_type="reset"))`` (``tests/test_quad_track.py`` checks it), in one wrapper with a preallocated
    buffer: gymnasium's pair costs more per step than the whole environment minus its physics.
    ``QuadTrackEnv`` stacks its own frames (its ``frame_stack`` argument); this wrapper is for other
    environments. At reset every slot holds the first observation. Works for flat ``Box`` observation
    spaces.

    :param env: an environment with a 1-D ``Box`` observation space.
    :param stack_size: number of frames (the paper uses 4).
    """

    def __init__(self, env: gym.Env, stack_size: int = 4) -> None:
        super().__init__(env)
        space = env.observation_space
        if not isinstance(space, spaces.Box) or len(space.shape) != 1:
            raise ValueError(f"FlatFrameStack needs a 1-D Box observation space, got {space}")
        if int(stack_size) != stack_size or stack_size < 1:
            raise ValueError(f"stack_size must be a positive integer, got {stack_size!r}")
        self.stack_size = int(stack_size)
        self._frame = space.shape[0]
        self.observation_space = spaces.Box(
            np.tile(space.low, self.stack_size), np.tile(space.high, self.stack_size), dtype=space.dtype
        )
        self._buffer = np.zeros(self.observation_space.shape, dtype=space.dtype)

    def reset(
        self, *, seed: int | None = None, options: dict[str, Any] | None = None
    ) -> tuple[np.ndarray, dict]:
        observation, info = self.env.reset(seed=seed, options=options)
        self._buffer.reshape(self.stack_size, self._frame)[:] = observation
        return self._buffer.copy(), info

    def step(self, action: np.ndarray) -> tuple[np.ndarray, float, bool, bool, dict[str, Any]]:
        observation, reward, terminated, truncated, info = self.env.step(action)
        buffer, frame = self._buffer, self._frame
        buffer[:-frame] = buffer[frame:]
        buffer[-frame:] = observation
        return buffer.copy(), reward, terminated, truncated, info
