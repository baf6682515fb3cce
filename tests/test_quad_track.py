"""QuadTrack-v0: API checkers, observation, actions, cost, termination, seeding, reset options, channel."""

import gymnasium as gym
import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env as gym_check_env
from gymnasium.wrappers import FlattenObservation, FrameStackObservation
from stable_baselines3.common.env_checker import check_env as sb3_check_env
from stable_baselines3.common.env_util import make_vec_env
from stable_baselines3.common.vec_env import DummyVecEnv, SubprocVecEnv

import gym_quad_adv  # noqa: F401
from gym_quad_adv.cost import PAPER_COST, CostWeights, user_cost
from gym_quad_adv.crazyflie import HOVER_RPM, MAX_RPM
from gym_quad_adv.physics.base import DIVERGED, euler_to_quat, quat_to_euler
from gym_quad_adv.quad_track import QuadTrackEnv, action_to_rpm, rpm_to_action
from gym_quad_adv.trajectories import OMEGA, Trajectory, random_trajectories, traj1, traj2
from gym_quad_adv.wrappers import DisturbanceChannel, FlatFrameStack

pytestmark = (
    pytest.mark.cpu_sensitive
)  # seeded or stored numbers: make test runs these under another CPU's kernels too

HOVER_START = {
    "position": [0.0, 0.0, 1.0],
    "velocity": [0, 0, 0],
    "attitude": [0, 0, 0],
    "body_rates": [0, 0, 0],
}


@pytest.fixture
def env():
    env = gym.make("QuadTrack-v0")
    yield env
    env.close()


# -- API ---------------------------------------------------------------------------------------------
def test_sb3_and_gymnasium_env_checkers_pass():
    env = gym.make("QuadTrack-v0")  # with gymnasium's passive checker and OrderEnforcing
    assert env.spec.max_episode_steps == 480 and not env.spec.disable_env_checker
    sb3_check_env(env)
    for checked in (env, env.unwrapped):  # the whole stack and the environment alone
        with pytest.warns(UserWarning, match="infinity"):  # only the unbounded-Box remarks
            gym_check_env(checked, skip_render_check=True)
    env.close()


def test_spaces_and_the_default_frame_stack(env):
    assert env.action_space == gym.spaces.Box(-1, 1, (4,), np.float32)
    assert env.observation_space.shape == (52,)
    assert QuadTrackEnv().observation_space.shape == (13,)
    assert env.get_wrapper_attr("disturbance_space") == gym.spaces.Box(-0.1, 0.1, (3,), np.float32)
    single = gym.make("QuadTrack-v0", frame_stack=1)
    assert single.observation_space.shape == (13,)
    single.close()


def test_the_observation_is_the_stacked_state_errors(env):
    start = {"position": [0.1, -0.2, 1.3], "velocity": [0.2, 0.0, -0.1], "attitude": [0.1, -0.2, 0.3],
             "body_rates": [0.5, -0.4, 0.2], "trajectory": "traj1"}  # fmt: skip
    obs, info = env.reset(seed=0, options=start)
    frames = obs.reshape(4, 13)
    np.testing.assert_array_equal(frames, np.tile(frames[-1], (4, 1)))  # the reset pads with x_0
    p_target, v_target = traj1()(0.0)
    np.testing.assert_allclose(frames[-1, 0:3], p_target - np.array(start["position"]), atol=1e-6)
    np.testing.assert_allclose(frames[-1, 3:6], v_target - np.array(start["velocity"]), atol=1e-6)
    np.testing.assert_allclose(frames[-1, 6:10], euler_to_quat(start["attitude"]), atol=1e-6)
    np.testing.assert_allclose(frames[-1, 10:13], start["body_rates"], atol=1e-6)
    np.testing.assert_allclose(info["position"], start["position"], atol=1e-9)
    x0 = frames[-1].copy()
    obs, _, _, _, info = env.step(np.zeros(4))
    frames = obs.reshape(4, 13)
    np.testing.assert_array_equal(frames[:3], np.tile(x0, (3, 1)))  # oldest first, newest last
    state = env.unwrapped.state
    p_target, v_target = traj1()(1 / 48)
    np.testing.assert_allclose(
        frames[-1], np.r_[p_target - state[:3], v_target - state[3:6], state[6:]], atol=1e-6
    )
    assert info["time"] == pytest.approx(1 / 48)


