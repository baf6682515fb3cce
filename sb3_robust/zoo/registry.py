"""The one table of algorithms the zoo bridge knows, and their registration into rl-zoo3's dicts.

rl-zoo3 2.9 has no plug-in hook: its commands look algorithms up in the plain dicts
``rl_zoo3.utils.ALGOS``, ``rl_zoo3.hyperparams_opt.HYPERPARAMS_SAMPLER`` and ``HYPERPARAMS_CONVERTER``,
and its ``train``/``enjoy`` read them when they build their argument parsers. :func:`register` fills those
dicts in place (every rl-zoo3 module holds a reference to the same dict objects), so a command started
after it sees the new algorithms. Adding an algorithm is one line in :data:`ALGORITHMS`.
"""

from __future__ import annotations

import importlib
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

import optuna
from stable_baselines3.common.base_class import BaseAlgorithm

from sb3_robust.zoo import samplers, study

__all__ = [
    "ALGORITHMS",
    "SEARCH_SPACES",
    "VEC_ENV_CLASS_KEY",
    "ZooAlgorithm",
    "available_algorithms",
    "check_batching",
    "load_algorithm",
    "register",
    "unavailable",
    "use_search_space",
]

Sampler = Callable[[optuna.Trial, int, int, dict], dict[str, Any]]
Converter = Callable[[dict[str, Any]], dict[str, Any]]


@dataclass(frozen=True)
class ZooAlgorithm:
    """One row of the table: where the class lives and how Optuna samples and reloads its parameters.

    :param target: ``"module:attribute"`` of the algorithm class, imported lazily.
    :param sampler: ``sampler(trial, n_actions, n_envs, additional_args) -> kwargs`` (rl-zoo3's signature).
    :param converter: ``converter(trial.params) -> hyperparameters`` for ``--trial-id`` reloads.
    :param exploration: the sampler of ``--search-space exploration`` (its converter is
        :func:`~sb3_robust.zoo.samplers.convert_exploration_params`); ``None`` where it has none.
    """

    target: str
    sampler: Sampler
    converter: Converter
    exploration: Sampler | None = None


# The algorithms the bridge adds to rl-zoo3 (stock ``td3`` is already there and keeps its own sampler).
# ``td3_dr`` is a configuration, not a class: TD3 trained under random forces (see hyperparams/td3_dr.yml).
ALGORITHMS: dict[str, ZooAlgorithm] = {
    "td3_dr": ZooAlgorithm("stable_baselines3:TD3", samplers.sample_td3_params, samplers.convert_td3_params),
    "rddpg": ZooAlgorithm(
        "sb3_robust.rddpg:RDDPG",
        samplers.sample_rddpg_params,
        samplers.convert_rddpg_params,
        samplers.sample_game_exploration,
    ),
    "rdpg": ZooAlgorithm(
        "sb3_robust.rddpg:RDPG",
        samplers.sample_rdpg_params,
        samplers.convert_rdpg_params,
        samplers.sample_game_exploration,
    ),
    "rarl": ZooAlgorithm(
        "sb3_robust.rarl:RARL",
        samplers.sample_rarl_params,
        samplers.convert_rarl_params,
        samplers.sample_two_player_exploration,
    ),
    "prmdp": ZooAlgorithm(
        "sb3_robust.ar_mdp:PRMDP",
        samplers.sample_armdp_params,
        samplers.convert_armdp_params,
        samplers.sample_two_player_exploration,
    ),
    "nrmdp": ZooAlgorithm(
        "sb3_robust.ar_mdp:NRMDP",
        samplers.sample_armdp_params,
        samplers.convert_armdp_params,
        samplers.sample_two_player_exploration,
    ),
}
#: ``--search-space`` values: every algorithm's full space, or eta and the exploration scales only
SEARCH_SPACES = ("full", "exploration")

# Algorithms whose module is not in this installation yet (name -> reason), filled by :func:`register`.
_UNAVAILABLE: dict[str, str] = {}


