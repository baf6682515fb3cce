"""Policies of the two-player algorithms: a user actor, an adversary actor and a critic of ``(x, u, w)``.

:class:`AdversarialTD3Policy` extends SB3's :class:`~stable_baselines3.td3.policies.TD3Policy`:

* ``actor`` / ``actor_target``: the user ``u = pi(x)`` on ``action_space`` (SB3's TD3 actor);
* ``adversary`` / ``adversary_target``: ``w = mu(x)``, an SB3 TD3 ``Actor`` whose action space is the
  channel's ``disturbance_space``: a tanh output in ``[-1, 1]`` that ``adversary.unscale_action`` (and
  :meth:`AdversarialTD3Policy.predict_disturbance`) rescale to physical units (newtons);
* ``critic`` / ``critic_target``: ``n_critics`` SB3 ``ContinuousCritic`` heads on the normalized joint
  action ``[u, w]``, so ``critic(obs, th.cat([u, w], dim=1))``.

The networks are SB3's own ``Actor`` and ``ContinuousCritic``. Each of ``actor``, ``adversary`` and
``critic`` has its own ``optimizer``; the algorithm sets their learning rates. ``predict`` returns ``u``
only, so the policy deploys on an env without the adversary.
"""

from __future__ import annotations

from typing import Any

import numpy as np
import torch as th
from gymnasium import spaces
from stable_baselines3.common.policies import ContinuousCritic
from stable_baselines3.common.torch_layers import BaseFeaturesExtractor, FlattenExtractor
from stable_baselines3.common.type_aliases import Schedule
from stable_baselines3.td3.policies import Actor, TD3Policy
from torch import nn

from sb3_robust.common.channel import check_disturbance_space, joint_action_space

__all__ = ["AdversarialTD3Policy"]


