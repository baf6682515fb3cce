"""Model randomisation (issue 42, goal 2): ``model_randomisation=dict(...)``, a model drawn at each reset.

The draws are checked against their ranges, a fixed draw's dynamics against hand-computed accelerations,
a seeded env against itself, the batch against the single env slot for slot, the default against the env
as it was (stored totals), the two backends against each other, and bad input against its message.
"""

import math

import gymnasium as gym
import numpy as np
import pytest
from episodes import controller_episode, vec_env_records

import gym_quad_adv
from gym_quad_adv.crazyflie import CF2X, HOVER_RPM, MAX_RPM, CrazyflieParams
from gym_quad_adv.model_randomisation import CRAZYFLIE_RANGES, KEYS, check_model_randomisation
from gym_quad_adv.quad_track import rpm_to_action
from gym_quad_adv.vector_env import QuadTrackVecEnv

pytestmark = pytest.mark.cpu_sensitive  # seeded numbers, compared across backends and with stored totals

RANGES = dict(CRAZYFLIE_RANGES)
DT, H, G = 1.0 / 48, 1.0 / 240, CF2X.gravity
AT_REST = {"position": [0.0, 0.0, 1.0], "velocity": [0.0] * 3, "attitude": [0.0] * 3, "body_rates": [0.0] * 3}


def _env(backend: str = "numpy", **kwargs):
    return gym.make("QuadTrack-v0", trajectory="hover", backend=backend, **kwargs)


def _draws(env, seed: int, episodes: int):
    env.reset(seed=seed)
    draws = [env.unwrapped.episode_model]
    for _ in range(episodes - 1):
        env.reset()
        draws.append(env.unwrapped.episode_model)
    return draws


def _vector(draw) -> np.ndarray:
    """A draw as its eight numbers: mass, inertia x3, thrust, torque factors, rise and fall (s)."""
    f = draw.factors
    return np.array([f["mass"], *f["inertia"], f["thrust"], f["torque"], *draw.rotor_time_constants])


def test_the_drawn_parameters_lie_in_their_ranges_and_differ_between_episodes():
    env = _env(model_randomisation=RANGES)
    draws = _draws(env, seed=5, episodes=50)
    low = np.array([RANGES[k][0] for k in ("mass", "inertia", "inertia", "inertia", "thrust", "torque")])
    high = np.array([RANGES[k][1] for k in ("mass", "inertia", "inertia", "inertia", "thrust", "torque")])
    vectors = np.array([_vector(d) for d in draws])
    assert np.all(vectors[:, :6] >= low) and np.all(vectors[:, :6] <= high)
    assert np.all((vectors[:, 6] >= 0.03) & (vectors[:, 6] <= 0.1))
    assert np.all((vectors[:, 7] >= 0.03) & (vectors[:, 7] <= 0.3))
    assert len({tuple(v) for v in vectors}) == 50  # every episode its own model, every number its own
    assert np.all(np.abs(np.diff(vectors, axis=0)) > 0)
    spread = vectors.max(axis=0) - vectors.min(axis=0)  # 50 uniform draws cover most of each range
    assert np.all(spread > 0.8 * np.concatenate([high - low, [0.07, 0.27]]))
    for draw, (m, jx, jy, jz, kt, kq, _, _) in zip(draws, vectors, strict=True):
        p = draw.params  # the factors applied to the nominal model, and nothing else changed
        assert p.mass == CF2X.mass * m and p.inertia == (1.4e-5 * jx, 1.4e-5 * jy, 2.17e-5 * jz)
        assert p.k_f == CF2X.k_f * kt and p.k_m == CF2X.k_m * kt * kq
        assert (p.arm_length, p.drag_xy, p.drag_z, p.gravity) == (0.0397, 9.1785e-7, 10.311e-7, 9.81)
        assert p.max_rpm == pytest.approx(MAX_RPM, rel=1e-12)  # the motors' top speed is the nominal's
    # the rotors were randomised with no rotor_time_constants given: the last drawn lag is simulated
    backend = env.unwrapped.backend
    assert backend._rotors is not None and backend.rotor_time_constants is None  # the nominal: none
    np.testing.assert_array_equal(backend.rotor_speed, np.full(4, draws[-1].params.hover_rpm))
    env.close()
    # the shared module-level model was never changed
    assert CF2X == CrazyflieParams() and CF2X.inertia == (1.4e-5, 1.4e-5, 2.17e-5)
    assert HOVER_RPM == CrazyflieParams().hover_rpm and gym_quad_adv.crazyflie.MAX_RPM == MAX_RPM


