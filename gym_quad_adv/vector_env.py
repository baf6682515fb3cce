"""``QuadTrackVecEnv``: ``N`` QuadTrack-v0 drones stepped together on the vectorized numpy backend.

An SB3 :class:`~stable_baselines3.common.vec_env.VecEnv`, so SB3 algorithms train on it and the
evaluation steps hundreds of episodes with one batched policy forward per step. It is the same task as
``gymnasium.make("QuadTrack-v0", backend="numpy")``:

* resets go through :meth:`QuadTrackEnv.reset <gym_quad_adv.quad_track.QuadTrackEnv.reset>` itself (one
  ``backend="numpy"`` env per slot, with its own ``np_random``), so a slot seeded with ``s`` starts from
  exactly the state and target of ``reset(seed=s)``, and later resets continue that slot's stream;
* the step is batched: one :class:`~gym_quad_adv.physics.numpy_backend.NumpyBackend` for all drones,
  the targets precomputed per episode, :func:`gym_quad_adv.cost.user_cost` on the whole batch;
* it offers the disturbance channel: ``get_attr("disturbance_space")``, actions of shape ``(N, 4)``
  (``w`` from the configured model) or ``(N, 7)`` (``[u, w]``, ``w`` from an adversary), clipping, and
  ``info["disturbance"]``; ``set_options([{"disturbance_sequence": W_i}, ...])`` replays ``W_i`` in slot
  ``i`` for its next episode with the channel's :class:`~gym_quad_adv.disturbances.ReplayedSequence` model and
  clip (:func:`~gym_quad_adv.wrappers.clip_disturbance`), as the single env's reset option does;
* finished slots reset automatically, with SB3's ``terminal_observation`` and ``TimeLimit.truncated``.

``last_costs`` holds the cost terms of the last step as arrays of shape ``(N,)``, ``last_disturbance``
the applied ``w`` ``(N, 3)`` and ``last_position_error`` the target minus the position ``(N, 3)``, for
batched evaluation and training without per-slot dictionaries.

Training on it through SB3's ``make_vec_env`` or rl-zoo3 (``vec_env_class`` in a yml):
:meth:`QuadTrackVecEnv.from_env_fns` takes ``make_vec_env``'s list of env makers, reads the first env's
configuration and wrappers, and builds the batch with the wrappers' batched forms (``Monitor`` as
``VecMonitor``, :class:`~gym_quad_adv.training.FlightReward` as
:class:`~gym_quad_adv.training.VecFlightReward`).
"""

from __future__ import annotations

from collections.abc import Callable, Iterable
from typing import Any

import gymnasium as gym
import numpy as np
from gymnasium import spaces
from gymnasium.wrappers import OrderEnforcing, PassiveEnvChecker, TimeLimit
from stable_baselines3.common.monitor import Monitor
from stable_baselines3.common.vec_env import VecMonitor
from stable_baselines3.common.vec_env.base_vec_env import VecEnv, VecEnvObs, VecEnvStepReturn

from gym_quad_adv import DEFAULT_EPISODE_STEPS
from gym_quad_adv.cost import COST_TERMS, charge_crash, user_cost
from gym_quad_adv.disturbances import DisturbanceModel, ReplayedSequence, make_disturbance
from gym_quad_adv.force_observer import DEFAULT_TIME_CONSTANT, FORCE_DIM, ForceObservation, ForceObserver
from gym_quad_adv.physics.base import (
    BODY_RATES,
    POSITION,
    QUATERNION,
    STATE_DIM,
    VELOCITY,
    canonical_quaternion,
    diverged,
    quat_to_euler,
)
from gym_quad_adv.physics.numpy_backend import NumpyBackend
from gym_quad_adv.quad_track import QuadTrackEnv, action_to_rpm
from gym_quad_adv.wrappers import DisturbanceChannel, FlatFrameStack, clip_disturbance

__all__ = ["QuadTrackVecEnv"]

#: wrappers that QuadTrack-v0's own entry point and ``gymnasium.make`` add (rebuilt from ``spec.kwargs``)
_OWN_WRAPPERS = (
    TimeLimit,
    OrderEnforcing,
    PassiveEnvChecker,
    DisturbanceChannel,
    FlatFrameStack,
    ForceObservation,
)


