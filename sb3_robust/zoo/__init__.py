"""The rl-zoo3 bridge: register sb3-robust's algorithms, samplers and env ids with rl-zoo3, then delegate.

``python -m sb3_robust.train`` (``sb3-robust-train``), ``sb3_robust.enjoy``, ``sb3_robust.record_video`` and
``sb3_robust.plots`` call :func:`register` and hand the command line over to rl-zoo3 unchanged, apart
from the defaults documented in :mod:`sb3_robust.zoo.cli`.
"""

from sb3_robust.zoo.cli import (
    hyperparams_dir,
    hyperparams_file,
    prepare_argv,
    recipe_file,
    validate_hyperparams,
)
from sb3_robust.zoo.experiment import experiment
from sb3_robust.zoo.registry import ALGORITHMS, ZooAlgorithm, available_algorithms, register, unavailable

__all__ = [
    "ALGORITHMS",
    "ZooAlgorithm",
    "available_algorithms",
    "experiment",
    "hyperparams_dir",
    "hyperparams_file",
    "prepare_argv",
    "recipe_file",
    "register",
    "unavailable",
    "validate_hyperparams",
]
