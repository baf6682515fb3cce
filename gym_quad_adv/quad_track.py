"""``QuadTrack-v0``: a Crazyflie 2.0 tracking a moving target, as in the paper's quadrotor application."""

from __future__ import annotations

import math
from typing import Any

import gymnasium as gym
import numpy as np
from gymnasium import spaces
from gymnasium.error import ResetNeeded

from gym_quad_adv.cost import PAPER_COST, CostWeights, user_cost_scalar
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

_isfinite = math.isfinite
_CHUNK = 48  # target evaluation chunk: 1 s of control steps
_CHUNK_STEPS = np.arange(_CHUNK)
# a pooled random target's first chunk: 0.5 s, which covers most episodes that end early (random actions,
# a failing policy); those that go on compute _CHUNK steps at a time (numpy's cost is mostly per call)
_FIRST_CHUNK_STEPS = np.arange(24)
_POOL = 64  # random targets drawn at once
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


def _rpy(w: float, x: float, y: float, z: float) -> tuple[float, float, float]:
    """:func:`gym_quad_adv.physics.base.quat_to_euler` on plain floats."""
    s = 2.0 * (w * y - x * z)
    return (
        math.atan2(2.0 * (w * x + y * z), 1.0 - 2.0 * (x * x + y * y)),
        math.asin(1.0 if s > 1.0 else -1.0 if s < -1.0 else s),
        math.atan2(2.0 * (w * z + x * y), 1.0 - 2.0 * (y * y + z * z)),
    )


