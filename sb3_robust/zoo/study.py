"""Crash-safe shared studies: worker bookkeeping, heartbeats and the recovery of a dead worker's trial.

rl-zoo3 hands ``--storage`` to Optuna as a plain URL, so Optuna's own heartbeat (an ``RDBStorage``
option) is off. A worker killed mid-trial (SIGKILL, OOM, a lost node) would leave its trial ``RUNNING``
for ever: ``--max-total-trials`` counts it, and its configuration is never finished. The bridge closes
that gap without touching rl-zoo3:

* every sampler is wrapped by :func:`track_workers`: at the start of a trial it records the worker
  (``host:pid``) as a user attribute and, on an SQL storage (PostgreSQL, sqlite), starts a daemon thread
  that writes Optuna's heartbeat for the trial every ``heartbeat_interval`` seconds;
* before a worker starts optimizing, :func:`recover_study` fails the trials of dead workers (an SQL trial
  whose heartbeat is older than the grace period; a journal-file trial whose worker ran on this host
  and no longer exists) and re-queues each once with the same parameters, through Optuna's
  :class:`~optuna.storages.RetryFailedTrialCallback`.

Finished trials are never touched: Optuna commits each trial's result when it ends, so a crash loses at
most the trials that were running.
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
    "make_storage",
    "recover_study",
    "save_study_plots",
    "set_heartbeat_interval",
    "storage_url",
    "track_workers",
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


def make_storage(url: str) -> BaseStorage:
    """The Optuna storage behind a ``--storage`` value, as rl-zoo3 reads it (``*.log`` = journal file)."""
    url = storage_url(url)
    if url.endswith(".log"):
        return JournalStorage(optuna.storages.journal.JournalFileBackend(url))
    return _rdb_storage(url)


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
            time.sleep(0.5 + random.random())
    raise AssertionError("unreachable")


def _start_heartbeat(storage: BaseStorage, trial_id: int) -> None:
    """Beat at once, then every interval until the trial has finished (SQL storages only)."""
    if not hasattr(storage, "record_heartbeat"):  # the journal file has no heartbeat table
        return
    interval = _heartbeat_interval
    storage.record_heartbeat(trial_id)  # type: ignore[attr-defined]

    def loop() -> None:
        sleeper = threading.Event()
        while not sleeper.wait(interval):
            try:
                if storage.get_trial(trial_id).state.is_finished():
                    return
                storage.record_heartbeat(trial_id)  # type: ignore[attr-defined]
            except Exception:  # a transient database error must not take the worker down
                continue

    threading.Thread(target=loop, name=f"heartbeat-trial-{trial_id}", daemon=True).start()


def track_workers(
    sampler: Callable[[optuna.Trial, int, int, dict], dict[str, Any]],
) -> Callable[[optuna.Trial, int, int, dict], dict[str, Any]]:
    """Wrap an rl-zoo3 sampler: tag the trial with its worker and keep its heartbeat while it runs."""

    @functools.wraps(sampler)
    def tracked(trial: optuna.Trial, n_actions: int, n_envs: int, additional_args: dict) -> dict[str, Any]:
        trial.set_user_attr(WORKER_ATTR, worker_id())
        _start_heartbeat(trial.storage, trial._trial_id)
        return sampler(trial, n_actions, n_envs, additional_args)

    tracked._sb3_robust_tracked = True  # type: ignore[attr-defined]
    return tracked


def _retry_once() -> RetryFailedTrialCallback:
    with warnings.catch_warnings():  # "experimental since v2.8": stable enough for what we use
        warnings.simplefilter("ignore", optuna.exceptions.ExperimentalWarning)
        return RetryFailedTrialCallback(max_retry=1)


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


def recover_study(url: str, study_name: str, heartbeat_interval: float | None = None) -> list[int]:
    """Fail the trials of dead workers and re-queue each once; return the numbers of the failed trials.

    A no-op when the study does not exist yet. Safe to run while other workers are optimizing: only a
    trial without a fresh heartbeat (SQL) or whose local worker process is gone (journal file) is failed.
    """
    interval = _heartbeat_interval if heartbeat_interval is None else heartbeat_interval
    storage = make_storage(url)
    if isinstance(storage, RDBStorage):
        # The same database, seen through a storage with Optuna's heartbeat switched on.
        with warnings.catch_warnings():  # heartbeat_interval is "experimental" since Optuna 2.9
            warnings.simplefilter("ignore", optuna.exceptions.ExperimentalWarning)
            storage = _rdb_storage(
                storage_url(url),
                heartbeat_interval=max(1, round(interval)),
                grace_period=max(1, round(3 * interval)),
                failed_trial_callback=_retry_once(),
            )
    if study_name not in {summary.study_name for summary in storage.get_all_studies()}:
        return []
    study = optuna.load_study(study_name=study_name, storage=storage)
    before = {t.number for t in study.get_trials(deepcopy=False, states=(TrialState.FAIL,))}
    if isinstance(storage, RDBStorage):
        optuna.storages.fail_stale_trials(study)
    else:
        retry = _retry_once()
        for trial in study.get_trials(deepcopy=False, states=(TrialState.RUNNING,)):
            if _dead_local_worker(trial) and storage.set_trial_state_values(trial._trial_id, TrialState.FAIL):
                retry(study, storage.get_trial(trial._trial_id))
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
