"""RDDPG / RDPG policies: user actor, adversary actor and critics of ``(x, u, w)``."""

from sb3_robust.common.policies import AdversarialTD3Policy

__all__ = ["MlpPolicy", "RDDPGPolicy"]


class RDDPGPolicy(AdversarialTD3Policy):
    """Policy of RDDPG and RDPG; see :class:`sb3_robust.common.policies.AdversarialTD3Policy`."""


MlpPolicy = RDDPGPolicy
