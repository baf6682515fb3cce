"""PR-MDP / NR-MDP policies: a user actor and an adversary actor on the same action space, one critic Q(x, a).

:class:`ActionRobustPolicy` extends :class:`~sb3_robust.common.policies.AdversarialTD3Policy` with the
adversary's space set to the user's ``action_space`` (the adversary acts on the action channel, so the env
needs no disturbance channel) and SB3's TD3 critics ``Q_i(x, a)`` of the *executed* action ``a``, the
mixture of the two players' actions.
"""

from __future__ import annotations

from typing import Any

import torch as th
from gymnasium import spaces
from stable_baselines3.common.policies import ContinuousCritic
from stable_baselines3.common.torch_layers import BaseFeaturesExtractor, FlattenExtractor
from stable_baselines3.common.type_aliases import Schedule
from torch import nn

from sb3_robust.common.policies import AdversarialTD3Policy

__all__ = ["ActionRobustPolicy", "MlpPolicy"]


class ActionRobustPolicy(AdversarialTD3Policy):
    """User ``pi(x)`` and adversary ``mu(x)`` on ``action_space``, critics ``Q_i(x, a)``, with targets.

    :param observation_space: observation space.
    :param action_space: the action space of both players (a bounded Box).
    :param lr_schedule: learning-rate schedule used to create the optimizers.
    :param net_arch: hidden layers, a list for all networks or ``dict(pi=[...], qf=[...])``.
    :param activation_fn: activation function of the hidden layers.
    :param features_extractor_class: features extractor of every network.
    :param features_extractor_kwargs: its keyword arguments.
    :param normalize_images: divide image observations by 255.
    :param optimizer_class: optimizer of the three networks.
    :param optimizer_kwargs: its keyword arguments, the learning rate excluded.
    :param n_critics: number of critic heads (TD3's twin critics: 2).
    :param share_features_extractor: share the features extractor between the user actor and the critic.
    :param adversary_net_arch: hidden layers of the adversary; ``None`` uses the user actor's (``pi``).
    """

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
        adversary_net_arch: list[int] | None = None,
    ) -> None:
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
            # The adversary acts on the action channel: its box is the user's
            disturbance_space=action_space,
            adversary_net_arch=adversary_net_arch,
        )

    def make_critic(self, features_extractor: BaseFeaturesExtractor | None = None) -> ContinuousCritic:
        """SB3's TD3 critics ``Q_i(x, a)`` of the executed (normalized) action."""
        return self.make_action_critic(self.action_space, features_extractor)

    def _get_constructor_parameters(self) -> dict[str, Any]:
        data = super()._get_constructor_parameters()
        del data["disturbance_space"]  # always the action space
        return data


MlpPolicy = ActionRobustPolicy
