"""sb3-robust: robust (H-infinity) reinforcement learning for Stable-Baselines3."""

from sb3_robust.ar_mdp import NRMDP, PRMDP
from sb3_robust.rarl import RARL
from sb3_robust.rddpg import RDDPG, RDPG
from sb3_robust.version import __version__

__all__ = ["NRMDP", "PRMDP", "RARL", "RDDPG", "RDPG", "__version__"]
