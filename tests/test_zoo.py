"""The rl-zoo3 bridge: commands run as a user runs them (subprocesses, tiny budgets), plus the pieces.

Every subprocess uses one torch thread: on a shared 2-core machine, torch's default of 2 threads per
process made a 300-step TD3 run 10x slower. No test waits on a clock: a worker is killed at a rendezvous
(``tests/rendezvous.py``), and no subprocess has a time limit that a loaded machine could pass.
"""

from __future__ import annotations

import argparse
import io
import os
import signal
import subprocess
import sys
import uuid
import zipfile
from contextlib import redirect_stdout
from pathlib import Path
from typing import Any

import gymnasium as gym
import optuna
import postgres
import pytest
import rendezvous
import yaml
from optuna.trial import TrialState

from sb3_robust import zoo
from sb3_robust.zoo import cli, samplers, study
from sb3_robust.zoo.cli import prepare_argv

REPO = Path(__file__).resolve().parents[1]
postgres_url = postgres.postgres_url  # the fixture, shared with tests/test_reproduce.py
REGISTERED = zoo.register()  # the algorithms of zoo.ALGORITHMS that exist in this checkout
EVERY_ALGO = ["td3", *REGISTERED]
ENV = "LinearGame-v0"
# learning_starts 100: the 500-step runs do gradient steps (the yml's 1000 would only collect data).
FAST = ["--num-threads", "1", "--seed", "0", "-params", "learning_starts:100"]


def _env() -> dict[str, str]:
    # tests/ on the path: the workers' trainings load the rendezvous callback from there
    path = os.pathsep.join([str(REPO / "tests"), *filter(None, [os.environ.get("PYTHONPATH")])])
    return {**os.environ, "OMP_NUM_THREADS": "1", "MKL_NUM_THREADS": "1", "MPLBACKEND": "Agg",
            "PYTHONPATH": path}  # fmt: skip


def _cmd(module: str, *args: str) -> list[str]:
    return [sys.executable, "-m", f"sb3_robust.{module}", *args]


def run(module: str, *args: str, cwd: Path, check: bool = True) -> subprocess.CompletedProcess:
    """Run ``python -m sb3_robust.<module> args`` in ``cwd``; on failure show its output."""
    result = subprocess.run(_cmd(module, *args), cwd=cwd, env=_env(), capture_output=True, text=True)
    if check and result.returncode != 0:
        raise AssertionError(
            f"exit {result.returncode}\nstdout:\n{result.stdout[-3000:]}\nstderr:\n{result.stderr[-3000:]}"
        )
    return result


def _latest_run(folder: Path) -> Path:
    return max(folder.glob(f"{ENV}_*"), key=lambda p: int(p.name.rsplit("_", 1)[1]))


def _load_yaml(path: Path) -> Any:
    with open(path) as f:
        return yaml.load(f, Loader=yaml.UnsafeLoader)  # rl-zoo3 writes OrderedDicts


# ---------------------------------------------------------------------------------------------------
# Training every algorithm, then enjoy and plots on the saved models
# ---------------------------------------------------------------------------------------------------


# One process runs the command for every algorithm in turn, exactly as the console script does
# (sb3_robust.train.main(argv)): the imports (about 5 s of CPU each) are paid once, not per algorithm.
TRAIN_EACH = (
    "import sys\nfrom sb3_robust.train import main\nalgos, args = sys.argv[1].split(','), sys.argv[2:]\n"
    "for a in algos:\n    main(['--algo', a, *args])"
)


