"""RDDPG and RDPG: robust (deep) deterministic policy gradient for the H-infinity zero-sum game."""

from __future__ import annotations

from typing import Any, ClassVar, Literal, TypeVar

import numpy as np
import torch as th
from stable_baselines3.common.buffers import ReplayBuffer
from stable_baselines3.common.noise import ActionNoise
from stable_baselines3.common.policies import BasePolicy
from stable_baselines3.common.type_aliases import GymEnv, MaybeCallback, Schedule
from stable_baselines3.common.utils import get_parameters_by_name, polyak_update
from stable_baselines3.td3 import TD3
from torch.nn import functional as F

from sb3_robust.common.buffers import GameReplayBufferSamples
from sb3_robust.common.fast import (
    adam_step,
    clear_grads,
    frozen,
    mean_of,
    min_over_heads,
    mse_over_heads,
    parameters_of,
    polyak_update_all,
)
from sb3_robust.common.networks import FastContinuousCritic
from sb3_robust.common.noise import smooth_target_action
from sb3_robust.common.off_policy import AdversarialOffPolicyMixin
from sb3_robust.common.policies import AdversarialTD3Policy
from sb3_robust.rddpg.policies import MlpPolicy

__all__ = ["ACTOR_UPDATES", "RDDPG", "RDPG", "TARGET_AGGREGATIONS"]

SelfRDDPG = TypeVar("SelfRDDPG", bound="RDDPG")

TARGET_AGGREGATIONS = ("min_cost", "max_cost")
ACTOR_UPDATES = ("simultaneous", "sequential")


def _in_parts(*parts: th.Tensor) -> tuple[th.Tensor, ...]:
    """``[u, w]`` for a :class:`FastContinuousCritic`, which joins the parts with ``x`` in one ``cat``."""
    return parts


def _joined(*parts: th.Tensor) -> th.Tensor:
    """``[u, w]`` as one tensor, for any critic."""
    return th.cat(parts, dim=1)


