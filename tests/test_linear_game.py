"""LinearGame-v0: its saddle point against brute-force value iteration, and its channel."""

import gymnasium as gym
import numpy as np
import pytest

import gym_quad_adv  # noqa: F401  (registers the env ids)
from gym_quad_adv.linear_game import DEFAULT_ETA, LinearGameEnv, linear_policy_value, riccati_fixed_point

pytestmark = (
    pytest.mark.cpu_sensitive
)  # seeded or stored numbers: make test runs these under another CPU's kernels too


def brute_force_value_iteration(a, b, d, q, r, eta, gamma, iters=150, n=81):
    """Tabular min-max value iteration on a grid (scalar game), independent of any Riccati algebra."""
    xs = np.linspace(-2.0, 2.0, n)
    us = np.linspace(-4.0, 4.0, 2 * n - 1)
    ws = np.linspace(-2.0, 2.0, n)
    V = np.zeros_like(xs)
    X, U, W = np.meshgrid(xs, us, ws, indexing="ij")
    X_next = a * X + b * U + d * W
    stage = q * X**2 + r * U**2 - eta**2 * W**2
    for _ in range(iters):
        # quadratic extrapolation outside the grid: fit V = p x^2 on the grid each sweep
        p = np.sum(V * xs**2) / np.sum(xs**4)
        V_next = np.where(np.abs(X_next) <= 2.0, np.interp(X_next, xs, V), p * X_next**2)
        V = np.min(np.max(stage + gamma * V_next, axis=2), axis=1)
    return xs, V


def test_saddle_point_matches_brute_force_value_iteration():
    env = LinearGameEnv()
    sp = env.saddle_point(DEFAULT_ETA, gamma=0.9)
    xs, V = brute_force_value_iteration(1.05, 1.0, 1.0, 1.0, 1.0, DEFAULT_ETA, 0.9)
    p_fit = np.sum(V * xs**2) / np.sum(xs**4)
    assert p_fit == pytest.approx(sp.P[0, 0], rel=0.02)
    inner = np.abs(xs) <= 1.0
    np.testing.assert_allclose(V[inner], sp.P[0, 0] * xs[inner] ** 2, atol=0.03)


def test_scipy_solution_agrees_with_fixed_point_iteration_on_a_2d_game():
    A = np.array([[1.0, 0.1], [0.0, 0.9]])
    B = np.array([[0.0], [0.5]])
    D = np.array([[0.3], [0.1]])
    env = LinearGameEnv(A=A, B=B, D=D, Q=np.eye(2), R=np.array([[0.5]]))
    sp = env.saddle_point(eta=3.0, gamma=0.95)
    P_fp = riccati_fixed_point(A, B, D, np.eye(2), np.array([[0.5]]), 3.0, 0.95)
    np.testing.assert_allclose(sp.P, P_fp, rtol=1e-7)


def test_saddle_property_and_the_adversary_matters():
    env = LinearGameEnv()
    eta, gamma = DEFAULT_ETA, 0.99
    sp = env.saddle_point(eta, gamma)
    J_star = sp.P[0, 0]
    np.testing.assert_allclose(linear_policy_value(env, sp.K_user, sp.K_adversary, eta, gamma), sp.P)
    lqr_user = env.saddle_point(1e6, gamma).K_user
    J_lqr = linear_policy_value(env, lqr_user, sp.K_adversary, eta, gamma)[0, 0]
    assert J_lqr >= 1.5 * J_star  # the yardstick can fail an algorithm that ignores the adversary
    for dk in (-0.1, 0.1):  # J(pi*, mu) <= J* <= J(pi, mu*)
        assert linear_policy_value(env, sp.K_user + dk, sp.K_adversary, eta, gamma)[0, 0] >= J_star
        assert linear_policy_value(env, sp.K_user, sp.K_adversary + dk, eta, gamma)[0, 0] <= J_star


def test_q_value_is_the_bellman_backup_of_the_value():
    env = LinearGameEnv()
    sp = env.saddle_point(DEFAULT_ETA, 0.99)
    x, u, w = np.array([[0.7]]), np.array([[-0.2]]), np.array([[0.3]])
    x_next = 1.05 * 0.7 - 0.2 + 0.3
    expected = 0.7**2 + 0.2**2 - DEFAULT_ETA**2 * 0.3**2 + 0.99 * sp.P[0, 0] * x_next**2
    assert sp.q_value(x, u, w, env)[0] == pytest.approx(expected)
    # at the saddle actions Q(x, K x, L x) = V(x)
    q_star = sp.q_value(x, x @ sp.K_user.T, x @ sp.K_adversary.T, env)[0]
    assert q_star == pytest.approx(sp.P[0, 0] * 0.49)


def test_below_the_attenuation_level_is_a_clear_error():
    with pytest.raises(ValueError, match="eta"):
        LinearGameEnv().saddle_point(eta=1.0)


def test_channel_applies_the_adversary_and_reports_it():
    env = gym.make("LinearGame-v0")
    env.reset(seed=0, options={"state": [0.5]})
    obs, reward, *_, info = env.step(np.array([-0.1, 0.4]))
    assert obs[0] == pytest.approx(1.05 * 0.5 - 0.1 + 0.4, rel=1e-6)
    assert reward == pytest.approx(-(0.25 + 0.01))
    np.testing.assert_allclose(info["disturbance"], [0.4])
    assert env.get_wrapper_attr("disturbance_space").shape == (1,)


@pytest.mark.parametrize("kwargs", [{"A": [[1.0, 0.0]]}, {"R": [[-1.0]]}, {"u_max": 0.0}])
def test_bad_matrices_are_rejected_at_make(kwargs):
    with pytest.raises(ValueError):
        gym.make("LinearGame-v0", **kwargs)
