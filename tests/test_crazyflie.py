"""The Crazyflie model in the pybullet backend: constants, forces, torques, frames and integration."""

import numpy as np
import pybullet
import pytest
from scipy.spatial.transform import Rotation

from gym_quad_adv.crazyflie import CF2X, HOVER_RPM, MAX_RPM, rotor_drag, rotor_wrench
from gym_quad_adv.physics import make_backend, make_state, reference_substep
from gym_quad_adv.physics.base import (
    canonical_quaternion,
    euler_angles,
    euler_to_quat,
    quat_to_euler,
    quat_to_matrix,
    quat_wxyz_to_xyzw,
    quat_xyzw_to_wxyz,
    rotate,
)
from gym_quad_adv.physics.pybullet_backend import _drag_gain, _rotor_mixer

pytestmark = (
    pytest.mark.cpu_sensitive
)  # seeded or stored numbers: make test runs these under another CPU's kernels too

DT = 1.0 / 48.0
G = CF2X.gravity
MASS = CF2X.mass
INERTIA = np.array(CF2X.inertia)
HALF_ARM = CF2X.arm_length / np.sqrt(2.0)


@pytest.fixture(scope="module")
def bare():
    """A drag-free backend (the state is reset by each test)."""
    backend = make_backend("pybullet", drag=False)
    yield backend
    backend.close()


@pytest.fixture(scope="module")
def dragged():
    backend = make_backend("pybullet", drag=True)
    yield backend
    backend.close()


def _quat(rpy):
    return euler_to_quat(np.asarray(rpy, dtype=float))


def test_derived_constants_are_the_papers():
    assert MAX_RPM == pytest.approx(21713.714, abs=1e-3)
    assert HOVER_RPM == pytest.approx(14475.8, abs=0.05)
    assert 4 * CF2X.k_f * HOVER_RPM**2 == pytest.approx(MASS * G, rel=1e-12)


def test_the_loaded_body_has_the_models_mass_and_inertia(bare):
    mass, _, inertia = pybullet.getDynamicsInfo(bare.body_id, -1, physicsClientId=bare.client_id)[:3]
    assert mass == pytest.approx(0.027)
    np.testing.assert_allclose(inertia, [1.4e-5, 1.4e-5, 2.17e-5], rtol=1e-9)
    # damping is off: a coasting body keeps its velocity exactly (no gravity effect on x, y)
    bare.reset(make_state([0, 0, 1], [1.0, -2.0, 0.0]))
    bare.step(np.zeros(4), np.zeros(3))
    np.testing.assert_allclose(bare.state[3:5], [1.0, -2.0], atol=1e-12)


def test_hover_rpm_holds_altitude_for_two_seconds(dragged):
    dragged.reset(make_state([0.3, -0.2, 1.0]))
    for _ in range(96):
        dragged.step(np.full(4, HOVER_RPM), np.zeros(3))
    state = dragged.state
    np.testing.assert_allclose(state[0:3], [0.3, -0.2, 1.0], atol=1e-6)
    np.testing.assert_allclose(state[3:6], 0.0, atol=1e-6)


def test_motors_off_free_fall_follows_gravity(bare):
    z0, steps = 10.0, 48  # one second
    bare.reset(make_state([0, 0, z0]))
    for _ in range(steps):
        bare.step(np.zeros(4), np.zeros(3))
    t = steps * DT
    n, h = steps * 5, DT / 5
    z, vz = bare.state[2], bare.state[5]
    assert z == pytest.approx(z0 - G * t**2 / 2, abs=G * h * t)  # continuous law, to the Euler error
    assert z == pytest.approx(z0 - G * h**2 * n * (n + 1) / 2, abs=1e-9)  # semi-implicit Euler, exactly
    assert vz == pytest.approx(-G * t, abs=1e-9)


