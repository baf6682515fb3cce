"""``python -m sb3_robust.reproduce`` (``make reproduce``): the paper's comparison as one Optuna study.

The grid is every (algorithm, seed) pair. Each pair is one trial queued with ``Study.enqueue_trial``
(its pair also stored as the user attribute ``grid_point``); a worker takes the next queued trial, which
Optuna hands to one worker only. Each trial runs two commands, the same a user would type:

1. ``python -m sb3_robust.train --algo A --env QuadTrack-v0 --seed S -f <out>/A_S/trial_<n>`` (the
   algorithm's setting, below), in a folder of its own that the trial claims (:mod:`sb3_robust.zoo.runs`):
   a killed try's folder is kept and never written into again, and its retry, a new trial, gets a new folder;
2. ``python -m sb3_robust.benchmark A:<run>/QuadTrack-v0.zip --episodes 500 --studies nominal ...`` (the
   paper's protocol: Traj (1) and (2), under uniform +-0.2 N and nominal, on common random numbers), on
   the run's final model, or with ``--recipe`` on its best in-training checkpoint (``--model``),

and stores its numbers (per condition and trajectory: mean, std, median and failure rate of the episode
cost), the training and evaluation wall times and its run folder as the trial's user attributes. Its
value is the mean episode cost under +-0.2 N over both trajectories.

The study lives in ``--storage``: by default the Optuna journal file ``runs/comparison/study.log``
(git-ignored); ``postgresql://user:password@host:5432/db`` lets workers on several machines share the
grid, with Optuna's own heartbeat on. A worker killed mid-trial is handled by
:mod:`sb3_robust.zoo.study`: its trial is failed and queued again (a stale heartbeat, or a dead local
process), so finished trials are kept and the rest is completed. A grid point whose trial raised is
queued again at the next start, once per start. Two workers that queued the same pair (started at the
same instant on two machines) run it once: the later trial of a pair yields to an earlier one that runs
or has finished.

Only Optuna's public API is used. Optuna's ``GridSampler`` is not: it counts a point as visited through
system attributes it sets only on the trials it samples itself, so a retried or an added trial (a shipped
model) would need its private grid ids.

    python -m sb3_robust.reproduce                       # the whole grid, one worker
    python -m sb3_robust.reproduce --workers 2 --reuse-shipped trained_agents --ship trained_agents
    python -m sb3_robust.reproduce --algos td3 rddpg --seeds 1 --n-timesteps 300 --episodes 2 \\
        --eval-freq 200 --eval-episodes 1 --train-params learning_starts:100    # a tiny grid (CI)
    python -m sb3_robust.reproduce --recipe --ship trained_agents/recipe     # the recipe's comparison

**The comparison** (the default, ``make reproduce``, shipped in ``trained_agents/<algo>/``) trains every
algorithm on its own setting at one budget: RDDPG, RDPG and RARL, whose training the game changes, on the
default's game and schedule (``hyperparams/<algo>.yml``), and TD3, TD3-DR, PR-MDP and NR-MDP on their
recipe (``hyperparams/<algo>.yml``) at the default's budget (:func:`train_command`). It evaluates and ships
each run's final model (for RDDPG, RDPG and RARL the average of the user's late iterates that their yml
defines), never a checkpoint picked by its score: a checkpoint picked early would hide a game that drifts
(``--model best`` is the alternative).

**The recipe's comparison** (``--recipe``, ``docs/studies/recipe_comparison.md``) trains every algorithm
on its learning-to-fly recipe (:func:`~sb3_robust.zoo.cli.recipe_file`) at its own budget and ships its best
in-training checkpoint, in a study and folders of its own (``reproduce``, ``runs/reproduce``).
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import time
from collections.abc import Callable, Sequence
from pathlib import Path
from typing import Any

import optuna
import pandas as pd
import yaml
from optuna.trial import TrialState

from sb3_robust.zoo import study as zoo_study
from sb3_robust.zoo.cli import hyperparams_file, recipe_file
from sb3_robust.zoo.runs import RunFolderTaken
from sb3_robust.zoo.ship import MODELS, chosen_model

__all__ = [
    "ALGORITHMS",
    "GAME_ALGORITHMS",
    "GRID_ATTR",
    "SEEDS",
    "conf_file",
    "grid_trials",
    "main",
    "queue_grid",
    "reuse_shipped",
    "run_trial",
    "shipped_folder",
    "value_of",
]

ENV = "QuadTrack-v0"
#: the paper's comparison: its baselines, TD3 with domain randomisation, and its two methods
ALGORITHMS = ("td3", "td3_dr", "rarl", "prmdp", "nrmdp", "rddpg", "rdpg")
SEEDS = (1, 2, 3, 4, 5)
#: the comparison's study and run folders
DEFAULT_OUT = Path("runs/comparison")
STUDY_NAME = "comparison"
#: ``--recipe``: the recipe's comparison's
RECIPE_OUT = Path("runs/reproduce")
RECIPE_STUDY_NAME = "reproduce"
#: the benchmark's output folders: the protocol (uniform +-0.2 N) and ``--studies nominal``
CONDITIONS = {"protocol": "uniform 0.2 N", "nominal": "nominal"}
PAPER_EVAL = "sb3_robust.evaluation.callbacks.PaperEvalCallback"
#: the algorithms whose training the paper's game changes: the comparison trains them on their own yml's game
#: and budget, the others at that budget
GAME_ALGORITHMS = ("rddpg", "rdpg", "rarl")
#: the user attribute holding a trial's ``[algo, seed]`` from the moment it is queued
GRID_ATTR = "grid_point"


def _threads_env() -> dict[str, str]:
    return {**os.environ, "OMP_NUM_THREADS": "1", "MKL_NUM_THREADS": "1", "MPLBACKEND": "Agg"}


def trial_folder(out: Path, algo: str, seed: int, number: int) -> Path:
    """The folder trial ``number`` claims for its grid point: ``<out>/<algo>_<seed>/trial_<number>``."""
    return out / f"{algo}_{seed}" / f"trial_{number}"


def run_folder(folder: Path, algo: str) -> Path:
    """The rl-zoo3 run in a freshly claimed trial folder: ``<folder>/<algo>/QuadTrack-v0_1``."""
    return folder / algo / f"{ENV}_1"


def conf_file(algo: str, recipe: bool = False) -> Path | None:
    """The yml ``algo`` trains on: its recommended ``hyperparams/<algo>.yml``, or with ``--recipe`` its
    learning-to-fly recipe (``hyperparams/recipe/<algo>.yml`` where the two differ)."""
    return recipe_file(algo) if recipe else hyperparams_file(algo)


def _yml_entry(path: Path | None) -> dict[str, Any]:
    return yaml.safe_load(path.read_text())[ENV] if path is not None else {}


def _callbacks(
    algo: str, eval_freq: int | None, eval_episodes: int | None, recipe: bool = False
) -> list[dict[str, Any]] | None:
    """The yml's callback list with the in-training evaluation's frequency and episodes replaced."""
    if eval_freq is None and eval_episodes is None:
        return None
    path = conf_file(algo, recipe)
    entry = _yml_entry(path)
    callbacks = []
    for item in entry.get("callback", []):
        name, kwargs = (item, {}) if isinstance(item, str) else next(iter(item.items()))
        kwargs = dict(kwargs or {})
        if name == PAPER_EVAL:
            kwargs.update({k: v for k, v in (("eval_freq", eval_freq), ("n_episodes", eval_episodes)) if v})
        callbacks.append({name: kwargs})
    return callbacks


def train_command(algo: str, seed: int, folder: Path, args: argparse.Namespace) -> list[str]:
    """``python -m sb3_robust.train`` for one grid point, with the tiny-grid overrides if any.

    The comparison trains every algorithm at the budget of RDDPG's yml: :data:`GAME_ALGORITHMS` have it in
    their own yml, the others get it as ``-n`` (the same budget for all). ``--recipe`` keeps each recipe's.
    """
    command = [
        sys.executable, "-m", "sb3_robust.train", "--algo", algo, "--env", ENV, "--seed", str(seed),
        "-f", str(folder), "--num-threads", "1",
    ]  # fmt: skip
    recipe = args.recipe
    n_timesteps = args.n_timesteps
    conf = conf_file(algo, recipe)
    if conf is not None and conf != hyperparams_file(algo):  # a recipe of its own (hyperparams/recipe/)
        command += ["--conf-file", str(conf)]
    if not recipe and algo not in GAME_ALGORITHMS and n_timesteps is None:
        n_timesteps = int(_yml_entry(conf_file("rddpg"))["n_timesteps"])
    if n_timesteps is not None:
        command += ["-n", str(n_timesteps)]
    params = []
    callbacks = _callbacks(algo, args.eval_freq, args.eval_episodes, recipe)
    if callbacks is not None:
        params.append(f"callback:{callbacks!r}")
    params += args.train_params or []  # the user's come last: of two equal keys, rl-zoo3 keeps the last
    if params:
        command += ["-params", *params]
    return command


def benchmark_command(algo: str, model: Path, out: Path, args: argparse.Namespace) -> list[str]:
    """``python -m sb3_robust.benchmark`` on one trained model: the protocol plus ``--studies``."""
    command = [
        sys.executable, "-m", "sb3_robust.benchmark", f"{algo}:{model}", "--episodes", str(args.episodes),
        "--studies", *args.studies, "--out", str(out), "--no-progress",
    ]  # fmt: skip
    if args.study_episodes is not None:
        command += ["--study-episodes", str(args.study_episodes)]
    return command


def _run(command: list[str], log: Path) -> None:
    with log.open("w") as stream:
        stream.write(" ".join(command) + "\n")
        stream.flush()
        result = subprocess.run(command, stdout=stream, stderr=subprocess.STDOUT, env=_threads_env())
    if result.returncode != 0:
        tail = "".join(log.read_text().splitlines(keepends=True)[-15:])
        raise RuntimeError(f"exit {result.returncode} of: {' '.join(command[1:])}\n(from {log})\n{tail}")


def summary_records(benchmark_out: Path) -> list[dict[str, Any]]:
    """Per condition and trajectory, the benchmark's mean, std, median, failure rate and episodes."""
    records = []
    for folder, condition in CONDITIONS.items():
        path = benchmark_out / folder / "summary.csv"
        if not path.is_file():
            raise RuntimeError(f"the benchmark wrote no {path}")
        for row in pd.read_csv(path).to_dict("records"):
            records.append(
                {
                    "condition": condition,
                    "trajectory": str(row["trajectory"]),
                    **{k: float(row[k]) for k in ("mean", "std", "median", "failure_rate")},
                    "n_episodes": int(row["n_episodes"]),
                }
            )
    return records


