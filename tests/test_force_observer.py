"""The disturbance observer (``observe_force``): its estimate against hand-computed values, its batched
form against the single env, and the studies that fly a policy reading it beside the others.

The issue on robustness asks for an observation that lets the policy sense a persistent force, "an
estimated force, as adaptive learned controllers do": :mod:`gym_quad_adv.force_observer`.
"""

import gymnasium as gym
import numpy as np
import pytest
from stable_baselines3 import TD3
from stable_baselines3.common.env_util import make_vec_env

import gym_quad_adv  # noqa: F401
from gym_quad_adv.controllers import CascadedController
from gym_quad_adv.crazyflie import CF2X, HOVER_RPM
from gym_quad_adv.force_observer import ForceObserver, force_residual
from gym_quad_adv.physics import CONTROL_HZ
from gym_quad_adv.physics.base import make_state
from gym_quad_adv.vector_env import QuadTrackVecEnv
from sb3_robust.evaluation.protocol import frames_read, make_env_for, newest_frames
from sb3_robust.evaluation.studies import env_factory, evaluate

DT = 1.0 / CONTROL_HZ
HOVER = dict(trajectory="hover", reset_noise_scale=0.0, backend="numpy")  # level, at rest on the target


def test_the_residual_is_the_push_when_the_attitude_holds_still():
    # Level at hover thrust, pushed by w at the centre of mass: no torque, so the attitude holds, and
    # m (v1 - v0) / dt = f_rotor + w - m g e_z exactly. The residual returns w.
    w = np.array([0.05, -0.03, 0.02])
    velocity_change = DT * w / CF2X.mass  # hover thrust cancels gravity
    before = make_state(velocity=(0.2, 0.0, 0.0))
    after = make_state(velocity=np.array([0.2, 0.0, 0.0]) + velocity_change)
    residual = force_residual(before, after, np.full(4, HOVER_RPM), DT, drag=False)
    np.testing.assert_allclose(residual, w, atol=1e-12)
    # with the rotor drag d = -k (sum omega_i) v at the step's mean velocity, m (v1 - v0) / dt = w + d
    # solved for v1 per axis (level, so the body and world frames agree): the residual is w again
    k = np.array([CF2X.drag_xy, CF2X.drag_xy, CF2X.drag_z]) * 4 * HOVER_RPM * 2 * np.pi / 60
    v0 = np.array([0.2, -0.1, 0.05])
    v1 = (v0 + DT / CF2X.mass * (w - k * v0 / 2)) / (1 + DT / CF2X.mass * k / 2)
    residual = force_residual(make_state(velocity=v0), make_state(velocity=v1), np.full(4, HOVER_RPM), DT)
    np.testing.assert_allclose(residual, w, atol=1e-12)


def test_the_observation_is_the_low_pass_of_the_push_per_unit_mass():
    env = gym.make("QuadTrack-v0", observe_force=True, drag=False, **HOVER)
    obs, _ = env.reset(seed=0)
    assert obs.shape == (3 + 4 * 13,)
    np.testing.assert_array_equal(obs[:3], 0.0)  # an episode starts from w_hat = 0
    w = np.array([0.05, -0.03, 0.02])
    gain = DT / (0.1 + DT)  # tau = 0.1 s
    for k in range(1, 6):
        obs, _, _, _, info = env.step(np.concatenate([np.zeros(4), w]))
        expected = w * (1 - (1 - gain) ** k)  # a first-order filter's step response
        np.testing.assert_allclose(info["force_estimate"], expected, rtol=1e-6, atol=1e-9)
        np.testing.assert_allclose(obs[:3], expected / CF2X.mass, rtol=1e-5)  # m/s^2
    # the frames behind it are the plain env's
    plain = gym.make("QuadTrack-v0", **HOVER, drag=False)
    plain_obs, _ = plain.reset(seed=0)
    for _ in range(5):
        plain_obs, *_ = plain.step(np.concatenate([np.zeros(4), w]))
    np.testing.assert_array_equal(obs[3:], plain_obs)


@pytest.mark.parametrize("backend", ["numpy", "pybullet"])
def test_the_estimate_tracks_a_steady_push_while_the_controller_flies(backend):
    # The attitude turns within each step, so the estimate is no longer exact; measured within 6e-5 N.
    env = gym.make("QuadTrack-v0", observe_force=True, backend=backend, trajectory="traj1")
    controller = CascadedController()
    obs, _ = env.reset(seed=1)
    w = np.array([0.06, -0.05, 0.03])
    for k in range(240):
        obs, _, terminated, _, info = env.step(np.concatenate([controller.predict(obs)[0], w]))
        assert not terminated
        if k >= 48:  # after 1 s, ten time constants
            np.testing.assert_allclose(info["force_estimate"], w, atol=2e-4)


