"""The bridge's command line: register, check, fill rl-zoo3's missing defaults, then run rl-zoo3's code.

The bridge never rewrites ``sys.argv``. :func:`prepare_argv` is a pure function from a command line to
the command line with the bridge's defaults appended, each only when the user did not give that flag:

* ``--conf-file <package>/hyperparams/<algo>.yml`` when the package ships a file for the algorithm
  (rl-zoo3 would look in its own folder);
* with ``-optimize``: ``--storage <log-folder>/<algo>/<env>_study.log`` (an Optuna journal file, so a study
  survives the process and needs no server) and ``--study-name <algo>_<env>`` (so a restarted or second
  worker joins the same study);
* ``--storage postgresql://...`` becomes ``postgresql+psycopg2://...`` unless psycopg 3 is installed
  (SQLAlchemy 2.1's default driver; the ``zoo`` extra declares psycopg2);
* ``--eval-freq -1`` where the recipe's ``PaperEvalCallback`` selects the model;
* ``enjoy``: ``--folder logs`` (rl-zoo3's default would download from the hub).

It also checks what rl-zoo3 would only report with a traceback (an unknown algorithm, env or
hyperparameter). ``--heartbeat-interval S`` and ``--search-space`` are the bridge's own flags (see
:mod:`sb3_robust.zoo.study`); they are removed from what rl-zoo3 sees.

Then :func:`train` parses that command line once, with :func:`train_parser` (rl-zoo3 2.9's flags, the same
spellings, types and defaults), and runs rl-zoo3's ``ExperimentManager`` with explicit arguments, as
rl-zoo3's own ``train()`` does, but with the run folder claimed (:mod:`sb3_robust.zoo.runs`). rl-zoo3's
``enjoy()`` reads nothing but ``sys.argv``, so :func:`run` starts it in a child interpreter whose command line
is the prepared one.

rl-zoo3 (its converters and managers included) and wandb are imported inside the functions that use them:
``sb3_robust.zoo`` imports without the ``[zoo]`` extra (its registry and the hyperparameter checks need none
of them).
"""

from __future__ import annotations

import argparse
import ast
import difflib
import errno
import importlib
import inspect
import os
import subprocess
import sys
import time
import uuid
from collections.abc import Callable, Sequence
from importlib import resources
from pathlib import Path
from typing import Any

import gymnasium as gym
import numpy as np
import optuna
import stable_baselines3 as sb3
import torch as th
import yaml
from stable_baselines3.common.utils import set_random_seed

from sb3_robust.common.atomic_files import WriteFailed, atomic_model_saves
from sb3_robust.common.buffers import check_eta
from sb3_robust.common.two_player import check_int, check_train_freq
from sb3_robust.zoo import registry, study

__all__ = [
    "ZOO_KEYS",
    "hyperparams_dir",
    "hyperparams_file",
    "prepare_argv",
    "recipe_file",
    "run",
    "run_registered",
    "train",
    "train_parser",
    "validate_hyperparams",
]

# Keys of a yml entry that rl-zoo3 consumes itself instead of passing them to the algorithm's constructor.
ZOO_KEYS = frozenset(
    {
        "n_timesteps",
        "n_envs",
        "normalize",
        "env_wrapper",
        "vec_env_wrapper",
        "frame_stack",
        "callback",
        "monitor_kwargs",
        "env_kwargs",
        "noise_type",
        "noise_std",
        registry.VEC_ENV_CLASS_KEY,  # the bridge's own (registry.check_batching)
    }
)

# Constructor arguments rl-zoo3 fills from its own flags: in a yml they would be passed twice.
FLAG_KEYS = {"seed": "--seed", "verbose": "--verbose", "device": "--device", "tensorboard_log": "-tb"}


def hyperparams_dir() -> Path:
    """The package's ``hyperparams`` folder (package data: present after a plain ``pip install .``)."""
    return Path(str(resources.files("sb3_robust") / "hyperparams"))


def hyperparams_file(algo: str) -> Path | None:
    """The shipped ``<algo>.yml``, or ``None`` when the package has none (rl-zoo3's own file is used)."""
    path = hyperparams_dir() / f"{algo}.yml"
    return path if path.is_file() else None


