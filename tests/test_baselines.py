"""The paper's baselines RARL, PR-MDP and NR-MDP: SB3 conventions and the semantics of each game."""

from __future__ import annotations

from typing import Any

import gymnasium as gym
import numpy as np
import pytest
import torch as th
from stable_baselines3.common.callbacks import BaseCallback
from stable_baselines3.common.logger import configure

import gym_quad_adv  # noqa: F401  (registers LinearGame-v0)
from sb3_robust import NRMDP, PRMDP, RARL

pytestmark = (
    pytest.mark.cpu_sensitive
)  # seeded or stored numbers: make test runs these under another CPU's kernels too

TINY = dict(learning_starts=10, batch_size=8, buffer_size=2_000, policy_kwargs=dict(net_arch=[8]))


def linear_game(bound: float = 0.3) -> gym.Env:
    return gym.make("LinearGame-v0", disturbance_bound=bound, max_episode_steps=20)


def pendulum() -> gym.Env:
    return gym.make("Pendulum-v1")


# (class, env factory, extra kwargs): RARL needs the force channel, PR/NR-MDP run on any Box env,
# the channel env included (they ignore its channel).
CASES = [
    pytest.param(RARL, linear_game, dict(n_user_steps=7, n_adversary_steps=5), id="RARL-LinearGame"),
    pytest.param(PRMDP, pendulum, {}, id="PRMDP-Pendulum"),
    pytest.param(NRMDP, pendulum, {}, id="NRMDP-Pendulum"),
    pytest.param(PRMDP, linear_game, {}, id="PRMDP-LinearGame"),
    pytest.param(NRMDP, linear_game, {}, id="NRMDP-LinearGame"),
]


def make(cls: type, env_fn: Any, extra: dict[str, Any], seed: int = 0, **kwargs: Any) -> Any:
    return cls("MlpPolicy", env_fn(), seed=seed, **{**TINY, **extra, **kwargs})


def parameters(model: Any) -> dict[str, th.Tensor]:
    return {k: v.detach().clone() for k, v in model.policy.state_dict().items()}


def changed(before: dict[str, th.Tensor], after: dict[str, th.Tensor], prefix: str) -> bool:
    keys = [k for k in before if k.startswith(prefix + ".")]
    assert keys, prefix
    return any(not th.equal(before[k], after[k]) for k in keys)


# --- SB3 conventions ------------------------------------------------------------------------------


@pytest.mark.parametrize(("cls", "env_fn", "extra"), CASES)
def test_learn_save_load_predict(cls: type, env_fn: Any, extra: dict[str, Any], tmp_path: Any) -> None:
    model = make(cls, env_fn, extra).learn(40)
    assert model.num_timesteps == 40
    assert np.isfinite(model.logger.name_to_value["train/critic_loss"])

    env = env_fn()
    obs = np.stack([env.observation_space.sample() for _ in range(5)]).clip(-3, 3)
    action, _ = model.predict(obs[0], deterministic=True)
    assert action.shape == env.action_space.shape  # the user's action alone
    assert model.predict(obs, deterministic=True)[0].shape == (5, *env.action_space.shape)

    model.save(tmp_path / "model")
    loaded = cls.load(tmp_path / "model", env=None)
    assert type(loaded.policy) is type(model.policy)
    np.testing.assert_array_equal(loaded.predict(obs, deterministic=True)[0], model.predict(obs, True)[0])
    for key, value in model.policy.state_dict().items():
        assert th.equal(value, loaded.policy.state_dict()[key]), key
    # Every optimizer comes back, the adversary's (and RARL's adversary critic's) included
    names = ["actor", "critic", "adversary"] + (["adversary_critic"] if cls is RARL else [])
    for name in names:
        saved, restored = (
            getattr(model, name).optimizer.state_dict(),
            getattr(loaded, name).optimizer.state_dict(),
        )
        assert saved["state"].keys() == restored["state"].keys(), name
    loaded.set_env(env_fn())
    loaded.learn(10, reset_num_timesteps=False)
    assert loaded.num_timesteps == 50


@pytest.mark.parametrize(("cls", "env_fn", "extra"), CASES[:3])
def test_determinism(cls: type, env_fn: Any, extra: dict[str, Any]) -> None:
    first, second = (make(cls, env_fn, extra, seed=3).learn(40) for _ in range(2))
    for key, value in parameters(first).items():
        assert th.equal(value, parameters(second)[key]), key
    obs = env_fn().observation_space.sample().clip(-3, 3)
    assert np.array_equal(first.predict(obs, True)[0], second.predict(obs, True)[0])


