"""The disturbance channel's contract, on LinearGame-v0 (its simplest host)."""

import gymnasium as gym
import numpy as np
import pytest
from stable_baselines3.common.env_util import make_vec_env
from stable_baselines3.common.vec_env import DummyVecEnv, SubprocVecEnv, VecNormalize

import gym_quad_adv  # noqa: F401
from gym_quad_adv.checks import all_finite
from gym_quad_adv.disturbances import DisturbanceModel, make_disturbance
from gym_quad_adv.wrappers import DisturbanceChannel

pytestmark = (
    pytest.mark.cpu_sensitive
)  # seeded or stored numbers: make test runs these under another CPU's kernels too


def test_u_alone_takes_w_from_the_model_and_it_is_seeded():
    env = gym.make("LinearGame-v0", disturbance="uniform", disturbance_bound=0.5)
    draws = []
    for _ in range(2):
        env.reset(seed=3)
        draws.append([env.step(np.array([0.0]))[4]["disturbance"][0] for _ in range(5)])
    assert draws[0] == draws[1]
    assert all(abs(w) <= 0.5 for w in draws[0]) and len(set(draws[0])) == 5


def test_adversary_w_is_clipped_to_the_space():
    env = gym.make("LinearGame-v0", disturbance_bound=0.2)
    env.reset(seed=0)
    info = env.step(np.array([0.0, 5.0]))[4]
    np.testing.assert_allclose(info["disturbance"], [0.2])
    assert info["disturbance_source"] == "adversary"


def test_clipping_is_per_component_and_covers_replayed_sequences():
    env = gym.make("QuadTrack-v0", disturbance_bound=0.2)
    env.reset(seed=0)
    bound = float(np.float32(0.2))  # the space's float32 bound
    info = env.step(np.array([0.0, 0.0, 0.0, 0.0, 0.5, -0.05, -0.9]))[4]
    np.testing.assert_array_equal(info["disturbance"], [bound, -0.05, -bound])
    info = env.step(np.array([0.0, 0.0, 0.0, 0.0, 0.1, -0.05, 0.2]))[4]  # inside: passed through as is
    np.testing.assert_array_equal(info["disturbance"], [0.1, -0.05, 0.2])

    line = gym.make("LinearGame-v0", disturbance_bound=0.2)
    line.reset(seed=0, options={"disturbance_sequence": np.array([[0.5], [-0.7], [0.1]])})
    got = [line.step(np.array([0.0]))[4]["disturbance"][0] for _ in range(3)]
    np.testing.assert_allclose(got, [0.2, -0.2, 0.1])


def test_model_draws_stay_in_the_float32_space():
    # float32(0.7) rounds below 0.7, so the uniform model's draws are clipped to the space after all
    env = gym.make("QuadTrack-v0", disturbance="uniform", disturbance_bound=0.7)
    env.reset(seed=0)
    high = env.get_wrapper_attr("disturbance_space").high
    assert float(high[0]) < 0.7
    draws = []
    for _ in range(300):
        _, _, terminated, truncated, info = env.step(np.zeros(4))
        draws.append(info["disturbance"])
        if terminated or truncated:
            env.reset()
    assert np.abs(draws).max() <= high[0]
    assert np.abs(draws).max() > 0.69  # the draws reach the bound: a real check, not a loose box


class _FusedWithoutInfo(gym.Env):
    """An env with the fused entry point whose info does not report the force."""

    observation_space = gym.spaces.Box(-1.0, 1.0, (1,))
    action_space = gym.spaces.Box(-1.0, 1.0, (1,))
    disturbance_dim = 1

    def reset(self, *, seed=None, options=None):
        return np.zeros(1, dtype=np.float32), {}

    def set_disturbance(self, w):
        self.w = w

    def step(self, action):
        return np.zeros(1, dtype=np.float32), 0.0, False, False, {}

    def step_with_disturbance(self, u, w):
        self.w = w
        return self.step(u)


def test_the_channel_reports_w_for_a_fused_env_that_does_not():
    env = DisturbanceChannel(_FusedWithoutInfo(), disturbance_bound=0.5)
    assert env._fused_step is not None
    env.reset(seed=0)
    info = env.step(np.array([0.0, 0.3]))[4]
    np.testing.assert_allclose(info["disturbance"], [0.3])
    assert info["disturbance_source"] == "adversary" and env.unwrapped.w == pytest.approx([0.3])


class _Overshoot(DisturbanceModel):
    """A model that draws outside its own bound (and does not claim otherwise)."""

    def _draw(self, rng):
        return np.full(self.dim, 3.0 * self.bound)


def test_a_models_draws_are_clipped_unless_it_declares_them_inside():
    assert not DisturbanceModel.draws_inside_bound and not _Overshoot.draws_inside_bound
    env = gym.make("LinearGame-v0", disturbance=_Overshoot(dim=1, bound=0.2), disturbance_bound=0.2)
    env.reset(seed=0)
    np.testing.assert_allclose(env.step(np.array([0.0]))[4]["disturbance"], [np.float32(0.2)])


