"""Shared two-player machinery: the base classes, the channel, the game replay buffer, noise and policies.

See :mod:`sb3_robust.common.two_player` for how an algorithm builds on it.
"""

from sb3_robust.common.buffers import GameReplayBuffer, GameReplayBufferSamples
from sb3_robust.common.channel import CHANNEL_CONTRACT, get_disturbance_space
from sb3_robust.common.noise import make_noise
from sb3_robust.common.policies import AdversarialTD3Policy
from sb3_robust.common.two_player import ChannelTD3, TwoPlayerTD3

__all__ = [
    "CHANNEL_CONTRACT",
    "AdversarialTD3Policy",
    "ChannelTD3",
    "GameReplayBuffer",
    "GameReplayBufferSamples",
    "TwoPlayerTD3",
    "get_disturbance_space",
    "make_noise",
]
