"""The two-player algorithms on stock SB3 parts: RDDPG without an adversary is TD3; what TD3 trains trains.

The adversary is switched off by a documented setting, not by a special case in the code: its output layer
is zero (``mu(x) = 0``, as ``FreezeAdversary(idle_start=True)`` sets it) in the online and the target
network, its learning rate is 0 (a schedule, as ``FreezeAdversary`` uses), and it has neither exploration
nor target smoothing noise. Every stored ``w`` is 0, so ``eta^2 ||w||^2 = 0`` and the game reward is the
user's. The critics of RDDPG estimate the cost, so they start as TD3's critics with the output layer
negated (``Q_cost = -Q_reward``), and with ``target_aggregation="max_cost"`` the target is TD3's, negated:
``max_i (-Q'_i) = -min_i Q'_i``.
"""

from __future__ import annotations

from typing import Any

import gymnasium as gym
import numpy as np
import pytest
import torch as th
from stable_baselines3 import TD3
from stable_baselines3.common.base_class import BaseAlgorithm
from stable_baselines3.common.logger import configure
from stable_baselines3.common.preprocessing import get_flattened_obs_dim
from stable_baselines3.common.torch_layers import BaseFeaturesExtractor
from torch import nn

import gym_quad_adv  # noqa: F401  (registers LinearGame-v0)
from sb3_robust import NRMDP, PRMDP, RARL, RDDPG, RDPG

#: TD3's hyperparameters (its defaults for the delay and the target smoothing), given to both
SETTINGS: dict[str, Any] = {"learning_rate": 1e-3, "batch_size": 32, "gamma": 0.9, "tau": 0.05, "seed": 0}


def fill(model: BaseAlgorithm, transitions: list[tuple], joint: bool) -> None:
    """The same transitions in both buffers; RDDPG's joint action stores ``w = 0``."""
    for obs, next_obs, u, reward, done in transitions:
        action = np.concatenate([u, np.zeros_like(u)], axis=1) if joint else u
        model.replay_buffer.add(obs, next_obs, action, reward, done, [{}])  # type: ignore[union-attr]


def test_rddpg_without_an_adversary_makes_exactly_td3s_updates() -> None:
    env = gym.make("LinearGame-v0")
    policy_kwargs = dict(net_arch=[16, 16], optimizer_kwargs=dict(fused=True))
    td3 = TD3("MlpPolicy", env, policy_kwargs=policy_kwargs, **SETTINGS)
    rddpg = RDDPG(
        "MlpPolicy",
        env,
        critic_learning_rate=SETTINGS["learning_rate"],
        adversary_learning_rate=lambda _: 0.0,
        adversary_noise=None,
        adversary_target_noise=0.0,
        target_aggregation="max_cost",
        policy_kwargs=policy_kwargs,
        **SETTINGS,
    )
    # The same weights: the user actor is TD3's actor; the critics are TD3's critics of the cost
    obs_and_u = get_flattened_obs_dim(env.observation_space) + env.action_space.shape[0]
    with th.no_grad():
        for mine, stock in ((rddpg.actor, td3.actor), (rddpg.actor_target, td3.actor_target)):
            mine.load_state_dict(stock.state_dict())
        for mine, stock in ((rddpg.critic, td3.critic), (rddpg.critic_target, td3.critic_target)):
            for head, stock_head in zip(mine.q_networks, stock.q_networks, strict=True):
                head[0].weight[:, :obs_and_u] = stock_head[0].weight  # the w columns multiply w = 0
                head[0].bias.copy_(stock_head[0].bias)
                head[2].load_state_dict(stock_head[2].state_dict())
                head[4].weight.copy_(-stock_head[4].weight)  # Q_cost = -Q_reward
                head[4].bias.copy_(-stock_head[4].bias)
        for network in (rddpg.adversary, rddpg.adversary_target):  # mu(x) = 0
            network.mu[-2].weight.zero_()
            network.mu[-2].bias.zero_()
    w_columns = [head[0].weight[:, obs_and_u:].clone() for head in rddpg.critic.q_networks]
    initial_actor = rddpg.actor.mu[0].weight.clone()

    rng = np.random.default_rng(0)
    transitions = [
        (
            rng.normal(size=(1, 1)).astype(np.float32),
            rng.normal(size=(1, 1)).astype(np.float32),
            rng.uniform(-1, 1, size=(1, 1)).astype(np.float32),
            rng.normal(size=1).astype(np.float32),
            np.array([float(rng.uniform() < 0.1)]),
        )
        for _ in range(200)
    ]
    fill(td3, transitions, joint=False)
    fill(rddpg, transitions, joint=True)
    for model in (td3, rddpg):
        model.set_logger(configure(None, []))

    for call in range(6):  # six critic updates and three actor updates of each
        for model in (td3, rddpg):
            np.random.seed(call)  # the same batch
            th.manual_seed(call)  # the same target smoothing noise
            model.train(gradient_steps=1, batch_size=32)

    # Exact: the same operations on the same numbers, up to signs that IEEE arithmetic keeps exactly
    for mine, stock in ((rddpg.actor, td3.actor), (rddpg.actor_target, td3.actor_target)):
        for a, b in zip(mine.parameters(), stock.parameters(), strict=True):
            assert th.equal(a, b)
    for mine, stock in ((rddpg.critic, td3.critic), (rddpg.critic_target, td3.critic_target)):
        for head, stock_head in zip(mine.q_networks, stock.q_networks, strict=True):
            assert th.equal(head[0].weight[:, :obs_and_u], stock_head[0].weight)
            assert th.equal(head[0].bias, stock_head[0].bias)
            assert th.equal(head[2].weight, stock_head[2].weight)
            assert th.equal(head[4].weight, -stock_head[4].weight)
            assert th.equal(head[4].bias, -stock_head[4].bias)
    for head, before in zip(rddpg.critic.q_networks, w_columns, strict=True):
        assert th.equal(head[0].weight[:, obs_and_u:], before)  # zero gradient, so no Adam step
    assert not th.equal(rddpg.actor.mu[0].weight, initial_actor)  # the actor did learn
    logs, stock_logs = rddpg.logger.name_to_value, td3.logger.name_to_value
    assert logs["train/critic_loss"] == stock_logs["train/critic_loss"]
    assert logs["train/actor_loss"] == stock_logs["train/actor_loss"]


