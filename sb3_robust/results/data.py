"""The page's inputs, read and nothing more: shipped models, the study's trials, their episodes and curves.

A shipped model is the one a user has: where the study also trained its (algorithm, seed), the page keeps
the shipped model's numbers, so that they are the repository's models' own.
"""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np
import optuna
import pandas as pd
from optuna.trial import TrialState

from sb3_robust.reproduce import CONDITIONS, ENV, summary_records

__all__ = [
    "TRIALS_RECORD",
    "controller_reference",
    "full_budget",
    "kept_trials",
    "learning_curves",
    "load_episodes",
    "load_per_seed",
    "study_trials",
]

#: one row per (algorithm, seed, condition, trajectory): the benchmark's summary of that model
PER_SEED_COLUMNS = [
    "algo",
    "seed",
    "condition",
    "trajectory",
    "mean",
    "std",
    "median",
    "failure_rate",
    "n_episodes",
    "source",
    "run",
    "train_wall_s",
]


#: the study's trial listing as the page last read it, kept beside the shipped models: the study's journal
#: lives in the git-ignored ``runs/``, so a page made where the journal is absent still lists the trials
TRIALS_RECORD = "reproduce_trials.csv"


def study_trials(storage: str, study_name: str) -> list[Any]:
    """The trials of the ``make reproduce`` study in ``storage``; none when it holds no such study."""
    # the zoo's package imports rl-zoo3 (the [zoo] extra): only a page read from a study needs it
    from sb3_robust.zoo.study import make_storage

    if not storage.endswith(".log") or Path(storage).is_file():
        try:
            return optuna.load_study(study_name=study_name, storage=make_storage(storage)).get_trials()
        except KeyError:  # no such study in the storage
            return []
    return []


def full_budget(attrs: dict[str, Any]) -> bool:
    """A trial run with the yml's own budget and the paper's 500 evaluation episodes."""
    return attrs.get("n_timesteps") is None and int(attrs.get("episodes", 0)) >= 500


def _shipped_rows(shipped: Path | None) -> list[dict[str, Any]]:
    rows: list[dict[str, Any]] = []
    if shipped is None or not shipped.is_dir():
        return rows
    have = set()
    for run in sorted(shipped.glob(f"*/{ENV}_*")):
        algo, seed = run.parent.name, int(run.name.rsplit("_", 1)[1])
        if (algo, seed) in have or not (run / "benchmark" / "nominal" / "summary.csv").is_file():
            continue
        have.add((algo, seed))
        for record in summary_records(run / "benchmark"):
            rows.append(
                {
                    "algo": algo,
                    "seed": seed,
                    **record,
                    "source": "shipped",
                    "run": str(run),
                    "train_wall_s": np.nan,
                }
            )
    return rows


def _listing(trial: Any, full: bool) -> dict[str, Any]:
    attrs = trial.user_attrs
    return {
        "trial": trial.number,
        "state": trial.state.name,
        "algo": trial.params.get("algo"),
        "seed": trial.params.get("seed"),
        "full_budget": full,
        "train_min": (attrs.get("train_wall_s") or np.nan) / 60,
        "eval_min": (attrs.get("eval_wall_s") or np.nan) / 60,
        "reused": bool(attrs.get("reused", False)),
        "run": attrs.get("run", ""),
    }


def load_per_seed(trials: Sequence[Any], shipped: Path | None) -> tuple[pd.DataFrame, pd.DataFrame]:
    """The per-seed table (the shipped models first, full-budget study trials for the rest) and the trials."""
    rows = _shipped_rows(shipped)
    have = {(r["algo"], r["seed"]) for r in rows}
    listing = []
    for t in trials:
        algo, seed = t.params.get("algo"), t.params.get("seed")
        full = full_budget(t.user_attrs) if t.state == TrialState.COMPLETE else False
        listing.append(_listing(t, full))
        if not full or (algo, seed) in have:
            continue
        have.add((algo, seed))
        attrs = t.user_attrs
        for record in attrs["summary"]:
            rows.append(
                {
                    "algo": algo,
                    "seed": int(seed),
                    **record,
                    "source": "study",
                    "run": attrs["run"],
                    "train_wall_s": attrs.get("train_wall_s"),
                }
            )
    return pd.DataFrame(rows, columns=PER_SEED_COLUMNS), pd.DataFrame(listing)


def kept_trials(trials: pd.DataFrame, shipped: Path) -> pd.DataFrame:
    """The study's trial listing, kept in ``shipped/`` (:data:`TRIALS_RECORD`) when the study is read, and
    read back from there when it is absent (the listing a page made elsewhere had)."""
    record = shipped / TRIALS_RECORD
    if len(trials) and shipped.is_dir():
        trials.to_csv(record, index=False)
    elif not len(trials) and record.is_file():
        trials = pd.read_csv(record).fillna({"run": ""})
    return trials


def load_episodes(per_seed: pd.DataFrame) -> pd.DataFrame:
    """Every episode of every model in ``per_seed``: its ``benchmark/<condition>/episodes.csv`` files.

    Columns: the file's (``trajectory``, ``cost``, ``failed``, ...), then ``algo``, ``seed`` and
    ``condition``; in the order of the models (algorithm, seed), then of the conditions. A model whose
    files are gone is left out here and keeps its summary rows in ``per_seed``.
    """
    frames = []
    for (algo, seed, run), _ in per_seed.groupby(["algo", "seed", "run"]):
        for folder, condition in CONDITIONS.items():
            path = Path(run) / "benchmark" / folder / "episodes.csv"
            if path.is_file():
                frames.append(pd.read_csv(path).assign(algo=algo, seed=seed, condition=condition))
    return pd.concat(frames, ignore_index=True) if frames else pd.DataFrame()


def learning_curves(per_seed: pd.DataFrame) -> pd.DataFrame:
    """Every selected run's ``evaluations.csv``, with its algorithm and seed."""
    frames = []
    for (algo, seed, run), _ in per_seed.groupby(["algo", "seed", "run"]):
        path = Path(run) / "evaluations.csv"
        if path.is_file():
            frames.append(pd.read_csv(path).assign(algo=algo, seed=seed))
    return pd.concat(frames, ignore_index=True) if frames else pd.DataFrame()


def controller_reference(folder: Path | None) -> dict[tuple[str, str], float]:
    """The controller's mean cost per (condition, trajectory), from a benchmark output folder."""
    if folder is None or not (folder / "nominal" / "summary.csv").is_file():
        return {}
    return {(r["condition"], r["trajectory"]): r["mean"] for r in summary_records(folder)}
