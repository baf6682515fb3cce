"""Exclusive run folders: each run creates its own folder, so that two runs never write into one.

rl-zoo3 2.9 names a run ``<log-folder>/<algo>/<env>_<n>`` with "latest id + 1". It reads the id when its
``ExperimentManager`` is built and creates the folder later with ``os.makedirs(..., exist_ok=True)``. Two
trainings started together read the same id, and both then write their models, evaluations and monitor
files into that one folder.

Here a folder is *claimed*: it is created with :func:`os.mkdir`, which fails when the name exists. The
operating system tests and creates in one step, so of several processes that try one name, exactly one
succeeds:

* a numbered run (:func:`claim_next_run`) takes the next free id, so ten trainings started at once into
  one ``-f`` get ten folders;
* a named folder (:func:`claim_folder`: an ``-optimize`` trial's ``--optimization-log-path`` folder, a
  ``make reproduce`` trial's folder) that exists already is refused in one line naming it. It may hold
  another run's files, perhaps from an older version, and is never written into.

:class:`ExclusiveExperimentManager` is rl-zoo3's manager with its run folder and trial folders claimed.
"""

from __future__ import annotations

import argparse
import os
import shutil
from pathlib import Path
from typing import Any

import optuna
from rl_zoo3.exp_manager import ExperimentManager
from rl_zoo3.utils import get_latest_run_id
from stable_baselines3.common.base_class import BaseAlgorithm

from sb3_robust.common.atomic_files import atomic_path, save_model

__all__ = ["ExclusiveExperimentManager", "RunFolderTaken", "claim_folder", "claim_next_run"]


class RunFolderTaken(ValueError):
    """A named run folder exists already: it is never written into."""


def claim_folder(path: Path) -> Path:
    """Create ``path`` (and its missing parents) for this run alone; refuse it when it exists already."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    try:
        path.mkdir()
    except FileExistsError:
        held = sorted(p.name for p in path.iterdir())[:3] if path.is_dir() else []
        what = f"holds another run's files ({', '.join(held)}, ...)" if held else "exists already"
        raise RunFolderTaken(
            f"the run folder {path} {what}; a run never writes into a folder it did not create: "
            "remove that folder or choose another one"
        ) from None
    return path


def claim_next_run(log_path: Path, env_name: str, suffix: str = "") -> Path:
    """Create ``<log_path>/<env_name>_<n><suffix>`` with the first free ``n`` after rl-zoo3's latest id.

    A name another process created in the meantime makes :func:`os.mkdir` fail, and the next id is tried.
    """
    log_path = Path(log_path)
    log_path.mkdir(parents=True, exist_ok=True)
    run_id = get_latest_run_id(str(log_path), env_name) + 1
    while True:
        candidate = log_path / f"{env_name}_{run_id}{suffix}"
        try:
            candidate.mkdir()
        except FileExistsError:
            run_id += 1
            continue
        return candidate


class ExclusiveExperimentManager(ExperimentManager):
    """rl-zoo3's ``ExperimentManager`` whose run folder, and each trial's folder, is claimed (module doc).

    rl-zoo3 computes ``save_path`` in its constructor; this class replaces it with the claimed folder in
    ``create_log_folder``, which rl-zoo3 calls before anything is written there.
    """

    def __init__(self, args: argparse.Namespace, **kwargs: Any) -> None:
        self._suffix = kwargs.get("uuid_str", "")
        self.claimed: Path | None = None  # the folder this manager created, once it has
        super().__init__(args, **kwargs)

    def create_log_folder(self) -> None:
        self.claimed = claim_next_run(Path(self.log_path), self.env_name, self._suffix)
        self.save_path = str(self.claimed)
        self.params_path = f"{self.save_path}/{self.env_name}"
        os.makedirs(self.params_path)
        if self.optimize_hyperparameters:  # rl-zoo3 prints it for a training only
            print(f"Log path: {self.save_path}")

    def objective(self, trial: optuna.Trial) -> float:
        if self.optimization_log_path is not None:
            claim_folder(Path(self.optimization_log_path) / f"trial_{trial.number}")
        return super().objective(trial)

    def save_trained_model(self, model: BaseAlgorithm) -> None:
        """rl-zoo3's final save (the model, its replay buffer, its ``VecNormalize`` statistics), each file
        through a temporary name renamed into place: a full disk leaves no truncated file behind."""
        print(f"Saving to {self.save_path}")
        save_model(model, f"{self.save_path}/{self.env_name}")
        if hasattr(model, "save_replay_buffer") and self.save_replay_buffer:
            print("Saving replay buffer")
            with atomic_path(os.path.join(self.save_path, "replay_buffer.pkl")) as temporary:
                model.save_replay_buffer(temporary)
        if self.normalize:
            vec_normalize = model.get_vec_normalize_env()
            assert vec_normalize is not None
            with atomic_path(os.path.join(self.params_path, "vecnormalize.pkl")) as temporary:
                vec_normalize.save(str(temporary))

    def release(self) -> None:
        """Remove the run folder this manager created, while it holds no model (a failed start)."""
        if self.claimed is not None and self.claimed.is_dir() and not any(self.claimed.rglob("*.zip")):
            shutil.rmtree(self.claimed)
            self.claimed = None
