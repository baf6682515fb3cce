"""A policy trained on a longer observation history flies beside the others on the same episodes.

The issue on robustness asks for an observation that lets the policy sense a persistent force; a longer
frame stack is one. The studies stack as many frames as the longest-sighted policy reads
(``make_env_for``) and give each policy its newest frames (``newest_frames``).
"""

from types import SimpleNamespace

import gymnasium as gym
import numpy as np
import pytest
from stable_baselines3 import TD3

import gym_quad_adv  # noqa: F401
from gym_quad_adv.vector_env import QuadTrackVecEnv
from sb3_robust.evaluation.policy_specs import parse_policies_on
from sb3_robust.evaluation.protocol import frames_read, make_env_for, newest_frames
from sb3_robust.evaluation.studies import env_factory, evaluate
from sb3_robust.evaluation.video import fly

pytestmark = pytest.mark.cpu_sensitive  # seeded numbers compared bit for bit across two code paths


def _untrained(frame_stack: int, seed: int) -> TD3:
    """A TD3 whose actor is its seeded initialisation: a deterministic policy of that many frames."""
    env = gym.make("QuadTrack-v0", frame_stack=frame_stack)
    return TD3("MlpPolicy", env, seed=seed, device="cpu", policy_kwargs={"net_arch": [16]})


def test_the_newest_frames_of_a_longer_stack_are_the_shorter_stack():
    rng = np.random.default_rng(0)
    actions = rng.uniform(-0.3, 0.3, size=(30, 4))
    long = gym.make("QuadTrack-v0", frame_stack=16, backend="numpy")
    short = gym.make("QuadTrack-v0", frame_stack=4, backend="numpy")
    obs_long, _ = long.reset(seed=3)
    obs_short, _ = short.reset(seed=3)
    assert obs_long.shape == (16 * 13,) and obs_short.shape == (4 * 13,)
    for action in actions:  # the reset frame pads both stacks, then each step shifts one frame in
        np.testing.assert_array_equal(obs_long[-52:], obs_short)
        obs_long, *_ = long.step(action)
        obs_short, *_ = short.step(action)
    vec_long, vec_short = QuadTrackVecEnv(3, frame_stack=16), QuadTrackVecEnv(3, frame_stack=4)
    vec_long.seed(5)
    vec_short.seed(5)
    o_long, o_short = vec_long.reset(), vec_short.reset()
    for action in actions[:10]:
        np.testing.assert_array_equal(o_long[:, -52:], o_short)
        o_long, *_ = vec_long.step(np.tile(action, (3, 1)))
        o_short, *_ = vec_short.step(np.tile(action, (3, 1)))


def test_a_policy_flies_the_same_episodes_beside_a_longer_sighted_one():
    four, sixteen = _untrained(4, seed=1), _untrained(16, seed=2)
    common = {"trajectories": ("traj1",), "n_episodes": 4, "bound": 0.1, "record": (), "progress": False}
    for backend in ("batched", "sequential"):
        both, _ = evaluate(
            {"four": [four], "sixteen": [sixteen]}, env_factory("QuadTrack-v0"), backend=backend, **common
        )
        alone, _ = evaluate({"four": [four]}, env_factory("QuadTrack-v0"), backend=backend, **common)
        stacked, _ = evaluate(
            {"sixteen": [sixteen]}, env_factory("QuadTrack-v0", frame_stack=16), backend=backend, **common
        )
        np.testing.assert_array_equal(both.loc[both.policy == "four", "cost"], alone["cost"])
        np.testing.assert_array_equal(both.loc[both.policy == "sixteen", "cost"], stacked["cost"])
    # the env is made again only when a policy reads more frames than it stacks
    env = make_env_for([four, None], env_factory("QuadTrack-v0"), "traj1", 0.1)
    assert env.observation_space.shape == (52,)
    env = make_env_for([four, sixteen], env_factory("QuadTrack-v0"), "traj1", 0.1)
    assert env.observation_space.shape == (208,) and frames_read(sixteen, env) == 16


def test_a_saved_longer_history_model_loads_from_its_spec(tmp_path):
    path = tmp_path / "sixteen.zip"
    _untrained(16, seed=2).save(path)
    policies = parse_policies_on("QuadTrack-v0", [f"long=td3:{path}", "controller"])
    assert policies["long"][0].observation_space.shape == (208,)
    frames = fly({"long": policies["long"][0], "controller": policies["controller"][0]}, steps=3)
    assert len(frames) == 4 and frames[0].shape == (360, 2 * 480, 3)  # filmed side by side


def test_a_history_that_is_not_whole_frames_or_too_short_is_named():
    env = gym.make("QuadTrack-v0")
    odd = SimpleNamespace(observation_space=gym.spaces.Box(-np.inf, np.inf, (20,), np.float32))
    with pytest.raises(ValueError, match="not a stack of QuadTrack-v0's 13-value frames"):
        frames_read(odd, env)
    with pytest.raises(ValueError, match="make the env with the frame_stack the policy was trained with"):
        newest_frames(_untrained(16, seed=0), np.zeros(52, dtype=np.float32))
