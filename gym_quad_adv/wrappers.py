"""The disturbance channel: how a robust algorithm reaches an environment's external input.

Contract (what every algorithm in ``sb3_robust`` relies on, and all it relies on)
---------------------------------------------------------------------------------
An environment *offers the channel* when:

1. ``env.get_wrapper_attr("disturbance_space")`` (``VecEnv.get_attr("disturbance_space")[0]``) is a
   bounded :class:`gymnasium.spaces.Box` in the disturbance's physical units (newtons for
   ``QuadTrack-v0``);
2. ``env.action_space`` is the user's action space only;
3. ``env.step(u)`` with ``u`` of shape ``action_space.shape`` lets the configured disturbance model
   supply ``w``; ``env.step(np.concatenate([u, w]))`` applies the adversary's ``w`` instead. ``w`` is
   clipped to ``disturbance_space``; a non-finite action or a wrong shape raises ``ValueError``;
4. ``info["disturbance"]`` is the ``w`` actually applied (after clipping) during that step;
5. the reward is the user's alone (``-c_user``): the channel never adds ``eta^2 ||w||^2``.

The contract holds through ``Monitor``, ``TimeLimit``, ``DummyVecEnv``, ``SubprocVecEnv`` and
``VecNormalize``: they forward the action array untouched and the attribute lookup reaches the wrapper.

The wrapper is generic. It needs from the wrapped environment only an *external-input hook*: a
callable ``hook(w)`` that makes the next ``step`` apply ``w``. By default it uses
``env.unwrapped.set_disturbance`` and ``env.unwrapped.disturbance_dim``.

An environment may also offer a fused entry point, ``step_with_disturbance(u, w)``: one step with ``w``
applied, taking ``u`` and ``w`` as lists of floats that the channel has already checked (finite, the
right lengths, ``w`` clipped), and returning ``info["disturbance"]``, ``w`` as an array. When the channel
wraps such an environment directly and uses its default hook, it calls that method instead of ``hook(w)``
followed by ``step(u)``, with the same result: it saves the second round of checks and the numpy
conversions per step (``tests/test_wrappers.py`` checks it on a small environment).

The channel clips ``w`` to ``disturbance_space``: always an adversary's, and a model's only when the model
does not declare ``draws_inside_bound`` (the built-in models do; a replayed sequence does not).
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

import gymnasium as gym
import numpy as np
from gymnasium import spaces

from gym_quad_adv.checks import all_finite, check_options, check_seed
from gym_quad_adv.disturbances import DisturbanceModel, ReplayedSequence, make_disturbance

__all__ = ["DisturbanceChannel", "FlatFrameStack", "clip_disturbance", "split_joint_action"]


def _joint_shape_error(shape: tuple[int, ...], user_dim: int, disturbance_dim: int) -> ValueError:
    return ValueError(
        f"action has shape {shape}; the disturbance channel expects u of shape ({user_dim},) "
        f"or the concatenation [u, w] of shape ({user_dim + disturbance_dim},)"
    )


def _non_finite_error(action: Any) -> ValueError:
    return ValueError(f"action contains NaN or infinite values: {action}; check the policy's output")


def _real_array(action: Any) -> np.ndarray:
    """``action`` as float64, or a ``ValueError`` that says what it was (complex, objects, a dict...)."""
    if isinstance(action, np.ndarray) and action.dtype.kind not in "biuf":
        raise ValueError(f"action must be an array of real numbers, got dtype {action.dtype}: {action!r}")
    try:
        return np.asarray(action, dtype=np.float64)
    except (TypeError, ValueError):
        raise ValueError(f"action must be an array of real numbers, got {action!r}") from None


def clip_disturbance(w: Any, bound: float) -> Any:
    """``w`` clipped to the channel's box ``[-bound, bound]`` per component: a list of floats, or an array.

    The channel clips an adversary's ``w`` always, and a model's when the model does not declare
    ``draws_inside_bound`` (a replayed sequence); ``bound`` is the float32 ``disturbance_space``'s.
    """
    if isinstance(w, np.ndarray):
        return np.clip(w, -bound, bound)
    if all(-bound <= x <= bound for x in w):  # the usual case: no new list
        return w
    return [-bound if x < -bound else bound if x > bound else x for x in w]


def split_joint_action(
    action: np.ndarray, user_dim: int, disturbance_dim: int
) -> tuple[np.ndarray, np.ndarray | None]:
    """Split ``[u]`` or ``[u, w]`` into ``(u, w or None)``; raise ``ValueError`` on anything else."""
    array = _real_array(action)
    if array.shape not in ((user_dim,), (user_dim + disturbance_dim,)):
        raise _joint_shape_error(array.shape, user_dim, disturbance_dim)
    if not all_finite(array.tolist()):
        raise _non_finite_error(array)
    if array.shape == (user_dim,):
        return array, None
    return array[:user_dim], array[user_dim:]


class DisturbanceChannel(gym.Wrapper):
    """Expose an environment's external input as ``disturbance_space`` plus ``step([u, w])``.

    :param env: the environment; it must offer an external-input hook (see the module docstring).
    :param disturbance: model used when ``step`` receives ``u`` alone: a name from
        :data:`gym_quad_adv.disturbances.DISTURBANCE_MODELS` or a :class:`DisturbanceModel`.
    :param disturbance_bound: half-width of ``disturbance_space`` and of the model's draws.
    :param disturbance_kwargs: extra arguments of the model (``frequency``, ``mean_hold_steps``...).
    :param hook: callable applying ``w`` on the next step; default ``env.unwrapped.set_disturbance``.
    :param disturbance_dim: number of components; default ``env.unwrapped.disturbance_dim``.

    ``reset(options={"disturbance_sequence": W})`` replays ``W[k]`` (shape ``(T, dim)``) for that episode:
    the evaluation uses it to give every policy the same disturbances (common random numbers).
    """

    def __init__(
        self,
        env: gym.Env,
        disturbance: str | DisturbanceModel = "none",
        disturbance_bound: float = 0.1,
        disturbance_kwargs: dict[str, Any] | None = None,
        hook: Callable[[np.ndarray], None] | None = None,
        disturbance_dim: int | None = None,
    ) -> None:
        super().__init__(env)
        if not isinstance(env.action_space, spaces.Box):
            raise ValueError(f"the disturbance channel needs a Box action space, got {env.action_space}")
        default_hook = getattr(env.unwrapped, "set_disturbance", None)
        uses_default_hook = hook is None or hook == default_hook
        if hook is None:
            hook = default_hook
        if not callable(hook):
            raise ValueError(
                f"{type(env.unwrapped).__name__} has no external-input hook: give DisturbanceChannel a "
                "hook(w) callable, or implement set_disturbance(w) and disturbance_dim on the env"
            )
        if disturbance_dim is None:
            disturbance_dim = getattr(env.unwrapped, "disturbance_dim", None)
        if disturbance_dim is None:
            raise ValueError("pass disturbance_dim: the env does not define disturbance_dim")
        self._hook = hook
        # the fused entry point (see the module docstring), only when the default hook is in use and
        # nothing sits between this wrapper and the environment that would miss the step; an env with a
        # given hook need not have set_disturbance at all
        fused = getattr(env, "step_with_disturbance", None)
        self._fused_step = fused if env is env.unwrapped and uses_default_hook else None
        self._model = make_disturbance(
            disturbance, dim=int(disturbance_dim), bound=disturbance_bound, **(disturbance_kwargs or {})
        )
        bound = self._model.bound
        self.disturbance_space = spaces.Box(-bound, bound, shape=(int(disturbance_dim),), dtype=np.float32)
        # the per-step path uses these plain copies (attribute chains and np.clip cost more than the step)
        self._user_dim = int(env.action_space.shape[0])
        self._disturbance_dim = int(disturbance_dim)
        self._bound = float(self.disturbance_space.high[0])  # the box is [-bound, bound] in every component
        self._episode_model: DisturbanceModel = self._model
        self._check_model = True  # whether the episode model's draws are clipped (see step)
        self._rng = np.random.default_rng()

    @property
    def disturbance_model(self) -> DisturbanceModel:
        """The model that supplies ``w`` when the action holds ``u`` alone."""
        return self._model

    def reset(
        self, *, seed: int | None = None, options: dict[str, Any] | None = None
    ) -> tuple[Any, dict[str, Any]]:
        # Every option is checked, and the wrapped env reset, before this wrapper changes any state: a
        # failed reset leaves the channel as it was.
        check_options(options)
        check_seed(seed)
        sequence = None
        if options and "disturbance_sequence" in options:
            options = dict(options)
            sequence = options.pop("disturbance_sequence")
            if np.ndim(sequence) != 2:
                raise ValueError(
                    "disturbance_sequence must be an array of shape (steps, "
                    f"{self._disturbance_dim}), one force per step; got shape {np.shape(sequence)}"
                )
        episode_model = (
            self._model if sequence is None else ReplayedSequence(sequence, bound=self._model.bound)
        )
        if episode_model.dim != self._disturbance_dim:
            raise ValueError(
                f"disturbance_sequence has {episode_model.dim} components per step; "
                f"the channel has {self._disturbance_dim}"
            )
        result = self.env.reset(seed=seed, options=options or None)
        if seed is not None:
            # Its own stream, derived from the seed: the env's draws at reset do not shift w's draws.
            self._rng = np.random.default_rng([int(seed), 0xD15])
        self._episode_model = episode_model
        self._episode_model.reset(self._rng)
        # the float32 space's bound may round below the model's
        self._check_model = not (episode_model.draws_inside_bound and episode_model.bound <= self._bound)
        return result

    def step(self, action: np.ndarray) -> tuple[Any, float, bool, bool, dict[str, Any]]:
        # Plain floats on the per-step path: numpy's per-call cost on 3- and 7-vectors (asarray, clip,
        # isfinite) is larger than the arithmetic, and this wrapper must not cost as much as the physics.
        if type(action) is not np.ndarray or action.ndim != 1 or action.dtype.kind not in "biuf":
            user, adversary = split_joint_action(action, self._user_dim, self._disturbance_dim)
            action = user if adversary is None else np.concatenate([user, adversary])
        values = action.tolist()
        n_user = self._user_dim
        if len(values) not in (n_user, n_user + self._disturbance_dim):
            raise _joint_shape_error(action.shape, n_user, self._disturbance_dim)
        if not all_finite(values):
            raise _non_finite_error(action)
        if len(values) == n_user:
            w, source, user = self._episode_model.sample_list(self._rng), "model", values
            check = self._check_model  # the built-in models draw inside the box; a replayed sequence may not
        else:
            w, source, user, check = values[n_user:], "adversary", values[:n_user], True
        if check:
            w = clip_disturbance(w, self._bound)
        if self._fused_step is not None:  # its info holds w as "disturbance" (see the module docstring)
            obs, reward, terminated, truncated, info = self._fused_step(user, w)
            if "disturbance" not in info:  # an env written to the earlier contract
                info["disturbance"] = np.array(w)
        else:
            applied = np.array(w)
            self._hook(applied)
            obs, reward, terminated, truncated, info = self.env.step(action[:n_user])
            info["disturbance"] = applied
        info["disturbance_source"] = source
        return obs, reward, terminated, truncated, info


class FlatFrameStack(gym.Wrapper):
    """The last ``stack_size`` observations, oldest first, flattened into one vector.

    The same observations as gymnasium's ``FlattenObservation(FrameStackObservation(env, stack_size,
    padding_type="reset"))`` (``tests/test_quad_track.py`` checks it): at reset every slot holds the
    first observation. One shift of a buffer instead of gymnasium's deque, ``concatenate``, ``deepcopy``
    and ``flatten``, which cost ``QuadTrack-v0`` more per step than its whole environment minus the
    physics. Works for flat ``Box`` observation spaces.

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
