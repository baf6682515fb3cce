"""First-order rotor dynamics (issue 42): ``rotor_time_constants=(rise_s, fall_s)``, off by default.

The rotor speed is checked against the analytic step response ``1 - exp(-t / tau)``, the thrust it gives
against a hand-computed integration, the default against the env as it was, the batch against the single
env, and the two backends against each other.
"""

import math

import gymnasium as gym
import numpy as np
import pytest
from episodes import controller_episode, vec_env_records

import gym_quad_adv  # noqa: F401
from gym_quad_adv.crazyflie import CF2X, HOVER_RPM, MAX_RPM
from gym_quad_adv.physics import make_backend, make_state
from gym_quad_adv.vector_env import QuadTrackVecEnv

pytestmark = pytest.mark.cpu_sensitive  # seeded numbers, compared across backends and with stored totals

L2F_LAG = (0.055, 0.249)  # Learning to Fly's identified Crazyflie: 55 ms rising, 249 ms falling
H = 1.0 / 240  # the physics substep
DT = 1.0 / 48  # the control step


def _backend(name: str, lag=L2F_LAG, drag: bool = False):
    backend = make_backend(name, drag=drag, rotor_time_constants=lag)
    backend.reset(make_state([0.0, 0.0, 1.0]))
    return backend


@pytest.mark.parametrize("name", ["numpy", "pybullet"])
@pytest.mark.parametrize(("command", "tau"), [(MAX_RPM, L2F_LAG[0]), (0.0, L2F_LAG[1])], ids=["rise", "fall"])
def test_the_rotor_speed_is_the_analytic_step_response(name, command, tau):
    """From hover, a held command: ``n(t) = n0 + (n_cmd - n0)(1 - exp(-t / tau))``, rise and fall apart."""
    backend = _backend(name)
    start = CF2X.hover_rpm
    np.testing.assert_array_equal(backend.rotor_speed, np.full(4, start))  # reset: the hover speed
    for k in range(1, 25):  # 0.5 s
        backend.step(np.full(4, command), np.zeros(3))
        t = k * DT
        covered = (backend.rotor_speed - start) / (command - start)
        np.testing.assert_allclose(covered, np.full(4, 1.0 - math.exp(-t / tau)), rtol=1e-12)
    backend.close()


def test_one_time_constant_covers_1_minus_1_over_e_of_the_step():
    """With ``tau`` one control step, a step covers ``1 - 1/e = 0.63212...`` of the way (hand value)."""
    backend = _backend("numpy", lag=(DT, 2 * DT))
    backend.step(np.full(4, MAX_RPM), np.zeros(3))
    np.testing.assert_allclose(backend.rotor_speed, HOVER_RPM + (MAX_RPM - HOVER_RPM) * 0.6321205588285577)
    backend.step(np.full(4, HOVER_RPM), np.zeros(3))  # back down, with the falling time constant 2 dt
    up = HOVER_RPM + (MAX_RPM - HOVER_RPM) * 0.6321205588285577
    np.testing.assert_allclose(backend.rotor_speed, HOVER_RPM + (up - HOVER_RPM) * 0.6065306597126334)


@pytest.mark.parametrize("name", ["numpy", "pybullet"])
def test_each_motor_takes_the_time_constant_of_its_own_direction(name):
    """Motors 0 and 2 speed up (55 ms) while 1 and 3 slow down (249 ms), in the same steps."""
    backend = _backend(name)
    command = np.array([MAX_RPM, 0.0, MAX_RPM, 0.0])
    backend.step(command, np.zeros(3))
    rise, fall = math.exp(-DT / L2F_LAG[0]), math.exp(-DT / L2F_LAG[1])
    expected = command + (HOVER_RPM - command) * np.array([rise, fall, rise, fall])
    np.testing.assert_allclose(backend.rotor_speed, expected, rtol=1e-12)
    backend.close()