def run_trial(algo: str, seed: int, number: int, args: argparse.Namespace) -> dict[str, Any]:
    """Train and evaluate one grid point as trial ``number``; return the trial's user attributes.

    The trial's folder is claimed first: one that exists already (another study's trial in the same
    ``--out``) is refused with :class:`~sb3_robust.zoo.runs.RunFolderTaken`, before anything runs.
    """
    from sb3_robust.zoo.runs import claim_folder

    folder = claim_folder(trial_folder(Path(args.out).resolve(), algo, seed, number))
    start = time.monotonic()
    _run(train_command(algo, seed, folder, args), folder / "train.log")
    train_seconds = time.monotonic() - start
    run = run_folder(folder, algo)
    model = chosen_model(run, args.model, ENV)
    start = time.monotonic()
    _run(benchmark_command(algo, model, run / "benchmark", args), folder / "benchmark.log")
    eval_seconds = time.monotonic() - start
    if args.ship is not None:
        from sb3_robust.zoo.ship import ship_run

        shipped = ship_run(run, args.ship, model=args.model)
        print(f"sb3_robust.reproduce: shipped {algo} seed {seed} to {shipped}", flush=True)
    return {
        "run": str(run),
        "model": model.name,
        "train_wall_s": round(train_seconds, 1),
        "eval_wall_s": round(eval_seconds, 1),
        "n_timesteps": args.n_timesteps,
        "episodes": args.episodes,
        "summary": summary_records(run / "benchmark"),
    }


