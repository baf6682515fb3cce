"""Crash-safe shared studies: worker bookkeeping, heartbeats and the recovery of a dead worker's trial.

A worker killed mid-trial (SIGKILL, OOM, a lost node) leaves its trial ``RUNNING`` for ever:
``--max-total-trials`` counts it, and its configuration is never finished. Optuna's own answer is the
heartbeat of an :class:`~optuna.storages.RDBStorage` built with ``heartbeat_interval``, ``grace_period``
and ``failed_trial_callback``: ``Study.optimize`` then beats for each running trial, and at each trial's
start fails the trials whose last beat is older than the grace period and hands them to the callback.
This module uses it wherever the bridge builds the study's storage itself (:func:`make_storage` with an
interval; ``make reproduce`` does), and adds what it lacks:

* :func:`recover_study`, before a worker joins a study, runs Optuna's ``fail_stale_trials`` and then fails
  the trials whose worker (the user attribute ``sb3_robust_worker``, ``host:pid``, set by
  :func:`tag_worker`) ran on this host and no longer exists. That second test needs no clock: it is how a
  journal file (which has no heartbeat) is recovered, and on SQL it recovers a local worker at once,
  without waiting out the grace period. Each failed trial is queued again once with the same parameters
  by Optuna's :class:`~optuna.storages.RetryFailedTrialCallback`.
* rl-zoo3's ``-optimize`` builds its study from the ``--storage`` string itself
  (``optuna.create_study(storage=url)``), so Optuna's heartbeat is off there and ``Study.optimize`` beats
  for nobody. Measured with Optuna 4.6 on sqlite (``heartbeat_interval=1``, ``grace_period=2``, 2.5 s after
  the last write): that study's storage reports ``get_heartbeat_interval() == None``; a ``RUNNING`` trial
  that never beat is left ``RUNNING`` by ``fail_stale_trials`` (Optuna only fails trials with a beat
  older than the grace period), while one that beat once is failed and queued again. So for rl-zoo3's
  trials :func:`track_workers` writes the beats (``RDBStorage.record_heartbeat``, Optuna's public method)
  from a small thread, and recovery is Optuna's.

Finished trials are never touched: Optuna commits each trial's result when it ends, so a crash loses at
most the trials that were running. Only Optuna's public API is used.
"""

from __future__ import annotations

import functools
import os
import random
import socket
import threading
import time
import warnings
from collections.abc import Callable
from pathlib import Path
from typing import Any

import optuna
from optuna.storages import BaseStorage, JournalStorage, RDBStorage, RetryFailedTrialCallback
from optuna.trial import TrialState

__all__ = [
    "DEFAULT_HEARTBEAT_INTERVAL",
    "WORKER_ATTR",
    "fail_dead_workers",
    "make_storage",
    "recover_study",
    "save_study_plots",
    "set_heartbeat_interval",
    "storage_url",
    "tag_worker",
    "track_workers",
    "trial_id",
]

WORKER_ATTR = "sb3_robust_worker"
DEFAULT_HEARTBEAT_INTERVAL = 10.0
_heartbeat_interval = DEFAULT_HEARTBEAT_INTERVAL


def set_heartbeat_interval(seconds: float) -> None:
    """Seconds between two heartbeats of a running trial (the grace period is three intervals)."""
    global _heartbeat_interval
    if not seconds > 0:
        raise ValueError(f"--heartbeat-interval={seconds}: the interval must be a positive number of seconds")
    _heartbeat_interval = float(seconds)


def worker_id() -> str:
    """``host:pid`` of this process."""
    return f"{socket.gethostname()}:{os.getpid()}"


def storage_url(url: str) -> str:
    """``postgresql://`` with the declared driver, psycopg2, unless psycopg 3 is installed.

    SQLAlchemy 2.1 made psycopg 3 the default driver of ``postgresql://``; the ``zoo`` extra declares
    psycopg2-binary, so a plain URL names it explicitly. Any other URL is returned unchanged.
    """
    scheme, sep, rest = url.partition("://")
    if scheme not in ("postgresql", "postgres") or not sep:
        return url
    try:
        import psycopg  # noqa: F401
    except ImportError:
        return f"postgresql+psycopg2://{rest}"
    return url


