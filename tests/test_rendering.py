"""Rendering QuadTrack-v0 and recording videos of it."""

import gymnasium as gym
import numpy as np
import pytest

import gym_quad_adv  # noqa: F401
from gym_quad_adv.rendering import DRONE_COLOUR, QuadRenderer

HOVER = np.array([0, 0, 1, 0, 0, 0, 1, 0, 0, 0, 0, 0, 0], dtype=np.float64)


def _drone_pixels(frame: np.ndarray) -> np.ndarray:
    """(row, col) of the pixels drawn in the drone's arm colour."""
    target = np.array(DRONE_COLOUR) * 255
    close = np.abs(frame.astype(np.float64) - target).max(axis=-1) < 40
    return np.argwhere(close)


@pytest.mark.parametrize("backend", ["pybullet", "numpy"])
def test_render_returns_an_rgb_frame_that_changes_when_the_drone_moves(backend):
    env = gym.make("QuadTrack-v0", render_mode="rgb_array", backend=backend, render_size=(320, 240))
    env.reset(seed=0)
    first = env.render()
    assert first.shape == (240, 320, 3) and first.dtype == np.uint8
    for _ in range(20):
        env.step(np.full(4, 0.3))  # climb
    assert np.abs(env.render().astype(int) - first.astype(int)).sum() > 0
    env.close()


def test_the_drone_moves_the_right_way_on_screen():
    # looking along +y (azimuth -90, elevation 0), world +x is screen right and +z is screen up
    renderer = QuadRenderer(
        width=320, height=320, azimuth=-90, elevation=0, follow=False, camera_distance=1.0
    )
    pixels = {}
    for dx, dz in ((0.0, 0.0), (0.4, 0.0), (0.0, 0.4)):
        state = HOVER.copy()
        state[0] += dx
        state[2] += dz
        pixels[(dx, dz)] = _drone_pixels(renderer.render(state)).mean(axis=0)
    row0, col0 = pixels[(0.0, 0.0)]
    assert pixels[(0.4, 0.0)][1] > col0 + 20  # moved right
    assert abs(pixels[(0.4, 0.0)][0] - row0) < 10
    assert pixels[(0.0, 0.4)][0] < row0 - 20  # moved up (rows count down)


def test_render_mode_none_keeps_nothing_per_step():
    env = gym.make("QuadTrack-v0")
    env.reset(seed=0)
    for _ in range(5):
        env.step(np.zeros(4))
    assert env.unwrapped._flown is None and env.unwrapped._renderer is None


def test_human_mode_without_a_display_names_rgb_array(monkeypatch):
    monkeypatch.delenv("DISPLAY", raising=False)
    monkeypatch.delenv("WAYLAND_DISPLAY", raising=False)
    env = gym.make("QuadTrack-v0", render_mode="human")
    env.reset(seed=0)
    with pytest.raises(RuntimeError, match="rgb_array"):
        env.render()
    with pytest.raises(ValueError, match="render_mode"):
        gym.make("QuadTrack-v0", render_mode="video")


def test_record_video_writes_an_mp4_with_the_expected_frames(tmp_path):
    import imageio.v2 as imageio
    from stable_baselines3 import TD3

    from sb3_robust import record_video

    run = tmp_path / "logs" / "td3" / "QuadTrack-v0_1"
    run.mkdir(parents=True)
    TD3(
        "MlpPolicy", gym.make("QuadTrack-v0"), learning_starts=20, policy_kwargs={"net_arch": [8]}, seed=0
    ).learn(40).save(run / "QuadTrack-v0.zip")
    argv = ["--algo", "td3", "-f", str(tmp_path / "logs"), "-n", "6", "--bound", "0"]
    assert record_video.main(argv) == 0
    video = run / "videos" / "td3-QuadTrack-v0-step-0-to-step-6.mp4"
    reader = imageio.get_reader(video)
    frames = [frame for frame in reader]
    assert len(frames) == 7  # the start and one per step (0.125 s: too short for the policy to fail)
    assert frames[0].ndim == 3 and frames[0].shape[2] == 3
    assert record_video.main(["--algo", "td3", "-f", str(tmp_path / "nothing")]) == 2


def test_video_of_two_policies_is_side_by_side(tmp_path):
    import imageio.v2 as imageio

    from gym_quad_adv.controllers import CascadedController
    from sb3_robust.evaluation.video import fly, write_video

    frames = fly({"a": CascadedController(), "b": CascadedController()}, steps=8, every=4)
    assert len(frames) == 3  # the start, steps 4 and 8
    assert frames[0].shape == (360, 960, 3)
    # the same episode for both: the two halves are the same picture but for the label
    left, right = frames[-1][60:, :480].astype(int), frames[-1][60:, 480:].astype(int)
    assert np.abs(left - right).mean() < 1.0
    path = write_video(frames, tmp_path / "fly.gif", fps=12)
    assert len(imageio.mimread(path)) == 3


def test_benchmark_video_writes_the_flight_animation(tmp_path):
    import imageio.v2 as imageio

    from sb3_robust import benchmark

    argv = ["controller", "zero", "--episodes", "2", "--trajectories", "traj1", "--out", str(tmp_path)]
    assert benchmark.main([*argv, "--video", "0.5", "--no-progress"]) == 0
    frames = imageio.mimread(tmp_path / "protocol" / "flight_traj1.gif")
    assert len(frames) == 5  # the start and every 6th of 24 steps
    assert frames[0].shape[1] == 640  # two policies side by side