def value_of(summary: list[dict[str, Any]]) -> float:
    """A trial's value: the mean episode cost under +-0.2 N over both trajectories."""
    under_forces = [r["mean"] for r in summary if r["condition"] == CONDITIONS["protocol"]]
    return float(sum(under_forces) / len(under_forces))


def _params(trial: optuna.trial.FrozenTrial) -> tuple[str, int] | None:
    """A trial's grid point: its ``grid_point`` attribute (set when queued), else its parameters."""
    point = trial.user_attrs.get(GRID_ATTR)
    if point is not None:
        return str(point[0]), int(point[1])
    if "algo" not in trial.params or "seed" not in trial.params:
        return None
    return str(trial.params["algo"]), int(trial.params["seed"])


def _covered(trials: Sequence[optuna.trial.FrozenTrial]) -> set[tuple[str, int] | None]:
    """The grid points with a complete, running or queued trial."""
    live = (TrialState.COMPLETE, TrialState.RUNNING, TrialState.WAITING)
    return {_params(t) for t in trials if t.state in live}


def _distributions(args: argparse.Namespace) -> dict[str, optuna.distributions.CategoricalDistribution]:
    return {
        "algo": optuna.distributions.CategoricalDistribution(list(args.algos)),
        "seed": optuna.distributions.CategoricalDistribution(list(args.seeds)),
    }


