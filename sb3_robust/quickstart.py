"""``make quickstart``: train the default RDDPG, judge it against the classical controller, show it fly.

The main job on 2 CPU cores (``python -m sb3_robust.quickstart --help``):

1. train RDDPG on ``QuadTrack-v0`` with its recommended setting, ``hyperparams/rddpg.yml`` (the paper's
   game at eta = 10 on 20 batched drones, its full budget), exactly as ``python -m sb3_robust.train --algo
   rddpg --env QuadTrack-v0`` does; the run folder is ``<out>/logs/rddpg/QuadTrack-v0_<n>`` and the model
   judged is its final one, ``QuadTrack-v0.zip``;
2. evaluate it beside the controller and the observer-fed controller (``controller_dob``) on the
   paper's protocol (``python -m sb3_robust.benchmark``: Traj (1) and Traj (2) under i.i.d. uniform
   +-0.2 N forces and nominal, on common random numbers) and in the wind at 0.1 N
   (``python -m sb3_robust.evaluation.wind``: forces that persist, gusts and sinusoids);
3. say plainly where it stands against the controller (failures first, then the cost) and write the
   animation of its flight beside the controller's.
"""

from __future__ import annotations

import argparse
import time
from collections.abc import Sequence
from pathlib import Path

import pandas as pd

from sb3_robust import benchmark, train
from sb3_robust.evaluation import video, wind
from sb3_robust.evaluation.report import percent
from sb3_robust.zoo.ship import newest_run

__all__ = ["FLIES_WITHIN", "main", "verdict", "wind_verdict"]

#: a model "flies" when no episode fails and its mean cost is at most this many times the controller's
FLIES_WITHIN = 2.0


def verdict(summary: pd.DataFrame, label: str, reference: str = "controller") -> str:
    """One plain sentence per trajectory: does ``label`` fly, and its cost against ``reference``'s."""
    lines = []
    for trajectory, group in summary.groupby("trajectory", sort=False):
        row = group.set_index("policy")
        mean, failures = row.loc[label, "mean"], row.loc[label, "failure_rate"]
        ratio = mean / row.loc[reference, "mean"]
        if failures > 0:
            lines.append(
                f"{trajectory}: {label} does NOT fly every episode yet: {percent(failures)} of its episodes "
                f"fail (cost {mean:.0f}, {ratio:.1f}x the {reference}'s)."
            )
        elif ratio > FLIES_WITHIN:
            lines.append(
                f"{trajectory}: {label} flies every episode but loosely: cost {mean:.0f}, {ratio:.2f}x the "
                f"{reference}'s (more than {FLIES_WITHIN:g}x)."
            )
        else:
            lines.append(
                f"{trajectory}: {label} flies every episode, cost {mean:.0f} "
                f"({ratio:.2f}x the {reference}'s)."
            )
    return "\n".join(lines)


def wind_verdict(summary: pd.DataFrame, label: str, reference: str = "controller") -> str:
    """Per wind condition (both trajectories pooled): ``label``'s failures, then its flown cost's ratio.

    ``summary`` is :func:`~sb3_robust.evaluation.wind.summarize_wind`'s table. The flown cost is the mean
    over the episodes that fly to the end; a condition that ``label`` fails is named first.
    """
    pooled = summary.assign(failed=summary["failure_rate"] * summary["episodes"])
    pooled = pooled.assign(flown_total=pooled["flown_mean_cost"] * (pooled["episodes"] - pooled["failed"]))
    table = pooled.groupby(["condition", "policy"], sort=False)[["failed", "episodes", "flown_total"]].sum()
    lines = []
    for condition in dict.fromkeys(summary["condition"]):
        own, ref = table.loc[(condition, label)], table.loc[(condition, reference)]
        # the mean cost over the flown episodes (none flown: nan, and the sentence says so instead)
        flown, ref_flown = (
            row["flown_total"] / max(row["episodes"] - row["failed"], 1) for row in (own, ref)
        )
        failed = f"{int(own['failed'])} of {int(own['episodes'])} episodes fail"
        ref_says = f"the {reference} fails {int(ref['failed'])} of {int(ref['episodes'])}"
        if own["failed"] == own["episodes"]:
            lines.append(f"{condition}: {label} fails every episode ({ref_says}).")
            continue
        cost = f"flown cost {flown:.0f}" + (
            f" ({flown / ref_flown:.2f}x the {reference}'s {ref_flown:.0f}; {ref_says})"
            if ref["failed"] < ref["episodes"]
            else f" ({ref_says})"
        )
        lines.append(
            f"{condition}: {label} {'flies every episode' if own['failed'] == 0 else failed}, {cost}."
        )
    return "\n".join(lines)