def test_the_env_is_nominal_without_randomisation_and_each_key_randomises_only_itself():
    env = _env()
    env.reset(seed=0)
    assert env.unwrapped.model_randomisation is None and env.unwrapped.episode_model is None
    assert env.unwrapped.backend.params is CF2X
    env.close()
    for key in KEYS:
        env = _env(model_randomisation={key: RANGES[key]})
        draw = _draws(env, seed=1, episodes=1)[0]
        factors = {k: v for k, v in draw.factors.items() if k != key}
        assert all(v == 1.0 or v == (1.0, 1.0, 1.0) for v in factors.values())
        if key.startswith("rotor"):
            other = draw.rotor_time_constants[1 if key == "rotor_rise" else 0]
            assert other == 0.0  # the nominal: no lag in that direction
        else:
            assert draw.rotor_time_constants is None
        env.close()


@pytest.mark.parametrize("backend", ["numpy", "pybullet"])
def test_a_fixed_mass_of_1_2_needs_1_2_times_the_hover_thrust(backend):
    """``mass=(1.2, 1.2)``, no drag, level at rest.

    By hand: at the nominal hover command ``a = 0`` the four motors give ``4 K_F H^2 = m g``, the drawn
    drone weighs ``1.2 m g``, so ``a_z = (m g - 1.2 m g) / (1.2 m) = -g / 6`` and one control step of five
    substeps ends at ``v_z = -5 h g / 6``. The command that hovers it gives 1.2 times the thrust:
    ``rpm = H sqrt(1.2)``, ``a = (sqrt(1.2) - 1) H / (MAX_RPM - H)``, and there ``a_z = 0``.
    """
    env = _env(backend, drag=False, model_randomisation={"mass": (1.2, 1.2)})
    env.reset(seed=0, options=AT_REST)
    draw = env.unwrapped.episode_model
    assert draw.params.mass == 1.2 * CF2X.mass and draw.params.hover_rpm == pytest.approx(
        math.sqrt(1.2) * HOVER_RPM, rel=1e-12
    )
    env.step(np.zeros(4))
    v_z = env.unwrapped.state[5]
    assert v_z == pytest.approx(-5 * H * G / 6, rel=1e-9)
    assert v_z / DT == pytest.approx(-0.2 / 1.2 * G, rel=1e-9)
    hover = (math.sqrt(1.2) - 1.0) * HOVER_RPM / (MAX_RPM - HOVER_RPM)
    assert rpm_to_action(math.sqrt(1.2) * HOVER_RPM) == pytest.approx(hover, rel=1e-12)
    env.reset(seed=0, options=AT_REST)
    for _ in range(3):
        env.step(np.full(4, hover))
    np.testing.assert_allclose(env.unwrapped.state[3:6], 0.0, atol=1e-12)
    np.testing.assert_allclose(env.unwrapped.state[:3], [0.0, 0.0, 1.0], atol=1e-12)
    env.close()


