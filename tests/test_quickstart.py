"""The quickstart's verdict says plainly whether a model flies: no failure, and at most 2x the controller."""

import pandas as pd

from sb3_robust.quickstart import verdict


def _summary(mean: float, failure_rate: float) -> pd.DataFrame:
    return pd.DataFrame(
        {
            "trajectory": ["traj1", "traj1"],
            "policy": ["quickstart", "controller"],
            "mean": [mean, 100.0],
            "failure_rate": [failure_rate, 0.0],
        }
    )


def test_the_verdict_tells_flying_loose_and_failing_apart():
    assert verdict(_summary(180.0, 0.0), "quickstart") == (
        "traj1: quickstart flies every episode, cost 180 (1.80x the controller's)."
    )
    assert "flies every episode but loosely: cost 250, 2.50x" in verdict(_summary(250.0, 0.0), "quickstart")
    # one failure in 500 episodes reads as 0.2 %, never as 0 %
    assert "does NOT fly every episode yet: 0.2% of its episodes fail" in verdict(
        _summary(150.0, 0.002), "quickstart"
    )


def _wind(failure_rates: dict[str, float], flown: dict[str, float]) -> pd.DataFrame:
    rows = []
    for trajectory in ("traj1", "traj2"):
        for policy in ("quickstart", "controller"):
            rows.append(
                {"condition": "constant", "bound": 0.1, "trajectory": trajectory, "policy": policy,
                 "failure_rate": failure_rates[policy], "episodes": 10, "flown_mean_cost": flown[policy]}
            )  # fmt: skip
    return pd.DataFrame(rows)


def test_the_wind_verdict_pools_the_trajectories_and_names_failures_first():
    from sb3_robust.quickstart import wind_verdict

    flies = _wind({"quickstart": 0.0, "controller": 0.0}, {"quickstart": 300.0, "controller": 150.0})
    assert wind_verdict(flies, "quickstart") == (
        "constant: quickstart flies every episode, flown cost 300 (2.00x the controller's 150; "
        "the controller fails 0 of 20)."
    )
    # 1 of 10 episodes on each trajectory: 2 of 20, and the flown cost is over the 18 that fly
    some = _wind({"quickstart": 0.1, "controller": 0.0}, {"quickstart": 450.0, "controller": 150.0})
    assert wind_verdict(some, "quickstart").startswith(
        "constant: quickstart 2 of 20 episodes fail, flown cost 450 (3.00x"
    )
    none = _wind({"quickstart": 1.0, "controller": 0.0}, {"quickstart": float("nan"), "controller": 150.0})
    assert wind_verdict(none, "quickstart") == (
        "constant: quickstart fails every episode (the controller fails 0 of 20)."
    )
