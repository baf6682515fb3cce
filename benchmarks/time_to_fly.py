"""Time to a flying policy: today's single-env recipe against the batched one, side by side in one run.

Each run is the zoo entry point, ``python -m sb3_robust.train --algo <algo> --env QuadTrack-v0 --seed <s>
--conf-file <recipe>``, one run at a time so that every run meets the same machine (the asynchronous
evaluation of the batched recipe uses the second core). The two recipes:

* ``batched``: ``hyperparams/<algo>.yml`` as it is: 20 drones on ``QuadTrackVecEnv``, 2 gradient steps per
  step of the batch, the in-training evaluation in a worker process;
* ``single``: the same yml with the single-env settings it replaced: one pybullet env, ``train_freq: 10``,
  ``gradient_steps: 1`` and the evaluation in the training process (0.1 updates per env step in both).

A flying policy is the first in-training checkpoint (``evaluations.csv``, 50 episodes per trajectory) with
no failure on either trajectory under +-0.2 N and a mean cost at most twice the controller's on the same
episodes; its time is the run's wall clock at that checkpoint (``wall_seconds``). Runs go to
``runs/time_to_fly/<recipe>/`` (git-ignored, ``--out`` for another folder); a finished run is skipped, so the
script resumes. ``report`` also reads a kept folder (``studies/train_at_the_floor/time_to_fly/``), whose
runs keep only their curve, wall clock, yml and final model.

    python benchmarks/time_to_fly.py train            # td3 and rddpg, seeds 1-3, both recipes
    python benchmarks/time_to_fly.py split            # where a training step's time goes, both recipes
    python benchmarks/time_to_fly.py report           # the table (docs/_static/time_to_fly.md)
    python benchmarks/time_to_fly.py report --out studies/train_at_the_floor/time_to_fly/quiet \
        --table docs/_static/time_to_fly_quiet.md     # the batched runs on an otherwise idle machine
"""

from __future__ import annotations

import argparse
import json
import shutil
import subprocess
import sys
import time
from pathlib import Path
from typing import Any

import pandas as pd
import yaml

ROOT = Path(__file__).resolve().parent.parent
OUT = ROOT / "runs" / "time_to_fly"
ENV = "QuadTrack-v0"
RECIPES = ("single", "batched")
TABLE = ROOT / "docs" / "_static" / "time_to_fly.md"
#: what the single-env recipe sets instead of the batched one's (all else is the same yml)
SINGLE_ENV = {"n_envs": 1, "train_freq": 10, "gradient_steps": 1}


def recipe(algo: str, name: str) -> dict[str, Any]:
    """The yml entry of ``algo`` for ``QuadTrack-v0`` under recipe ``name``."""
    with (ROOT / "hyperparams" / f"{algo}.yml").open() as f:
        entry = yaml.load(f, Loader=yaml.UnsafeLoader)[ENV]  # rl-zoo3's loader (!!float tags)
    if name == "single":
        entry = {key: value for key, value in entry.items() if key != "vec_env_class"} | SINGLE_ENV
        for callback in entry["callback"]:
            options = next(iter(callback.values()))
            if "asynchronous" in options:
                options["asynchronous"] = False
    return entry


def zoo_folder(base: Path) -> Path:
    """Where the zoo writes the model and curve of the run whose folder is ``base`` (``<algo>_<seed>``)."""
    return base / base.name.rsplit("_", 1)[0] / f"{ENV}_1"


def run_folder(out: Path, name: str, algo: str, seed: int) -> Path:
    """The zoo's folder of a run under ``out/<recipe>/<algo>_<seed>/``."""
    return zoo_folder(out / name / f"{algo}_{seed}")


def curve_of(base: Path) -> Path:
    """A run's ``evaluations.csv``: the zoo's run folder, or the base of a shipped (flattened) run."""
    shipped = base / "evaluations.csv"
    return shipped if shipped.is_file() else zoo_folder(base) / "evaluations.csv"


def train(algos: list[str], seeds: list[int], names: list[str], out: Path = OUT) -> None:
    for seed in seeds:  # seed-major: an interrupted script has compared both recipes on the first seeds
        for algo in algos:
            for name in names:
                base = out / name / f"{algo}_{seed}"
                if (zoo_folder(base) / f"{ENV}.zip").is_file():
                    continue
                shutil.rmtree(base, ignore_errors=True)  # an interrupted run starts afresh
                base.mkdir(parents=True)
                conf = base / "recipe.yml"
                conf.write_text(yaml.dump({ENV: recipe(algo, name)}))
                command = [
                    sys.executable, "-m", "sb3_robust.train", "--algo", algo, "--env", ENV,
                    "--seed", str(seed), "-f", str(base), "--conf-file", str(conf), "--num-threads", "1",
                ]  # fmt: skip
                print(" ".join(command[1:]), flush=True)
                start = time.perf_counter()
                with (base / "train.log").open("w") as log:
                    subprocess.run(command, stdout=log, stderr=subprocess.STDOUT, check=True, cwd=ROOT)
                (base / "wall_seconds.txt").write_text(f"{time.perf_counter() - start:.1f}\n")