def recipe_file(algo: str) -> Path | None:
    """The learning-to-fly recipe of ``algo``, the one the seven algorithms' comparison trains.

    ``hyperparams/recipe/<algo>.yml`` where the algorithm's recommended setting is another one (RDDPG's is
    the paper's game), else the shipped ``<algo>.yml``.
    """
    path = hyperparams_dir() / "recipe" / f"{algo}.yml"
    return path if path.is_file() else hyperparams_file(algo)


def _has_entry(path: Path, env_id: str) -> bool:
    with open(path) as f:
        return env_id in (yaml.safe_load(f) or {})


def _default_config(algo: str, env_id: str) -> str | None:
    """The shipped file, unless only rl-zoo3's own file has an entry for this env (stock algorithms).

    So ``--algo td3 --env Pendulum-v1`` keeps rl-zoo3's tuned Pendulum values, while ``QuadTrack-v0`` and
    ``LinearGame-v0`` get the paper's; an env neither file names gets the shipped ``default``.
    ``None`` leaves the choice to rl-zoo3.
    """
    import rl_zoo3

    shipped = hyperparams_file(algo)
    if shipped is None:
        return None
    zoo_own = Path(rl_zoo3.__file__).parent / "hyperparams" / f"{algo}.yml"
    if not _has_entry(shipped, env_id) and zoo_own.is_file() and _has_entry(zoo_own, env_id):
        return None
    return str(shipped)


def _bridge_parser(prog: str) -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(prog=prog, add_help=False)
    parser.add_argument("--heartbeat-interval", type=float, default=study.DEFAULT_HEARTBEAT_INTERVAL)
    parser.add_argument("--search-space", default="full")
    return parser


