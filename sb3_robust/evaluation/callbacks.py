"""A training callback that evaluates the learner on the paper's environment as it trains.

The learning curve that matters is the paper's cost on the paper's env (``QuadTrack-v0`` with its
defaults, Traj (1) and Traj (2), nominal and under uniform forces), not the shaped training reward.
:class:`PaperEvalCallback` measures it every ``eval_freq`` steps with the batched protocol and appends
one row per (condition, trajectory) to ``evaluations.csv`` in the run's folder, flushed at once, so a
killed run keeps every evaluation it made. ``sb3-robust`` reads that file for the learning-curve figures.
"""

from __future__ import annotations

import csv
import ctypes
import io
import multiprocessing
import os
import shutil
import signal
import sys
import threading
import time
from concurrent.futures import Future, ProcessPoolExecutor
from pathlib import Path
from typing import Any

import torch as th
from stable_baselines3.common.callbacks import BaseCallback
from stable_baselines3.common.vec_env import VecEnvWrapper, VecMonitor

from sb3_robust.common.atomic_files import append_text, atomic_path, save_model, write_text
from sb3_robust.common.two_player import check_count
from sb3_robust.evaluation.stats import summarize
from sb3_robust.evaluation.studies import env_factory, evaluate

__all__ = ["CURVE_COLUMNS", "PaperEvalCallback", "evaluate_policy_file", "selection_score"]

#: the columns of ``evaluations.csv``: ``seconds`` of training (a synchronous evaluation's own time left
#: out), ``wall_seconds`` of wall clock since training started, when the evaluated model was taken
CURVE_COLUMNS = (
    "steps", "seconds", "bound", "trajectory", "mean_cost", "median_cost", "failure_rate", "wall_seconds"
)  # fmt: skip


def _monitor_folder(callback: BaseCallback) -> Path | None:
    """The folder of the training env's ``Monitor`` (or ``VecMonitor``) file: rl-zoo3 puts it in the run's
    folder."""
    env = callback.training_env
    while isinstance(env, VecEnvWrapper):  # a batched env's VecMonitor sits among the VecEnv wrappers
        if isinstance(env, VecMonitor) and env.results_writer is not None:
            return Path(env.results_writer.file_handler.name).parent
        env = env.venv
    try:
        writers = env.get_attr("results_writer")
    except AttributeError:
        return None
    handler = getattr(writers[0], "file_handler", None) if writers else None
    name = getattr(handler, "name", None)
    return Path(name).parent if name else None


#: Linux's ``prctl`` option that sends the calling process a signal when its parent dies
_PR_SET_PDEATHSIG = 1
#: seconds between the watchdog's looks at the worker's parent
PARENT_POLL_SECONDS = 0.5


def _exit_with_parent(parent_pid: int) -> None:
    """The evaluation worker's initializer: make the worker end on its own when its training process dies.

    A training killed with SIGKILL (the OOM killer, a preempted node, ``kill -9``) runs no clean-up, and
    ``ProcessPoolExecutor``'s worker never notices: it waits on its call queue for ever, holding its
    memory and the write end of multiprocessing's resource tracker's pipe, so the tracker (which exits
    when every holder of that pipe has gone) lives for ever too. Two guards, so that the worker goes:

    * on Linux, ``prctl(PR_SET_PDEATHSIG, SIGKILL)``: the kernel kills the worker the moment its parent
      dies. (It fires when the parent *thread* that spawned the worker ends; the executor spawns its
      worker in the thread that submits, the training loop's, which lives as long as training.)
    * everywhere, a daemon thread that polls ``os.getppid()``: an orphan is re-parented, so a changed
      parent id means the training process has gone.
    """
    if sys.platform.startswith("linux"):
        try:
            libc = ctypes.CDLL(None, use_errno=True)
            libc.prctl(_PR_SET_PDEATHSIG, int(signal.SIGKILL), 0, 0, 0)
        except (OSError, AttributeError):  # no libc prctl: the watchdog below still ends the worker
            pass
    if os.getppid() != parent_pid:  # the parent died before the guards were in place
        os._exit(1)
    threading.Thread(target=_watch_parent, args=(parent_pid,), name="parent-watchdog", daemon=True).start()


def _watch_parent(parent_pid: int) -> None:
    """Exit the process at once (no clean-up: nobody is left to read its results) once its parent is gone."""
    while os.getppid() == parent_pid:
        time.sleep(PARENT_POLL_SECONDS)
    os._exit(1)


def _csv_text(rows: list[Any]) -> str:
    """``rows`` as CSV text, as ``csv.writer`` writes them to a file opened with ``newline=""``."""
    buffer = io.StringIO()
    csv.writer(buffer).writerows(rows)
    return buffer.getvalue()


def selection_score(rows: list[dict[str, Any]]) -> float:
    """Mean cost over the rows of one evaluation, plus 1000 times the mean failure rate."""
    costs = [float(row["mean_cost"]) + 1000.0 * float(row["failure_rate"]) for row in rows]
    return sum(costs) / len(costs)


