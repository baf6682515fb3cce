r"""The base classes of the two-player algorithms: TD3 with a second actor, the adversary.

:class:`TwoPlayerTD3` is SB3's :class:`~stable_baselines3.td3.TD3` with a user actor ``u = pi(x)``
(``policy.actor``), an adversary actor ``w = mu(x)`` (``policy.adversary``) on the box
``disturbance_space``, and a critic (``policy.critic``), each with its own optimizer. It owns what every
two-player algorithm shares:

* the validation of the shared hyperparameters (once, here);
* three learning rates, ``learning_rate`` (user), ``adversary_learning_rate`` and ``critic_learning_rate``,
  each a float or a schedule, applied by :meth:`~TwoPlayerTD3._update_learning_rates` (logged as
  ``train/...``);
* both players' exploration (:meth:`~TwoPlayerTD3._sample_players`): the adversary's noise ``e_2`` is
  vectorized over the envs and reset per finished episode, like SB3's ``action_noise``;
* :meth:`~TwoPlayerTD3.predict_disturbance`, the adversary's aliases and their saving and loading;
* a stop with an error naming the loss when training diverges (a NaN or infinite loss).

:class:`ChannelTD3` adds an adversary that acts through the disturbance channel
(``docs/guide/disturbance_channel.md``): the channel's checks, the joint action ``[u, w]`` for
``env.step``, the :class:`~sb3_robust.common.buffers.GameReplayBuffer` and the game's rollout logs. RDDPG,
RDPG and RARL build on it; PR-MDP and NR-MDP, whose adversary acts on the user's own action channel, build
on :class:`TwoPlayerTD3` directly. Each subclass writes its own mathematics: its ``train()`` and, where the
players' actions combine differently, its ``_sample_action``.
"""

from __future__ import annotations

import math
import pathlib
from collections.abc import Iterable
from io import BufferedIOBase
from typing import Any, ClassVar, TypeVar

import numpy as np
import torch as th
from gymnasium import spaces
from stable_baselines3.common.buffers import ReplayBuffer
from stable_baselines3.common.noise import ActionNoise, VectorizedActionNoise
from stable_baselines3.common.policies import BasePolicy
from stable_baselines3.common.type_aliases import GymEnv, MaybeCallback, Schedule
from stable_baselines3.common.utils import (
    FloatSchedule,
    get_parameters_by_name,
    polyak_update,
    update_learning_rate,
)
from stable_baselines3.td3 import TD3

from sb3_robust.common.atomic_files import save_model
from sb3_robust.common.buffers import GameReplayBuffer, check_eta
from sb3_robust.common.channel import get_disturbance_space
from sb3_robust.common.noise import check_noise_scales, make_noise
from sb3_robust.common.policies import AdversarialTD3Policy
from sb3_robust.common.saved_zip import check_zip_algorithm

__all__ = [
    "ChannelTD3",
    "TwoPlayerTD3",
    "check_count",
    "check_int",
    "check_learning_rate",
    "check_train_freq",
]

SelfTwoPlayerTD3 = TypeVar("SelfTwoPlayerTD3", bound="TwoPlayerTD3")


def check_learning_rate(value: float | Schedule, name: str) -> float | Schedule:
    """Accept a positive finite float or a callable schedule; raise ``ValueError`` otherwise."""
    if callable(value):
        return value
    if isinstance(value, bool) or not isinstance(value, (int, float, np.floating)):
        raise ValueError(f"{name} must be a float or a schedule (callable of progress), got {value!r}")
    if not (np.isfinite(value) and value > 0):
        raise ValueError(f"{name}={value}: learning rates must be finite and > 0")
    return float(value)


def check_train_freq(value: Any) -> None:
    """``train_freq``: a positive integer, or ``(n, "step" | "episode")`` with ``n >= 1``."""
    if isinstance(value, (tuple, list)) and len(value) == 2 and value[1] in ("step", "episode"):
        check_int(value[0], "train_freq[0]", 1)
    elif not isinstance(value, (tuple, list)):
        check_int(value, "train_freq", 1)
    else:
        raise ValueError(f"train_freq={value!r} must be an integer >= 1 or (n, 'step' | 'episode')")


