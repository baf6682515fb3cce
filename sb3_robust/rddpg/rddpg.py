"""RDDPG: robust deep deterministic policy gradient for the H-infinity zero-sum game."""

from __future__ import annotations

from typing import Any, ClassVar, Literal

import numpy as np
import torch as th
from stable_baselines3.common.buffers import ReplayBuffer
from stable_baselines3.common.noise import ActionNoise
from stable_baselines3.common.policies import BasePolicy
from stable_baselines3.common.type_aliases import GymEnv, Schedule
from torch.nn import functional as F

from sb3_robust.common.buffers import GameReplayBufferSamples
from sb3_robust.common.noise import smooth_target_action
from sb3_robust.common.policies import AdversarialTD3Policy
from sb3_robust.common.two_player import ChannelTD3
from sb3_robust.rddpg.policies import MlpPolicy

__all__ = ["ACTOR_UPDATES", "RDDPG", "TARGET_AGGREGATIONS"]

TARGET_AGGREGATIONS = ("min_cost", "max_cost")
ACTOR_UPDATES = ("simultaneous", "sequential")


class RDDPG(ChannelTD3):
    r"""Robust Deep Deterministic Policy Gradient (RDDPG).

    A user ``u = pi_theta(x)`` and an adversary ``w = mu_phi(x)`` play the zero-sum game on the cost
    ``c = c_user - eta^2 ||w||^2`` (paper: "Robust deep deterministic policy gradient", Algorithm 1).
    The algorithm is TD3 with a second actor: twin critics ``Q_psi_i(x, u, w)`` of the joint action,
    target smoothing on both players, delayed actor updates in which the user descends and the adversary
    ascends ``Q_psi_1``, and soft updates of all four target networks. The critics estimate the *cost*
    (the paper's sign); the env's reward is ``-c_user`` and the replay buffer adds the ``eta`` term (see
    :class:`~sb3_robust.common.buffers.GameReplayBuffer`, also for ``VecNormalize``).

    The critic target, ``target_aggregation``:

    * ``"min_cost"`` (the paper): ``y = c + gamma * min_i Q'_i(x', u~, w~)``. In reward terms this is the
      *max* over the critics, the opposite of TD3's clipped double Q: it counters the adversary's
      maximization bias and is optimistic for the user.
    * ``"max_cost"``: ``y = c + gamma * max_i Q'_i``, TD3's rule in reward terms (the min of the reward
      critics): it counters the user's minimization bias and is optimistic for the adversary.

    In a min-max game neither choice is pessimistic for both players. With one critic (RDPG) they agree.

    The actor update, ``actor_update``:

    * ``"simultaneous"`` (the paper's Algorithm 1): ``theta`` and ``phi`` both step from the same
      ``L_actor(theta, phi; B) = mean Q_psi_1(x, pi_theta(x), mu_phi(x))``, the user down and the adversary
      up (a gradient descent-ascent step). One forward and one backward pass give both gradients.
    * ``"sequential"``: the user steps first, then the adversary steps against the *updated* user (an
      alternating primal-dual iteration); it costs a second pass through the critic.

    ``predict(obs)`` returns ``u`` only (deploy on a plain env); :meth:`predict_disturbance` returns ``w``.

    :param policy: the policy model (``"MlpPolicy"``) or class.
    :param env: an environment that offers the disturbance channel (``disturbance_space`` and
        ``step([u, w])``), or its registered id.
    :param learning_rate: the user actor's learning rate, the paper's alpha_actor (float or schedule).
    :param adversary_learning_rate: the adversary actor's learning rate, the paper's beta_actor.
    :param critic_learning_rate: the critics' learning rate, the paper's alpha_critic.
    :param eta: attenuation level ``eta > 0`` of the game cost ``c_user - eta^2 ||w||^2`` (``w`` in the
        channel's physical units).
    :param buffer_size: size of the replay buffer.
    :param learning_starts: steps of uniform random ``u`` and ``w`` before learning starts.
    :param batch_size: mini-batch size ``|B|`` of each gradient update.
    :param tau: soft-update coefficient of every target network.
    :param gamma: discount factor.
    :param train_freq: update the model every ``train_freq`` steps (or ``(n, "episode")``).
    :param gradient_steps: gradient steps per rollout (``-1``: as many as env steps collected).
    :param action_noise: the user's exploration noise ``e_1``: a float std of Gaussian noise on the
        normalized action, an ``ActionNoise``, or ``None``.
    :param adversary_noise: the adversary's exploration noise ``e_2`` on the normalized ``w``, same forms.
        It decides which ``w`` the critic sees around ``mu(x)``, hence the critic's curvature in ``w``
        that sets the adversary's step: too little and the adversary can run to the bound.
    :param replay_buffer_class: a :class:`~sb3_robust.common.buffers.GameReplayBuffer` subclass, or ``None``.
    :param replay_buffer_kwargs: keyword arguments of the replay buffer.
    :param optimize_memory_usage: SB3's memory-efficient replay buffer layout.
    :param policy_delay: the actors and the targets are updated once every ``policy_delay`` critic updates.
    :param target_policy_noise: std of the user's target smoothing noise ``epsilon_1`` (normalized units).
    :param target_noise_clip: clip ``delta`` of the user's target smoothing noise.
    :param adversary_target_noise: std of the adversary's target smoothing noise ``epsilon_2``.
    :param adversary_target_noise_clip: clip ``delta`` of the adversary's target smoothing noise.
    :param target_aggregation: ``"min_cost"`` (the paper) or ``"max_cost"`` over the target critics.
    :param actor_update: ``"simultaneous"`` (the paper) or ``"sequential"`` (the adversary against the
        updated user).
    :param nominal_episodes: the fraction ``p`` of training episodes in which the adversary does not act
        (``w = 0``, drawn per env at each episode's start; 0, the paper: every episode is the game's). Their
        transitions store ``w = 0`` exactly, and for them the critics' target takes ``w~ = 0`` and the
        user descends ``Q_psi_1(x, pi_theta(x), 0)``: the user's objective is the mixture of the game and
        the nominal task, so that it cannot lean against a push that is not there. The adversary ascends
        on its own episodes' transitions only.
    :param stats_window_size: episodes averaged in the rollout logs.
    :param tensorboard_log: TensorBoard log directory (``None``: no TensorBoard).
    :param policy_kwargs: keyword arguments of the policy (``net_arch``, ``adversary_net_arch``, ...).
    :param verbose: verbosity (0, 1 or 2).
    :param seed: seed of the random generators.
    :param device: PyTorch device.
    :param _init_setup_model: build the networks on construction.
    """

    policy_aliases: ClassVar[dict[str, type[BasePolicy]]] = {"MlpPolicy": MlpPolicy}
    policy: AdversarialTD3Policy

    def __init__(
        self,
        policy: str | type[AdversarialTD3Policy],
        env: GymEnv | str | None,
        learning_rate: float | Schedule = 1e-4,
        adversary_learning_rate: float | Schedule = 1e-4,
        critic_learning_rate: float | Schedule = 1e-3,
        eta: float = 10.0,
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
        target_aggregation: Literal["min_cost", "max_cost"] = "min_cost",
        actor_update: Literal["simultaneous", "sequential"] = "simultaneous",
        nominal_episodes: float = 0.0,
        stats_window_size: int = 100,
        tensorboard_log: str | None = None,
        policy_kwargs: dict[str, Any] | None = None,
        verbose: int = 0,
        seed: int | None = None,
        device: th.device | str = "auto",
        _init_setup_model: bool = True,
    ) -> None:
        super().__init__(
            policy,
            env,
            eta=eta,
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
        if target_aggregation not in TARGET_AGGREGATIONS:
            raise ValueError(
                f"target_aggregation={target_aggregation!r}; choose one of {TARGET_AGGREGATIONS}"
            )
        if actor_update not in ACTOR_UPDATES:
            raise ValueError(f"actor_update={actor_update!r}; choose one of {ACTOR_UPDATES}")
        if isinstance(nominal_episodes, bool) or not 0.0 <= float(nominal_episodes) < 1.0:
            raise ValueError(
                f"nominal_episodes={nominal_episodes!r}: the fraction of force-free training episodes "
                "must be in [0, 1) (0: the paper's game in every episode)"
            )
        self.target_aggregation = target_aggregation
        self.actor_update = actor_update
        self.nominal_episodes = float(nominal_episodes)
        if _init_setup_model:
            self._setup_model()

    def train(self, gradient_steps: int, batch_size: int = 256) -> None:
        self.policy.set_training_mode(True)
        self._update_learning_rates()

        critic_losses, actor_losses, q_values, costs, abs_w = [], [], [], [], []
        for _ in range(gradient_steps):
            self._n_updates += 1
            batch: GameReplayBufferSamples = self.replay_buffer.sample(
                batch_size, env=self._vec_normalize_env
            )  # type: ignore[union-attr,assignment]
            # The critics estimate the cost c = c_user - eta^2 ||w||^2, the buffer's game reward negated
            cost = -batch.rewards
            force_free = self._force_free_rows(batch)
            costs.append(cost.mean().item())
            abs_w.append(batch.disturbances.abs().mean().item())

            # L_critic(psi_i) = 1/|B| sum (y - Q_psi_i(x, u, w))^2,  y = c + gamma * min_i Q'_i(x', u~, w~)
            # psi_i <- psi_i - alpha_critic grad L_critic
            critic_loss = self._critic_loss(batch, cost, force_free)
            critic_losses.append(critic_loss.item())
            self.critic.optimizer.zero_grad()
            critic_loss.backward()
            self.critic.optimizer.step()

            if self._n_updates % self.policy_delay == 0:
                # L_actor(theta, phi; B) = 1/|B| sum Q_psi_1(x, pi_theta(x), mu_phi(x))
                # theta <- theta - alpha_actor grad_theta L_actor   (the user minimizes the cost)
                # phi <- phi + beta_actor grad_phi L_actor          (the adversary maximizes it)
                actor_loss, adversary_q = self._update_actors(batch.observations, force_free)
                actor_losses.append(actor_loss.item())
                q_values.append(adversary_q.item())

                # theta' <- tau theta + (1 - tau) theta', and the same for phi' and psi_i'
                self._update_targets()

        self.logger.record("train/n_updates", self._n_updates, exclude="tensorboard")
        self.logger.record("train/critic_loss", np.mean(critic_losses))
        self.logger.record("train/batch_game_cost", np.mean(costs))
        self.logger.record("train/batch_mean_abs_w", np.mean(abs_w))
        if actor_losses:
            self.logger.record("train/actor_loss", np.mean(actor_losses))
            self.logger.record("train/adversary_loss", -np.mean(q_values))
            self.logger.record("train/q_value", np.mean(q_values))

    def _force_free_rows(self, batch: GameReplayBufferSamples) -> th.Tensor | None:
        """With ``nominal_episodes``, the rows of force-free episodes (their stored ``w`` is 0 exactly)."""
        if self.nominal_episodes == 0:
            return None
        return (batch.disturbances == 0).all(dim=1, keepdim=True)

    def _critic_loss(
        self, batch: GameReplayBufferSamples, cost: th.Tensor, force_free: th.Tensor | None = None
    ) -> th.Tensor:
        """``L_critic = sum_i 1/|B| sum (y - Q_psi_i(x, u, w))^2``, with the target ``y`` held fixed."""
        with th.no_grad():
            # u~ = pi_theta'(x') + clip(eps_1, -delta, delta)
            # w~ = mu_phi'(x') + clip(eps_2, -delta, delta)
            next_obs = batch.next_observations
            next_u = smooth_target_action(
                self.actor_target(next_obs), self.target_policy_noise, self.target_noise_clip
            )
            next_w = smooth_target_action(
                self.adversary_target(next_obs),
                self.adversary_target_noise,
                self.adversary_target_noise_clip,
            )
            next_w = _without_force(next_w, force_free)  # a force-free episode goes on without w
            next_q = th.cat(self.critic_target(next_obs, th.cat([next_u, next_w], dim=1)), dim=1)
            # y = c + gamma * min_i Q'_i(x', u~, w~)   (max_i for "max_cost"; y = c at terminal states)
            if self.target_aggregation == "min_cost":
                next_q, _ = th.min(next_q, dim=1, keepdim=True)
            else:
                next_q, _ = th.max(next_q, dim=1, keepdim=True)
            target_q = cost + (1 - batch.dones) * self.gamma * next_q

        current_q = self.critic(batch.observations, batch.actions)
        critic_loss = sum(F.mse_loss(q, target_q) for q in current_q)
        assert isinstance(critic_loss, th.Tensor)
        return critic_loss

    def _update_actors(
        self, obs: th.Tensor, force_free: th.Tensor | None = None
    ) -> tuple[th.Tensor, th.Tensor]:
        """One step of both players on ``L_actor = 1/|B| sum Q_psi_1(x, pi_theta(x), mu_phi(x))``.

        The user descends and the adversary ascends, at the same ``(theta, phi)`` ("simultaneous") or
        against the updated user ("sequential"). Gradients go to the actors' parameters only (backward's
        inputs): the critic's are unused.

        On the rows of force-free episodes (``force_free``) the user's loss is ``Q_psi_1(x, pi_theta(x), 0)``
        and the adversary gets no gradient.

        :return: the user's loss and the ``Q_psi_1`` the adversary ascended (one tensor when simultaneous).
        """
        user, adversary = list(self.actor.parameters()), list(self.adversary.parameters())
        self.actor.optimizer.zero_grad()
        self.adversary.optimizer.zero_grad()
        w = _without_force(self.adversary(obs), force_free)
        if self.actor_update == "simultaneous":
            # Both players at the same (theta, phi): one backward pass gives both gradients
            actor_loss = self.critic.q1_forward(obs, th.cat([self.actor(obs), w], dim=1)).mean()
            actor_loss.backward(inputs=user + adversary)
            self.actor.optimizer.step()
            adversary_q = actor_loss
        else:
            # Sequential: the user steps first, then the adversary answers the updated user
            actor_loss = self.critic.q1_forward(obs, th.cat([self.actor(obs), w.detach()], 1)).mean()
            actor_loss.backward(inputs=user)
            self.actor.optimizer.step()
            with th.no_grad():
                u = self.actor(obs)
            adversary_q = self.critic.q1_forward(obs, th.cat([u, w], dim=1)).mean()
            adversary_q.backward(inputs=adversary)
        for param in adversary:  # ascent: Adam descends -L_actor
            if param.grad is not None:
                param.grad.neg_()
        self.adversary.optimizer.step()
        return actor_loss, adversary_q


def _without_force(w: th.Tensor, force_free: th.Tensor | None) -> th.Tensor:
    """``w`` with 0 on the rows of force-free episodes (``force_free`` is ``None``: ``w`` unchanged)."""
    return w if force_free is None else th.where(force_free, th.zeros_like(w), w)
