"""Train from a yml in Python: rl-zoo3's ``ExperimentManager``, as ``python -m sb3_robust.train`` builds it.

The command line and Python read one yml the same way (its env, batched env class, wrappers, callbacks,
schedules and the algorithm's keyword arguments), so a setting measured on the command line is the one a
script trains::

    from sb3_robust.zoo import experiment

    if __name__ == "__main__":  # the yml's asynchronous evaluation spawns a worker that imports this file
        manager = experiment("rddpg", "QuadTrack-v0", seed=1)  # hyperparams/rddpg.yml
        model, _ = manager.setup_experiment()  # the RDDPG model on the yml's env, wrappers and callbacks
        manager.learn(model)
        manager.save_trained_model(model)  # logs/rddpg/QuadTrack-v0_<n>/QuadTrack-v0.zip

``setup_experiment``, ``learn`` and ``save_trained_model`` are rl-zoo3's own methods.
"""

from __future__ import annotations

from typing import Any

import torch as th
from stable_baselines3.common.utils import set_random_seed

from sb3_robust.zoo.cli import _manager, prepare_argv, train_parser

__all__ = ["experiment"]


def experiment(algo: str, env_id: str, *flags: str, seed: int = 1, log_folder: str = "logs") -> Any:
    """rl-zoo3's ``ExperimentManager`` for ``algo`` on ``env_id``, as the command line would build it.

    :param algo: a registered algorithm (``rddpg``, ``td3``, ...).
    :param env_id: a registered env id (``QuadTrack-v0``, ``LinearGame-v0``, ...).
    :param flags: more flags of ``python -m sb3_robust.train``, as strings (``"-n", "20000"``,
        ``"--conf-file", "hyperparams/paper/rddpg.yml"``, ``"--hyperparams", "eta:8.0"``).
    :param seed: the run's seed (rl-zoo3 seeds numpy, torch and the envs with it).
    :param log_folder: rl-zoo3's ``-f``: the run goes to ``<log_folder>/<algo>/<env_id>_<n>``.
    :return: the manager; its run folder is claimed (:mod:`sb3_robust.zoo.runs`).
    :raises SystemExit: with status 2 and rl-zoo3's usage line, for a flag the command line refuses.
    """
    prog = "sb3_robust.zoo.experiment"
    argv = ["--algo", algo, "--env", env_id, "--seed", str(seed), "-f", log_folder, *flags]
    args = train_parser(prog).parse_args(prepare_argv(argv, "train", prog))
    set_random_seed(args.seed)  # what rl-zoo3's train() does before it builds the manager
    if args.num_threads > 0:
        th.set_num_threads(args.num_threads)
    return _manager(args)
