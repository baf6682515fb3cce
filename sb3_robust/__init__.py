"""sb3-robust: robust (H-infinity) reinforcement learning for Stable-Baselines3."""

from sb3_robust.rddpg import RDDPG, RDPG
from sb3_robust.version import __version__

__all__ = ["RDDPG", "RDPG", "__version__"]
