"""RARL: robust adversarial reinforcement learning (Pinto et al. 2017), in off-policy (TD3) form."""

from __future__ import annotations

from typing import Any, ClassVar, Literal, NamedTuple

import numpy as np
import torch as th
from stable_baselines3.common.buffers import ReplayBuffer
from stable_baselines3.common.noise import ActionNoise
from stable_baselines3.common.policies import BasePolicy, ContinuousCritic
from stable_baselines3.common.type_aliases import GymEnv, Schedule
from stable_baselines3.common.utils import get_parameters_by_name, polyak_update, update_learning_rate
from stable_baselines3.td3.policies import Actor
from torch.nn import functional as F

from sb3_robust.common.buffers import GameReplayBufferSamples
from sb3_robust.common.noise import smooth_target_action
from sb3_robust.common.two_player import ChannelTD3, check_int
from sb3_robust.rarl.policies import MlpPolicy, RARLPolicy

__all__ = ["RARL"]

Player = Literal["user", "adversary"]


class _Learner(NamedTuple):
    """One player's TD3 learner."""

    actor: Actor
    actor_target: Actor
    critic: ContinuousCritic
    critic_target: ContinuousCritic
    target_noise: float
    noise_clip: float
    batch_norm_stats: list[tuple[list[th.Tensor], list[th.Tensor]]]


