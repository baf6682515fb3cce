"""RDPG: robust deterministic policy gradient, RDDPG with one critic, no delay and no target smoothing."""

from __future__ import annotations

from typing import Any, Literal

import torch as th
from stable_baselines3.common.buffers import ReplayBuffer
from stable_baselines3.common.noise import ActionNoise
from stable_baselines3.common.type_aliases import GymEnv, Schedule

from sb3_robust.common.policies import AdversarialTD3Policy
from sb3_robust.rddpg.rddpg import RDDPG

__all__ = ["RDPG"]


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