def _rpm(a: float) -> float:
    """One action component to RPM, clipped to ``[-1, 1]`` first (:func:`action_to_rpm` on a float)."""
    if a <= 0.0:
        return 0.0 if a <= -1.0 else _H * (1.0 + a)
    return MAX_RPM if a >= 1.0 else _H + a * _UP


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
    ``time`` (s), ``position`` and ``target_position`` (m). The game's ``eta^2 ||w||^2`` is never added.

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

    ``gymnasium.make("QuadTrack-v0", ...)`` also takes ``disturbance`` (``"none"``, ``"uniform"``,
    ``"constant"``, ``"gusts"``, ``"sinusoid"``; default ``"none"``), ``disturbance_bound`` (N, default
    0.1, the paper's training bound; its evaluation uses ``"uniform"`` with 0.2), ``disturbance_kwargs``
    and ``frame_stack`` (default 4; 1 gives the plain 13-vector). Invalid values raise ``ValueError``.

    ## Version History

    * v0: initial version.
    """

    metadata = {"render_modes": [], "render_fps": CONTROL_HZ}  # noqa: RUF012 - gymnasium's convention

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
    ) -> None:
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
        # the stacked frames, oldest first, in a private buffer (a returned observation is a copy, so a
        # caller that edits it cannot change the next one), with its views made once: numpy's cost per call
        self._frames = np.zeros(STATE_DIM * self.frame_stack, dtype=np.float32)
        self._frames_older = self._frames[:-STATE_DIM]  # empty for frame_stack=1
        self._frames_newer = self._frames[STATE_DIM:]
        self._frames_last = self._frames[-STATE_DIM:]
        self._frames_slots = self._frames.reshape(self.frame_stack, STATE_DIM)
        self._frames_full = False  # False until reset has filled every slot with the first frame
        # gymnasium.make's OrderEnforcing layer is switched off for QuadTrack-v0 (it costs a layer per
        # step); the environment enforces reset-before-step itself
        self._needs_reset = True
        self.current_trajectory: Trajectory | None = None
        self._episode_targets: tuple[Any, list, list] = (None, [], [])
        self._random_pool: list[tuple[Trajectory, list, list]] = []
        self._pool_position: list | None = None
        self._pool_velocity: list | None = None
        self._set_trajectory(make_trajectory("hover"))

    # -- the disturbance channel's hook ---------------------------------------------------------------
    def set_disturbance(self, w: np.ndarray) -> None:
        """Apply the body-frame force ``w`` (N, shape ``(3,)``) during the next :meth:`step` only.

        The :class:`~gym_quad_adv.wrappers.DisturbanceChannel` calls this before every step (and clips
        ``w`` to its bound first); without a call, the next step has no disturbance.
        """
        array = w if type(w) is np.ndarray else np.asarray(w, dtype=np.float64)
        values = array.tolist()
        if array.shape != (3,) or not all(map(math.isfinite, values)):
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
        p0, v0 = self._target(0)
        if "position" in options:
            position = _vector(options["position"], 3, "position")
        else:
            position = [p0[0] + u[0], p0[1] + u[1], p0[2] + u[2]]
        if "velocity" in options:
            velocity = _vector(options["velocity"], 3, "velocity")
        else:
            velocity = [v0[0] + u[3], v0[1] + u[4], v0[2] + u[5]]
        attitude = _attitude(options["attitude"]) if "attitude" in options else _quat_from_rpy(*u[6:9])
        rates = _vector(options["body_rates"], 3, "body_rates") if "body_rates" in options else u[9:12]

        self.backend.reset([*position, *velocity, *attitude, *rates])
        self._state = self.backend.state_list()
        self._step_index = 0
        self._w = _NO_FORCE
        self._needs_reset = False
        self._frames_full = False  # _observe pads every slot with the first frame
        observation, info = self._observe()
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
        if not all(map(_isfinite, values)):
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
            raise ResetNeeded("QuadTrackEnv: call reset() before step()")
        self._w = _NO_FORCE  # a set_disturbance() pending from before is superseded by this w
        a0, a1, a2, a3 = action
        self.backend.step([_rpm(a0), _rpm(a1), _rpm(a2), _rpm(a3)], w)
        self._state = self.backend.state_list()
        self._step_index = k = self._step_index + 1
        observation, info = self._observe()
        info["time"] = k * self.dt
        return observation, -info["cost_user"], info["failure"], k >= self.episode_steps, info

    def close(self) -> None:
        self.backend.close()

    # -- internals ------------------------------------------------------------------------------------
    def _observe(self) -> tuple[np.ndarray, dict[str, Any]]:
        """The observation (the last ``frame_stack`` frames ``[e_p, e_v, q, omega]``) and the cost terms.

        The cost terms are computed on plain floats and the new frame is written into the stacked buffer
        through views made once: numpy's per-call cost, not the arithmetic, is what a 13-vector costs, and
        the environment must keep half the bare-physics speed.
        """
        s = self._state
        i = self._step_index - self._chunk_start
        if 0 <= i < len(self._chunk_position):  # the common case, inlined: _target costs a call
            tp, tv = self._chunk_position[i], self._chunk_velocity[i]
        else:
            tp, tv = self._target(self._step_index)
        e_p = (tp[0] - s[0], tp[1] - s[1], tp[2] - s[2])
        e_v = (tv[0] - s[3], tv[1] - s[4], tv[2] - s[5])
        c_p, c_v, c_rho, c_tr, total, failure = user_cost_scalar(
            e_p, e_v, _rpy(s[6], s[7], s[8], s[9]), self.cost_weights
        )
        frame = [*e_p, *e_v, *s[6:]]
        if self._frames_full:  # shift the older frames up one slot (numpy handles the overlap)
            self._frames_older[...] = self._frames_newer
            self._frames_last[...] = frame
        else:  # at reset every slot holds the first frame
            self._frames_slots[...] = frame
            self._frames_full = True
        positions = np.array((s[0], s[1], s[2], tp[0], tp[1], tp[2]))  # one conversion for both entries
        info = {
            "cost_position": c_p,
            "cost_velocity": c_v,
            "cost_angle": c_rho,
            "cost_penalty": c_tr,
            "cost_user": total,
            "failure": failure,
            "position": positions[:3],
            "target_position": positions[3:],
        }
        return self._frames.copy(), info

    def _draw_random(self, rng: np.random.Generator) -> Trajectory:
        """The next random target, from a pool drawn ``_POOL`` at a time with its first chunk evaluated.

        One batched draw and evaluation costs about as much numpy time as a single one, and random
        actions end episodes within a second: the pool keeps resets cheap. The targets are the same i.i.d.
        draws of :func:`~gym_quad_adv.trajectories.random_trajectories`, in a seeded, reproducible order.
        """
        if not self._random_pool:
            batch = random_trajectories(rng, n=_POOL, hover_probability=self.hover_probability)
            positions, velocities = batch.series(_FIRST_CHUNK_STEPS * self.dt)  # (_POOL, _FIRST_CHUNK, 3)
            fields = (batch.center, batch.rate, batch.amplitude, batch.frequency, batch.phase)
            self._random_pool = [
                (Trajectory._trusted(*(f[i] for f in fields), "random"), positions[i], velocities[i])
                for i in reversed(range(_POOL))
            ]
        trajectory, self._pool_position, self._pool_velocity = self._random_pool.pop()
        return trajectory

    def _set_trajectory(self, trajectory: Trajectory) -> None:
        self.current_trajectory = trajectory
        if self._pool_position is not None:  # a pooled random target: its first chunk is ready
            self._chunk_start, self._chunk_position, self._chunk_velocity = (
                0,
                self._pool_position,
                self._pool_velocity,
            )
            self._pool_position = self._pool_velocity = None
            return
        cached = self._episode_targets if self._episode_targets[0] is trajectory else None
        if cached is None:
            self._chunk_start = 0
            self._chunk_position: list[list[float]] = []
            self._chunk_velocity: list[list[float]] = []
        else:  # the same fixed trajectory as last episode: reuse its whole-episode targets
            self._chunk_start, self._chunk_position, self._chunk_velocity = 0, cached[1], cached[2]
        if trajectory.name != "random" and cached is None and self.episode_steps <= _CACHE_STEPS:
            times = np.arange(self.episode_steps + 1) * self.dt
            self._episode_targets = (trajectory, *trajectory.series(times))
            self._chunk_position, self._chunk_velocity = self._episode_targets[1], self._episode_targets[2]

    def _target(self, k: int) -> tuple[list[float], list[float]]:
        """Target position and velocity at control step ``k``, evaluated in chunks of ``_CHUNK`` steps.

        numpy's cost is per call rather than per element, so the episode's targets are computed
        ``_CHUNK`` steps at a time, when first needed (episodes that fail early pay for one chunk).
        """
        i = k - self._chunk_start
        if not 0 <= i < len(self._chunk_position):
            assert self.current_trajectory is not None
            self._chunk_start, i = k, 0
            times = (k + _CHUNK_STEPS) * self.dt
            self._chunk_position, self._chunk_velocity = self.current_trajectory.series(times)
        return self._chunk_position[i], self._chunk_velocity[i]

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