class AdversarialTD3Policy(TD3Policy):
    """User actor, adversary actor and critics of the joint action, each with a target network.

    :param observation_space: observation space.
    :param action_space: the user's action space.
    :param lr_schedule: learning-rate schedule used to create the optimizers (the algorithm resets
        each optimizer's rate before every update).
    :param net_arch: hidden layers, a list for all networks or ``dict(pi=[...], qf=[...])``.
    :param activation_fn: activation function of the hidden layers.
    :param features_extractor_class: features extractor of every network.
    :param features_extractor_kwargs: its keyword arguments.
    :param normalize_images: divide image observations by 255.
    :param optimizer_class: optimizer of the three networks.
    :param optimizer_kwargs: its keyword arguments, the learning rate excluded; Adam and AdamW get
        ``fused=True`` (CPU and CUDA, torch >= 2.4) unless ``fused`` or ``foreach`` is given: pass
        ``fused=False`` on a device without Adam's fused kernel.
    :param n_critics: number of critic heads (2 for RDDPG, 1 for RDPG).
    :param share_features_extractor: share the features extractor between the user actor and the critic.
    :param disturbance_space: the channel's ``disturbance_space`` (required; the algorithm passes it).
    :param adversary_net_arch: hidden layers of the adversary; ``None`` uses the user actor's (``pi``).
    """

    adversary: Actor
    adversary_target: Actor

    def __init__(
        self,
        observation_space: spaces.Space,
        action_space: spaces.Box,
        lr_schedule: Schedule,
        net_arch: list[int] | dict[str, list[int]] | None = None,
        activation_fn: type[nn.Module] = nn.ReLU,
        features_extractor_class: type[BaseFeaturesExtractor] = FlattenExtractor,
        features_extractor_kwargs: dict[str, Any] | None = None,
        normalize_images: bool = True,
        optimizer_class: type[th.optim.Optimizer] = th.optim.Adam,
        optimizer_kwargs: dict[str, Any] | None = None,
        n_critics: int = 2,
        share_features_extractor: bool = False,
        disturbance_space: spaces.Box | None = None,
        adversary_net_arch: list[int] | None = None,
    ) -> None:
        if disturbance_space is None:
            raise ValueError(
                "AdversarialTD3Policy needs disturbance_space (the algorithm reads it off the env)"
            )
        # Set before TD3Policy.__init__ calls _build(); plain attributes may precede Module init.
        self.disturbance_space = check_disturbance_space(disturbance_space, source="the policy")
        self.adversary_net_arch = adversary_net_arch
        # Adam's fused kernel (the same update rule, one kernel per step) unless the caller chose
        optimizer_kwargs = dict(optimizer_kwargs or {})
        if (
            optimizer_class in (th.optim.Adam, th.optim.AdamW)
            and not {"fused", "foreach"} & optimizer_kwargs.keys()
        ):
            optimizer_kwargs["fused"] = True
        super().__init__(
            observation_space,
            action_space,
            lr_schedule,
            net_arch=net_arch,
            activation_fn=activation_fn,
            features_extractor_class=features_extractor_class,
            features_extractor_kwargs=features_extractor_kwargs,
            normalize_images=normalize_images,
            optimizer_class=optimizer_class,
            optimizer_kwargs=optimizer_kwargs,
            n_critics=n_critics,
            share_features_extractor=share_features_extractor,
        )

    def _build(self, lr_schedule: Schedule) -> None:
        super()._build(lr_schedule)  # user actor, critic (joint input via make_critic) and their targets
        self.adversary = self.make_adversary()
        self.adversary_target = self.make_adversary()
        self.adversary_target.load_state_dict(self.adversary.state_dict())
        self.adversary.optimizer = self.optimizer_class(
            self.adversary.parameters(),
            lr=lr_schedule(1),  # type: ignore[call-arg]
            **self.optimizer_kwargs,
        )
        self.adversary_target.set_training_mode(False)

    def make_adversary(self) -> Actor:
        """A TD3 ``Actor`` on ``disturbance_space``: tanh-bounded, rescaled to physical units on predict."""
        kwargs = self._update_features_extractor(self.actor_kwargs, None)
        kwargs["action_space"] = self.disturbance_space
        if self.adversary_net_arch is not None:
            kwargs["net_arch"] = list(self.adversary_net_arch)
        return Actor(**kwargs).to(self.device)

    def make_critic(self, features_extractor: BaseFeaturesExtractor | None = None) -> ContinuousCritic:
        """``n_critics`` heads ``Q_i(x, [u, w])`` on the normalized joint action."""
        joint = joint_action_space(self.action_space, self.disturbance_space)
        return self.make_action_critic(joint, features_extractor)

    def make_action_critic(
        self, action_space: spaces.Box, features_extractor: BaseFeaturesExtractor | None = None
    ) -> ContinuousCritic:
        """TD3's critic heads ``Q_i(x, a)`` on ``action_space`` (normalized), with the policy's settings.

        The critic of every two-player policy: the joint ``[u, w]`` here, ``u`` or ``w`` alone (RARL),
        the executed action (PR-MDP, NR-MDP).
        """
        critic_kwargs = self._update_features_extractor(self.critic_kwargs, features_extractor)
        critic_kwargs["action_space"] = action_space
        return ContinuousCritic(**critic_kwargs).to(self.device)

    def _get_constructor_parameters(self) -> dict[str, Any]:
        data = super()._get_constructor_parameters()
        data.update(disturbance_space=self.disturbance_space, adversary_net_arch=self.adversary_net_arch)
        return data

    def predict_disturbance(self, observation: np.ndarray, deterministic: bool = True) -> np.ndarray:
        """The adversary's ``w = mu(x)`` in physical units; ``(d,)`` for one observation, ``(n, d)`` for n."""
        disturbance, _ = self.adversary.predict(observation, deterministic=deterministic)
        return disturbance

    def set_training_mode(self, mode: bool) -> None:
        super().set_training_mode(mode)  # the user actor and the critic
        self.adversary.set_training_mode(mode)
