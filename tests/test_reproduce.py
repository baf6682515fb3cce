"""``make reproduce`` and ``make results``: a tiny grid, a killed worker, the results page's numbers.

The grid runs as a user runs it (``python -m sb3_robust.reproduce`` in a subprocess), through the same code
as the full runs, on 2 algorithms x 1 seed at 300 steps with 2 evaluation episodes. Its first worker is
killed (with its training subprocess) in the middle of the second trial and restarted. No clock decides
when: the second trial's training stops at a rendezvous (``tests/rendezvous.py``, two fifos), and the kill
lands while it waits there.
"""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import uuid
from pathlib import Path

import optuna
import pandas as pd
import postgres
import pytest
import rendezvous
from optuna.trial import TrialState

from sb3_robust import reproduce, results
from sb3_robust.zoo import study as zoo_study
from sb3_robust.zoo.runs import RunFolderTaken

REPO = Path(__file__).resolve().parents[1]
postgres_url = postgres.postgres_url  # the fixture, shared with tests/test_zoo.py
TINY = [
    "--algos", "td3", "rddpg", "--seeds", "1", "--n-timesteps", "300", "--episodes", "2",
    "--eval-freq", "200", "--eval-episodes", "1", "--train-params", "learning_starts:100",
]  # fmt: skip


def _env() -> dict[str, str]:
    # the repository, and tests/ for the rendezvous callback the trainings load
    path = os.pathsep.join([str(REPO), str(REPO / "tests"), *filter(None, [os.environ.get("PYTHONPATH")])])
    return {**os.environ, "OMP_NUM_THREADS": "1", "MKL_NUM_THREADS": "1", "MPLBACKEND": "Agg",
            "PYTHONPATH": path}  # fmt: skip


def _worker(out: Path, log: Path, *extra: str) -> subprocess.Popen:
    # its own process group, so that the kill takes its training subprocess too (a lost node); its output
    # goes to a file, which never fills up and blocks it as a pipe could
    ship = ["--ship", str(out.parent / "shipped")]
    with log.open("w") as stream:
        return subprocess.Popen(
            [sys.executable, "-m", "sb3_robust.reproduce", *TINY, *extra, "--out", str(out), *ship],
            cwd=out.parent, env=_env(), stdout=stream, stderr=subprocess.STDOUT, text=True,
            start_new_session=True,
        )  # fmt: skip


def _finish(worker: subprocess.Popen, log: Path) -> str:
    worker.wait()
    output = log.read_text()
    assert worker.returncode == 0, output[-3000:]
    return output


def _trials(out: Path) -> list[optuna.trial.FrozenTrial]:
    storage = zoo_study.make_storage(str(out / "study.log"))
    return optuna.load_study(study_name=reproduce.STUDY_NAME, storage=storage).get_trials()


@pytest.fixture(scope="module")
def grid(tmp_path_factory: pytest.TempPathFactory) -> dict:
    """The tiny grid: its first worker SIGKILLed in its second trial's training, then restarted to the end.

    The first worker's trainings load the rendezvous: TD3's (trial 0) passes it, RDDPG's (trial 1) stops
    there, and the test kills the worker's process group while it waits.
    """
    root = tmp_path_factory.mktemp("reproduce")
    out, meeting = root / "grid", rendezvous.make_fifos(root / "rendezvous")
    # the -params callback list replaces the yml's: the in-training evaluation, then the rendezvous
    paper_eval = {reproduce.PAPER_EVAL: {"eval_freq": 200, "n_episodes": 1}}
    held = ["--train-params", "learning_starts:100", rendezvous.callback_param(meeting, paper_eval)]
    victim = _worker(out, root / "victim.log", *held)
    try:
        arrived = rendezvous.wait_for(meeting, victim)
        assert arrived, (
            f"the worker ended before the rendezvous:\n{(root / 'victim.log').read_text()[-3000:]}"
        )
        before = _trials(out)  # read while the worker waits: trial 0 complete, trial 1 running
    finally:
        if victim.poll() is None:
            os.killpg(victim.pid, signal.SIGKILL)
        victim.wait()  # reaped: its pid no longer exists
    output = _finish(_worker(out, root / "restart.log"), root / "restart.log")
    _finish(_worker(out, root / "again.log"), root / "again.log")  # a third start, with nothing left to do
    return {"out": out, "before": before, "after": _trials(out), "output": output, "victim": victim}


