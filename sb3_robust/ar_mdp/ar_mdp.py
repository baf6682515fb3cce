r"""PR-MDP and NR-MDP: action-robust TD3 (Tessler, Efroni and Mannor 2019).

The adversary acts on the user's own action channel, so both algorithms run on any env with a bounded Box
action space: no disturbance channel is needed. In normalized units (``[-1, 1]``, the critic's input), with
``u`` the user's action and ``u_adv`` the adversary's:

* PR-MDP (probabilistic): the executed action is ``u_adv`` with probability ``alpha``, else ``u``;
* NR-MDP (noisy): the executed action is ``(1 - alpha) u + alpha u_adv``. The rescaling to the env's box is
  affine, so the mixture is the same in physical units.

The critics are TD3's twin critics ``Q_i(x, a)`` of the executed action, in reward terms as in TD3 (the env's
reward ``-c_user``): the user maximises, the adversary minimises. Each gradient step updates the critics, and
every ``policy_delay`` steps one player, ``n_actor_updates`` user updates then ``n_adversary_updates``
adversary updates in turn (the reference: 10 to 1), followed by the soft update of all target networks.
"""

from __future__ import annotations

from typing import Any, ClassVar

import numpy as np
import torch as th
from gymnasium import spaces
from stable_baselines3.common.buffers import ReplayBuffer
from stable_baselines3.common.noise import ActionNoise
from stable_baselines3.common.policies import BasePolicy
from stable_baselines3.common.type_aliases import GymEnv, Schedule
from torch.nn import functional as F

from sb3_robust.ar_mdp.policies import ActionRobustPolicy, MlpPolicy
from sb3_robust.common.noise import make_noise, smooth_target_action
from sb3_robust.common.two_player import TwoPlayerTD3, check_int

__all__ = ["NRMDP", "PRMDP", "ActionRobustTD3"]


