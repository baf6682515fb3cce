"""The shared fast training path (sb3_robust.common.fast) changes no number.

Each robust algorithm is trained twice from the same seed on LinearGame-v0 with small networks: once on
the straightforward path (``model.fast = False``, PyTorch's for-loop Adam) and once on the default fast
path. The losses and the parameters must agree within float tolerance: exactly where only the work
changes, and to float rounding with the fused Adam kernel.
"""

from __future__ import annotations

import copy
import io
from typing import Any

import gymnasium as gym
import numpy as np
import pytest
import torch as th
from stable_baselines3.common.base_class import BaseAlgorithm

import gym_quad_adv  # noqa: F401  (registers LinearGame-v0)
from sb3_robust import NRMDP, PRMDP, RARL, RDDPG, RDPG
from sb3_robust.common.fast import (
    adam_step,
    default_optimizer_kwargs,
    frozen,
    min_over_heads,
    mse_over_heads,
    polyak_update_all,
    predict_players,
    relu_in_place,
)

STEPS = 150
CASES: list[tuple[type[BaseAlgorithm], dict[str, Any]]] = [
    (RDDPG, {"actor_update": "simultaneous"}),
    (RDDPG, {"actor_update": "sequential"}),
    (RDDPG, {"target_aggregation": "max_cost"}),
    (RDPG, {}),
    (RDPG, {"actor_update": "sequential"}),
    (RARL, {"n_user_steps": 100, "n_adversary_steps": 100}),
    (PRMDP, {"n_actor_updates": 2}),
    (NRMDP, {"n_actor_updates": 2}),
]


def train(cls: type[BaseAlgorithm], kwargs: dict[str, Any], fast: bool, fused: bool) -> BaseAlgorithm:
    policy_kwargs: dict[str, Any] = {"net_arch": [16, 16]}
    if not fused:
        policy_kwargs["optimizer_kwargs"] = {"fused": False}
    model = cls(
        "MlpPolicy",
        gym.make("LinearGame-v0"),
        seed=3,
        learning_starts=50,
        batch_size=32,
        gamma=0.9,
        policy_kwargs=policy_kwargs,
        **kwargs,
    )
    model.fast = fast  # type: ignore[attr-defined]
    model.learn(STEPS)
    return model


def parameters(model: BaseAlgorithm) -> th.Tensor:
    return th.cat([p.detach().flatten() for p in model.policy.parameters()])


def train_logs(model: BaseAlgorithm) -> dict[str, float]:
    return {k: float(v) for k, v in model.logger.name_to_value.items() if k.startswith("train/")}


def case_id(case: tuple[type[BaseAlgorithm], dict[str, Any]]) -> str:
    cls, kwargs = case
    return "-".join([cls.__name__, *map(str, kwargs.values())])


@pytest.fixture(scope="module", params=CASES, ids=[case_id(c) for c in CASES])
def reference(request: pytest.FixtureRequest) -> tuple[type[BaseAlgorithm], dict[str, Any], BaseAlgorithm]:
    cls, kwargs = request.param
    return cls, kwargs, train(cls, kwargs, fast=False, fused=False)


def test_fast_path_is_exact_with_the_same_optimizer(
    reference: tuple[type[BaseAlgorithm], dict[str, Any], BaseAlgorithm],
) -> None:
    cls, kwargs, ref = reference
    fast = train(cls, kwargs, fast=True, fused=False)
    th.testing.assert_close(parameters(fast), parameters(ref), rtol=1e-6, atol=1e-6)
    logs, ref_logs = train_logs(fast), train_logs(ref)
    assert logs.keys() == ref_logs.keys()
    for key, value in ref_logs.items():
        assert logs[key] == pytest.approx(value, rel=1e-5, abs=1e-6), key
    assert fast.replay_buffer.pos == ref.replay_buffer.pos  # type: ignore[union-attr]
    np.testing.assert_array_equal(fast.replay_buffer.actions, ref.replay_buffer.actions)  # type: ignore[union-attr]


def test_fast_path_with_fused_adam_agrees_to_float_rounding(
    reference: tuple[type[BaseAlgorithm], dict[str, Any], BaseAlgorithm],
) -> None:
    cls, kwargs, ref = reference
    fast = train(cls, kwargs, fast=True, fused=True)
    assert fast.actor.optimizer.defaults["fused"]  # type: ignore[attr-defined]
    th.testing.assert_close(parameters(fast), parameters(ref), rtol=1e-4, atol=1e-5)
    logs, ref_logs = train_logs(fast), train_logs(ref)
    for key, value in ref_logs.items():
        assert logs[key] == pytest.approx(value, rel=1e-3, abs=1e-4), key