def _retry_once() -> RetryFailedTrialCallback:
    with warnings.catch_warnings():  # "experimental since v2.8": stable enough for what we use
        warnings.simplefilter("ignore", optuna.exceptions.ExperimentalWarning)
        return RetryFailedTrialCallback(max_retry=1)


def make_storage(url: str, heartbeat_interval: float | None = None) -> BaseStorage:
    """The Optuna storage behind a ``--storage`` value, as rl-zoo3 reads it (``*.log`` = journal file).

    With ``heartbeat_interval`` an SQL storage has Optuna's heartbeat on: a beat every interval (whole
    seconds, at least 1), a grace period of three intervals, and each stale trial queued again once.
    """
    url = storage_url(url)
    if url.endswith(".log"):
        return JournalStorage(optuna.storages.journal.JournalFileBackend(url))
    if heartbeat_interval is None:
        return _rdb_storage(url)
    with warnings.catch_warnings():  # heartbeat_interval is "experimental" since Optuna 2.9
        warnings.simplefilter("ignore", optuna.exceptions.ExperimentalWarning)
        return _rdb_storage(
            url,
            heartbeat_interval=max(1, round(heartbeat_interval)),
            grace_period=max(1, round(3 * heartbeat_interval)),
            failed_trial_callback=_retry_once(),
        )


def _rdb_storage(url: str, **kwargs: Any) -> RDBStorage:
    """``RDBStorage(url)``, retried: workers started together on a fresh database race to create Optuna's
    tables, and the loser gets a unique-violation error although the schema is then complete."""
    import sqlalchemy.exc

    for attempt in range(5):
        try:
            return RDBStorage(url, **kwargs)
        except sqlalchemy.exc.DatabaseError:
            if attempt == 4:
                raise
            time.sleep(0.5 + random.random())  # back off, so that the retries do not race again
    raise AssertionError("unreachable")


def trial_id(trial: optuna.Trial) -> int:
    """The storage's id of a running trial, through the storage's public lookups."""
    storage = trial.storage
    return storage.get_trial_id_from_study_id_trial_number(
        storage.get_study_id_from_name(trial.study.study_name), trial.number
    )


def _start_heartbeat(trial: optuna.Trial) -> None:
    """Beat at once, then every interval until the trial has finished (SQL storages without Optuna's own)."""
    storage = trial.storage
    if not hasattr(storage, "record_heartbeat") or storage.get_heartbeat_interval() is not None:
        return  # a journal file has no heartbeat; a storage with Optuna's heartbeat beats itself
    interval, own_id = _heartbeat_interval, trial_id(trial)
    storage.record_heartbeat(own_id)

    def loop() -> None:
        sleeper = threading.Event()
        while not sleeper.wait(interval):
            try:
                if storage.get_trial(own_id).state.is_finished():
                    return
                storage.record_heartbeat(own_id)
            except Exception:  # a transient database error must not take the worker down
                continue

    threading.Thread(target=loop, name=f"heartbeat-trial-{trial.number}", daemon=True).start()


def tag_worker(trial: optuna.Trial) -> None:
    """Record this process (``host:pid``) as the trial's worker."""
    trial.set_user_attr(WORKER_ATTR, worker_id())


def track_workers(
    sampler: Callable[[optuna.Trial, int, int, dict], dict[str, Any]],
) -> Callable[[optuna.Trial, int, int, dict], dict[str, Any]]:
    """Wrap an rl-zoo3 sampler: tag the trial with its worker and keep its heartbeat while it runs."""

    @functools.wraps(sampler)
    def tracked(trial: optuna.Trial, n_actions: int, n_envs: int, additional_args: dict) -> dict[str, Any]:
        tag_worker(trial)
        _start_heartbeat(trial)
        return sampler(trial, n_actions, n_envs, additional_args)

    tracked._sb3_robust_tracked = True  # type: ignore[attr-defined]
    return tracked