def _batched_configuration(env: gym.Env) -> tuple[dict[str, Any], list[gym.Wrapper]]:
    """``QuadTrackVecEnv``'s arguments for a batch like ``env``, and the wrappers to batch around it.

    :return: the keyword arguments, and the outer wrappers (``Monitor`` and those with ``batched``), outermost
        first.
    """
    spec = env.spec
    if spec is None or spec.id != "QuadTrack-v0" or not isinstance(env.unwrapped, QuadTrackEnv):
        name = spec.id if spec is not None else type(env.unwrapped).__name__
        raise ValueError(
            f"{name} has no batched form: QuadTrackVecEnv batches QuadTrack-v0 only; drop vec_env_class "
            "(or n_envs) from the hyperparameters to train it on single envs"
        )
    kwargs = dict(spec.kwargs)
    kwargs.pop("backend", None)  # the batch always steps the numpy backend
    kwargs.pop("episode_steps", None)  # its TimeLimit is in the chain below
    limits, outer = [], []
    layer = env
    while isinstance(layer, gym.Wrapper):
        if isinstance(layer, TimeLimit):
            limits.append(layer._max_episode_steps)
        elif isinstance(layer, Monitor) or hasattr(layer, "batched"):
            outer.append(layer)
        elif not isinstance(layer, _OWN_WRAPPERS):
            raise ValueError(
                f"QuadTrackVecEnv cannot batch the wrapper {type(layer).__name__}: only Monitor and wrappers "
                "with a batched form (gym_quad_adv.training.FlightReward) can be; drop the wrapper from "
                "env_wrapper, or vec_env_class from the hyperparameters"
            )
        layer = layer.env
    if limits:
        kwargs["episode_steps"] = min(limits)
    return kwargs, outer


