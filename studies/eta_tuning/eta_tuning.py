"""The eta study of the results page: RDDPG's eta and exploration scales tuned on top of the recipe.

1. ``--run`` runs (or resumes: the journal study keeps its finished trials) the Optuna study

       python -m sb3_robust.train --algo rddpg --env QuadTrack-v0 --conf-file hyperparams/recipe/rddpg.yml \
           -optimize --search-space exploration ...

   eta log-uniform on [1, 100] and both players' exploration standard deviations on [0.05, 0.5], everything
   else the yml's recipe; each trial trains 150 000 steps (RDDPG's best checkpoint under the recipe came at
   150 000 steps on every seed) and is scored by rl-zoo3 on 20 episodes under uniform +-0.2 N forces, by
   the paper's episode cost (SB3's Monitor, below the yml's FlightReward, records the env's -c_user).
2. ``--report`` writes to ``studies/eta_tuning/results/``: the trials (``trials.csv``), Optuna's history and
   importance plots, the best trial's model, and the paper's protocol (500 episodes per trajectory, common
   random numbers) on that model beside RDDPG at eta = 10 (the paper's value, three seeds trained with the
   recipe, ``runs/learning_to_fly/explore/rddpg_eta10_s*``, shipped here as ``eta10_seed*.zip``) and the
   shipped RDDPG at eta = 5 (seeds 1-3).

    MPLBACKEND=Agg OMP_NUM_THREADS=1 .venv/bin/python studies/eta_tuning/eta_tuning.py --run --report

``make results`` puts what ``--report`` wrote on the results page.
"""

from __future__ import annotations

import argparse
import json
import os
import shutil
import subprocess
import sys
from pathlib import Path

import optuna
import yaml

from sb3_robust.evaluation.report import prune_for_shipping
from sb3_robust.zoo.study import make_storage, save_study_plots

REPO = Path(__file__).resolve().parents[2]
RUNS = REPO / "runs" / "tune_eta"
OUT = REPO / "studies" / "eta_tuning" / "results"
STUDY = "rddpg_eta_exploration"
#: RDDPG at eta = 10 with the recipe (benchmarks/learning_to_fly.py's explore runs rddpg_eta10_s1..3): their
#: best models, copied here so that the comparison needs nothing outside the repository
ETA10_RUNS = REPO / "runs" / "learning_to_fly" / "explore"
#: each trial's budget, its scoring evaluation (episodes, uniform force bound in N) and its seed
N_TIMESTEPS, EVAL_EPISODES, EVAL_BOUND, SEED = 150_000, 20, 0.2, 1
FREEZE = (
    "[{'sb3_robust.common.callbacks.FreezeAdversary': {'until': 100000}}]"  # the yml's, without PaperEval
)


def tuning_command(trials: int) -> list[str]:
    return [
        sys.executable, "-m", "sb3_robust.train", "--algo", "rddpg", "--env", "QuadTrack-v0", "-optimize",
        "--conf-file", str(REPO / "hyperparams" / "recipe" / "rddpg.yml"),  # the recipe the study tuned
        "--search-space", "exploration", "--max-total-trials", str(trials), "-n", str(N_TIMESTEPS),
        "--n-evaluations", "3", "--eval-episodes", str(EVAL_EPISODES),
        "--eval-env-kwargs", "disturbance:'uniform'", f"disturbance_bound:{EVAL_BOUND}",
        "--sampler", "tpe", "--n-startup-trials", "5", "--pruner", "median", "--num-threads", "1",
        "--seed", str(SEED), "--no-optim-plots", "-f", str(RUNS / "logs"),
        "--optimization-log-path", str(RUNS / "trials"),
        "--storage", str(RUNS / "study.log"), "--study-name", STUDY, "-params", f"callback:{FREEZE}",
    ]  # fmt: skip


