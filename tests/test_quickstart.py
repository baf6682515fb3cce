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