@pytest.mark.parametrize("size", [1, 4, 70])
def test_frame_stacking_equals_gymnasiums_wrappers(size):
    ours = FlatFrameStack(QuadTrackEnv(), size)
    theirs = FlattenObservation(FrameStackObservation(QuadTrackEnv(), size, padding_type="reset"))
    rng = np.random.default_rng(0)
    # the second reset must clear the first episode's frames
    for episode, steps in enumerate((150, 10)):
        a, b = ours.reset(seed=5 + episode)[0], theirs.reset(seed=5 + episode)[0]
        np.testing.assert_array_equal(a, b)
        for _ in range(steps):
            action = rng.uniform(-0.1, 0.1, 4)
            observation = ours.step(action)[0]
            np.testing.assert_array_equal(observation, theirs.step(action)[0])
            observation[:] = np.nan  # a caller's edit must not reach the next observation
    assert ours.observation_space == theirs.observation_space
    ours.close()
    theirs.close()


def test_step_before_reset_is_refused_with_the_fix():
    env = gym.make("QuadTrack-v0")
    with pytest.raises(gym.error.ResetNeeded, match="reset"):
        env.step(np.zeros(4))
    env.reset(seed=0)
    env.step(np.zeros(4))
    env.close()


def test_gym_make_is_the_env_in_its_frame_stack_and_channel():
    made = gym.make("QuadTrack-v0", trajectory="traj1", disturbance="uniform", disturbance_bound=0.2)
    plain = DisturbanceChannel(FlatFrameStack(QuadTrackEnv(trajectory="traj1"), 4), "uniform", 0.2)
    rng = np.random.default_rng(1)
    np.testing.assert_array_equal(made.reset(seed=3)[0], plain.reset(seed=3)[0])
    for k in range(30):  # model draws, then adversary forces beyond the bound (clipped)
        action = (
            rng.uniform(-0.3, 0.3, 4) if k < 15 else np.r_[rng.uniform(-0.3, 0.3, 4), rng.uniform(-1, 1, 3)]
        )
        a, b = made.step(action), plain.step(action)
        np.testing.assert_array_equal(a[0], b[0])
        assert a[1:4] == b[1:4]
        np.testing.assert_array_equal(a[4]["disturbance"], b[4]["disturbance"])
        assert np.all(np.abs(a[4]["disturbance"]) <= np.float32(0.2))  # the float32 space's bound
    made.close(), plain.close()


# -- actions -----------------------------------------------------------------------------------------
def test_the_action_mapping_is_piecewise_linear_through_hover():
    np.testing.assert_allclose(
        action_to_rpm([-1.0, 0.0, 1.0, 0.5]), [0.0, HOVER_RPM, MAX_RPM, (HOVER_RPM + MAX_RPM) / 2]
    )
    np.testing.assert_allclose(action_to_rpm([-0.5]), [HOVER_RPM / 2])
    actions = np.random.default_rng(0).uniform(-1, 1, (100, 4))
    np.testing.assert_allclose(rpm_to_action(action_to_rpm(actions)), actions, atol=1e-12)
    np.testing.assert_allclose(action_to_rpm([-3.0, 7.0]), [0.0, MAX_RPM])  # clipped
    np.testing.assert_allclose(rpm_to_action([-5.0, 1e6]), [-1.0, 1.0])
    np.testing.assert_allclose(action_to_rpm(np.zeros(4)), HOVER_RPM)
    np.testing.assert_allclose(rpm_to_action(np.full(4, MAX_RPM)), 1.0)


