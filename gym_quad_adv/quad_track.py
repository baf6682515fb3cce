"""``QuadTrack-v0``: a Crazyflie 2.0 tracking a moving target, as in the paper's quadrotor application."""

from __future__ import annotations

import math
from typing import Any

import gymnasium as gym
import numpy as np
from gymnasium import spaces
from gymnasium.error import ResetNeeded

from gym_quad_adv import DEFAULT_EPISODE_STEPS
from gym_quad_adv.checks import all_finite, check_options, check_seed
from gym_quad_adv.cost import COST_TERMS, PAPER_COST, CostWeights, charge_crash, user_cost
from gym_quad_adv.crazyflie import CF2X, HOVER_RPM, MAX_RPM, CrazyflieParams
from gym_quad_adv.model_randomisation import ModelDraw, check_model_randomisation, draw_model
from gym_quad_adv.physics import CONTROL_HZ, STATE_DIM, PhysicsBackend, make_backend
from gym_quad_adv.physics.base import check_rotor_time_constants, diverged, euler_angles, euler_to_quat
from gym_quad_adv.trajectories import TRAJECTORIES, Trajectory, make_trajectory, random_trajectories

__all__ = ["DEFAULT_EPISODE_STEPS", "RESET_OPTIONS", "QuadTrackEnv", "action_to_rpm", "rpm_to_action"]

#: the keys ``reset(options=...)`` accepts
RESET_OPTIONS = ("trajectory", "position", "velocity", "attitude", "body_rates")
_NO_FORCE = (0.0, 0.0, 0.0)
_ACTION_KNOTS, _RPM_KNOTS = np.array([-1.0, 0.0, 1.0]), np.array([0.0, HOVER_RPM, MAX_RPM])  # action_to_rpm
_CHUNK_STEPS = np.arange(48)  # the target is evaluated 1 s of control steps at a time
_POOL, _POOL_FIRST_STEPS = 64, np.arange(24)  # random targets drawn at once, their first 0.5 s evaluated


def action_to_rpm(action: np.ndarray) -> np.ndarray:
    """Map normalized actions in ``[-1, 1]`` to motor speeds, piecewise linearly (out-of-range is clipped).

    ``-1 -> 0``, ``0 -> HOVER_RPM`` (14475.8), ``1 -> MAX_RPM`` (21713.7): ``rpm = H (1 + a)`` for
    ``a <= 0`` and ``rpm = H + a (MAX - H)`` for ``a > 0``, any shape (numpy's ``interp`` computes exactly
    these two pieces).
    """
    return np.interp(action, _ACTION_KNOTS, _RPM_KNOTS)


def rpm_to_action(rpm: np.ndarray) -> np.ndarray:
    """The inverse of :func:`action_to_rpm` (speeds outside ``[0, MAX_RPM]`` are clipped)."""
    r = np.clip(np.asarray(rpm, dtype=np.float64), 0.0, MAX_RPM)
    return np.where(r <= HOVER_RPM, r / HOVER_RPM - 1.0, (r - HOVER_RPM) / (MAX_RPM - HOVER_RPM))


def _start_option(name: str, value: Any) -> list[float]:
    """A start reset option as floats: a finite ``(3,)`` vector, or an ``attitude`` as a unit quaternion."""
    array = np.asarray(value, dtype=np.float64)
    finite = bool(np.all(np.isfinite(array)))
    if name != "attitude" and array.shape == (3,) and finite:
        return array.tolist()
    if name == "attitude" and array.shape == (3,) and finite:
        return euler_to_quat(array).tolist()  # (roll, pitch, yaw)
    if name == "attitude" and array.shape == (4,) and finite and np.linalg.norm(array) > 1e-9:
        return (array / np.linalg.norm(array)).tolist()  # (w, x, y, z)
    if name != "attitude":
        raise ValueError(f"reset option {name!r} must be a finite vector of shape (3,), got {value!r}")
    raise ValueError(
        f"reset option 'attitude' must be (roll, pitch, yaw) in rad or a nonzero quaternion (w, x, y, z), "
        f"got {value!r}"
    )


