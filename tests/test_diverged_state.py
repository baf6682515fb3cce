"""A diverged simulation is a crash: the episode ends as a failure charged the penalty alone, and the
observation stays finite, in the single env and the batched one (a policy's NaN would follow otherwise)."""

from __future__ import annotations

import numpy as np
import pytest

import gym_quad_adv
from gym_quad_adv.cost import PAPER_COST
from gym_quad_adv.physics.base import BODY_RATES, DIVERGED, QUATERNION, diverged
from gym_quad_adv.vector_env import QuadTrackVecEnv

HOVER = np.zeros(4)  # mid-range commands: no blow-up of their own


def test_diverged_rows_are_found_and_held_finite() -> None:
    state = np.zeros((3, 13))
    state[:, QUATERNION] = (1, 0, 0, 0)
    state[1, BODY_RATES] = (1e39, 0, 0)  # beyond float32
    state[2, QUATERNION] = np.nan
    lost, held = diverged(state)
    assert lost.tolist() == [False, True, True]
    assert np.all(np.isfinite(held.astype(np.float32)))
    assert held[1, 10] == DIVERGED and held[2, QUATERNION].tolist() == [1, 0, 0, 0]
    assert np.array_equal(held[0], state[0])  # a flying row is left as it is


@pytest.mark.parametrize("blow_up", [np.nan, 1e39])
def test_the_single_env_ends_a_diverged_step_as_a_crash(blow_up: float) -> None:
    env = gym_quad_adv.make_quad_track().unwrapped
    env.reset(seed=0)
    blown = env.backend.state_list()
    blown[10] = blow_up  # the integrator has blown up during this step (a roll rate beyond any flight)
    env.backend.step = lambda rpm, w: None
    env.backend.state_list = lambda: list(blown)
    obs, reward, terminated, _, info = env.step(HOVER)
    assert terminated and info["failure"]
    assert np.all(np.isfinite(obs)) and reward == -PAPER_COST.zeta == -info["cost_user"]


@pytest.mark.parametrize("blow_up", [np.nan, 1e39])
def test_the_batched_env_ends_a_diverged_slot_as_a_crash_and_starts_it_again(blow_up: float) -> None:
    env = QuadTrackVecEnv(num_envs=2, seed=0)
    env.reset()
    step = env.backend.step

    def blown(rpm: np.ndarray, w: np.ndarray) -> None:
        step(rpm, w)
        env.backend._state[1, BODY_RATES] = blow_up

    env.backend.step = blown
    obs, rewards, dones, infos = env.step(np.zeros((2, 4)))
    assert dones.tolist() == [False, True]
    assert rewards[1] == -PAPER_COST.zeta and rewards[0] > -PAPER_COST.zeta
    assert np.all(np.isfinite(obs)) and np.all(np.isfinite(infos[1]["terminal_observation"]))