class ActionRobustTD3(TwoPlayerTD3):
    """The part PR-MDP and NR-MDP share: acting, the update schedule, setup and saving.

    Subclasses give the executed action (:meth:`_execute`), the critic target's next value
    (:meth:`_next_value`) and the two players' losses (:meth:`_actor_loss`, :meth:`_adversary_loss`).
    The parameters are those of :class:`PRMDP`.
    """

    policy_aliases: ClassVar[dict[str, type[BasePolicy]]] = {"MlpPolicy": MlpPolicy}
    policy: ActionRobustPolicy

    def __init__(
        self,
        policy: str | type[ActionRobustPolicy],
        env: GymEnv | str | None,
        alpha: float = 0.1,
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
        n_actor_updates: int = 10,
        n_adversary_updates: int = 1,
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
        super().__init__(
            policy,
            env,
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
        name = type(self).__name__
        if isinstance(alpha, bool) or not isinstance(alpha, (int, float, np.floating)) or not 0 <= alpha < 1:
            raise ValueError(
                f"alpha={alpha!r}: {name}'s adversary weight must be a number in [0, 1) (the paper: 0.1); "
                "alpha = 1 would leave the user no say in the executed action"
            )
        self.alpha = float(alpha)
        self.n_actor_updates = check_int(n_actor_updates, "n_actor_updates", 1)
        self.n_adversary_updates = check_int(n_adversary_updates, "n_adversary_updates", 0)
        if self.env is not None:
            space = self.env.action_space
            if not (
                isinstance(space, spaces.Box)
                and len(space.shape) == 1
                and np.all(np.isfinite(space.low))
                and np.all(np.isfinite(space.high))
            ):
                raise ValueError(
                    f"{name}'s adversary acts on the action channel: it needs a bounded 1-D Box action "
                    f"space, got {space}; flatten or bound the action space (e.g. RescaleAction)"
                )
            make_noise(adversary_noise, space.shape[0], "adversary_noise")  # fail early
        self._n_policy_updates = 0  # delayed updates so far: they cycle actor, ..., adversary, ...
        self._mix_stats = np.zeros(2)  # adversary-executed steps (PR-MDP), steps
        if _init_setup_model:
            self._setup_model()

    def _setup_model(self) -> None:
        self.disturbance_space = self.action_space  # the adversary acts on the action channel
        super()._setup_model()

    # --- acting -------------------------------------------------------------------------------------
    def _execute(self, u: np.ndarray, u_adv: np.ndarray) -> np.ndarray:
        """The executed action from both players' normalized actions, shape ``(n_envs, m)``."""
        raise NotImplementedError

    def _sample_action(
        self, learning_starts: int, action_noise: ActionNoise | None = None, n_envs: int = 1
    ) -> tuple[np.ndarray, np.ndarray]:
        """``u = pi(x) + e_1`` and ``u_adv = mu(x) + e_2`` (uniform during warm-up), then the mixture.

        :return: the executed action in the env's units, and normalized for the replay buffer.
        """
        u, u_adv = self._sample_players(learning_starts, action_noise, self.adversary_noise, n_envs)
        executed = self._execute(u, u_adv).astype(np.float32)
        return self.policy.unscale_action(executed), executed

    # --- training -----------------------------------------------------------------------------------
    def _target_actions(self, next_obs: th.Tensor) -> tuple[th.Tensor, th.Tensor]:
        """TD3's smoothed target actions ``pi~ = pi'(x') + clip(eps)`` and ``mu~ = mu'(x') + clip(eps)``."""
        next_u = smooth_target_action(
            self.actor_target(next_obs), self.target_policy_noise, self.target_noise_clip
        )
        next_u_adv = smooth_target_action(
            self.adversary_target(next_obs), self.adversary_target_noise, self.adversary_target_noise_clip
        )
        return next_u, next_u_adv

    def _min_target_q(self, next_obs: th.Tensor, next_action: th.Tensor) -> th.Tensor:
        """TD3's clipped double Q: ``min_i Q'_i(x', a')``."""
        next_q, _ = th.min(th.cat(self.critic_target(next_obs, next_action), dim=1), dim=1, keepdim=True)
        return next_q

    def _next_value(self, next_obs: th.Tensor) -> th.Tensor:
        """The bootstrapped value of ``x'`` in the critic target ``y = r + gamma * value``."""
        raise NotImplementedError

    def _actor_loss(self, obs: th.Tensor) -> th.Tensor:
        """The user's loss (minimised by the user actor's optimizer)."""
        raise NotImplementedError

    def _adversary_loss(self, obs: th.Tensor) -> th.Tensor:
        """The adversary's loss (minimised by the adversary's optimizer)."""
        raise NotImplementedError

    def _policy_update_is_actor(self) -> bool:
        """The schedule: ``n_actor_updates`` user updates, then ``n_adversary_updates`` adversary updates."""
        cycle = self.n_actor_updates + self.n_adversary_updates
        return self._n_policy_updates % cycle < self.n_actor_updates

    def train(self, gradient_steps: int, batch_size: int = 256) -> None:
        self.policy.set_training_mode(True)
        self._update_learning_rates()

        critic_losses, actor_losses, adversary_losses = [], [], []
        for _ in range(gradient_steps):
            self._n_updates += 1
            batch = self.replay_buffer.sample(batch_size, env=self._vec_normalize_env)  # type: ignore[union-attr]
            obs = batch.observations  # x for the critic *and* both actors (the reference used x' for actors)

            with th.no_grad():
                # y = r + gamma * V'(x'), V' the subclass's mixture of the target critics
                next_value = self._next_value(batch.next_observations)
                target_q = batch.rewards + (1 - batch.dones) * self.gamma * next_value

            # L(psi_i) = 1/|B| sum (y - Q_psi_i(x, a))^2, a the executed action
            critic_loss = sum(F.mse_loss(q, target_q) for q in self.critic(obs, batch.actions))
            assert isinstance(critic_loss, th.Tensor)
            critic_losses.append(critic_loss.item())
            self.critic.optimizer.zero_grad()
            critic_loss.backward()
            self.critic.optimizer.step()

            if self._n_updates % self.policy_delay == 0:
                # One player per delayed step, in the ratio n_actor_updates : n_adversary_updates; the
                # gradients go to that player's parameters only (backward's inputs)
                update_actor = self._policy_update_is_actor()
                player = self.actor if update_actor else self.adversary
                loss = self._actor_loss(obs) if update_actor else self._adversary_loss(obs)
                player.optimizer.zero_grad()
                loss.backward(inputs=list(player.parameters()))
                player.optimizer.step()
                (actor_losses if update_actor else adversary_losses).append(loss.item())
                self._n_policy_updates += 1

                # theta' <- tau theta + (1 - tau) theta' for the critics and both actors
                self._update_targets()

        self.logger.record("train/n_updates", self._n_updates, exclude="tensorboard")
        self.logger.record("train/critic_loss", np.mean(critic_losses))
        if actor_losses:
            self.logger.record("train/actor_loss", np.mean(actor_losses))
        if adversary_losses:
            self.logger.record("train/adversary_loss", np.mean(adversary_losses))

    def _excluded_save_params(self) -> list[str]:
        return [*super()._excluded_save_params(), "_mix_stats"]


class PRMDP(ActionRobustTD3):
    r"""Probabilistic action-robust MDP (PR-MDP) on TD3's machinery.

    Tessler, Efroni and Mannor, "Action Robust Reinforcement Learning and Applications in Continuous
    Control", ICML 2019. With probability ``alpha`` the adversary's action replaces the user's:
    ``a = u_adv`` w.p. ``alpha``, else ``a = u``. The critics learn ``Q(x, a)`` of the executed action;
    the target is the expectation over that mixture,

    ``y = r + gamma * [(1 - alpha) min_i Q'_i(x', pi~(x')) + alpha min_i Q'_i(x', mu~(x'))]``,

    the user's loss is ``-(1 - alpha) Q_1(x, pi(x))`` and the adversary's ``+alpha Q_1(x, mu(x))``.

    It is built on TD3 (twin critics with their minimum, target smoothing of both players, delayed updates)
    rather than on the paper's DDPG, so that it differs from RDDPG only in the game. The reference code
    evaluates the actors' losses on the next-state batch inside a critic called on the state batch; here
    both use the state batch ``x``. ``predict(obs)`` returns the user's action alone;
    :meth:`predict_disturbance` returns the adversary's.

    :param policy: the policy model (``"MlpPolicy"``) or class.
    :param env: an environment with a bounded Box action space (no disturbance channel needed), or its id.
    :param alpha: probability that the adversary's action is executed, in ``[0, 1)`` (the paper: 0.1).
    :param learning_rate: the user actor's learning rate (float or schedule).
    :param adversary_learning_rate: the adversary actor's learning rate.
    :param critic_learning_rate: the critics' learning rate.
    :param buffer_size: size of the replay buffer.
    :param learning_starts: steps of uniform random ``u`` and ``u_adv`` (still mixed) before learning starts.
    :param batch_size: mini-batch size of each gradient update.
    :param tau: soft-update coefficient of every target network.
    :param gamma: discount factor.
    :param train_freq: update the model every ``train_freq`` steps (or ``(n, "episode")``).
    :param gradient_steps: gradient steps per rollout (``-1``: as many as env steps collected).
    :param action_noise: the user's exploration noise (float std on the normalized action, an
        ``ActionNoise``, or ``None``).
    :param adversary_noise: the adversary's exploration noise, same forms.
    :param replay_buffer_class: SB3 replay buffer class (``None``: ``ReplayBuffer``); it stores the
        executed action.
    :param replay_buffer_kwargs: keyword arguments of the replay buffer.
    :param optimize_memory_usage: SB3's memory-efficient replay buffer layout.
    :param policy_delay: a player is updated (and the targets soft-updated) once every ``policy_delay``
        critic updates.
    :param n_actor_updates: user updates in each cycle of the schedule (the reference: 10).
    :param n_adversary_updates: adversary updates in each cycle of the schedule (the reference: 1).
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

    def _execute(self, u: np.ndarray, u_adv: np.ndarray) -> np.ndarray:
        # a = u_adv with probability alpha, else u (one draw per env and step)
        replaced = np.random.uniform(size=(u.shape[0], 1)) < self.alpha
        self._mix_stats += (replaced.sum(), u.shape[0])
        return np.where(replaced, u_adv, u)

    def _next_value(self, next_obs: th.Tensor) -> th.Tensor:
        # (1 - alpha) min_i Q'_i(x', pi~(x')) + alpha min_i Q'_i(x', mu~(x'))
        next_u, next_u_adv = self._target_actions(next_obs)
        return (1 - self.alpha) * self._min_target_q(next_obs, next_u) + self.alpha * self._min_target_q(
            next_obs, next_u_adv
        )

    def _actor_loss(self, obs: th.Tensor) -> th.Tensor:
        # L_pi = -(1 - alpha) Q_1(x, pi(x))
        return -(1 - self.alpha) * self.critic.q1_forward(obs, self.actor(obs)).mean()

    def _adversary_loss(self, obs: th.Tensor) -> th.Tensor:
        # L_mu = +alpha Q_1(x, mu(x))
        return self.alpha * self.critic.q1_forward(obs, self.adversary(obs)).mean()

    def dump_logs(self) -> None:
        if self._mix_stats[1] > 0:
            self.logger.record("rollout/replacement_rate", self._mix_stats[0] / self._mix_stats[1])
        self._mix_stats[:] = 0
        super().dump_logs()


class NRMDP(ActionRobustTD3):
    r"""Noisy action-robust MDP (NR-MDP) on TD3's machinery.

    Tessler, Efroni and Mannor, "Action Robust Reinforcement Learning and Applications in Continuous
    Control", ICML 2019. The executed action is the mixture ``a = (1 - alpha) u + alpha u_adv``. The critics
    learn ``Q(x, a)`` of the executed action; the target uses the mixed target action,

    ``y = r + gamma * min_i Q'_i(x', (1 - alpha) pi~(x') + alpha mu~(x'))``;

    the user maximises ``Q_1(x, (1 - alpha) pi(x) + alpha mu'(x))`` against the target adversary, and the
    adversary minimises ``Q_1(x, (1 - alpha) pi'(x) + alpha mu(x))`` against the target user.

    Built on TD3 like :class:`PRMDP`, with the same fix of the reference's next-state batch in the actor
    losses. ``predict(obs)`` returns the user's action alone; :meth:`predict_disturbance` the adversary's.

    :param policy: the policy model (``"MlpPolicy"``) or class.
    :param env: an environment with a bounded Box action space (no disturbance channel needed), or its id.
    :param alpha: the adversary's weight in the executed mixture, in ``[0, 1)`` (the paper: 0.1).
    :param learning_rate: the user actor's learning rate (float or schedule).
    :param adversary_learning_rate: the adversary actor's learning rate.
    :param critic_learning_rate: the critics' learning rate.
    :param buffer_size: size of the replay buffer.
    :param learning_starts: steps of uniform random ``u`` and ``u_adv`` (still mixed) before learning starts.
    :param batch_size: mini-batch size of each gradient update.
    :param tau: soft-update coefficient of every target network.
    :param gamma: discount factor.
    :param train_freq: update the model every ``train_freq`` steps (or ``(n, "episode")``).
    :param gradient_steps: gradient steps per rollout (``-1``: as many as env steps collected).
    :param action_noise: the user's exploration noise (float std on the normalized action, an
        ``ActionNoise``, or ``None``).
    :param adversary_noise: the adversary's exploration noise, same forms.
    :param replay_buffer_class: SB3 replay buffer class (``None``: ``ReplayBuffer``); it stores the
        executed action.
    :param replay_buffer_kwargs: keyword arguments of the replay buffer.
    :param optimize_memory_usage: SB3's memory-efficient replay buffer layout.
    :param policy_delay: a player is updated (and the targets soft-updated) once every ``policy_delay``
        critic updates.
    :param n_actor_updates: user updates in each cycle of the schedule (the reference: 10).
    :param n_adversary_updates: adversary updates in each cycle of the schedule (the reference: 1).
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

    def _mix(self, u: Any, u_adv: Any) -> Any:
        """``(1 - alpha) u + alpha u_adv``, for arrays and tensors alike."""
        return (1 - self.alpha) * u + self.alpha * u_adv

    def _execute(self, u: np.ndarray, u_adv: np.ndarray) -> np.ndarray:
        # a = (1 - alpha) u + alpha u_adv
        return self._mix(u, u_adv)

    def _next_value(self, next_obs: th.Tensor) -> th.Tensor:
        # min_i Q'_i(x', (1 - alpha) pi~(x') + alpha mu~(x'))
        next_u, next_u_adv = self._target_actions(next_obs)
        return self._min_target_q(next_obs, self._mix(next_u, next_u_adv))

    def _actor_loss(self, obs: th.Tensor) -> th.Tensor:
        # L_pi = -Q_1(x, (1 - alpha) pi(x) + alpha mu'(x))
        with th.no_grad():
            u_adv = self.adversary_target(obs)
        return -self.critic.q1_forward(obs, self._mix(self.actor(obs), u_adv)).mean()

    def _adversary_loss(self, obs: th.Tensor) -> th.Tensor:
        # L_mu = +Q_1(x, (1 - alpha) pi'(x) + alpha mu(x))
        with th.no_grad():
            u = self.actor_target(obs)
        return self.critic.q1_forward(obs, self._mix(u, self.adversary(obs))).mean()