def _open_study(args: argparse.Namespace) -> optuna.Study:
    study = optuna.create_study(
        study_name=args.study_name,
        storage=zoo_study.make_storage(args.storage, heartbeat_interval=args.heartbeat_interval),
        direction="minimize",
        load_if_exists=True,
    )
    # Optuna refuses a trial whose categorical choices differ from the study's: say so before any trial
    wanted = _distributions(args)
    for trial in study.get_trials(deepcopy=False):
        for name, distribution in trial.distributions.items():
            if name in wanted and distribution != wanted[name]:
                raise SystemExit(
                    f"sb3_robust.reproduce: the study {args.study_name!r} in {args.storage} is a grid over "
                    f"{name} {list(distribution.choices)}, not {list(wanted[name].choices)}: run it with the "
                    f"same --algos and --seeds, or start another grid with --study-name or --out"
                )
    return study


def shipped_folder(shipped: Path, algo: str, seed: int) -> Path:
    """Where ``python -m sb3_robust.zoo.ship`` puts a grid point: ``<shipped>/<algo>/QuadTrack-v0_<seed>``."""
    return shipped / algo / f"{ENV}_{seed}"


def reuse_shipped(study: optuna.Study, args: argparse.Namespace) -> list[tuple[str, int]]:
    """Record each shipped model with its benchmark tables as its grid point's finished trial.

    For a grid point with no complete, running or queued trial, the shipped model's own tables (the protocol
    and nominal, 500 episodes each) become a complete trial's numbers, so that no worker trains it again.
    """
    covered = _covered(study.get_trials(deepcopy=False))
    reused = []
    for algo in args.algos:
        for seed in args.seeds:
            folder = shipped_folder(Path(args.reuse_shipped), algo, seed)
            if (algo, seed) in covered or not (folder / "benchmark" / "nominal" / "summary.csv").is_file():
                continue
            summary = summary_records(folder / "benchmark")
            attrs = {
                "run": str(folder.resolve()),
                "model": f"{ENV}.zip",
                "reused": True,
                "n_timesteps": None,
                "episodes": int(summary[0]["n_episodes"]),
                "summary": summary,
            }
            study.add_trial(
                optuna.trial.create_trial(
                    params={"algo": algo, "seed": seed},
                    distributions=_distributions(args),
                    value=value_of(summary),
                    user_attrs={**attrs, GRID_ATTR: [algo, seed]},
                )
            )
            reused.append((algo, seed))
    if reused:
        print(f"sb3_robust.reproduce: recorded the shipped models of {reused} from {args.reuse_shipped}")
    folder = Path(args.reuse_shipped)
    gone = [point for point in reused if not (shipped_folder(folder, *point) / f"{ENV}.zip").is_file()]
    if gone:  # a study's folder commits its tables, not its models
        again = f"python -m sb3_robust.reproduce{' --recipe' if args.recipe else ''} --ship {folder}"
        print(
            f"sb3_robust.reproduce: {folder} holds the benchmark tables of {len(gone)} grid points but not "
            f"their models; to train and ship them again: {again}",
            flush=True,
        )
    return reused