def train_parser(prog: str, peek: bool = False) -> argparse.ArgumentParser:
    """rl-zoo3 2.9's ``train`` flags, with its spellings, types and defaults.

    ``--algo`` and ``--env`` have no default (rl-zoo3's ``ppo`` on ``CartPole-v1`` is nothing this package
    trains); the bridge asks for them. ``peek``: the parser :func:`prepare_argv` reads with, which keeps
    ``-params`` and the env kwargs as the raw ``key:value`` strings and lets ``-h`` through to the final
    parse.
    """
    from rl_zoo3.utils import StoreDict

    parser = argparse.ArgumentParser(prog=prog, add_help=not peek)
    if peek:
        parser.add_argument("-h", "--help", action="store_true")
    add = parser.add_argument
    as_dict: dict[str, Any] = {"type": str} if peek else {"type": str, "action": StoreDict}
    add("--algo", help="RL algorithm")
    add("--env", help="environment ID")
    add("-tb", "--tensorboard-log", default="", help="Tensorboard log dir")
    add("-i", "--trained-agent", default="", help="Path to a pretrained agent to continue training")
    add("--truncate-last-trajectory", default=True, type=bool, help="for HER with a reloaded buffer")
    add("-n", "--n-timesteps", default=-1, type=int, help="Overwrite the number of timesteps")
    add("--num-threads", default=-1, type=int, help="Number of threads for PyTorch (-1: the default)")
    add("--log-interval", default=-1, type=int, help="Override log interval (-1: no change, -2: none)")
    add("--eval-freq", default=25000, type=int, help="Evaluate the agent every n steps (< 0: never)")
    add("--optimization-log-path", type=str, help="a folder per trial of -optimize (evaluations, model)")
    add("--eval-episodes", default=5, type=int, help="Number of episodes to use for evaluation")
    add("--n-eval-envs", default=1, type=int, help="Number of environments for evaluation")
    add("--save-freq", default=-1, type=int, help="Save the model every n steps (< 0: no checkpoint)")
    add("--save-replay-buffer", action="store_true", default=False, help="Save the replay buffer too")
    add("-f", "--log-folder", default="logs", type=str, help="Log folder")
    add("--seed", default=-1, type=int, help="Random generator seed (< 0: a random one)")
    add("--vec-env", default="dummy", choices=["dummy", "subproc"], help="VecEnv type")
    add("--device", default="auto", type=str, help="PyTorch device to be used (cpu, cuda...)")
    add("--n-trials", default=500, type=int, help="Number of trials of this optimization runner")
    add("--max-total-trials", default=None, type=int, help="Number of trials of the whole study")
    add("-optimize", "--optimize-hyperparameters", action="store_true", default=False)
    add("--no-optim-plots", action="store_true", default=False, help="No optimization plots")
    add("--n-jobs", default=1, type=int, help="Number of parallel jobs when optimizing")
    add("--sampler", default="tpe", choices=["random", "tpe", "auto"], help="Optuna sampler")
    add("--pruner", default="median", choices=["halving", "median", "none"], help="Optuna pruner")
    add("--n-startup-trials", default=10, type=int, help="Number of trials before the sampler is used")
    add("--n-evaluations", default=None, type=int, help="Evaluations per trial of -optimize")
    add("--storage", default=None, type=str, help="Optuna storage of a shared study")
    add("--study-name", default=None, type=str, help="Study name for distributed optimization")
    add("--trial-id", type=int, help="Trial id to load from an Optuna storage")
    add("--verbose", default=1, type=int, help="Verbose mode (0: no output, 1: INFO)")
    add("--gym-packages", type=str, nargs="+", default=[], help="more gym environment modules to import")
    add("--env-kwargs", nargs="+", **as_dict, help="keyword arguments of the env constructor")
    add("--eval-env-kwargs", nargs="+", **as_dict, help="keyword arguments of the evaluation env")
    add("-params", "--hyperparams", nargs="+", **as_dict, help="Overwrite hyperparameters (key:value)")
    add("-conf", "--conf-file", type=str, default=None, help="yaml file or python package of hyperparameters")
    add("-uuid", "--uuid", action="store_true", default=False, help="Ensure that the run has a unique ID")
    add("--track", action="store_true", default=False, help="track the run with Weights and Biases")
    add("--wandb-project-name", type=str, default="sb3", help="the wandb project name")
    add("--wandb-entity", type=str, default=None, help="the entity (team) of the wandb project")
    add("--wandb-group", type=str, default=None, help="the wandb group name")
    add("-P", "--progress", action="store_true", default=False, help="display a progress bar")
    add("-tags", "--wandb-tags", type=str, default=[], nargs="+", help="Tags for the wandb run")
    return parser


def _enjoy_peek_parser(prog: str) -> argparse.ArgumentParser:
    """The few ``enjoy`` flags the bridge reads; the others, and every default, are rl-zoo3's."""
    parser = argparse.ArgumentParser(prog=prog, add_help=False)
    parser.add_argument("-h", "--help", action="store_true")
    parser.add_argument("--algo", default=None)
    parser.add_argument("--env", default=None)
    parser.add_argument("-f", "--folder", default=None)
    return parser


def _fail(parser: argparse.ArgumentParser, message: str) -> None:
    """Exit like argparse (status 2) but without the partial usage line of the bridge's own parser."""
    parser.exit(2, f"{parser.prog}: error: {message}\n")


def _check_algo(parser: argparse.ArgumentParser, algo: str) -> None:
    from rl_zoo3.utils import ALGOS

    if algo in ALGOS:
        return
    if algo in registry.ALGORITHMS:
        reason = registry.unavailable().get(algo, "it could not be imported")
        _fail(parser, f"algorithm {algo!r} is declared by sb3_robust.zoo but not available: {reason}")
    close = difflib.get_close_matches(algo, list(ALGOS), n=1)
    hint = f" Did you mean {close[0]!r}?" if close else ""
    _fail(parser, f"unknown algorithm --algo {algo!r}.{hint} Choose one of: {', '.join(sorted(ALGOS))}")