@pytest.mark.parametrize("axis", [0, 1, 2])
def test_a_body_frame_force_accelerates_along_that_body_axis(bare, axis):
    rpy = [0.9, -0.4, 2.1]  # rotated, so body and world axes differ
    force = np.zeros(3)
    force[axis] = 0.05
    bare.reset(make_state([0, 0, 1], quaternion=_quat(rpy)))
    bare.step(np.zeros(4), force)  # motors off, drag off: w and gravity only
    rotation = Rotation.from_euler("xyz", rpy).as_matrix()  # R = Rz Ry Rx
    expected = rotation[:, axis] * (0.05 / MASS) - np.array([0.0, 0.0, G])
    np.testing.assert_allclose(bare.state[3:6] / DT, expected, rtol=1e-9, atol=1e-9)
    # the attitude is untouched by a force at the centre of mass
    np.testing.assert_allclose(bare.state[10:13], 0.0, atol=1e-12)


@pytest.mark.parametrize(
    ("motors", "axis", "documented"),
    [
        ((2, 3), 0, "left motors faster: positive roll (right side down)"),
        ((1, 2), 1, "back motors faster: positive pitch (nose down)"),
        ((1, 3), 2, "clockwise motors faster: positive yaw (counter-clockwise)"),
    ],
)
def test_differential_rpm_gives_the_documented_torque(bare, motors, axis, documented):
    rpm = np.full(4, HOVER_RPM)
    rpm[list(motors)] += 500.0
    rpm[[i for i in range(4) if i not in motors]] -= 500.0
    sq = rpm**2
    torque_by_hand = [
        HALF_ARM * CF2X.k_f * (-sq[0] - sq[1] + sq[2] + sq[3]),
        HALF_ARM * CF2X.k_f * (-sq[0] + sq[1] + sq[2] - sq[3]),
        CF2X.k_m * (-sq[0] + sq[1] - sq[2] + sq[3]),
    ]
    np.testing.assert_allclose(rotor_wrench(rpm)[1], torque_by_hand, rtol=1e-12, atol=1e-15)
    assert torque_by_hand[axis] > 0, documented
    # rotated drone, so the check is of body rates, not world ones; gyroscopic terms vanish on one axis
    bare.reset(make_state([0, 0, 1], quaternion=_quat([0.5, 0.3, -1.2])))
    bare.step(rpm, np.zeros(3))
    omega = bare.state[10:13]
    expected = np.zeros(3)
    expected[axis] = torque_by_hand[axis] / INERTIA[axis] * DT  # angular acceleration = tau / I
    np.testing.assert_allclose(omega, expected, rtol=1e-9, atol=1e-9)


def test_the_applied_wrench_is_rotor_wrench_and_rotor_drag():
    rng = np.random.default_rng(0)
    rpm = rng.uniform(0, MAX_RPM, size=(10, 4))
    force, torque = rotor_wrench(rpm)
    np.testing.assert_allclose((rpm**2) @ _rotor_mixer(CF2X).T, np.hstack([force, torque]), rtol=1e-12)
    v_body = rng.normal(size=(10, 3))
    drag = np.array(_drag_gain(CF2X)) * rpm.sum(axis=1, keepdims=True) * v_body
    np.testing.assert_allclose(drag, rotor_drag(rpm, v_body), rtol=1e-12)


def test_drag_opposes_the_body_velocity(dragged):
    velocity = np.array([2.0, -1.0, 0.5])
    rpy = [0.2, 0.0, 0.7]
    dragged.reset(make_state([0, 0, 1], velocity, _quat(rpy)))
    dragged.step(np.full(4, HOVER_RPM), np.zeros(3))
    rotation = Rotation.from_euler("xyz", rpy).as_matrix()
    drag_body = rotor_drag(np.full(4, HOVER_RPM), rotation.T @ velocity)
    assert np.all(drag_body * (rotation.T @ velocity) < 0)
    expected = velocity + DT * (rotation @ drag_body) / MASS  # drag, plus tilted hover thrust and gravity:
    expected += DT * (rotation[:, 2] * MASS * G - np.array([0, 0, MASS * G])) / MASS
    np.testing.assert_allclose(dragged.state[3:6], expected, atol=2e-4)  # drag changes within the step