def test_killed_reproduction_keeps_its_finished_trials_and_completes_the_rest(grid: dict) -> None:
    assert grid["victim"].returncode == -signal.SIGKILL
    before, after = grid["before"], grid["after"]
    kept = {t.number: (t.params, t.value) for t in before if t.state == TrialState.COMPLETE}
    assert [t.state for t in before] == [TrialState.COMPLETE, TrialState.RUNNING]
    zombie = before[1]
    assert len(kept) == 1 and zombie.user_attrs[reproduce.GRID_ATTR] == ["rddpg", 1]
    assert f"failed the trials [{zombie.number}] of dead workers" in grid["output"]
    assert {t.number: (t.params, t.value) for t in after if t.number in kept} == kept  # kept, unchanged
    assert after[zombie.number].state == TrialState.FAIL
    retry = [t for t in after if t.system_attrs.get("failed_trial") == zombie.number]
    assert len(retry) == 1 and retry[0].state == TrialState.COMPLETE
    assert retry[0].params == zombie.params  # the interrupted grid point is rerun
    # every grid point is complete once, and the third start added nothing
    complete = sorted((t.params["algo"], t.params["seed"]) for t in after if t.state == TrialState.COMPLETE)
    assert complete == [("rddpg", 1), ("td3", 1)]
    assert len(after) == 3


def test_each_trial_stores_its_numbers_and_run_folder(grid: dict) -> None:
    for t in (t for t in grid["after"] if t.state == TrialState.COMPLETE):
        attrs = t.user_attrs
        run, algo = Path(attrs["run"]), t.params["algo"]
        # each trial in the folder it claimed, the killed try's left as it was
        assert run == grid["out"].resolve() / f"{algo}_1" / f"trial_{t.number}" / algo / "QuadTrack-v0_1"
        assert (run / "QuadTrack-v0.zip").is_file() and attrs[
            "model"
        ] == "QuadTrack-v0.zip"  # the final model
        assert (run / "evaluations.csv").is_file()  # the in-training evaluation ran at --eval-freq
        summary = pd.DataFrame(attrs["summary"])
        assert sorted(zip(summary["condition"], summary["trajectory"], strict=True)) == [
            ("nominal", "traj1"),
            ("nominal", "traj2"),
            ("uniform 0.2 N", "traj1"),
            ("uniform 0.2 N", "traj2"),
        ]
        assert (summary["n_episodes"] == 2).all()
        forces = summary[summary["condition"] == "uniform 0.2 N"]["mean"]
        assert t.value == pytest.approx(forces.mean())
        stored = pd.read_csv(run / "benchmark" / "protocol" / "summary.csv")
        assert sorted(stored["mean"]) == pytest.approx(sorted(forces))
        assert attrs["train_wall_s"] > 0 and attrs["eval_wall_s"] > 0
        assert attrs["n_timesteps"] == 300 and attrs["episodes"] == 2
        assert attrs[zoo_study.WORKER_ATTR].rpartition(":")[2].isdigit()


def test_each_finished_trial_is_shipped_with_its_benchmark_tables(grid: dict) -> None:
    shipped = grid["out"].parent / "shipped"
    for trial in grid["after"]:
        if trial.state != TrialState.COMPLETE:
            continue
        folder = reproduce.shipped_folder(shipped, trial.params["algo"], trial.params["seed"])
        assert (folder / f"{reproduce.ENV}.zip").is_file()
        assert reproduce.summary_records(folder / "benchmark") == trial.user_attrs["summary"]


