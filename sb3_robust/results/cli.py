"""``python -m sb3_robust.results``: the options, the controller's reference run, then the page."""

from __future__ import annotations

import argparse
import subprocess
import sys
from collections.abc import Sequence
from pathlib import Path

from sb3_robust.reproduce import STUDY_NAME
from sb3_robust.results.data import controller_reference, kept_trials, load_per_seed, study_trials
from sb3_robust.results.page import TITLE, write_page

__all__ = ["main"]


def build_parser() -> argparse.ArgumentParser:
    from sb3_robust import results  # the package's docstring is the help; it imports this module

    parser = argparse.ArgumentParser(
        prog="python -m sb3_robust.results",
        description=results.__doc__,
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    parser.add_argument("--storage", default="runs/comparison/study.log", help="the make reproduce study")
    parser.add_argument("--study-name", default=STUDY_NAME)
    parser.add_argument(
        "--shipped", default="trained_agents", help="the grid's shipped models (rl-zoo3 layout)"
    )
    parser.add_argument("--page", default="docs/guide/results.md")
    parser.add_argument("--title", default=TITLE, help="the page's heading")
    parser.add_argument("--figures", default="docs/_static/results")
    parser.add_argument(
        "--controller",
        default="runs/controller",
        help="the controller's benchmark output; evaluated there (a minute or so) when missing",
    )
    parser.add_argument("--no-controller", action="store_true", help="leave the controller out")
    parser.add_argument(
        "--robustness", default="trained_agents/robustness", help="the output of make robustness"
    )
    parser.add_argument("--episodes", type=int, default=500, help="the controller's episodes")
    return parser


def _evaluate_controller(out: Path, episodes: int) -> None:
    command = [sys.executable, "-m", "sb3_robust.benchmark", "controller", "--episodes", str(episodes)]
    command += ["--studies", "nominal", "--out", str(out), "--no-progress"]
    subprocess.run(command, check=True, stdout=subprocess.DEVNULL)


def main(argv: Sequence[str] | None = None) -> int:
    args = build_parser().parse_args(argv)
    controller_out = None if args.no_controller else Path(args.controller)
    if controller_out is not None and not (controller_out / "nominal" / "summary.csv").is_file():
        _evaluate_controller(controller_out, args.episodes)
    shipped = Path(args.shipped)
    per_seed, trials = load_per_seed(study_trials(args.storage, args.study_name), shipped)
    trials = kept_trials(trials, shipped)
    page = write_page(
        per_seed,
        trials,
        Path(args.page),
        Path(args.figures),
        controller_reference(controller_out),
        Path(args.robustness),
        title=args.title,
    )
    print(f"wrote {page} and {args.figures}/")
    return 0