def test_out_of_range_actions_are_clipped(env):
    results = []
    for action in (np.array([5.0, -7.0, 1.0, -1.0]), np.array([1.0, -1.0, 1.0, -1.0])):
        env.reset(seed=1)
        results.append(env.step(action)[0])
    np.testing.assert_array_equal(results[0], results[1])


@pytest.mark.parametrize(
    "action", [np.array([np.nan, 0, 0, 0]), np.array([0, np.inf, 0, 0]), np.zeros(5), np.zeros((2, 4)), [0.0]]
)
def test_bad_actions_raise_value_errors(env, action):
    env.reset(seed=0)
    with pytest.raises(ValueError, match=r"NaN|shape"):
        env.step(action)
    base = QuadTrackEnv()
    base.reset(seed=0)
    with pytest.raises(ValueError, match=r"NaN|shape"):
        base.step(action)
    base.close()


def test_bad_disturbances_raise_value_errors():
    base = QuadTrackEnv()
    for w in (np.zeros(2), np.array([np.nan, 0, 0]), np.zeros((1, 3))):
        with pytest.raises(ValueError, match="disturbance"):
            base.set_disturbance(w)
    base.close()


@pytest.mark.parametrize(
    "kwargs",
    [
        {"disturbance_bound": -0.1},
        {"trajectory": "spiral"},
        {"disturbance": "tornado"},
        {"episode_steps": 0},
        {"frame_stack": 0},
        {"reset_noise_scale": -1.0},
        {"alpha": -1.0},
        {"backend": "mujoco"},
    ],
)
def test_invalid_kwargs_raise_at_make(kwargs):
    with pytest.raises(ValueError):
        gym.make("QuadTrack-v0", **kwargs)


# -- cost and episode end ------------------------------------------------------------------------------
def test_cost_terms_equal_hand_computed_values():
    e_p, e_v, rpy = np.array([0.1, -0.2, 0.3]), np.array([1.0, 0.0, -2.0]), np.array([0.1, 0.2, -0.3])
    terms = user_cost(e_p, e_v, rpy)
    assert terms["cost_position"] == pytest.approx(10 * (0.01 + 0.04 + 0.09))
    assert terms["cost_velocity"] == pytest.approx(1 * (1.0 + 4.0))
    assert terms["cost_angle"] == pytest.approx(1 * (0.01 + 0.04 + 0.09))
    assert terms["cost_penalty"] == 0.0 and not terms["failure"]
    assert terms["cost_user"] == pytest.approx(1.4 + 5.0 + 0.14)
    far = user_cost([3.0, 4.0, 0.0], [0, 0, 0], [0, 0, 0])  # ||e_p|| = 5 m exactly
    assert far["failure"] and far["cost_penalty"] == 1000.0 and far["cost_user"] == pytest.approx(1250.0)
    for tilt in ([np.pi / 2, 0, 0], [0, -np.pi / 2, 0], [-2.0, 0, 0]):
        assert user_cost([0, 0, 0], [0, 0, 0], tilt)["failure"]
    assert not user_cost([0, 0, 0], [0, 0, 0], [0, 0, 3.0])["failure"]  # yaw never fails
    # one state as floats and a batch as arrays agree, term by term
    rng = np.random.default_rng(0)
    batch = [rng.normal(0, 2, (50, 3)) for _ in range(3)]
    weights = CostWeights(alpha=3.0, beta=0.5, epsilon=2.0, zeta=7.0)
    vectorized = user_cost(*batch, weights)
    for i in range(50):
        single = user_cost(*(x[i].tolist() for x in batch), weights)
        for name in ("cost_position", "cost_velocity", "cost_angle", "cost_penalty", "cost_user", "failure"):
            assert single[name] == pytest.approx(vectorized[name][i])


