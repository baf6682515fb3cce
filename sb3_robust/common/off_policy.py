r"""The machinery every two-player off-policy algorithm of ``sb3_robust`` shares.

:class:`AdversarialOffPolicyMixin` goes *before* an SB3 off-policy algorithm in the bases
(``class RDDPG(AdversarialOffPolicyMixin, TD3)``) and turns it into a game between a user ``u = pi(x)``
and an adversary ``w = mu(x)`` that acts through the disturbance channel. It provides:

* the channel: ``disturbance_space`` read from the env (``ValueError`` naming the contract when absent),
  checked again on ``set_env`` and on ``load(path, env=...)``;
* the joint action: :meth:`_sample_action` returns ``[u, w]`` for ``env.step`` (physical units) and for
  the replay buffer (normalized); the warm-up draws ``w`` uniformly from the box, as SB3 draws ``u``;
* the :class:`~sb3_robust.common.buffers.GameReplayBuffer` (stores ``[u, w]``, samples the game cost
  ``c = c_user - eta^2 ||w||^2`` in physical units, consistently scaled under ``VecNormalize``);
* adversary exploration noise (``adversary_noise``, the paper's ``e_2``), vectorized and reset per
  episode like SB3's ``action_noise``;
* three learning rates: ``learning_rate`` (user), ``adversary_learning_rate``, ``critic_learning_rate``,
  each a float or a schedule, applied by :meth:`_update_learning_rates`;
* logging: ``rollout/mean_abs_w`` (mean ``|w_i|`` in physical units over the steps since the last dump),
  ``rollout/game_cost`` (mean per-step game cost) and ``rollout/user_cost``;
* :meth:`predict_disturbance`; save/load of the adversary, its target and its optimizer.

What the host algorithm provides: a policy with ``actor``, ``adversary`` and ``critic`` (each with an
``optimizer``) such as :class:`~sb3_robust.common.policies.AdversarialTD3Policy`, and ``train()``. Its
``__init__`` calls the SB3 parent with ``_init_setup_model=False``, then :meth:`_init_adversarial`, then
``self._setup_model()``. ``predict`` stays the user's: it returns ``u`` only.
"""

from __future__ import annotations

import pathlib
from io import BufferedIOBase
from typing import Any

import numpy as np
from gymnasium import spaces
from stable_baselines3.common.noise import ActionNoise
from stable_baselines3.common.type_aliases import GymEnv, Schedule

from sb3_robust.common.buffers import GameReplayBuffer, scale_to_unit, unscale_from_unit
from sb3_robust.common.channel import get_disturbance_space
from sb3_robust.common.fast import noisy_action, predict_players
from sb3_robust.common.noise import make_noise
from sb3_robust.common.two_player import TwoPlayerMixin, check_learning_rate

__all__ = ["AdversarialOffPolicyMixin", "check_learning_rate"]