@pytest.mark.parametrize("drag", [False, True])
def test_pybullet_integrates_like_the_reference_substep(drag):
    backend = make_backend("pybullet", drag=drag)
    rng = np.random.default_rng(1)
    state = make_state([0.1, -0.2, 1.0], [0.3, 0.1, -0.2], _quat([0.2, -0.1, 0.4]), [1.0, -2.0, 0.5])
    backend.reset(state)
    reference = state.copy()
    for _ in range(96):  # 2 s of random inputs around hover
        rpm = HOVER_RPM * (1 + rng.uniform(-0.05, 0.05, 4))
        w = rng.uniform(-0.1, 0.1, 3)
        backend.step(rpm, w)
        for _ in range(5):
            reference = reference_substep(reference, rpm, w, drag=drag)
    backend.close()
    reference[6:10] = canonical_quaternion(reference[6:10])
    np.testing.assert_allclose(backend.state, reference, atol=1e-9)


def test_reset_sets_the_state_and_rejects_bad_ones(bare):
    state = make_state([1, 2, 3], [0.1, 0.2, 0.3], _quat([0.1, 0.2, 0.3]), [0.4, -0.5, 0.6])
    bare.reset(state)
    np.testing.assert_allclose(bare.state, state, atol=1e-12)
    np.testing.assert_allclose(bare.state_list(), state, atol=1e-12)
    with pytest.raises(ValueError, match="finite"):
        bare.reset(np.full(13, np.nan))
    with pytest.raises(ValueError, match="shape"):
        bare.reset(np.zeros(12))


def test_quaternion_helpers_agree_with_scipy():
    """The hot path's helpers (kept for speed, see physics/base.py) are scipy's Rotation to 1e-12."""
    rng = np.random.default_rng(2)
    rotations = Rotation.random(1024, random_state=3)
    q = quat_xyzw_to_wxyz(rotations.as_quat())
    np.testing.assert_array_equal(q, rotations.as_quat(scalar_first=True))
    np.testing.assert_allclose(quat_wxyz_to_xyzw(q), rotations.as_quat())
    np.testing.assert_allclose(quat_to_matrix(q), rotations.as_matrix(), rtol=0, atol=1e-12)
    np.testing.assert_allclose(quat_to_euler(q), rotations.as_euler("xyz"), rtol=0, atol=1e-12)
    rpy = rng.uniform([-3, -1.5, -3], [3, 1.5, 3], size=(1024, 3))
    expected = canonical_quaternion(Rotation.from_euler("xyz", rpy).as_quat(scalar_first=True))
    np.testing.assert_allclose(canonical_quaternion(euler_to_quat(rpy)), expected, rtol=0, atol=1e-12)
    for i in range(0, 1024, 64):  # one list of floats, math's functions: the single env's reset
        one = euler_to_quat(rpy[i].tolist())
        assert all(type(x) is float for x in one)
        np.testing.assert_allclose(canonical_quaternion(one), expected[i], rtol=0, atol=1e-12)
    assert np.all(canonical_quaternion(-q)[:, 0] >= 0)


def test_rotate_and_the_angles_agree_with_scipy_on_arrays_and_on_floats():
    rotations = Rotation.random(20, random_state=4)
    q = quat_xyzw_to_wxyz(rotations.as_quat())
    v = np.random.default_rng(5).normal(size=(20, 3))
    for inverse, expected in ((False, rotations.apply(v)), (True, rotations.apply(v, inverse=True))):
        np.testing.assert_allclose(
            np.stack(rotate(tuple(q.T), tuple(v.T), inverse), axis=1), expected, atol=1e-12
        )
        for i in range(20):  # one vector as plain floats: the pybullet backend's path
            np.testing.assert_allclose(rotate(q[i].tolist(), v[i].tolist(), inverse), expected[i], atol=1e-12)
    for i in range(20):
        angles = euler_angles(*q[i].tolist())
        assert all(type(a) is float for a in angles)
        np.testing.assert_allclose(angles, rotations[i].as_euler("xyz"), rtol=0, atol=1e-12)
        np.testing.assert_allclose(
            canonical_quaternion(euler_to_quat(list(angles))), canonical_quaternion(q[i]), atol=1e-12
        )
