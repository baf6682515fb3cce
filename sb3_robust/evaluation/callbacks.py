"""A training callback that evaluates the learner on the paper's environment as it trains.

The learning curve that matters is the paper's cost on the paper's env (``QuadTrack-v0`` with its
defaults, Traj (1) and Traj (2), nominal and under uniform forces), not the shaped training reward.
:class:`PaperEvalCallback` measures it every ``eval_freq`` steps with the batched protocol and appends
one row per (condition, trajectory) to ``evaluations.csv`` in the run's folder, flushed at once, so a
killed run keeps every evaluation it made. ``sb3-robust`` reads that file for the learning-curve figures.
"""

from __future__ import annotations

import csv
import os
import time
from pathlib import Path
from typing import Any

from stable_baselines3.common.callbacks import BaseCallback
from stable_baselines3.common.vec_env import VecEnvWrapper, VecMonitor

from sb3_robust.common.two_player import check_count

__all__ = ["CURVE_COLUMNS", "PaperEvalCallback", "selection_score"]

#: the columns of ``evaluations.csv``
CURVE_COLUMNS = ("steps", "seconds", "bound", "trajectory", "mean_cost", "median_cost", "failure_rate")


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


def selection_score(rows: list[dict[str, Any]]) -> float:
    """Mean cost over the rows of one evaluation, plus 1000 times the mean failure rate."""
    costs = [float(row["mean_cost"]) + 1000.0 * float(row["failure_rate"]) for row in rows]
    return sum(costs) / len(costs)


class PaperEvalCallback(BaseCallback):
    """Evaluate the model on the paper's env every ``eval_freq`` env steps (and at the end).

    :param eval_freq: env steps between evaluations (counted over all training envs).
    :param n_episodes: episodes per trajectory and condition (the protocol's common random numbers).
    :param bounds: force bounds in N; ``0`` is the nominal condition, others uniform ``+-bound`` per axis.
    :param trajectories: the evaluated targets.
    :param env_id: the evaluation env, with its defaults (the paper's cost and failure rules).
    :param log_path: the folder of ``evaluations.csv``; by default the run's folder (the ``Monitor``
        file's), else ``runs/evaluations``.
    :param seed: the evaluation's seed (the same episodes at every evaluation). Keep it apart from the
        final evaluation's (``python -m sb3_robust.benchmark`` uses 0), so that choosing the best model
        on these episodes does not bias the final numbers.
    :param save_best: also save the model with the lowest selection score so far as ``best_model.zip``
        beside ``evaluations.csv``: the mean cost over every evaluated condition and trajectory, plus
        1000 times the failure rate (a model that fails is never "best" over one that flies).
    """

    def __init__(
        self,
        eval_freq: int = 25_000,
        n_episodes: int = 50,
        bounds: tuple[float, ...] = (0.0, 0.2),
        trajectories: tuple[str, ...] = ("traj1", "traj2"),
        env_id: str = "QuadTrack-v0",
        log_path: str | None = None,
        seed: int = 1000,
        save_best: bool = True,
        verbose: int = 1,
    ) -> None:
        super().__init__(verbose)
        self.eval_freq = check_count(eval_freq, "eval_freq", minimum=1)
        self.n_episodes = check_count(n_episodes, "n_episodes", minimum=1)
        self.bounds, self.trajectories = tuple(float(b) for b in bounds), tuple(trajectories)
        self.env_id, self.log_path, self.seed = env_id, log_path, int(seed)
        self.path: Path | None = None
        self._next = self.eval_freq
        self._start = 0.0
        self._elapsed = 0.0  # training seconds before this process (a resumed run)
        self._last_step = -1
        self.save_best = bool(save_best)
        self.best_score = float("inf")

    def _init_callback(self) -> None:
        folder = Path(self.log_path) if self.log_path else _monitor_folder(self) or Path("runs/evaluations")
        folder.mkdir(parents=True, exist_ok=True)
        self.path = folder / "evaluations.csv"
        if self.path.exists() and self.path.stat().st_size > 0:
            with self.path.open() as f:
                rows = list(csv.DictReader(f))
            if rows:  # resumed: continue the clock and the best score where the file stops
                self._elapsed = float(rows[-1]["seconds"])
                by_step: dict[str, list[dict[str, str]]] = {}
                for row in rows:
                    by_step.setdefault(row["steps"], []).append(row)
                self.best_score = min(selection_score(group) for group in by_step.values())
        else:
            with self.path.open("w", newline="") as f:
                csv.writer(f).writerow(CURVE_COLUMNS)
        self._next = (self.num_timesteps // self.eval_freq + 1) * self.eval_freq
        self._start = time.perf_counter()

    def _on_step(self) -> bool:
        if self.num_timesteps >= self._next:
            self._next += self.eval_freq
            self.evaluate_now()
        return True

    def _on_training_end(self) -> None:
        # rl-zoo3 calls on_training_end a second time (its finally clause): evaluate each step once
        if self._last_step != self.num_timesteps:
            self.evaluate_now()

    def evaluate_now(self) -> list[dict[str, Any]]:
        """Run the evaluation at the current step and append its rows to ``evaluations.csv``."""
        from sb3_robust.evaluation.stats import summarize
        from sb3_robust.evaluation.studies import env_factory, evaluate

        seconds = self._elapsed + time.perf_counter() - self._start
        self._last_step = self.num_timesteps
        rows = []
        for bound in self.bounds:
            table, _ = evaluate(
                {"policy": [self.model]},
                env_factory(self.env_id),
                trajectories=self.trajectories,
                n_episodes=self.n_episodes,
                disturbance="uniform" if bound > 0 else "none",
                bound=bound,
                seed=self.seed,
                record=(),
                progress=False,
                backend="batched",
            )
            for summary in summarize(table).to_dict("records"):
                rows.append(
                    {
                        "steps": self.num_timesteps,
                        "seconds": round(seconds, 1),
                        "bound": bound,
                        "trajectory": summary["trajectory"],
                        "mean_cost": round(summary["mean"], 3),
                        "median_cost": round(summary["median"], 3),
                        "failure_rate": summary["failure_rate"],
                    }
                )
        assert self.path is not None
        with self.path.open("a", newline="") as f:
            writer = csv.DictWriter(f, CURVE_COLUMNS)
            writer.writerows(rows)
            f.flush()
            os.fsync(f.fileno())
        score = selection_score(rows)
        if self.save_best and score < self.best_score:
            self.best_score = score
            self.model.save(self.path.parent / "best_model.zip")
        if self.verbose:
            text = ", ".join(
                f"{r['trajectory']}@{r['bound']:g}N {r['mean_cost']:.0f} ({r['failure_rate']:.0%} fail)"
                for r in rows
            )
            print(f"[paper eval] {self.num_timesteps} steps: {text}")
        # the evaluation's time is not training time
        self._start = time.perf_counter() - (seconds - self._elapsed)
        return rows