def test_simultaneous_and_sequential_differ() -> None:
    """The two actor updates are different rules (the option is not a no-op)."""
    sim = train(RDDPG, {"actor_update": "simultaneous"}, fast=True, fused=False)
    seq = train(RDDPG, {"actor_update": "sequential"}, fast=True, fused=False)
    assert not th.equal(parameters(sim), parameters(seq))


def test_bad_actor_update() -> None:
    with pytest.raises(ValueError, match="actor_update"):
        RDDPG("MlpPolicy", gym.make("LinearGame-v0"), actor_update="alternate")  # type: ignore[arg-type]


def test_helpers() -> None:
    assert default_optimizer_kwargs(th.optim.Adam, None) == {"fused": True}
    assert default_optimizer_kwargs(th.optim.Adam, {"foreach": True}) == {"foreach": True}
    assert default_optimizer_kwargs(th.optim.SGD, {}) == {}

    net = th.nn.Linear(3, 1)
    x = th.randn(5, 3, requires_grad=True)
    with frozen(net):
        net(x).sum().backward()
    assert net.weight.grad is None and x.grad is not None
    assert all(p.requires_grad for p in net.parameters())

    params, targets = [th.randn(4), th.randn(2, 2)], [th.randn(4), th.randn(2, 2)]
    expected = [t * (1 - 0.1) + 0.1 * p for p, t in zip(params, targets, strict=True)]
    polyak_update_all([(params, targets)], 0.1)
    for target, value in zip(targets, expected, strict=True):
        th.testing.assert_close(target, value)
    with pytest.raises(ValueError):
        polyak_update_all([(params, targets[:1])], 0.1)

    model = RDDPG("MlpPolicy", gym.make("LinearGame-v0"), policy_kwargs={"net_arch": [8]})
    obs = np.random.default_rng(0).normal(size=(4, 1)).astype(np.float32)
    u, w = predict_players(model.policy, obs)
    np.testing.assert_array_equal(u, model.predict(obs, deterministic=True)[0])
    np.testing.assert_array_equal(w, model.predict_disturbance(obs))


@pytest.mark.parametrize("n_heads", [1, 2, 3])
def test_head_reductions_equal_cat_amin_and_the_sum_of_losses(n_heads: int) -> None:
    generator = th.Generator().manual_seed(n_heads)
    heads = [th.randn(16, 1, generator=generator) for _ in range(n_heads)]
    target = th.randn(16, 1, generator=generator)
    stacked = th.cat(heads, dim=1)
    assert th.equal(min_over_heads(heads), stacked.amin(dim=1, keepdim=True))
    assert th.equal(min_over_heads(heads, largest=True), stacked.amax(dim=1, keepdim=True))
    by_hand = sum(((q - target) ** 2).mean() for q in heads)  # the squared errors, written out
    th.testing.assert_close(mse_over_heads(heads, target), by_hand)
    assert th.equal(mse_over_heads(heads, target), sum(th.nn.functional.mse_loss(q, target) for q in heads))


def test_relu_in_place_changes_no_number() -> None:
    model = RDDPG("MlpPolicy", gym.make("LinearGame-v0"), seed=0, policy_kwargs={"net_arch": [8, 8]})
    relus = [m for m in model.policy.modules() if isinstance(m, th.nn.ReLU)]
    assert relus and all(relu.inplace for relu in relus)  # the policy builds its networks in-place
    obs = th.randn(16, 1)
    actions = th.rand(16, 2) * 2 - 1
    for name in ("actor", "adversary", "critic"):
        fast = getattr(model.policy, name)
        plain = copy.deepcopy(fast)
        for relu in plain.modules():
            if isinstance(relu, th.nn.ReLU):
                relu.inplace = False
        outputs = []
        for net in (fast, plain):
            net.zero_grad()
            out = net(obs) if name != "critic" else th.cat(net(obs, actions), dim=1)
            (out**2).sum().backward()
            outputs.append((out.detach(), [p.grad.clone() for p in net.parameters()]))
        th.testing.assert_close(outputs[0][0], outputs[1][0], rtol=0, atol=0)
        for grad, expected in zip(outputs[0][1], outputs[1][1], strict=True):
            th.testing.assert_close(grad, expected, rtol=0, atol=0)

    # only a ReLU right after a Linear: not one that follows another layer, nor another activation
    net = th.nn.Sequential(th.nn.ReLU(), th.nn.Linear(2, 2), th.nn.ReLU(), th.nn.Tanh(), th.nn.ReLU())
    net.append(th.nn.Sequential(th.nn.Linear(2, 2), th.nn.Tanh()))
    assert relu_in_place(net) == 1
    assert [m.inplace for m in net if isinstance(m, th.nn.ReLU)] == [False, True, False]
    assert relu_in_place(net) == 0  # idempotent