class AdversarialOffPolicyMixin(TwoPlayerMixin):
    """Two-player additions to an SB3 off-policy algorithm (see the module docstring)."""

    # Set by the host algorithm / SB3; declared for readers and type checkers.
    disturbance_space: spaces.Box
    eta: float
    adversary_noise: ActionNoise | None
    replay_buffer: GameReplayBuffer | None

    def _init_adversarial(
        self,
        eta: float,
        adversary_noise: ActionNoise | float | None,
        adversary_learning_rate: float | Schedule,
        critic_learning_rate: float | Schedule,
        eta_zero_allowed: bool = False,
    ) -> None:
        """Validate the game's arguments and read the channel; call between SB3's ``__init__`` and setup.

        :param eta: attenuation level of ``c = c_user - eta^2 ||w||^2`` (> 0, or >= 0 when
            ``eta_zero_allowed`` for baselines that do not penalize ``w``).
        :param adversary_noise: exploration noise of ``w`` (see :func:`~sb3_robust.common.noise.make_noise`).
        :param adversary_learning_rate: the adversary's learning rate (float or schedule).
        :param critic_learning_rate: the critic's learning rate (float or schedule).
        :param eta_zero_allowed: accept ``eta = 0``.
        """
        if isinstance(eta, bool) or not isinstance(eta, (int, float, np.floating)) or not np.isfinite(eta):
            raise ValueError(f"eta must be a finite number, got {eta!r}")
        if eta < 0 or (eta == 0 and not eta_zero_allowed):
            raise ValueError(
                f"eta={eta}: the attenuation level must be > 0 (the game cost is c_user - eta^2 ||w||^2; "
                "a small eta gives the adversary more power, and below the game's attenuation level "
                "no saddle point exists)"
            )
        self.eta = float(eta)
        self._init_players(adversary_noise, adversary_learning_rate, critic_learning_rate)
        if self.env is not None:
            self.disturbance_space = get_disturbance_space(self.env)
            make_noise(adversary_noise, self.disturbance_space.shape[0], "adversary_noise")  # fail early
        self._reset_game_stats()

    # --- setup --------------------------------------------------------------------------------------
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
        self.replay_buffer_kwargs = {**self.replay_buffer_kwargs, "disturbance_space": self.disturbance_space}
        self.replay_buffer_kwargs["eta"] = self.eta
        # A copy: the caller's dict may be reused for another algorithm (whose policy has no such argument)
        self.policy_kwargs = {**self.policy_kwargs, "disturbance_space": self.disturbance_space}
        self.action_noise = make_noise(
            self.action_noise, int(np.prod(self.action_space.shape)), "action_noise"
        )
        self.adversary_noise = make_noise(
            self.adversary_noise, self.disturbance_space.shape[0], "adversary_noise"
        )
        super()._setup_model()  # type: ignore[misc]
        self._update_learning_rates(log=False)

    def set_env(self, env: GymEnv, force_reset: bool = True) -> None:
        super().set_env(env, force_reset=force_reset)  # type: ignore[misc]
        space = get_disturbance_space(self.env)
        if space != self.disturbance_space:
            raise ValueError(
                f"the new env's disturbance_space {space} differs from the model's {self.disturbance_space}"
            )

    def load_replay_buffer(
        self, path: str | pathlib.Path | BufferedIOBase, truncate_last_traj: bool = True
    ) -> None:
        super().load_replay_buffer(path, truncate_last_traj)  # type: ignore[misc]
        if not isinstance(self.replay_buffer, GameReplayBuffer):
            raise ValueError("the loaded replay buffer is not a GameReplayBuffer: it does not store w")
        self.replay_buffer.eta = self.eta  # the model owns eta

    # --- acting -------------------------------------------------------------------------------------
    def _setup_learn(self, *args: Any, **kwargs: Any) -> Any:
        result = super()._setup_learn(*args, **kwargs)  # vectorizes adversary_noise (TwoPlayerMixin)
        self.replay_buffer.eta = self.eta
        return result

    def _sample_action(
        self, learning_starts: int, action_noise: ActionNoise | None = None, n_envs: int = 1
    ) -> tuple[np.ndarray, np.ndarray]:
        """Algorithm 1, line 8: ``u = pi(x) + e_1``, ``w = mu(x) + e_2`` (uniform draws during warm-up).

        :return: ``[u, w]`` in physical units for ``env.step`` and ``[u, w]`` normalized for the buffer.
        """
        warm_up = self.num_timesteps < learning_starts
        if self.fast and not warm_up:
            # One observation conversion and one no-grad block for u and w (the same numbers as predict)
            u, w = predict_players(self.policy, self._last_obs)
            action, buffer_action = noisy_action(self.policy, u, action_noise)
        else:
            action, buffer_action = super()._sample_action(learning_starts, action_noise, n_envs)  # type: ignore[misc]
            w = None if warm_up else self.policy.predict_disturbance(self._last_obs)
        if w is None:
            # Uniform over the box, so that the critic sees the curvature of Q in w from the start.
            scaled_w = np.random.uniform(-1.0, 1.0, size=(n_envs, self.disturbance_space.shape[0]))
        else:
            scaled_w = scale_to_unit(w, self.disturbance_space)
            adversary_noise = self._adversary_exploration_noise()
            if adversary_noise is not None:
                scaled_w = np.clip(scaled_w + adversary_noise(), -1.0, 1.0)
        scaled_w = scaled_w.reshape(n_envs, -1).astype(np.float32)
        w = unscale_from_unit(scaled_w, self.disturbance_space)
        action = np.concatenate([np.reshape(action, (n_envs, -1)), w], axis=1)
        buffer_action = np.concatenate([np.reshape(buffer_action, (n_envs, -1)), scaled_w], axis=1)
        return action, buffer_action

    def _adversary_exploration_noise(self) -> ActionNoise | None:
        """The noise ``e_2`` added to ``mu(x)`` at this step (a hook: RARL's frozen adversary has none)."""
        return self.adversary_noise

    def predict_disturbance(self, observation: np.ndarray, deterministic: bool = True) -> np.ndarray:
        """The adversary's ``w = mu(x)`` in the channel's physical units (no exploration noise)."""
        return self.policy.predict_disturbance(observation, deterministic=deterministic)

    # --- storing and logging ------------------------------------------------------------------------
    def _reset_game_stats(self) -> None:
        self._game_stats = [0.0, 0.0, 0.0, 0]  # sum |w_i| / d, sum game cost, sum user cost, count

    def _store_transition(
        self,
        replay_buffer: GameReplayBuffer,
        buffer_action: np.ndarray,
        new_obs: np.ndarray,
        reward: np.ndarray,
        dones: np.ndarray,
        infos: list[dict[str, Any]],
    ) -> None:
        user_reward = (
            self._vec_normalize_env.get_original_reward() if self._vec_normalize_env is not None else reward
        )
        # The rollout's game statistics, summed over the envs (logging only: a few whole-batch numpy calls,
        # which cost more than their arithmetic at every step). w is the force applied (contract item 4),
        # or the one requested where the env does not report it.
        d = self.disturbance_space.shape[0]
        applied = [info.get("disturbance") for info in infos]
        if any(w is None for w in applied):
            requested = unscale_from_unit(buffer_action[:, -d:], self.disturbance_space)
            applied = [requested[i] if w is None else w for i, w in enumerate(applied)]
        w = np.array(applied, dtype=np.float64).reshape(len(applied), d)
        user_cost = -float(np.sum(user_reward, dtype=np.float64))
        stats = self._game_stats
        stats[0] += float(np.abs(w).sum()) / d  # sum over envs of mean_i |w_i|
        stats[1] += user_cost - self.eta**2 * float(np.vdot(w, w))  # c = c_user - eta^2 ||w||^2, summed
        stats[2] += user_cost
        stats[3] += len(applied)
        # Stores, then resets the adversary's noise at episode ends (TwoPlayerMixin)
        super()._store_transition(replay_buffer, buffer_action, new_obs, reward, dones, infos)

    def dump_logs(self) -> None:
        count = self._game_stats[3]
        if count > 0:
            self.logger.record("rollout/mean_abs_w", self._game_stats[0] / count)
            self.logger.record("rollout/game_cost", self._game_stats[1] / count)
            self.logger.record("rollout/user_cost", self._game_stats[2] / count)
        self._reset_game_stats()
        super().dump_logs()  # type: ignore[misc]

    # --- saving -------------------------------------------------------------------------------------
    def _excluded_save_params(self) -> list[str]:
        return [*super()._excluded_save_params(), "_game_stats"]  # the adversary's in TwoPlayerMixin
