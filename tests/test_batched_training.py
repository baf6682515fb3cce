"""Training on the batched env: QuadTrackVecEnv through make_vec_env and rl-zoo3's yml keys.

The batched env must give the learner what single envs give it. With one drone on the numpy backend,
SB3's ``make_vec_env`` with ``vec_env_cls=QuadTrackVecEnv.from_env_fns`` and its default ``DummyVecEnv``
produce the same replay data and the same parameters bit for bit (the same functions compute the
physics, the cost and the reward on arrays of one), so any difference would be a bug, not rounding.
"""

from __future__ import annotations

import gymnasium as gym
import numpy as np
import pytest
import torch as th
from stable_baselines3 import TD3
from stable_baselines3.common.env_util import make_vec_env
from stable_baselines3.common.vec_env import DummyVecEnv, VecMonitor

import gym_quad_adv  # noqa: F401  (registers QuadTrack-v0)
from gym_quad_adv.training import DisturbanceRamp, FlightReward, VecFlightReward
from gym_quad_adv.vector_env import QuadTrackVecEnv
from sb3_robust import RDDPG
from sb3_robust.zoo.registry import check_batching

pytestmark = pytest.mark.cpu_sensitive
SHAPING = dict(bonus=0.5, cost_scale=2.0, position_weight=1.0, shape="exp")


def _env(batched: bool, n_envs: int = 1, backend: str = "numpy", **kwargs):
    return make_vec_env(
        "QuadTrack-v0",
        n_envs=n_envs,
        seed=3,
        env_kwargs=dict(max_position_error=1.0, backend=backend, **kwargs),
        wrapper_class=FlightReward,
        wrapper_kwargs=SHAPING,
        vec_env_cls=QuadTrackVecEnv.from_env_fns if batched else None,
    )


def _train(batched: bool, algo: type, steps: int = 1200, backend: str = "numpy"):
    th.set_num_threads(1)
    extra = {"eta": 5.0} if algo is RDDPG else {}
    model = algo(
        "MlpPolicy",
        _env(batched, backend=backend),
        learning_starts=200,
        train_freq=10,
        gradient_steps=1,
        batch_size=64,
        buffer_size=steps,
        seed=3,
        policy_kwargs={"net_arch": [16, 16]},
        **extra,
    )
    return model.learn(steps)


@pytest.mark.parametrize("algo", [TD3, RDDPG])
def test_one_batched_drone_trains_as_one_numpy_env_parameter_for_parameter(algo):
    single, batched = _train(False, algo), _train(True, algo)  # each seeds the global generators itself
    assert isinstance(batched.env, VecFlightReward) and isinstance(single.env, DummyVecEnv)
    assert single._n_updates == batched._n_updates == 100  # (1200 - 200) / 10 train() calls
    for name in ("observations", "next_observations", "actions", "rewards", "dones", "timeouts"):
        np.testing.assert_array_equal(
            getattr(batched.replay_buffer, name), getattr(single.replay_buffer, name)
        )
    assert single.replay_buffer.dones.sum() > 5  # several episodes ended, so the resets were compared too
    for (name, a), b in zip(
        single.policy.state_dict().items(), batched.policy.state_dict().values(), strict=True
    ):
        assert th.equal(a, b), name


def test_batched_warm_up_data_agree_with_pybullet_training_to_the_backends_tolerance():
    """The random warm-up actions are the same, so the stored flights differ only by the backend: within
    the 1e-6 (state) of tests/test_backends.py, as float32 observations (a few 1e-6 after the frames'
    rounding)."""
    single = _train(False, TD3, steps=150, backend="pybullet")
    batched = _train(True, TD3, steps=150)
    rows = slice(0, 150)
    np.testing.assert_allclose(
        batched.replay_buffer.observations[rows], single.replay_buffer.observations[rows], atol=2e-5
    )
    np.testing.assert_allclose(
        batched.replay_buffer.rewards[rows], single.replay_buffer.rewards[rows], atol=2e-5
    )
    np.testing.assert_array_equal(batched.replay_buffer.dones[rows], single.replay_buffer.dones[rows])


def test_the_batched_flight_reward_is_each_drone_s_single_env_reward():
    n, steps = 3, 40
    venv = _env(True, n_envs=n, trajectory="traj1")
    singles = [
        FlightReward(
            gym.make("QuadTrack-v0", max_position_error=1.0, backend="numpy", trajectory="traj1"), **SHAPING
        )
        for _ in range(n)
    ]
    venv.reset()
    for i, env in enumerate(singles):
        env.reset(seed=3 + i)
    actions = np.random.default_rng(0).uniform(-0.05, 0.05, size=(steps, n, 4))
    for t in range(steps):
        _, rewards, dones, _ = venv.step(actions[t])
        assert not dones.any()
        for i, env in enumerate(singles):
            assert rewards[i] == pytest.approx(env.step(actions[t, i])[1], rel=1e-6)


def test_from_env_fns_rebuilds_the_monitor_and_the_episode_length(tmp_path):
    venv = make_vec_env(
        "QuadTrack-v0",
        n_envs=4,
        seed=0,
        monitor_dir=str(tmp_path),
        env_kwargs={"trajectory": "hover"},
        vec_env_cls=QuadTrackVecEnv.from_env_fns,
    )
    assert isinstance(venv, VecMonitor) and venv.num_envs == 4
    assert venv.unwrapped.episode_steps == 480
    short = make_vec_env(
        "QuadTrack-v0", n_envs=2, env_kwargs={"episode_steps": 5}, vec_env_cls=QuadTrackVecEnv.from_env_fns
    )
    short.reset()
    for _ in range(5):
        *_, dones, infos = short.step(np.zeros((2, 4)))
    assert dones.all() and all("episode" in info for info in infos)  # VecMonitor's episode record
    assert (tmp_path / "0.monitor.csv").is_file()


def test_batching_refuses_what_it_cannot_batch():
    with pytest.raises(ValueError, match=r"DisturbanceRamp.*drop the wrapper"):
        make_vec_env(
            "QuadTrack-v0", n_envs=2, wrapper_class=DisturbanceRamp, vec_env_cls=QuadTrackVecEnv.from_env_fns
        )
    with pytest.raises(ValueError, match=r"LinearGame-v0 has no batched form.*single envs"):
        make_vec_env("LinearGame-v0", n_envs=2, vec_env_cls=QuadTrackVecEnv.from_env_fns)
    with pytest.raises(ValueError, match="needs a QuadTrackVecEnv"):
        VecFlightReward(DummyVecEnv([lambda: gym.make("QuadTrack-v0")]))


@pytest.mark.parametrize(
    ("hyperparams", "message"),
    [
        ({"n_envs": 0}, r"n_envs=0 must be a whole number >= 1"),
        ({"n_envs": 2.5}, r"n_envs=2.5 must be"),
        ({"n_envs": 4, "train_freq": [1, "episode"]}, r"counts episodes.*use n_envs=1"),
        ({"n_envs": 100, "train_freq": 10, "n_timesteps": 500}, r"trains every 1000 env steps.*never train"),
    ],
)
def test_batching_rejects_sizes_that_cannot_train(hyperparams, message):
    with pytest.raises(ValueError, match=message):
        check_batching(hyperparams)
    check_batching({"n_envs": 10, "train_freq": 1, "n_timesteps": 3e5})  # the recipe's: no error