def test_info_reports_each_term_of_the_step_cost(env):
    env.reset(seed=3, options={**HOVER_START, "trajectory": "traj2"})
    _, reward, _, _, info = env.step(np.array([0.1, -0.1, 0.05, 0.0]))
    state = env.unwrapped.state
    p_target, v_target = traj2()(1 / 48)
    expected = user_cost(p_target - state[:3], v_target - state[3:6], quat_to_euler(state[6:10]), PAPER_COST)
    for name in ("cost_position", "cost_velocity", "cost_angle", "cost_penalty", "cost_user"):
        assert info[name] == pytest.approx(float(expected[name]), rel=1e-9, abs=1e-12)
    assert reward == pytest.approx(-info["cost_user"])
    np.testing.assert_allclose(info["target_position"], p_target)
    np.testing.assert_allclose(info["position"], state[:3])

    # the weights can be replaced between steps, and the per-step path follows them
    weights = CostWeights(alpha=3.0, beta=0.5, epsilon=2.0, zeta=7.0, max_position_error=0.05)
    env.unwrapped.cost_weights = weights
    _, reward, terminated, _, info = env.step(np.array([0.9, -0.9, 0.9, -0.9]))
    state = env.unwrapped.state
    p_target, v_target = traj2()(2 / 48)
    expected = user_cost(p_target - state[:3], v_target - state[3:6], quat_to_euler(state[6:10]), weights)
    for name in ("cost_position", "cost_velocity", "cost_angle", "cost_penalty", "cost_user"):
        assert info[name] == pytest.approx(float(expected[name]), rel=1e-9, abs=1e-12)
    assert terminated == info["failure"] == bool(expected["failure"])
    with pytest.raises(ValueError, match="CostWeights"):
        env.unwrapped.cost_weights = {"alpha": 1.0}


def test_info_vectors_are_fresh_arrays_that_later_steps_leave_alone():
    env = gym.make("QuadTrack-v0", trajectory="traj1", disturbance="uniform", frame_stack=1)
    env.reset(seed=0, options=HOVER_START)
    infos, states = [], []
    for _ in range(150):  # more steps than one block of info vectors holds
        infos.append(env.step(np.zeros(4))[4])
        states.append(env.unwrapped.state)
    infos[0]["position"][:] = np.nan  # a caller's edit stays in its own array
    times = np.arange(1, 151) / 48
    targets = traj1()(times)[0]
    for step, (info, state) in enumerate(zip(infos, states, strict=True)):
        if step > 0:
            np.testing.assert_array_equal(info["position"], state[:3])
        np.testing.assert_allclose(info["target_position"], targets[step], atol=1e-12)
        assert info["disturbance"].shape == (3,) and np.abs(info["disturbance"]).max() <= 0.1
        assert all(info[key].dtype == np.float64 for key in ("position", "target_position", "disturbance"))
    assert len({id(info["position"]) for info in infos}) == 150
    env.close()


def test_a_state_beyond_float32_is_a_crash_with_a_finite_observation_not_an_error():
    env = QuadTrackEnv(trajectory="hover")
    with np.errstate(over="ignore"):  # numpy's cast of the reset's own observation warns
        env.reset(seed=0, options={**HOVER_START, "position": [1e39, 0.0, 1.0]})
    observation, reward, terminated, _, _ = env.step(np.zeros(4))
    assert terminated and reward == -PAPER_COST.zeta  # the failure penalty alone
    assert np.isfinite(observation).all() and observation[0] == -DIVERGED  # held at the bound
    env.close()


def test_the_plain_env_reports_the_hooks_force_for_one_step():
    env = QuadTrackEnv(trajectory="hover")
    _, info = env.reset(seed=0)
    assert "disturbance" not in info  # no step yet
    env.set_disturbance(np.array([0.01, -0.02, 0.03]))
    np.testing.assert_array_equal(env.step(np.zeros(4))[4]["disturbance"], [0.01, -0.02, 0.03])
    np.testing.assert_array_equal(env.step(np.zeros(4))[4]["disturbance"], [0.0, 0.0, 0.0])
    env.close()


