r"""The evaluation protocol's core: common random numbers and rollouts.

Every policy of a comparison meets the same :class:`Scenarios`: the same reset seeds (hence the same
initial states and targets) and the same disturbance sequences ``W[i]`` of shape ``(T, d)``, pre-drawn
with a seeded generator and replayed through the disturbance channel
(``reset(options={"disturbance_sequence": W[i]})``). The cost difference between two policies on
episode ``i`` is then the policies' difference, not the draws'.

The metric of an episode is its total user cost :math:`C_i = \sum_{k<T_i} c_\text{user}(x_k, u_k)`,
read from the reward (``c_user = -reward``, the channel's contract). An episode *fails* when it ends
with ``terminated=True`` (for ``QuadTrack-v0`` that is the 1000 penalty), and it lasts at most ``T``
steps (the horizon the sequences were drawn for).

:func:`rollout` dispatches to a backend from :data:`ROLLOUT_BACKENDS`. The ``sequential`` backend
steps one episode at a time; a batched backend (all episodes stepping together, one policy forward per
step) registers itself with :func:`register_backend` and must return the same :class:`Rollouts`.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from typing import Any, Protocol, runtime_checkable

import gymnasium as gym
import numpy as np
from tqdm.auto import tqdm

from gym_quad_adv.disturbances import make_disturbance
from gym_quad_adv.force_observer import FORCE_DIM, reads_force
from gym_quad_adv.physics.base import STATE_DIM

__all__ = [
    "ROLLOUT_BACKENDS",
    "EpisodeRecord",
    "PolicyLike",
    "Rollouts",
    "Scenarios",
    "draw_scenarios",
    "episode_horizon",
    "frames_read",
    "make_env_for",
    "policy_action",
    "reads_policy_force",
    "register_backend",
    "rollout",
]


@runtime_checkable
class PolicyLike(Protocol):
    """Anything with SB3's ``predict(obs, deterministic=True)``: ``action`` or ``(action, state)``."""

    def predict(self, observation: Any, *args: Any, **kwargs: Any) -> Any: ...


def policy_action(policy: PolicyLike | Callable[[np.ndarray], Any], observation: Any) -> np.ndarray:
    """The deterministic action of ``policy`` at ``observation`` as a float64 array.

    Accepts SB3 models and controllers (``predict`` returns ``(action, state)``), objects whose
    ``predict`` returns the action alone, and plain callables ``f(obs) -> action``.
    """
    observation = newest_frames(policy, observation)
    if hasattr(policy, "predict"):
        out = policy.predict(observation, deterministic=True)
    elif callable(policy):
        out = policy(observation)
    else:
        raise TypeError(
            f"{type(policy).__name__} is not a policy: give an object with predict(obs, deterministic=True) "
            "or a callable obs -> action"
        )
    if isinstance(out, tuple):
        out = out[0]
    return np.asarray(out, dtype=np.float64)


def _width(policy: Any) -> int | None:
    """The length of the flat observation ``policy`` reads, or None when it reads any (a controller)."""
    space = getattr(policy, "observation_space", None)
    if isinstance(space, gym.spaces.Box) and len(space.shape) == 1:
        return int(space.shape[0])
    return None


def newest_frames(policy: Any, observation: Any) -> Any:
    """The newest frames of a flat frame-stacked ``observation`` that ``policy`` reads.

    A policy trained on ``k`` stacked frames flies in an env that stacks more (:func:`make_env_for`
    stacks as many as the longest-sighted policy of a comparison reads): the frames are flattened oldest
    first and padded with the reset observation, so the last ``k`` frames of a longer stack are exactly
    the ``k``-frame stack. An env with ``observe_force`` puts the force estimate in front,
    ``[w_hat, frames]`` (:mod:`gym_quad_adv.force_observer`): a policy that reads it gets it with its
    newest frames, one that does not gets the frames alone.
    """
    width = _width(policy)
    if width is None:
        return observation
    obs = np.asarray(observation)
    if obs.shape[-1] == width:
        return observation
    wants_force, has_force = reads_force(width), reads_force(obs.shape[-1])
    frames_width = width - FORCE_DIM if wants_force else width
    frames = obs[..., FORCE_DIM:] if has_force else obs
    if wants_force and not has_force:
        raise ValueError(
            f"{type(policy).__name__} reads the force estimate and {frames_width} values of frames, the env "
            "gives no estimate: make the env with observe_force=True (make_env_for does)"
        )
    if frames.shape[-1] < frames_width:
        raise ValueError(
            f"{type(policy).__name__} reads observations of {width} values, the env gives {obs.shape[-1]}: "
            "make the env with the frame_stack the policy was trained with (make_env_for does)"
        )
    newest = frames[..., -frames_width:]
    return np.concatenate([obs[..., :FORCE_DIM], newest], axis=-1) if wants_force else newest