@pytest.mark.parametrize(
    ("cls", "kwargs", "match"),
    [
        (RARL, dict(n_user_steps=0), "n_user_steps"),
        (RARL, dict(n_adversary_steps=2.5), "n_adversary_steps"),
        (RARL, dict(policy_delay=0), "policy_delay"),
        (RARL, dict(adversary_target_noise=-0.1), "adversary_target_noise"),
        (RARL, dict(adversary_learning_rate=0.0), "adversary_learning_rate"),
        (PRMDP, dict(alpha=1.0), "alpha"),
        (PRMDP, dict(alpha=-0.1), "alpha"),
        (NRMDP, dict(alpha="0.1"), "alpha"),
        (NRMDP, dict(n_actor_updates=0), "n_actor_updates"),
        (PRMDP, dict(n_adversary_updates=-1), "n_adversary_updates"),
        (PRMDP, dict(adversary_noise=-0.2), "adversary_noise"),
        (NRMDP, dict(critic_learning_rate=-1.0), "critic_learning_rate"),
        (PRMDP, dict(gamma=1.5), "gamma"),
    ],
)
def test_bad_arguments(cls: type, kwargs: dict[str, Any], match: str) -> None:
    with pytest.raises(ValueError, match=match):
        cls("MlpPolicy", linear_game(), **{**TINY, **kwargs})


def test_rarl_needs_the_channel_and_ar_mdp_does_not() -> None:
    with pytest.raises(ValueError, match="disturbance channel"):
        RARL("MlpPolicy", pendulum(), **TINY)
    PRMDP("MlpPolicy", pendulum(), **TINY)  # the action channel is every Box env's


def test_ar_mdp_rejects_a_matrix_action_space() -> None:
    class MatrixActions(gym.Env):
        observation_space = gym.spaces.Box(-1, 1, (2,))
        action_space = gym.spaces.Box(-1, 1, (2, 2))

    with pytest.raises(ValueError, match="bounded 1-D Box action space"):
        NRMDP("MlpPolicy", MatrixActions(), **TINY)


# --- PR-MDP and NR-MDP: what is executed --------------------------------------------------------


class RecordActions(gym.Wrapper):
    """Keeps every action the env receives."""

    def __init__(self, env: gym.Env) -> None:
        super().__init__(env)
        self.received: list[np.ndarray] = []

    def step(self, action: np.ndarray) -> Any:
        self.received.append(np.array(action, dtype=np.float64))
        return super().step(action)


def frozen_players(cls: type, alpha: float, steps: int) -> tuple[Any, RecordActions, np.ndarray, np.ndarray]:
    """Act ``steps`` times with fixed, noiseless players; return the stored and received actions' parts."""
    env = RecordActions(pendulum())
    model = cls(
        "MlpPolicy",
        env,
        alpha=alpha,
        learning_starts=0,
        gradient_steps=0,  # no learning: pi and mu stay the ones that acted
        action_noise=None,
        adversary_noise=None,
        policy_kwargs=dict(net_arch=[8]),
        seed=1,
    ).learn(steps)
    obs = model.replay_buffer.observations[:steps, 0]
    pi = model.policy.scale_action(model.predict(obs, deterministic=True)[0])
    mu = model.policy.scale_action(model.predict_disturbance(obs))
    assert not np.allclose(pi, mu, atol=1e-3)  # the two players are distinguishable
    return model, env, pi, mu


def test_pr_mdp_replaces_the_users_action_with_probability_alpha() -> None:
    steps, alpha = 2000, 0.1
    model, _, pi, mu = frozen_players(PRMDP, alpha, steps)
    executed = model.replay_buffer.actions[:steps, 0]
    by_adversary = np.all(np.isclose(executed, mu, atol=1e-6), axis=1)
    by_user = np.all(np.isclose(executed, pi, atol=1e-6), axis=1)
    assert np.all(by_adversary ^ by_user)  # always one player's whole action, never a blend
    # Binomial(2000, 0.1): standard deviation 13.4 steps, the bound is 4 of them
    assert abs(by_adversary.sum() - alpha * steps) < 4 * np.sqrt(steps * alpha * (1 - alpha))