def test_the_tiny_trials_are_listed_but_not_used_by_the_results_page(grid: dict, tmp_path: Path) -> None:
    page = tmp_path / "guide" / "results.md"
    page.parent.mkdir()
    code = results.main(
        [
            "--storage",
            str(grid["out"] / "study.log"),
            "--shipped",
            str(tmp_path / "none"),
            "--page",
            str(page),
            "--figures",
            str(tmp_path / "_static" / "results"),
            "--no-controller",
            "--robustness",
            str(tmp_path / "none"),
        ]
    )
    assert code == 0
    text = page.read_text()
    assert "**The full grid is not complete**: 0 of 35" in text
    assert "2 complete study trial(s) at a reduced budget" in text
    assert "No evaluated model was found" in text


def test_the_killed_try_keeps_its_folder_and_its_retry_gets_its_own(grid: dict) -> None:
    zombie = grid["before"][1]
    dead = reproduce.trial_folder(grid["out"], "rddpg", 1, zombie.number)
    assert (dead / "train.log").is_file() and not (dead / "benchmark.log").exists()  # killed in training
    (retry,) = [t for t in grid["after"] if t.system_attrs.get("failed_trial") == zombie.number]
    assert Path(retry.user_attrs["run"]).is_relative_to(
        reproduce.trial_folder(grid["out"].resolve(), "rddpg", 1, retry.number)
    )


def test_two_machines_share_one_grid_over_postgres(postgres_url: str, tmp_path: Path) -> None:
    """Two workers, each with its own --out as on two machines, started together on one PostgreSQL grid.

    Both may queue the grid; each point is still trained once, and a point queued twice yields to the
    earlier trial.
    """
    name = f"grid-{uuid.uuid4().hex[:8]}"
    machines = [tmp_path / f"machine_{k}" for k in (0, 1)]
    shared = ["--storage", postgres_url, "--study-name", name]
    workers = [_worker(out, out.with_suffix(".log"), *shared) for out in machines]
    for worker, out in zip(workers, machines, strict=True):
        _finish(worker, out.with_suffix(".log"))
    trials = optuna.load_study(study_name=name, storage=zoo_study.storage_url(postgres_url)).trials
    complete = [t for t in trials if t.state == TrialState.COMPLETE]
    assert sorted(reproduce._params(t) for t in complete) == [("rddpg", 1), ("td3", 1)]
    assert all(t.state == TrialState.PRUNED for t in trials if t not in complete)  # duplicates only
    for t in complete:
        run = Path(t.user_attrs["run"])
        algo = t.params["algo"]
        assert any(run == m.resolve() / f"{algo}_1" / f"trial_{t.number}" / algo / "QuadTrack-v0_1"
                   for m in machines)  # fmt: skip
        assert (run / "best_model.zip").is_file()


def test_a_trial_folder_that_exists_already_is_refused_before_anything_runs(tmp_path: Path) -> None:
    args = reproduce.parse_args([*TINY, "--out", str(tmp_path)])
    taken = reproduce.trial_folder(tmp_path, "td3", 1, 0)
    taken.mkdir(parents=True)
    (taken / "train.log").write_text("another study's trial 0\n")
    with pytest.raises(RunFolderTaken, match=f"the run folder {taken} holds another run's files"):
        reproduce.run_trial("td3", 1, 0, args)
    assert [p.name for p in taken.iterdir()] == ["train.log"]  # never written into


