"""The observer-fed controller (DisturbanceObserverController) against its equations, and in closed loop."""

import gymnasium as gym
import numpy as np
import pytest

import gym_quad_adv  # noqa: F401
from gym_quad_adv.controllers import CascadedController, DisturbanceObserverController
from gym_quad_adv.crazyflie import CF2X, HOVER_RPM, rotor_wrench
from gym_quad_adv.force_observer import ForceObserver
from gym_quad_adv.physics import CONTROL_HZ
from gym_quad_adv.physics.base import make_state
from sb3_robust.evaluation.policy_specs import parse_policies
from sb3_robust.evaluation.protocol import make_env_for
from sb3_robust.evaluation.studies import env_factory, evaluate

DT = 1.0 / CONTROL_HZ
THETA = 0.3  # the drone is rolled by 0.3 rad about the world x axis
QUATERNION = np.array([np.cos(THETA / 2), np.sin(THETA / 2), 0.0, 0.0])
PUSH = np.array([0.04, -0.05, 0.03])  # body frame, N


def _converged_estimate(push):
    """``w_hat`` after 300 steps of the same measured pair: the drone at hover thrust, pushed by ``push``.

    The velocity change obeys m (v1 - v0) / dt = R (f_rotor + w) - m g e_z, with v0 = -v1 so that the
    mean velocity, and with it the rotor drag, is zero; the attitude holds still, so the residual is the
    push exactly and the filter converges to it.
    """
    rpm = np.full((1, 4), HOVER_RPM)
    rotor_force, _ = rotor_wrench(rpm[0], CF2X)
    rotation = np.array(
        [[1, 0, 0], [0, np.cos(THETA), -np.sin(THETA)], [0, np.sin(THETA), np.cos(THETA)]]
    )  # the rotation about x by THETA, written out
    velocity_change = (
        DT / CF2X.mass * (rotation @ (rotor_force + push) - CF2X.mass * CF2X.gravity * np.r_[0, 0, 1])
    )
    before = make_state(velocity=-velocity_change / 2, quaternion=QUATERNION)[None]
    after = make_state(velocity=velocity_change / 2, quaternion=QUATERNION)[None]
    observer = ForceObserver(1, DT)
    for _ in range(300):
        observer.update(before, after, rpm)
    return observer.observation(0)  # w_hat / m, float32, as the observation holds it


def _frame():
    """A newest frame with small errors (no limit is active), rolled by THETA, turning slowly."""
    return np.r_[[0.03, -0.02, 0.01], [0.05, 0.02, -0.04], QUATERNION, [0.1, -0.2, 0.05]]


def test_the_estimate_converges_to_the_push():
    np.testing.assert_allclose(_converged_estimate(PUSH) * CF2X.mass, PUSH, rtol=1e-5, atol=1e-8)


def test_it_subtracts_the_world_frame_push_per_unit_mass():
    per_mass = _converged_estimate(PUSH)
    frame = _frame()
    observation = np.r_[per_mass, np.tile(frame, 4)]  # observe_force's layout: [w_hat / m, 4 frames]
    plain = CascadedController().commanded_acceleration(frame)
    fed = DisturbanceObserverController().commanded_acceleration(observation)
    # R w by hand, for the rotation about x by THETA: x stays, y and z turn
    w_x, w_y, w_z = PUSH
    world = np.array(
        [w_x, w_y * np.cos(THETA) - w_z * np.sin(THETA), w_y * np.sin(THETA) + w_z * np.cos(THETA)]
    )
    np.testing.assert_allclose(world, [0.04, -0.05663, 0.01388], atol=1e-5)  # N
    np.testing.assert_allclose(fed, plain - world / CF2X.mass, atol=1e-4)  # the estimate is float32
    # the unlimited law itself: a_des = K_p e_p + K_d e_v + g e_z - R w / m
    gains = CascadedController().gains
    assert (gains.kp_xy, gains.kp_z, gains.kd_xy, gains.kd_z) == (25.0, 25.0, 9.0, 9.0)
    expected = 25.0 * frame[0:3] + 9.0 * frame[3:6] + np.r_[0, 0, CF2X.gravity] - world / CF2X.mass
    np.testing.assert_allclose(fed, expected, atol=1e-4)
    # the action is the plain controller's inner loop on that acceleration
    action = DisturbanceObserverController().predict(observation)[0]
    assert not np.allclose(action, CascadedController().predict(frame)[0])