@pytest.mark.parametrize(
    ("optimizer_class", "options"),
    [
        (th.optim.Adam, {}),
        (th.optim.Adam, {"amsgrad": True, "weight_decay": 0.01, "maximize": True}),
        (th.optim.AdamW, {"weight_decay": 0.05}),
    ],
)
def test_adam_step_is_bitwise_the_fused_optimizers_step(optimizer_class: type, options: dict) -> None:
    """adam_step calls the kernel that step() would call, on the optimizer's own state tensors."""

    def make() -> tuple[th.nn.Module, th.optim.Optimizer]:
        th.manual_seed(0)
        net = th.nn.Sequential(th.nn.Linear(5, 8), th.nn.ReLU(), th.nn.Linear(8, 2), th.nn.Linear(2, 1))
        net[2].weight.requires_grad_(False)  # a parameter without a gradient is skipped by both
        return net, optimizer_class(net.parameters(), lr=1e-2, fused=True, **options)

    (net_a, opt_a), (net_b, opt_b) = make(), make()
    data = th.randn(10, 16, 5)
    for k, x in enumerate(data):
        for net, opt in ((net_a, opt_a), (net_b, opt_b)):
            opt.zero_grad()
            net(x).pow(2).mean().backward()
            for group in opt.param_groups:
                group["lr"] = 1e-2 / (1 + k)  # SB3 rewrites the rate before every update
        opt_a.step()
        adam_step(opt_b)
        if k == 5:  # a save and load halfway: fresh state tensors, which adam_step takes up again
            saved = io.BytesIO()
            th.save(opt_b.state_dict(), saved)
            saved.seek(0)
            opt_b.load_state_dict(th.load(saved))
    for a, b in zip(net_a.parameters(), net_b.parameters(), strict=True):
        assert th.equal(a, b)
    state_a, state_b = opt_a.state_dict()["state"], opt_b.state_dict()["state"]
    assert state_a.keys() == state_b.keys()
    for key, entry in state_a.items():
        for name, tensor in entry.items():
            assert th.equal(tensor, state_b[key][name]), name
            assert tensor.shape == state_b[key][name].shape, name
    assert all(entry["step"].item() == len(data) for entry in state_b.values())


def test_adam_step_leaves_other_optimizers_and_hooks_to_step() -> None:
    net = th.nn.Linear(3, 1)
    calls: list[str] = []
    sgd = th.optim.SGD(net.parameters(), lr=0.1)
    net(th.ones(1, 3)).sum().backward()
    before = net.weight.detach().clone()
    adam_step(sgd)  # not Adam: plain step()
    th.testing.assert_close(net.weight.detach(), before - 0.1 * net.weight.grad)
    adam = th.optim.Adam(net.parameters(), lr=0.1, fused=True)
    adam.register_step_post_hook(lambda *_: calls.append("hook"))
    adam_step(adam)  # the first step creates the state, through step()
    adam_step(adam)  # a hook is registered: through step() again
    assert calls == ["hook", "hook"]


def test_training_mode_flags_follow_set_training_mode() -> None:
    """The direct flag writes reach the same modules as nn.Module.train, and leave the targets alone."""
    for cls in (RDDPG, RARL, PRMDP):
        model = cls("MlpPolicy", gym.make("LinearGame-v0"), policy_kwargs={"net_arch": [8]})
        policy = model.policy
        learners = [getattr(policy, name) for name in policy._learner_networks]
        targets = [m for name, m in policy.named_children() if name.endswith("_target")]
        for mode in (True, False, True):
            policy.set_training_mode(mode)
            assert policy.training is mode
            assert all(m.training is mode for net in learners for m in net.modules())
            assert not any(m.training for net in targets for m in net.modules())
        with pytest.raises(ValueError, match="boolean"):
            policy.set_training_mode(1)  # type: ignore[arg-type]