def _check_env(parser: argparse.ArgumentParser, env_id: str, argv: Sequence[str]) -> None:
    """An unknown ``--env`` in one line (unless ``--gym-packages`` may register it later)."""
    if env_id in gym.registry or any(a in ("--gym-packages", "--gym-package") for a in argv):
        return
    close = difflib.get_close_matches(env_id, list(gym.registry), n=1)
    hint = f" Did you mean {close[0]!r}?" if close else ""
    _fail(parser, f"--env {env_id!r} is not a registered environment.{hint}")


def rgb_array_problem(env_id: str) -> str | None:
    """Why ``env_id`` cannot be recorded (it renders no ``rgb_array`` frames), or ``None``."""
    if env_id not in gym.registry:
        return None  # reported where the env is made
    env = gym.make(env_id)
    modes = env.metadata.get("render_modes", [])
    env.close()
    if "rgb_array" not in modes:
        return f"{env_id} renders no rgb_array frames (render_modes={modes}): it cannot be recorded"
    return None


def _check_video(parser: argparse.ArgumentParser, env_id: str) -> None:
    """record_video makes the env with ``render_mode="rgb_array"``: check that it renders."""
    problem = rgb_array_problem(env_id)
    if problem:
        _fail(parser, problem)


def _entry(config: dict[str, Any], env_id: str) -> tuple[str, dict[str, Any]] | None:
    """The entry rl-zoo3 will use: the env id's, else ``default`` (rl-zoo3 reports a missing one)."""
    for key in (env_id, "default"):
        if key in config:
            return key, dict(config[key] or {})
    return None


def validate_hyperparams(algo: str, hyperparams: dict[str, Any], where: str) -> None:
    """Raise ``ValueError`` naming each key the algorithm's constructor does not take.

    rl-zoo3 would pass such a key to the constructor and fail deep inside with a ``TypeError``.
    """
    from rl_zoo3.utils import ALGOS

    parameters = inspect.signature(ALGOS[algo].__init__).parameters
    if any(p.kind is inspect.Parameter.VAR_KEYWORD for p in parameters.values()):
        return
    valid = (set(parameters) - {"self", "env", "_init_setup_model"} - set(FLAG_KEYS)) | ZOO_KEYS
    for key in hyperparams:
        if key in FLAG_KEYS:
            raise ValueError(
                f"{where}: {key!r} cannot be a hyperparameter: rl-zoo3 sets it from its flag {FLAG_KEYS[key]}"
            )
        if key not in valid:
            close = difflib.get_close_matches(key, sorted(valid), n=1)
            hint = f"; did you mean {close[0]!r}?" if close else ""
            raise ValueError(
                f"{where}: unknown hyperparameter {key!r} for {ALGOS[algo].__name__}{hint} "
                f"Valid keys: {', '.join(sorted(valid))}"
            )


def check_hyperparam_values(hyperparams: dict[str, Any], where: str) -> None:
    """Raise ``ValueError`` for the sizes with which an off-policy algorithm would never train.

    ``batch_size`` and ``buffer_size`` must be at least 1, ``learning_starts`` at least 0, ``train_freq``
    a positive integer or ``(n, "step" | "episode")`` (rl-zoo3 and SB3 would train nothing, silently).
    """
    try:
        for key, minimum in (("batch_size", 1), ("buffer_size", 1), ("learning_starts", 0)):
            if key in hyperparams:
                value = hyperparams[key]
                check_int(
                    int(value) if isinstance(value, float) and value.is_integer() else value, key, minimum
                )
        if "train_freq" in hyperparams:
            check_train_freq(hyperparams["train_freq"])
        eta = hyperparams.get("eta")
        if eta is not None and not (isinstance(eta, (int, float)) and not isinstance(eta, bool) and eta > 0):
            raise ValueError(f"eta={eta!r} must be a number > 0 (the game cost is c_user - eta^2 |w|^2)")
        if eta is not None:  # finite and > 0, yet eta^2 may overflow: named here, not deep in training
            check_eta(eta)
    except ValueError as error:
        raise ValueError(f"{where}: {error}") from None


def _params_values(items: Sequence[str]) -> dict[str, Any]:
    """``-params key:value`` as rl-zoo3 reads them (Python literals); non-literals are left unchecked."""
    values: dict[str, Any] = {}
    for item in items:
        key, _, text = item.partition(":")
        try:
            values[key] = ast.literal_eval(text)
        except (ValueError, SyntaxError):
            continue
    return values


