"""The l2f backend (Learning to Fly's simulator) against our model and against hand-computed physics.

``make test`` installs l2f (requirements.txt); the module is skipped only where the package is absent.
"""

import math
import sys

import gymnasium as gym
import numpy as np
import pytest

import gym_quad_adv  # noqa: F401  (registers QuadTrack-v0)
from gym_quad_adv.controllers import CascadedController
from gym_quad_adv.crazyflie import CF2X
from gym_quad_adv.physics import make_backend, make_state
from gym_quad_adv.physics.base import euler_to_quat, quat_to_matrix
from gym_quad_adv.physics.numpy_backend import fused_substeps
from gym_quad_adv.quad_track import action_to_rpm

pytest.importorskip("l2f")

from gym_quad_adv.physics.l2f_backend import L2FBackend

DT = 1 / 48
# L2F's Crazyflie as printed by l2f 2.0.18's parameters_to_json (6 decimals): mass, one rotor's thrust
# curve f(x) = c0 + c1 x + c2 x^2 (N, x its normalised rotor speed in [0, 1])
L2F_MASS = 0.0306
L2F_CURVE = (0.003525, 0.014373, 0.09223)


def _hover_rpm_by_hand() -> float:
    """Our RPM whose thrust K_F rpm^2 is L2F's hover thrust m g / 4, through the quadratic formula."""
    c0, c1, c2 = L2F_CURVE
    thrust = L2F_MASS * 9.81 / 4  # 0.0750465 N
    x = (-c1 + math.sqrt(c1 * c1 - 4 * c2 * (c0 - thrust))) / (2 * c2)
    assert 0.80 < x < 0.81  # hover at 0.806 of the curve, not at its hovering_throttle_relative 0.726
    return math.sqrt(thrust / CF2X.k_f)  # about 15411 RPM


def _controller_commands(start, forces, steps):
    """Motor commands of the cascaded controller holding (0, 0, 1) on our numpy backend (no drag)."""
    backend, controller = make_backend("numpy", drag=False), CascadedController()
    backend.reset(start)
    commands, positions = [], []
    for k in range(steps):
        s = backend.state
        obs = np.concatenate([np.array([0.0, 0.0, 1.0]) - s[:3], -s[3:6], s[6:]])
        rpm = action_to_rpm(controller.predict(obs)[0])
        backend.step(rpm, forces[k])
        commands.append(rpm)
        positions.append(backend.state[:3])
    return np.array(commands), np.array(positions)


def _replay(backend, start, commands, forces):
    backend.reset(start)
    positions = []
    for rpm, w in zip(commands, forces, strict=True):
        backend.step(rpm, w)
        positions.append(backend.state[:3])
    return np.array(positions)


@pytest.mark.cpu_sensitive
def test_l2f_with_our_model_agrees_with_the_numpy_backend_under_forces():
    """Same start, same 96 motor commands (2 s) and the same body forces on both: 2 cm in position.

    The two integrate one model differently. Ours is semi-implicit Euler at 1/240 s, first order: over
    these 2 s it is 5e-3 m off a run of the same model at 1/4800 s. L2F is RK4 in single precision, 1e-4 m
    off that run (float32 rounding is about 1e-6 m of it, on any CPU's kernels). So the numpy backend is
    held to 2 cm (four times its own integration error) and L2F to the fine run to 1 mm; a force with the
    wrong sign or two motors swapped moves the drone by metres over the same 2 s, checked below.
    """
    rng = np.random.default_rng(3)
    steps = 96
    # a constant push plus i.i.d. forces, so that a sign error cannot average out
    forces = np.array([0.04, -0.03, 0.05]) + rng.uniform(-0.05, 0.05, size=(steps, 3))
    start = make_state(
        [0.1, -0.1, 1.05], [0.2, 0.1, -0.1], euler_to_quat([0.05, -0.03, 0.3]), [0.1, -0.05, 0.1]
    )
    commands, expected = _controller_commands(start, forces, steps)
    l2f = L2FBackend(model="ours", drag=False)
    flown = _replay(l2f, start, commands, forces)
    assert np.abs(flown - expected).max() < 2e-2, np.abs(flown - expected).max()
    state, fine = start[None], []  # our model at 1/4800 s: 100 substeps per control step
    for rpm, w in zip(commands, forces, strict=True):
        state = fused_substeps(state, rpm[None], w[None], 100, 1 / 4800, CF2X, drag=False)
        fine.append(state[0, :3])
    assert np.abs(flown - np.array(fine)).max() < 1e-3, np.abs(flown - np.array(fine)).max()

    wrong_sign = np.abs(_replay(l2f, start, commands, -forces) - expected).max()
    swapped = np.abs(_replay(l2f, start, commands[:, [0, 1, 3, 2]], forces) - expected).max()
    assert wrong_sign > 0.5 and swapped > 0.5, (wrong_sign, swapped)