def queue_grid(study: optuna.Study, args: argparse.Namespace) -> list[tuple[str, int]]:
    """Queue each grid point that has no complete, running or queued trial; return them in grid order.

    A point whose trials all failed is queued again (once per start), a point never tried for the first
    time.
    """
    trials = study.get_trials(deepcopy=False)
    covered = _covered(trials)
    failed = {_params(t) for t in trials if t.state == TrialState.FAIL}
    # seed by seed, so that a grid stopped half-way has every algorithm on its first seeds
    queued = [(a, s) for s in args.seeds for a in args.algos if (a, s) not in covered]
    for algo, seed in queued:
        study.enqueue_trial({"algo": algo, "seed": seed}, user_attrs={GRID_ATTR: [algo, seed]})
    again = [point for point in queued if point in failed]
    if again:
        print(f"sb3_robust.reproduce: queued again the failed grid points {again}")
    return queued


def _taken_by(study: optuna.Study, number: int, point: tuple[str, int]) -> optuna.trial.FrozenTrial | None:
    """An earlier trial of the same point that runs, or any that has finished it: this one yields.

    Optuna hands queued trials out in the order they were queued, so when a later duplicate is taken, the
    earlier trial of its point has been taken already: one of the two always runs, and only one.
    """
    for other in study.get_trials(deepcopy=False, states=(TrialState.COMPLETE, TrialState.RUNNING)):
        if other.number != number and _params(other) == point:
            if other.state == TrialState.COMPLETE or other.number < number:
                return other
    return None


def objective(args: argparse.Namespace) -> Callable[[optuna.Trial], float]:
    def run(trial: optuna.Trial) -> float:
        point = trial.user_attrs.get(GRID_ATTR)
        if point is None and {"algo", "seed"} <= trial.params.keys():  # an older version's queued retry
            point = [trial.params["algo"], trial.params["seed"]]
        if point is None:  # another worker took the last queued point between our check and our ask
            raise optuna.TrialPruned("no grid point was left in the queue")
        zoo_study.tag_worker(trial)
        algo = trial.suggest_categorical("algo", list(args.algos))  # the queued values
        seed = trial.suggest_categorical("seed", list(args.seeds))
        other = _taken_by(trial.study, trial.number, (algo, seed))
        if other is not None:  # queued twice (two workers started at once): run once
            raise optuna.TrialPruned(f"{algo} seed {seed} is trial {other.number} ({other.state.name})")
        print(f"sb3_robust.reproduce: trial {trial.number}: {algo} seed {seed}", flush=True)
        attrs = run_trial(algo, seed, trial.number, args)
        for key, value in attrs.items():
            trial.set_user_attr(key, value)
        return value_of(attrs["summary"])

    return run