def test_the_action_map_is_the_two_linear_pieces_exactly():
    a = np.array([-2.0, -1.0, -0.999, -0.5, -1e-9, 0.0, 1e-9, 0.25, 0.999, 1.0, 3.0])
    clipped = np.clip(a, -1.0, 1.0)
    pieces = np.where(clipped <= 0, HOVER_RPM * (1.0 + clipped), HOVER_RPM + clipped * (MAX_RPM - HOVER_RPM))
    np.testing.assert_array_equal(action_to_rpm(a), np.where(clipped == 1.0, MAX_RPM, pieces))


@pytest.mark.parametrize(
    "start",
    [{"position": [6.0, 0.0, 1.0]}, {"attitude": [2.0, 0.0, 0.0]}],
    ids=["far from the target", "upside down"],
)
def test_failure_terminates_with_the_penalty(env, start):
    env.reset(seed=0, options={"trajectory": "hover", **start})
    _, reward, terminated, truncated, info = env.step(np.zeros(4))
    assert terminated and not truncated and info["failure"]
    assert info["cost_penalty"] == 1000.0
    assert reward == pytest.approx(
        -(1000.0 + info["cost_position"] + info["cost_velocity"] + info["cost_angle"])
    )


@pytest.mark.parametrize("kwargs", [{"max_episode_steps": 5}, {"episode_steps": 5}])
def test_the_time_limit_truncates(kwargs):
    env = gym.make("QuadTrack-v0", trajectory="hover", **kwargs)
    env.reset(seed=0, options=HOVER_START)
    flags = [env.step(np.zeros(4))[2:4] for _ in range(5)]
    assert flags == [(False, False)] * 4 + [(False, True)]
    env.close()
    unlimited = QuadTrackEnv(trajectory="hover")  # the env itself never truncates
    unlimited.reset(seed=0, options=HOVER_START)
    assert not any(unlimited.step(np.zeros(4))[3] for _ in range(600))
    unlimited.close()


# -- seeding and reset options ------------------------------------------------------------------------------
def _rollout(env, seed, steps=30):
    obs, _ = env.reset(seed=seed)
    rng = np.random.default_rng(seed)
    out = [obs]
    for _ in range(steps):
        obs, reward, terminated, truncated, info = env.step(rng.uniform(-0.2, 0.2, 4))
        out += [obs, np.array([reward]), info["disturbance"]]
        if terminated or truncated:
            break
    return np.concatenate(out)


def test_a_seed_gives_the_same_episode():
    env = gym.make("QuadTrack-v0", disturbance="uniform", disturbance_bound=0.2)
    first, second, other = _rollout(env, 7), _rollout(env, 7), _rollout(env, 8)
    env.close()
    np.testing.assert_array_equal(first, second)
    assert first.shape != other.shape or not np.allclose(first, other)
    fresh = gym.make("QuadTrack-v0", disturbance="uniform", disturbance_bound=0.2)
    np.testing.assert_array_equal(_rollout(fresh, 7), first)  # and so does a fresh env
    fresh.close()


def test_the_default_start_is_perturbed_around_the_target():
    base = QuadTrackEnv(trajectory="traj1")
    starts = []
    for seed in range(20):
        base.reset(seed=seed)
        starts.append(base.state)
    base.close()
    starts = np.array(starts)
    p0, v0 = traj1()(0.0)
    assert np.all(np.abs(starts[:, :3] - p0) <= 0.2) and np.all(np.abs(starts[:, 3:6] - v0) <= 0.2)
    assert np.all(np.abs(quat_to_euler(starts[:, 6:10])) <= 0.2 + 1e-9) and np.all(
        np.abs(starts[:, 10:]) <= 0.2
    )
    assert np.std(starts[:, 0]) > 0.05  # it is random