@pytest.mark.parametrize("name", ["numpy", "pybullet"])
def test_the_thrust_is_that_of_the_lagged_speeds(name):
    """A level drone at rest, no drag, all four motors commanded to MAX_RPM from hover for one step.

    By hand: substep ``i = 1..5`` first moves the speed to ``n_i = n_cmd + (n0 - n_cmd) e^{-i h / tau}``,
    then ``v <- v + h (4 K_F n_i^2 / m - g)``, ``z <- z + h v`` (semi-implicit Euler).
    """
    backend = _backend(name)
    tau, m, k_f, g = L2F_LAG[0], CF2X.mass, CF2X.k_f, CF2X.gravity
    velocity, height = 0.0, 1.0
    for i in range(1, 6):
        speed = MAX_RPM + (HOVER_RPM - MAX_RPM) * math.exp(-i * H / tau)
        velocity += H * (4 * k_f * speed**2 / m - g)
        height += H * velocity
    backend.step(np.full(4, MAX_RPM), np.zeros(3))
    state = backend.state
    np.testing.assert_allclose(state[5], velocity, rtol=1e-9)
    np.testing.assert_allclose(state[2], height, rtol=1e-12)
    np.testing.assert_allclose(state[[0, 1, 3, 4, 10, 11, 12]], 0.0, atol=1e-12)
    without_lag = 5 * H * (4 * k_f * MAX_RPM**2 / m - g)
    assert 0.15 * without_lag < velocity < 0.2 * without_lag  # the lag leaves a sixth of the push
    backend.close()


@pytest.mark.parametrize(
    ("backend", "expected"), [("pybullet", 100.5650480633312), ("numpy", 100.56504809528987)]
)
def test_the_default_is_the_env_without_rotor_dynamics_bit_for_bit(backend, expected):
    """``None`` (the default) is today's env; ``(0, 0)`` runs the lag's code and is the same to the bit.

    ``expected``: the episode's total measured on the code before issue 42 (and before issue #13).
    """
    default, total = controller_episode(backend=backend)
    assert len(default) == 480 and total == pytest.approx(expected, rel=1e-12)
    for lag in (None, (0.0, 0.0)):
        observations, lag_total = controller_episode(backend=backend, rotor_time_constants=lag)
        np.testing.assert_array_equal(observations, default)
        assert lag_total == total
    lagged, _ = controller_episode(backend=backend, rotor_time_constants=(0.02, 0.02))
    assert not np.array_equal(lagged[: len(default)], default[: len(lagged)])  # the option does change it


def test_the_two_backends_agree_with_rotor_dynamics():
    """2 s of commands that speed motors up and down; tolerance as for the backends without the lag."""
    rng = np.random.default_rng(11)
    pybullet, numpy_backend = _backend("pybullet", drag=True), _backend("numpy", drag=True)
    start = make_state([0.0, 0.0, 1.0], [0.1, -0.2, 0.0], [1.0, 0.02, -0.01, 0.0], [0.1, 0.0, -0.1])
    pybullet.reset(start)
    numpy_backend.reset(start)
    for _ in range(96):
        rpm = HOVER_RPM * (1 + 0.05 * rng.standard_normal(4))
        w = rng.uniform(-0.2, 0.2, 3)
        pybullet.step(rpm, w)
        numpy_backend.step(rpm, w)
        np.testing.assert_allclose(numpy_backend.rotor_speed, pybullet.rotor_speed, rtol=1e-12)
    np.testing.assert_allclose(numpy_backend.state, pybullet.state, atol=1e-6)
    pybullet.close()


def test_a_lagged_batch_equals_its_drones_stepped_one_by_one():
    rng = np.random.default_rng(2)
    n = 4
    batch = make_backend("numpy", num_drones=n, rotor_time_constants=L2F_LAG)
    states = make_state(rng.normal(size=(n, 3)), rng.normal(size=(n, 3)), [1.0, 0, 0, 0], [0.0, 0, 0])
    batch.reset(states)
    singles = [make_backend("numpy", rotor_time_constants=L2F_LAG) for _ in range(n)]
    for single, state in zip(singles, states, strict=True):
        single.reset(state)
    for _ in range(3):
        rpm = rng.uniform(0.5, 1.5, size=(n, 4)) * HOVER_RPM
        w = rng.uniform(-0.1, 0.1, size=(n, 3))
        batch.step(rpm, w)
        for i, single in enumerate(singles):
            single.step(rpm[i], w[i])
            np.testing.assert_allclose(batch.state[i], single.state, atol=1e-14)
            np.testing.assert_array_equal(batch.rotor_speed[i], single.rotor_speed)