def test_nr_mdp_executes_the_mixture() -> None:
    steps, alpha = 200, 0.3
    model, env, pi, mu = frozen_players(NRMDP, alpha, steps)
    mixture = (1 - alpha) * pi + alpha * mu
    np.testing.assert_allclose(model.replay_buffer.actions[:steps, 0], mixture, atol=1e-6)
    # In the env's units (Pendulum: [-2, 2]) it is the same mixture of the players' physical actions
    physical = (1 - alpha) * model.predict(model.replay_buffer.observations[:steps, 0], True)[0]
    physical += alpha * model.predict_disturbance(model.replay_buffer.observations[:steps, 0])
    np.testing.assert_allclose(np.stack(env.received), physical, atol=1e-5)


@pytest.mark.parametrize("cls", [PRMDP, NRMDP])
def test_ar_mdp_update_schedule(cls: type) -> None:
    """Critic every step; every policy_delay steps one player, 3 user updates then 1 adversary update."""
    model = cls("MlpPolicy", pendulum(), n_actor_updates=3, n_adversary_updates=1, policy_delay=2, **TINY)
    model.learn(30)
    model._n_updates = 0  # count the schedule from here (as a fresh model would)
    model._n_policy_updates = 0
    pattern = []
    for _ in range(16):
        before = parameters(model)
        model.train(gradient_steps=1, batch_size=8)
        after = parameters(model)
        assert changed(before, after, "critic")
        pattern.append("u" * changed(before, after, "actor") + "a" * changed(before, after, "adversary"))
    assert pattern == ["", "u", "", "u", "", "u", "", "a"] * 2


@pytest.mark.parametrize("cls", [PRMDP, NRMDP])
def test_ar_mdp_user_ascends_and_adversary_descends_the_critic(cls: type) -> None:
    """With the critic frozen, the user's steps raise its Q and the adversary's steps lower its Q."""
    model = cls(
        "MlpPolicy",
        pendulum(),
        alpha=0.3,
        learning_rate=1e-2,
        adversary_learning_rate=1e-2,
        critic_learning_rate=1e-12,  # the critic (and, with tau tiny, every target) stays put
        tau=1e-9,
        policy_delay=1,
        n_actor_updates=1,
        n_adversary_updates=1,
        gradient_steps=0,
        seed=0,
        **{**TINY, "learning_starts": 30},
    ).learn(60)
    obs = th.as_tensor(model.replay_buffer.observations[:60, 0])
    alpha = model.alpha

    def q(action: th.Tensor) -> float:
        return model.critic.q1_forward(obs, action).mean().item()

    with th.no_grad():
        pi0, mu0 = model.actor(obs), model.adversary(obs)  # = the targets, which do not move
        if cls is PRMDP:  # the terms of -(1 - alpha) Q(x, pi(x)) and +alpha Q(x, mu(x))
            user_q0, adversary_q0 = q(pi0), q(mu0)
        else:  # Q(x, (1 - alpha) pi(x) + alpha mu'(x)) and Q(x, (1 - alpha) pi'(x) + alpha mu(x))
            user_q0, adversary_q0 = q((1 - alpha) * pi0 + alpha * mu0), q((1 - alpha) * pi0 + alpha * mu0)
    for _ in range(40):
        model.train(gradient_steps=1, batch_size=32)
    with th.no_grad():
        pi, mu = model.actor(obs), model.adversary(obs)
        if cls is PRMDP:
            user_q, adversary_q = q(pi), q(mu)
        else:
            user_q, adversary_q = q((1 - alpha) * pi + alpha * mu0), q((1 - alpha) * pi0 + alpha * mu)
    assert user_q > user_q0 + 1e-3
    assert adversary_q < adversary_q0 - 1e-3


@pytest.mark.parametrize("cls", [PRMDP, NRMDP])
def test_ar_mdp_critic_target(cls: type) -> None:
    """PR-MDP: the expectation over the mixture of the target values; NR-MDP: the mixed target action."""
    model = cls(
        "MlpPolicy", pendulum(), alpha=0.3, target_policy_noise=0.0, adversary_target_noise=0.0, **TINY
    )
    next_obs = th.as_tensor(np.random.default_rng(0).uniform(-1, 1, (16, 3)), dtype=th.float32)
    alpha = 0.3
    with th.no_grad():
        pi, mu = model.actor_target(next_obs), model.adversary_target(next_obs)

        def min_q(action: th.Tensor) -> th.Tensor:
            return th.minimum(*model.critic_target(next_obs, action))

        expected = (
            (1 - alpha) * min_q(pi) + alpha * min_q(mu)
            if cls is PRMDP
            else min_q((1 - alpha) * pi + alpha * mu)
        )
        assert not th.allclose(min_q(pi), min_q(mu))  # the two players' values differ
        th.testing.assert_close(model._next_value(next_obs), expected)


