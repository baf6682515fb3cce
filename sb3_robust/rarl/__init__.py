"""RARL (robust adversarial reinforcement learning), off-policy form on TD3."""

from sb3_robust.rarl.policies import MlpPolicy, RARLPolicy
from sb3_robust.rarl.rarl import RARL

__all__ = ["RARL", "MlpPolicy", "RARLPolicy"]