def load_algorithm(name: str) -> type[BaseAlgorithm] | None:
    """Import the class of ``ALGORITHMS[name]``; ``None`` when its module does not exist (not built yet).

    Any other import error (a bug inside an existing module) propagates: hiding it would make a broken
    algorithm look merely absent.
    """
    module_name, _, attribute = ALGORITHMS[name].target.partition(":")
    try:
        module = importlib.import_module(module_name)
    except ModuleNotFoundError as error:
        if error.name is not None and module_name.startswith(error.name):
            _UNAVAILABLE[name] = f"module {module_name!r} is not part of this installation"
            return None
        raise
    cls = getattr(module, attribute, None)
    if cls is None:
        _UNAVAILABLE[name] = f"module {module_name!r} defines no {attribute!r}"
        return None
    return cls


#: the two-player algorithms' own learning rates: they take rl-zoo3's ``lin_<value>`` too
PLAYER_RATE_KEYS = ("adversary_learning_rate", "critic_learning_rate")


def _with_player_schedules(preprocess: Callable[[dict[str, Any]], dict[str, Any]]) -> Any:
    """rl-zoo3's schedule preprocessing, extended to :data:`PLAYER_RATE_KEYS` (it knows ``learning_rate``)."""
    from rl_zoo3.utils import SimpleLinearSchedule

    def preprocess_schedules(hyperparams: dict[str, Any]) -> dict[str, Any]:
        hyperparams = preprocess(hyperparams)
        for key in PLAYER_RATE_KEYS:
            value = hyperparams.get(key)
            if isinstance(value, str):
                kind, _, initial = value.partition("_")
                if kind != "lin":
                    raise ValueError(f"{key}: {value!r} is not a schedule; use a number or 'lin_<value>'")
                hyperparams[key] = SimpleLinearSchedule(float(initial))
        return hyperparams

    preprocess_schedules._sb3_robust = True  # type: ignore[attr-defined]
    return staticmethod(preprocess_schedules)


#: the bridge's own yml key: the ``VecEnv`` class of the run's envs, as a ``module.Class`` path. rl-zoo3 2.9
#: takes a VecEnv class only as ``--vec-env dummy|subproc``; a class with ``from_env_fns``
#: (:class:`~gym_quad_adv.vector_env.QuadTrackVecEnv`) is built through it from rl-zoo3's env makers.
VEC_ENV_CLASS_KEY = "vec_env_class"


def check_batching(hyperparams: dict[str, Any]) -> None:
    """Raise ``ValueError`` for an ``n_envs`` or a cadence that cannot train (one line, naming the fix).

    ``n_envs`` is a whole number >= 1. SB3 counts ``train_freq`` in steps of all ``n_envs`` envs at once,
    so a run trains every ``n_envs * train_freq`` env steps: that must fit in ``n_timesteps``, and a
    ``train_freq`` in episodes needs ``n_envs = 1`` (SB3 trains on episodes of one env only).
    """
    n_envs = hyperparams.get("n_envs", 1)
    if (
        isinstance(n_envs, bool)
        or not isinstance(n_envs, (int, float))
        or n_envs != int(n_envs)
        or n_envs < 1
    ):
        raise ValueError(f"n_envs={n_envs!r} must be a whole number >= 1 (the envs stepped together)")
    n_envs = int(n_envs)
    train_freq = hyperparams.get("train_freq", 1)
    if isinstance(train_freq, (list, tuple)):
        if train_freq[1] == "episode" and n_envs > 1:
            raise ValueError(
                f"train_freq={list(train_freq)} counts episodes, which SB3 trains on with one env only: "
                f"use n_envs=1, or a train_freq in steps (each step is {n_envs} env steps at n_envs={n_envs})"
            )
        train_freq = train_freq[0] if train_freq[1] == "step" else 1
    n_timesteps = hyperparams.get("n_timesteps")
    if isinstance(train_freq, int) and n_timesteps is not None and n_envs * train_freq > n_timesteps:
        raise ValueError(
            f"train_freq={train_freq} at n_envs={n_envs} trains every {n_envs * train_freq} env steps, more "
            f"than n_timesteps={int(n_timesteps)}: the model would never train; lower train_freq or n_envs"
        )