# --- RARL: phases, rewards and who acts --------------------------------------------------------


def test_rarl_phases_alternate_as_configured() -> None:
    model = RARL(
        "MlpPolicy", linear_game(), n_user_steps=3, n_adversary_steps=2, policy_delay=1, seed=0, **TINY
    )
    train = model.train
    record: list[tuple[int, dict[str, bool]]] = []

    def spy(gradient_steps: int, batch_size: int) -> None:
        before = parameters(model)
        train(gradient_steps=gradient_steps, batch_size=batch_size)
        after = parameters(model)
        nets = ("actor", "critic", "adversary", "adversary_critic")
        record.append((model.num_timesteps - 1, {net: changed(before, after, net) for net in nets}))

    model.train = spy  # type: ignore[method-assign]
    model.learn(40)
    assert len(record) == 30  # one gradient step after each step from learning_starts = 10
    for step, moved in record:
        user_phase = step % 5 < 3
        assert model.learner_at(step) == ("user" if user_phase else "adversary")
        # Only the phase's learner changes, both its critic and (policy_delay = 1) its actor
        assert moved == {
            "actor": user_phase,
            "critic": user_phase,
            "adversary": not user_phase,
            "adversary_critic": not user_phase,
        }, step


def test_rarl_the_other_players_current_policy_acts() -> None:
    """In the user's phase w = mu(x) with no noise; in the adversary's u = pi(x) with no noise."""
    seen = {"user": 0, "adversary": 0}
    explored = {"user": 0, "adversary": 0}  # steps where the learner's action is not its policy's

    class Check(BaseCallback):
        def _on_step(self) -> bool:
            model, m = self.model, 1
            step = model.num_timesteps - 1
            if step < model.learning_starts:
                return True
            obs, buffer_action = model._last_obs, self.locals["buffer_actions"]
            u = model.policy.scale_action(model.predict(obs, deterministic=True)[0])
            w = model.adversary.scale_action(model.predict_disturbance(obs))
            learner = model.learner_at(step)
            seen[learner] += 1
            if learner == "user":
                np.testing.assert_allclose(buffer_action[:, m:], w, atol=1e-6)
                explored["user"] += not np.allclose(buffer_action[:, :m], u, atol=1e-6)
            else:
                np.testing.assert_allclose(buffer_action[:, :m], u, atol=1e-6)
                explored["adversary"] += not np.allclose(buffer_action[:, m:], w, atol=1e-6)
            return True

    model = RARL("MlpPolicy", linear_game(), n_user_steps=4, n_adversary_steps=3, seed=0, **TINY)
    model.learn(40, callback=Check())
    assert seen["user"] > 0 and seen["adversary"] > 0
    assert explored["user"] > seen["user"] / 2 and explored["adversary"] > seen["adversary"] / 2


def test_rarl_adversary_reward_is_the_users_cost() -> None:
    """Zero-sum, no eta term: on terminal transitions of user reward -2, Q_u -> -2 and Q_w -> +2."""
    model = RARL("MlpPolicy", linear_game(), learning_rate=1e-3, critic_learning_rate=1e-2, seed=0, **TINY)
    model.set_logger(configure(None, [""]))
    rng = np.random.default_rng(0)
    for _ in range(64):
        obs, w = rng.uniform(-1, 1, (1, 1)), rng.uniform(-0.3, 0.3, (1, 1))
        action = np.concatenate([rng.uniform(-1, 1, (1, 1)), model.adversary.scale_action(w)], 1)
        info = {"disturbance": w[0]}
        model.replay_buffer.add(obs, obs, action, np.array([-2.0]), np.array([True]), [info])
    x = th.as_tensor(rng.uniform(-1, 1, (32, 1)), dtype=th.float32)
    a = th.as_tensor(rng.uniform(-1, 1, (32, 1)), dtype=th.float32)

    def q_user() -> th.Tensor:
        return model.critic.q1_forward(x, a).detach()

    def q_adversary() -> th.Tensor:
        return model.adversary_critic.q1_forward(x, a).detach()

    model._rollout_learner = "user"
    model.train(gradient_steps=300, batch_size=16)
    q_w_untouched = q_adversary()
    np.testing.assert_allclose(q_user().numpy(), -2.0, atol=0.3)
    model._rollout_learner = "adversary"
    model.train(gradient_steps=300, batch_size=16)
    np.testing.assert_allclose(q_adversary().numpy(), +2.0, atol=0.3)
    assert not th.equal(q_adversary(), q_w_untouched)