class RDDPG(AdversarialOffPolicyMixin, TD3):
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

    ``train()`` runs the shared fast path (:mod:`sb3_robust.common.fast`: no critic weight gradients during
    the actor step, one pass for both actors, all soft updates at once). ``model.fast = False`` runs the
    straightforward code, which gives the same losses (``tests/test_training_fast_path.py``).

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
            env,  # type: ignore[arg-type]
            learning_rate=learning_rate,
            buffer_size=buffer_size,
            learning_starts=learning_starts,
            batch_size=batch_size,
            tau=tau,
            gamma=gamma,
            train_freq=train_freq,
            gradient_steps=gradient_steps,
            action_noise=action_noise,  # type: ignore[arg-type]  # made an ActionNoise in _setup_model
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
        for name, value in (
            ("target_policy_noise", target_policy_noise),
            ("target_noise_clip", target_noise_clip),
            ("adversary_target_noise", adversary_target_noise),
            ("adversary_target_noise_clip", adversary_target_noise_clip),
        ):
            if not (np.isfinite(value) and value >= 0):
                raise ValueError(f"{name}={value}: noise scales must be finite and >= 0")
        if isinstance(policy_delay, bool) or not isinstance(policy_delay, int) or policy_delay < 1:
            raise ValueError(f"policy_delay={policy_delay!r} must be an integer >= 1")
        if target_aggregation not in TARGET_AGGREGATIONS:
            raise ValueError(
                f"target_aggregation={target_aggregation!r}; choose one of {TARGET_AGGREGATIONS}"
            )
        if actor_update not in ACTOR_UPDATES:
            raise ValueError(f"actor_update={actor_update!r}; choose one of {ACTOR_UPDATES}")
        if not 0 < gamma <= 1 or not 0 < tau <= 1:
            raise ValueError(f"need 0 < gamma <= 1 and 0 < tau <= 1, got gamma={gamma}, tau={tau}")
        self.actor_update = actor_update
        self.adversary_target_noise = adversary_target_noise
        self.adversary_target_noise_clip = adversary_target_noise_clip
        self.target_aggregation = target_aggregation
        self._init_adversarial(eta, adversary_noise, adversary_learning_rate, critic_learning_rate)
        if _init_setup_model:
            self._setup_model()

    def _setup_model(self) -> None:
        super()._setup_model()
        self.adversary_batch_norm_stats = get_parameters_by_name(self.adversary, ["running_"])
        self.adversary_batch_norm_stats_target = get_parameters_by_name(self.adversary_target, ["running_"])

    def train(self, gradient_steps: int, batch_size: int = 256) -> None:
        if self.fast:
            return self._train_fast(gradient_steps, batch_size)
        self.policy.set_training_mode(True)
        self._update_learning_rates()

        critic_losses, user_losses, adversary_losses, q_values = [], [], [], []
        costs, abs_w = [], []
        for _ in range(gradient_steps):
            self._n_updates += 1
            batch: GameReplayBufferSamples = self.replay_buffer.sample(
                batch_size, env=self._vec_normalize_env
            )  # type: ignore[union-attr,assignment]
            obs, next_obs = batch.observations, batch.next_observations
            costs.append(batch.costs.mean().item())
            abs_w.append(batch.disturbances.abs().mean().item())

            with th.no_grad():
                # u~ = pi_theta'(x') + clip(eps_1, -delta, delta)
                # w~ = mu_phi'(x') + clip(eps_2, -delta, delta)
                next_u = smooth_target_action(
                    self.actor_target(next_obs), self.target_policy_noise, self.target_noise_clip
                )
                next_w = smooth_target_action(
                    self.adversary_target(next_obs),
                    self.adversary_target_noise,
                    self.adversary_target_noise_clip,
                )
                next_q = th.cat(self.critic_target(next_obs, th.cat([next_u, next_w], dim=1)), dim=1)
                # y = c + gamma * min_i Q'_i(x', u~, w~)   (y = c at terminal states)
                if self.target_aggregation == "min_cost":
                    next_q, _ = th.min(next_q, dim=1, keepdim=True)
                else:
                    next_q, _ = th.max(next_q, dim=1, keepdim=True)
                target_q = batch.costs + (1 - batch.dones) * self.gamma * next_q

            # L_critic(psi_i) = 1/|B| sum (y - Q_psi_i(x, u, w))^2
            # psi_i <- psi_i - alpha_critic grad L_critic
            current_q = self.critic(obs, batch.actions)
            critic_loss = sum(F.mse_loss(q, target_q) for q in current_q)
            assert isinstance(critic_loss, th.Tensor)
            critic_losses.append(critic_loss.item())
            self.critic.optimizer.zero_grad()
            critic_loss.backward()
            self.critic.optimizer.step()

            if self._n_updates % self.policy_delay == 0:
                # L_actor = 1/|B| sum Q_psi_1(x, pi_theta(x), mu_phi(x))
                # theta <- theta - alpha_actor grad_theta L_actor   (the user minimizes the cost)
                user_loss = self.critic.q1_forward(
                    obs, th.cat([self.actor(obs), self.adversary(obs).detach()], 1)
                ).mean()
                self.actor.optimizer.zero_grad()
                user_loss.backward()
                if self.actor_update == "sequential":
                    self.actor.optimizer.step()
                user_losses.append(user_loss.item())

                # phi <- phi + beta_actor grad_phi L_actor: at the same theta (simultaneous, the paper), or
                # against the updated user (sequential: primal-dual iteration)
                q_adv = self.critic.q1_forward(
                    obs, th.cat([self.actor(obs).detach(), self.adversary(obs)], 1)
                ).mean()
                adversary_loss = -q_adv
                self.adversary.optimizer.zero_grad()
                adversary_loss.backward()
                if self.actor_update == "simultaneous":
                    self.actor.optimizer.step()
                self.adversary.optimizer.step()
                adversary_losses.append(adversary_loss.item())
                q_values.append(q_adv.item())

                # theta' <- tau theta + (1 - tau) theta', and the same for phi' and psi_i'
                polyak_update(self.critic.parameters(), self.critic_target.parameters(), self.tau)
                polyak_update(self.actor.parameters(), self.actor_target.parameters(), self.tau)
                polyak_update(self.adversary.parameters(), self.adversary_target.parameters(), self.tau)
                polyak_update(self.critic_batch_norm_stats, self.critic_batch_norm_stats_target, 1.0)
                polyak_update(self.actor_batch_norm_stats, self.actor_batch_norm_stats_target, 1.0)
                polyak_update(self.adversary_batch_norm_stats, self.adversary_batch_norm_stats_target, 1.0)

        self.logger.record("train/n_updates", self._n_updates, exclude="tensorboard")
        self.logger.record("train/critic_loss", np.mean(critic_losses))
        self.logger.record("train/batch_game_cost", np.mean(costs))
        self.logger.record("train/batch_mean_abs_w", np.mean(abs_w))
        if user_losses:
            self.logger.record("train/actor_loss", np.mean(user_losses))
            self.logger.record("train/adversary_loss", np.mean(adversary_losses))
            self.logger.record("train/q_value", np.mean(q_values))

    def _train_fast(self, gradient_steps: int, batch_size: int) -> None:
        """:meth:`train` on the shared fast path: the same updates, the same numbers, less work.

        The critic step is the straightforward one. The actor step runs inside ``frozen(critic)`` (the
        critic's weight gradients would be discarded); ``mu_phi(x)`` is computed once, and with
        ``"simultaneous"`` one backward pass of ``L_actor`` gives both players' gradients (the adversary's
        flipped, as it ascends). Losses stay tensors until one reduction at the end.
        """
        self.policy.set_training_mode(True)
        self._update_learning_rates()
        actor, adversary, critic = self.actor, self.adversary, self.critic
        targets = [
            (critic, self.critic_target),
            (actor, self.actor_target),
            (adversary, self.adversary_target),
        ]
        batch_norm_stats = [
            (self.critic_batch_norm_stats, self.critic_batch_norm_stats_target),
            (self.actor_batch_norm_stats, self.actor_batch_norm_stats_target),
            (self.adversary_batch_norm_stats, self.adversary_batch_norm_stats_target),
        ]

        critic_losses, user_losses, costs, abs_w = [], [], [], []
        # [u, w] for the critics: in parts where the critic joins them with x in one cat (the fast critic)
        fast_critics = isinstance(critic, FastContinuousCritic) and isinstance(
            self.critic_target, FastContinuousCritic
        )
        joint = _in_parts if fast_critics else _joined
        for _ in range(gradient_steps):
            self._n_updates += 1
            batch: GameReplayBufferSamples = self.replay_buffer.sample(
                batch_size, env=self._vec_normalize_env
            )  # type: ignore[union-attr,assignment]
            obs, next_obs = batch.observations, batch.next_observations
            costs.append(batch.costs.mean())
            abs_w.append(batch.disturbances.abs().mean())

            with th.no_grad():
                # u~, w~: target smoothing on both players; y = c + gamma * min_i Q'_i(x', u~, w~)
                next_u = smooth_target_action(
                    self.actor_target(next_obs), self.target_policy_noise, self.target_noise_clip
                )
                next_w = smooth_target_action(
                    self.adversary_target(next_obs),
                    self.adversary_target_noise,
                    self.adversary_target_noise_clip,
                )
                next_q = min_over_heads(
                    self.critic_target(next_obs, joint(next_u, next_w)),
                    largest=self.target_aggregation == "max_cost",
                )
                target_q = batch.costs + (1 - batch.dones) * self.gamma * next_q

            # L_critic(psi_i) = 1/|B| sum (y - Q_psi_i(x, u, w))^2
            critic_loss = mse_over_heads(critic(obs, batch.actions), target_q)
            critic_losses.append(critic_loss.detach())
            clear_grads(critic.optimizer)
            critic_loss.backward()
            adam_step(critic.optimizer)

            if self._n_updates % self.policy_delay == 0:
                clear_grads(actor.optimizer)
                clear_grads(adversary.optimizer)
                with frozen(critic):
                    w = adversary(obs)  # phi does not change before the adversary's own step
                    if self.actor_update == "simultaneous":
                        # L_actor(theta, phi; B): theta descends, phi ascends the same loss
                        user_loss = critic.q1_forward(obs, joint(actor(obs), w)).mean()
                        user_loss.backward()
                        th._foreach_neg_([p.grad for p in parameters_of(adversary) if p.grad is not None])
                        adam_step(actor.optimizer)
                    else:
                        user_loss = critic.q1_forward(obs, joint(actor(obs), w.detach())).mean()
                        user_loss.backward()
                        adam_step(actor.optimizer)
                        with th.no_grad():
                            u = actor(obs)  # the updated user
                        q_adv = critic.q1_forward(obs, joint(u, w)).mean()
                        (-q_adv).backward()
                        user_loss = th.stack([user_loss.detach(), q_adv.detach()])
                    adam_step(adversary.optimizer)
                user_losses.append(user_loss.detach().reshape(-1))
                # theta' <- tau theta + (1 - tau) theta', and the same for phi' and psi_i'
                polyak_update_all(targets, self.tau)
                polyak_update_all(batch_norm_stats, 1.0)

        self.logger.record("train/n_updates", self._n_updates, exclude="tensorboard")
        self.logger.record("train/critic_loss", mean_of(critic_losses).item())
        self.logger.record("train/batch_game_cost", mean_of(costs).item())
        self.logger.record("train/batch_mean_abs_w", mean_of(abs_w).item())
        if user_losses:
            losses = mean_of(user_losses).tolist()  # L_actor, then Q of the adversary's step if sequential
            q_value = losses[-1]
            self.logger.record("train/actor_loss", losses[0])
            self.logger.record("train/adversary_loss", -q_value)
            self.logger.record("train/q_value", q_value)

    def learn(
        self: SelfRDDPG,
        total_timesteps: int,
        callback: MaybeCallback = None,
        log_interval: int = 4,
        tb_log_name: str = "RDDPG",
        reset_num_timesteps: bool = True,
        progress_bar: bool = False,
    ) -> SelfRDDPG:
        return super().learn(
            total_timesteps=total_timesteps,
            callback=callback,
            log_interval=log_interval,
            tb_log_name=tb_log_name,
            reset_num_timesteps=reset_num_timesteps,
            progress_bar=progress_bar,
        )