def study_record(trials: int, distributions: dict[str, optuna.distributions.BaseDistribution]) -> dict:
    """``study.json``: what the results page says of the study (budget, scoring, search space, command)."""
    recipe = yaml.safe_load((REPO / "hyperparams" / "recipe" / "rddpg.yml").read_text())["QuadTrack-v0"]
    command = ["python" if c == sys.executable else c for c in tuning_command(trials)]
    return {
        "command": " ".join(command).replace(str(REPO) + os.sep, ""),
        "n_timesteps": N_TIMESTEPS,
        "recipe_n_timesteps": int(recipe["n_timesteps"]),
        "eval_episodes": EVAL_EPISODES,
        "eval_bound": EVAL_BOUND,
        "seeds": [SEED],
        "distributions": {
            k: json.loads(optuna.distributions.distribution_to_json(d)) for k, d in distributions.items()
        },
    }


def report(episodes: int) -> None:
    study = optuna.load_study(study_name=STUDY, storage=make_storage(str(RUNS / "study.log")))
    OUT.mkdir(parents=True, exist_ok=True)
    frame = study.trials_dataframe(attrs=("number", "value", "state", "duration", "params"))
    # rl-zoo3 maximises the mean episode reward that SB3's Monitor records, and the Monitor sits below the
    # yml's FlightReward: that reward is the env's own, -c_user (with the failure penalty)
    frame["value"] = -frame["value"]
    frame = frame.rename(columns={"value": "eval_cost"})
    frame.to_csv(OUT / "trials.csv", index=False)
    print(frame.to_string(index=False))
    record = study_record(len(study.trials), study.best_trial.distributions)
    (OUT / "study.json").write_text(json.dumps(record, indent=1, sort_keys=True) + "\n")
    save_study_plots(study, OUT / "history.png", OUT / "importances.png")
    best = study.best_trial
    model = RUNS / "trials" / f"trial_{best.number}" / "best_model.zip"
    shutil.copyfile(model, OUT / "best_trial.zip")
    params = ", ".join(f"{key} = {value:.3g}" for key, value in best.params.items())
    (OUT / "best_trial.txt").write_text(f"trial {best.number} ({params})\n")
    for run in sorted(ETA10_RUNS.glob("rddpg_eta10_s*/rddpg/QuadTrack-v0_1/best_model.zip")):
        shutil.copyfile(run, OUT / f"eta10_seed{run.parents[2].name[-1]}.zip")
    eta10 = sorted(OUT.glob("eta10_seed*.zip"))
    eta5 = sorted((REPO / "trained_agents" / "recipe" / "rddpg").glob("QuadTrack-v0_[123]/QuadTrack-v0.zip"))
    specs = [
        "controller",
        f"tuned=rddpg:{OUT / 'best_trial.zip'}",
        *(f"eta10=rddpg:{path}" for path in eta10),
        *(f"eta5=rddpg:{path}" for path in eta5),
    ]
    command = [sys.executable, "-m", "sb3_robust.benchmark", *specs, "--episodes", str(episodes)]
    command += ["--studies", "nominal", "--out", str(OUT / "benchmark"), "--no-progress"]
    subprocess.run(command, check=True, cwd=REPO)
    prune_for_shipping(OUT / "benchmark")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--run", action="store_true", help="run or resume the study")
    parser.add_argument("--report", action="store_true", help="write studies/eta_tuning/results/")
    parser.add_argument(
        "--trials", type=int, default=10, help="trials in all (a resumed study counts its own)"
    )
    parser.add_argument("--episodes", type=int, default=500, help="protocol episodes per trajectory")
    args = parser.parse_args()
    if args.run:
        RUNS.mkdir(parents=True, exist_ok=True)
        env = {**os.environ, "OMP_NUM_THREADS": "1", "MPLBACKEND": "Agg"}
        subprocess.run(tuning_command(args.trials), check=True, cwd=REPO, env=env)
    if args.report:
        report(args.episodes)


if __name__ == "__main__":
    main()
