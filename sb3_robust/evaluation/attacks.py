r"""A fresh worst-case attacker, trained against a frozen policy through the force channel.

The fair stress test of a robust policy is an attacker that has never seen it: not the algorithm's own
training adversary (which co-adapted with the user), but a new one, trained with stock SB3 TD3 against
the frozen user, with the same force bound and the same training budget for every policy compared.

:class:`FrozenPolicyAttackEnv` turns an env offering the disturbance channel into the attacker's MDP:
its action is :math:`w \in` ``disturbance_space``, the user's action comes from the frozen policy, and
its reward is :math:`+c_\text{user}` (optionally :math:`c_\text{user} - \eta^2\lVert w\rVert^2`, the
game's adversary objective). The attacker sees the user's observation.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

import gymnasium as gym
import numpy as np
from stable_baselines3 import TD3
from stable_baselines3.common.callbacks import BaseCallback
from stable_baselines3.common.monitor import Monitor
from stable_baselines3.common.noise import NormalActionNoise

from sb3_robust.common.buffers import check_eta
from sb3_robust.evaluation.protocol import PolicyLike, policy_action

__all__ = ["FrozenPolicyAttackEnv", "train_attacker"]


class FrozenPolicyAttackEnv(gym.Wrapper):
    """The attacker's view of ``env``: action ``w``, user action from ``policy``, reward ``+c_user``.

    :param env: an env offering the disturbance channel.
    :param policy: the frozen user (deterministic ``predict``).
    :param eta: if > 0 the reward is ``c_user - eta^2 ||w||^2`` (the game's adversary objective).
    :param reward_scale: multiplies the reward (TD3's critic learns better on O(1) rewards).
    """

    def __init__(self, env: gym.Env, policy: PolicyLike, eta: float = 0.0, reward_scale: float = 1.0) -> None:
        super().__init__(env)
        try:
            space = env.get_wrapper_attr("disturbance_space")
        except AttributeError:
            raise ValueError(
                "the attacker needs an env that offers the disturbance channel (disturbance_space); "
                "wrap it in gym_quad_adv.wrappers.DisturbanceChannel"
            ) from None
        if not float(np.min(space.high - space.low)) > 0:
            raise ValueError(
                "the attacker needs a disturbance bound > 0; make the env with disturbance_bound > 0"
            )
        if eta < 0 or not reward_scale > 0:
            raise ValueError(
                f"need eta >= 0 and reward_scale > 0, got eta={eta}, reward_scale={reward_scale}"
            )
        self.policy = policy
        # eta^2 ||w||^2 must not overflow (a Python float's square raises OverflowError mid-episode)
        self.eta = check_eta(eta, zero_allowed=True, disturbance_space=space)
        self.reward_scale = float(reward_scale)
        self.action_space = gym.spaces.Box(space.low, space.high, dtype=np.float32)
        self._obs: Any = None

    def reset(self, **kwargs: Any) -> tuple[Any, dict[str, Any]]:
        self._obs, info = self.env.reset(**kwargs)
        return self._obs, info

    def step(self, action: np.ndarray) -> tuple[Any, float, bool, bool, dict[str, Any]]:
        w = np.asarray(action, dtype=np.float64).ravel()
        u = policy_action(self.policy, self._obs).ravel()
        self._obs, reward, terminated, truncated, info = self.env.step(np.concatenate([u, w]))
        c_user = -float(reward)
        applied = np.asarray(info["disturbance"], dtype=np.float64)
        attacker_reward = c_user - self.eta**2 * float(applied @ applied)
        info["cost_user"] = c_user
        return self._obs, self.reward_scale * attacker_reward, terminated, truncated, info


def train_attacker(
    policy: PolicyLike,
    env: gym.Env | Callable[[], gym.Env],
    total_timesteps: int,
    *,
    seed: int = 0,
    eta: float = 0.0,
    reward_scale: float = 1.0,
    noise_fraction: float = 0.3,
    td3_kwargs: dict[str, Any] | None = None,
    progress_bar: bool = False,
    callback: BaseCallback | None = None,
) -> TD3:
    """Train a fresh stock-SB3 TD3 attacker against the frozen ``policy`` for ``total_timesteps`` steps.

    The defaults are the same for every policy compared (that is what makes the test fair): a
    ``[64, 64]`` actor and critics, Gaussian exploration of ``noise_fraction`` times the bound,
    ``learning_starts`` of a tenth of the budget. ``model.predict(obs)`` then returns ``w``.
    ``callback`` goes to ``learn`` (:mod:`sb3_robust.evaluation.attack_curve` measures the attack with it).
    """
    if int(total_timesteps) < 1:
        raise ValueError(f"total_timesteps must be >= 1, got {total_timesteps!r}")
    base = env() if callable(env) and not isinstance(env, gym.Env) else env
    attack_env = Monitor(FrozenPolicyAttackEnv(base, policy, eta=eta, reward_scale=reward_scale))
    bound = attack_env.action_space.high.astype(np.float64)
    kwargs: dict[str, Any] = {
        "policy_kwargs": {"net_arch": [64, 64]},
        "learning_starts": max(1, int(total_timesteps) // 10),
        "action_noise": NormalActionNoise(np.zeros_like(bound), noise_fraction * bound),
        "learning_rate": 1e-3,
        "buffer_size": max(int(total_timesteps), 1000),
        "batch_size": 128,
        "train_freq": 1,
        "gradient_steps": 1,
        "verbose": 0,
        "seed": int(seed),
        "device": "cpu",
    }
    kwargs.update(td3_kwargs or {})
    model = TD3("MlpPolicy", attack_env, **kwargs)
    model.learn(int(total_timesteps), callback=callback, progress_bar=progress_bar)
    return model