@pytest.mark.parametrize("action", [np.array([np.nan]), np.array([0.0, np.inf]), np.zeros(3)])
def test_bad_actions_raise_a_clear_error(action):
    env = gym.make("LinearGame-v0")
    env.reset(seed=0)
    with pytest.raises(ValueError, match=r"NaN|shape"):
        env.step(action)


def test_sequence_option_replays_the_given_disturbances():
    env = gym.make("LinearGame-v0", disturbance="uniform")
    env.reset(seed=0, options={"disturbance_sequence": np.array([[0.1], [-0.3]])})
    got = [env.step(np.array([0.0]))[4]["disturbance"][0] for _ in range(3)]
    np.testing.assert_allclose(got, [0.1, -0.3, 0.0])


def test_an_env_without_a_hook_gets_an_error_that_names_the_contract():
    with pytest.raises(ValueError, match="external-input hook"):
        DisturbanceChannel(gym.make("Pendulum-v1"))


def test_a_given_hook_serves_an_env_without_set_disturbance():
    # the channel directly around the env, the case where it looks for the fused entry point
    applied = []
    env = DisturbanceChannel(gym.make("Pendulum-v1").unwrapped, hook=applied.append, disturbance_dim=1)
    assert env._fused_step is None
    env.reset(seed=0)
    info = env.step(np.array([0.0, 0.05]))[4]
    np.testing.assert_allclose(info["disturbance"], [0.05])
    np.testing.assert_allclose(applied, [[0.05]])


def test_a_given_hook_replaces_the_envs_fused_step():
    applied = []
    env = DisturbanceChannel(_FusedWithoutInfo(), disturbance_bound=0.5, hook=applied.append)
    assert env._fused_step is None
    env.reset(seed=0)
    env.step(np.array([0.0, 0.3]))
    np.testing.assert_allclose(applied, [[0.3]])
    assert not hasattr(env.unwrapped, "w")  # neither set_disturbance nor step_with_disturbance ran


@pytest.mark.parametrize("vec_env_cls", [DummyVecEnv, SubprocVecEnv])
def test_contract_holds_through_vec_envs(vec_env_cls):
    venv = make_vec_env("gym_quad_adv:LinearGame-v0", n_envs=2, seed=0, vec_env_cls=vec_env_cls)
    venv = VecNormalize(venv)
    try:
        assert venv.get_attr("disturbance_space")[0].shape == (1,)
        venv.reset()
        _, _, _, infos = venv.step(np.array([[0.0, 0.3], [0.0, -0.7]]))
        np.testing.assert_allclose([i["disturbance"][0] for i in infos], [0.3, -0.7])
    finally:
        venv.close()


@pytest.mark.parametrize(
    ("name", "kwargs"),
    [
        ("none", {}),
        ("uniform", {}),
        ("constant", {}),
        ("gusts", {"mean_hold_steps": 3}),
        ("sinusoid", {"frequency": 2.0}),
    ],
)
def test_models_stay_in_bound_and_batch(name, kwargs):
    model = make_disturbance(name, dim=3, bound=0.2, **kwargs)
    rng = np.random.default_rng(0)
    model.reset(rng, batch_shape=(7,))
    w = np.stack([model.sample(rng) for _ in range(50)])
    assert w.shape == (50, 7, 3)
    assert np.all(np.abs(w) <= 0.2 + 1e-12)


def test_constant_and_sinusoid_follow_their_formulas():
    rng = np.random.default_rng(1)
    const = make_disturbance("constant", dim=2, bound=0.1)
    const.reset(rng)
    first = const.sample(rng)
    np.testing.assert_array_equal(const.sample(rng), first)
    sine = make_disturbance("sinusoid", dim=1, bound=0.2, frequency=1.0, phase=0.0, dt=0.125)
    sine.reset(rng)
    got = [sine.sample(rng)[0] for _ in range(3)]
    np.testing.assert_allclose(got, 0.2 * np.sin(2 * np.pi * np.array([0, 0.125, 0.25])))


@pytest.mark.parametrize(("name", "bound"), [("uniform", -0.1), ("tornado", 0.1)])
def test_bad_models_are_rejected(name, bound):
    with pytest.raises(ValueError):
        make_disturbance(name, bound=bound)


def test_all_finite_checks_every_value_even_when_the_sum_overflows():
    assert all_finite([0.1, -2.0, 3.0]) and all_finite([])
    assert all_finite([1e308, 1e308])  # the sum overflows to inf; each value is finite
    for bad in (
        [float("nan")],
        [1.0, float("inf")],
        [float("inf"), float("-inf")],
        [1e308, 1e308, float("nan")],
    ):
        assert not all_finite(bad)