def test_the_vec_env_equals_single_envs_with_rotor_dynamics_across_an_auto_reset():
    """Episodes of 20 steps: the auto-reset puts a slot's motors back at hover, as the single env's reset."""
    n, episode, steps = 3, 20, 45
    rng = np.random.default_rng(3)
    actions = rng.uniform(-0.1, 0.1, size=(steps, n, 4))
    records = vec_env_records(actions, episode, rotor_time_constants=L2F_LAG)
    obs, rewards, speeds = records["obs"], records["rewards"], records["speeds"]
    np.testing.assert_array_equal(speeds[episode - 1], np.full((n, 4), HOVER_RPM))  # reset to hover
    for i in range(n):
        env = gym.make(
            "QuadTrack-v0", trajectory="traj1", backend="numpy", rotor_time_constants=L2F_LAG,
            max_episode_steps=episode,
        )  # fmt: skip
        o, _ = env.reset(seed=10 + i)
        np.testing.assert_allclose(obs[0][i], o, atol=1e-6)
        for t in range(steps):
            o, r, terminated, truncated, _ = env.step(actions[t, i])
            assert not terminated and truncated == ((t + 1) % episode == 0)
            assert rewards[t][i] == pytest.approx(r, rel=1e-6)
            if truncated:
                o, _ = env.reset()
            np.testing.assert_allclose(obs[t + 1][i], o, atol=1e-5)
            np.testing.assert_allclose(speeds[t][i], env.unwrapped.backend.rotor_speed, rtol=1e-12)
        env.close()


BAD_TIME_CONSTANTS = [
    ((-0.01, 0.2), "negative"),
    ((0.05, float("nan")), "non-finite"),
    ((float("inf"), 0.2), "non-finite"),
    ((0.05,), "got 1 values"),
    ((0.05, 0.1, 0.2), "got 3 values"),
    (0.05, "got 0.05"),
    ("0.05", "got '0.05'"),
    ((True, 0.1), "not numbers"),
    (("0.05", "0.2"), "not numbers"),
]


@pytest.mark.parametrize(("value", "reason"), BAD_TIME_CONSTANTS)
@pytest.mark.parametrize("where", ["gym.make", "QuadTrackVecEnv", "numpy", "pybullet"])
def test_bad_time_constants_are_refused_with_the_fix(where, value, reason):
    fix = r"rotor_time_constants must be None \(no rotor dynamics, the default\) or \(rise_s, fall_s\)"
    with pytest.raises(ValueError, match=fix) as error:
        if where == "gym.make":
            gym.make("QuadTrack-v0", rotor_time_constants=value)
        elif where == "QuadTrackVecEnv":
            QuadTrackVecEnv(2, rotor_time_constants=value)
        else:
            make_backend(where, rotor_time_constants=value)
    assert reason in str(error.value) and "such as (0.055, 0.249)" in str(error.value)


def test_rotor_speeds_exist_only_with_rotor_dynamics():
    backend = make_backend("numpy")
    assert backend.rotor_speed is None
    with pytest.raises(ValueError, match="needs rotor dynamics: build the backend with rotor_time_constants"):
        backend.set_rotor_speed(np.zeros(4))
    lagged = _backend("numpy")
    with pytest.raises(ValueError, match="finite and >= 0"):
        lagged.set_rotor_speed([-1.0, 0.0, 0.0, 0.0])
    lagged.set_rotor_speed(np.zeros(4))  # from rest: the full step of 1 - exp(-t / tau)
    lagged.step(np.full(4, MAX_RPM), np.zeros(3))
    np.testing.assert_allclose(lagged.rotor_speed, MAX_RPM * (1 - math.exp(-DT / L2F_LAG[0])), rtol=1e-12)


@pytest.mark.parametrize("trajectory", ["traj1", "traj2"])
def test_the_rotor_lag_gains_fly_with_l2fs_lag_where_the_default_gains_crash(trajectory):
    """Issue 42, goal 3: with 55 ms / 249 ms rotors, 5 s under +-0.2 N on the pybullet backend."""
    from gym_quad_adv.controllers import CascadedController, ControllerGains

    def fly(gains):
        env = gym.make(
            "QuadTrack-v0", trajectory=trajectory, disturbance="uniform", disturbance_bound=0.2,
            rotor_time_constants=L2F_LAG, max_episode_steps=240,
        )  # fmt: skip
        controller, total, steps, done = CascadedController(gains), 0.0, 0, False
        obs, _ = env.reset(seed=3)
        while not done:
            obs, _, terminated, truncated, info = env.step(controller.predict(obs)[0])
            total, steps, done = total + info["cost_user"], steps + 1, terminated or truncated
        env.close()
        return terminated, steps, total

    crashed, steps, _ = fly(ControllerGains())
    assert crashed and steps < 48  # the default gains: within a second
    crashed, steps, total = fly(ControllerGains.for_rotor_lag())
    assert not crashed and steps == 240 and total < 400  # 159 and 155 over 5 s (391, 418 per 10 s on 50)