def test_train_command_keeps_the_yml_callbacks_and_overrides_the_evaluation() -> None:
    args = reproduce.parse_args(TINY)
    command = reproduce.train_command("rddpg", 1, Path("/x"), args)
    params = command[command.index("-params") + 1 :]
    assert params[1] == "learning_starts:100"  # the user's --train-params come last, so they win
    callbacks = eval(params[0].partition(":")[2])
    assert callbacks == [
        {"sb3_robust.common.callbacks.FreezeAdversary": {"until": 100000}},
        {"sb3_robust.common.callbacks.AverageUserIterates": {"start": 225000, "every": 1000}},
        {
            "sb3_robust.evaluation.callbacks.PaperEvalCallback": {
                "eval_freq": 200,
                "n_episodes": 1,
                "asynchronous": True,
            }
        },
    ]
    full = reproduce.parse_args([])
    assert full.algos == list(reproduce.ALGORITHMS) and full.seeds == [1, 2, 3, 4, 5]
    assert full.storage == str(Path("runs/comparison/study.log")) and full.episodes == 500
    assert full.study_name == "comparison"


def test_the_comparison_trains_each_algorithm_s_own_yml_at_the_default_s_budget() -> None:
    """The default grid: RDDPG, RDPG and RARL on their yml (the default's game), the rest at 450 000 steps."""
    args = reproduce.parse_args([])
    # the comparison's trials evaluate and ship their final models, the recipe's their best checkpoints
    assert args.model == "final" and reproduce.parse_args(["--recipe"]).model == "best"
    assert reproduce.parse_args(["--model", "best"]).model == "best"
    for algo in ("rddpg", "rdpg", "rarl"):
        command = reproduce.train_command(algo, 1, Path("/x"), args)
        assert "--conf-file" not in command and "-n" not in command  # hyperparams/<algo>.yml as it is
    td3 = reproduce.train_command("td3", 1, Path("/x"), args)
    assert "--conf-file" not in td3 and td3[td3.index("-n") + 1] == "450000"
    # the in-training evaluation's override keeps the yml's own callbacks (its adversary's freeze)
    tiny = reproduce.parse_args(["--eval-freq", "200"])
    command = reproduce.train_command("rarl", 1, Path("/x"), tiny)
    callbacks = eval(command[command.index("-params") + 1].partition(":")[2])
    assert callbacks[0] == {"sb3_robust.common.callbacks.FreezeAdversary": {"until": 100000}}


def test_the_recipe_grid_trains_each_recipe_at_its_own_budget() -> None:
    args = reproduce.parse_args(["--recipe"])
    assert args.out == str(Path("runs/reproduce")) and args.study_name == "reproduce"
    assert "-params" not in reproduce.train_command("td3", 3, Path("/x"), args)  # the yml as it is
    assert "--conf-file" not in reproduce.train_command("td3", 1, Path("/x"), args)
    for algo in ("rddpg", "rdpg", "rarl"):  # a recipe of their own, not their recommended setting
        command = reproduce.train_command(algo, 1, Path("/x"), args)
        assert Path(command[command.index("--conf-file") + 1]).parts[-2:] == ("recipe", f"{algo}.yml")
        assert "-n" not in command


def test_a_grid_ships_only_into_its_own_folder(capsys: pytest.CaptureFixture) -> None:
    with pytest.raises(SystemExit):
        reproduce.parse_args(["--reuse-shipped", "trained_agents/recipe", "--ship", "trained_agents/recipe"])
    assert "holds the recipe's comparison" in capsys.readouterr().err
    with pytest.raises(SystemExit):
        reproduce.parse_args(["--recipe", "--ship", "trained_agents"])
    assert "holds the comparison's models" in capsys.readouterr().err
    assert reproduce.parse_args(["--ship", "trained_agents"]).ship == "trained_agents"


def _shipped(tmp_path: Path, algo: str, seed: int) -> Path:
    """A shipped folder holding only a real shipped model's benchmark tables."""
    source = REPO / "trained_agents" / "recipe" / "td3" / f"{reproduce.ENV}_1" / "benchmark"
    target = reproduce.shipped_folder(tmp_path / "shipped", algo, seed) / "benchmark"
    for condition in ("protocol", "nominal"):
        (target / condition).mkdir(parents=True)
        (target / condition / "summary.csv").write_text((source / condition / "summary.csv").read_text())
    return tmp_path / "shipped"


