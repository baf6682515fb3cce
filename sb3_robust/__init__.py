"""sb3-robust: robust (H-infinity) reinforcement learning for Stable-Baselines3."""

from sb3_robust.version import __version__

__all__ = ["__version__"]
