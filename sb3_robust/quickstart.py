"""``make quickstart``: train RDDPG with the learning-to-fly recipe briefly, then evaluate it beside the
shipped RDDPG model and the classical controller.

The main job on 2 CPU cores (``python -m sb3_robust.quickstart --help``):

1. train RDDPG on ``QuadTrack-v0`` through the zoo entry point with the recipe of
   ``hyperparams/rddpg.yml``, at a short budget (``--timesteps``), exactly as
   ``python -m sb3_robust.train --algo rddpg --env QuadTrack-v0 -n <timesteps>`` does; the run folder is
   ``<out>/logs/rddpg/QuadTrack-v0_<n>``, and its ``best_model.zip`` is the model the recipe keeps;
2. evaluate that model, the shipped RDDPG model (``trained_agents/rddpg/QuadTrack-v0_1``) and the
   controller with ``python -m sb3_robust.benchmark`` on the paper's env: Traj (1) and Traj (2) under
   uniform +-0.2 N forces and nominal, on common random numbers;
3. say plainly whether the short-budget model flies (no failed episode) and how far it is from the
   controller.
"""

from __future__ import annotations

import argparse
import time
from collections.abc import Sequence
from pathlib import Path

import pandas as pd

__all__ = ["SHIPPED_RDDPG", "main", "verdict"]

#: the shipped RDDPG model of the recipe (seed 1), in rl-zoo3's layout
SHIPPED_RDDPG = Path(__file__).resolve().parent.parent / "trained_agents" / "rddpg" / "QuadTrack-v0_1"


def verdict(summary: pd.DataFrame, label: str, reference: str = "controller") -> str:
    """One plain sentence per trajectory: does ``label`` fly, and its cost against ``reference``'s."""
    lines = []
    for trajectory, group in summary.groupby("trajectory", sort=False):
        row = group.set_index("policy")
        mean, failures = row.loc[label, "mean"], row.loc[label, "failure_rate"]
        ratio = mean / row.loc[reference, "mean"]
        if failures > 0:
            lines.append(
                f"{trajectory}: {label} does NOT fly every episode yet: {failures:.0%} of its episodes fail "
                f"(cost {mean:.0f}, {ratio:.1f}x the {reference}'s)."
            )
        else:
            lines.append(
                f"{trajectory}: {label} flies every episode, cost {mean:.0f} "
                f"({ratio:.2f}x the {reference}'s)."
            )
    return "\n".join(lines)


def main(argv: Sequence[str] | None = None) -> None:
    parser = argparse.ArgumentParser(
        prog="python -m sb3_robust.quickstart",
        description="Train RDDPG with the recipe briefly and evaluate it (make quickstart).",
    )
    parser.add_argument("--timesteps", type=int, default=150_000, help="training env steps (default 150000)")
    parser.add_argument("--episodes", type=int, default=100, help="evaluation episodes per trajectory")
    # seed 1 is the shipped seed 1's: its best in-training model came at 150 000 steps (seed 0 does not
    # fly yet at this budget; docs/guide/learning_to_fly.md, the quickstart)
    parser.add_argument("--seed", type=int, default=1, help="training seed (default 1)")
    parser.add_argument("--out", type=Path, default=Path("runs/quickstart"), help="output folder")
    args = parser.parse_args(argv)
    if args.timesteps < 1 or args.episodes < 1:
        parser.error("--timesteps and --episodes must be positive")

    from sb3_robust import benchmark, train
    from sb3_robust.zoo.ship import newest_run

    logs = args.out / "logs"
    print(
        f"1/2 Training RDDPG on QuadTrack-v0 with the recipe (hyperparams/rddpg.yml), {args.timesteps} steps"
    )
    start = time.perf_counter()
    train.main(
        [
            "--algo", "rddpg", "--env", "QuadTrack-v0", "-n", str(args.timesteps), "-f", str(logs),
            "--seed", str(args.seed), "--num-threads", "1", "--eval-freq", "-1", "--log-interval", "-2",
            "--progress",
        ]
    )  # fmt: skip
    run = newest_run(logs / "rddpg")
    model = run / "best_model.zip"
    if not model.is_file():
        model = run / "QuadTrack-v0.zip"
    print(f"trained in {time.perf_counter() - start:.0f} s; evaluating {model}")

    shipped = SHIPPED_RDDPG / "QuadTrack-v0.zip"
    specs = [f"quickstart=rddpg:{model}", "controller"]
    if shipped.is_file():
        specs.insert(1, f"shipped=rddpg:{shipped}")
    else:
        print(f"(no shipped model at {shipped}: evaluating the new model and the controller only)")
    out = args.out / "benchmark"
    print(f"2/2 Evaluating on Traj (1) and Traj (2), {args.episodes} episodes each, +-0.2 N and nominal")
    benchmark.main(
        [*specs, "--episodes", str(args.episodes), "--studies", "nominal", "--out", str(out), "--no-progress"]
    )
    for condition, folder in (("under uniform +-0.2 N forces", "protocol"), ("nominal", "nominal")):
        summary = pd.read_csv(out / folder / "summary.csv")
        print(f"\nVerdict, {condition}:")
        for label in ("quickstart", "shipped"):
            if label in set(summary["policy"]):
                print(verdict(summary, label))
    print(f"\nTables and figures: {out}/report.md")


if __name__ == "__main__":
    main()
