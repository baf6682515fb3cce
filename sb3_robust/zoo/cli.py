"""Command-line preparation: register, read the few flags the bridge needs, fill defaults, then hand over.

The bridge never parses rl-zoo3's command line for it. It reads the flags it needs with
:meth:`argparse.ArgumentParser.parse_known_args` (so every other flag passes through untouched), checks
what rl-zoo3 would only report with a traceback (an unknown algorithm, an unknown hyperparameter), and
appends the defaults rl-zoo3 lacks, each only when the user did not give that flag:

* ``--conf-file <package>/hyperparams/<algo>.yml`` when the package ships a file for the algorithm
  (rl-zoo3 would look in its own folder);
* with ``-optimize``: ``--storage <log-folder>/<algo>/<env>_study.log`` (an Optuna journal file, so a study
  survives the process and needs no server) and ``--study-name <algo>_<env>`` (so a restarted or second
  worker joins the same study);
* ``--storage postgresql://...`` becomes ``postgresql+psycopg2://...`` unless psycopg 3 is installed
  (SQLAlchemy 2.1's default driver; the ``zoo`` extra declares psycopg2);
* ``enjoy``/``record_video``: ``--folder logs`` (rl-zoo3's default would download from the hub).

``--heartbeat-interval S`` is the bridge's own flag (see :mod:`sb3_robust.zoo.study`); it is removed
before rl-zoo3 sees the command line.
"""

from __future__ import annotations

import argparse
import difflib
import inspect
import os
import shutil
import sys
from collections.abc import Sequence
from importlib import resources
from pathlib import Path
from typing import Any

import yaml

from sb3_robust.zoo import registry, study

__all__ = ["ZOO_KEYS", "hyperparams_dir", "hyperparams_file", "prepare_argv", "validate_hyperparams"]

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


def _peek_parser(prog: str, command: str) -> argparse.ArgumentParser:
    """The subset of rl-zoo3's flags the bridge reads (same spellings, same types)."""
    parser = argparse.ArgumentParser(prog=prog, add_help=False)
    parser.add_argument("-h", "--help", action="store_true")
    parser.add_argument("--algo", default="ppo")
    parser.add_argument("--env", default="CartPole-v1")
    if command == "train":
        parser.add_argument("-conf", "--conf-file", default=None)
        parser.add_argument("-f", "--log-folder", default="logs")
        parser.add_argument("-optimize", "--optimize-hyperparameters", action="store_true")
        parser.add_argument("--storage", default=None)
        parser.add_argument("--study-name", default=None)
        parser.add_argument("--trial-id", type=int, default=None)
        parser.add_argument("-params", "--hyperparams", nargs="+", default=None)
        parser.add_argument("-n", "--n-timesteps", type=int, default=None)
        parser.add_argument("--eval-freq", type=int, default=None)
    else:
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
    import gymnasium as gym

    if env_id in gym.registry or any(a in ("--gym-packages", "--gym-package") for a in argv):
        return
    close = difflib.get_close_matches(env_id, list(gym.registry), n=1)
    hint = f" Did you mean {close[0]!r}?" if close else ""
    _fail(parser, f"--env {env_id!r} is not a registered environment.{hint}")


def rgb_array_problem(env_id: str) -> str | None:
    """Why ``env_id`` cannot be recorded (it renders no ``rgb_array`` frames), or ``None``."""
    import gymnasium as gym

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
    from sb3_robust.common.two_player import check_int, check_train_freq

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
    except ValueError as error:
        raise ValueError(f"{where}: {error}") from None


def _params_values(items: Sequence[str]) -> dict[str, Any]:
    """``-params key:value`` as rl-zoo3 reads them (Python literals); non-literals are left unchecked."""
    import ast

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


def prepare_argv(argv: Sequence[str], command: str, prog: str) -> list[str]:
    """Register everything, check the command line and return it with the bridge's defaults appended."""
    registry.register()
    own, rest = _bridge_parser(prog).parse_known_args(list(argv))
    study.set_heartbeat_interval(own.heartbeat_interval)
    parser = _peek_parser(prog, command)
    known, _ = parser.parse_known_args(rest)
    if known.help:
        return rest  # let rl-zoo3 print its help
    _check_algo(parser, known.algo)
    _check_env(parser, known.env, rest)
    try:
        registry.use_search_space(known.algo, own.search_space)
    except ValueError as error:
        _fail(parser, str(error))
    out = list(rest)
    if command != "train":
        if command == "record_video":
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
    import optuna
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


def run(command: str, main: Any, argv: Sequence[str] | None = None) -> None:
    """Prepare ``argv`` (default: ``sys.argv[1:]``) for ``command`` and call rl-zoo3's ``main()``.

    For ``enjoy``, a missing model ends in one line that offers the run's last checkpoint. For ``train``,
    a ``ValueError`` raised while rl-zoo3 sets the run up (a robust algorithm on an env
    without the disturbance channel, a bad env argument...) ends in one line and exit status 2, and the run
    folder it had already created is removed when it holds no model, so that it does not take the next
    run number.
    """
    prog = f"sb3-robust-{command.replace('_', '-')}"
    args = prepare_argv(sys.argv[1:] if argv is None else argv, command, prog)
    sys.argv = [prog, *args]
    if command != "train":
        try:
            main()
        except ValueError as error:
            print(f"{prog}: error: {error}{_checkpoint_hint(str(error))}", file=sys.stderr)
            raise SystemExit(2) from None
        return
    known, _ = _peek_parser(prog, "train").parse_known_args(args)
    folder = Path(known.log_folder) / known.algo
    before = set(folder.iterdir()) if folder.is_dir() else set()
    try:
        main()
    except ValueError as error:
        if folder.is_dir():
            for new in set(folder.iterdir()) - before:
                if new.is_dir() and not any(new.rglob("*.zip")):
                    shutil.rmtree(new)
        print(f"{prog}: error: {error}", file=sys.stderr)
        raise SystemExit(2) from None