def test_reset_options_set_the_state_and_the_trajectory():
    base = QuadTrackEnv()
    quaternion = euler_to_quat([0.3, -0.2, 0.1])
    circle = Trajectory(center=[1, 2, 3], rate=[0, 0, 0], amplitude=[[0.5, 0.5, 0]], frequency=[[1, 1, 0]],
                        phase=[[np.pi / 2, 0, 0]], name="circle")  # fmt: skip
    base.reset(seed=0, options={"position": [1, 2, 3], "velocity": [0.1, 0.2, 0.3], "attitude": quaternion,
                                "body_rates": [1, 2, 3], "trajectory": circle})  # fmt: skip
    np.testing.assert_allclose(
        base.state, np.r_[[1, 2, 3], [0.1, 0.2, 0.3], quaternion, [1, 2, 3]], atol=1e-9
    )
    assert base.current_trajectory is circle
    for bad in ({"speed": 1}, {"position": [0, 0]}, {"attitude": [0, 0, 0, 0]}, {"trajectory": "loop"}):
        with pytest.raises(ValueError):
            base.reset(options=bad)
    base.close()


# -- the disturbance channel -------------------------------------------------------------------------------
@pytest.mark.parametrize("vec_env_cls", [DummyVecEnv, SubprocVecEnv])
def test_the_channel_works_through_vec_envs(vec_env_cls):
    venv = make_vec_env(
        "gym_quad_adv:QuadTrack-v0",
        n_envs=2,
        seed=0,
        vec_env_cls=vec_env_cls,
        env_kwargs={"trajectory": "hover", "disturbance_bound": 0.1},
    )
    try:
        assert venv.get_attr("disturbance_space")[0] == gym.spaces.Box(-0.1, 0.1, (3,), np.float32)
        venv.reset()
        joint = np.array([[0, 0, 0, 0, 0.05, -0.5, 0.1], [0, 0, 0, 0, 0.0, 0.0, 0.0]])
        _, _, _, infos = venv.step(joint)
        np.testing.assert_allclose(infos[0]["disturbance"], [0.05, -0.1, 0.1])  # clipped to the bound
        np.testing.assert_allclose(infos[1]["disturbance"], [0.0, 0.0, 0.0])
        assert infos[0]["disturbance_source"] == "adversary"
    finally:
        venv.close()


def test_the_adversarys_force_moves_the_drone_along_its_body_axes():
    env = gym.make("QuadTrack-v0", disturbance_bound=0.2, frame_stack=1, drag=False)
    start = {**HOVER_START, "attitude": [0.0, 0.0, np.pi / 2], "trajectory": "hover"}  # body x = world y
    env.reset(seed=0, options=start)
    env.step(np.r_[np.zeros(4), [0.2, 0.0, 0.0]])
    velocity = env.unwrapped.state[3:6]
    np.testing.assert_allclose(velocity, [0.0, 0.2 / 0.027 / 48, 0.0], atol=1e-9)
    env.close()


# -- trajectories ------------------------------------------------------------------------------------------
@pytest.mark.parametrize("trajectory", [traj1(), traj2()], ids=["traj1", "traj2"])
def test_trajectories_have_analytic_velocities(trajectory):
    t = np.linspace(0.0, 12.0, 1201)
    position, velocity = trajectory(t)
    np.testing.assert_allclose(np.gradient(position, t, axis=0)[1:-1], velocity[1:-1], atol=2e-4)
    np.testing.assert_allclose(position[0], [0.0, 0.0, 1.0], atol=1e-12)
    rows = np.array(trajectory.table(t[:24])).reshape(24, 6)  # [p, v] per time
    np.testing.assert_allclose(rows[:, :3], position[:24], atol=1e-12)
    np.testing.assert_allclose(rows[:, 3:], velocity[:24], atol=1e-12)


