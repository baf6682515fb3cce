"""The fast networks (sb3_robust.common.networks) are SB3's, bit for bit, and step aside for hooks."""

from __future__ import annotations

import gymnasium as gym
import numpy as np
import pytest
import torch as th
from gymnasium import spaces
from stable_baselines3.common.policies import ContinuousCritic
from stable_baselines3.common.torch_layers import FlattenExtractor
from stable_baselines3.td3.policies import Actor

import gym_quad_adv  # noqa: F401  (registers LinearGame-v0)
from sb3_robust import PRMDP, RARL, RDDPG
from sb3_robust.common.fast import clear_grads, relu_in_place, run_sequential
from sb3_robust.common.networks import FastActor, FastContinuousCritic

ACTION = spaces.Box(-1.0, 1.0, shape=(3,), dtype=np.float32)


def pair(kind: str, observation_space: spaces.Box) -> tuple[th.nn.Module, th.nn.Module]:
    """A fast network and SB3's original with the same weights."""
    extractor = FlattenExtractor(observation_space)
    kwargs = dict(
        observation_space=observation_space,
        action_space=ACTION,
        net_arch=[16, 16],
        features_extractor=extractor,
        features_dim=extractor.features_dim,
    )
    if kind == "actor":
        fast, plain = FastActor(**kwargs), Actor(**kwargs)
    else:
        fast, plain = FastContinuousCritic(**kwargs), ContinuousCritic(**kwargs)
    plain.load_state_dict(fast.state_dict())
    relu_in_place(fast)  # as the policies build them
    return fast, plain


def outputs_and_grads(net: th.nn.Module, kind: str, obs: th.Tensor, actions: th.Tensor) -> list[th.Tensor]:
    net.zero_grad()
    if kind == "actor":
        out = [net(obs)]
    elif kind == "critic":
        out = list(net(obs, actions))
    else:
        out = [net.q1_forward(obs, actions)]
    sum((o**2).sum() for o in out).backward()
    return [o.detach() for o in out] + [p.grad.clone() for p in net.parameters() if p.grad is not None]


@pytest.mark.parametrize("kind", ["actor", "critic", "q1"])
@pytest.mark.parametrize("shape", [(5,), (2, 3)], ids=["flat", "2-d (SB3's extractor path)"])
def test_fast_networks_are_sb3s_bit_for_bit(kind: str, shape: tuple[int, ...]) -> None:
    th.manual_seed(0)
    space = spaces.Box(-1.0, 1.0, shape=shape, dtype=np.float32)
    fast, plain = pair("actor" if kind == "actor" else "critic", space)
    obs, actions = th.randn(8, *shape), th.rand(8, 3) * 2 - 1
    got, expected = outputs_and_grads(fast, kind, obs, actions), outputs_and_grads(plain, kind, obs, actions)
    assert len(got) == len(expected)
    for a, b in zip(got, expected, strict=True):
        th.testing.assert_close(a, b, rtol=0, atol=0)


def test_run_sequential_calls_hooked_layers_as_modules() -> None:
    net = th.nn.Sequential(th.nn.Linear(2, 4), th.nn.ReLU(), th.nn.Linear(4, 1), th.nn.Tanh())
    x = th.randn(3, 2)
    th.testing.assert_close(run_sequential(net, x), net(x), rtol=0, atol=0)
    seen = []
    handle = net[2].register_forward_hook(lambda module, args, out: seen.append(out.shape))
    run_sequential(net, x)
    assert seen == [th.Size([3, 1])]
    handle.remove()
    handle = th.nn.modules.module.register_module_forward_hook(lambda m, a, o: seen.append(type(m)))
    try:
        run_sequential(net, x)  # a global hook: the whole container runs as modules
    finally:
        handle.remove()
    assert th.nn.Sequential in seen[1:] and th.nn.Linear in seen[1:]


def test_a_hook_on_the_features_extractor_still_runs() -> None:
    fast, _ = pair("actor", spaces.Box(-1.0, 1.0, shape=(5,), dtype=np.float32))
    calls = []
    fast.features_extractor.register_forward_hook(lambda m, a, o: calls.append(1))
    fast(th.randn(2, 5))
    assert calls == [1]


def test_every_two_player_policy_builds_fast_networks() -> None:
    for cls in (RDDPG, RARL, PRMDP):
        model = cls("MlpPolicy", gym.make("LinearGame-v0"), policy_kwargs={"net_arch": [8]})
        nets = [m for m in model.policy.children() if isinstance(m, (Actor, ContinuousCritic))]
        assert nets and all(type(m) in (FastActor, FastContinuousCritic) for m in nets), cls.__name__
        relus = [m for m in model.policy.modules() if isinstance(m, th.nn.ReLU)]
        assert relus and all(m.inplace for m in relus), cls.__name__  # RARL's adversary critic too


def test_clear_grads_sets_every_grad_to_none() -> None:
    net = th.nn.Linear(3, 2)
    optimizer = th.optim.Adam(net.parameters())
    net(th.randn(4, 3)).sum().backward()
    assert all(p.grad is not None for p in net.parameters())
    clear_grads(optimizer)
    assert all(p.grad is None for p in net.parameters())


def test_the_critic_takes_its_actions_in_parts() -> None:
    th.manual_seed(1)
    critic, _ = pair("critic", spaces.Box(-1.0, 1.0, shape=(5,), dtype=np.float32))
    obs = th.randn(6, 5)
    u = th.randn(6, 2, requires_grad=True)
    w = th.randn(6, 1, requires_grad=True)
    whole = critic(obs, th.cat([u, w], dim=1))
    grads_whole = th.autograd.grad(sum(q.sum() for q in whole), (u, w))
    parts = critic(obs, (u, w))
    grads_parts = th.autograd.grad(sum(q.sum() for q in parts), (u, w))
    for a, b in zip((*whole, *grads_whole), (*parts, *grads_parts), strict=True):
        th.testing.assert_close(a, b, rtol=0, atol=0)
    th.testing.assert_close(critic.q1_forward(obs, (u, w)), whole[0], rtol=0, atol=0)