def test_the_hover_command_holds_l2f_s_crazyflie():
    backend = L2FBackend()  # L2F's own Crazyflie, rotor speed pinned to the command
    assert backend.l2f_model.mass == pytest.approx(L2F_MASS)
    assert backend.l2f_model.thrust_curve == pytest.approx(L2F_CURVE, rel=1e-5)
    backend.reset(make_state([0.0, 0.0, 1.0]))
    hover = np.full(4, _hover_rpm_by_hand())
    for _ in range(96):  # 2 s
        backend.step(hover, np.zeros(3))
    state = backend.state
    # zero net vertical acceleration: |v_z| < 1e-3 m/s after 2 s, |a_z| < 5e-4 m/s^2 (float32 leaves 2e-6
    # m/s); L2F's own hovering_throttle_relative, 0.726, would sink at 1.6 m/s^2. No drift, no rotation.
    assert abs(state[5]) < 1e-3 and np.abs(state[:3] - [0.0, 0.0, 1.0]).max() < 1e-3, state
    np.testing.assert_allclose(state[6:], [1.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0], atol=1e-6)


def test_a_body_force_gives_r_w_over_m_on_l2f_s_crazyflie():
    """One control step from a tilted attitude at rest, equal rotors (no torque): the force adds
    ``R(q) w / m`` to the acceleration, ``dt`` of it to the velocity and ``dt^2 / 2`` to the position."""
    q = euler_to_quat([0.3, -0.2, 0.5])
    start = make_state([0.0, 0.0, 1.0], quaternion=q)
    w = np.array([0.1, -0.05, 0.08])
    rpm = np.full(4, 14000.0)
    backend = L2FBackend()
    backend.reset(start)
    backend.step(rpm, np.zeros(3))
    without = backend.state
    backend.reset(start)
    backend.step(rpm, w)
    with_force = backend.state
    acceleration = quat_to_matrix(np.array(q)) @ w / L2F_MASS  # by hand, with L2F's mass
    np.testing.assert_allclose(with_force[3:6] - without[3:6], acceleration * DT, atol=1e-5)
    np.testing.assert_allclose(with_force[:3] - without[:3], acceleration * DT**2 / 2, atol=1e-6)
    np.testing.assert_allclose(with_force[6:], without[6:], atol=1e-6)  # a force at the centre: no torque


def test_the_env_s_disturbance_reaches_l2f():
    """The channel's force of the first step (a replayed sequence, as the evaluation sends it) moves
    L2F's drone by ``R(q) w / m dt`` more than the same step without it."""
    env = gym.make("QuadTrack-v0", backend="l2f", trajectory="traj1", disturbance_bound=0.2)
    w = np.array([0.15, -0.1, 0.05])
    try:
        env.reset(seed=4, options={"disturbance_sequence": np.array([w])})
        start = env.unwrapped.state
        _, _, _, _, info = env.step(np.zeros(4))
        pushed = env.unwrapped.state
        env.reset(seed=4, options={"disturbance_sequence": np.zeros((1, 3))})
        env.step(np.zeros(4))
        free = env.unwrapped.state
    finally:
        env.close()
    np.testing.assert_allclose(info["disturbance"], w, rtol=1e-6)
    expected = quat_to_matrix(start[6:10]) @ w / L2F_MASS * DT  # the attitude turns a little over the step
    np.testing.assert_allclose(pushed[3:6] - free[3:6], expected, rtol=0.05, atol=2e-4)


@pytest.mark.cpu_sensitive
def test_the_cascaded_controller_flies_traj1_on_l2f_s_crazyflie():
    env = gym.make("QuadTrack-v0", backend="l2f", trajectory="traj1")
    controller = CascadedController()
    costs = []
    try:
        for seed in (0, 1):
            obs, _ = env.reset(seed=seed)
            total, terminated, truncated = 0.0, False, False
            while not (terminated or truncated):
                obs, reward, terminated, truncated, _ = env.step(controller.predict(obs)[0])
                total -= reward
            assert not terminated, f"the controller failed on episode seed {seed}"
            costs.append(total)
    finally:
        env.close()
    assert max(costs) < 60, costs  # about 26 measured; a failure costs 1000