@pytest.fixture(scope="module")
def trained(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """``train -n 500`` for every algorithm on LinearGame-v0."""
    folder = tmp_path_factory.mktemp("zoo_train")
    args = ["--env", ENV, "-n", "500", "--eval-freq", "-1", "-f", "logs", *FAST]
    result = subprocess.run(
        [sys.executable, "-c", TRAIN_EACH, ",".join(EVERY_ALGO), *args],
        cwd=folder,
        env=_env(),
        capture_output=True,
        text=True,
    )
    assert result.returncode == 0, f"{result.stdout[-3000:]}\n{result.stderr[-3000:]}"
    return folder


@pytest.mark.parametrize("algo", EVERY_ALGO)
def test_train_uses_the_shipped_hyperparameters(trained: Path, algo: str) -> None:
    from rl_zoo3.utils import ALGOS

    run_dir = trained / "logs" / algo / f"{ENV}_1"
    model = ALGOS[algo].load(run_dir / f"{ENV}.zip", device="cpu")
    assert model.num_timesteps == 500
    config = dict(_load_yaml(run_dir / ENV / "config.yml"))
    shipped = yaml.safe_load((zoo.hyperparams_dir() / f"{algo}.yml").read_text())[ENV]
    # The run used the package's file (rl-zoo3 has no entry for this env), with the -params override.
    assert config == {**shipped, "learning_starts": 100}
    assert model.batch_size == shipped["batch_size"] and model.gamma == shipped["gamma"]
    if "eta" in shipped:
        assert model.eta == shipped["eta"]
    if algo == "td3_dr":  # domain randomisation: the training env draws uniform forces
        assert _load_yaml(run_dir / ENV / "args.yml")["env_kwargs"] is None
        assert config["env_kwargs"] == {"disturbance": "uniform"}


def test_enjoy_replays_the_saved_model(trained: Path) -> None:
    algo = "rddpg" if "rddpg" in REGISTERED else "td3"
    result = run(
        "enjoy", "--algo", algo, "--env", ENV, "--no-render", "-n", "250", "--num-threads", "1", cwd=trained
    )
    assert f"logs/{algo}/{ENV}_1/{ENV}.zip" in result.stdout  # found in ./logs without -f
    assert "2 Episodes" in result.stdout and "Mean reward" in result.stdout


def test_plot_train_reads_the_training_logs(trained: Path) -> None:
    result = run("plots", "plot_train", "--algo", "td3", "--env", ENV, "-f", "logs", cwd=trained)
    assert result.returncode == 0, result.stderr


# ---------------------------------------------------------------------------------------------------
# Tuning: sqlite study, --trial-id reload, pruning
# ---------------------------------------------------------------------------------------------------

TUNE_ALGO = "td3_dr"  # stock TD3 underneath: with a fixed seed the whole study is deterministic


@pytest.fixture(scope="module")
def sqlite_study(tmp_path_factory: pytest.TempPathFactory) -> tuple[Path, str, str]:
    """Two trials of ``-optimize`` on sqlite, evaluated under the uniform disturbance (robust objective).

    Random sampler, median pruner active from the second trial, seed 1: trial 1 ends up below trial 0 and
    is pruned (the run is deterministic, so the test can say so).
    """
    folder = tmp_path_factory.mktemp("zoo_tune")
    storage = f"sqlite:///{folder / 'study.db'}"
    result = run(
        "train", "--algo", TUNE_ALGO, "--env", ENV, "-n", "200", "-optimize", "--n-trials", "2",
        "--n-evaluations", "2", "--eval-episodes", "1", "--storage", storage, "--study-name", "tune",
        "--sampler", "random", "--pruner", "median", "--n-startup-trials", "1",
        "--eval-env-kwargs", "disturbance:'uniform'", "--no-optim-plots", "-f", "logs",
        "--num-threads", "1", "--seed", "1", "-params", "learning_starts:100",
        cwd=folder,
    )  # fmt: skip
    assert "eval_env_kwargs={'disturbance': 'uniform'}" in result.stdout
    return folder, storage, result.stdout


def test_optimize_two_trials_on_sqlite(sqlite_study: tuple[Path, str, str]) -> None:
    folder, storage, _ = sqlite_study
    trials = optuna.load_study(study_name="tune", storage=storage).trials
    assert len(trials) == 2
    for trial in trials:
        assert trial.state in (TrialState.COMPLETE, TrialState.PRUNED)
        assert 1 in trial.intermediate_values  # the evaluation callback reported to Optuna
        assert trial.user_attrs[study.WORKER_ATTR].endswith(tuple("0123456789"))
        assert (
            samplers.LEARNING_RATE_RANGE[0]
            <= trial.params["learning_rate"]
            <= samplers.LEARNING_RATE_RANGE[1]
        )
        assert 2 ** trial.params["batch_size_pow"] in (64, 128, 256, 512)
        assert trial.params["net_width"] in samplers.NET_WIDTHS
    assert list((folder / "logs" / TUNE_ALGO).glob(f"report_{ENV}_2-trials-200-*.csv"))


def test_trial_id_zero_which_rl_zoo3_skips_is_passed_as_params(sqlite_study: tuple[Path, str, str]) -> None:
    from rl_zoo3.hyperparams_opt import HYPERPARAMS_CONVERTER
    from rl_zoo3.utils import StoreDict

    _, storage, _ = sqlite_study
    base = [
        "--algo",
        TUNE_ALGO,
        "--env",
        ENV,
        "--storage",
        storage,
        "--study-name",
        "tune",
        "--trial-id",
        "0",
    ]
    argv = prepare_argv([*base, "-params", "learning_starts:7"], "train", "p")
    tokens = argv[len(argv) - argv[::-1].index("-params") :]  # the last -params is the one rl-zoo3 keeps
    parser = argparse.ArgumentParser()
    parser.add_argument("-params", nargs="+", action=StoreDict)
    parsed = parser.parse_args(["-params", *tokens]).params
    expected = HYPERPARAMS_CONVERTER[TUNE_ALGO](
        optuna.load_study(study_name="tune", storage=storage).trials[0].params
    )
    assert parsed == {**expected, "learning_starts": 7}


def test_pruning_stops_a_trial_below_the_median(sqlite_study: tuple[Path, str, str]) -> None:
    _, storage, _ = sqlite_study
    first, second = optuna.load_study(study_name="tune", storage=storage).trials
    assert first.state == TrialState.COMPLETE and set(first.intermediate_values) == {1, 2}
    assert second.state == TrialState.PRUNED, (first.intermediate_values, second.intermediate_values)
    # The median pruner's rule: the trial's best value so far is below the completed trials' median.
    assert max(second.intermediate_values.values()) < first.intermediate_values[second.last_step]


def test_trial_id_reloads_the_trial_through_the_converter(sqlite_study: tuple[Path, str, str]) -> None:
    from rl_zoo3.utils import ALGOS

    folder, storage, _ = sqlite_study
    params = optuna.load_study(study_name="tune", storage=storage).trials[1].params
    run(
        "train", "--algo", TUNE_ALGO, "--env", ENV, "-n", "150", "--eval-freq", "-1", "--storage", storage,
        "--study-name", "tune", "--trial-id", "1", "-f", "logs", *FAST, cwd=folder,
    )  # fmt: skip
    run_dir = _latest_run(folder / "logs" / TUNE_ALGO)  # -optimize made an (empty) run folder too
    config = dict(_load_yaml(run_dir / ENV / "config.yml"))
    assert config["batch_size"] == 2 ** params["batch_size_pow"]
    assert config["policy_kwargs"] == {"net_arch": [params["net_width"]] * 2}
    assert config["learning_rate"] == pytest.approx(params["learning_rate"])
    assert config["noise_std"] == pytest.approx(params["noise_std"])
    model = ALGOS[TUNE_ALGO].load(run_dir / f"{ENV}.zip", device="cpu")
    assert model.batch_size == 2 ** params["batch_size_pow"]
    assert model.action_noise._sigma[0] == pytest.approx(params["noise_std"])


# ---------------------------------------------------------------------------------------------------
# PostgreSQL: two workers on one study; a worker killed mid-study
# ---------------------------------------------------------------------------------------------------


def _worker(
    url: str, name: str, cwd: Path, n_trials: int, n_timesteps: int, *extra: str, algo: str = "td3_dr"
) -> tuple[subprocess.Popen, Path]:
    """An ``-optimize`` worker; its output goes to a file (a pipe could fill up and block it)."""
    log = cwd / f"worker-{uuid.uuid4().hex[:8]}.log"
    with log.open("w") as stream:
        worker = subprocess.Popen(
            _cmd(
                "train", "--algo", algo, "--env", ENV, "-n", str(n_timesteps), "-optimize", "--n-trials",
                str(n_trials), "--n-evaluations", "1", "--eval-episodes", "1", "--storage", url,
                "--study-name", name, "--no-optim-plots", "-f", "logs", "--num-threads", "1",
                "-params", "learning_starts:100", *extra,
            ),
            cwd=cwd, env=_env(), stdout=stream, stderr=subprocess.STDOUT, text=True,
        )  # fmt: skip
    return worker, log


def _output(worker: subprocess.Popen, log: Path) -> str:
    worker.wait()
    output = log.read_text()
    assert worker.returncode == 0, output[-3000:]
    return output


def test_two_workers_share_one_postgres_study(postgres_url: str, tmp_path: Path) -> None:
    name = f"two-workers-{uuid.uuid4().hex[:8]}"
    algo = "rddpg" if "rddpg" in REGISTERED else "td3_dr"  # the sampler with eta, end to end
    workers = [
        _worker(postgres_url, name, tmp_path, 2, 150, "--seed", str(seed), algo=algo) for seed in (1, 2)
    ]
    outputs = [_output(*worker) for worker in workers]
    trials = optuna.load_study(study_name=name, storage=study.storage_url(postgres_url)).trials
    assert sorted(t.number for t in trials) == [0, 1, 2, 3]
    assert all(t.state in (TrialState.COMPLETE, TrialState.PRUNED) for t in trials)
    if algo == "rddpg":
        assert all(samplers.ETA_RANGE[0] <= t.params["eta"] <= samplers.ETA_RANGE[1] for t in trials)
    workers_seen = {t.user_attrs[study.WORKER_ATTR] for t in trials}
    assert workers_seen == {f"{os.uname().nodename}:{p.pid}" for p, _ in workers}
    # started together into one -f, each worker claimed a run folder of its own and printed it
    printed = sorted(line.split("Log path: ")[1] for out in outputs for line in out.splitlines()
                     if line.startswith("Log path: "))  # fmt: skip
    assert printed == [f"logs/{algo}/{ENV}_1", f"logs/{algo}/{ENV}_2"]


def test_killed_worker_keeps_finished_trials_and_restart_continues(postgres_url: str, tmp_path: Path) -> None:
    """The worker's second trial stops at a rendezvous, and is killed there: no clock, no poll.

    The restarted worker on this host sees that the killed one is gone and fails its trial at once, without
    waiting out the heartbeat's grace period (which is for workers on other machines).
    """
    name = f"crash-{uuid.uuid4().hex[:8]}"
    meeting = rendezvous.make_fifos(tmp_path / "rendezvous")
    held = ["-params", "learning_starts:100", rendezvous.callback_param(meeting)]
    victim, log = _worker(postgres_url, name, tmp_path, 50, 200, "--seed", "1", *held)
    try:
        assert rendezvous.wait_for(meeting, victim), f"the worker ended first:\n{log.read_text()[-3000:]}"
        before = optuna.load_study(study_name=name, storage=study.storage_url(postgres_url)).trials
    finally:
        victim.kill()
        victim.wait()
    assert victim.returncode == -signal.SIGKILL
    assert [t.state.is_finished() for t in before] == [True, False]  # trial 0 finished, trial 1 running
    kept = {before[0].number: before[0].value}
    zombie = before[1]

    restarted = _worker(postgres_url, name, tmp_path, 1, 150, "--seed", "2")
    out = _output(*restarted)
    assert f"failed the trials [{zombie.number}] of dead workers" in out

    after = optuna.load_study(study_name=name, storage=study.storage_url(postgres_url)).trials
    assert {t.number: t.value for t in after if t.number in kept} == kept  # every finished trial kept
    assert after[zombie.number].state == TrialState.FAIL
    retry = [t for t in after if t.system_attrs.get("failed_trial") == zombie.number]  # set by the retry
    assert len(retry) == 1 and retry[0].state in (TrialState.COMPLETE, TrialState.PRUNED)
    # the interrupted configuration is rerun, in the same study: killed in training, it had every parameter
    assert retry[0].params == zombie.params and zombie.params


def test_train_parser_has_exactly_rl_zoo3_train_flags(monkeypatch: pytest.MonkeyPatch) -> None:
    """The bridge parses rl-zoo3's command line itself: its flags must be rl-zoo3's, no more, no fewer."""
    import re

    from rl_zoo3.train import train

    def flags(help_text: str) -> set[str]:
        return set(re.findall(r"(?<![\w-])(--?[A-Za-z][\w-]*)", help_text.split("options:", 1)[1]))

    monkeypatch.setattr(sys, "argv", ["train.py", "--help"])  # rl-zoo3's train() reads only sys.argv
    zoo_help = io.StringIO()
    with redirect_stdout(zoo_help), pytest.raises(SystemExit):
        train()
    assert flags(cli.train_parser("p").format_help()) == flags(zoo_help.getvalue())


def test_recovery_keeps_a_trial_of_another_host_whose_heartbeat_is_fresh(tmp_path: Path) -> None:
    """For a worker on another host Optuna's heartbeat decides, with the options the bridge sets.

    A trial that beat just now is within its grace period (an hour here) and is kept. That Optuna fails one
    whose beat is older than the grace period is Optuna's own behaviour, measured in the study module's
    docstring; a test of it would have to wait out a clock.
    """
    url = f"sqlite:///{tmp_path / 'beats.db'}"
    shared = optuna.create_study(study_name="s", storage=url)
    remote = shared.ask({"x": optuna.distributions.FloatDistribution(0, 1)})
    remote.set_user_attr(study.WORKER_ATTR, "another-host:1")
    beats = study.make_storage(url, heartbeat_interval=1200)  # grace: 3 intervals = 1 hour
    assert (beats.get_heartbeat_interval(), beats.grace_period) == (1200, 3600)
    assert isinstance(beats.get_failed_trial_callback(), optuna.storages.RetryFailedTrialCallback)
    beats.record_heartbeat(study.trial_id(remote))
    assert study.recover_study(url, "s", heartbeat_interval=1200) == []
    assert shared.trials[remote.number].state == TrialState.RUNNING


def test_journal_recovery_fails_trials_of_dead_local_workers(tmp_path: Path) -> None:
    path = str(tmp_path / "study.log")
    journal = optuna.create_study(study_name="j", storage=study.make_storage(path))
    dead = subprocess.Popen([sys.executable, "-c", "pass"])
    dead.wait()
    zombie = journal.ask({"x": optuna.distributions.FloatDistribution(0, 1)})
    zombie.set_user_attr(study.WORKER_ATTR, f"{os.uname().nodename}:{dead.pid}")
    alive = journal.ask({"x": optuna.distributions.FloatDistribution(0, 1)})
    alive.set_user_attr(study.WORKER_ATTR, study.worker_id())
    done = journal.ask({"x": optuna.distributions.FloatDistribution(0, 1)})
    journal.tell(done, 1.0)

    assert study.recover_study(path, "j") == [zombie.number]
    trials = optuna.load_study(study_name="j", storage=study.make_storage(path)).trials
    states = [t.state for t in trials]
    assert states[:3] == [TrialState.FAIL, TrialState.RUNNING, TrialState.COMPLETE]
    assert states[3] == TrialState.WAITING and trials[3].params == zombie.params
    assert study.recover_study(path, "j") == []  # idempotent
    assert study.recover_study(path, "no-such-study") == []


# ---------------------------------------------------------------------------------------------------
# Errors a user can make
# ---------------------------------------------------------------------------------------------------


def test_bad_algorithm_name_is_a_clear_cli_error(tmp_path: Path) -> None:
    result = run("train", "--algo", "rdpgg", "--env", ENV, cwd=tmp_path, check=False)
    assert result.returncode == 2
    assert "unknown algorithm --algo 'rdpgg'" in result.stderr and "Did you mean" in result.stderr
    assert "Traceback" not in result.stderr


def test_bad_hyperparameter_in_the_yml_is_a_clear_error(
    tmp_path: Path, capsys: pytest.CaptureFixture
) -> None:
    algo = TUNE_ALGO
    entry = dict(yaml.safe_load((zoo.hyperparams_dir() / f"{algo}.yml").read_text())[ENV])
    entry["learning_rat"] = 1e-3
    bad = tmp_path / "bad.yml"
    bad.write_text(yaml.safe_dump({ENV: entry}))
    with pytest.raises(SystemExit) as exit_info:
        prepare_argv(["--algo", algo, "--env", ENV, "-conf", str(bad)], "train", "sb3-robust-train")
    assert exit_info.value.code == 2
    err = capsys.readouterr().err
    assert f"{bad}, entry '{ENV}': unknown hyperparameter 'learning_rat'" in err and "'learning_rate'" in err
    # The same check covers -params, and keys rl-zoo3 sets from its own flags.
    for params, expected in (["gama:0.9"], "'gama'"), (["seed:3"], "from its flag --seed"):
        with pytest.raises(SystemExit):
            prepare_argv(["--algo", algo, "--env", ENV, "-params", *params], "train", "sb3-robust-train")
        assert expected in capsys.readouterr().err


def test_record_video_refuses_an_env_that_does_not_render(capsys: pytest.CaptureFixture) -> None:
    with pytest.raises(SystemExit):
        prepare_argv(["--algo", "td3", "--env", ENV], "record_video", "sb3-robust-record-video")
    assert f"{ENV} renders no rgb_array frames" in capsys.readouterr().err


def test_declared_but_missing_algorithm_says_so(
    monkeypatch: pytest.MonkeyPatch, capsys: pytest.CaptureFixture
) -> None:
    entry = zoo.ZooAlgorithm(
        "sb3_robust.not_built_yet:Ghost", samplers.sample_td3_params, samplers.convert_td3_params
    )
    monkeypatch.setitem(zoo.ALGORITHMS, "ghost", entry)
    with pytest.raises(SystemExit):
        prepare_argv(["--algo", "ghost", "--env", ENV], "train", "sb3-robust-train")
    assert "'ghost' is declared by sb3_robust.zoo but not available" in capsys.readouterr().err


def test_trial_id_without_its_study_is_an_error(capsys: pytest.CaptureFixture) -> None:
    for argv, expected in (
        (["--trial-id", "3"], "--trial-id needs the --storage"),
        (["--trial-id", "3", "--storage", "sqlite:///x.db"], "--trial-id needs --study-name"),
    ):
        with pytest.raises(SystemExit):
            prepare_argv(["--algo", "td3", "--env", ENV, *argv], "train", "sb3-robust-train")
        assert expected in capsys.readouterr().err


# ---------------------------------------------------------------------------------------------------
# Defaults the bridge adds, samplers, hyperparameter files, packaging
# ---------------------------------------------------------------------------------------------------


def test_defaults_added_only_when_missing(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.chdir(tmp_path)  # the sqlite storage below is opened relative to the working directory
    folder = str(tmp_path)
    argv = prepare_argv(["--algo", "td3", "--env", ENV, "-optimize", "-f", folder], "train", "p")
    assert argv[-6:] == [
        "--conf-file", str(zoo.hyperparams_file("td3")),
        "--storage", f"{folder}/td3/{ENV}_study.log",
        "--study-name", f"td3_{ENV}",
    ]  # fmt: skip
    own = ["--algo", "td3", "--env", ENV, "-optimize", "--storage", "sqlite:///s.db", "--study-name", "s"]
    assert prepare_argv([*own, "-conf", "my.py"], "train", "p") == [*own, "-conf", "my.py"]
    # Stock algorithm on a stock env: rl-zoo3's own tuned entry (Pendulum-v1 is in its td3.yml).
    assert "--conf-file" not in prepare_argv(["--algo", "td3", "--env", "Pendulum-v1"], "train", "p")
    assert prepare_argv(["--algo", "td3", "--env", ENV], "enjoy", "p")[-2:] == ["--folder", "logs"]
    # The bridge's own flag never reaches rl-zoo3.
    assert "--heartbeat-interval" not in prepare_argv(
        ["--algo", "td3", "--heartbeat-interval", "2"], "enjoy", "p"
    )


@pytest.mark.parametrize("algo", ["td3", *REGISTERED])
def test_sampler_builds_the_algorithm_and_converter_round_trips(algo: str) -> None:
    from rl_zoo3.hyperparams_opt import HYPERPARAMS_CONVERTER, HYPERPARAMS_SAMPLER
    from rl_zoo3.utils import ALGOS

    env = gym.make(ENV)
    trial = optuna.create_study(sampler=optuna.samplers.RandomSampler(seed=0)).ask()
    kwargs = HYPERPARAMS_SAMPLER[algo](trial, 1, 1, {"using_her_replay_buffer": False, "her_kwargs": {}})
    model = ALGOS[algo]("MlpPolicy", env, **kwargs, device="cpu")
    if algo == "td3":
        return  # rl-zoo3's own search space, left as it is
    converted = HYPERPARAMS_CONVERTER[algo](trial.params)
    zoo.validate_hyperparams(algo, converted, "converter")
    assert model.batch_size == converted["batch_size"]
    assert model.policy_kwargs["net_arch"] == converted["policy_kwargs"]["net_arch"]
    if "eta" in converted:
        assert model.eta == converted["eta"]
    with pytest.raises(ValueError, match="sampled for another algorithm"):
        HYPERPARAMS_CONVERTER[algo]({"unrelated": 1})


# The paper's table ("Algorithm parameters"), the same for every algorithm on QuadTrack-v0.
PAPER = {"batch_size": 256, "gamma": 0.99}


#: algorithms whose QuadTrack-v0 entry is the learning-to-fly recipe (the paper's table: hyperparams/paper/)
RECIPE = ("td3", "td3_dr", "rddpg", "rdpg", "rarl", "prmdp", "nrmdp")


def _check_paper_table(algo: str, quad: dict) -> None:
    assert {k: quad[k] for k in PAPER} == PAPER
    noise = quad.get("action_noise", quad.get("noise_std"))
    assert noise == 0.2
    if algo in ("rddpg", "rdpg"):
        assert (quad["learning_rate"], quad["adversary_learning_rate"], quad["critic_learning_rate"]) == (
            1e-4,
            1e-4,
            1e-3,
        )
        assert quad["eta"] == 10.0
    if algo in ("prmdp", "nrmdp"):
        assert quad["alpha"] == 0.1


@pytest.mark.parametrize("algo", ["td3", *zoo.ALGORITHMS])
def test_every_hyperparameter_file_has_the_three_entries_and_the_paper_values(algo: str) -> None:
    path = zoo.hyperparams_file(algo)
    assert path is not None, f"hyperparams/{algo}.yml is missing"
    for key, entry in yaml.safe_load(path.read_text()).items():  # the recommended setting is valid
        if algo in REGISTERED or algo == "td3":
            zoo.validate_hyperparams(algo, entry, f"{path}, entry {key!r}")
    path = zoo.recipe_file(algo)  # the comparison's recipe (RDDPG's own default is the game)
    config = yaml.safe_load(path.read_text())
    assert {"QuadTrack-v0", "LinearGame-v0", "default"} <= set(config)
    quad = config["QuadTrack-v0"]
    if algo in RECIPE:
        # the recipe keeps the paper's batch and gamma, and trains behind the named training options; the
        # game's eta is 5 (the eta^2 |w|^2 term of 10 swamps the flight reward: learning_to_fly.md)
        assert {k: quad[k] for k in PAPER} == PAPER
        assert quad.get("eta", 5.0) == 5.0
        # TD3-DR's one own setting is its training disturbance
        own = {"disturbance": "uniform"} if algo == "td3_dr" else {}
        assert quad["env_kwargs"] == {"max_position_error": 1.0, **own}
        assert [next(iter(w)) for w in quad["env_wrapper"]] == ["gym_quad_adv.training.FlightReward"]
        callbacks = {next(iter(c)): next(iter(c.values())) for c in quad["callback"]}
        assert "sb3_robust.evaluation.callbacks.PaperEvalCallback" in callbacks
        learned_adversary = algo not in ("td3", "td3_dr")
        freeze = callbacks.get("sb3_robust.common.callbacks.FreezeAdversary")
        assert freeze == ({"until": 100000} if learned_adversary else None)
        assert (quad["batch_size"], quad["learning_starts"]) == (256, 15000)
        # 20 batched drones, 0.1 updates per env step: SB3 counts train_freq in steps of the whole batch
        assert quad["n_envs"] == 20 and quad["vec_env_class"] == "gym_quad_adv.vector_env.QuadTrackVecEnv"
        assert quad["gradient_steps"] / (quad["train_freq"] * quad["n_envs"]) == 0.1
        assert quad["n_timesteps"] == 3e5 and quad.get("target_aggregation", "max_cost") == "max_cost"
        paper = yaml.safe_load((zoo.hyperparams_dir() / "paper" / f"{algo}.yml").read_text())
        _check_paper_table(algo, paper["QuadTrack-v0"])
    else:
        _check_paper_table(algo, quad)
    if algo in REGISTERED or algo == "td3":
        for key, entry in config.items():
            zoo.validate_hyperparams(algo, entry, f"{path}, entry {key!r}")


def test_zoo_extra_declares_what_rl_zoo3_does_not_pull_in() -> None:
    import configparser

    config = configparser.ConfigParser()
    config.read(REPO / "setup.cfg")
    extra = {
        line.split("=")[0].split("<")[0].split(">")[0].strip()
        for line in config["options.extras_require"]["zoo"].split("\n")
    }
    # enjoy (requests), the study's csv export (pandas), plots (seaborn), PostgreSQL studies (psycopg2)
    assert {"rl-zoo3", "optuna", "requests", "pandas", "seaborn", "psycopg2-binary"} <= extra
    scripts = config["options.entry_points"]["console_scripts"]
    for name, target in (
        ("sb3-robust-train", "sb3_robust.train:main"),
        ("sb3-robust-plots", "sb3_robust.plots:main"),
    ):
        assert f"{name} = {target}" in scripts


def test_top_level_hyperparams_folder_is_the_package_data() -> None:
    assert (REPO / "hyperparams").resolve() == zoo.hyperparams_dir().resolve()


def test_wheel_ships_the_hyperparameters_and_console_scripts(tmp_path: Path) -> None:
    """A non-editable install finds the files: build the wheel, install it into a folder, look them up."""
    subprocess.run(
        [
            sys.executable,
            "-m",
            "pip",
            "wheel",
            str(REPO),
            "--no-deps",
            "--no-build-isolation",
            "-q",
            "-w",
            str(tmp_path),
        ],
        check=True,
        capture_output=True,
    )
    (wheel,) = tmp_path.glob("sb3_robust-*.whl")
    names = zipfile.ZipFile(wheel).namelist()
    for algo in ["td3", *zoo.ALGORITHMS]:
        assert f"sb3_robust/hyperparams/{algo}.yml" in names
    entry_points = next(n for n in names if n.endswith("entry_points.txt"))
    scripts = zipfile.ZipFile(wheel).read(entry_points).decode()
    for script in ("sb3-robust-train", "sb3-robust-enjoy", "sb3-robust-record-video", "sb3-robust-plots"):
        assert script in scripts
    site = tmp_path / "site"
    subprocess.run(
        [sys.executable, "-m", "pip", "install", "--no-deps", "-q", "--target", str(site), str(wheel)],
        check=True,
        capture_output=True,
    )
    probe = "from sb3_robust.zoo import hyperparams_file; print(hyperparams_file('rddpg'))"
    out = subprocess.run(
        [sys.executable, "-c", probe], cwd=tmp_path, env={**_env(), "PYTHONPATH": str(site)},
        capture_output=True, text=True, check=True,
    ).stdout.strip()  # fmt: skip
    assert out == str(site / "sb3_robust" / "hyperparams" / "rddpg.yml") and Path(out).is_file()


def test_paper_eval_recipe_turns_rl_zoo3_eval_callback_off(capsys):
    """Only one callback may write best_model.zip: the recipe's PaperEvalCallback (the paper's cost)."""
    argv = cli.prepare_argv(["--algo", "td3", "--env", "QuadTrack-v0"], "train", "t")
    assert argv[-2:] == ["--eval-freq", "-1"]
    assert "PaperEvalCallback keeps best_model.zip" in capsys.readouterr().out
    # a callback override without PaperEvalCallback leaves rl-zoo3's EvalCallback as the user set it
    no_paper = ["--algo", "td3", "--env", "QuadTrack-v0", "-params", "callback:[]"]
    assert "--eval-freq" not in cli.prepare_argv(no_paper, "train", "t")
    with pytest.raises(SystemExit) as error:
        cli.prepare_argv(["--algo", "rddpg", "--env", "QuadTrack-v0", "--eval-freq", "1000"], "train", "t")
    assert error.value.code == 2
    assert "both write best_model.zip" in capsys.readouterr().err
