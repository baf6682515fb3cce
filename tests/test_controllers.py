"""The cascaded controller: SB3's predict interface, batching, and tracking quality on QuadTrack-v0."""

import gymnasium as gym
import numpy as np
import pytest

import gym_quad_adv  # noqa: F401
from gym_quad_adv.controllers import CascadedController

pytestmark = (
    pytest.mark.cpu_sensitive
)  # seeded or stored numbers: make test runs these under another CPU's kernels too


def _episode(trajectory, disturbance="none", bound=0.1, seed=0):
    env = gym.make("QuadTrack-v0", trajectory=trajectory, disturbance=disturbance, disturbance_bound=bound)
    controller = CascadedController()
    obs, _ = env.reset(seed=seed)
    total, errors, done = 0.0, [], False
    while not done:
        action, state = controller.predict(obs)
        assert state is None and action.shape == (4,) and np.all(np.abs(action) <= 1)
        obs, reward, terminated, truncated, info = env.step(action)
        total -= reward
        errors.append(np.linalg.norm(info["target_position"] - info["position"]))
        done = terminated or truncated
    env.close()
    return total, np.array(errors), terminated


def test_predict_accepts_single_and_batched_observations():
    controller = CascadedController()
    env = gym.make("QuadTrack-v0")
    observations = np.stack([env.reset(seed=s)[0] for s in range(5)])
    env.close()
    batched, state = controller.predict(
        observations, state=None, episode_start=np.ones(5), deterministic=True
    )
    assert batched.shape == (5, 4) and batched.dtype == np.float32 and state is None
    for row, obs in zip(batched, observations, strict=True):
        np.testing.assert_allclose(controller.predict(obs)[0], row, rtol=1e-6, atol=1e-7)
    # only the newest frame counts: a single 13-vector gives the same action
    np.testing.assert_allclose(controller.predict(observations[0, -13:])[0], batched[0], rtol=1e-6, atol=1e-7)


def test_at_the_target_it_commands_hover():
    hover_state = np.r_[np.zeros(6), [1.0, 0.0, 0.0, 0.0], np.zeros(3)]
    np.testing.assert_allclose(CascadedController().predict(hover_state)[0], 0.0, atol=1e-6)


@pytest.mark.parametrize("obs", [np.zeros(12), np.zeros((2, 3, 13)), np.full(52, np.nan)])
def test_bad_observations_raise(obs):
    with pytest.raises(ValueError):
        CascadedController().predict(obs)


def test_it_tracks_traj1_nominally():
    total, errors, failed = _episode("traj1")
    assert not failed and len(errors) == 480
    assert total < 25.0  # measured about 12 (seed 0); the start is perturbed by up to 0.2 m
    assert errors[96:].max() < 0.05  # after 2 s it stays within 5 cm


def test_it_survives_the_papers_random_forces():
    for trajectory in ("traj1", "traj2"):
        total, errors, failed = _episode(trajectory, "uniform", 0.2, seed=1)
        assert not failed
        assert total < 200.0  # measured about 105
        assert errors[96:].mean() < 0.1
