"""``python -m sb3_robust.robustness`` (``make robustness``): the robustness studies on the shipped models.

One ``python -m sb3_robust.benchmark`` command over the controller and, per algorithm of the comparison,
its shipped models of ``--seeds`` (several models under one label are that algorithm's seeds):

* ``sweep``: the protocol at force bounds from 0 to 0.4 N (:data:`SWEEP_BOUNDS`);
* ``attack``: a fresh TD3 attacker trained against each frozen policy, within the protocol's bound;
* ``l2``: the empirical L2 gain from hover against the frequency of a sinusoidal force;
* ``mismatch``: the simulated drone's mass and K_F scaled, at zero disturbance.

It writes the benchmark's tables and figures to ``--out`` (default ``trained_agents/robustness``, shipped
beside the models), each study's folder with the ``command.txt`` that wrote it, where ``make results``
reads them. A later run with other ``--studies`` replaces only those studies' folders.

    python -m sb3_robust.robustness                          # seed 1 of every algorithm, all four studies
    python -m sb3_robust.robustness --seeds 1 2 3 4 5 --studies sweep mismatch
"""

from __future__ import annotations

import argparse
import sys
from collections.abc import Sequence
from pathlib import Path

from sb3_robust import benchmark
from sb3_robust.evaluation import report
from sb3_robust.reproduce import ALGORITHMS, ENV, shipped_folder

__all__ = ["STUDIES", "main", "policy_specs"]

#: the robustness studies of the benchmark, in the order of the results page
STUDIES = ("sweep", "attack", "l2", "mismatch")
DEFAULT_OUT = Path("trained_agents/robustness")
#: twice the paper's 0.2 N: where every policy, the controller included, starts to fail
SWEEP_BOUNDS = (0.0, 0.05, 0.1, 0.15, 0.2, 0.25, 0.3, 0.35, 0.4)


def policy_specs(shipped: Path, seeds: Sequence[int], algos: Sequence[str] = ALGORITHMS) -> list[str]:
    """``controller`` and ``<algo>=<algo>:<model>`` for each shipped (algorithm, seed) of ``seeds``.

    :raises FileNotFoundError: when no model of ``seeds`` is shipped under ``shipped``.
    """
    specs = ["controller"]
    for algo in algos:
        for seed in seeds:
            model = shipped_folder(shipped, algo, seed) / f"{ENV}.zip"
            if model.is_file():
                specs.append(f"{algo}={algo}:{model}")
    if len(specs) == 1:
        raise FileNotFoundError(
            f"no model of seeds {list(seeds)} under {shipped}/<algo>/{ENV}_<seed>/: train and ship them "
            "first (make reproduce), or pass --shipped"
        )
    return specs


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="python -m sb3_robust.robustness",
        description=__doc__,
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    parser.add_argument("--shipped", default="trained_agents", help="the shipped models (rl-zoo3 layout)")
    parser.add_argument("--seeds", nargs="+", type=int, default=[1], help="training seeds (default: 1)")
    parser.add_argument("--algos", nargs="+", default=list(ALGORITHMS), choices=ALGORITHMS)
    parser.add_argument("--studies", nargs="+", default=list(STUDIES), choices=STUDIES)
    parser.add_argument("--study-episodes", type=int, default=100, help="episodes per condition and study")
    parser.add_argument("--out", default=str(DEFAULT_OUT))
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    args, extra = build_parser().parse_known_args(argv)  # the rest goes to the benchmark as it is
    try:
        specs = policy_specs(Path(args.shipped), args.seeds, args.algos)
    except FileNotFoundError as error:
        print(f"error: {error}", file=sys.stderr)
        return 2
    command = [
        *specs,
        "--episodes", str(args.study_episodes),
        "--study-episodes", str(args.study_episodes),
        "--studies", *args.studies,
        "--sweep-bounds", *(str(b) for b in SWEEP_BOUNDS),
        "--out", args.out,
        "--no-progress",
        *extra,
    ]  # fmt: skip
    print("python -m sb3_robust.benchmark " + " ".join(command), flush=True)
    code = benchmark.main(command)
    if code == 0:
        report.prune_for_shipping(args.out)
        given = " ".join(sys.argv[1:] if argv is None else argv)
        for study in args.studies:  # each study's folder says what wrote it (a later run may add studies)
            (Path(args.out) / study / "command.txt").write_text(f"python -m sb3_robust.robustness {given}\n")
    return code


if __name__ == "__main__":
    sys.exit(main())
