"""RARL policies: two TD3 learners, each with its own actor and its own twin critics.

:class:`RARLPolicy` extends :class:`~sb3_robust.common.policies.AdversarialTD3Policy`:

* ``actor`` / ``critic``: the user's TD3 learner, ``u = pi(x)`` and ``Q_u(x, u)`` (its critic sees ``u``
  only);
* ``adversary`` / ``adversary_critic``: the adversary's TD3 learner, ``w = mu(x)`` on the channel's
  ``disturbance_space`` and ``Q_w(x, w)`` (the critic sees ``w`` only);

each with a target network and an optimizer. Neither critic sees both actions: to each player the other is
part of the environment, the structural difference from RDDPG's critic ``Q(x, u, w)``.
"""

from __future__ import annotations

from stable_baselines3.common.policies import ContinuousCritic
from stable_baselines3.common.torch_layers import BaseFeaturesExtractor
from stable_baselines3.common.type_aliases import Schedule

from sb3_robust.common.policies import AdversarialTD3Policy

__all__ = ["MlpPolicy", "RARLPolicy"]


class RARLPolicy(AdversarialTD3Policy):
    """User actor and critic ``Q_u(x, u)``, adversary actor and critic ``Q_w(x, w)``, with targets.

    The parameters are :class:`~sb3_robust.common.policies.AdversarialTD3Policy`'s; ``n_critics`` and
    ``net_arch["qf"]`` apply to both critics.
    """

    adversary_critic: ContinuousCritic
    adversary_critic_target: ContinuousCritic

    def _build(self, lr_schedule: Schedule) -> None:
        super()._build(lr_schedule)  # both actors and the user's critic (make_critic below)
        self.adversary_critic = self.make_adversary_critic()
        self.adversary_critic_target = self.make_adversary_critic()
        self.adversary_critic_target.load_state_dict(self.adversary_critic.state_dict())
        self.adversary_critic.optimizer = self.optimizer_class(
            self.adversary_critic.parameters(),
            lr=lr_schedule(1),  # type: ignore[call-arg]
            **self.optimizer_kwargs,
        )
        self.adversary_critic_target.set_training_mode(False)

    def make_critic(self, features_extractor: BaseFeaturesExtractor | None = None) -> ContinuousCritic:
        """The user's ``Q_u(x, u)``: SB3's TD3 critic on the user's action alone."""
        return self.make_action_critic(self.action_space, features_extractor)

    def make_adversary_critic(self) -> ContinuousCritic:
        """The adversary's ``Q_w(x, w)`` on the normalized ``w``, with its own features extractor."""
        return self.make_action_critic(self.disturbance_space)

    def set_training_mode(self, mode: bool) -> None:
        super().set_training_mode(mode)  # both actors and the user's critic
        self.adversary_critic.set_training_mode(mode)


MlpPolicy = RARLPolicy
