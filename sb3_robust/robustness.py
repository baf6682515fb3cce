"""``python -m sb3_robust.robustness`` (``make robustness``): the robustness studies on the shipped models.

One ``python -m sb3_robust.benchmark`` command over the controller and, per algorithm of the comparison,
its shipped models of ``--seeds`` (several models under one label are that algorithm's seeds):

* ``sweep``: the protocol at force bounds from 0 to 0.4 N (:data:`SWEEP_BOUNDS`);
* ``attack``: a fresh TD3 attacker trained against each frozen policy, within the protocol's bound;
* ``l2``: the empirical L2 gain from hover against the frequency of a sinusoidal force;
* ``mismatch``: the simulated drone's mass and K_F scaled, at zero disturbance;
* ``attack_0.1`` and ``attack_0.05``: the fresh attacker within the training bound, at 0.1 N and at half of
  it, on ``--attack-trajectories`` (Traj (1) by default: an attacker per model and trajectory is the
  costliest study). The 0.2 N ``attack`` crashes every policy, the controller's included, so it ranks
  nothing; these discriminate (``docs/studies/robustness.md``);
* ``wind``: forces that persist, at the training bound (:mod:`sb3_robust.evaluation.wind`), with the
  controller's calibration: per condition the bound up to which it survives every episode.

It writes the benchmark's tables and figures to ``--out`` (default ``trained_agents/robustness``, shipped
beside the models), each study's folder with the ``command.txt`` that wrote it, where ``make results``
reads them. A later run with other ``--studies`` replaces only those studies' folders.

    python -m sb3_robust.robustness                          # seed 1 of every algorithm, all four studies
    python -m sb3_robust.robustness --seeds 1 2 3 4 5 --studies sweep mismatch
    python -m sb3_robust.robustness --seeds 1 2 3 4 5 --studies wind attack_0.1 --attack-steps 10000
"""

from __future__ import annotations

import argparse
import shutil
import sys
from collections.abc import Sequence
from pathlib import Path

from sb3_robust import benchmark
from sb3_robust.evaluation import report
from sb3_robust.reproduce import ALGORITHMS, ENV, shipped_folder

__all__ = ["STUDIES", "main", "policy_specs"]

#: the robustness studies of the benchmark, in the order of the results page
BENCHMARK_STUDIES = ("sweep", "attack", "l2", "mismatch")
#: the bound the robustness tests hold a policy to (N), the recipes' training bound: the wind and the
#: within-bound attacks fly at it
TRAINING_BOUND = 0.1
#: the fresh attacker within the training bound: study -> its bound (N)
BOUND_ATTACKS = {"attack_0.1": TRAINING_BOUND, "attack_0.05": TRAINING_BOUND / 2}
STUDIES = (*BENCHMARK_STUDIES, *BOUND_ATTACKS, "wind")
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
    parser.add_argument(
        "--shipped", default="trained_agents", help="the comparison's shipped models (rl-zoo3 layout)"
    )
    parser.add_argument("--seeds", nargs="+", type=int, default=[1], help="training seeds (default: 1)")
    parser.add_argument("--algos", nargs="+", default=list(ALGORITHMS), choices=ALGORITHMS)
    parser.add_argument("--studies", nargs="+", default=list(STUDIES), choices=STUDIES)
    parser.add_argument("--study-episodes", type=int, default=100, help="episodes per condition and study")
    parser.add_argument(
        "--attack-trajectories",
        nargs="+",
        default=["traj1"],
        help="trajectories of the attack_<bound> studies",
    )
    parser.add_argument("--out", default=str(DEFAULT_OUT))
    return parser


def _benchmark(specs: list[str], episodes: int, studies: Sequence[str], out: str, extra: list[str]) -> int:
    command = [
        *specs,
        "--episodes", str(episodes),
        "--study-episodes", str(episodes),
        "--studies", *studies,
        "--sweep-bounds", *(str(b) for b in SWEEP_BOUNDS),
        "--out", out,
        "--no-progress",
        *extra,
    ]  # fmt: skip
    print("python -m sb3_robust.benchmark " + " ".join(command), flush=True)
    return benchmark.main(command)


def _bound_attack(specs: list[str], args: argparse.Namespace, study: str, extra: list[str]) -> int:
    """The attack study at ``BOUND_ATTACKS[study]``, moved from a scratch folder to ``<out>/<study>``."""
    scratch = Path(args.out) / f".{study}"
    shutil.rmtree(scratch, ignore_errors=True)
    extra = [*extra, "--bound", str(BOUND_ATTACKS[study]), "--trajectories", *args.attack_trajectories]
    code = _benchmark(specs, args.study_episodes, ["attack"], str(scratch), extra)
    if code == 0:
        report.prune_for_shipping(scratch)
        target = Path(args.out) / study
        shutil.rmtree(target, ignore_errors=True)
        (scratch / "attack").rename(target)
        shutil.rmtree(scratch)
    return code


def _wind(specs: list[str], args: argparse.Namespace) -> int:
    """The wind study at the training bound, and the controller's calibration, into ``<out>/wind``."""
    from sb3_robust.evaluation import wind

    folder = Path(args.out) / "wind"
    return wind.main([*specs, "--bound", str(TRAINING_BOUND), "--episodes", str(args.study_episodes),
                      "--calibrate", "--out", str(folder)])  # fmt: skip


def main(argv: Sequence[str] | None = None) -> int:
    args, extra = build_parser().parse_known_args(argv)  # the rest goes to the benchmark as it is
    try:
        specs = policy_specs(Path(args.shipped), args.seeds, args.algos)
    except FileNotFoundError as error:
        print(f"error: {error}", file=sys.stderr)
        return 2
    code = 0
    studies = [s for s in args.studies if s in BENCHMARK_STUDIES]
    if studies:
        code = _benchmark(specs, args.study_episodes, studies, args.out, extra)
        if code == 0:
            report.prune_for_shipping(args.out)
    for study in args.studies:
        if code == 0 and study in BOUND_ATTACKS:
            code = _bound_attack(specs, args, study, extra)
        elif code == 0 and study == "wind":
            code = _wind(specs, args)
    if code == 0:
        given = " ".join(sys.argv[1:] if argv is None else argv)
        for study in args.studies:  # each study's folder says what wrote it (a later run may add studies)
            (Path(args.out) / study).mkdir(parents=True, exist_ok=True)
            (Path(args.out) / study / "command.txt").write_text(f"python -m sb3_robust.robustness {given}\n")
    return code


if __name__ == "__main__":
    sys.exit(main())