@pytest.mark.cpu_sensitive  # two code paths compared bit for bit
def test_the_batch_observes_the_force_as_the_single_env():
    rng = np.random.default_rng(0)
    single = gym.make("QuadTrack-v0", observe_force=True, backend="numpy")
    batch = QuadTrackVecEnv(2, observe_force=True, seed=3)
    obs, _ = single.reset(seed=3)
    batch_obs = batch.reset()
    assert batch.observation_space.shape == (55,) and batch.neutral_observation.shape == (55,)
    for _ in range(15):
        np.testing.assert_array_equal(batch_obs[0], obs)
        action = np.concatenate([rng.uniform(-0.1, 0.1, 4), rng.uniform(-0.1, 0.1, 3)])
        obs, *_ = single.step(action)
        batch_obs, *_ = batch.step(np.tile(action, (2, 1)))
    # rl-zoo3's route (make_vec_env with vec_env_class) batches the observing env
    zoo = make_vec_env(
        "QuadTrack-v0", n_envs=2, env_kwargs={"observe_force": True}, vec_env_cls=QuadTrackVecEnv.from_env_fns
    )
    assert zoo.observation_space.shape == (55,) and zoo.reset().shape == (2, 55)


def test_bad_settings_name_the_setting():
    with pytest.raises(ValueError, match="observe_force must be True or False"):
        gym.make("QuadTrack-v0", observe_force="yes")
    with pytest.raises(ValueError, match="observe_force must be True or False"):
        QuadTrackVecEnv(2, observe_force=1.0)
    with pytest.raises(ValueError, match="force_time_constant"):
        ForceObserver(1, DT, time_constant=-1.0)


def _untrained(observe_force: bool, seed: int) -> TD3:
    env = gym.make("QuadTrack-v0", observe_force=observe_force)
    return TD3("MlpPolicy", env, seed=seed, device="cpu", policy_kwargs={"net_arch": [16]})


@pytest.mark.cpu_sensitive  # seeded numbers compared bit for bit across two code paths
def test_a_policy_reading_the_estimate_flies_beside_one_that_does_not():
    sensing, plain = _untrained(True, seed=1), _untrained(False, seed=2)
    factory = env_factory("QuadTrack-v0")
    env = make_env_for([plain, sensing, CascadedController()], factory, "traj1", 0.1)
    assert env.observation_space.shape == (55,) and frames_read(sensing, env) == 4
    obs, _ = env.reset(seed=0)
    np.testing.assert_array_equal(newest_frames(plain, obs), obs[3:])  # the frames without the estimate
    np.testing.assert_array_equal(newest_frames(sensing, obs), obs)
    with pytest.raises(ValueError, match="observe_force=True"):
        newest_frames(sensing, obs[3:])
    common = {"trajectories": ("traj1",), "n_episodes": 4, "bound": 0.1, "record": (), "progress": False}
    for backend in ("batched", "sequential"):
        both, _ = evaluate({"plain": [plain], "sensing": [sensing]}, factory, backend=backend, **common)
        alone, _ = evaluate({"plain": [plain]}, factory, backend=backend, **common)
        observed, _ = evaluate(
            {"sensing": [sensing]}, env_factory("QuadTrack-v0", observe_force=True), backend=backend, **common
        )
        np.testing.assert_array_equal(both.loc[both.policy == "plain", "cost"], alone["cost"])
        np.testing.assert_array_equal(both.loc[both.policy == "sensing", "cost"], observed["cost"])


def test_a_model_trained_with_another_filter_is_refused_by_name(tmp_path):
    # rl-zoo3's layout: <run>/QuadTrack-v0.zip beside <run>/QuadTrack-v0/config.yml (its env_kwargs)
    from sb3_robust.evaluation.policy_specs import parse_policies_on

    run = tmp_path / "run"
    (run / "QuadTrack-v0").mkdir(parents=True)
    _untrained(True, seed=1).save(run / "QuadTrack-v0.zip")
    config = (
        "!!python/object/apply:collections.OrderedDict\n"
        "- - - env_kwargs\n"
        "    - observe_force: true\n"
        "      force_time_constant: {tau}\n"
        "  - - policy\n"
        "    - MlpPolicy\n"
    )
    (run / "QuadTrack-v0" / "config.yml").write_text(config.format(tau=0.1))
    policies = parse_policies_on("QuadTrack-v0", [f"sensing=td3:{run / 'QuadTrack-v0.zip'}"])
    assert policies["sensing"][0].observation_space.shape == (55,)
    (run / "QuadTrack-v0" / "config.yml").write_text(config.format(tau=0.3))
    with pytest.raises(ValueError, match=r"force_time_constant=0\.3"):
        parse_policies_on("QuadTrack-v0", [f"sensing=td3:{run / 'QuadTrack-v0.zip'}"])


def test_the_l2_study_gives_the_estimate_to_a_policy_that_reads_it(tmp_path):
    from sb3_robust import benchmark

    sensing = _untrained(True, seed=1)
    results = benchmark.run_benchmark(
        {"sensing": sensing, "controller": CascadedController()},
        out=tmp_path, env_id="QuadTrack-v0", trajectories=("traj1",), episodes=1, horizon=24,
        studies_to_run=("l2",), attack_steps=30, l2_frequencies=(4.0,), progress=False,
    )  # fmt: skip
    assert set(results["l2"]["summary"]["policy"]) == {"sensing", "controller"}