class QuadTrackEnv(gym.Env):
    r"""A Crazyflie 2.0 quadrotor tracks a moving target under an external force.

    ## Description

    The paper's quadrotor application: a Crazyflie 2.0 (X configuration, 27 g), simulated at 240 Hz in
    free space, follows a target moving along a smooth 3-D trajectory, commanding its four motor speeds
    at 48 Hz, while an external force ``w`` pushes it along its body axes (the model:
    :mod:`gym_quad_adv.physics.base`, :mod:`gym_quad_adv.crazyflie`).

    ``gymnasium.make("QuadTrack-v0")`` (:func:`gym_quad_adv.make_quad_track`) wraps it in the last 4
    observations (:class:`~gym_quad_adv.wrappers.FlatFrameStack`), the
    :class:`~gym_quad_adv.wrappers.DisturbanceChannel` (``disturbance_space``, ``step([u, w])``, which
    reaches this class through :meth:`set_disturbance`), then gymnasium's env checker, ``OrderEnforcing``
    (``step()`` before ``reset()`` raises ``ResetNeeded``) and ``TimeLimit`` (480 steps).

    ## Action Space

    ``Box(-1, 1, (4,), float32)``: one normalized speed per motor, in the motor order of
    :mod:`gym_quad_adv.crazyflie` (0 front-right CCW, 1 back-right CW, 2 back-left CCW, 3 front-left CW).
    :func:`action_to_rpm` maps it piecewise linearly onto the paper's range ``[0, MAX_RPM]``:

    | action ``a`` | motor speed (RPM) |
    | --- | --- |
    | -1 | 0 |
    | 0 | HOVER_RPM = 14475.8 (thrust = weight) |
    | 1 | MAX_RPM = 21713.7 (thrust-to-weight 2.25) |

    Out-of-range values are clipped to ``[-1, 1]``. A NaN or infinite value, or a wrong shape, raises
    ``ValueError``. :func:`rpm_to_action` is the inverse.

    ## Observation Space

    This class: ``Box(-inf, inf, (13,), float32)``, the paper's state ``x_k``; ``gymnasium.make`` stacks
    the last 4 (oldest first, newest in ``obs[-13:]``; at reset every slot holds ``x_0``) into ``(52,)``:

    | index | observation | unit |
    | --- | --- | --- |
    | 0-2 | ``e_p = p_target - p`` (world frame) | m |
    | 3-5 | ``e_v = v_target - v`` (world frame) | m/s |
    | 6-9 | attitude quaternion ``(w, x, y, z)``, body to world, ``w >= 0`` | -- |
    | 10-12 | body rates ``omega`` (body frame, FLU: roll, pitch, yaw rates) | rad/s |

    ## Rewards

    ``reward = -c_user``, ``c_user = alpha ||e_p||^2 + beta ||e_v||^2 + epsilon ||rpy||^2 + c_tr`` on the
    state the step reaches (:func:`gym_quad_adv.cost.user_cost`; the paper's weights 10, 1, 1, 1000).
    ``info`` holds each term (``cost_position``, ``cost_velocity``, ``cost_angle``, ``cost_penalty`` =
    ``c_tr``, ``cost_user``), ``failure``, ``time`` (s), ``position`` and ``target_position`` (m), and after
    a step ``disturbance``, the force ``w`` applied (N). The game's ``eta^2 ||w||^2`` is never added.

    ## Starting State

    The drone starts at the target's ``t = 0`` position and velocity plus ``U(-0.2, 0.2)`` m and m/s per
    axis, roll, pitch and yaw ``U(-0.2, 0.2)`` rad, body rates ``U(-0.2, 0.2)`` rad/s (all times
    ``reset_noise_scale``). ``reset(seed=..., options=...)`` sets any part exactly:

    | option | value |
    | --- | --- |
    | ``trajectory`` | a name (as for the ``trajectory`` argument) or a ``Trajectory`` |
    | ``position`` | ``(3,)`` m, world frame |
    | ``velocity`` | ``(3,)`` m/s, world frame |
    | ``attitude`` | ``(roll, pitch, yaw)`` in rad, or a quaternion ``(w, x, y, z)`` |
    | ``body_rates`` | ``(3,)`` rad/s, body frame |
    The same seed gives the same target, start and episode (and the channel's forces).

    ## Episode End

    * Termination, on failure: ``||e_p|| >= 5`` m, ``|roll| >= pi/2`` or ``|pitch| >= pi/2`` (the body z
      axis points sideways or down). That step's cost includes the penalty ``zeta``.
    * Truncation: by gymnasium's ``TimeLimit`` after ``max_episode_steps`` (registered: 480 = 10 s); this
      class never truncates.

    ## Arguments

    | argument | default | meaning |
    | --- | --- | --- |
    | ``trajectory`` | ``"random"`` | ``"random"``, ``"traj1"``, ``"traj2"``, ``"hover"``, a ``Trajectory`` |
    | ``drag`` | True | apply the rotor drag |
    | ``alpha``, ``beta``, ``epsilon``, ``zeta`` | 10, 1, 1, 1000 | cost weights |
    | ``max_position_error`` | 5.0 | failure threshold on ``||e_p||`` (m) |
    | ``reset_noise_scale`` | 1.0 | scale of the start's random perturbation |
    | ``hover_probability`` | 0.25 | share of hover points among random targets |
    | ``params`` | ``CF2X`` | the simulated drone's parameters (a changed copy models a mismatch) |
    | ``rotor_time_constants`` | None | ``(rise_s, fall_s)``: first-order rotor dynamics (below); None: none |
    | ``model_randomisation`` | None | training only: ranges of a new model drawn at each reset (below) |
    | ``backend`` | ``"pybullet"`` | physics backend |
    | ``render_mode`` | None | ``"rgb_array"`` (frames for video), ``"human"`` (a window; needs a display) |
    | ``render_size``, ``camera_distance`` | (480, 360), 1.0 | frame size (pixels), view half-width (m) |

    ``rotor_time_constants=(rise_s, fall_s)`` (such as ``(0.055, 0.249)``, Learning to Fly's identified
    Crazyflie) gives each motor a speed of its own, a first-order lag on the commanded speed
    ``action_to_rpm(a)``, updated at every 1/240 s substep with its exact solution
    ``n <- n + (n_cmd - n)(1 - exp(-h / tau))``, ``tau = rise_s`` when ``n_cmd > n`` and ``fall_s``
    otherwise; the thrust and torques are those of ``n``. ``reset()`` puts every motor at the hover speed
    ``params.hover_rpm``; ``backend.rotor_speed`` reads the speeds. The default ``None`` is the paper's
    model, where ``n = n_cmd`` (:mod:`gym_quad_adv.physics.base`).

    ``model_randomisation`` (a training-side option, as TD3-DR's training disturbance; the evaluation never
    sets it) draws the simulated drone anew at every ``reset()``, from the env's own seeded
    ``np_random`` and uniformly in each range: ``mass``, ``inertia`` (each diagonal moment apart),
    ``thrust`` (``K_F``) and ``torque`` (the yaw torque per newton of thrust) as factors on ``params``,
    and ``rotor_rise``, ``rotor_fall`` as time constants in seconds that replace
    ``rotor_time_constants``'s; a key left out keeps the nominal value. For instance
    ``model_randomisation=dict(CRAZYFLIE_RANGES)`` (:mod:`gym_quad_adv.model_randomisation`, the ranges
    and their sources on the environment page): ``dict(mass=(0.9, 1.2), inertia=(0.6, 1.4),
    thrust=(0.85, 1.15), torque=(0.15, 1.2), rotor_rise=(0.03, 0.1), rotor_fall=(0.03, 0.3))``. The
    action's map to motor speeds and the force observer keep the nominal ``params``; ``episode_model``
    holds the episode's draw. ``None`` (the default) draws nothing: the env is unchanged bit for bit.

    ``render()`` draws the drone, its thrust axis, the force, the target, its next 2 s and the flown path
    (:mod:`gym_quad_adv.rendering`). ``gymnasium.make("QuadTrack-v0", ...)`` also takes ``disturbance``
    (default ``"none"``), ``disturbance_bound`` (N, default 0.1), ``disturbance_kwargs``, ``frame_stack``
    (default 4), ``observe_force`` (default False: the estimated force in front of the frames,
    :mod:`gym_quad_adv.force_observer`), ``max_episode_steps`` (default 480) and ``episode_steps`` (see
    :func:`~gym_quad_adv.make_quad_track`). Invalid values raise ``ValueError``.

    ## Version History

    * v0: initial version.
    """

    metadata = {"render_modes": ["human", "rgb_array"], "render_fps": CONTROL_HZ}  # noqa: RUF012
    #: number of components of the external force ``w`` (body-frame x, y, z, in N)
    disturbance_dim = 3

    def __init__(
        self,
        trajectory: str | Trajectory = "random",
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
        rotor_time_constants: tuple[float, float] | None = None,
        model_randomisation: dict[str, tuple[float, float]] | None = None,
        render_mode: str | None = None,
        render_size: tuple[int, int] = (480, 360),
        camera_distance: float = 1.0,
    ) -> None:
        if render_mode not in (None, *self.metadata["render_modes"]):
            raise ValueError(f"render_mode must be None, 'rgb_array' or 'human', got {render_mode!r}")
        if not (isinstance(trajectory, Trajectory) or trajectory in TRAJECTORIES):
            raise ValueError(
                f"unknown trajectory {trajectory!r}; choose one of {list(TRAJECTORIES)} or a Trajectory"
            )
        if isinstance(trajectory, Trajectory) and trajectory.batch_shape != ():
            raise ValueError(
                f"QuadTrackEnv flies one trajectory; got a batch of shape {trajectory.batch_shape}"
            )
        if not (math.isfinite(reset_noise_scale) and reset_noise_scale >= 0):
            raise ValueError(f"reset_noise_scale must be a finite number >= 0, got {reset_noise_scale!r}")
        if not 0.0 <= hover_probability <= 1.0:
            raise ValueError(f"hover_probability must be in [0, 1], got {hover_probability!r}")
        if not isinstance(drag, (bool, np.bool_)):
            raise ValueError(f"drag must be True or False, got {drag!r}")
        if not isinstance(params, CrazyflieParams):
            raise ValueError(
                f"params must be a gym_quad_adv.crazyflie.CrazyflieParams (such as CF2X), got {params!r}"
            )
        rotor_time_constants = check_rotor_time_constants(rotor_time_constants)
        #: the ranges of the model drawn at each reset (checked), or ``None``: the nominal model throughout
        self.model_randomisation = check_model_randomisation(model_randomisation)
        #: the model of the current episode with ``model_randomisation``; ``None`` without it
        self.episode_model: ModelDraw | None = None
        self.cost_weights = CostWeights(alpha, beta, epsilon, zeta, max_position_error)
        self.trajectory = trajectory
        self.reset_noise_scale = float(reset_noise_scale)
        self.hover_probability = float(hover_probability)
        self.params, self.dt = params, 1.0 / CONTROL_HZ
        self.action_space = spaces.Box(-1.0, 1.0, shape=(4,), dtype=np.float32)
        self.observation_space = spaces.Box(-np.inf, np.inf, shape=(STATE_DIM,), dtype=np.float32)
        self.backend: PhysicsBackend = make_backend(
            backend, params=params, drag=drag, rotor_time_constants=rotor_time_constants
        )

        self.render_mode = render_mode
        self._render_options = (render_size, camera_distance)
        self._renderer: Any = None  # a QuadRenderer, made by the first render()
        self._flown: list[list[float]] | None = None  # positions since reset, kept only when rendering
        self._last_force: list[float] | tuple[float, ...] = _NO_FORCE  # w of the last step
        self._closed = False
        self._w: list[float] | tuple[float, ...] = _NO_FORCE  # the force of the next step (set_disturbance)
        self._state = self.backend.state_list()  # [p, v, q, omega] as floats
        self._step_index = 0
        self.current_trajectory: Trajectory = make_trajectory("hover")
        self._table_start, self._table = 0, []  # the target's [p, v] rows from step _table_start on
        self._random_pool: list[tuple[Trajectory, list[float]]] = []

    @property
    def cost_weights(self) -> CostWeights:
        """The weights and failure thresholds of ``c_user`` (settable)."""
        return self._cost_weights

    @cost_weights.setter
    def cost_weights(self, weights: CostWeights) -> None:
        if not isinstance(weights, CostWeights):
            raise ValueError(f"cost_weights must be a gym_quad_adv.cost.CostWeights, got {weights!r}")
        self._cost_weights = weights

    def set_disturbance(self, w: np.ndarray) -> None:
        """Apply the body-frame force ``w`` (N, shape ``(3,)``) during the next :meth:`step` only.

        The hook of the :class:`~gym_quad_adv.wrappers.DisturbanceChannel`, which calls it before every
        step (and clips ``w`` to its bound first); without a call, the next step has no disturbance.
        """
        array = np.asarray(w, dtype=np.float64)
        values = array.tolist()
        if array.shape != (3,) or not all_finite(values):
            raise ValueError(f"the disturbance must be a finite vector of 3 forces (N), got {w!r}")
        self._w = values

    # -- gymnasium API --------------------------------------------------------------------------------
    def reset(
        self, *, seed: int | None = None, options: dict[str, Any] | None = None
    ) -> tuple[np.ndarray, dict[str, Any]]:
        check_seed(seed)
        if self._closed:
            raise RuntimeError("QuadTrackEnv: the env was closed; make a new one with gymnasium.make")
        check_options(options, example="{'position': [0, 0, 1]}")
        options = options or {}
        unknown = sorted(set(options) - set(RESET_OPTIONS))
        if unknown:
            raise ValueError(f"unknown reset option(s) {unknown}; QuadTrackEnv accepts {list(RESET_OPTIONS)}")
        super().reset(seed=seed)
        if seed is not None:
            self._random_pool.clear()  # the pool came from the previous generator
        spec = options.get("trajectory", self.trajectory)
        if spec == "random":
            trajectory, self._table = self._draw_random()
        else:
            trajectory, self._table = make_trajectory(spec, self.np_random), []
            if trajectory.batch_shape != ():
                raise ValueError(
                    f"reset option 'trajectory' must be a single trajectory, got {trajectory.batch_shape}"
                )
        self.current_trajectory, self._table_start = trajectory, 0

        # U(-0.2, 0.2) * reset_noise_scale, always drawn, so that an option does not shift the other draws
        u = (0.4 * self.reset_noise_scale * (self.np_random.random(12) - 0.5)).tolist()
        target = self._target(0)
        start = {
            "position": [target[i] + u[i] for i in range(3)],
            "velocity": [target[3 + i] + u[3 + i] for i in range(3)],
            "attitude": euler_to_quat(u[6:9]),
            "body_rates": u[9:12],
        }
        start.update({name: _start_option(name, options[name]) for name in start if name in options})
        if self.model_randomisation is not None:  # drawn after the start, so that it shifts no draw above
            self.episode_model = draw_model(
                self.np_random, self.model_randomisation, self.params, self.backend.rotor_time_constants
            )
            self.backend.set_model(self.episode_model.params, self.episode_model.rotor_time_constants)
        self.backend.reset([x for part in start.values() for x in part])
        self._state = self.backend.state_list()
        self._step_index = 0
        self._w = _NO_FORCE
        if self.render_mode is not None:
            self._flown, self._last_force = [self._state[:3]], _NO_FORCE
        errors = self._errors()
        info = self._get_info(self._get_cost(errors))
        info["trajectory"] = trajectory.name
        return self._get_obs(errors), info

    def step(self, action: np.ndarray) -> tuple[np.ndarray, float, bool, bool, dict[str, Any]]:
        if self._closed:
            raise ResetNeeded("QuadTrackEnv: the env was closed; make a new one with gymnasium.make")
        action = np.asarray(action, dtype=np.float64)
        if action.shape != (4,):
            raise ValueError(f"action must have shape (4,) (one value per motor), got shape {action.shape}")
        if not all_finite(action.tolist()):
            raise ValueError(f"action contains NaN or infinite values: {action!r}")
        w, self._w = self._w, _NO_FORCE  # set_disturbance() applies to this step only
        self.backend.step(action_to_rpm(action), w)
        # a diverged simulation is a crash: its observation held finite, its cost the failure penalty alone
        lost, state = diverged(np.asarray([self.backend.state_list()]))
        self._state = state[0].tolist()
        self._step_index += 1
        if self._flown is not None:
            self._flown.append(self._state[:3])
            self._last_force = w

        errors = self._errors()
        costs = self._get_cost(errors)
        if lost[0]:
            costs = charge_crash(costs, lost[0], self.cost_weights)
        observation, info = self._get_obs(errors), self._get_info(costs)
        info["disturbance"] = np.array(w)
        return observation, -info["cost_user"], info["failure"], False, info

    def _errors(self) -> list[float]:
        """``[e_p, e_v]``: the target's position and velocity minus the drone's (world frame)."""
        target = self._target(self._step_index)
        return [target[i] - self._state[i] for i in range(6)]

    def _get_obs(self, errors: list[float]) -> np.ndarray:
        """``x_k = [e_p, e_v, q, omega]``."""
        return np.array(errors + self._state[6:], dtype=np.float32)

    def _get_cost(self, errors: list[float]) -> dict[str, Any]:
        """The terms of ``c_user`` (:func:`~gym_quad_adv.cost.user_cost`) at the current state."""
        rpy = euler_angles(*self._state[6:10])
        return user_cost(errors[:3], errors[3:], rpy, self.cost_weights)

    def _get_info(self, costs: dict[str, Any]) -> dict[str, Any]:
        """Each cost term, ``failure``, the time, the drone's and the target's position."""
        return {
            **{name: float(costs[name]) for name in COST_TERMS},
            "failure": bool(costs["failure"]),
            "time": self.time,
            "position": np.array(self._state[:3]),
            "target_position": np.array(self._target(self._step_index)[:3]),
        }

    def render(self) -> np.ndarray | None:
        """The current frame: ``(H, W, 3)`` ``uint8`` for ``render_mode="rgb_array"``; a window for
        ``"human"`` (needs a display). See :mod:`gym_quad_adv.rendering` for what it shows."""
        if self.render_mode is None:
            gym.logger.warn("render() needs a render_mode; make the env with render_mode='rgb_array'")
            return None
        if self._renderer is None:
            from gym_quad_adv.rendering import QuadRenderer

            (width, height), distance = self._render_options
            window = self.render_mode == "human"  # needs a display
            self._renderer = QuadRenderer(width=width, height=height, camera_distance=distance, window=window)
        k = self._step_index
        frame = self._renderer.render(
            self.state,
            target=np.asarray(self._target(k)[:3]),
            path_ahead=self.current_trajectory.sample((k + np.arange(0, 97, 4)) * self.dt)[0],  # next 2 s
            flown=np.asarray(self._flown) if self._flown else None,
            disturbance=np.asarray(self._last_force),
            title=f"t = {k * self.dt:.2f} s",
        )
        if self.render_mode == "rgb_array":
            return frame
        self._renderer.show(frame, pause=self.dt)
        return None

    def close(self) -> None:
        self.backend.close()
        self._closed = True
        if self._renderer is not None:
            self._renderer.close()
            self._renderer = None

    def _draw_random(self) -> tuple[Trajectory, list[float]]:
        """The next random target and its first rows, from a pool drawn and evaluated ``_POOL`` at a time."""
        if not self._random_pool:
            batch = random_trajectories(self.np_random, n=_POOL, hover_probability=self.hover_probability)
            tables = batch.table(_POOL_FIRST_STEPS * self.dt)
            self._random_pool = list(zip(batch.split(), tables, strict=True))[::-1]
        return self._random_pool.pop()

    def _target(self, k: int) -> list[float]:
        """The target's ``[p, v]`` (6 floats) at control step ``k``, evaluated 48 steps at a time."""
        j = k - self._table_start
        if not 0 <= 6 * j < len(self._table):
            self._table_start, j = k, 0
            self._table = self.current_trajectory.table((k + _CHUNK_STEPS) * self.dt)
        return self._table[6 * j : 6 * j + 6]

    @property
    def state(self) -> np.ndarray:
        """The drone's current state ``[p, v, q (w, x, y, z), omega]`` (world position and velocity)."""
        return np.array(self._state)

    @property
    def time(self) -> float:
        """Seconds since the reset."""
        return self._step_index * self.dt