class RDPG(RDDPG):
    """Robust Deterministic Policy Gradient (RDPG): the paper's deterministic-policy-gradient form.

    RDDPG with one critic, no policy delay and no target smoothing (as SB3's DDPG is TD3 with those
    settings): ``y = c + gamma * Q'(x', pi'(x'), mu'(x'))``, and both actors step every update. The
    parameters are RDDPG's, less those of the twin critics, the delay and the target smoothing.

    :param policy: the policy model (``"MlpPolicy"``) or class.
    :param env: an environment that offers the disturbance channel, or its registered id.
    :param learning_rate: the user actor's learning rate (alpha_theta).
    :param adversary_learning_rate: the adversary actor's learning rate (alpha_phi).
    :param critic_learning_rate: the critic's learning rate.
    :param eta: attenuation level ``eta > 0`` of the game cost.
    :param buffer_size: size of the replay buffer.
    :param learning_starts: steps of uniform random ``u`` and ``w`` before learning starts.
    :param batch_size: mini-batch size.
    :param tau: soft-update coefficient of the target networks.
    :param gamma: discount factor.
    :param train_freq: update the model every ``train_freq`` steps.
    :param gradient_steps: gradient steps per rollout.
    :param action_noise: the user's exploration noise (float std, ``ActionNoise`` or ``None``).
    :param adversary_noise: the adversary's exploration noise (same forms).
    :param replay_buffer_class: a ``GameReplayBuffer`` subclass, or ``None``.
    :param replay_buffer_kwargs: keyword arguments of the replay buffer.
    :param optimize_memory_usage: SB3's memory-efficient replay buffer layout.
    :param actor_update: ``"simultaneous"`` (both actors step from the same loss) or ``"sequential"`` (the
        adversary against the updated user), as in :class:`RDDPG`.
    :param stats_window_size: episodes averaged in the rollout logs.
    :param tensorboard_log: TensorBoard log directory.
    :param policy_kwargs: keyword arguments of the policy.
    :param verbose: verbosity.
    :param seed: seed of the random generators.
    :param device: PyTorch device.
    :param _init_setup_model: build the networks on construction.
    """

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
        actor_update: Literal["simultaneous", "sequential"] = "simultaneous",
        stats_window_size: int = 100,
        tensorboard_log: str | None = None,
        policy_kwargs: dict[str, Any] | None = None,
        verbose: int = 0,
        seed: int | None = None,
        device: th.device | str = "auto",
        _init_setup_model: bool = True,
    ) -> None:
        policy_kwargs = dict(policy_kwargs or {})
        policy_kwargs.setdefault("n_critics", 1)
        super().__init__(
            policy,
            env,
            learning_rate=learning_rate,
            adversary_learning_rate=adversary_learning_rate,
            critic_learning_rate=critic_learning_rate,
            eta=eta,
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
            # No delay and no target smoothing: the plain deterministic policy gradient
            policy_delay=1,
            target_policy_noise=0.0,
            target_noise_clip=0.0,
            adversary_target_noise=0.0,
            adversary_target_noise_clip=0.0,
            actor_update=actor_update,
            stats_window_size=stats_window_size,
            tensorboard_log=tensorboard_log,
            policy_kwargs=policy_kwargs,
            verbose=verbose,
            seed=seed,
            device=device,
            _init_setup_model=_init_setup_model,
        )

    def learn(
        self: SelfRDDPG,
        total_timesteps: int,
        callback: MaybeCallback = None,
        log_interval: int = 4,
        tb_log_name: str = "RDPG",
        reset_num_timesteps: bool = True,
        progress_bar: bool = False,
    ) -> SelfRDDPG:
        return super().learn(
            total_timesteps=total_timesteps,
            callback=callback,
            log_interval=log_interval,
            tb_log_name=tb_log_name,
            reset_num_timesteps=reset_num_timesteps,
            progress_bar=progress_bar,
        )