class QuadTrackVecEnv(VecEnv):
    """``num_envs`` QuadTrack-v0 episodes in one batch (see the module docstring).

    :param num_envs: number of drones ``N``.
    :param disturbance: model for ``w`` when the actions hold ``u`` alone (as for ``QuadTrack-v0``).
    :param disturbance_bound: half-width of ``disturbance_space`` in N (default 0.1, the training bound).
    :param disturbance_kwargs: extra arguments of the disturbance model.
    :param frame_stack: frames stacked in the observation (4 as in the paper).
    :param seed: seed of slot ``i`` is ``seed + i`` at the first reset; the channel's draws use ``seed``.
    :param action_scale: the normalized user action is multiplied by this factor before the env's
        mapping to motor speeds (``1``: the paper's full range ``[0, MAX_RPM]``; ``0.3``: ``HOVER_RPM``
        +-30 %, a limited authority that keeps an untrained, saturated policy from flipping the drone).
    :param auto_reset: reset finished slots (SB3's convention, for training); ``False`` leaves them at
        their terminal state until :meth:`reset` (the batched evaluation steps each episode once).
    :param detailed_info: put every cost term, ``failure`` and ``disturbance_source`` in each slot's
        ``info`` as the single env does; by default ``info`` holds ``disturbance`` and ``cost_user`` only
        (the full terms are in :attr:`last_costs`).
    :param episode_steps: control steps per episode (``QuadTrack-v0``'s ``max_episode_steps``, 480).
    :param observe_force: put the disturbance observer's estimate ``w_hat`` in front of the frames, as
        ``QuadTrack-v0``'s ``observe_force`` does (:mod:`gym_quad_adv.force_observer`).
    :param force_time_constant: its low-pass filter's time constant (s).
    :param env_kwargs: the other :class:`~gym_quad_adv.quad_track.QuadTrackEnv` arguments (``trajectory``,
        ``drag``, cost weights, ``params``, ``rotor_time_constants``...); ``backend`` is always ``"numpy"``.
        With ``rotor_time_constants`` every drone's motors lag their commands as in the single env, and a
        slot's reset (automatic ones too) puts its motors back at the hover speed. With
        ``model_randomisation`` each slot draws its drone's model at each of its resets from its own
        ``np_random``, as the single env does (:mod:`gym_quad_adv.model_randomisation`), and the batch
        flies every drone with its own (``backend.drone_models``).
    """

    def __init__(
        self,
        num_envs: int,
        disturbance: str | DisturbanceModel = "none",
        disturbance_bound: float = 0.1,
        disturbance_kwargs: dict[str, Any] | None = None,
        frame_stack: int = 4,
        seed: int | None = None,
        action_scale: float = 1.0,
        auto_reset: bool = True,
        detailed_info: bool = False,
        episode_steps: int = DEFAULT_EPISODE_STEPS,
        observe_force: bool = False,
        force_time_constant: float = DEFAULT_TIME_CONSTANT,
        **env_kwargs: Any,
    ) -> None:
        if int(num_envs) != num_envs or num_envs < 1:
            raise ValueError(f"num_envs must be a positive integer, got {num_envs!r}")
        if int(frame_stack) != frame_stack or frame_stack < 1:
            raise ValueError(f"frame_stack must be a positive integer, got {frame_stack!r}")
        if env_kwargs.pop("backend", "numpy") != "numpy":
            raise ValueError("QuadTrackVecEnv always uses the numpy backend; drop the backend argument")
        if int(episode_steps) != episode_steps or episode_steps < 1:
            raise ValueError(f"episode_steps must be a positive integer, got {episode_steps!r}")
        n = int(num_envs)
        # One env per slot draws that slot's resets (its own np_random); the batch steps them all together.
        self._slots = [QuadTrackEnv(backend="numpy", **env_kwargs) for _ in range(n)]
        self._shell = first = self._slots[0]
        self._cached_targets: tuple[Any, np.ndarray, np.ndarray] | None = None
        self.episode_steps = int(episode_steps)
        self.cost_weights = first.cost_weights
        self.dt = first.dt
        self.frame_stack = int(frame_stack)
        self.detailed_info = bool(detailed_info)
        self.auto_reset = bool(auto_reset)
        if not 0 < action_scale <= 1:
            raise ValueError(f"action_scale must be in (0, 1], got {action_scale!r}")
        self.action_scale = float(action_scale)
        self.backend = NumpyBackend(
            params=first.params,
            drag=first.backend.drag,
            num_drones=n,
            rotor_time_constants=first.backend.rotor_time_constants,
        )
        self._model = make_disturbance(
            disturbance, dim=3, bound=disturbance_bound, **(disturbance_kwargs or {})
        )
        bound = self._model.bound
        self.disturbance_space = spaces.Box(-bound, bound, shape=(3,), dtype=np.float32)
        self._bound = float(self.disturbance_space.high[0])
        if not isinstance(observe_force, (bool, np.bool_)):
            raise ValueError(f"observe_force must be True or False, got {observe_force!r}")
        self._observer = (
            ForceObserver(n, self.dt, force_time_constant, first.params, first.backend.drag)
            if observe_force
            else None
        )
        prefix = FORCE_DIM if observe_force else 0
        observation_space = spaces.Box(
            -np.inf, np.inf, shape=(prefix + STATE_DIM * self.frame_stack,), dtype=np.float32
        )
        super().__init__(n, observation_space, first.action_space)

        self._rng = np.random.default_rng(None if seed is None else [int(seed), 0xD15])
        if seed is not None:
            self.seed(int(seed))
        self._k = np.zeros(n, dtype=np.int64)
        self._ended = np.zeros(n, dtype=bool)  # without auto-reset: slots whose episode is over
        self._frames = np.zeros((n, self.frame_stack, STATE_DIM), dtype=np.float32)
        self._target_position = np.zeros((n, self.episode_steps + 1, 3))
        self._target_velocity = np.zeros((n, self.episode_steps + 1, 3))
        # the replayed disturbance_sequence options: the channel's ReplayedSequence model, one column per slot
        self._replay = ReplayedSequence(np.zeros((1, n, 3)), bound=bound)
        self._replay.reset(self._rng, batch_shape=(n,))
        self._has_sequence = np.zeros(n, dtype=bool)
        self._model.reset(self._rng, batch_shape=(n,))
        self._actions = np.zeros((n, 4))
        self.last_costs: dict[str, np.ndarray] = {}
        self.last_disturbance = np.zeros((n, 3))
        self.last_position_error = np.zeros((n, 3))
        self.trajectories: list[Any] = [None] * n

    @property
    def neutral_observation(self) -> np.ndarray:
        """The observation of a drone hovering on its target, every frame: ``e_p = e_v = 0``, ``q = 1``.

        What an evaluation shows the policy for a slot whose episode is over (its action is discarded):
        a valid state, so that a policy such as the controller, which normalises ``q``, sees no zero
        quaternion.
        """
        frame = np.zeros(STATE_DIM, dtype=np.float32)
        frame[6] = 1.0  # q = (w, x, y, z) = (1, 0, 0, 0)
        frames = np.tile(frame, self.frame_stack)
        return frames if self._observer is None else np.concatenate([np.zeros(FORCE_DIM, np.float32), frames])

    @classmethod
    def from_env_fns(cls, env_fns: list[Callable[[], gym.Env]], **vec_env_kwargs: Any) -> VecEnv:
        """``len(env_fns)`` drones in one batch, configured as ``env_fns[0]()`` is: SB3's ``vec_env_cls``.

        SB3's ``make_vec_env`` and rl-zoo3 (a yml's ``vec_env_class``) call it with their env makers. Only
        the first is called, to read its configuration, and closed again: the ``gymnasium.make``
        arguments of ``QuadTrack-v0`` (its ``spec.kwargs``), its ``TimeLimit``, and the wrappers around
        it. ``Monitor`` becomes ``VecMonitor`` on the same file; a wrapper with a ``batched(venv)`` method
        (:class:`~gym_quad_adv.training.FlightReward`) becomes its batched form. Any other wrapper, or
        another env, is refused with a ``ValueError`` that names it.

        :param env_fns: the env makers, one per drone.
        :param vec_env_kwargs: more :class:`QuadTrackVecEnv` arguments (``auto_reset``, ``detailed_info``).
        """
        if len(env_fns) < 1:
            raise ValueError("QuadTrackVecEnv needs n_envs >= 1 env makers; set n_envs to a positive number")
        sample = env_fns[0]()
        try:
            kwargs, outer = _batched_configuration(sample)
        finally:
            sample.close()
        venv: VecEnv = cls(len(env_fns), **kwargs, **vec_env_kwargs)
        for wrapper in reversed(outer):  # from the innermost out, as make_vec_env wrapped them
            if isinstance(wrapper, Monitor):
                writer = wrapper.results_writer
                filename = writer.file_handler.name if writer is not None else None
                venv = VecMonitor(venv, filename=filename, info_keywords=wrapper.info_keywords)
            else:
                venv = wrapper.batched(venv)
        return venv

    # -- resets ---------------------------------------------------------------------------------------
    def _reset_slots(self, index: Iterable[int], seeds: list[int | None], options: list[dict]) -> None:
        index = list(index)
        states, sequences = [], {}
        for i, seed, opts in zip(index, seeds, options, strict=True):
            opts = dict(opts or {})
            sequence = opts.pop("disturbance_sequence", None)
            slot = self._slots[i]
            slot.reset(seed=seed, options=opts or None)
            if slot.episode_model is not None:  # model_randomisation: the model the slot drew
                draw = slot.episode_model
                self.backend.set_model(draw.params, draw.rotor_time_constants, index=[i])
            states.append(slot.state)
            self.trajectories[i] = slot.current_trajectory
            self._target_position[i], self._target_velocity[i] = self._targets(slot.current_trajectory)
            if sequence is not None:
                sequences[i] = np.asarray(sequence, dtype=np.float64)
        self.backend.reset_drones(np.array(index), np.array(states))
        self._k[index] = 0
        self._ended[index] = False
        mask = np.zeros(self.num_envs, dtype=bool)
        mask[index] = True
        self._model.reset_where(self._rng, mask)
        self._replay.reset_where(self._rng, mask)
        self._has_sequence[index] = False
        for i, sequence in sequences.items():
            if sequence.ndim != 2 or sequence.shape[1] != 3 or not np.all(np.isfinite(sequence)):
                raise ValueError(f"disturbance_sequence of slot {i} must be a finite (T, 3) array")
            values = self._replay.values
            if len(sequence) > len(
                values
            ):  # zero after a slot's own sequence, as ReplayedSequence replays it
                values = np.concatenate([values, np.zeros((len(sequence) - len(values), *values.shape[1:]))])
                self._replay.values = values
            values[:, i] = 0.0
            values[: len(sequence), i] = sequence
            self._has_sequence[i] = True
        frame = self._observe(np.array(index))[0]
        self._frames[index] = frame[:, None, :]
        if self._observer is not None:
            self._observer.reset(index)

    def _observations(self, index: np.ndarray | None = None) -> np.ndarray:
        """The flat observations of the slots in ``index`` (all): ``[w_hat, frames]`` or the frames."""
        index = slice(None) if index is None else index
        frames = self._frames[index]
        frames = frames.reshape(frames.shape[0], -1)
        if self._observer is None:
            return frames.copy()
        return np.concatenate([self._observer.observation(index), frames], axis=1)

    def _targets(self, trajectory: Any) -> tuple[np.ndarray, np.ndarray]:
        """The episode's target positions and velocities; fixed trajectories are computed once."""
        cached = self._cached_targets
        if cached is not None and cached[0] is trajectory:
            return cached[1], cached[2]
        position, velocity = trajectory.sample(np.arange(self.episode_steps + 1) * self.dt)
        if trajectory.name != "random":
            self._cached_targets = (trajectory, position, velocity)
        return position, velocity

    def reset(self) -> VecEnvObs:
        seeds = list(self._seeds)
        if seeds[0] is not None:  # SB3's seed(): slot i gets seed + i; the channel draws from seed
            self._rng = np.random.default_rng([int(seeds[0]), 0xD15])
        self._reset_slots(range(self.num_envs), seeds, list(self._options))
        self._reset_seeds()
        self._reset_options()
        self.reset_infos = [{} for _ in range(self.num_envs)]
        return self._observations()

    # -- stepping -------------------------------------------------------------------------------------
    def step_async(self, actions: np.ndarray) -> None:
        actions = np.asarray(actions, dtype=np.float64)
        if actions.ndim == 1 and self.num_envs == 1:
            actions = actions[None]
        if actions.shape not in ((self.num_envs, 4), (self.num_envs, 7)):
            raise ValueError(
                f"actions have shape {actions.shape}; expected ({self.num_envs}, 4) for u or "
                f"({self.num_envs}, 7) for [u, w]"
            )
        if not np.all(np.isfinite(actions)):
            raise ValueError("actions contain NaN or infinite values; check the policy's output")
        self._actions = actions

    def _disturbance(self) -> tuple[np.ndarray, str]:
        """``w`` of this step and its source, clipped to ``disturbance_space`` as the channel clips it."""
        if self._actions.shape[1] == 7:
            return clip_disturbance(self._actions[:, 4:], self._bound), "adversary"
        w = self._model.sample(self._rng)
        if not (self._model.draws_inside_bound and self._model.bound <= self._bound):
            w = clip_disturbance(w, self._bound)
        if self._has_sequence.any():  # the replay's step counts matter only from a slot's reset with one
            replay = clip_disturbance(self._replay.sample(self._rng), self._bound)
            w = np.where(self._has_sequence[:, None], replay, w)
        return w, "model"

    def _observe(
        self, index: np.ndarray | slice | None = None
    ) -> tuple[np.ndarray, dict[str, np.ndarray], np.ndarray]:
        """The frames, the cost terms and the position errors ``e_p`` (m) of the slots in ``index``."""
        index = slice(None) if index is None else index
        # a diverged simulation is a crash: its frame held finite, its cost the failure penalty alone
        lost, state = diverged(self.backend._state[index])
        rows = np.arange(self.num_envs)[index]
        k = np.minimum(self._k[index], self.episode_steps)  # finished slots without auto-reset hold still
        e_p = self._target_position[rows, k] - state[:, POSITION]
        e_v = self._target_velocity[rows, k] - state[:, VELOCITY]
        q = canonical_quaternion(state[:, QUATERNION])
        costs = user_cost(e_p, e_v, quat_to_euler(q), self.cost_weights)
        if lost.any():
            costs = charge_crash(costs, lost, self.cost_weights)
        frame = np.concatenate([e_p, e_v, q, state[:, BODY_RATES]], axis=1).astype(np.float32)
        return frame, costs, e_p

    def step_wait(self) -> VecEnvStepReturn:
        w, source = self._disturbance()
        # an ended episode's drone holds still: a crashed one would tumble until its state overflows
        ended = np.flatnonzero(self._ended)
        held = self.backend._state[ended].copy()
        before = self.backend._state.copy() if self._observer is not None else None
        rpm = action_to_rpm(self.action_scale * np.clip(self._actions[:, :4], -1.0, 1.0))
        self.backend.step(rpm, w)
        self.backend._state[ended] = held
        if self._observer is not None:
            self._observer.update(before, self.backend._state, rpm)
        self._k += 1
        frame, costs, self.last_position_error = self._observe()  # this step's, before any reset
        self._frames[:, :-1] = self._frames[:, 1:]
        self._frames[:, -1] = frame
        observations = self._observations()
        terminated = costs["failure"]
        truncated = self._k >= self.episode_steps
        dones = terminated | truncated
        self.last_costs, self.last_disturbance = costs, w
        if self.detailed_info:
            infos: list[dict[str, Any]] = [
                {
                    **{term: float(costs[term][i]) for term in COST_TERMS},
                    "failure": bool(terminated[i]),
                    "disturbance": w[i],
                    "disturbance_source": source,
                }
                for i in range(self.num_envs)
            ]
        else:  # what the algorithms read; the rest is in last_costs (per-slot dicts cost more than physics)
            cost_user = costs["cost_user"].tolist()
            infos = [{"disturbance": w[i], "cost_user": cost_user[i]} for i in range(self.num_envs)]
        done_index = np.flatnonzero(dones)
        if not self.auto_reset:
            self._ended[done_index] = True
        if done_index.size and self.auto_reset:
            for i in done_index:
                infos[i]["terminal_observation"] = observations[i].copy()
                infos[i]["TimeLimit.truncated"] = bool(truncated[i] and not terminated[i])
            self._reset_slots(done_index, [None] * done_index.size, [{}] * done_index.size)
            observations[done_index] = self._observations(done_index)
        return observations, -costs["cost_user"].astype(np.float32), dones, infos

    # -- VecEnv plumbing ------------------------------------------------------------------------------
    def _indices(self, indices: None | int | Iterable[int]) -> list[int]:
        if indices is None:
            return list(range(self.num_envs))
        return [indices] if isinstance(indices, int) else list(indices)

    def get_attr(self, attr_name: str, indices: None | int | Iterable[int] = None) -> list[Any]:
        index = self._indices(indices)
        if attr_name == "disturbance_model":
            return [self._model] * len(index)
        if attr_name == "trajectory":
            return [self.trajectories[i] for i in index]
        owner = self if hasattr(self, attr_name) else self._shell
        return [getattr(owner, attr_name)] * len(index)

    def set_attr(self, attr_name: str, value: Any, indices: None | int | Iterable[int] = None) -> None:
        raise AttributeError(
            f"QuadTrackVecEnv shares one configuration across slots; cannot set {attr_name!r} per slot: "
            "build a new QuadTrackVecEnv with the changed argument"
        )

    def env_method(
        self,
        method_name: str,
        *method_args: Any,
        indices: None | int | Iterable[int] = None,
        **method_kwargs: Any,
    ) -> list[Any]:
        return [
            getattr(self._slots[i], method_name)(*method_args, **method_kwargs)
            for i in self._indices(indices)
        ]

    def env_is_wrapped(self, wrapper_class: type, indices: None | int | Iterable[int] = None) -> list[bool]:
        return [False] * len(self._indices(indices))

    def close(self) -> None:
        for slot in self._slots:
            slot.close()
