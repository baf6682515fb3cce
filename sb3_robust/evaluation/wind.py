"""The wind a user meets: forces that persist, at the training bound, beside the paper's i.i.d. forces.

The paper's test draws the force anew at every control step (48 Hz), i.i.d. uniform per axis: it averages
out within a few steps, and every learned policy passes it. A real wind persists. Each condition here is
a disturbance model of :mod:`gym_quad_adv.disturbances`, inside the same box ``[-bound, bound]^3`` (the
training bound, 0.1 N, by default), flown on common random numbers like the protocol:

==================  ==================================================================================
condition           the force ``w``
==================  ==================================================================================
``iid``             the paper's: i.i.d. ``U(-bound, bound)`` per axis and step
``constant``        one ``U(-bound, bound)`` draw per axis, held the whole episode (a steady push in a
                    random direction)
``gusts 0.5 s``     piecewise constant, a fresh draw after geometric hold times of mean 0.5 s
``gusts 2 s``       the same with a mean hold of 2 s (a slowly varying wind)
``sine <f> Hz``     ``bound * sin(2 pi f t + phase_i)`` per axis, random phases, ``f`` in :data:`FREQUENCIES`
==================  ==================================================================================

Failures are reported apart from costs: the cost of a failed episode holds the failure penalty and
measures how soon the drone fell, not how well it tracked, so :func:`summarize_wind` gives the mean cost
of the episodes that fly to the end beside the failure rate. :func:`controller_calibration` states, per
condition, the largest bound (of :data:`CALIBRATION_BOUNDS`) at which the controller survives every episode.

    python -m sb3_robust.evaluation.wind controller rddpg:trained_agents/rddpg --out runs/wind
"""

from __future__ import annotations

import argparse
import sys
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import pandas as pd
import torch

from sb3_robust.common.atomic_files import atomic_write
from sb3_robust.evaluation.policy_specs import parse_policies_on
from sb3_robust.evaluation.studies import PolicySet, env_factory, evaluate

__all__ = [
    "CALIBRATION_BOUNDS",
    "FREQUENCIES",
    "controller_calibration",
    "summarize_wind",
    "wind_conditions",
    "wind_study",
]

#: the sinusoids' frequencies in Hz: from a slow sway to the closed loop's own band
FREQUENCIES = (0.2, 0.5, 1.0, 2.0, 5.0)
#: the bounds (N) at which the controller's survival is tried, per condition
CALIBRATION_BOUNDS = (0.1, 0.15, 0.2, 0.25, 0.3, 0.4, 0.5)


def wind_conditions() -> dict[str, tuple[str, dict[str, Any]]]:
    """``{condition: (disturbance model, its keyword arguments)}``, in the order of the tables."""
    conditions: dict[str, tuple[str, dict[str, Any]]] = {
        "iid": ("uniform", {}),
        "constant": ("constant", {}),
        "gusts 0.5 s": ("gusts", {"mean_hold_steps": 24}),
        "gusts 2 s": ("gusts", {"mean_hold_steps": 96}),
    }
    for frequency in FREQUENCIES:
        conditions[f"sine {frequency:g} Hz"] = ("sinusoid", {"frequency": frequency})
    return conditions


def wind_study(
    policies: PolicySet,
    bound: float = 0.1,
    n_episodes: int = 50,
    trajectories: Sequence[str] = ("traj1", "traj2"),
    seed: int = 0,
    env_id: str = "QuadTrack-v0",
    conditions: Sequence[str] | None = None,
) -> pd.DataFrame:
    """Every policy under every condition: one row per episode, with ``condition`` and ``bound``."""
    tables = []
    for name, (model, kwargs) in wind_conditions().items():
        if conditions is not None and name not in conditions:
            continue
        table, _ = evaluate(
            policies,
            env_factory(env_id),
            trajectories=trajectories,
            n_episodes=n_episodes,
            disturbance=model,
            disturbance_kwargs=kwargs,
            bound=bound,
            seed=seed,
            columns={"condition": name, "bound": bound},
            record=(),
            progress=False,
            backend="batched",
        )
        tables.append(table)
    return pd.concat(tables, ignore_index=True)


def summarize_wind(episodes: pd.DataFrame) -> pd.DataFrame:
    """Per (condition, trajectory, policy): the failure rate, and the mean cost of the flown episodes."""
    keys = ["condition", "bound", "trajectory", "policy"]
    grouped = episodes.groupby(keys, sort=False)
    summary = grouped["failed"].mean().rename("failure_rate").to_frame()
    summary["episodes"] = grouped.size()
    summary["flown_mean_cost"] = episodes[~episodes["failed"]].groupby(keys, sort=False)["cost"].mean()
    return summary.reset_index()


def controller_calibration(
    controller: PolicySet, n_episodes: int = 50, trajectories: Sequence[str] = ("traj1", "traj2")
) -> pd.DataFrame:
    """Per condition, the largest bound of :data:`CALIBRATION_BOUNDS` at which no episode fails."""
    rows = []
    for name in wind_conditions():
        survived = 0.0
        for bound in CALIBRATION_BOUNDS:
            episodes = wind_study(controller, bound, n_episodes, trajectories, conditions=[name])
            if episodes["failed"].any():
                break
            survived = bound
        rows.append({"condition": name, "controller_survives_up_to_N": survived})
    return pd.DataFrame(rows)


def _write_csv(table: pd.DataFrame, path: Path) -> None:
    """``table`` as CSV at ``path``, whole or absent (a temporary file renamed into place)."""
    with atomic_write(path, "w", newline="") as handle:
        table.to_csv(handle, index=False)


def main(argv: Sequence[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="python -m sb3_robust.evaluation.wind", description=__doc__,
                                     formatter_class=argparse.RawDescriptionHelpFormatter)  # fmt: skip
    parser.add_argument("policies", nargs="+", help="policy specs, as for python -m sb3_robust.benchmark")
    parser.add_argument("--bound", type=float, default=0.1, help="force bound in N (default 0.1, training's)")
    parser.add_argument("--episodes", type=int, default=50, help="episodes per condition and trajectory")
    parser.add_argument("--calibrate", action="store_true", help="also the controller's surviving bounds")
    parser.add_argument("--out", type=Path, default=Path("runs/wind"))
    args = parser.parse_args(argv)
    torch.set_num_threads(1)  # small networks on batches of 20 to 500: a second thread only spins
    if args.episodes < 1 or not args.bound > 0:
        parser.error("--episodes must be >= 1 and --bound > 0")
    import gym_quad_adv  # noqa: F401  (registers QuadTrack-v0: a zoo log folder's models are found by its id)

    try:
        policies = parse_policies_on("QuadTrack-v0", args.policies)
        controller = parse_policies_on("QuadTrack-v0", ["controller"])
    except (ValueError, FileNotFoundError) as error:
        print(f"error: {error}", file=sys.stderr)
        return 2
    args.out.mkdir(parents=True, exist_ok=True)
    episodes = wind_study(policies, args.bound, args.episodes)
    _write_csv(episodes, args.out / "episodes.csv")
    summary = summarize_wind(episodes)
    _write_csv(summary, args.out / "summary.csv")
    print(summary.to_markdown(index=False, floatfmt=".3g"))
    if args.calibrate:
        calibration = controller_calibration(controller)
        _write_csv(calibration, args.out / "calibration.csv")
        print(calibration.to_markdown(index=False))
    return 0


if __name__ == "__main__":
    sys.exit(main())