@pytest.mark.parametrize("backend", ["numpy", "pybullet"])
def test_fixed_thrust_torque_and_inertia_draws_give_the_hand_computed_accelerations(backend):
    """``thrust=(1.1, 1.1)``, ``torque=(0.5, 0.5)``, ``inertia=(2, 2)``, no drag, level at rest.

    By hand: the nominal hover command lifts ``1.1 m g``: ``a_z = 0.1 g``. Motors 1 and 3 (clockwise) at
    ``H + d``, 0 and 2 at ``H - d`` give the yaw torque ``K_M' (2 (H + d)^2 - 2 (H - d)^2) = 8 K_M' H d``
    with ``K_M' = 1.1 * 0.5 K_M`` (the torque factor is per newton of thrust), and no roll or pitch torque,
    so ``omega_z = 5 h 8 K_M' H d / (2 J_z)`` after one step, the total thrust ``1.1 K_F (4 H^2 + 4 d^2)``.
    """
    ranges = {"thrust": (1.1, 1.1), "torque": (0.5, 0.5), "inertia": (2.0, 2.0)}
    env = _env(backend, drag=False, model_randomisation=ranges)
    env.reset(seed=0, options=AT_REST)
    env.step(np.zeros(4))
    assert env.unwrapped.state[5] == pytest.approx(5 * H * 0.1 * G, rel=1e-9)
    env.reset(seed=0, options=AT_REST)
    d = 0.05 * HOVER_RPM
    env.step(rpm_to_action(np.array([HOVER_RPM - d, HOVER_RPM + d, HOVER_RPM - d, HOVER_RPM + d])))
    k_m = 1.1 * 0.5 * CF2X.k_m
    state = env.unwrapped.state
    assert state[12] == pytest.approx(5 * H * 8 * k_m * HOVER_RPM * d / (2 * 2.17e-5), rel=1e-9)
    np.testing.assert_allclose(state[10:12], 0.0, atol=1e-12)
    a_z = 1.1 * CF2X.k_f * 4 * (HOVER_RPM**2 + d**2) / CF2X.mass - G
    assert state[5] == pytest.approx(5 * H * a_z, rel=1e-9)
    env.close()


def test_randomised_rotor_time_constants_give_the_lagged_step_response():
    """``rotor_rise=(0.05, 0.05)``: from hover, a held full command covers ``1 - exp(-t / 0.05)``."""
    env = _env(model_randomisation={"rotor_rise": (0.05, 0.05), "rotor_fall": (0.2, 0.2)})
    env.reset(seed=0, options=AT_REST)
    assert env.unwrapped.episode_model.rotor_time_constants == (0.05, 0.2)
    env.step(np.ones(4))
    covered = (env.unwrapped.backend.rotor_speed - HOVER_RPM) / (MAX_RPM - HOVER_RPM)
    np.testing.assert_allclose(covered, 1.0 - math.exp(-DT / 0.05), rtol=1e-12)
    env.close()


def test_an_env_with_the_option_copies_and_pickles():
    """gymnasium copies the spec (its kwargs hold the ranges) and SB3's subprocesses pickle the env."""
    import copy
    import pickle

    env = gym.make("QuadTrack-v0", backend="numpy", model_randomisation=CRAZYFLIE_RANGES)
    env.reset(seed=0)
    assert env.spec.kwargs["model_randomisation"] == RANGES
    copy.deepcopy(env.spec)
    draw = pickle.loads(pickle.dumps(env.unwrapped.episode_model))
    assert draw == env.unwrapped.episode_model
    env.close()


def test_a_seeded_env_repeats_its_draws():
    first, second = _env(model_randomisation=RANGES), _env(model_randomisation=RANGES)
    a = [_vector(d) for d in _draws(first, seed=3, episodes=6)]
    b = [_vector(d) for d in _draws(second, seed=3, episodes=6)]
    np.testing.assert_array_equal(a, b)
    np.testing.assert_array_equal([_vector(d) for d in _draws(first, seed=3, episodes=6)], a)  # re-seeded
    other = [_vector(d) for d in _draws(second, seed=4, episodes=6)]
    assert not np.any(np.isclose(a, other))
    first.close(), second.close()


def test_the_first_episode_starts_as_the_nominal_envs_does():
    """The model is drawn after the target and the start: the same seed gives the same first start."""
    nominal, randomised = _env(), _env(model_randomisation=RANGES)
    for trajectory in ("random", "traj1"):
        obs, _ = nominal.reset(seed=9, options={"trajectory": trajectory})
        obs_r, _ = randomised.reset(seed=9, options={"trajectory": trajectory})
        np.testing.assert_array_equal(obs, obs_r)
    nominal.close(), randomised.close()