def check_count(value: Any, name: str, minimum: int = 0) -> int:
    """A whole number ``>= minimum``, such as env steps (``1e5`` from a yml counts; a bool does not)."""
    numeric = not isinstance(value, bool) and isinstance(value, (int, float, np.integer, np.floating))
    if not numeric or not math.isfinite(value) or int(value) != value or value < minimum:
        raise ValueError(f"{name} must be a whole number >= {minimum}, got {value!r}")
    return int(value)


def check_int(value: Any, name: str, minimum: int) -> int:
    """Accept an integer ``>= minimum`` (not a bool); raise ``ValueError`` naming the argument otherwise."""
    if isinstance(value, bool) or not isinstance(value, (int, np.integer)) or value < minimum:
        raise ValueError(f"{name}={value!r} must be an integer >= {minimum}")
    return int(value)


class TwoPlayerTD3(TD3):
    """TD3 with a user, an adversary and a critic (see the module docstring).

    A subclass calls ``super().__init__(..., _init_setup_model=False)``, sets its own attributes and
    ``disturbance_space`` (the adversary's box), then calls ``self._setup_model()``, as SB3's algorithms do.

    :param policy: the policy model (``"MlpPolicy"``) or class.
    :param env: the environment, or its registered id.
    :param learning_rate: the user actor's learning rate (float or schedule).
    :param adversary_learning_rate: the adversary actor's learning rate.
    :param critic_learning_rate: the critics' learning rate.
    :param buffer_size: size of the replay buffer.
    :param learning_starts: steps of uniform random actions of both players before learning starts.
    :param batch_size: mini-batch size of each gradient update.
    :param tau: soft-update coefficient of every target network.
    :param gamma: discount factor.
    :param train_freq: update the model every ``train_freq`` steps (or ``(n, "episode")``).
    :param gradient_steps: gradient steps per rollout (``-1``: as many as env steps collected).
    :param action_noise: the user's exploration noise ``e_1``: a float std of Gaussian noise on the
        normalized action, an ``ActionNoise``, or ``None``.
    :param adversary_noise: the adversary's exploration noise ``e_2`` on its normalized action, same forms.
    :param replay_buffer_class: the replay buffer class, or ``None`` for the algorithm's default.
    :param replay_buffer_kwargs: keyword arguments of the replay buffer.
    :param optimize_memory_usage: SB3's memory-efficient replay buffer layout.
    :param policy_delay: the actors and the targets are updated once every ``policy_delay`` critic updates.
    :param target_policy_noise: std of the user's target smoothing noise (normalized units).
    :param target_noise_clip: clip of the user's target smoothing noise.
    :param adversary_target_noise: std of the adversary's target smoothing noise.
    :param adversary_target_noise_clip: clip of the adversary's target smoothing noise.
    :param stats_window_size: episodes averaged in the rollout logs.
    :param tensorboard_log: TensorBoard log directory (``None``: no TensorBoard).
    :param policy_kwargs: keyword arguments of the policy (``net_arch``, ``adversary_net_arch``, ...).
    :param verbose: verbosity (0, 1 or 2).
    :param seed: seed of the random generators.
    :param device: PyTorch device.
    :param _init_setup_model: build the networks on construction.
    """

    policy: AdversarialTD3Policy
    disturbance_space: spaces.Box
    adversary_noise: ActionNoise | None
    #: the losses whose NaN or infinite value stops training
    _LOSSES: ClassVar[tuple[str, ...]] = ("train/critic_loss", "train/actor_loss", "train/adversary_loss")

    def __init__(
        self,
        policy: str | type[BasePolicy],
        env: GymEnv | str | None,
        learning_rate: float | Schedule = 1e-4,
        adversary_learning_rate: float | Schedule = 1e-4,
        critic_learning_rate: float | Schedule = 1e-3,
        buffer_size: int = 1_000_000,
        learning_starts: int = 100,
        batch_size: int = 256,
        tau: float = 0.005,
        gamma: float = 0.99,
        train_freq: int | tuple[int, str] = 1,
        gradient_steps: int = 1,
        action_noise: ActionNoise | float | None = 0.2,
        adversary_noise: ActionNoise | float | None = 0.2,
        replay_buffer_class: type[ReplayBuffer] | None = None,
        replay_buffer_kwargs: dict[str, Any] | None = None,
        optimize_memory_usage: bool = False,
        policy_delay: int = 2,
        target_policy_noise: float = 0.2,
        target_noise_clip: float = 0.5,
        adversary_target_noise: float = 0.2,
        adversary_target_noise_clip: float = 0.5,
        stats_window_size: int = 100,
        tensorboard_log: str | None = None,
        policy_kwargs: dict[str, Any] | None = None,
        verbose: int = 0,
        seed: int | None = None,
        device: th.device | str = "auto",
        _init_setup_model: bool = True,
    ) -> None:
        check_learning_rate(learning_rate, "learning_rate")
        check_int(batch_size, "batch_size", 1)
        check_int(buffer_size, "buffer_size", 1)
        check_int(learning_starts, "learning_starts", 0)
        check_train_freq(train_freq)
        check_int(policy_delay, "policy_delay", 1)
        check_noise_scales(
            target_policy_noise=target_policy_noise,
            target_noise_clip=target_noise_clip,
            adversary_target_noise=adversary_target_noise,
            adversary_target_noise_clip=adversary_target_noise_clip,
        )
        if not 0 < gamma <= 1 or not 0 < tau <= 1:
            raise ValueError(f"need 0 < gamma <= 1 and 0 < tau <= 1, got gamma={gamma}, tau={tau}")
        super().__init__(
            policy,
            env,
            learning_rate=learning_rate,
            buffer_size=buffer_size,
            learning_starts=learning_starts,
            batch_size=batch_size,
            tau=tau,
            gamma=gamma,
            train_freq=train_freq,
            gradient_steps=gradient_steps,
            action_noise=None,  # made an ActionNoise from the float or object below, in _setup_model
            replay_buffer_class=replay_buffer_class,
            replay_buffer_kwargs=replay_buffer_kwargs,
            optimize_memory_usage=optimize_memory_usage,
            n_steps=1,
            policy_delay=policy_delay,
            target_policy_noise=target_policy_noise,
            target_noise_clip=target_noise_clip,
            stats_window_size=stats_window_size,
            tensorboard_log=tensorboard_log,
            policy_kwargs=policy_kwargs,
            verbose=verbose,
            seed=seed,
            device=device,
            _init_setup_model=False,
        )
        self.action_noise = action_noise  # type: ignore[assignment]
        self.adversary_noise = adversary_noise  # type: ignore[assignment]
        self.adversary_learning_rate = check_learning_rate(adversary_learning_rate, "adversary_learning_rate")
        self.critic_learning_rate = check_learning_rate(critic_learning_rate, "critic_learning_rate")
        self.adversary_target_noise = adversary_target_noise
        self.adversary_target_noise_clip = adversary_target_noise_clip

    # --- setup --------------------------------------------------------------------------------------
    def _setup_model(self) -> None:
        self.action_noise = make_noise(
            self.action_noise, int(np.prod(self.action_space.shape)), "action_noise"
        )
        self.adversary_noise = make_noise(
            self.adversary_noise, self.disturbance_space.shape[0], "adversary_noise"
        )
        super()._setup_model()
        self.adversary_batch_norm_stats = get_parameters_by_name(self.adversary, ["running_"])
        self.adversary_batch_norm_stats_target = get_parameters_by_name(self.adversary_target, ["running_"])
        self._update_learning_rates(log=False)

    def _setup_lr_schedule(self) -> None:
        super()._setup_lr_schedule()
        self.adversary_lr_schedule = FloatSchedule(self.adversary_learning_rate)
        self.critic_lr_schedule = FloatSchedule(self.critic_learning_rate)

    def _create_aliases(self) -> None:
        super()._create_aliases()
        self.adversary = self.policy.adversary
        self.adversary_target = self.policy.adversary_target

    def _update_learning_rates(self, log: bool = True) -> None:
        """Set each player's and the critic's learning rate from its schedule (logged as train/...)."""
        progress = self._current_progress_remaining
        for key, optimizer, schedule in (
            ("learning_rate", self.actor.optimizer, self.lr_schedule),
            ("adversary_learning_rate", self.adversary.optimizer, self.adversary_lr_schedule),
            ("critic_learning_rate", self.critic.optimizer, self.critic_lr_schedule),
        ):
            rate = schedule(progress)
            update_learning_rate(optimizer, rate)
            if log:
                self.logger.record(f"train/{key}", rate)

    def _update_targets(self) -> None:
        """The soft updates ``theta' <- tau theta + (1 - tau) theta'`` of the critic's and both actors'
        targets, with SB3's ``polyak_update``; batch-norm statistics are copied, as in TD3."""
        polyak_update(self.critic.parameters(), self.critic_target.parameters(), self.tau)
        polyak_update(self.actor.parameters(), self.actor_target.parameters(), self.tau)
        polyak_update(self.adversary.parameters(), self.adversary_target.parameters(), self.tau)
        polyak_update(self.critic_batch_norm_stats, self.critic_batch_norm_stats_target, 1.0)
        polyak_update(self.actor_batch_norm_stats, self.actor_batch_norm_stats_target, 1.0)
        polyak_update(self.adversary_batch_norm_stats, self.adversary_batch_norm_stats_target, 1.0)

    # --- acting -------------------------------------------------------------------------------------
    def _setup_learn(self, *args: Any, **kwargs: Any) -> Any:
        result = super()._setup_learn(*args, **kwargs)
        noise = self.adversary_noise
        if noise is not None and self.n_envs > 1 and not isinstance(noise, VectorizedActionNoise):
            self.adversary_noise = VectorizedActionNoise(noise, self.n_envs)
        return result

    def _sample_players(
        self,
        learning_starts: int,
        action_noise: ActionNoise | None,
        adversary_noise: ActionNoise | None,
        n_envs: int,
    ) -> tuple[np.ndarray, np.ndarray]:
        """Algorithm 1, line 8: ``u = pi(x) + e_1`` and ``w = mu(x) + e_2``, both normalized to ``[-1, 1]``.

        During the warm-up ``u`` is SB3's uniform draw, and ``w`` is drawn uniformly from its box too, so
        that the critic sees the curvature of ``Q`` in ``w`` from the start.

        :return: ``u`` of shape ``(n_envs, m)`` and ``w`` of shape ``(n_envs, d)``.
        """
        _, u = super()._sample_action(learning_starts, action_noise, n_envs)  # SB3's: normalized, noisy
        if self.num_timesteps < learning_starts:
            w = np.random.uniform(-1.0, 1.0, size=(n_envs, self.disturbance_space.shape[0]))
        else:
            # mu(x) is the adversary's tanh output, already normalized (SB3's predict of u above left the
            # policy in evaluation mode)
            obs, _ = self.policy.obs_to_tensor(self._last_obs)
            with th.no_grad():
                w = self.adversary(obs).cpu().numpy()
            if adversary_noise is not None:
                w = np.clip(w + adversary_noise(), -1.0, 1.0)
        return u.reshape(n_envs, -1), w.reshape(n_envs, -1)

    def predict_disturbance(self, observation: np.ndarray, deterministic: bool = True) -> np.ndarray:
        """The adversary's ``w = mu(x)`` in the units of its box (no exploration noise).

        ``(d,)`` for one observation, ``(n, d)`` for a batch of ``n``.
        """
        return self.policy.predict_disturbance(observation, deterministic=deterministic)

    def _store_transition(
        self,
        replay_buffer: ReplayBuffer,
        buffer_action: np.ndarray,
        new_obs: Any,
        reward: np.ndarray,
        dones: np.ndarray,
        infos: list[dict[str, Any]],
    ) -> None:
        super()._store_transition(replay_buffer, buffer_action, new_obs, reward, dones, infos)
        # A new noise process for the adversary in each env whose episode ended, as SB3 does for action_noise
        if self.adversary_noise is not None:
            for i in np.flatnonzero(dones):
                if isinstance(self.adversary_noise, VectorizedActionNoise):
                    self.adversary_noise.reset([i])
                else:
                    self.adversary_noise.reset()

    def _on_step(self) -> None:
        """After every env step: stop with an error naming the loss when the last ``train()`` logged a NaN
        or an infinite one (a model that never trained must not be saved as if it had)."""
        super()._on_step()
        recorded = self._logger.name_to_value if getattr(self, "_logger", None) is not None else {}
        for key in self._LOSSES:
            value = recorded.get(key)
            if value is not None and not math.isfinite(value):
                raise ValueError(
                    f"{key} is {value} after {self.num_timesteps} steps: training diverged, so it stops "
                    "here and no final model is saved; lower the learning rates or check the rewards"
                )

    def learn(
        self: SelfTwoPlayerTD3,
        total_timesteps: int,
        callback: MaybeCallback = None,
        log_interval: int = 4,
        tb_log_name: str | None = None,
        reset_num_timesteps: bool = True,
        progress_bar: bool = False,
    ) -> SelfTwoPlayerTD3:
        """SB3's ``learn``; the TensorBoard run is named after the algorithm unless ``tb_log_name`` says."""
        return super().learn(
            total_timesteps=total_timesteps,
            callback=callback,
            log_interval=log_interval,
            tb_log_name=tb_log_name or type(self).__name__,
            reset_num_timesteps=reset_num_timesteps,
            progress_bar=progress_bar,
        )

    # --- saving -------------------------------------------------------------------------------------
    @classmethod
    def load(cls, path: Any, *args: Any, **kwargs: Any) -> Any:
        """SB3's ``load``, after checking that the zip holds this algorithm's model (else it names it)."""
        if isinstance(path, (str, pathlib.Path)):
            check_zip_algorithm(path, cls.__name__)
        return super().load(path, *args, **kwargs)

    def save(
        self,
        path: str | pathlib.Path | BufferedIOBase,
        exclude: Iterable[str] | None = None,
        include: Iterable[str] | None = None,
    ) -> None:
        """SB3's ``save``; to a path, through a temporary file renamed into place, so that a failed write
        (a full disk) leaves no truncated zip under the model's name (``WriteFailed`` names the folder)."""
        if isinstance(path, (str, pathlib.Path)):
            save_model(self, path, exclude=exclude, include=include)
        else:
            super().save(path, exclude=exclude, include=include)

    def _excluded_save_params(self) -> list[str]:
        return [*super()._excluded_save_params(), "adversary", "adversary_target"]

    def _get_torch_save_params(self) -> tuple[list[str], list[str]]:
        state_dicts, torch_vars = super()._get_torch_save_params()
        return [*state_dicts, "adversary.optimizer"], torch_vars


