"""The attacker's learning curve: its checkpoints fly the same episodes, and its budget is read off it."""

import numpy as np
import pandas as pd
import pytest

import gym_quad_adv
from sb3_robust.evaluation import env_factory, evaluate
from sb3_robust.evaluation.attack_curve import attack_curve, converged_budget
from sb3_robust.evaluation.policy_specs import parse_policies


def _curve(failures, costs):
    return pd.DataFrame({"steps": 5000 * np.arange(len(costs)), "failure_rate": failures, "mean_cost": costs})


def test_the_budget_is_the_first_checkpoint_after_which_the_attack_stops_improving():
    # the failure rate settles at 15 000 steps, the cost at 10 000: the budget is 15 000
    curve = _curve([0.0, 0.2, 0.5, 0.8, 0.82, 0.8], [100.0, 900.0, 2000.0, 2050.0, 2100.0, 2000.0])
    assert converged_budget(curve) == 15000
    # an attack that improves up to its last checkpoint has not converged: the budget is the last one
    assert converged_budget(_curve([0.0, 0.2, 0.4], [100.0, 200.0, 400.0])) == 10000
    # one that never moves converged at once
    assert converged_budget(_curve([0.0, 0.0, 0.0], [100.0, 101.0, 99.0])) == 0


def test_step_zero_is_the_nominal_flight_and_each_checkpoint_is_measured():
    controller = parse_policies(["controller"], gym_quad_adv.make_quad_track())["controller"][0]
    make_env = env_factory("QuadTrack-v0")
    curve = attack_curve(
        controller, make_env, bound=0.1, budget=200, every=100, n_episodes=2, learning_starts=100
    )
    assert curve["steps"].tolist() == [0, 100, 200]
    nominal, _ = evaluate(
        {"c": [controller]}, make_env, trajectories=["traj1"], n_episodes=2, disturbance="none",
        bound=0.1, seed=0, record=(), progress=False, backend="batched",
    )  # fmt: skip
    assert curve["mean_cost"].iloc[0] == pytest.approx(nominal["cost"].mean(), rel=1e-9)
    assert curve["failure_rate"].iloc[0] == 0.0
    # an attacker of 100 steps already pushes: the controller's cost rises above its nominal flight
    assert (curve["mean_cost"].iloc[1:] > curve["mean_cost"].iloc[0]).all()


def test_a_checkpoint_interval_beyond_the_budget_is_refused():
    controller = parse_policies(["controller"], gym_quad_adv.make_quad_track())["controller"][0]
    with pytest.raises(ValueError, match="every <= budget"):
        attack_curve(controller, env_factory("QuadTrack-v0"), budget=100, every=200)
