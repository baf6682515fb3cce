"""RDDPG's ``nominal_episodes``: force-free training episodes, and the update on their transitions.

A force-free episode stores ``w = 0`` exactly. On its rows the critics' target takes ``w~ = 0``, the user
descends ``Q_psi_1(x, pi(x), 0)`` and the adversary gets no gradient; the other rows are the paper's game.
"""

from __future__ import annotations

import gymnasium as gym
import numpy as np
import pytest
import torch as th

import gym_quad_adv  # noqa: F401  (registers LinearGame-v0)
from sb3_robust import RDDPG

SMALL = dict(
    learning_starts=20, batch_size=16, buffer_size=5_000, eta=1.5, policy_kwargs=dict(net_arch=[8, 8])
)
STEPS = 20  # per episode


def make_env() -> gym.Env:
    return gym.make("LinearGame-v0", max_episode_steps=STEPS)


def stored_w_per_episode(model: RDDPG) -> np.ndarray:
    """The stored normalized w of each complete episode of a one-env run: (episodes, STEPS, d)."""
    buffer = model.replay_buffer
    d = model.disturbance_space.shape[0]
    n = buffer.pos - buffer.pos % STEPS
    return buffer.actions[:n, 0, -d:].reshape(-1, STEPS, d)


def test_a_force_free_episode_stores_w_zero_at_every_step_and_the_others_never() -> None:
    collect_only = {**SMALL, "learning_starts": 10**6}  # the mask applies to the random warm-up actions too
    model = RDDPG("MlpPolicy", make_env(), nominal_episodes=0.4, seed=1, **collect_only)
    model.learn(200 * STEPS)
    zero = (stored_w_per_episode(model) == 0).all(axis=-1)
    per_episode = zero.mean(axis=1)
    assert set(np.unique(per_episode)) <= {0.0, 1.0}  # whole episodes, never single steps
    # 200 episodes at p = 0.4: the binomial's std is 0.035, so 0.25 to 0.55 is 4 std either side
    assert 0.25 < per_episode.mean() < 0.55


def test_without_nominal_episodes_no_stored_w_is_zero() -> None:
    model = RDDPG("MlpPolicy", make_env(), seed=1, **SMALL)
    model.learn(50 * STEPS)
    assert not (stored_w_per_episode(model) == 0).all(axis=-1).any()


@pytest.fixture
def model_and_batch() -> tuple[RDDPG, object]:
    model = RDDPG(
        "MlpPolicy",
        make_env(),
        nominal_episodes=0.5,
        seed=2,
        target_policy_noise=0.0,
        adversary_target_noise=0.0,
        **SMALL,
    )
    model.learn(10 * STEPS)
    return model, model.replay_buffer.sample(64)


def test_the_users_step_on_force_free_rows_descends_q_at_w_zero(model_and_batch) -> None:
    model, batch = model_and_batch
    obs = batch.observations
    for optimizer in (model.actor.optimizer, model.adversary.optimizer):
        for group in optimizer.param_groups:
            group["lr"] = 0.0  # keep the parameters; the gradients stay in .grad
    adversary_before = [p.detach().clone() for p in model.adversary.parameters()]
    force_free = th.ones(len(obs), 1, dtype=th.bool)
    model._update_actors(obs, force_free)

    w_zero = th.zeros(len(obs), model.disturbance_space.shape[0])
    expected = th.autograd.grad(
        model.critic.q1_forward(obs, th.cat([model.actor(obs), w_zero], dim=1)).mean(),
        list(model.actor.parameters()),
    )
    for param, grad in zip(model.actor.parameters(), expected, strict=True):
        th.testing.assert_close(param.grad, grad)
    for param, before in zip(model.adversary.parameters(), adversary_before, strict=True):
        assert param.grad is None or not param.grad.any()  # no row of its own: no gradient
        th.testing.assert_close(param.detach(), before)


def test_the_critics_target_on_force_free_rows_takes_w_zero(model_and_batch) -> None:
    model, batch = model_and_batch
    cost = -batch.rewards
    force_free = th.ones(len(cost), 1, dtype=th.bool)
    with th.no_grad():
        next_u = model.actor_target(batch.next_observations)
        w_zero = th.zeros(len(cost), model.disturbance_space.shape[0])
        next_q = th.cat(model.critic_target(batch.next_observations, th.cat([next_u, w_zero], 1)), dim=1)
        target = cost + (1 - batch.dones) * model.gamma * next_q.min(dim=1, keepdim=True).values
        current = model.critic(batch.observations, batch.actions)
        expected = sum(th.nn.functional.mse_loss(q, target) for q in current)
        th.testing.assert_close(model._critic_loss(batch, cost, force_free), expected)
        # the game's rows take the adversary's w~ instead, which is not 0
        assert not th.isclose(model._critic_loss(batch, cost, None), expected)


@pytest.mark.parametrize("value", [-0.1, 1.0, True])
def test_a_fraction_outside_zero_one_is_refused(value) -> None:
    with pytest.raises(ValueError, match=r"nominal_episodes.*\[0, 1\)"):
        RDDPG("MlpPolicy", make_env(), nominal_episodes=value, **SMALL)
