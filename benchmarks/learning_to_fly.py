"""The learning-to-fly experiments: the recipe's seeds, its ablation, and their evaluation.

Every run is the zoo entry point itself, ``python -m sb3_robust.train --algo <algo> --env QuadTrack-v0
--seed <seed> -f <folder> [overrides]``, so each row of the docs' tables is one command. The runs go to
``runs/learning_to_fly/`` (git-ignored), two at a time (one per core), each in the background of this
script with its log beside it; a run whose final model exists is skipped, so the script resumes.

    python benchmarks/learning_to_fly.py train seeds      # TD3 and RDDPG, seeds 1 to 3
    python benchmarks/learning_to_fly.py train ablation   # one seed, each part of the recipe switched off
    python benchmarks/learning_to_fly.py evaluate seeds   # python -m sb3_robust.benchmark on each model
    python benchmarks/learning_to_fly.py evaluate ablation
    python benchmarks/learning_to_fly.py list             # every run's command

``evaluate`` runs the paper's protocol (500 episodes per trajectory, +-0.2 N, and ``--studies nominal``)
on each run's recipe model (``best_model.zip``) and writes ``<run>/benchmark/``.
"""

from __future__ import annotations

import argparse
import subprocess
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
OUT = ROOT / "runs" / "learning_to_fly"
ENV = "QuadTrack-v0"
SEEDS = (1, 2, 3)

#: ablation rows: name -> (algorithm, extra flags); each switches one part of the recipe off
ABLATION: dict[str, tuple[str, list[str]]] = {
    "td3_recipe": ("td3", []),
    "td3_paper_reward": ("td3", ["-params", "env_wrapper:None"]),
    "td3_linear_reward": (
        "td3",
        ["-params", "env_wrapper:[{'gym_quad_adv.training.FlightReward': "
         "{'bonus': 2.0, 'cost_scale': 0.5, 'position_weight': 2.0, 'shape': 'linear'}}]"],
    ),
    "td3_fail_at_5m": ("td3", ["--env-kwargs", "max_position_error:5.0"]),
    "td3_constant_lr": ("td3", ["-params", "learning_rate:0.001"]),
    "td3_paper_noise": ("td3", ["-params", "noise_std:0.2"]),
    "td3_256_relu": ("td3", ["-params", "policy_kwargs:dict(net_arch=[256, 256])"]),
    "rddpg_recipe": ("rddpg", []),
    "rddpg_no_freeze": (
        "rddpg",
        ["-params", "callback:[{'sb3_robust.evaluation.callbacks.PaperEvalCallback': "
         "{'eval_freq': 25000, 'n_episodes': 50}}]"],
    ),
    "rddpg_min_cost": ("rddpg", ["-params", "target_aggregation:'min_cost'"]),
}  # fmt: skip


def runs(group: str) -> list[tuple[str, str, int, list[str]]]:
    """``(folder, algo, seed, flags)`` of every run in ``seeds`` or ``ablation``."""
    if group == "seeds":
        return [(f"seeds/{algo}_{seed}", algo, seed, []) for algo in ("td3", "rddpg") for seed in SEEDS]
    return [(f"ablation/{name}", algo, 1, flags) for name, (algo, flags) in ABLATION.items()]


def run_folder(folder: str, algo: str) -> Path:
    return OUT / folder / algo / f"{ENV}_1"


def command(folder: str, algo: str, seed: int, flags: list[str]) -> list[str]:
    return [
        sys.executable, "-m", "sb3_robust.train", "--algo", algo, "--env", ENV, "--seed", str(seed),
        "-f", str(OUT / folder), "--num-threads", "1", "--save-freq", "50000", *flags,
    ]  # fmt: skip


def train(group: str, parallel: int) -> None:
    pending = [r for r in runs(group) if not (run_folder(r[0], r[1]) / f"{ENV}.zip").is_file()]
    active: list[tuple[subprocess.Popen, str]] = []
    while pending or active:
        while pending and len(active) < parallel:
            folder, algo, seed, flags = pending.pop(0)
            if (OUT / folder).exists():  # an interrupted run: start it again from scratch
                subprocess.run(["rm", "-rf", str(OUT / folder)], check=True)
            (OUT / folder).mkdir(parents=True)
            log = (OUT / folder / "train.log").open("w")
            print(f"start {folder}: {' '.join(command(folder, algo, seed, flags)[1:])}", flush=True)
            active.append(
                (subprocess.Popen(command(folder, algo, seed, flags), stdout=log, stderr=log), folder)
            )
        time.sleep(5)
        for process, folder in list(active):
            if process.poll() is not None:
                print(f"done  {folder} (exit {process.returncode})", flush=True)
                active.remove((process, folder))


def evaluate(group: str, episodes: int) -> None:
    for folder, algo, _seed, _flags in runs(group):
        run = run_folder(folder, algo)
        model = run / "best_model.zip"
        if not model.is_file():
            print(f"skip {folder}: no {model}")
            continue
        out = run / "benchmark"
        if (out / "nominal" / "summary.csv").is_file():
            continue
        subprocess.run(
            [sys.executable, "-m", "sb3_robust.benchmark", f"{algo}:{model}", "--episodes", str(episodes),
             "--studies", "nominal", "--out", str(out), "--no-progress"],
            check=True, stdout=subprocess.DEVNULL,
        )  # fmt: skip
        print(f"evaluated {folder}", flush=True)


def main() -> None:
    parser = argparse.ArgumentParser(
        description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter
    )
    parser.add_argument("action", choices=("train", "evaluate", "list"))
    parser.add_argument("group", nargs="?", default="seeds", choices=("seeds", "ablation"))
    parser.add_argument("--parallel", type=int, default=2, help="runs at once (one per core)")
    parser.add_argument("--episodes", type=int, default=500, help="evaluation episodes per trajectory")
    args = parser.parse_args()
    if args.action == "train":
        train(args.group, args.parallel)
    elif args.action == "evaluate":
        evaluate(args.group, args.episodes)
    else:
        for folder, algo, seed, flags in runs(args.group):
            print(" ".join(command(folder, algo, seed, flags)[1:]).replace(str(ROOT) + "/", ""))


if __name__ == "__main__":
    main()
