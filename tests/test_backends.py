"""The vectorized numpy backend and QuadTrackVecEnv against the pybullet backend and the single env."""

import gymnasium as gym
import numpy as np
import pytest

import gym_quad_adv  # noqa: F401
from gym_quad_adv.crazyflie import HOVER_RPM, MAX_RPM
from gym_quad_adv.physics import make_backend, make_state, reference_substep
from gym_quad_adv.physics.numpy_backend import fused_substeps
from gym_quad_adv.vector_env import QuadTrackVecEnv

pytestmark = (
    pytest.mark.cpu_sensitive
)  # seeded or stored numbers: make test runs these under another CPU's kernels too


@pytest.mark.parametrize("drag", [True, False])
def test_fused_substeps_equal_the_reference_substep(drag):
    rng = np.random.default_rng(0)
    n = 32
    state = make_state(
        rng.normal(size=(n, 3)), rng.normal(size=(n, 3)), rng.normal(size=(n, 4)), 3 * rng.normal(size=(n, 3))
    )
    rpm = rng.uniform(0, MAX_RPM, size=(n, 4))
    w = rng.uniform(-0.2, 0.2, size=(n, 3))
    expected = state
    for _ in range(5):
        expected = reference_substep(expected, rpm, w, 1 / 240, drag=drag)
    np.testing.assert_allclose(fused_substeps(state, rpm, w, 5, 1 / 240, drag=drag), expected, atol=1e-12)


def test_numpy_and_pybullet_backends_agree_over_two_seconds_of_random_actions():
    """Tolerance 1 cm in position: what a tracking cost can resolve (alpha ||e_p||^2 changes by < 0.01)."""
    rng = np.random.default_rng(1)
    pybullet, numpy_backend = make_backend("pybullet"), make_backend("numpy")
    start = make_state([0.0, 0.0, 1.0], [0.1, -0.2, 0.0], [1.0, 0.02, -0.01, 0.0], [0.1, 0.0, -0.1])
    pybullet.reset(start)
    numpy_backend.reset(start)
    worst = 0.0
    for _ in range(96):  # 2 s at 48 Hz
        rpm = HOVER_RPM * (1 + 0.05 * rng.standard_normal(4))
        w = rng.uniform(-0.2, 0.2, 3)
        pybullet.step(rpm, w)
        numpy_backend.step(rpm, w)
        worst = max(worst, float(np.max(np.abs(pybullet.state[:3] - numpy_backend.state[:3]))))
    pybullet.close()
    assert worst < 0.01
    np.testing.assert_allclose(numpy_backend.state, pybullet.state, atol=1e-6)


def test_a_batch_equals_its_drones_stepped_one_by_one():
    rng = np.random.default_rng(2)
    n = 5
    batch = make_backend("numpy", num_drones=n)
    states = make_state(rng.normal(size=(n, 3)), rng.normal(size=(n, 3)), [1.0, 0, 0, 0], [0.0, 0, 0])
    batch.reset(states)
    rpm = rng.uniform(0.9, 1.1, size=(n, 4)) * HOVER_RPM
    w = rng.uniform(-0.1, 0.1, size=(n, 3))
    batch.step(rpm, w)
    for i in range(n):
        single = make_backend("numpy")
        single.reset(states[i])
        single.step(rpm[i], w[i])
        np.testing.assert_allclose(batch.state[i], single.state, atol=1e-14)


def test_vec_env_equals_sequential_single_envs_with_the_same_seeds_and_disturbances():
    n, steps = 4, 60
    rng = np.random.default_rng(3)
    sequences = rng.uniform(-0.2, 0.2, size=(n, steps, 3))
    actions = rng.uniform(-0.1, 0.1, size=(steps, n, 4))
    venv = QuadTrackVecEnv(n, trajectory="traj1", disturbance="uniform", disturbance_bound=0.2, seed=10)
    venv.set_options([{"disturbance_sequence": sequences[i]} for i in range(n)])
    obs = [venv.reset()]
    rewards, dones = [], []
    for t in range(steps):
        o, r, d, _ = venv.step(actions[t])
        obs.append(o), rewards.append(r), dones.append(d)
    for i in range(n):
        env = gym.make(
            "QuadTrack-v0", trajectory="traj1", backend="numpy", disturbance="uniform", disturbance_bound=0.2
        )
        o, _ = env.reset(seed=10 + i, options={"disturbance_sequence": sequences[i]})
        np.testing.assert_allclose(obs[0][i], o, atol=1e-6)
        for t in range(steps):
            o, r, terminated, truncated, info = env.step(actions[t, i])
            np.testing.assert_allclose(info["disturbance"], sequences[i, t])
            assert rewards[t][i] == pytest.approx(r, rel=1e-6)
            assert dones[t][i] == (terminated or truncated)
            if dones[t][i]:
                break
            np.testing.assert_allclose(obs[t + 1][i], o, atol=1e-5)
        env.close()