@pytest.mark.parametrize(
    ("backend", "expected"), [("pybullet", 100.5650480633312), ("numpy", 100.56504809528987)]
)
def test_the_default_is_the_env_without_randomisation_bit_for_bit(backend, expected):
    """``None`` (the default) is the env as it was; factors of exactly 1 run the option's code to the bit.

    ``expected``: the episode's total measured on the code before issue 42 (tests/test_rotor_dynamics.py).
    """
    default, total = controller_episode(backend=backend)
    assert len(default) == 480 and total == pytest.approx(expected, rel=1e-12)
    observations, none_total = controller_episode(backend=backend, model_randomisation=None)
    np.testing.assert_array_equal(observations, default)
    assert none_total == total
    ones = {key: (1.0, 1.0) for key in ("mass", "inertia", "thrust", "torque")}
    observations, ones_total = controller_episode(backend=backend, model_randomisation=ones)
    np.testing.assert_array_equal(observations, default)
    assert ones_total == total
    changed, _ = controller_episode(backend=backend, model_randomisation={"mass": (1.1, 1.1)})
    assert not np.array_equal(changed[: len(default)], default[: len(changed)])  # the option does change it


def test_the_two_backends_fly_the_same_drawn_models():
    """Three episodes of 1 s with random commands: the draws equal, the states within the backends' 1e-6."""
    rng = np.random.default_rng(4)
    numpy_env, pybullet_env = _env("numpy", model_randomisation=RANGES), _env(model_randomisation=RANGES)
    for episode in range(3):
        seed = 20 if episode == 0 else None
        numpy_env.reset(seed=seed)
        pybullet_env.reset(seed=seed)
        a, b = numpy_env.unwrapped.episode_model, pybullet_env.unwrapped.episode_model
        assert a == b
        for _ in range(48):
            action = rng.uniform(-0.05, 0.05, 4)
            numpy_env.step(action)
            pybullet_env.step(action)
        np.testing.assert_allclose(numpy_env.unwrapped.state, pybullet_env.unwrapped.state, atol=1e-6)
        np.testing.assert_allclose(
            numpy_env.unwrapped.backend.rotor_speed, pybullet_env.unwrapped.backend.rotor_speed, rtol=1e-9
        )
    numpy_env.close(), pybullet_env.close()


def test_the_vec_env_equals_single_envs_slot_for_slot_across_auto_resets():
    """Episodes of 20 steps: each slot draws its model at each of its resets, as ``reset(seed=10 + i)``."""
    n, episode, steps = 3, 20, 45
    rng = np.random.default_rng(3)
    actions = rng.uniform(-0.1, 0.1, size=(steps, n, 4))
    records = vec_env_records(actions, episode, model_randomisation=RANGES)
    obs, rewards, speeds, models = (records[k] for k in ("obs", "rewards", "speeds", "models"))
    assert not np.array_equal(models[0].mass, models[-1].mass)  # the auto-resets drew new models
    for i in range(n):
        env = gym.make(
            "QuadTrack-v0", trajectory="traj1", backend="numpy", model_randomisation=RANGES,
            max_episode_steps=episode,
        )  # fmt: skip
        o, _ = env.reset(seed=10 + i)
        np.testing.assert_array_equal(obs[0][i], o)
        for t in range(steps + 1):
            p = env.unwrapped.episode_model.params  # the slot flies the single env's drawn model
            m = models[t]
            assert (m.mass[i], m.k_f[i], m.k_m[i]) == (p.mass, p.k_f, p.k_m)
            assert tuple(m.inertia[:, i]) == p.inertia
            if t == steps:
                break
            o, r, terminated, truncated, _ = env.step(actions[t, i])
            assert not terminated and truncated == ((t + 1) % episode == 0)
            assert rewards[t][i] == np.float32(r)
            if truncated:
                o, _ = env.reset()
            np.testing.assert_array_equal(speeds[t][i], env.unwrapped.backend.rotor_speed)  # after the reset
            np.testing.assert_array_equal(obs[t + 1][i], o)
        env.close()


