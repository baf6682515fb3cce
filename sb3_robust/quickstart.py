"""``make quickstart``: train RDDPG with the full recipe on the batched env, evaluate it beside the
shipped RDDPG model and the classical controller, and show it fly.

The main job on 2 CPU cores (``python -m sb3_robust.quickstart --help``):

1. train RDDPG on ``QuadTrack-v0`` through the zoo entry point with the recipe of
   ``hyperparams/rddpg.yml`` (20 batched drones, its full budget, the in-training evaluation on the
   second core), exactly as ``python -m sb3_robust.train --algo rddpg --env QuadTrack-v0`` does; the run
   folder is ``<out>/logs/rddpg/QuadTrack-v0_<n>``, and its ``best_model.zip`` is the model the recipe
   keeps;
2. evaluate that model, the shipped RDDPG model (``trained_agents/rddpg/QuadTrack-v0_1``) and the
   controller with ``python -m sb3_robust.benchmark`` on the paper's env: Traj (1) and Traj (2) under
   uniform +-0.2 N forces and nominal, on common random numbers;
3. say plainly whether the model flies (no failed episode under the forces, and a cost at most twice the
   controller's) and write the animation of its flight beside the controller's.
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


#: a model "flies" when no episode fails and its mean cost is at most this many times the controller's
FLIES_WITHIN = 2.0


def verdict(summary: pd.DataFrame, label: str, reference: str = "controller") -> str:
    """One plain sentence per trajectory: does ``label`` fly, and its cost against ``reference``'s."""
    from sb3_robust.evaluation.report import percent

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


def main(argv: Sequence[str] | None = None) -> None:
    parser = argparse.ArgumentParser(
        prog="python -m sb3_robust.quickstart",
        description="Train RDDPG with the full recipe, judge it, film it (make quickstart).",
    )
    parser.add_argument(
        "--timesteps", type=int, default=None, help="training env steps (default: the recipe's, 300000)"
    )
    parser.add_argument("--episodes", type=int, default=100, help="evaluation episodes per trajectory")
    parser.add_argument("--seed", type=int, default=1, help="training seed (default 1)")
    parser.add_argument("--out", type=Path, default=Path("runs/quickstart"), help="output folder")
    args = parser.parse_args(argv)
    if (args.timesteps is not None and args.timesteps < 1) or args.episodes < 1:
        parser.error("--timesteps and --episodes must be positive")

    from sb3_robust import benchmark, train
    from sb3_robust.zoo.ship import newest_run

    logs = args.out / "logs"
    budget = "its full budget" if args.timesteps is None else f"{args.timesteps} steps"
    print(f"1/3 Training RDDPG on QuadTrack-v0 with the recipe (hyperparams/rddpg.yml), {budget}")
    start = time.perf_counter()
    steps = [] if args.timesteps is None else ["-n", str(args.timesteps)]
    train.main(
        [
            "--algo", "rddpg", "--env", "QuadTrack-v0", *steps, "-f", str(logs), "--seed", str(args.seed),
            "--num-threads", "1", "--eval-freq", "-1", "--log-interval", "-2", "--progress",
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
    print(f"2/3 Evaluating on Traj (1) and Traj (2), {args.episodes} episodes each, +-0.2 N and nominal")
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
    print("3/3 Filming the new model beside the controller on Traj (1) under +-0.2 N")
    from sb3_robust.evaluation import video

    animation = args.out / "fly_traj1.gif"
    video.main([f"quickstart=rddpg:{model}", "controller", "--seconds", "6", "--out", str(animation)])
    print(f"The animation: {animation}")
    print(f"Done in {time.perf_counter() - start:.0f} s (training, evaluation and the animation).")


if __name__ == "__main__":
    main()