def grid_trials(storage: str, study_name: str = STUDY_NAME) -> pd.DataFrame:
    """One row per trial: number, state, algo, seed, value, wall times and run folder."""
    study = optuna.load_study(study_name=study_name, storage=zoo_study.make_storage(storage))
    rows = []
    for t in study.get_trials(deepcopy=False):
        params = _params(t)
        rows.append(
            {
                "trial": t.number,
                "state": t.state.name,
                "algo": params[0] if params else None,
                "seed": params[1] if params else None,
                "value": t.value,
                "train_wall_s": t.user_attrs.get("train_wall_s"),
                "eval_wall_s": t.user_attrs.get("eval_wall_s"),
                "run": t.user_attrs.get("run"),
            }
        )
    return pd.DataFrame(rows)


def _waiting(study: optuna.Study) -> bool:
    return bool(study.get_trials(deepcopy=False, states=(TrialState.WAITING,)))


def prepare(args: argparse.Namespace) -> optuna.Study:
    """Open the study, recover dead workers' trials, record the shipped models and queue the rest."""
    zoo_study.set_heartbeat_interval(args.heartbeat_interval)
    Path(args.out).mkdir(parents=True, exist_ok=True)
    study = _open_study(args)
    zoo_study.recover_study(args.storage, args.study_name, args.heartbeat_interval)
    if args.reuse_shipped is not None:
        reuse_shipped(study, args)
    queue_grid(study, args)
    return study


def work(args: argparse.Namespace) -> int:
    """One worker: run queued grid points until none is left."""
    study = prepare(args)
    failures = []

    def after_each(study: optuna.Study, trial: optuna.trial.FrozenTrial) -> None:
        if trial.state == TrialState.FAIL:
            failures.append(trial.number)
        zoo_study.fail_dead_workers(study)  # a local worker that died meanwhile: its point is queued again
        if not _waiting(study):
            study.stop()

    if _waiting(study):
        # Study.optimize runs Optuna's heartbeat (SQL storages) and fails stale trials before each trial
        study.optimize(objective(args), n_trials=None, catch=(RuntimeError,), callbacks=[after_each])
    print(grid_trials(args.storage, args.study_name).to_string(index=False))
    if failures:
        print(f"sb3_robust.reproduce: trials {failures} failed; the next start queues them again")
    return 1 if failures else 0


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="python -m sb3_robust.reproduce",
        description=__doc__,
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    parser.add_argument("--algos", nargs="+", default=list(ALGORITHMS), help="algorithms of the grid")
    parser.add_argument("--seeds", nargs="+", type=int, default=list(SEEDS), help="training seeds")
    parser.add_argument(
        "--out", default=None, help="run folders (default: runs/comparison, with --recipe runs/reproduce)"
    )
    parser.add_argument(
        "--recipe",
        action="store_true",
        help="the recipe's comparison (docs/studies/recipe_comparison.md): every algorithm on its "
        "learning-to-fly recipe at its own budget, its best checkpoint shipped; its own study and folders",
    )
    parser.add_argument(
        "--storage",
        default=None,
        help="Optuna storage: a journal file (*.log, default <out>/study.log), sqlite:///..., or "
        "postgresql://user:password@host:5432/db shared by workers on several machines",
    )
    parser.add_argument("--study-name", default=None, help="default: comparison, with --recipe reproduce")
    parser.add_argument(
        "--model",
        choices=MODELS,
        default=None,
        help="the model each trial evaluates and ships: its final model (default) or, the default with "
        "--recipe, its best in-training checkpoint",
    )
    parser.add_argument("--workers", type=int, default=1, help="local worker processes")
    parser.add_argument(
        "--reuse-shipped",
        metavar="DIR",
        default=None,
        help="record the models shipped under DIR (with their benchmark tables) as their grid points' "
        "trials instead of training them again",
    )
    parser.add_argument(
        "--ship", metavar="DIR", default=None, help="ship each finished trial's model to DIR (rl-zoo3 layout)"
    )
    parser.add_argument("--heartbeat-interval", type=float, default=zoo_study.DEFAULT_HEARTBEAT_INTERVAL)
    tiny = parser.add_argument_group("budgets (defaults: the yml's recipe and the paper's protocol)")
    tiny.add_argument("--n-timesteps", type=int, default=None, help="training steps (default: the yml's)")
    tiny.add_argument("--episodes", type=int, default=500, help="evaluation episodes per trajectory")
    tiny.add_argument("--eval-freq", type=int, default=None, help="in-training evaluation every N steps")
    tiny.add_argument("--eval-episodes", type=int, default=None, help="in-training evaluation episodes")
    tiny.add_argument("--train-params", nargs="+", default=None, help="more -params for the training")
    tiny.add_argument(
        "--studies", nargs="+", default=["nominal"], help="benchmark --studies (nominal is always kept)"
    )
    tiny.add_argument("--study-episodes", type=int, default=None, help="benchmark --study-episodes")
    return parser