def test_table_of_a_batch_matches_sample():
    batch = random_trajectories(np.random.default_rng(3), n=5)
    t = np.arange(12) / 48.0
    tables = batch.table(t)  # N flat lists of 6 T floats
    assert len(tables) == 5 and all(len(table) == 6 * 12 for table in tables)
    rows = np.array(tables).reshape(5, 12, 6)
    position, velocity = batch.sample(t[:, None])  # (T, N, 3)
    np.testing.assert_allclose(rows[..., :3], position.transpose(1, 0, 2), atol=1e-12)
    np.testing.assert_allclose(rows[..., 3:], velocity.transpose(1, 0, 2), atol=1e-12)
    for single, table in zip(batch.split(), tables, strict=True):  # split() keeps each one's values
        np.testing.assert_allclose(single.table(t), table, atol=1e-12)  # the batch's terms, sliced
    fresh = random_trajectories(np.random.default_rng(3), n=5).split()  # before any table(): own terms
    np.testing.assert_allclose(fresh[2].table(t), tables[2], atol=1e-12)
    shapes = [(3,), (3,), (1, 3), (1, 3), (1, 3)]  # a (2, 2) batch
    grid = Trajectory._trusted(*(np.zeros((2, 2, *shape)) for shape in shapes), "grid")
    with pytest.raises(ValueError, match="1-D batch"):
        grid.table(t)
    with pytest.raises(ValueError, match="1-D batch"):
        grid.split()


def test_traj1_and_traj2_closed_forms():
    t = np.linspace(0, 10, 7)
    np.testing.assert_allclose(
        traj1().position(t),
        np.stack([np.cos(OMEGA * t) - 1, np.sin(OMEGA * t), 1 + 0.1 * t], axis=1),
        atol=1e-12,
    )
    np.testing.assert_allclose(
        traj2().position(t),
        np.stack([np.sin(OMEGA * t), 0.5 * np.sin(2 * OMEGA * t), 1.5 - 0.5 * np.cos(OMEGA * t)], axis=1),
        atol=1e-12,
    )


def test_random_trajectories_batch_and_stay_in_their_ranges():
    batch = random_trajectories(np.random.default_rng(0), n=500)
    single = random_trajectories(np.random.default_rng(0))
    np.testing.assert_allclose(batch[0].center, single.center)  # the first of a batch is the single draw
    t = np.linspace(0, 10, 101)
    position, velocity = batch.position(t[:, None]), batch.velocity(t[:, None])
    assert position.shape == velocity.shape == (101, 500, 3)
    assert np.all(np.abs(batch.center[:, :2]) <= 0.5) and np.all(
        (batch.center[:, 2] >= 1) & (batch.center[:, 2] <= 2)
    )
    assert np.linalg.norm(velocity, axis=-1).max() < 3.0
    hover_share = np.mean(np.all(batch.amplitude == 0, axis=(1, 2)))
    assert 0.15 < hover_share < 0.35  # hover_probability 0.25
    np.testing.assert_allclose(
        traj1().repeat(3).position(np.zeros(3)), np.tile([0.0, 0.0, 1.0], (3, 1)), atol=1e-12
    )


@pytest.mark.parametrize(
    ("backend", "disturbance", "expected"),
    [
        ("pybullet", "none", 10.672623353347271),
        ("pybullet", "uniform", 100.5650480633312),
        ("numpy", "uniform", 100.56504809528987),
    ],
)
def test_the_controllers_traj1_episode_cost_is_unchanged(backend, disturbance, expected):
    """Seed 7, Traj (1), the cascaded controller: the totals measured on the code before issue #13."""
    from gym_quad_adv.controllers import CascadedController

    env = gym.make("QuadTrack-v0", trajectory="traj1", disturbance=disturbance, disturbance_bound=0.2,
                   backend=backend)  # fmt: skip
    controller, total, steps, done = CascadedController(), 0.0, 0, False
    obs, _ = env.reset(seed=7)
    while not done:
        obs, _, terminated, truncated, info = env.step(controller.predict(obs)[0])
        total, steps, done = total + info["cost_user"], steps + 1, terminated or truncated
    env.close()
    assert steps == 480 and total == pytest.approx(expected, rel=1e-12)