def evaluate_policy_file(
    path: str | Path,
    algorithm: type,
    env_id: str,
    bounds: tuple[float, ...],
    trajectories: tuple[str, ...],
    n_episodes: int,
    seed: int,
    env_kwargs: dict[str, Any] | None = None,
) -> list[dict[str, Any]]:
    """The paper's cost of the model saved at ``path``: one row per (bound, trajectory), without ``steps``
    and ``seconds``. Module-level, so that a worker process can run it on a checkpoint."""
    th.set_num_threads(1)  # the worker shares the machine with the training process
    model = algorithm.load(path, device="cpu")
    return _evaluate(model, env_id, bounds, trajectories, n_episodes, seed, env_kwargs)


def _evaluate(
    model: Any,
    env_id: str,
    bounds: tuple[float, ...],
    trajectories: tuple[str, ...],
    n_episodes: int,
    seed: int,
    env_kwargs: dict[str, Any] | None = None,
) -> list[dict[str, Any]]:
    rows = []
    for bound in bounds:
        table, _ = evaluate(
            {"policy": [model]},
            env_factory(env_id, **(env_kwargs or {})),
            trajectories=trajectories,
            n_episodes=n_episodes,
            disturbance="uniform" if bound > 0 else "none",
            bound=bound,
            seed=seed,
            record=(),
            progress=False,
            backend="batched",
        )
        for summary in summarize(table).to_dict("records"):
            rows.append(
                {
                    "bound": bound,
                    "trajectory": summary["trajectory"],
                    "mean_cost": round(summary["mean"], 3),
                    "median_cost": round(summary["median"], 3),
                    "failure_rate": summary["failure_rate"],
                }
            )
    return rows