def _validate_config(parser: argparse.ArgumentParser, known: argparse.Namespace, config_path: str) -> None:
    if not config_path.endswith((".yml", ".yaml")):
        return  # a python file or package: rl-zoo3 executes it, nothing to check statically
    if not os.path.isfile(config_path):
        _fail(parser, f"--conf-file {config_path!r} does not exist")
    with open(config_path) as f:
        config = yaml.safe_load(f) or {}
    found = _entry(config, known.env)
    try:
        if found is not None:
            key, entry = found
            validate_hyperparams(known.algo, entry, f"{config_path}, entry {key!r}")
            check_hyperparam_values(entry, f"{config_path}, entry {key!r}")
        overrides = {item.split(":", 1)[0]: None for item in known.hyperparams or []}
        validate_hyperparams(known.algo, overrides, "-params")
        check_hyperparam_values(_params_values(known.hyperparams or []), "-params")
    except ValueError as error:
        _fail(parser, str(error))


def _peek(argv: Sequence[str], command: str, prog: str) -> tuple[argparse.ArgumentParser, argparse.Namespace]:
    if command == "train":
        parser = train_parser(prog, peek=True)
        parser.set_defaults(n_timesteps=None, eval_freq=None)  # None: the user did not give the flag
    else:
        parser = _enjoy_peek_parser(prog)
    known, _ = parser.parse_known_args(list(argv))
    return parser, known


def prepare_argv(argv: Sequence[str], command: str, prog: str) -> list[str]:
    """Register everything, check the command line and return it with the bridge's defaults appended.

    ``command`` is ``train``, ``enjoy`` or ``record_video``. Nothing global is read or written but the
    registries and the heartbeat interval.
    """
    registry.register()
    own, rest = _bridge_parser(prog).parse_known_args(list(argv))
    study.set_heartbeat_interval(own.heartbeat_interval)
    parser, known = _peek(rest, command, prog)
    if known.help:
        return rest  # the final parse prints the help
    if command == "train":
        for flag in ("algo", "env"):
            if getattr(known, flag) is None:
                _fail(parser, f"--{flag} is required, for example --algo rddpg --env QuadTrack-v0")
    if known.algo is not None:
        _check_algo(parser, known.algo)
        try:
            registry.use_search_space(known.algo, own.search_space)
        except ValueError as error:
            _fail(parser, str(error))
    if known.env is not None:
        _check_env(parser, known.env, rest)
    out = list(rest)
    if command != "train":
        if command == "record_video" and known.env is not None:
            _check_video(parser, known.env)
        if known.folder is None:
            out += ["--folder", "logs"]
        return out

    if known.n_timesteps is not None and known.n_timesteps < 1:
        # rl-zoo3 reads a non-positive -n as "use the yml's n_timesteps"
        _fail(parser, f"-n/--n-timesteps must be a positive number of steps, got {known.n_timesteps}")
    config = known.conf_file
    if config is None:
        config = _default_config(known.algo, known.env)
        if config is not None:
            out += ["--conf-file", config]
    if config is not None:
        _validate_config(parser, known, config)
    out += _paper_eval_args(parser, known, config)

    return out + _study_args(parser, known)


PAPER_EVAL = "PaperEvalCallback"


def _uses_paper_eval(known: argparse.Namespace, config: str | None) -> bool:
    """Whether the run's callbacks (its yml entry, or a ``-params callback:...``) hold PaperEvalCallback."""
    overrides = [item for item in known.hyperparams or [] if item.startswith("callback:")]
    if overrides:
        return PAPER_EVAL in overrides[-1]
    if config is None or not config.endswith((".yml", ".yaml")) or not os.path.isfile(config):
        return False
    with open(config) as f:
        found = _entry(yaml.safe_load(f) or {}, known.env)
    return found is not None and PAPER_EVAL in str(found[1].get("callback", ""))