def test_vec_env_offers_the_channel_and_auto_resets():
    venv = QuadTrackVecEnv(3, trajectory="hover", episode_steps=5, disturbance_bound=0.1, seed=0)
    assert venv.get_attr("disturbance_space")[0].high.tolist() == pytest.approx([0.1] * 3)
    venv.reset()
    joint = np.concatenate([np.zeros((3, 4)), np.array([[0.05, 0, 0], [0, 1.0, 0], [0, 0, -1.0]])], axis=1)
    infos = None
    for _ in range(5):
        obs, _, dones, infos = venv.step(joint)
    np.testing.assert_allclose([i["disturbance"] for i in infos], [[0.05, 0, 0], [0, 0.1, 0], [0, 0, -0.1]])
    assert dones.all() and all(i["TimeLimit.truncated"] for i in infos)
    assert all("terminal_observation" in i for i in infos)
    assert not np.allclose(obs, np.stack([i["terminal_observation"] for i in infos]))  # fresh episodes


@pytest.mark.parametrize("actions", [np.zeros((2, 5)), np.full((2, 4), np.nan)])
def test_vec_env_rejects_bad_actions(actions):
    venv = QuadTrackVecEnv(2, seed=0)
    venv.reset()
    with pytest.raises(ValueError, match=r"shape|NaN"):
        venv.step(actions)


def test_vec_env_rejects_another_backend():
    with pytest.raises(ValueError, match="numpy backend"):
        QuadTrackVecEnv(2, backend="pybullet")


def test_pybullet_body_rates_are_the_world_rates_rotated_by_scipy() -> None:
    """The quaternion formulas of reset() and state (omega = R omega_b and back) against scipy's R."""
    import pybullet
    from scipy.spatial.transform import Rotation

    backend = make_backend("pybullet")
    rng = np.random.default_rng(7)
    for _ in range(5):
        q = rng.normal(size=4)
        q /= np.linalg.norm(q)  # (w, x, y, z)
        body_rates = rng.normal(size=3)
        backend.reset(np.r_[0.0, 0.0, 1.0, 0.0, 0.0, 0.0, q, body_rates])
        world = np.array(pybullet.getBaseVelocity(backend.body_id, backend.client_id)[1])
        expected = Rotation.from_quat([q[1], q[2], q[3], q[0]]).apply(body_rates)
        np.testing.assert_allclose(world, expected, atol=1e-12)
        np.testing.assert_allclose(backend.state[10:], body_rates, atol=1e-12)
    backend.close()


def test_vec_env_without_auto_reset_holds_an_ended_drone_still():
    """A crashed slot stops integrating (it tumbled until float32 overflowed); the others fly on unchanged."""
    import warnings

    def run(crash: bool) -> tuple[np.ndarray, np.ndarray]:
        venv = QuadTrackVecEnv(2, trajectory="hover", episode_steps=3000, auto_reset=False, seed=0)
        venv.reset()
        actions = np.zeros((2, 4))
        actions[0] = -1.0 if crash else 0.0  # rotors off: slot 0 falls out of the failure ball
        frames, ended_at = [], None
        for k in range(3000):
            obs, _, dones, _ = venv.step(actions)
            frames.append(obs.copy())
            if dones[0] and ended_at is None:
                ended_at = k
        assert not crash or ended_at is not None
        return np.array(frames), ended_at

    with warnings.catch_warnings():
        warnings.simplefilter("error")  # no "overflow encountered in cast"
        crashed, ended_at = run(crash=True)
    assert np.all(np.isfinite(crashed))
    held = crashed[ended_at + 1 :, 0, -13:]  # the newest frame of the stack, from the step after the end
    np.testing.assert_array_equal(held, np.broadcast_to(held[0], held.shape))
    hovering, _ = run(crash=False)
    np.testing.assert_array_equal(crashed[:, 1], hovering[:, 1])