class LinearExtractor(BaseFeaturesExtractor):
    """A features extractor with parameters: ``tanh(W x + b)``."""

    def __init__(self, observation_space: gym.spaces.Box, features_dim: int = 4) -> None:
        super().__init__(observation_space, features_dim)
        self.linear = nn.Linear(get_flattened_obs_dim(observation_space), features_dim)

    def forward(self, observations: th.Tensor) -> th.Tensor:
        return th.tanh(self.linear(observations))


def make(cls: type[BaseAlgorithm], **kwargs: Any) -> BaseAlgorithm:
    return cls("MlpPolicy", gym.make("LinearGame-v0"), **kwargs)


ALGORITHMS: list[tuple[type[BaseAlgorithm], dict[str, Any]]] = [
    (RDDPG, {}),
    (RDDPG, {"actor_update": "sequential"}),
    (RDPG, {}),
    (RARL, {}),
    (PRMDP, {"n_actor_updates": 1}),
    (NRMDP, {"n_actor_updates": 1}),
]


@pytest.mark.parametrize(("cls", "kwargs"), ALGORITHMS, ids=lambda v: getattr(v, "__name__", str(v)))
def test_a_shared_features_extractor_trains(cls: type[BaseAlgorithm], kwargs: dict[str, Any]) -> None:
    policy_kwargs = dict(
        net_arch=[8], features_extractor_class=LinearExtractor, share_features_extractor=True
    )
    model = make(cls, policy_kwargs=policy_kwargs, learning_starts=20, batch_size=16, seed=0, **kwargs)
    shared = model.actor.features_extractor
    assert model.critic.features_extractor is shared
    before = shared.linear.weight.detach().clone()
    model.learn(40)
    assert not th.equal(shared.linear.weight, before)  # the actor's loss trains it, as in TD3


def parameters(model: BaseAlgorithm) -> th.Tensor:
    return th.cat([p.detach().flatten() for p in model.policy.parameters()])


def test_simultaneous_and_sequential_differ() -> None:
    """The two actor updates are different rules (the option is not a no-op)."""
    settings = {"seed": 3, "learning_starts": 50, "batch_size": 32, "policy_kwargs": {"net_arch": [16, 16]}}
    models = [
        make(RDDPG, actor_update=rule, **settings).learn(150) for rule in ("simultaneous", "sequential")
    ]
    assert not th.equal(parameters(models[0]), parameters(models[1]))


def test_bad_actor_update() -> None:
    with pytest.raises(ValueError, match="actor_update"):
        RDDPG("MlpPolicy", gym.make("LinearGame-v0"), actor_update="alternate")  # type: ignore[arg-type]


@pytest.mark.parametrize("cls", [RDDPG, RARL, PRMDP])
def test_set_training_mode_reaches_every_learner_and_no_target(cls: type[BaseAlgorithm]) -> None:
    policy = cls("MlpPolicy", gym.make("LinearGame-v0"), policy_kwargs={"net_arch": [8]}).policy
    children = dict(policy.named_children())
    learners = [net for name, net in children.items() if not name.endswith("_target")]
    targets = [net for name, net in children.items() if name.endswith("_target")]
    for mode in (True, False, True):
        policy.set_training_mode(mode)
        assert all(m.training is mode for net in learners for m in net.modules())
        assert not any(m.training for net in targets for m in net.modules())


def test_the_adversarys_noise_restarts_in_each_env_whose_episode_ended() -> None:
    from stable_baselines3.common.callbacks import BaseCallback
    from stable_baselines3.common.env_util import make_vec_env
    from stable_baselines3.common.noise import OrnsteinUhlenbeckActionNoise

    class CountDones(BaseCallback):
        dones: list[int] = []  # noqa: RUF012

        def _on_step(self) -> bool:
            self.dones.extend(np.flatnonzero(self.locals["dones"]).tolist())
            return True

    noise = OrnsteinUhlenbeckActionNoise(np.zeros(1), 0.2 * np.ones(1))
    model = RDDPG("MlpPolicy", make_vec_env("LinearGame-v0", n_envs=2), adversary_noise=noise, batch_size=8)
    model.learn(1)  # vectorizes the noise over the two envs
    resets: list[int] = []
    reset = model.adversary_noise.reset
    model.adversary_noise.reset = lambda indices: resets.extend(indices) or reset(indices)  # type: ignore
    counter = CountDones()
    model.learn(400, reset_num_timesteps=False, callback=counter)
    assert counter.dones and resets == counter.dones