def frames_read(policy: Any, env: gym.Env) -> int:
    """How many of ``env``'s unstacked frames the observation of ``policy`` holds (0: any, a controller).

    An observation with the force estimate in front (``3 + 13 k`` values, :func:`reads_policy_force`)
    holds ``k`` frames.

    :raises ValueError: when the policy's observation is not a whole number of the env's frames.
    """
    width = _width(policy)
    frame = env.unwrapped.observation_space.shape
    if width is None or len(frame) != 1:
        return 0
    if reads_policy_force(policy, env):
        width -= FORCE_DIM
    if width % frame[0]:
        raise ValueError(
            f"{type(policy).__name__} reads observations of {width} values, not a stack of "
            f"{env.spec.id if env.spec else type(env).__name__}'s {frame[0]}-value frames: evaluate it on "
            "the env it was trained on"
        )
    return width // frame[0]


def reads_policy_force(policy: Any, env: gym.Env) -> bool:
    """Whether ``policy`` reads the force estimate of ``env`` (``QuadTrack-v0``'s ``observe_force``)."""
    width = _width(policy)
    frame = env.unwrapped.observation_space.shape
    return width is not None and frame == (STATE_DIM,) and reads_force(width)


def make_env_for(
    policies: Sequence[Any], make_env: Callable[..., gym.Env], *args: Any, **kwargs: Any
) -> gym.Env:
    """``make_env(*args, **kwargs)``, stacking as many frames as the longest-sighted of ``policies`` reads.

    The env's default stack (four frames on ``QuadTrack-v0``) is kept when it is long enough; otherwise
    the env is made again with ``frame_stack`` set, and each policy reads its newest frames of it
    (:func:`newest_frames`): a policy trained on a longer history flies beside the others on the same
    episodes. When a policy reads the force estimate, the env is made with ``observe_force=True``, and
    the others read the frames without it.
    """
    env = make_env(*args, **kwargs)
    needed = max((frames_read(policy, env) for policy in policies), default=0)  # 0: none reads frames
    frame, width = env.unwrapped.observation_space.shape[0], env.observation_space.shape[0]
    observes_force = frame == STATE_DIM and reads_force(width)
    stacked = (width - FORCE_DIM * observes_force) // frame
    changes: dict[str, Any] = {}
    if needed > stacked:
        changes["frame_stack"] = needed
    if not observes_force and any(reads_policy_force(policy, env) for policy in policies):
        changes["observe_force"] = True
    if changes:
        env.close()
        env = make_env(*args, **{**kwargs, **changes})
    return env


@dataclass(frozen=True)
class Scenarios:
    """Pre-drawn randomness shared by every policy of a comparison (common random numbers).

    :ivar reset_seeds: ``(n,)`` seeds passed to ``env.reset(seed=...)``: the initial states.
    :ivar disturbances: ``(n, T, d)`` force sequences replayed through the channel.
    """

    reset_seeds: np.ndarray
    disturbances: np.ndarray
    disturbance: str = "uniform"
    bound: float = 0.2
    seed: int = 0

    def __post_init__(self) -> None:
        if self.disturbances.ndim != 3 or len(self.disturbances) != len(self.reset_seeds):
            raise ValueError(
                "Scenarios: disturbances must have shape (n_episodes, horizon, dim) with one row per seed, "
                f"got {self.disturbances.shape} for {len(self.reset_seeds)} seeds"
            )

    def __len__(self) -> int:
        return len(self.reset_seeds)

    @property
    def horizon(self) -> int:
        return int(self.disturbances.shape[1])

    @property
    def dim(self) -> int:
        return int(self.disturbances.shape[2])

    def subset(self, indices: Sequence[int]) -> Scenarios:
        """The scenarios of the given episodes only (same draws)."""
        idx = np.asarray(indices, dtype=int)
        return Scenarios(
            self.reset_seeds[idx], self.disturbances[idx], self.disturbance, self.bound, self.seed
        )