def parse_args(argv: Sequence[str] | None = None) -> argparse.Namespace:
    parser = build_parser()
    args = parser.parse_args(argv)
    unknown = sorted(set(args.algos) - set(ALGORITHMS))
    if unknown:
        parser.error(f"--algos: unknown {unknown}; choose from {list(ALGORITHMS)}")
    if args.workers < 1:
        parser.error("--workers must be at least 1")
    if "nominal" not in args.studies:
        args.studies = ["nominal", *args.studies]
    if args.out is None:
        args.out = str(RECIPE_OUT if args.recipe else DEFAULT_OUT)
    if args.study_name is None:
        args.study_name = RECIPE_STUDY_NAME if args.recipe else STUDY_NAME
    if args.model is None:
        args.model = "best" if args.recipe else "final"
    shipped = {Path(d).resolve() for d in (args.reuse_shipped, args.ship) if d}
    if args.recipe and Path("trained_agents").resolve() in shipped:
        parser.error(
            "--recipe: trained_agents/ holds the comparison's models (make reproduce), not the recipe's; "
            "ship the recipe's to trained_agents/recipe"
        )
    if not args.recipe and Path("trained_agents/recipe").resolve() in shipped:
        parser.error(
            "trained_agents/recipe/ holds the recipe's comparison (--recipe), not the comparison's; ship the "
            "comparison's to trained_agents (make reproduce)"
        )
    if args.storage is None:
        args.storage = str(Path(args.out) / "study.log")
    return args


def main(argv: Sequence[str] | None = None) -> int:
    argv = list(sys.argv[1:] if argv is None else argv)
    args = parse_args(argv)
    try:
        if args.workers == 1:
            return work(args)
        return _local_workers(args, argv)
    except RunFolderTaken as error:
        print(f"sb3_robust.reproduce: error: {error}", file=sys.stderr)
        return 2


def _local_workers(args: argparse.Namespace, argv: list[str]) -> int:
    """``--workers N``: the study is prepared here first, so every worker finds the grid queued."""
    prepare(args)
    one = [*argv, "--workers", "1"]  # the last --workers wins
    workers = []
    for k in range(args.workers):
        log = (Path(args.out) / f"worker_{k}.log").open("w")
        workers.append(subprocess.Popen([sys.executable, "-m", "sb3_robust.reproduce", *one], stdout=log,
                                        stderr=subprocess.STDOUT, env=_threads_env()))  # fmt: skip
        print(f"sb3_robust.reproduce: worker {k} (pid {workers[-1].pid}) logs to {log.name}", flush=True)
    codes = [w.wait() for w in workers]
    print(grid_trials(args.storage, args.study_name).to_string(index=False))
    print(json.dumps({"worker_exit_codes": codes}))
    return max(codes)


if __name__ == "__main__":
    sys.exit(main())
