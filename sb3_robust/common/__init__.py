"""Shared two-player machinery: the channel, the game replay buffer, adversary noise, policies and the mixin.

See :mod:`sb3_robust.common.off_policy` for how an algorithm builds on it.
"""

from sb3_robust.common.buffers import GameReplayBuffer, GameReplayBufferSamples
from sb3_robust.common.channel import CHANNEL_CONTRACT, get_disturbance_space
from sb3_robust.common.noise import make_noise
from sb3_robust.common.off_policy import AdversarialOffPolicyMixin
from sb3_robust.common.policies import AdversarialTD3Policy
from sb3_robust.common.two_player import TwoPlayerMixin

__all__ = [
    "CHANNEL_CONTRACT",
    "AdversarialOffPolicyMixin",
    "AdversarialTD3Policy",
    "GameReplayBuffer",
    "GameReplayBufferSamples",
    "TwoPlayerMixin",
    "get_disturbance_space",
    "make_noise",
]