def _paper_eval_args(
    parser: argparse.ArgumentParser, known: argparse.Namespace, config: str | None
) -> list[str]:
    """Turn rl-zoo3's own EvalCallback off where PaperEvalCallback selects the model.

    Both write ``best_model.zip`` in the run's folder: rl-zoo3's on the shaped training reward over 5
    episodes, PaperEvalCallback on the paper's cost. With both on, whichever improved last would win.
    """
    if known.optimize_hyperparameters or not _uses_paper_eval(known, config):
        return []
    if known.eval_freq is None:
        print(
            "PaperEvalCallback keeps best_model.zip on the paper's cost: rl-zoo3's own EvalCallback "
            "(the shaped training reward) is off (--eval-freq -1)"
        )
        return ["--eval-freq", "-1"]
    if known.eval_freq > 0:
        _fail(
            parser,
            f"--eval-freq {known.eval_freq} would run rl-zoo3's EvalCallback beside PaperEvalCallback, and "
            "both write best_model.zip; leave --eval-freq out (PaperEvalCallback selects the model) or "
            "remove PaperEvalCallback from the callbacks",
        )
    return []


def _trial_zero_params(parser: argparse.ArgumentParser, known: argparse.Namespace, storage: str) -> list[str]:
    """rl-zoo3 2.9 tests ``--trial-id`` for truth and skips trial 0: pass its parameters as ``-params``.

    They go through the same registered converter rl-zoo3 uses for the other trials. The user's own
    ``-params`` come last, so they still win (the last ``-params`` on a command line replaces the others).
    """
    from rl_zoo3.hyperparams_opt import HYPERPARAMS_CONVERTER

    try:
        trials = optuna.load_study(study_name=known.study_name, storage=study.make_storage(storage)).trials
    except KeyError:
        _fail(parser, f"--study-name {known.study_name!r} does not exist in --storage {storage!r}")
    if not trials:
        _fail(parser, f"study {known.study_name!r} has no trial 0")
    try:
        converted = HYPERPARAMS_CONVERTER[known.algo](trials[0].params)
    except ValueError as error:
        _fail(parser, f"--trial-id 0: {error}")
    print(f"Loading trial 0 of study {known.study_name!r} as -params (rl-zoo3 skips trial id 0)")
    return ["-params", *(f"{key}:{value!r}" for key, value in converted.items()), *(known.hyperparams or [])]


def _study_args(parser: argparse.ArgumentParser, known: argparse.Namespace) -> list[str]:
    """Check ``--trial-id``, fill ``--storage``/``--study-name``, and recover a study before joining it."""
    if known.trial_id is not None and known.storage is None:
        _fail(parser, "--trial-id needs the --storage (and --study-name) of the study to reload from")
    out: list[str] = []
    storage = known.storage
    if storage is not None and study.storage_url(storage) != storage:
        storage = study.storage_url(storage)
        out += ["--storage", storage]  # the last occurrence of a flag wins
    if known.optimize_hyperparameters and storage is None:
        storage = os.path.join(known.log_folder, known.algo, f"{known.env}_study.log")
        out += ["--storage", storage]
    if storage is not None and known.study_name is None:
        if known.trial_id is not None:
            _fail(parser, "--trial-id needs --study-name: the name of the study the trial belongs to")
        out += ["--study-name", f"{known.algo}_{known.env}"]
    if known.trial_id == 0:
        out += _trial_zero_params(parser, known, storage)
    if known.optimize_hyperparameters:
        assert storage is not None
        if storage.endswith(".log"):
            os.makedirs(os.path.dirname(storage) or ".", exist_ok=True)
        try:
            study.recover_study(storage, known.study_name or f"{known.algo}_{known.env}")
        except Exception as error:  # SQLAlchemy's OperationalError and friends: one line, not 100
            if type(error).__module__.split(".")[0] not in ("sqlalchemy", "psycopg2", "psycopg"):
                raise
            reason = str(getattr(error, "orig", None) or error).strip().splitlines()[0]
            _fail(parser, f"cannot reach --storage {storage!r}: {reason}")
    return out


