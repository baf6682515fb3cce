"""Exclusive run folders (issue 27): runs started at one instant into one ``-f`` never share a folder.

The trainings are released together by a ``multiprocessing.Barrier``, so that they all reach rl-zoo3's
"latest id + 1" at once; the assertions hold for any order in which they then run. Nothing here waits on
a clock: the parent waits on the children's exit sentinels, and breaks the barrier if one dies early.
"""

from __future__ import annotations

import multiprocessing
import sys
import threading
from multiprocessing.connection import wait
from pathlib import Path

import pytest
import rendezvous
import yaml
from stable_baselines3 import TD3

from sb3_robust import train
from sb3_robust.zoo import runs

ENV = "LinearGame-v0"
N_RUNS = 4  # the 2-core machine: four processes already queue for the cores
# 100 steps, 50 of them gradient steps: enough for a model that saves and loads
TINY = ["--algo", "td3", "--env", ENV, "-n", "100", "--eval-freq", "-1", "--num-threads", "1",
        "-params", "learning_starts:50"]  # fmt: skip


def _load_yaml(path: Path) -> dict:
    with open(path) as f:
        return yaml.load(f, Loader=yaml.UnsafeLoader)  # rl-zoo3 writes OrderedDicts


def _start_together(argvs: list[list[str]], logs: list[Path]) -> list[int]:
    """Spawn one training per argv, release them at one barrier, return their exit codes."""
    context = multiprocessing.get_context("spawn")
    barrier = context.Barrier(len(argvs))
    processes = [
        context.Process(target=rendezvous.train_at_barrier, args=(barrier, argv, str(log)))
        for argv, log in zip(argvs, logs, strict=True)
    ]
    for process in processes:
        process.start()
    running = {process.sentinel: process for process in processes}
    while running:
        for sentinel in wait(list(running)):
            process = running.pop(sentinel)
            # a ready sentinel can precede the exit status: join() reaps it (exitcode may read None before)
            process.join()
            if process.exitcode != 0:
                barrier.abort()  # the others would wait for it for ever
    return [process.exitcode for process in processes]


def test_trainings_started_at_one_instant_each_claim_their_own_folder(tmp_path: Path) -> None:
    seeds = list(range(1, N_RUNS + 1))
    logs = [tmp_path / f"train_{seed}.log" for seed in seeds]
    argvs = [[*TINY, "--seed", str(seed), "-f", str(tmp_path / "logs")] for seed in seeds]
    codes = _start_together(argvs, logs)
    assert codes == [0] * N_RUNS, "\n".join(log.read_text()[-2000:] for log in logs)

    folders = sorted((tmp_path / "logs" / "td3").iterdir())
    assert [f.name for f in folders] == [f"{ENV}_{k}" for k in range(1, N_RUNS + 1)]  # distinct, no gap
    printed = {}
    for seed, log in zip(seeds, logs, strict=True):  # each run printed its own folder
        (line,) = [line for line in log.read_text().splitlines() if line.startswith("Log path: ")]
        printed[seed] = Path(line.removeprefix("Log path: "))
    assert sorted(printed.values()) == folders
    for seed, folder in printed.items():
        # the run's config folder: rl-zoo3 writes the seed to args.yml, beside config.yml
        assert _load_yaml(folder / ENV / "args.yml")["seed"] == seed
        assert dict(_load_yaml(folder / ENV / "config.yml"))["learning_starts"] == 50
        model = TD3.load(folder / f"{ENV}.zip", device="cpu")
        assert (model.seed, model.num_timesteps) == (seed, 100)
        assert [p.name for p in folder.glob("*.monitor.csv")] == ["0.monitor.csv"]  # one run's monitor