def draw_scenarios(
    n_episodes: int,
    horizon: int,
    dim: int = 3,
    disturbance: str = "uniform",
    bound: float = 0.2,
    seed: int = 0,
    disturbance_kwargs: dict[str, Any] | None = None,
) -> Scenarios:
    """Draw ``n_episodes`` reset seeds and disturbance sequences from one seeded generator.

    The models of :mod:`gym_quad_adv.disturbances` draw all episodes at once (``batch_shape=(n,)``).
    For the ``uniform`` model the underlying unit draws do not depend on ``bound``, so the same seed
    gives proportional sequences across a magnitude sweep (common random numbers across bounds too).
    """
    if int(n_episodes) < 1:
        raise ValueError(f"n_episodes must be >= 1, got {n_episodes!r}")
    if int(horizon) < 1:
        raise ValueError(f"horizon must be >= 1 control step, got {horizon!r}")
    rng = np.random.default_rng([int(seed), 0x5CE])
    reset_seeds = rng.integers(0, 2**31 - 1, size=int(n_episodes), dtype=np.int64)
    model = make_disturbance(disturbance, dim=int(dim), bound=float(bound), **(disturbance_kwargs or {}))
    # Its own stream: the number of reset seeds drawn above never shifts the forces.
    w_rng = np.random.default_rng([int(seed), 0xD15])
    model.reset(w_rng, batch_shape=(int(n_episodes),))
    sequences = np.stack([model.sample(w_rng) for _ in range(int(horizon))], axis=1)
    return Scenarios(reset_seeds, sequences.astype(np.float64), str(disturbance), float(bound), int(seed))


def episode_horizon(env: gym.Env, horizon: int | None = None) -> int:
    """Steps to draw sequences for: ``horizon``, else the env's ``spec.max_episode_steps`` (its TimeLimit)."""
    if horizon is not None:
        return int(horizon)
    steps = getattr(getattr(env, "spec", None), "max_episode_steps", None)
    if steps is None:
        raise ValueError(
            "the env has no max_episode_steps (a TimeLimit): pass horizon= the number of control steps per "
            "episode"
        )
    return int(steps)


@dataclass
class EpisodeRecord:
    """Per-step data of one recorded episode (for plots and independent checks)."""

    observations: np.ndarray  # (T_i + 1, *obs_shape), the reset observation first
    actions: np.ndarray  # (T_i, m)
    disturbances: np.ndarray  # (T_i, d), info["disturbance"]: the force actually applied
    costs: np.ndarray  # (T_i,), c_user = -reward
    infos: list[dict[str, Any]] = field(default_factory=list)


@dataclass
class Rollouts:
    """Per-episode results of one policy on a set of :class:`Scenarios`."""

    cost: np.ndarray  # (n,) total c_user
    failed: np.ndarray  # (n,) bool: terminated (the failure penalty)
    length: np.ndarray  # (n,) control steps
    records: dict[int, EpisodeRecord] = field(default_factory=dict)
    #: (n, horizon) position error ||e_p|| (m) per step, NaN after the episode ends; None where the env
    #: reports no positions
    error: np.ndarray | None = None

    @classmethod
    def empty(cls, n: int, horizon: int = 0) -> Rollouts:
        """Zero costs, no failures, zero lengths for ``n`` episodes: what a backend fills in."""
        error = np.full((n, horizon), np.nan) if horizon else None
        return cls(np.zeros(n), np.zeros(n, dtype=bool), np.zeros(n, dtype=np.int64), error=error)


