"""Copy a finished training run into the shipped models' folder, in rl-zoo3's layout.

``python -m sb3_robust.zoo.ship <run folder> [<run folder> ...] --to trained_agents`` copies each
``<log folder>/<algo>/<env>_<seed>`` to ``<to>/<algo>/<env>_<seed>`` with:

* ``<env>.zip``: the recipe's model, the run's ``best_model.zip`` (chosen by
  :class:`~sb3_robust.evaluation.callbacks.PaperEvalCallback` on episodes seeded apart from the final
  evaluation's), or with ``--model final`` the model of the last step (the game's: a checkpoint picked
  early would hide a game that drifts); beside a best checkpoint, the model of the last step is kept as
  ``last_model.zip``;
* ``<env>/``: rl-zoo3's ``config.yml`` and ``args.yml`` (what ``enjoy`` reads to rebuild the env);
* ``evaluations.csv`` (the learning curve) and ``0.monitor.csv`` (the training episodes);
* ``benchmark/<study>/summary.csv`` and ``episodes.csv``, where the run has been evaluated with
  ``python -m sb3_robust.benchmark --out <run>/benchmark`` (the numbers of the docs' tables).

Checkpoints, replay buffers and TensorBoard files stay behind. The run's seed is the one in
``args.yml`` (``--seed``), so the folder is named by the seed, whatever run number rl-zoo3 gave it.
"""

from __future__ import annotations

import argparse
import shutil
from collections.abc import Sequence
from pathlib import Path

import yaml

__all__ = ["MODELS", "chosen_model", "main", "newest_run", "read_run_args", "ship_run"]

#: which of a run's models ships as ``<env>.zip``: its best in-training checkpoint, or its last step's
MODELS = ("best", "final")
_KEPT = ("evaluations.csv", "0.monitor.csv")


class _ArgsLoader(yaml.SafeLoader):
    """A safe loader that also reads rl-zoo3's ``args.yml`` (an ``OrderedDict`` tag), and no other tag."""


_ArgsLoader.add_constructor(
    "tag:yaml.org,2002:python/object/apply:collections.OrderedDict",
    lambda loader, node: dict(loader.construct_sequence(node.value[0], deep=True)),
)


def read_run_args(args_file: str | Path) -> dict:
    """rl-zoo3's ``<run>/<env>/args.yml`` as a dict, without running any code from the file."""
    return yaml.load(Path(args_file).read_text(), Loader=_ArgsLoader)  # a SafeLoader subclass


def newest_run(folder: str | Path, env_id: str = "QuadTrack-v0") -> Path:
    """The highest-numbered run ``<folder>/<env_id>_<n>``, rl-zoo3's newest (``FileNotFoundError``: none)."""
    numbered = [p for p in Path(folder).glob(f"{env_id}_*") if p.name.rsplit("_", 1)[1].isdigit()]
    if not numbered:
        raise FileNotFoundError(f"no run {Path(folder) / (env_id + '_<n>')}")
    return max(numbered, key=lambda p: int(p.name.rsplit("_", 1)[1]))


def _seed(run: Path, env_id: str) -> int:
    args_file = run / env_id / "args.yml"
    if not args_file.is_file():
        raise FileNotFoundError(f"{args_file} is missing: {run} is not a finished rl-zoo3 run")
    return int(read_run_args(args_file)["seed"])


def chosen_model(run: str | Path, model: str = "best", env_id: str = "QuadTrack-v0") -> Path:
    """The file of ``run`` that ``model`` (:data:`MODELS`) names: ``best_model.zip`` where the run kept one
    and ``model`` is ``"best"``, else the model of the last step, ``<env>.zip``."""
    if model not in MODELS:
        raise ValueError(f"model={model!r}: choose one of {MODELS}")
    best = Path(run) / "best_model.zip"
    return best if model == "best" and best.is_file() else Path(run) / f"{env_id}.zip"


def ship_run(run: str | Path, to: str | Path, env_id: str = "QuadTrack-v0", model: str = "best") -> Path:
    """Copy one run (module docstring), ``model`` (:data:`MODELS`) as ``<env>.zip``; return its folder."""
    shipped = chosen_model(run, model, env_id)
    run = Path(run)
    final = run / f"{env_id}.zip"
    if not final.is_file():
        raise FileNotFoundError(f"{final} is missing: the run did not finish (resume it, then ship)")
    dest = Path(to) / run.parent.name / f"{env_id}_{_seed(run, env_id)}"
    if dest.exists():
        shutil.rmtree(dest)
    (dest / env_id).mkdir(parents=True)
    shutil.copy2(shipped, dest / f"{env_id}.zip")
    if model == "best":
        shutil.copy2(final, dest / "last_model.zip")
    for name in ("config.yml", "args.yml"):
        shutil.copy2(run / env_id / name, dest / env_id / name)
    for name in _KEPT:
        if (run / name).is_file():
            shutil.copy2(run / name, dest / name)
    for table in sorted(run.glob("benchmark/*/summary.csv")) + sorted(run.glob("benchmark/*/episodes.csv")):
        target = dest / table.relative_to(run)
        target.parent.mkdir(parents=True, exist_ok=True)
        shutil.copy2(table, target)
    return dest


def main(argv: Sequence[str] | None = None) -> None:
    parser = argparse.ArgumentParser(prog="python -m sb3_robust.zoo.ship", description=__doc__)
    parser.add_argument("runs", nargs="+", help="run folders <log folder>/<algo>/<env>_<n>")
    parser.add_argument("--to", default="trained_agents", help="the shipped models' folder")
    parser.add_argument("--env", default="QuadTrack-v0")
    parser.add_argument(
        "--model", choices=MODELS, default="best", help="the model shipped as <env>.zip (default: best)"
    )
    args = parser.parse_args(argv)
    for run in args.runs:
        print(f"{run} -> {ship_run(run, args.to, args.env, args.model)}")


if __name__ == "__main__":
    main()
