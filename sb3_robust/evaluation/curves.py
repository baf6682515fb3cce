"""Learning curves from the runs' ``evaluations.csv`` files (written by :class:`PaperEvalCallback`).

``python -m sb3_robust.evaluation.curves <folder> [<folder> ...] --out <stem>`` finds every
``<algo>/<env>_<seed>/evaluations.csv`` below the folders (rl-zoo3's layout) and draws the paper's cost
against env steps and against training wall-clock time: one panel per force condition, one colour per
algorithm, the median over seeds as a line and the range over seeds as a band.
"""

from __future__ import annotations

import argparse
from collections.abc import Sequence
from pathlib import Path

import matplotlib.pyplot as plt
import pandas as pd
import yaml

from sb3_robust.evaluation.report import save_figure

__all__ = ["load_curves", "main", "plot_learning_curves"]


def _seed(run: Path) -> int:
    """The run's ``--seed`` from rl-zoo3's ``args.yml``, else the number in its folder name."""
    from sb3_robust.zoo.ship import read_run_args

    for args_file in run.glob("*/args.yml"):
        try:
            return int(read_run_args(args_file)["seed"])
        except (yaml.YAMLError, KeyError, TypeError, ValueError):
            continue
    suffix = run.name.rsplit("_", 1)[-1]
    return int(suffix) if suffix.isdigit() else 0


def load_curves(folders: Sequence[str | Path]) -> pd.DataFrame:
    """Every ``evaluations.csv`` below ``folders``, with ``algo`` (the folder above the run) and ``seed``."""
    frames = []
    for folder in folders:
        for path in sorted(Path(folder).glob("**/evaluations.csv")):
            frame = pd.read_csv(path)
            frame["algo"] = path.parent.parent.name
            frame["seed"] = _seed(path.parent)
            frames.append(frame)
    if not frames:
        raise ValueError(f"no evaluations.csv found below {[str(f) for f in folders]}")
    return pd.concat(frames, ignore_index=True)


def plot_learning_curves(
    curves: pd.DataFrame,
    stem: str | Path,
    title: str = "QuadTrack-v0",
    references: dict[float, float] | None = None,
) -> list[Path]:
    """Cost (mean over both trajectories) against steps and against minutes, median and range over seeds.

    :param references: ``{bound: cost}`` drawn as a dashed line per panel (the controller's, for example).
    """
    per_run = curves.groupby(["algo", "seed", "bound", "steps"], as_index=False).agg(
        cost=("mean_cost", "mean"), seconds=("seconds", "max"), failure_rate=("failure_rate", "mean")
    )
    bounds = sorted(per_run["bound"].unique())
    fig, axes = plt.subplots(len(bounds), 2, figsize=(11, 3.6 * len(bounds)), squeeze=False)
    colours = plt.rcParams["axes.prop_cycle"].by_key()["color"]
    for row, bound in enumerate(bounds):
        for k, (algo, group) in enumerate(per_run[per_run["bound"] == bound].groupby("algo")):
            table = group.pivot_table(index="steps", columns="seed", values="cost")
            minutes = group.pivot_table(index="steps", columns="seed", values="seconds").median(axis=1) / 60
            median, low, high = table.median(axis=1), table.min(axis=1), table.max(axis=1)
            label = f"{algo.upper()} ({table.shape[1]} seeds)"
            for col, x in enumerate((table.index.to_numpy(), minutes.to_numpy())):
                ax = axes[row, col]
                ax.plot(x, median, color=colours[k % len(colours)], label=label)
                ax.fill_between(x, low, high, color=colours[k % len(colours)], alpha=0.2)
        condition = "nominal" if bound == 0 else f"uniform +-{bound:g} N"
        reference = (references or {}).get(float(bound))
        for col, xlabel in enumerate(("env steps", "training wall-clock (min, median over seeds)")):
            ax = axes[row, col]
            if reference is not None:
                ax.axhline(reference, color="black", linestyle="--", linewidth=1, label="controller")
            ax.set_yscale("log")
            ax.set_xlabel(xlabel)
            ax.set_ylabel("episode cost (mean of Traj 1, 2)")
            ax.set_title(f"{title}, {condition}")
            ax.grid(True, which="both", alpha=0.3)
        axes[row, 0].legend()
    fig.tight_layout()
    paths = save_figure(fig, stem, formats=("png",))
    plt.close(fig)
    return paths


def main(argv: Sequence[str] | None = None) -> None:
    parser = argparse.ArgumentParser(prog="python -m sb3_robust.evaluation.curves", description=__doc__)
    parser.add_argument("folders", nargs="+", help="folders holding <algo>/<env>_<seed>/evaluations.csv")
    parser.add_argument("--out", default="runs/learning_curves", help="figure stem (writes <stem>.png)")
    parser.add_argument(
        "--reference",
        nargs="*",
        default=[],
        metavar="BOUND:COST",
        help="a dashed reference line per condition, e.g. 0:13.0 0.2:110.1 (the controller's costs)",
    )
    args = parser.parse_args(argv)
    references = {}
    for item in args.reference:
        bound, sep, cost = item.partition(":")
        try:
            references[float(bound)] = float(cost)
        except ValueError:
            parser.error(f"--reference takes BOUND:COST pairs such as 0.2:110.1, got {item!r}")
        if not sep:
            parser.error(f"--reference takes BOUND:COST pairs such as 0.2:110.1, got {item!r}")
    curves = load_curves(args.folders)
    for path in plot_learning_curves(curves, args.out, references=references):
        print(f"wrote {path}")
    last = curves.sort_values("steps").groupby(["algo", "seed", "bound", "trajectory"]).tail(1)
    print(last.drop(columns=["median_cost"]).to_string(index=False, float_format=lambda v: f"{v:.4g}"))


if __name__ == "__main__":
    main()