class ChannelTD3(TwoPlayerTD3):
    r"""A :class:`TwoPlayerTD3` whose adversary acts through the disturbance channel (RDDPG, RDPG, RARL).

    * The channel: ``disturbance_space`` is read from the env (``ValueError`` naming the contract when
      absent), and checked again on ``set_env`` and on ``load(path, env=...)``.
    * The joint action: :meth:`_sample_action` returns ``[u, w]`` for ``env.step`` (physical units) and
      for the replay buffer (normalized).
    * The :class:`~sb3_robust.common.buffers.GameReplayBuffer`: it stores ``[u, w]`` and samples the game
      reward ``-c = -(c_user - eta^2 ||w||^2)``, consistently scaled under ``VecNormalize``.
    * Logging, per step averaged over the steps since the last dump: ``rollout/mean_abs_w`` (mean
      ``|w_i|`` in physical units), ``rollout/user_cost``, the env's own ``c_user`` read from
      ``info["cost_user"]`` (unchanged by a reward wrapper such as ``FlightReward``; the negated original
      reward where an env's info lacks it), and ``rollout/game_cost``, the cost of the game the critics
      learn, ``-r - eta^2 ||w||^2`` from the training reward ``r`` (the shaped one under a reward wrapper).

    The parameters are :class:`TwoPlayerTD3`'s, and ``eta``, the attenuation level of the game cost
    (``> 0``; ``eta_zero_allowed`` admits 0, for baselines that do not penalize ``w``). The replay buffer
    class must be a ``GameReplayBuffer`` (the default).
    """

    replay_buffer: GameReplayBuffer | None
    #: the fraction of training episodes in which the adversary does not act (RDDPG's ``nominal_episodes``)
    nominal_episodes: float = 0.0
    #: per env, whether its current episode is force-free (drawn at each episode's start)
    _force_free: np.ndarray | None = None

    def __init__(
        self,
        policy: str | type[BasePolicy],
        env: GymEnv | str | None,
        eta: float,
        *,
        eta_zero_allowed: bool = False,
        _init_setup_model: bool = True,
        **kwargs: Any,
    ) -> None:
        super().__init__(policy, env, _init_setup_model=False, **kwargs)
        if isinstance(eta, bool) or not isinstance(eta, (int, float, np.floating)) or not np.isfinite(eta):
            raise ValueError(f"eta must be a finite number, got {eta!r}")
        if eta < 0 or (eta == 0 and not eta_zero_allowed):
            raise ValueError(
                f"eta={eta}: the attenuation level must be > 0 (the game cost is c_user - eta^2 ||w||^2; "
                "a small eta gives the adversary more power, and below the game's attenuation level "
                "no saddle point exists)"
            )
        if self.env is not None:
            self.disturbance_space = get_disturbance_space(self.env)
        # a finite eta whose game cost overflows is bad input too, named before any step is taken
        self.eta = check_eta(
            eta, zero_allowed=eta_zero_allowed, disturbance_space=getattr(self, "disturbance_space", None)
        )
        if self.env is not None:
            make_noise(self.adversary_noise, self.disturbance_space.shape[0], "adversary_noise")  # fail early
        self._reset_game_stats()
        if _init_setup_model:
            self._setup_model()

    def _setup_model(self) -> None:
        if getattr(self, "disturbance_space", None) is None:
            raise ValueError(
                "the model has no disturbance_space: create it with an env that offers the channel"
            )
        if self.env is not None and get_disturbance_space(self.env) != self.disturbance_space:
            raise ValueError(
                f"the env's disturbance_space {get_disturbance_space(self.env)} differs from the model's "
                f"{self.disturbance_space}; the adversary's output is scaled to the box it was trained on"
            )
        if self.replay_buffer_class is None:
            self.replay_buffer_class = GameReplayBuffer
        if not issubclass(self.replay_buffer_class, GameReplayBuffer):
            raise ValueError(
                f"replay_buffer_class must be a GameReplayBuffer (it stores w and forms the game cost), "
                f"got {self.replay_buffer_class.__name__}"
            )
        self.replay_buffer_kwargs = {
            **self.replay_buffer_kwargs,
            "disturbance_space": self.disturbance_space,
            "eta": self.eta,
        }
        # A copy: the caller's dict may be reused for another algorithm (whose policy has no such argument)
        self.policy_kwargs = {**self.policy_kwargs, "disturbance_space": self.disturbance_space}
        super()._setup_model()

    def set_env(self, env: GymEnv, force_reset: bool = True) -> None:
        super().set_env(env, force_reset=force_reset)
        space = get_disturbance_space(self.env)
        if space != self.disturbance_space:
            raise ValueError(
                f"the new env's disturbance_space {space} differs from the model's {self.disturbance_space}"
            )

    def load_replay_buffer(
        self, path: str | pathlib.Path | BufferedIOBase, truncate_last_traj: bool = True
    ) -> None:
        super().load_replay_buffer(path, truncate_last_traj)
        if not isinstance(self.replay_buffer, GameReplayBuffer):
            raise ValueError("the loaded replay buffer is not a GameReplayBuffer: it does not store w")
        self.replay_buffer.eta = self.eta  # the model owns eta

    # --- acting -------------------------------------------------------------------------------------
    def _setup_learn(self, *args: Any, **kwargs: Any) -> Any:
        result = super()._setup_learn(*args, **kwargs)
        self.replay_buffer.eta = self.eta
        return result

    def _sample_action(
        self, learning_starts: int, action_noise: ActionNoise | None = None, n_envs: int = 1
    ) -> tuple[np.ndarray, np.ndarray]:
        """``[u, w]`` in physical units for ``env.step``, and normalized for the replay buffer."""
        u, w = self._sample_players(learning_starts, action_noise, self.adversary_noise, n_envs)
        if self.nominal_episodes > 0:
            # a force-free episode stores w = 0 exactly, which is how train() tells its transitions apart
            if self._force_free is None or len(self._force_free) != n_envs:
                self._force_free = np.random.random(n_envs) < self.nominal_episodes
            w = np.where(self._force_free[:, None], 0.0, w)
        return self._joint_action(u, w)

    def _joint_action(self, u: np.ndarray, w: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """``[u, w]`` for ``env.step`` (physical units) and for the buffer, from the normalized players."""
        w = w.astype(np.float32)
        # each player's own SB3 policy maps [-1, 1] to its box: the adversary is an Actor on disturbance_space
        action = np.concatenate([self.policy.unscale_action(u), self.adversary.unscale_action(w)], 1)
        return action, np.concatenate([u, w], axis=1)

    # --- storing and logging ------------------------------------------------------------------------
    def _reset_game_stats(self) -> None:
        self._game_stats = [0.0, 0.0, 0.0, 0]  # sum |w_i| / d, sum game cost, sum user cost, count

    def _store_transition(
        self,
        replay_buffer: ReplayBuffer,
        buffer_action: np.ndarray,
        new_obs: Any,
        reward: np.ndarray,
        dones: np.ndarray,
        infos: list[dict[str, Any]],
    ) -> None:
        user_reward = (
            self._vec_normalize_env.get_original_reward() if self._vec_normalize_env is not None else reward
        )
        # The rollout's game statistics, summed over the envs (logging only). w is the force applied
        # (contract item 4), or the one requested where the env does not report it.
        d = self.disturbance_space.shape[0]
        applied = [info.get("disturbance") for info in infos]
        if any(w is None for w in applied):
            requested = self.adversary.unscale_action(buffer_action[:, -d:])
            applied = [requested[i] if w is None else w for i, w in enumerate(applied)]
        w = np.array(applied, dtype=np.float64).reshape(len(applied), d)
        trained_cost = -np.asarray(user_reward, dtype=np.float64).reshape(-1)  # -r, shaped or not
        # c_user from the env's info: a reward wrapper (FlightReward) changes the reward, not the info
        user_costs = [info.get("cost_user", cost) for info, cost in zip(infos, trained_cost, strict=True)]
        stats = self._game_stats
        stats[0] += float(np.abs(w).sum()) / d  # sum over envs of mean_i |w_i|
        # the trained game's c = -r - eta^2 ||w||^2, summed
        stats[1] += float(trained_cost.sum()) - self.eta**2 * float(np.vdot(w, w))
        stats[2] += float(np.sum(user_costs, dtype=np.float64))
        stats[3] += len(applied)
        super()._store_transition(replay_buffer, buffer_action, new_obs, reward, dones, infos)
        if self._force_free is not None:  # each new episode is force-free with probability nominal_episodes
            ended = np.asarray(dones, dtype=bool)
            self._force_free[ended] = np.random.random(int(ended.sum())) < self.nominal_episodes

    def dump_logs(self) -> None:
        count = self._game_stats[3]
        if count > 0:
            self.logger.record("rollout/mean_abs_w", self._game_stats[0] / count)
            self.logger.record("rollout/game_cost", self._game_stats[1] / count)
            self.logger.record("rollout/user_cost", self._game_stats[2] / count)
        self._reset_game_stats()
        super().dump_logs()

    def _excluded_save_params(self) -> list[str]:
        return [*super()._excluded_save_params(), "_game_stats", "_force_free"]