def _checkpoint_hint(message: str) -> str:
    """For rl-zoo3's "No model found ... path: <run>/<env>.zip": the run's last checkpoint, if any."""
    if "No model found" not in message or "path: " not in message:
        return ""
    run = Path(message.rsplit("path: ", 1)[1].strip()).parent
    checkpoints = sorted(run.glob("rl_model_*_steps.zip"), key=lambda p: int(p.stem.split("_")[2]))
    if not checkpoints:
        return ""
    return (
        f". The run did not finish; its last checkpoint is {checkpoints[-1].name}: "
        "pass --load-last-checkpoint to replay it"
    )


def _start_wandb(args: argparse.Namespace) -> Any:
    """``--track``, as rl-zoo3's ``train()`` does it: a wandb run that syncs the tensorboard log."""
    try:
        import wandb
    except ImportError as error:
        raise ValueError("--track needs Weights & Biases: pip install wandb") from error
    args.command = " ".join(sys.orig_argv)
    run_name = f"{args.env}__{args.algo}__{args.seed}__{int(time.time())}"
    run = wandb.init(
        name=run_name, project=args.wandb_project_name, entity=args.wandb_entity, group=args.wandb_group,
        tags=[*args.wandb_tags, f"v{sb3.__version__}"], config=vars(args), sync_tensorboard=True,
        monitor_gym=True, save_code=True,
    )  # fmt: skip
    args.tensorboard_log = f"runs/{run_name}"
    return run


def _manager(args: argparse.Namespace) -> Any:
    """rl-zoo3's ``ExperimentManager`` (its run folder claimed) with the arguments its ``train()`` passes."""
    from sb3_robust.zoo.runs import ExclusiveExperimentManager

    return ExclusiveExperimentManager(
        args, algo=args.algo, env_id=args.env, log_folder=args.log_folder,
        tensorboard_log=args.tensorboard_log, n_timesteps=args.n_timesteps, eval_freq=args.eval_freq,
        n_eval_episodes=args.eval_episodes, save_freq=args.save_freq, hyperparams=args.hyperparams,
        env_kwargs=args.env_kwargs, eval_env_kwargs=args.eval_env_kwargs, trained_agent=args.trained_agent,
        optimize_hyperparameters=args.optimize_hyperparameters, storage=args.storage,
        study_name=args.study_name, n_trials=args.n_trials, max_total_trials=args.max_total_trials,
        n_jobs=args.n_jobs, sampler=args.sampler, pruner=args.pruner,
        optimization_log_path=args.optimization_log_path, n_startup_trials=args.n_startup_trials,
        n_evaluations=args.n_evaluations, truncate_last_trajectory=args.truncate_last_trajectory,
        uuid_str=f"_{uuid.uuid4()}" if args.uuid else "", seed=args.seed, log_interval=args.log_interval,
        save_replay_buffer=args.save_replay_buffer, verbose=args.verbose, vec_env_type=args.vec_env,
        n_eval_envs=args.n_eval_envs, no_optim_plots=args.no_optim_plots, device=args.device,
        config=args.conf_file, show_progress=args.progress, trial_id=args.trial_id,
    )  # fmt: skip


def _train(args: argparse.Namespace) -> None:
    """What rl-zoo3 2.9's ``train()`` does after it has parsed its command line."""
    for module in args.gym_packages:
        importlib.import_module(module)
    if args.seed < 0:
        args.seed = np.random.randint(2**32 - 1, dtype="int64").item()
    set_random_seed(args.seed)
    if args.num_threads > 0:
        th.set_num_threads(args.num_threads)
    if args.trained_agent and not (
        args.trained_agent.endswith(".zip") and os.path.isfile(args.trained_agent)
    ):
        raise ValueError(f"--trained-agent {args.trained_agent!r} must be an existing .zip file")
    print("=" * 10, args.env, "=" * 10)
    print(f"Seed: {args.seed}")
    tracked = _start_wandb(args) if args.track else None
    manager = _manager(args)
    # every SB3 save of the run (rl-zoo3's checkpoints, its final model) whole or absent, for any algorithm
    with atomic_model_saves():
        _run_manager(manager, tracked, args)