def _sequential(
    policy: PolicyLike,
    env: gym.Env,
    scenarios: Scenarios,
    adversary: PolicyLike | None,
    record: Sequence[int],
    reset_options: dict[str, Any] | None,
    progress: bool | str,
) -> Rollouts:
    n, horizon = len(scenarios), scenarios.horizon
    result = Rollouts.empty(n, horizon)
    cost, failed, length, records = result.cost, result.failed, result.length, result.records
    keep = set(int(i) for i in record)
    desc = progress if isinstance(progress, str) else "episodes"
    for i in tqdm(range(n), desc=desc, disable=not progress, leave=False):
        options = {**(reset_options or {}), "disturbance_sequence": scenarios.disturbances[i]}
        obs, info = env.reset(seed=int(scenarios.reset_seeds[i]), options=options)
        trace: dict[str, list] = {"obs": [obs], "act": [], "w": [], "c": [], "info": []}
        total, k, terminated = 0.0, 0, False
        while k < horizon:
            u = policy_action(policy, obs)
            action = (
                u if adversary is None else np.concatenate([u.ravel(), policy_action(adversary, obs).ravel()])
            )
            obs, reward, terminated, truncated, info = env.step(action)
            total += -float(reward)
            if "position" in info and "target_position" in info:
                result.error[i, k] = np.linalg.norm(np.subtract(info["target_position"], info["position"]))
            k += 1
            if i in keep:
                trace["obs"].append(obs)
                trace["act"].append(u)
                trace["w"].append(
                    np.asarray(info.get("disturbance", np.zeros(scenarios.dim)), dtype=np.float64)
                )
                trace["c"].append(-float(reward))
                trace["info"].append(dict(info))
            if terminated or truncated:
                break
        cost[i], failed[i], length[i] = total, bool(terminated), k
        if i in keep:
            records[i] = EpisodeRecord(
                np.asarray(trace["obs"]),
                np.asarray(trace["act"]).reshape(k, -1),
                np.asarray(trace["w"]).reshape(k, -1),
                np.asarray(trace["c"]),
                trace["info"],
            )
    if np.isnan(result.error).all():
        result.error = None  # the env reports no positions
    return result


RolloutBackend = Callable[..., Rollouts]
ROLLOUT_BACKENDS: dict[str, RolloutBackend] = {"sequential": _sequential}


def register_backend(name: str, backend: RolloutBackend) -> None:
    """Register a rollout backend under ``name`` (same signature and result as the sequential one)."""
    ROLLOUT_BACKENDS[str(name)] = backend


def rollout(
    policy: PolicyLike | Callable[[np.ndarray], Any],
    env: gym.Env | Callable[[], gym.Env],
    scenarios: Scenarios,
    *,
    adversary: PolicyLike | None = None,
    record: Sequence[int] = (),
    reset_options: dict[str, Any] | None = None,
    progress: bool | str = False,
    backend: str = "sequential",
) -> Rollouts:
    """Run ``policy`` on every episode of ``scenarios``; return per-episode total cost and failure.

    :param policy: an SB3 model, a controller, or any ``predict``/callable (deterministic actions).
    :param env: an env offering the disturbance channel, or a zero-argument factory of one. Its
        ``disturbance_bound`` must be at least ``scenarios.bound`` (the channel clips ``w``).
    :param scenarios: the common random numbers (see :func:`draw_scenarios`).
    :param adversary: if given, ``w = adversary(obs)`` is sent as ``step([u, w])`` instead of the
        replayed sequence (the worst-case study). The reset seeds stay common.
    :param record: episode indices whose per-step data is kept in ``Rollouts.records``.
    :param reset_options: extra ``reset`` options (an initial state, say); merged with the sequence.
    :param progress: show a progress bar (a string sets its label).
    :param backend: a key of :data:`ROLLOUT_BACKENDS`.
    """
    if backend not in ROLLOUT_BACKENDS:
        raise ValueError(f"unknown rollout backend {backend!r}; choose one of {sorted(ROLLOUT_BACKENDS)}")
    if isinstance(env, gym.Env):
        space = env.get_wrapper_attr("disturbance_space") if _has_channel(env) else None
        if space is None:
            raise ValueError(
                "the env does not offer the disturbance channel (no disturbance_space): wrap it in "
                "gym_quad_adv.wrappers.DisturbanceChannel"
            )
        if space.shape[0] != scenarios.dim:
            raise ValueError(
                f"the scenarios carry {scenarios.dim} disturbance components per step but the env's "
                f"disturbance_space has {space.shape[0]}; draw them with dim={space.shape[0]}"
            )
        # a float32 space holds 0.35 as 0.34999999: compare at the space's own precision
        space_bound = float(np.max(space.high))
        if adversary is None and space_bound < scenarios.bound * (1 - np.finfo(space.dtype).eps):
            raise ValueError(
                f"the env's disturbance bound {space_bound} is below the scenarios' bound "
                f"{scenarios.bound}: the channel would clip the forces; make the env with "
                f"disturbance_bound={scenarios.bound}"
            )
    if not isinstance(env, gym.Env):  # a factory: every backend receives the env itself
        env = env()
    return ROLLOUT_BACKENDS[backend](policy, env, scenarios, adversary, record, reset_options, progress)


def _has_channel(env: gym.Env) -> bool:
    try:
        env.get_wrapper_attr("disturbance_space")
    except AttributeError:
        return False
    return True