def test_concurrent_claims_get_distinct_folders_and_skip_taken_ones(tmp_path: Path) -> None:
    """Threads at one barrier claim at once; an older version's folder in the way is skipped, untouched."""
    old = tmp_path / f"{ENV}_2"
    old.mkdir()
    (old / "evaluations.csv").write_text("an older run's\n")
    barrier, claimed = threading.Barrier(8), []

    def claim() -> None:
        barrier.wait()
        claimed.append(runs.claim_next_run(tmp_path, ENV))

    threads = [threading.Thread(target=claim) for _ in range(8)]
    for thread in threads:
        thread.start()
    for thread in threads:
        thread.join()
    # rl-zoo3's latest id is 2, so the claims start at 3; none is the old folder or shared
    assert sorted(p.name for p in claimed) == sorted(f"{ENV}_{k}" for k in range(3, 11))
    assert [p.name for p in old.iterdir()] == ["evaluations.csv"]
    assert runs.claim_next_run(tmp_path, ENV, suffix="_abc") == tmp_path / f"{ENV}_11_abc"


def test_a_named_folder_that_holds_another_runs_files_is_refused_in_one_line(tmp_path: Path) -> None:
    taken = tmp_path / "trials" / "trial_0"
    taken.mkdir(parents=True)
    (taken / "evaluations.npz").write_bytes(b"another study's trial 0")
    with pytest.raises(runs.RunFolderTaken) as error:
        runs.claim_folder(taken)
    message = str(error.value)
    assert "\n" not in message and f"the run folder {taken} holds another run's files" in message
    assert "remove that folder or choose another one" in message
    assert (taken / "evaluations.npz").read_bytes() == b"another study's trial 0"  # never written into
    empty = tmp_path / "empty"
    empty.mkdir()
    with pytest.raises(runs.RunFolderTaken, match=f"the run folder {empty} exists already"):
        runs.claim_folder(empty)
    assert runs.claim_folder(tmp_path / "new" / "trial_1").is_dir()


def test_optimize_refuses_a_trial_folder_of_another_study(tmp_path: Path, capsys) -> None:
    """``--optimization-log-path``: trial 0 of a new study meets trial 0 of an older one and stops."""
    trials = tmp_path / "trials"
    (trials / "trial_0").mkdir(parents=True)
    (trials / "trial_0" / "best_model.zip").write_bytes(b"the older study's model")
    argv = [*TINY, "-f", str(tmp_path / "logs"), "-optimize", "--n-trials", "1", "--n-evaluations", "1",
            "--eval-episodes", "1", "--no-optim-plots", "--optimization-log-path", str(trials)]  # fmt: skip
    with pytest.raises(SystemExit) as exit_info:
        train.main(argv)
    assert exit_info.value.code == 2
    (line,) = capsys.readouterr().err.strip().splitlines()
    assert line.startswith("sb3-robust-train: error: the run folder ")
    assert f"{trials / 'trial_0'} holds another run's files (best_model.zip" in line
    assert (trials / "trial_0" / "best_model.zip").read_bytes() == b"the older study's model"


def test_a_failed_start_removes_only_the_folder_it_created_and_leaves_sys_argv(
    tmp_path: Path, capsys
) -> None:
    """A robust algorithm on an env without the disturbance channel fails in setup, after the claim."""
    other = tmp_path / "rddpg" / "Pendulum-v1_1"
    other.mkdir(parents=True)
    (other / "0.monitor.csv").write_text("another run's, without a model\n")
    argv_before = list(sys.argv)
    with pytest.raises(SystemExit) as exit_info:
        train.main(["--algo", "rddpg", "--env", "Pendulum-v1", "-n", "100", "-f", str(tmp_path)])
    assert exit_info.value.code == 2
    assert "does not offer the disturbance channel" in capsys.readouterr().err
    assert sorted(p.name for p in (tmp_path / "rddpg").iterdir()) == ["Pendulum-v1_1"]  # its _2 is gone
    assert (other / "0.monitor.csv").is_file()  # another run's folder, holding no model, is kept
    assert sys.argv == argv_before  # the bridge parses its own list; it never rewrites sys.argv