def test_rarl_with_eta_plays_the_papers_game() -> None:
    """eta > 0 (hyperparams/rarl.yml): both players play c = c_user - eta^2 ||w||^2, still zero-sum.

    Terminal transitions of user reward -2 at w = 0.3 and eta = 2: the buffer's game reward is
    -2 + 4 * 0.09 = -1.64, so Q_u -> -1.64 and Q_w -> +1.64 (at eta = 0 they would be -2 and +2).
    """
    model = RARL(
        "MlpPolicy", linear_game(), eta=2.0, learning_rate=1e-3, critic_learning_rate=1e-2, seed=0, **TINY
    )
    model.set_logger(configure(None, [""]))
    rng = np.random.default_rng(0)
    w = np.array([[0.3]])
    for _ in range(64):
        obs = rng.uniform(-1, 1, (1, 1))
        action = np.concatenate([rng.uniform(-1, 1, (1, 1)), model.adversary.scale_action(w)], 1)
        model.replay_buffer.add(obs, obs, action, np.array([-2.0]), np.array([True]), [{"disturbance": w[0]}])
    x = th.as_tensor(rng.uniform(-1, 1, (32, 1)), dtype=th.float32)
    a = th.as_tensor(rng.uniform(-1, 1, (32, 1)), dtype=th.float32)
    model._rollout_learner = "user"
    model.train(gradient_steps=300, batch_size=16)
    np.testing.assert_allclose(model.critic.q1_forward(x, a).detach().numpy(), -1.64, atol=0.2)
    model._rollout_learner = "adversary"
    model.train(gradient_steps=300, batch_size=16)
    w_seen = th.full((32, 1), float(model.adversary.scale_action(w)[0, 0]))  # Q_w where the data is
    np.testing.assert_allclose(model.adversary_critic.q1_forward(x, w_seen).detach().numpy(), 1.64, atol=0.2)


# --- the adversary's bound ---------------------------------------------------------------------


def saturate(actor: th.nn.Module) -> None:
    """Scale the adversary's weights up so that its tanh output saturates."""
    with th.no_grad():
        for parameter in actor.parameters():
            parameter.mul_(1000.0)


def test_rarl_adversary_stays_in_the_disturbance_space() -> None:
    bound = 0.3
    requested: list[np.ndarray] = []

    class Record(BaseCallback):
        def _on_step(self) -> bool:
            requested.append(self.locals["actions"][:, 1:].copy())  # [u, w] in physical units
            return True

    model = RARL("MlpPolicy", linear_game(bound), n_user_steps=5, n_adversary_steps=5, seed=0, **TINY)
    saturate(model.adversary)
    model.learn(40, callback=Record())
    requested_w = np.concatenate(requested)
    assert np.all(np.abs(requested_w) <= bound + 1e-6)
    assert np.max(np.abs(requested_w)) > 0.9 * bound  # saturated, at the bound
    stored = model.replay_buffer.actions[:40, 0, 1:]
    assert np.all(np.abs(stored) <= 1.0)
    obs = np.random.default_rng(0).uniform(-50, 50, (100, 1)).astype(np.float32)
    assert np.all(np.abs(model.predict_disturbance(obs)) <= bound + 1e-6)


@pytest.mark.parametrize("cls", [PRMDP, NRMDP])
def test_ar_mdp_adversary_stays_in_the_action_space(cls: type) -> None:
    env = RecordActions(pendulum())
    model = cls("MlpPolicy", env, alpha=0.5, adversary_noise=0.5, seed=0, **TINY)
    saturate(model.adversary)
    model.learn(40)
    assert np.all(np.abs(np.stack(env.received)) <= 2.0 + 1e-6)
    obs = np.random.default_rng(0).uniform(-50, 50, (100, 3)).astype(np.float32)
    u_adv = model.predict_disturbance(obs)
    assert np.all(np.abs(u_adv) <= 2.0 + 1e-6) and np.max(np.abs(u_adv)) > 1.9