def _run_manager(manager: Any, tracked: Any, args: argparse.Namespace) -> None:
    """Set the experiment up, then optimize or train and save, as rl-zoo3's ``train()`` does."""
    try:
        results = manager.setup_experiment()
        if results is None:
            manager.hyperparameters_optimization()
            return
        model, saved_hyperparams = results
        if tracked is not None:
            args.saved_hyperparams = saved_hyperparams
            tracked.config.setdefaults(vars(args))
        if model is not None:
            manager.learn(model)
            manager.save_trained_model(model)
    except ValueError:
        # a failed start (a robust algorithm on an env without the channel, a bad env argument...) must
        # not take a run number: remove the folder this call created, never another
        manager.release()
        raise


def train(argv: Sequence[str] | None = None) -> None:
    """``sb3-robust-train``: prepare ``argv`` (default ``sys.argv[1:]``), parse it once and train.

    A ``ValueError`` (bad input found while rl-zoo3 sets the run up) ends in one line and exit status 2.
    """
    prog = "sb3-robust-train"
    prepared = prepare_argv(sys.argv[1:] if argv is None else argv, "train", prog)
    args = train_parser(prog).parse_args(prepared)
    try:
        _train(args)
    except ValueError as error:
        print(f"{prog}: error: {error}", file=sys.stderr)
        raise SystemExit(2) from None
    except WriteFailed as error:  # a checkpoint, a table, the final model: whole files stay whole
        print(f"{prog}: error: {error}; {_WRITE_HINT}", file=sys.stderr)
        raise SystemExit(1) from None
    except OSError as error:
        if error.errno not in _FULL_DISK:  # not a place to write to: a real fault, with its traceback
            raise
        # a write of rl-zoo3's or SB3's own (monitor.csv, progress.csv) met a full disk or quota
        print(
            f"{prog}: error: could not write to {args.log_folder}: {error.strerror}; {_WRITE_HINT}",
            file=sys.stderr,
        )
        raise SystemExit(1) from None


#: the errors of a place that cannot take more data, told in one line rather than a traceback
_FULL_DISK = (errno.ENOSPC, errno.EDQUOT, errno.EROFS, errno.EFBIG)
_WRITE_HINT = "free space there or pass another --log-folder (-f)"


def run_registered(entry: str, prog: str) -> int:
    """In the child: register, then call the rl-zoo3 function ``module:name`` (it reads ``sys.argv``)."""
    registry.register()
    module, _, name = entry.partition(":")
    try:
        getattr(importlib.import_module(module), name)()
    except (ValueError, AssertionError) as error:  # rl-zoo3 asserts on a missing run folder
        print(f"{prog}: error: {error}{_checkpoint_hint(str(error))}", file=sys.stderr)
        return 2
    return 0


def run(command: str, main: Callable[[], Any], argv: Sequence[str] | None = None) -> None:
    """Prepare ``argv`` (default: ``sys.argv[1:]``) for ``command`` and run rl-zoo3's ``main`` on it.

    ``train`` runs in this process (:func:`train`). rl-zoo3's other scripts (``enjoy``) read only
    ``sys.argv``, so ``main`` runs in a child interpreter started with the prepared command line, and this
    process exits with its status; its error output is passed on (a missing model ends in one line that
    offers the run's last checkpoint).
    """
    if command == "train":
        train(argv)
        return
    prog = f"sb3-robust-{command.replace('_', '-')}"
    args = prepare_argv(sys.argv[1:] if argv is None else argv, command, prog)
    entry = f"{main.__module__}:{main.__name__}"
    # the child's sys.argv is ["-c", *args]: what rl-zoo3 parses is exactly the prepared command line
    code = f"import sys\nfrom sb3_robust.zoo import cli\nsys.exit(cli.run_registered({entry!r}, {prog!r}))"
    result = subprocess.run(
        [sys.executable, "-c", code, *args], stderr=subprocess.PIPE, text=True, check=False
    )
    sys.stderr.write(result.stderr)
    if result.returncode != 0:
        raise SystemExit(result.returncode)