def test_with_no_force_it_is_the_plain_controller_exactly():
    env = gym.make("QuadTrack-v0", observe_force=True, backend="numpy")
    observations = np.stack([env.reset(seed=s)[0] for s in range(6)])  # w_hat = 0 at every reset
    env.close()
    assert np.all(observations[:, :3] == 0)
    plain, fed = CascadedController(), DisturbanceObserverController()
    np.testing.assert_array_equal(fed.predict(observations)[0], plain.predict(observations)[0])
    np.testing.assert_array_equal(fed.predict(observations[0])[0], plain.predict(observations[0, 3:])[0])
    np.testing.assert_array_equal(
        fed.commanded_acceleration(observations), plain.commanded_acceleration(observations)
    )


def test_it_asks_for_the_estimate():
    with pytest.raises(ValueError, match="observe_force=True"):
        DisturbanceObserverController().predict(np.zeros(52))
    with pytest.raises(ValueError, match="NaN"):
        DisturbanceObserverController().predict(np.full(55, np.nan))


def _cost(controller, push, seconds=5.0, seed=0):
    steps = int(seconds * CONTROL_HZ)
    env = gym.make(
        "QuadTrack-v0", trajectory="traj1", observe_force=True, backend="numpy", max_episode_steps=steps
    )
    obs, _ = env.reset(seed=seed, options={"disturbance_sequence": np.tile(push, (steps, 1))})
    total, done = 0.0, False
    while not done:
        obs, reward, terminated, truncated, _ = env.step(controller.predict(obs)[0])
        total -= reward
        assert not terminated
        done = truncated
    env.close()
    return total


@pytest.mark.cpu_sensitive  # closed-loop costs
def test_it_tracks_better_under_a_steady_push_and_as_well_without():
    # measured: 100.1 plain, 48.9 fed under 0.1 N along body x; 8.24 and 8.24 with no force
    push = np.array([0.1, 0.0, 0.0])
    plain, fed = _cost(CascadedController(), push), _cost(DisturbanceObserverController(), push)
    assert fed < 0.7 * plain
    plain, fed = _cost(CascadedController(), np.zeros(3)), _cost(DisturbanceObserverController(), np.zeros(3))
    assert fed <= 1.2 * plain


def test_the_spec_flies_beside_the_controller_on_one_env():
    probe = gym.make("QuadTrack-v0")
    policies = parse_policies(["controller", "controller_dob", "dob=controller_dob"], probe)
    probe.close()
    assert isinstance(policies["controller_dob"][0], DisturbanceObserverController)
    assert isinstance(policies["dob"][0], DisturbanceObserverController)
    factory = env_factory("QuadTrack-v0", backend="numpy")
    env = make_env_for([policies["controller"][0], policies["controller_dob"][0]], factory, "traj1", 0.1)
    assert env.observation_space.shape == (55,)  # observe_force for the comparison, the 4 frames kept
    env.close()
    common = {"trajectories": ("traj1",), "n_episodes": 2, "disturbance": "constant", "bound": 0.1,
              "horizon": 96, "record": (), "progress": False}  # fmt: skip
    both = {"controller": policies["controller"], "controller_dob": policies["controller_dob"]}
    batched, _ = evaluate(both, factory, backend="batched", **common)
    alone, _ = evaluate({"controller": policies["controller"]}, factory, backend="batched", **common)
    sequential, _ = evaluate(both, factory, backend="sequential", **common)
    # the controller's episodes are the same with the observer's estimate in the env, and both backends agree
    np.testing.assert_array_equal(batched.loc[batched.policy == "controller", "cost"], alone["cost"])
    np.testing.assert_allclose(batched["cost"], sequential["cost"], rtol=1e-9)
    assert not batched["failed"].any()


def test_the_lag_spec_is_the_controller_with_the_gains_for_rotor_lag():
    from gym_quad_adv.controllers import ControllerGains

    probe = gym.make("QuadTrack-v0")
    (lagged,) = parse_policies(["controller_lag"], probe)["controller_lag"]
    obs, _ = probe.reset(seed=3)
    probe.close()
    expected = CascadedController(ControllerGains.for_rotor_lag())
    assert type(lagged) is CascadedController and lagged.gains == ControllerGains.for_rotor_lag()
    np.testing.assert_array_equal(lagged.predict(obs)[0], expected.predict(obs)[0])
    assert not np.array_equal(lagged.predict(obs)[0], CascadedController().predict(obs)[0])