def test_l2f_s_rotor_lag_follows_its_time_constants():
    assert L2FBackend(rotor_time_constants="l2f").rotor_time_constants == pytest.approx((0.055455, 0.249394))
    backend = L2FBackend(rotor_time_constants=(0.0555, 0.2494))
    backend.reset(make_state([0.0, 0.0, 1.0]))
    x0 = backend.l2f_model.hover_rotor_speed(9.81)
    x_command = 1.0
    for _ in range(4):  # 1/12 s rising
        backend.step(np.full(4, 3.0e4), np.zeros(3))  # above L2F's maximum: x = 1
    x = backend.rotor_command(backend.rotor_speed)
    expected = x_command + (x0 - x_command) * math.exp(-(4 * DT) / 0.0555)
    np.testing.assert_allclose(x, expected, atol=1e-4)  # RK4 of a first-order lag at h / tau = 0.075


def test_a_batch_of_drones_steps_as_single_ones():
    rng = np.random.default_rng(5)
    starts = make_state(
        rng.normal(size=(2, 3)), rng.normal(size=(2, 3)), [1.0, 0.1, -0.1, 0.2], [0.1, 0.0, 0.2]
    )
    rpm, w = rng.uniform(12000, 17000, size=(2, 4)), rng.uniform(-0.1, 0.1, size=(2, 3))
    batch = L2FBackend(num_drones=2)
    batch.reset(starts)
    batch.step(rpm, w)
    for i in range(2):
        single = L2FBackend()
        single.reset(starts[i])
        single.step(rpm[i], w[i])
        np.testing.assert_array_equal(batch.state[i], single.state)


def test_the_shipped_rddpg_model_flies_on_l2f():
    from sb3_robust import RDDPG

    model = RDDPG.load("trained_agents/rddpg/QuadTrack-v0_1/QuadTrack-v0.zip", device="cpu")
    env = gym.make("QuadTrack-v0", backend="l2f", trajectory="traj1")
    try:
        obs, _ = env.reset(seed=0)
        for _ in range(48):
            action, _ = model.predict(obs, deterministic=True)
            obs, _, terminated, _, _ = env.step(action)
            assert np.all(np.isfinite(obs)) and not terminated
    finally:
        env.close()


def test_the_exported_onnx_and_c_policies_fly_l2f_as_the_torch_model_does(tmp_path):
    """Any of our policies flies L2F: the shipped model's ONNX and C exports act as it does there."""
    from sb3_robust import RDDPG
    from sb3_robust.export import CPolicy, OnnxPolicy, compile_shared, export_policy

    shipped = "trained_agents/rddpg/QuadTrack-v0_1/QuadTrack-v0.zip"
    model = RDDPG.load(shipped, device="cpu")
    (onnx_file,) = export_policy(f"rddpg:{shipped}", format="onnx", out=tmp_path / "onnx")
    sources = export_policy(f"rddpg:{shipped}", format="c", out=tmp_path / "c")
    c_source = next(path for path in sources if path.suffix == ".c")
    obs_dim, action_dim = model.observation_space.shape[0], model.action_space.shape[0]
    library = compile_shared([c_source], tmp_path / "c" / "libpolicy.so")
    exported = {"onnx": OnnxPolicy(onnx_file), "c": CPolicy(library, obs_dim, action_dim, "policy")}
    env = gym.make("QuadTrack-v0", backend="l2f", trajectory="traj1", disturbance="uniform")
    try:
        obs, _ = env.reset(seed=0)
        for _ in range(48):  # 1 s of closed loop on the torch model's own observations
            action, _ = model.predict(obs, deterministic=True)
            for policy in exported.values():
                np.testing.assert_allclose(policy.predict(obs)[0], action, rtol=0, atol=1e-5)
            obs, _, terminated, _, _ = env.step(action)
            assert not terminated
    finally:
        env.close()


def test_bad_input_and_a_missing_package_give_clear_errors(monkeypatch):
    with pytest.raises(ValueError, match="model must be one of"):
        L2FBackend(model="x500")
    with pytest.raises(ValueError, match="drag=False"):
        L2FBackend(model="ours", drag=True)
    with pytest.raises(ValueError, match="diverges"):
        L2FBackend(rotor_time_constants=(0.002, 0.2))
    with pytest.raises(ValueError, match="shape"):
        L2FBackend().step(np.zeros(3), np.zeros(3))
    with pytest.raises(NotImplementedError, match="model randomisation"):
        L2FBackend().set_model(CF2X)
    monkeypatch.setitem(sys.modules, "l2f", None)  # import l2f now raises ImportError
    with pytest.raises(ImportError, match=r"pip install l2f==2\.0\.18"):
        make_backend("l2f")