class RARL(ChannelTD3):
    r"""Robust Adversarial Reinforcement Learning (RARL), off-policy form: two alternating TD3 learners.

    Pinto, Davidson, Sukthankar and Gupta, "Robust Adversarial Reinforcement Learning", ICML 2017. A user
    ``u = pi(x)`` and an adversary ``w = mu(x)`` play the zero-sum game on the user's cost alone: the user's
    reward is ``r_u = -c_user`` and the adversary's is ``r_w = +c_user``, with no ``eta^2 ||w||^2`` term
    (``eta = 0``). The adversary acts through the disturbance channel, as RDDPG's, bounded by the env's
    ``disturbance_space``. ``eta > 0`` makes both players play the paper's game ``c = c_user -
    eta^2 ||w||^2`` instead (``r_u = -c``, ``r_w = +c``): the setting of ``hyperparams/rarl.yml``, which
    trains RARL on the default RDDPG's game for the comparison of ``make reproduce``.

    The original trains both players with TRPO. This is its off-policy form, built on TD3 like RDDPG so that
    the two are compared on the same machinery: each player is a full TD3 learner with its *own* twin
    critics, ``Q_u(x, u)`` for the user and ``Q_w(x, w)`` for the adversary, and TD3's rule in its own
    reward (clipped double Q, target smoothing, delayed actor updates):

    ``y_p = r_p + gamma * min_i Q'_{p,i}(x', a~_p)``, ``a~_p = pi'_p(x') + clip(eps, -delta, delta)``,
    actor loss ``-Q_{p,1}(x, pi_p(x))``, for ``p`` in {user, adversary}.

    Neither critic sees both actions, unlike RDDPG's ``Q(x, u, w)``: to each player the other one is part of
    the environment, whose current policy it can only learn from samples.

    The players alternate in phases counted in env steps (``num_timesteps``, summed over the envs):
    ``n_user_steps`` in which the user learns, then ``n_adversary_steps`` in which the adversary learns, and
    so on from step 0. While one learns, the other's current policy acts, without exploration noise, and
    none of its networks change. Each gradient step belongs to the phase of the last step collected before
    it: make both phase lengths multiples of ``train_freq * n_envs`` for exact phases. Both learners sample
    one shared replay buffer of ``[u, w]``.

    ``predict(obs)`` returns ``u`` only; :meth:`predict_disturbance` returns ``w``.

    :param policy: the policy model (``"MlpPolicy"``) or class.
    :param env: an environment that offers the disturbance channel, or its registered id.
    :param n_user_steps: env steps of each user phase, ``N_user``.
    :param n_adversary_steps: env steps of each adversary phase, ``N_adv``.
    :param eta: the attenuation level of the game both players play (``0``: RARL's game on ``c_user``
        alone, the original; ``> 0``: the paper's ``c_user - eta^2 ||w||^2``, as RDDPG's).
    :param learning_rate: the user actor's learning rate (float or schedule).
    :param adversary_learning_rate: the adversary actor's learning rate.
    :param critic_learning_rate: the learning rate of both players' critics.
    :param buffer_size: size of the replay buffer.
    :param learning_starts: steps of uniform random ``u`` and ``w`` before learning starts.
    :param batch_size: mini-batch size of each gradient update.
    :param tau: soft-update coefficient of every target network.
    :param gamma: discount factor.
    :param train_freq: update the model every ``train_freq`` steps (or ``(n, "episode")``).
    :param gradient_steps: gradient steps per rollout (``-1``: as many as env steps collected).
    :param action_noise: the user's exploration noise in its phases (float std on the normalized action,
        an ``ActionNoise``, or ``None``).
    :param adversary_noise: the adversary's exploration noise in its phases, same forms.
    :param replay_buffer_class: a :class:`~sb3_robust.common.buffers.GameReplayBuffer` subclass, or ``None``.
    :param replay_buffer_kwargs: keyword arguments of the replay buffer.
    :param optimize_memory_usage: SB3's memory-efficient replay buffer layout.
    :param policy_delay: each player's actor and targets are updated once every ``policy_delay`` of its
        critic updates.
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

    policy_aliases: ClassVar[dict[str, type[BasePolicy]]] = {"MlpPolicy": MlpPolicy}
    policy: RARLPolicy
    adversary_critic: ContinuousCritic
    adversary_critic_target: ContinuousCritic
    _LOSSES = (*ChannelTD3._LOSSES, "train/adversary_critic_loss", "train/adversary_actor_loss")

    def __init__(
        self,
        policy: str | type[RARLPolicy],
        env: GymEnv | str | None,
        n_user_steps: int = 1000,
        n_adversary_steps: int = 1000,
        eta: float = 0.0,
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
        # eta = 0 (the original): the adversary's reward is +c_user, exactly the user's cost (no eta term)
        super().__init__(
            policy,
            env,
            eta=eta,
            eta_zero_allowed=True,
            learning_rate=learning_rate,
            adversary_learning_rate=adversary_learning_rate,
            critic_learning_rate=critic_learning_rate,
            buffer_size=buffer_size,
            learning_starts=learning_starts,
            batch_size=batch_size,
            tau=tau,
            gamma=gamma,
            train_freq=train_freq,
            gradient_steps=gradient_steps,
            action_noise=action_noise,
            adversary_noise=adversary_noise,
            replay_buffer_class=replay_buffer_class,
            replay_buffer_kwargs=replay_buffer_kwargs,
            optimize_memory_usage=optimize_memory_usage,
            policy_delay=policy_delay,
            target_policy_noise=target_policy_noise,
            target_noise_clip=target_noise_clip,
            adversary_target_noise=adversary_target_noise,
            adversary_target_noise_clip=adversary_target_noise_clip,
            stats_window_size=stats_window_size,
            tensorboard_log=tensorboard_log,
            policy_kwargs=policy_kwargs,
            verbose=verbose,
            seed=seed,
            device=device,
            _init_setup_model=False,
        )
        self.n_user_steps = check_int(n_user_steps, "n_user_steps", 1)
        self.n_adversary_steps = check_int(n_adversary_steps, "n_adversary_steps", 1)
        # The learner of the last step collected, and each learner's own update count (for its delay)
        self._rollout_learner: Player = "user"
        self._n_user_updates = 0
        self._n_adversary_updates = 0
        if _init_setup_model:
            self._setup_model()

    # --- setup --------------------------------------------------------------------------------------
    def _setup_model(self) -> None:
        super()._setup_model()
        self.adversary_critic_batch_norm_stats = get_parameters_by_name(self.adversary_critic, ["running_"])
        self.adversary_critic_batch_norm_stats_target = get_parameters_by_name(
            self.adversary_critic_target, ["running_"]
        )

    def _create_aliases(self) -> None:
        super()._create_aliases()
        self.adversary_critic = self.policy.adversary_critic
        self.adversary_critic_target = self.policy.adversary_critic_target

    def _update_learning_rates(self, log: bool = True) -> None:
        super()._update_learning_rates(log=log)
        # Both critics follow critic_learning_rate
        update_learning_rate(
            self.adversary_critic.optimizer, self.critic_lr_schedule(self._current_progress_remaining)
        )

    # --- phases -------------------------------------------------------------------------------------
    def learner_at(self, step: int) -> Player:
        """The player that learns at env step ``step`` (0-based): ``N_user`` user steps, then ``N_adv``."""
        in_cycle = step % (self.n_user_steps + self.n_adversary_steps)
        return "user" if in_cycle < self.n_user_steps else "adversary"

    def _sample_action(
        self, learning_starts: int, action_noise: ActionNoise | None = None, n_envs: int = 1
    ) -> tuple[np.ndarray, np.ndarray]:
        # The learner explores with its noise; the other player's current policy acts as it is.
        self._rollout_learner = self.learner_at(self.num_timesteps)
        user_noise = action_noise if self._rollout_learner == "user" else None
        adversary_noise = self.adversary_noise if self._rollout_learner == "adversary" else None
        return self._joint_action(*self._sample_players(learning_starts, user_noise, adversary_noise, n_envs))

    # --- training -----------------------------------------------------------------------------------
    def _learner(self, player: Player) -> _Learner:
        """The networks and the target smoothing of one player's TD3 learner."""
        if player == "user":
            return _Learner(
                self.actor,
                self.actor_target,
                self.critic,
                self.critic_target,
                self.target_policy_noise,
                self.target_noise_clip,
                [
                    (self.actor_batch_norm_stats, self.actor_batch_norm_stats_target),
                    (self.critic_batch_norm_stats, self.critic_batch_norm_stats_target),
                ],
            )
        return _Learner(
            self.adversary,
            self.adversary_target,
            self.adversary_critic,
            self.adversary_critic_target,
            self.adversary_target_noise,
            self.adversary_target_noise_clip,
            [
                (self.adversary_batch_norm_stats, self.adversary_batch_norm_stats_target),
                (self.adversary_critic_batch_norm_stats, self.adversary_critic_batch_norm_stats_target),
            ],
        )

    def _td3_update(
        self,
        learner: _Learner,
        batch: GameReplayBufferSamples,
        actions: th.Tensor,
        rewards: th.Tensor,
        delayed: bool,
    ) -> tuple[float, float | None]:
        """One TD3 step of one player on its own reward: critic, then (if ``delayed``) actor and targets."""
        obs, next_obs = batch.observations, batch.next_observations
        with th.no_grad():
            # a~ = pi'(x') + clip(eps, -delta, delta);   y = r + gamma * min_i Q'_i(x', a~)
            next_actions = smooth_target_action(
                learner.actor_target(next_obs), learner.target_noise, learner.noise_clip
            )
            next_q = th.cat(learner.critic_target(next_obs, next_actions), dim=1)
            next_q, _ = th.min(next_q, dim=1, keepdim=True)
            target_q = rewards + (1 - batch.dones) * self.gamma * next_q

        # L(psi_i) = 1/|B| sum (y - Q_psi_i(x, a))^2, with a this player's own stored action
        critic_loss = sum(F.mse_loss(q, target_q) for q in learner.critic(obs, actions))
        assert isinstance(critic_loss, th.Tensor)
        learner.critic.optimizer.zero_grad()
        critic_loss.backward()
        learner.critic.optimizer.step()
        if not delayed:
            return critic_loss.item(), None

        # The player ascends its own Q:  L_actor = -1/|B| sum Q_psi_1(x, pi(x)), gradients to the actor only
        actor_loss = -learner.critic.q1_forward(obs, learner.actor(obs)).mean()
        learner.actor.optimizer.zero_grad()
        actor_loss.backward(inputs=list(learner.actor.parameters()))
        learner.actor.optimizer.step()
        # psi' <- tau psi + (1 - tau) psi',  theta' <- tau theta + (1 - tau) theta'
        polyak_update(learner.critic.parameters(), learner.critic_target.parameters(), self.tau)
        polyak_update(learner.actor.parameters(), learner.actor_target.parameters(), self.tau)
        for stats, stats_target in learner.batch_norm_stats:
            polyak_update(stats, stats_target, 1.0)
        return critic_loss.item(), actor_loss.item()

    def train(self, gradient_steps: int, batch_size: int = 256) -> None:
        self.policy.set_training_mode(True)
        self._update_learning_rates()
        player = self._rollout_learner  # only this phase's learner changes
        learner = self._learner(player)
        user_dim = int(np.prod(self.action_space.shape))

        critic_losses, actor_losses = [], []
        for _ in range(gradient_steps):
            self._n_updates += 1
            batch: GameReplayBufferSamples = self.replay_buffer.sample(
                batch_size, env=self._vec_normalize_env
            )  # type: ignore[union-attr,assignment]
            # The buffer's reward is -c = -c_user + eta^2 |w|^2 (-c_user at eta = 0). Zero-sum: r_w = -r_u
            if player == "user":
                self._n_user_updates += 1
                delayed = self._n_user_updates % self.policy_delay == 0
                losses = self._td3_update(learner, batch, batch.actions[:, :user_dim], batch.rewards, delayed)
            else:
                self._n_adversary_updates += 1
                delayed = self._n_adversary_updates % self.policy_delay == 0
                losses = self._td3_update(
                    learner, batch, batch.actions[:, user_dim:], -batch.rewards, delayed
                )
            critic_losses.append(losses[0])
            if losses[1] is not None:
                actor_losses.append(losses[1])

        prefix = "train/" if player == "user" else "train/adversary_"
        self.logger.record("train/n_updates", self._n_updates, exclude="tensorboard")
        self.logger.record("train/adversary_phase", float(player == "adversary"))
        if critic_losses:
            self.logger.record(f"{prefix}critic_loss", np.mean(critic_losses))
        if actor_losses:
            self.logger.record(f"{prefix}actor_loss", np.mean(actor_losses))

    # --- saving -------------------------------------------------------------------------------------
    def _excluded_save_params(self) -> list[str]:
        return [*super()._excluded_save_params(), "adversary_critic", "adversary_critic_target"]

    def _get_torch_save_params(self) -> tuple[list[str], list[str]]:
        state_dicts, torch_vars = super()._get_torch_save_params()
        return [*state_dicts, "adversary_critic.optimizer"], torch_vars
