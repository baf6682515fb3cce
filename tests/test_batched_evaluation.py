"""The batched rollout backend gives the sequential backend's per-episode costs (issue: performance)."""

import warnings

import gymnasium as gym
import numpy as np
import pytest

import gym_quad_adv  # noqa: F401
from sb3_robust.evaluation import draw_scenarios, rollout

pytestmark = (
    pytest.mark.cpu_sensitive
)  # seeded or stored numbers: make test runs these under another CPU's kernels too


def hover_pd(obs: np.ndarray) -> np.ndarray:
    """A crude deterministic policy: thrust on the altitude error, damping on the body rates."""
    frame = np.asarray(obs)[..., -13:]
    e_z, e_vz = frame[..., 2], frame[..., 5]
    collective = np.clip(0.5 * e_z + 0.2 * e_vz, -0.5, 0.5)[..., None]
    rates = frame[..., 10:13]
    mix = np.ones(4) * collective - 0.01 * rates[..., :1]
    return np.clip(mix, -1, 1)


@pytest.mark.parametrize("trajectory", ["traj1", "traj2"])
def test_batched_costs_equal_sequential_costs_on_the_numpy_backend(trajectory):
    scenarios = draw_scenarios(6, horizon=120, bound=0.2, seed=4)
    env = gym.make(
        "QuadTrack-v0", trajectory=trajectory, episode_steps=120, backend="numpy", disturbance_bound=0.2
    )
    sequential = rollout(hover_pd, env, scenarios, record=[0, 5])
    batched = rollout(hover_pd, env, scenarios, record=[0, 5], backend="batched")
    np.testing.assert_allclose(batched.cost, sequential.cost, rtol=1e-9)
    np.testing.assert_array_equal(batched.failed, sequential.failed)
    np.testing.assert_array_equal(batched.length, sequential.length)
    for i in (0, 5):
        np.testing.assert_allclose(batched.records[i].costs, sequential.records[i].costs, rtol=1e-9)
        np.testing.assert_allclose(batched.records[i].disturbances, sequential.records[i].disturbances)
        np.testing.assert_allclose(
            batched.records[i].observations, sequential.records[i].observations, atol=1e-5
        )
    # the position error per step: ||p_target - p|| from the sequential infos, sqrt(c_p / alpha) batched
    assert batched.error.shape == sequential.error.shape == (6, 120)
    np.testing.assert_array_equal(np.isnan(batched.error), np.isnan(sequential.error))
    np.testing.assert_allclose(batched.error, sequential.error, rtol=1e-7, equal_nan=True)
    for i in range(6):
        assert np.isnan(batched.error[i, batched.length[i] :]).all()
        assert not np.isnan(batched.error[i, : batched.length[i]]).any()


def test_batched_splits_into_batches_with_the_same_result():
    from sb3_robust.evaluation.batched import batched_rollout

    scenarios = draw_scenarios(5, horizon=40, bound=0.2, seed=1)
    env = gym.make("QuadTrack-v0", trajectory="traj1", episode_steps=40, disturbance_bound=0.2)
    whole = batched_rollout(hover_pd, env, scenarios, None, (), None, False)
    split = batched_rollout(hover_pd, env, scenarios, None, (), None, False, batch_size=2)
    np.testing.assert_allclose(split.cost, whole.cost)


def test_batched_backend_needs_quadtrack():
    scenarios = draw_scenarios(2, horizon=10, dim=1, bound=0.5, seed=0)
    env = gym.make("LinearGame-v0", disturbance_bound=1.0)
    with pytest.raises(ValueError, match="sequential"):
        rollout(lambda obs: -obs, env, scenarios, backend="batched")


def test_ended_episodes_do_not_stop_the_batch():
    """Episodes that fail early keep stepping with the batch: their drones get a zero command, so a
    policy that is undefined there (NaN) or a failed drone it would spin up cannot stop the others."""

    def flip_some(obs: np.ndarray) -> np.ndarray:
        obs = np.asarray(obs)
        action = hover_pd(obs)
        action[::2] = [1.0, -1.0, -1.0, 1.0]  # even slots: full roll torque, they fail within steps
        # undefined once the drone has rolled past 120 degrees (q_w < 0.5): only after its failure at 90
        action[obs[:, -13 + 6] < 0.5] = np.nan
        return action

    scenarios = draw_scenarios(4, horizon=120, bound=0.2, seed=1)
    env = gym.make(
        "QuadTrack-v0", trajectory="traj1", episode_steps=120, backend="numpy", disturbance_bound=0.2
    )
    with warnings.catch_warnings():
        warnings.simplefilter("error", RuntimeWarning)  # no overflow from the ended drones either
        result = rollout(flip_some, env, scenarios, backend="batched")
    assert result.failed[::2].all() and (result.length[::2] < 120).all()
    assert not result.failed[1::2].any() and (result.length[1::2] == 120).all()
    assert np.isfinite(result.cost).all()
