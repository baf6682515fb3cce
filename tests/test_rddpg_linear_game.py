r"""RDDPG finds the analytic saddle point of LinearGame-v0: gains, costs and critic.

The game: the default plant ``A = 1.05, B = D = Q = R = 1`` at ``eta = 1.45`` and ``gamma = 0.9``. It is
one where the adversary matters: against the saddle adversary ``mu*`` the plain LQR user costs
``1.58 J*`` (asserted below), so a learner that ignores the adversary fails. ``gamma = 0.9`` (a 10-step
horizon) lets the critic's bootstrap converge in a few thousand steps on one core; ``eta = 1.45`` is the
largest round value with ``J(pi_LQR, mu*) >= 1.5 J*``. The adversary's curvature
``eta^2 - gamma D'PD = 0.28`` is small, which is what makes the adversary's learning delicate.

The setting (network sizes, learning rates, noise) is the benchmark's,
``benchmarks/linear_game_convergence.py``, which explains each choice and draws the convergence
figure of ``docs/modules/rddpg.md``.
"""

from __future__ import annotations

import importlib.util
import pathlib

import pytest
import torch as th

from gym_quad_adv.linear_game import LinearGameEnv, linear_policy_value

SPEC = importlib.util.spec_from_file_location(
    "linear_game_convergence",
    pathlib.Path(__file__).resolve().parents[1] / "benchmarks" / "linear_game_convergence.py",
)
bench = importlib.util.module_from_spec(SPEC)
SPEC.loader.exec_module(bench)

pytestmark = pytest.mark.cpu_sensitive  # a seeded training run, held to tolerances
ETA = 1.45
STEPS = 3000


def test_the_game_is_one_where_the_adversary_matters() -> None:
    game = LinearGameEnv()
    saddle = game.saddle_point(ETA, bench.GAMMA)
    lqr = game.saddle_point(1e6, bench.GAMMA)  # eta -> infinity: the plain LQR user
    j_lqr = linear_policy_value(game, lqr.K_user, saddle.K_adversary, ETA, bench.GAMMA)[0, 0]
    assert j_lqr / saddle.P[0, 0] >= 1.5
    assert 0 < ETA**2 - bench.GAMMA * saddle.P[0, 0] < 0.3  # a weakly concave adversary problem


@pytest.fixture(scope="module")
def trained() -> tuple:
    th.set_num_threads(1)
    game = LinearGameEnv()
    saddle = game.saddle_point(ETA, bench.GAMMA)
    model = bench.make_model(ETA, seed=0)
    model.learn(STEPS)
    return model, game, saddle


def test_gains_approach_the_riccati_gains(trained: tuple) -> None:
    model, _, saddle = trained
    k_user, k_adversary = bench.fitted_gains(model)
    # K_user* = -0.979, K_adversary* = 0.466. Seeds 0-3 at 3000 steps deviated by at most 0.058 (user)
    # and 0.044 (adversary); the adversary's gain is the sensitive one (see the module docstring)
    assert k_user == pytest.approx(saddle.K_user[0, 0], abs=0.08)
    assert k_adversary == pytest.approx(saddle.K_adversary[0, 0], abs=0.1)


def test_costs_bracket_the_saddle_value(trained: tuple) -> None:
    model, game, saddle = trained
    ratio_user, ratio_adversary = bench.cost_ratios(game, saddle, *bench.fitted_gains(model))
    # Within 2 % of the saddle value from each side. (The other sides, J(pi, mu*) >= J* >= J(pi*, mu), hold
    # for any pi and mu at a saddle point: the next test checks that property on the analytic solution.)
    assert ratio_user <= 1.02
    assert ratio_adversary >= 0.98


def test_the_riccati_saddle_point_is_a_saddle_of_the_policy_values() -> None:
    game = LinearGameEnv()
    saddle = game.saddle_point(ETA, bench.GAMMA)
    k_user, k_adversary = saddle.K_user[0, 0], saddle.K_adversary[0, 0]
    assert bench.cost_ratios(game, saddle, k_user, k_adversary) == pytest.approx((1.0, 1.0), abs=1e-9)
    for factor in (0.8, 1.2):  # any other user costs more against mu*, any other adversary gets less
        ratio_user, _ = bench.cost_ratios(game, saddle, factor * k_user, k_adversary)
        _, ratio_adversary = bench.cost_ratios(game, saddle, k_user, factor * k_adversary)
        assert ratio_user > 1.0 + 1e-3 and ratio_adversary < 1.0 - 1e-3


def test_critic_matches_the_analytic_q(trained: tuple) -> None:
    model, game, saddle = trained
    # 5-16 % over seeds 0-3 at 3000 steps (docs/modules/rddpg.md)
    assert bench.critic_error(model, game, saddle) < 0.2
