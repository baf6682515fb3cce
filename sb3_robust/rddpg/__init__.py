"""RDDPG and RDPG (robust deep / deterministic policy gradient)."""

from sb3_robust.rddpg.policies import MlpPolicy, RDDPGPolicy
from sb3_robust.rddpg.rddpg import RDDPG
from sb3_robust.rddpg.rdpg import RDPG

__all__ = ["RDDPG", "RDPG", "MlpPolicy", "RDDPGPolicy"]
