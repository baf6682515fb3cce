"""An example Optuna study through the zoo bridge, and its two standard plots for the docs.

Runs ``python -m sb3_robust.train --algo rddpg --env LinearGame-v0 -optimize ...`` with a tiny budget, the
objective measured under the uniform disturbance (``--eval-env-kwargs``), in a journal-file study, then
draws Optuna's optimisation history and parameter importances with the matplotlib backend
(``optuna.visualization.matplotlib``) and prints the study's table.

    MPLBACKEND=Agg OMP_NUM_THREADS=1 .venv/bin/python benchmarks/zoo_study_example.py

Writes ``docs/_static/zoo_optimization_history.png`` and ``docs/_static/zoo_param_importances.png``;
the study itself lives in ``runs/zoo_study_example/`` (git-ignored).
"""

from __future__ import annotations

import argparse
import subprocess
import sys
import time
from pathlib import Path

import matplotlib

matplotlib.use("Agg")

import optuna

from sb3_robust.zoo.study import make_storage, save_study_plots

REPO = Path(__file__).resolve().parents[1]


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--algo", default="rddpg")
    parser.add_argument("--n-trials", type=int, default=12)
    parser.add_argument("-n", "--n-timesteps", type=int, default=1500)
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--out", type=Path, default=REPO / "docs" / "_static")
    parser.add_argument("--folder", type=Path, default=REPO / "runs" / "zoo_study_example")
    parser.add_argument("--plot-only", action="store_true", help="plot the study as it stands, run nothing")
    args = parser.parse_args()

    args.folder.mkdir(parents=True, exist_ok=True)
    storage = str(args.folder / "study.log")
    name = f"{args.algo}-example-seed{args.seed}"
    command = [
        sys.executable, "-m", "sb3_robust.train", "--algo", args.algo, "--env", "LinearGame-v0",
        "-n", str(args.n_timesteps), "-optimize", "--n-trials", str(args.n_trials),
        "--n-evaluations", "3", "--eval-episodes", "5", "--eval-env-kwargs", "disturbance:'uniform'",
        "--sampler", "tpe", "--n-startup-trials", "5", "--pruner", "median",
        "--storage", storage, "--study-name", name, "--seed", str(args.seed), "--num-threads", "1",
        "--no-optim-plots", "-f", str(args.folder / "logs"), "-params", "learning_starts:200",
    ]  # fmt: skip
    print("$", " ".join(command[1:]))
    if not args.plot_only:
        start = time.perf_counter()
        subprocess.run(command, check=True, cwd=REPO)
        print(f"study finished in {time.perf_counter() - start:.0f} s")

    study = optuna.load_study(study_name=name, storage=make_storage(storage))
    frame = study.trials_dataframe(attrs=("number", "value", "state", "duration", "params"))
    frame = frame[frame["state"] != "RUNNING"]
    print(frame.to_string(index=False, float_format=lambda v: f"{v:.4g}"))
    print(f"best trial {study.best_trial.number}: value {study.best_value:.4g}, params {study.best_params}")

    history, importances = args.out / "zoo_optimization_history.png", args.out / "zoo_param_importances.png"
    save_study_plots(study, history, importances, symlog=100)  # a diverged trial costs 1000x a learning one
    print(f"wrote {history} and {importances}")


if __name__ == "__main__":
    main()