class PaperEvalCallback(BaseCallback):
    """Evaluate the model on the paper's env every ``eval_freq`` env steps (and at the end).

    With ``asynchronous`` (the recipes' setting) each evaluation runs in a worker process on the
    second core: the model is saved as ``checkpoints/paper_eval_<steps>_steps.zip`` in the run's folder
    and training goes on while the worker flies it. Its rows reach ``evaluations.csv`` as the worker
    finishes them, in step order, and training waits for the last ones at its end. The rows are the same
    as a synchronous evaluation's: the same episodes and the same model.

    :param eval_freq: env steps between evaluations (counted over all training envs).
    :param n_episodes: episodes per trajectory and condition (the protocol's common random numbers).
    :param bounds: force bounds in N; ``0`` is the nominal condition, others uniform ``+-bound`` per axis.
    :param trajectories: the evaluated targets.
    :param env_id: the evaluation env, with its defaults (the paper's cost and failure rules).
    :param env_kwargs: options of the evaluation env on top of its defaults, for the drone a model is
        trained for (for example ``rotor_time_constants``: a policy trained with rotor lag does not fly
        without it, so its curve on the paper's env would fail every episode).
    :param log_path: the folder of ``evaluations.csv``; by default the run's folder (the ``Monitor``
        file's), else ``runs/evaluations``.
    :param seed: the evaluation's seed (the same episodes at every evaluation). Keep it apart from the
        final evaluation's (``python -m sb3_robust.benchmark`` uses 0), so that choosing the best model
        on these episodes does not bias the final numbers.
    :param save_best: also save the model with the lowest selection score so far as ``best_model.zip``
        beside ``evaluations.csv``: the mean cost over every evaluated condition and trajectory, plus
        1000 times the failure rate (a model that fails is never "best" over one that flies).
    :param asynchronous: evaluate checkpoints in a worker process while training goes on.
    :param verbose: print each evaluation's line.
    """

    def __init__(
        self,
        eval_freq: int = 25_000,
        n_episodes: int = 50,
        bounds: tuple[float, ...] = (0.0, 0.2),
        trajectories: tuple[str, ...] = ("traj1", "traj2"),
        env_id: str = "QuadTrack-v0",
        env_kwargs: dict[str, Any] | None = None,
        log_path: str | None = None,
        seed: int = 1000,
        save_best: bool = True,
        asynchronous: bool = False,
        verbose: int = 1,
    ) -> None:
        super().__init__(verbose)
        self.eval_freq = check_count(eval_freq, "eval_freq", minimum=1)
        self.n_episodes = check_count(n_episodes, "n_episodes", minimum=1)
        self.bounds, self.trajectories = tuple(float(b) for b in bounds), tuple(trajectories)
        self.env_id, self.log_path, self.seed = env_id, log_path, int(seed)
        self.env_kwargs = dict(env_kwargs or {})
        self.path: Path | None = None
        self._next = self.eval_freq
        self._start = 0.0
        self._elapsed = 0.0  # training seconds before this process (a resumed run)
        self._wall_elapsed, self._wall_start = 0.0, 0.0
        self._last_step = -1
        self.save_best = bool(save_best)
        self.asynchronous = bool(asynchronous)
        self.best_score = float("inf")
        self._pool: ProcessPoolExecutor | None = None
        self._pending: list[tuple[int, tuple[float, float], Path, Future]] = []  # steps, clocks, zip, rows

    def _init_callback(self) -> None:
        folder = Path(self.log_path) if self.log_path else _monitor_folder(self) or Path("runs/evaluations")
        folder.mkdir(parents=True, exist_ok=True)
        self.path = folder / "evaluations.csv"
        if self.path.exists() and self.path.stat().st_size > 0:
            with self.path.open() as f:
                rows = list(csv.DictReader(f))
            if rows:  # resumed: continue the clock and the best score where the file stops
                self._elapsed = float(rows[-1]["seconds"])
                self._wall_elapsed = float(rows[-1].get("wall_seconds") or self._elapsed)
                by_step: dict[str, list[dict[str, str]]] = {}
                for row in rows:
                    by_step.setdefault(row["steps"], []).append(row)
                self.best_score = min(selection_score(group) for group in by_step.values())
        else:
            write_text(self.path, _csv_text([CURVE_COLUMNS]))
        self._next = (self.num_timesteps // self.eval_freq + 1) * self.eval_freq
        self._start = self._wall_start = time.perf_counter()

    def _on_step(self) -> bool:
        if self.num_timesteps >= self._next:
            self._next += self.eval_freq
            self.evaluate_now()
        self._collect(wait=False)
        return True

    def _on_training_end(self) -> None:
        # rl-zoo3 calls on_training_end a second time (its finally clause): evaluate each step once
        if self._last_step != self.num_timesteps:
            self.evaluate_now()
        self._collect(wait=True)
        if self._pool is not None:
            self._pool.shutdown()
            self._pool = None

    def _training_seconds(self) -> float:
        return self._elapsed + time.perf_counter() - self._start

    def evaluate_now(self) -> list[dict[str, Any]]:
        """Evaluate the model at the current step: at once, or (asynchronous) by submitting its checkpoint
        to the worker; return the rows written now (none yet when asynchronous)."""
        seconds = self._training_seconds()
        wall = self._wall_elapsed + time.perf_counter() - self._wall_start
        self._last_step = self.num_timesteps
        settings = (self.env_id, self.bounds, self.trajectories, self.n_episodes, self.seed, self.env_kwargs)
        if not self.asynchronous:
            rows = _evaluate(self.model, *settings)
            self._record(self.num_timesteps, (seconds, wall), rows, None)
            # the evaluation's time is not training time
            self._start = time.perf_counter() - (seconds - self._elapsed)
            return rows
        assert self.path is not None
        checkpoint = self.path.parent / "checkpoints" / f"paper_eval_{self.num_timesteps}_steps.zip"
        save_model(self.model, checkpoint)  # whole or absent: the worker never loads half a zip
        if self._pool is None:  # spawn: a fresh interpreter, never a fork of torch's threads
            self._pool = ProcessPoolExecutor(
                max_workers=1,
                mp_context=multiprocessing.get_context("spawn"),
                initializer=_exit_with_parent,  # a training killed with SIGKILL leaves no worker behind
                initargs=(os.getpid(),),
            )
        future = self._pool.submit(evaluate_policy_file, checkpoint, type(self.model), *settings)
        self._pending.append((self.num_timesteps, (seconds, wall), checkpoint, future))
        return []

    def _collect(self, wait: bool) -> None:
        """Write the finished evaluations, in step order (all of them, with ``wait``)."""
        while self._pending and (wait or self._pending[0][3].done()):
            steps, clocks, checkpoint, future = self._pending.pop(0)
            self._record(steps, clocks, future.result(), checkpoint)

    def _record(
        self, steps: int, clocks: tuple[float, float], rows: list[dict[str, Any]], checkpoint: Path | None
    ) -> None:
        seconds, wall = (round(clock, 1) for clock in clocks)
        rows = [{"steps": steps, "seconds": seconds, **row, "wall_seconds": wall} for row in rows]
        assert self.path is not None
        # the file rewritten whole with the new rows, renamed into place: a full disk leaves it as it was
        append_text(self.path, _csv_text([[row[c] for c in CURVE_COLUMNS] for row in rows]))
        score = selection_score(rows)
        if self.save_best and score < self.best_score:
            self.best_score = score
            best = self.path.parent / "best_model.zip"
            if checkpoint is None:
                save_model(self.model, best)
            else:  # the evaluated checkpoint itself, replaced in one step
                with atomic_path(best) as temporary:
                    shutil.copyfile(checkpoint, temporary)
        if self.verbose:
            text = ", ".join(
                f"{r['trajectory']}@{r['bound']:g}N {r['mean_cost']:.0f} ({r['failure_rate']:.0%} fail)"
                for r in rows
            )
            print(f"[paper eval] {steps} steps: {text}")
