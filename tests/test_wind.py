"""The wind study: persistent forces at the training bound, with failures apart from costs."""

import numpy as np
import pandas as pd

import gym_quad_adv
from sb3_robust.evaluation import env_factory, evaluate
from sb3_robust.evaluation.policy_specs import parse_policies
from sb3_robust.evaluation.wind import FREQUENCIES, summarize_wind, wind_conditions, wind_study


def test_the_conditions_are_the_paper_s_beside_persistent_winds():
    conditions = wind_conditions()
    assert conditions["iid"] == ("uniform", {})  # the paper's own test, for comparison
    assert [c for c in conditions if c.startswith("sine")] == [f"sine {f:g} Hz" for f in FREQUENCIES]
    assert conditions["gusts 2 s"] == ("gusts", {"mean_hold_steps": 96})  # 2 s at 48 Hz


def test_the_summary_keeps_failed_episodes_out_of_the_cost():
    episodes = pd.DataFrame(
        {
            "condition": ["constant"] * 4,
            "bound": [0.1] * 4,
            "trajectory": ["traj1"] * 4,
            "policy": ["p"] * 4,
            "cost": [100.0, 200.0, 3000.0, 5000.0],
            "failed": [False, False, True, True],
        }
    )
    (row,) = summarize_wind(episodes).to_dict("records")
    assert row["failure_rate"] == 0.5 and row["episodes"] == 4
    assert row["flown_mean_cost"] == 150.0  # (100 + 200) / 2: a crash's cost is not a tracking cost


def test_the_iid_condition_is_the_protocol_and_a_steady_push_costs_the_controller_more():
    controller = parse_policies(["controller"], gym_quad_adv.make_quad_track())
    episodes = wind_study(
        controller, bound=0.1, n_episodes=3, trajectories=["traj1"], conditions=["iid", "constant"]
    )
    protocol, _ = evaluate(
        controller, env_factory("QuadTrack-v0"), trajectories=["traj1"], n_episodes=3, disturbance="uniform",
        bound=0.1, seed=0, record=(), progress=False, backend="batched",
    )  # fmt: skip
    iid = episodes[episodes["condition"] == "iid"]
    np.testing.assert_allclose(iid["cost"].to_numpy(), protocol["cost"].to_numpy(), rtol=1e-12)
    steady = episodes[episodes["condition"] == "constant"]
    assert not episodes["failed"].any()
    # a push that persists moves the stateless controller off the track: it costs more than i.i.d. forces
    assert steady["cost"].mean() > 2 * iid["cost"].mean()


def test_a_crashed_drone_leaves_the_batch_without_a_zero_quaternion_warning():
    """Ended slots show the policy a drone hovering on its target, not zeros the controller divides by."""
    import warnings

    controller = parse_policies(["controller"], gym_quad_adv.make_quad_track())
    with warnings.catch_warnings():
        warnings.simplefilter("error", RuntimeWarning)  # numpy's "invalid value in divide" fails the test
        episodes = wind_study(
            controller, bound=0.5, n_episodes=4, trajectories=["traj1"], conditions=["constant"]
        )
    # a steady 0.5 N push is 5x the controller's calibrated bound: its drones fall, at different steps
    assert episodes["failed"].any() and episodes["length"].nunique() > 1