def _with_vec_env_class(preprocess: Callable[..., Any]) -> Callable[..., Any]:
    """rl-zoo3's hyperparameter preprocessing, which also reads :data:`VEC_ENV_CLASS_KEY` and checks
    :func:`check_batching`."""
    from rl_zoo3.utils import get_class_by_name

    def preprocess_hyperparams(self: Any, hyperparams: dict[str, Any]) -> Any:
        hyperparams = dict(hyperparams)
        name = hyperparams.pop(VEC_ENV_CLASS_KEY, None)
        steps = self.n_timesteps if self.n_timesteps > 0 else hyperparams.get("n_timesteps")  # -n wins
        check_batching({**hyperparams, "n_timesteps": steps})
        result = preprocess(self, hyperparams)
        if name is not None:
            cls = get_class_by_name(name)
            self.vec_env_class = getattr(cls, "from_env_fns", cls)
        return result

    preprocess_hyperparams._sb3_robust = True  # type: ignore[attr-defined]
    return preprocess_hyperparams


def register() -> list[str]:
    """Register the env ids and every importable algorithm with rl-zoo3; return the names registered.

    Idempotent. Importing :mod:`gym_quad_adv` registers ``QuadTrack-v0`` and ``LinearGame-v0``.
    """
    from rl_zoo3 import hyperparams_opt, utils
    from rl_zoo3.exp_manager import ExperimentManager

    import gym_quad_adv  # noqa: F401  (registers the env ids with gymnasium)

    if not getattr(ExperimentManager._preprocess_schedules, "_sb3_robust", False):
        zoo_schedules = ExperimentManager._preprocess_schedules
        ExperimentManager._preprocess_schedules = _with_player_schedules(zoo_schedules)
    if not getattr(ExperimentManager._preprocess_hyperparams, "_sb3_robust", False):
        zoo_preprocess = ExperimentManager._preprocess_hyperparams
        ExperimentManager._preprocess_hyperparams = _with_vec_env_class(zoo_preprocess)

    registered = []
    for name, entry in ALGORITHMS.items():
        cls = load_algorithm(name)
        if cls is None:
            continue
        _UNAVAILABLE.pop(name, None)
        utils.ALGOS[name] = cls
        hyperparams_opt.HYPERPARAMS_SAMPLER[name] = study.track_workers(entry.sampler)
        hyperparams_opt.HYPERPARAMS_CONVERTER[name] = entry.converter
        registered.append(name)
    # Stock rl-zoo3 samplers get the same worker bookkeeping (crash recovery), nothing else changes.
    for name, sampler in list(hyperparams_opt.HYPERPARAMS_SAMPLER.items()):
        if not getattr(sampler, "_sb3_robust_tracked", False):
            hyperparams_opt.HYPERPARAMS_SAMPLER[name] = study.track_workers(sampler)
    return registered


def use_search_space(name: str, space: str) -> None:
    """Make rl-zoo3 sample (and reload ``--trial-id``) ``name``'s trials from ``space``.

    :raises ValueError: for an unknown space, or ``exploration`` for an algorithm without one.
    """
    from rl_zoo3 import hyperparams_opt

    if space not in SEARCH_SPACES:
        raise ValueError(f"--search-space {space!r}: choose from {list(SEARCH_SPACES)}")
    entry = ALGORITHMS.get(name)
    if space == "full":
        if entry is not None:
            hyperparams_opt.HYPERPARAMS_SAMPLER[name] = study.track_workers(entry.sampler)
            hyperparams_opt.HYPERPARAMS_CONVERTER[name] = entry.converter
        return
    if entry is None or entry.exploration is None:
        having = [n for n, e in ALGORITHMS.items() if e.exploration is not None]
        raise ValueError(
            f"--search-space exploration has no space for --algo {name}: it is for {having}, whose "
            "exploration scales (and eta) it tunes; use --search-space full"
        )
    hyperparams_opt.HYPERPARAMS_SAMPLER[name] = study.track_workers(entry.exploration)
    hyperparams_opt.HYPERPARAMS_CONVERTER[name] = samplers.convert_exploration_params


def available_algorithms() -> list[str]:
    """Every algorithm name rl-zoo3 accepts after :func:`register`."""
    from rl_zoo3 import utils

    register()
    return sorted(utils.ALGOS)


def unavailable() -> dict[str, str]:
    """Algorithms of :data:`ALGORITHMS` that could not be registered, with the reason."""
    return dict(_UNAVAILABLE)