def test_shipped_models_become_finished_grid_points_that_no_worker_trains_again(tmp_path: Path) -> None:
    shipped = _shipped(tmp_path, "td3", 1)
    argv = ["--algos", "td3", "rddpg", "--seeds", "1", "--out", str(tmp_path / "grid")]
    args = reproduce.parse_args([*argv, "--reuse-shipped", str(shipped)])
    (tmp_path / "grid").mkdir()
    study = reproduce._open_study(args)

    assert reproduce.reuse_shipped(study, args) == [("td3", 1)]
    assert reproduce.reuse_shipped(study, args) == []  # once only
    (trial,) = study.get_trials()
    protocol = pd.read_csv(shipped / "td3" / f"{reproduce.ENV}_1" / "benchmark" / "protocol" / "summary.csv")
    assert trial.state == TrialState.COMPLETE
    assert trial.params == {"algo": "td3", "seed": 1}
    assert trial.value == pytest.approx(protocol["mean"].mean(), rel=1e-12)
    assert results.full_budget(trial.user_attrs)  # so the results page would use it
    # the grid counts it: the one point queued is RDDPG's, and only once
    assert reproduce.queue_grid(study, args) == [("rddpg", 1)]
    assert reproduce.queue_grid(study, args) == []
    (waiting,) = study.get_trials(states=(TrialState.WAITING,))
    assert waiting.user_attrs[reproduce.GRID_ATTR] == ["rddpg", 1]


def test_a_study_started_again_over_another_grid_is_refused_with_both_grids_named(tmp_path: Path) -> None:
    out = tmp_path / "grid"
    out.mkdir()
    args = reproduce.parse_args(["--algos", "td3", "rddpg", "--seeds", "1", "--out", str(out),
                                 "--reuse-shipped", str(_shipped(tmp_path, "td3", 1))])  # fmt: skip
    reproduce.reuse_shipped(reproduce._open_study(args), args)
    other = reproduce.parse_args(["--algos", "td3", "--seeds", "1", "--out", str(out)])
    with pytest.raises(SystemExit, match=r"\['td3', 'rddpg'\], not \['td3'\].*--study-name"):
        reproduce._open_study(other)


def test_shipped_tables_without_their_models_are_recorded_and_say_how_to_train_them(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    """A study's folder commits its benchmark tables, not its models: the grid still records the tables as
    finished trials, and one line names the command that trains and ships the models again."""
    shipped = _shipped(tmp_path, "rddpg", 1)
    args = reproduce.parse_args(
        ["--algos", "rddpg", "--seeds", "1", "--reuse-shipped", str(shipped),
         "--out", str(tmp_path / "grid")]
    )  # fmt: skip
    (tmp_path / "grid").mkdir()
    study = reproduce._open_study(args)
    assert reproduce.reuse_shipped(study, args) == [("rddpg", 1)]
    assert reproduce.queue_grid(study, args) == []
    lines = [line for line in capsys.readouterr().out.splitlines() if "not their models" in line]
    assert lines == [
        f"sb3_robust.reproduce: {shipped} holds the benchmark tables of 1 grid points but not their models; "
        f"to train and ship them again: python -m sb3_robust.reproduce --ship {shipped}"
    ]
    # with its model beside its tables, nothing to say
    with_model = _shipped(tmp_path / "with_model", "td3", 1)
    (reproduce.shipped_folder(with_model, "td3", 1) / f"{reproduce.ENV}.zip").write_bytes(b"a model")
    args = reproduce.parse_args(
        [
            "--algos",
            "td3",
            "--seeds",
            "1",
            "--reuse-shipped",
            str(with_model),
            "--out",
            str(tmp_path / "another_grid"),
        ]
    )
    (tmp_path / "another_grid").mkdir()
    assert reproduce.reuse_shipped(reproduce._open_study(args), args) == [("td3", 1)]
    assert "not their models" not in capsys.readouterr().out