def controller_costs(out: Path = OUT) -> dict[str, float]:
    """The controller's mean cost under +-0.2 N on the in-training evaluation's episodes (seed 1000)."""
    cache = out / "controller.json"
    if cache.is_file():
        return json.loads(cache.read_text())
    import gym_quad_adv
    from sb3_robust.evaluation import env_factory, evaluate
    from sb3_robust.evaluation.policy_specs import load_policy

    table, _ = evaluate(
        {"controller": load_policy("controller", gym_quad_adv.make_quad_track())},
        env_factory(ENV),
        trajectories=("traj1", "traj2"),
        n_episodes=50,
        disturbance="uniform",
        bound=0.2,
        seed=1000,
        record=(),
        progress=False,
        backend="batched",
    )
    costs = table.groupby("trajectory")["cost"].mean().to_dict()
    out.mkdir(parents=True, exist_ok=True)
    cache.write_text(json.dumps(costs))
    return costs


def summarize_run(curve: pd.DataFrame, controller: dict[str, float]) -> dict[str, Any]:
    """Time and steps to the first flying checkpoint, and the final and best checkpoints' costs."""
    forced = curve[curve["bound"] == 0.2].pivot(index="steps", columns="trajectory")
    ratio = pd.concat([forced["mean_cost"][t] / controller[t] for t in ("traj1", "traj2")], axis=1).max(
        axis=1
    )
    flies = (forced["failure_rate"].max(axis=1) == 0) & (ratio <= 2.0)
    first = flies.idxmax() if flies.any() else None
    cost = forced["mean_cost"].mean(axis=1)
    return {
        "steps_to_fly": first,
        "wall_to_fly_s": forced["wall_seconds"]["traj1"][first] if first is not None else None,
        "final_cost": cost.iloc[-1],
        "final_failures": forced["failure_rate"].max(axis=1).iloc[-1],
        "best_cost": cost[forced["failure_rate"].max(axis=1) == 0].min(),
    }


def report(out: Path = OUT, table_path: Path | None = TABLE) -> pd.DataFrame:
    """The table of every finished run in ``out``, printed, and written to ``table_path`` unless None."""
    controller = controller_costs(out)
    rows = []
    for name in RECIPES:
        for base in sorted((out / name).glob("*_*")):
            algo, seed = base.name.rsplit("_", 1)
            curve_path = curve_of(base)
            wall = base / "wall_seconds.txt"
            if not (curve_path.is_file() and wall.is_file()):
                continue
            summary = summarize_run(pd.read_csv(curve_path), controller)
            rows.append({"recipe": name, "algo": algo, "seed": int(seed), **summary,
                         "run_wall_s": float(wall.read_text())})  # fmt: skip
    table = pd.DataFrame(rows)
    if not table.empty:
        reference = f"{controller['traj1']:.1f} / {controller['traj2']:.1f}"
        text = (
            f"Controller on the same episodes (+-0.2 N): {reference}.\n\n"
            + table.to_markdown(index=False, floatfmt=".1f")
            + "\n"
        )
        if table_path is not None:
            table_path.write_text(text)
        print(text)
    return table


def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(
        description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter
    )
    parser.add_argument("part", choices=("train", "split", "report"))
    parser.add_argument("--algos", nargs="+", default=["td3", "rddpg"])
    parser.add_argument("--seeds", nargs="+", type=int, default=[1, 2, 3])
    parser.add_argument("--recipes", nargs="+", default=list(RECIPES), choices=RECIPES)
    parser.add_argument("--out", type=Path, default=OUT, help="the runs' folder (default: runs/time_to_fly)")
    parser.add_argument(
        "--table", type=Path, help=f"where the table goes (report: {TABLE}; train, split: printed)"
    )
    args = parser.parse_args(argv)
    if args.part == "train":
        train(args.algos, args.seeds, args.recipes, args.out)
    elif args.part == "split":
        from step_split import main as split_main  # benchmarks/step_split.py, beside this script

        split_main(args.algos, args.recipes)
    # train and split print the table; only report, or an explicit --table, writes the committed file
    report(args.out, args.table or (TABLE if args.part == "report" else None))


if __name__ == "__main__":
    main()