def main(argv: Sequence[str] | None = None) -> None:
    parser = argparse.ArgumentParser(
        prog="python -m sb3_robust.quickstart",
        description="Train RDDPG with the full recipe, judge it, film it (make quickstart).",
    )
    parser.add_argument(
        "--timesteps", type=int, default=None, help="training env steps (default: the yml's, 450000)"
    )
    parser.add_argument("--episodes", type=int, default=100, help="protocol episodes per trajectory")
    parser.add_argument(
        "--wind-episodes", type=int, default=10, help="wind episodes per condition and trajectory"
    )
    parser.add_argument("--seed", type=int, default=1, help="training seed (default 1)")
    parser.add_argument("--out", type=Path, default=Path("runs/quickstart"), help="output folder")
    args = parser.parse_args(argv)
    if (args.timesteps is not None and args.timesteps < 1) or args.episodes < 1 or args.wind_episodes < 1:
        parser.error("--timesteps, --episodes and --wind-episodes must be positive")

    logs = args.out / "logs"
    budget = "its full budget" if args.timesteps is None else f"{args.timesteps} steps"
    print(f"1/4 Training RDDPG on QuadTrack-v0 with its default setting (hyperparams/rddpg.yml), {budget}")
    start = time.perf_counter()
    steps = [] if args.timesteps is None else ["-n", str(args.timesteps)]
    train.main(
        [
            "--algo", "rddpg", "--env", "QuadTrack-v0", *steps, "-f", str(logs), "--seed", str(args.seed),
            "--num-threads", "1", "--eval-freq", "-1", "--log-interval", "-2", "--progress",
        ]
    )  # fmt: skip
    model = newest_run(logs / "rddpg") / "QuadTrack-v0.zip"  # the final model, not a checkpoint picked
    print(f"trained in {time.perf_counter() - start:.0f} s; evaluating {model}")

    specs = [f"quickstart=rddpg:{model}", "controller", "controller_dob"]  # the plain and observer-fed
    out = args.out / "benchmark"
    print(
        f"2/4 The paper's protocol: Traj (1) and Traj (2), {args.episodes} episodes each, +-0.2 N and nominal"
    )
    benchmark.main(
        [*specs, "--episodes", str(args.episodes), "--studies", "nominal", "--out", str(out), "--no-progress"]
    )
    for condition, folder in (("under i.i.d. uniform +-0.2 N forces", "protocol"), ("nominal", "nominal")):
        print(f"\nVerdict, {condition}:")
        summary = pd.read_csv(out / folder / "summary.csv")
        print(verdict(summary, "quickstart"))
        print(verdict(summary, "quickstart", reference="controller_dob"))
    print(f"\nTables and figures: {out}/report.md")

    print(f"3/4 The wind at 0.1 N: {args.wind_episodes} episodes per condition and trajectory")
    wind_out = args.out / "wind"
    wind.main([*specs, "--bound", "0.1", "--episodes", str(args.wind_episodes), "--out", str(wind_out)])
    print("\nVerdict, in the wind at 0.1 N:")
    wind_summary = pd.read_csv(wind_out / "summary.csv")
    print(wind_verdict(wind_summary, "quickstart"))
    print("\nAgainst the controller with the disturbance observer fed forward:")
    print(wind_verdict(wind_summary, "quickstart", reference="controller_dob"))

    print("4/4 Filming the new model beside the controller on Traj (1) under +-0.2 N")
    animation = args.out / "fly_traj1.gif"
    video.main([f"quickstart=rddpg:{model}", "controller", "--seconds", "6", "--out", str(animation)])
    print(f"The animation: {animation}")
    print(f"Done in {time.perf_counter() - start:.0f} s (training, evaluation and the animation).")


if __name__ == "__main__":
    main()