def test_the_training_envs_carry_the_option_and_the_evaluations_do_not():
    """rl-zoo3's ``env_kwargs`` reach the batch through ``from_env_fns``; the evaluation's env is nominal."""
    from stable_baselines3.common.env_util import make_vec_env

    from sb3_robust.evaluation.studies import env_factory

    venv = make_vec_env(
        "QuadTrack-v0", n_envs=2, seed=0, env_kwargs={"model_randomisation": RANGES},
        vec_env_cls=QuadTrackVecEnv.from_env_fns,
    )  # fmt: skip
    venv.reset()
    batch = venv.unwrapped
    assert batch._slots[0].model_randomisation == RANGES
    assert batch.backend.drone_models.mass[0] != batch.backend.drone_models.mass[1]
    venv.close()
    env = env_factory("QuadTrack-v0")("traj1", 0.2)  # what PaperEvalCallback and the benchmark fly
    env.reset(seed=0)
    assert env.unwrapped.model_randomisation is None and env.unwrapped.episode_model is None
    env.close()


BAD_INPUT = [
    ({"mass": (1.1, 0.9)}, r"\['mass'\] = \(1.1, 0.9\) has low > high; write it as \(0.9, 1.1\)"),
    ({"inertia": (0.8, float("nan"))}, r"model_randomisation\['inertia'\] .* has a non-finite bound"),
    ({"thrust": (float("-inf"), 1.0)}, r"model_randomisation\['thrust'\] .* has a non-finite bound"),
    ({"torque": (0.0, 1.2)}, r"model_randomisation\['torque'\] .* must be > 0 \(1 is the nominal model\)"),
    ({"mass": (-1.0, 1.0)}, r"model_randomisation\['mass'\] .* must be > 0"),
    ({"rotor_rise": (-0.01, 0.1)}, r"model_randomisation\['rotor_rise'\] .* must be >= 0 s \(0 is no lag\)"),
    ({"rotor_fall": (0.03,)}, r"\['rotor_fall'\] must be a \(low, high\) pair of time constants"),
    ({"mass": 1.1}, r"model_randomisation\['mass'\] must be a \(low, high\) pair of factors"),
    ({"mass": "0.9, 1.1"}, r"model_randomisation\['mass'\] must be a \(low, high\) pair"),
    ({"mass": (True, 1.1)}, r"model_randomisation\['mass'\] must be a \(low, high\) pair"),
    ({"masss": (0.9, 1.1)}, r"unknown key\(s\) \['masss'\]; the keys are \['mass', 'inertia'"),
    ({}, r"randomises nothing: pass None to switch it off"),
    ((0.9, 1.1), r"must be None \(off, the default\) or a dict of ranges such as dict\(mass=\(0.9, 1.2\)"),
    ("crazyflie", r"must be None \(off, the default\) or a dict of ranges"),
]  # fmt: skip


@pytest.mark.parametrize(("value", "message"), BAD_INPUT)
@pytest.mark.parametrize("where", ["check", "gym.make", "QuadTrackVecEnv"])
def test_bad_input_is_refused_with_the_key_and_the_fix(where, value, message):
    with pytest.raises(ValueError, match=message):
        if where == "check":
            check_model_randomisation(value)
        elif where == "gym.make":
            gym.make("QuadTrack-v0", backend="numpy", model_randomisation=value)
        else:
            QuadTrackVecEnv(2, model_randomisation=value)


def test_set_model_refuses_what_it_cannot_change():
    from dataclasses import replace

    from gym_quad_adv.physics import make_backend

    backend = make_backend("numpy", num_drones=2)
    with pytest.raises(ValueError, match=r"arm_length is 0\.05, the backend's 0\.0397"):
        backend.set_model(replace(CF2X, arm_length=0.05), index=[0])
    with pytest.raises(ValueError, match=r"needs a gym_quad_adv\.crazyflie\.CrazyflieParams"):
        backend.set_model({"mass": 0.03})
    pybullet = make_backend("pybullet")
    with pytest.raises(ValueError, match="set_model takes no index"):
        pybullet.set_model(CF2X, index=[0])
    pybullet.close()