def _process_alive(pid: int) -> bool:
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except PermissionError:  # exists, owned by someone else
        return True
    return True


def _dead_local_worker(trial: optuna.trial.FrozenTrial) -> bool:
    host, _, pid = str(trial.user_attrs.get(WORKER_ATTR, "")).rpartition(":")
    return host == socket.gethostname() and pid.isdigit() and not _process_alive(int(pid))


def fail_dead_workers(study: optuna.Study) -> list[int]:
    """Fail the running trials whose worker ran on this host and is gone; queue each again once.

    Return the numbers of the trials this call failed (another worker failing one first is not counted).
    """
    retry, failed = _retry_once(), []
    for trial in study.get_trials(deepcopy=False, states=(TrialState.RUNNING,)):
        if not _dead_local_worker(trial):
            continue
        try:
            frozen = study.tell(trial.number, state=TrialState.FAIL)
        except (ValueError, optuna.exceptions.UpdateFinishedTrialError):
            continue  # finished meanwhile, or failed by another recovering worker
        retry(study, frozen)
        failed.append(trial.number)
    return failed


def recover_study(url: str, study_name: str, heartbeat_interval: float | None = None) -> list[int]:
    """Fail the trials of dead workers and re-queue each once; return the numbers of the failed trials.

    A no-op when the study does not exist yet. Safe to run while other workers are optimizing: only a
    trial without a fresh heartbeat (SQL) or whose local worker process is gone is failed.
    """
    interval = _heartbeat_interval if heartbeat_interval is None else heartbeat_interval
    storage = make_storage(url, heartbeat_interval=interval)
    if study_name not in {summary.study_name for summary in storage.get_all_studies()}:
        return []
    study = optuna.load_study(study_name=study_name, storage=storage)
    before = {t.number for t in study.get_trials(deepcopy=False, states=(TrialState.FAIL,))}
    with warnings.catch_warnings():  # fail_stale_trials is "experimental" since Optuna 2.9
        warnings.simplefilter("ignore", optuna.exceptions.ExperimentalWarning)
        optuna.storages.fail_stale_trials(study)  # Optuna's heartbeat (a no-op on a journal file)
    fail_dead_workers(study)
    failed = sorted(
        t.number
        for t in study.get_trials(deepcopy=False, states=(TrialState.FAIL,))
        if t.number not in before
    )
    if failed:
        print(
            f"sb3_robust: failed the trials {failed} of dead workers in study {study_name!r}; re-queued them"
        )
    return failed


def save_study_plots(
    study: optuna.Study, history: Path, importances: Path, symlog: float | None = None
) -> None:
    """Optuna's optimisation history and parameter importances (matplotlib backend) as two PNGs.

    Importances use Optuna's PED-ANOVA evaluator (the default, fANOVA, needs scikit-learn). ``symlog``: a
    linear threshold for a symmetric-log value axis, where a few diverged trials dwarf the others.
    """
    from matplotlib import pyplot as plt

    with warnings.catch_warnings():  # the matplotlib backend is marked experimental
        warnings.simplefilter("ignore", optuna.exceptions.ExperimentalWarning)
        evaluator = optuna.importance.PedAnovaImportanceEvaluator()
        for draw, path in (
            (optuna.visualization.matplotlib.plot_optimization_history, history),
            (
                lambda s: optuna.visualization.matplotlib.plot_param_importances(s, evaluator=evaluator),
                importances,
            ),
        ):
            ax = draw(study)
            if symlog is not None and path == history:
                ax.set_yscale("symlog", linthresh=symlog)
            ax.figure.set_size_inches(7, 4)
            ax.figure.tight_layout()
            Path(path).parent.mkdir(parents=True, exist_ok=True)
            ax.figure.savefig(path, dpi=100)
            plt.close(ax.figure)
