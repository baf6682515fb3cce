"""Policy specs: the text that names a policy to evaluate, and the loading of what it names.

A spec is one of

* ``path/to/model.zip`` (the algorithm is read from the zip) or ``algo:path/to/model.zip``;
* an rl-zoo3 log folder (``logs/`` or ``logs/rddpg`` or ``logs/rddpg/QuadTrack-v0_1``): every run
  found is one training seed of its algorithm. The ``vecnormalize.pkl`` of a model's own rl-zoo3 run
  (``<run>/<env_id>/vecnormalize.pkl``, beside its ``config.yml``) is applied, and the output says so;
  no other file is opened. Model zips and statistics are pickles: load them only from trusted sources;
* ``controller`` (the classical cascaded controller of :mod:`gym_quad_adv.controllers`),
  ``controller_dob`` (the same controller with the disturbance observer's estimate fed forward,
  :class:`~gym_quad_adv.controllers.DisturbanceObserverController`: it reads ``observe_force``'s
  estimate, so the studies make their env with it and the other policies read the frames alone),
  ``controller_lag`` (the cascaded controller with the gains for rotor lag,
  :meth:`~gym_quad_adv.controllers.ControllerGains.for_rotor_lag`) or ``zero`` (the zero action: hover
  thrust on ``QuadTrack-v0``);

optionally prefixed by ``label=`` to name it; several specs with one label are seeds of one algorithm.
"""

from __future__ import annotations

import json
import pickle
import sys
import zipfile
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Literal

import gymnasium as gym
import numpy as np
import yaml

from gym_quad_adv.force_observer import DEFAULT_TIME_CONSTANT
from sb3_robust.evaluation.protocol import PolicyLike, frames_read

__all__ = [
    "NormalizedPolicy",
    "PolicySpec",
    "ZeroPolicy",
    "algorithms",
    "load_policy",
    "parse_policies",
    "parse_policies_on",
    "parse_spec",
]

BUILTIN = ("controller", "controller_dob", "controller_lag", "zero")


@dataclass(frozen=True)
class PolicySpec:
    """One parsed spec: what to load (``source``) and, when the text gives them, its label and algorithm."""

    source: Literal["controller", "controller_dob", "controller_lag", "zero", "path"]
    label: str | None = None
    algo: str | None = None
    path: Path | None = None


def parse_spec(text: str) -> PolicySpec:
    """``[label=](controller | controller_dob | controller_lag | zero | [algo:]path)`` -> :class:`PolicySpec`.

    ``ValueError`` names a bad part.

    A text that is itself an existing path is read as one, so that a path may hold ``=`` or ``:``.
    """
    if not text:
        raise ValueError(f"an empty policy spec: give a model, a log folder, or one of {BUILTIN}")
    if text in BUILTIN:
        return PolicySpec(source=text)  # type: ignore[arg-type]
    if Path(text).exists():
        return PolicySpec(source="path", path=Path(text))
    label, sep, rest = text.partition("=")
    if not sep:
        label, rest = None, text
    elif not label:
        raise ValueError(f"policy spec {text!r} has an empty label: write label=spec, or the spec alone")
    elif not rest:
        raise ValueError(f"policy spec {text!r} names no policy after its label")
    if rest in BUILTIN:
        return PolicySpec(source=rest, label=label)  # type: ignore[arg-type]
    algo, colon, path_text = rest.rpartition(":")
    if not colon or Path(rest).exists():
        return PolicySpec(source="path", label=label, path=Path(rest))
    if not algo or not path_text:
        raise ValueError(f"policy spec {text!r}: write algo:path with both parts, such as td3:model.zip")
    return PolicySpec(source="path", label=label, algo=algo.lower(), path=Path(path_text))


#: zoo algorithm names that are a configuration of another's class (``sb3_robust.zoo.registry``)
CONFIGURATIONS = {"td3_dr": "td3"}  # TD3 trained under random forces


def algorithms() -> dict[str, type]:
    """Stock SB3 algorithms, every BaseAlgorithm class exported by ``sb3_robust`` and the configurations."""
    import stable_baselines3 as sb3
    from stable_baselines3.common.base_class import BaseAlgorithm

    import sb3_robust

    algos = {name.lower(): getattr(sb3, name) for name in ("A2C", "DDPG", "DQN", "PPO", "SAC", "TD3")}
    for name in dir(sb3_robust):
        obj = getattr(sb3_robust, name)
        if isinstance(obj, type) and issubclass(obj, BaseAlgorithm):
            algos[name.lower()] = obj
    for name, cls_name in CONFIGURATIONS.items():
        algos[name] = algos[cls_name]
    return algos


class ZeroPolicy:
    """The zero action (hover thrust on ``QuadTrack-v0``): the do-nothing reference."""

    def __init__(self, action_space: gym.spaces.Box) -> None:
        self.shape = action_space.shape

    def predict(self, observation: Any, deterministic: bool = True) -> tuple[np.ndarray, None]:
        obs = np.asarray(observation)
        batch = obs.shape[:1] if obs.ndim > 1 else ()  # a batch of observations gets a batch of actions
        return np.zeros((*batch, *self.shape), dtype=np.float32), None


class NormalizedPolicy:
    """A model trained under VecNormalize: normalize the observation with the saved statistics first."""

    def __init__(self, model: Any, vec_normalize: Any) -> None:
        self.model, self.vec_normalize = model, vec_normalize
        self.observation_space, self.action_space = model.observation_space, model.action_space

    def predict(self, observation: Any, deterministic: bool = True) -> tuple[np.ndarray, None]:
        obs = self.vec_normalize.normalize_obs(np.asarray(observation, dtype=np.float32))
        return self.model.predict(obs, deterministic=deterministic)[0], None


def load_policy(spec: str, env: gym.Env) -> list[PolicyLike]:
    """Load one policy spec (see the module docstring); a log folder may give several seeds."""
    return [model for _, model in _load(parse_spec(spec), env)]


def parse_policies(specs: Sequence[str], env: gym.Env) -> dict[str, list[PolicyLike]]:
    """``label=spec`` or ``spec`` -> ``{label: [models]}`` (one label with several models: seeds)."""
    policies: dict[str, list[PolicyLike]] = {}
    for text in specs:
        for label, model in _load(parse_spec(text), env):
            policies.setdefault(label, []).append(model)
    return policies


def parse_policies_on(env_id: str, specs: Sequence[str], **env_kwargs: Any) -> dict[str, list[PolicyLike]]:
    """:func:`parse_policies` against a fresh ``gymnasium.make(env_id, **env_kwargs)``, closed afterwards.

    The env only checks the models' spaces (and names a zoo log folder's models by its id); the studies
    make their own envs.
    """
    probe = gym.make(env_id, **env_kwargs)
    try:
        return parse_policies(specs, probe)
    finally:
        probe.close()


def _load(spec: PolicySpec, env: gym.Env) -> list[tuple[str, PolicyLike]]:
    """``(label, model)`` per model the spec names; the label defaults to the algorithm's name."""
    if spec.source == "zero":
        return [(spec.label or "zero", ZeroPolicy(env.action_space))]
    if spec.source in ("controller", "controller_dob", "controller_lag"):
        return [(spec.label or spec.source, _controller(spec.source))]
    path = spec.path
    assert path is not None
    if not path.exists():
        text = f"{spec.algo}:{path}" if spec.algo else str(path)
        raise FileNotFoundError(
            f"model file or log folder {path} does not exist (from the policy spec {text!r})"
        )
    if not path.is_dir():
        algo, model = _load_model(spec.algo, path, env)
        return [(spec.label or algo, model)]
    env_id = env.spec.id if env.spec else ""
    for line in _unfinished_runs(path, env_id):
        print(line, file=sys.stderr)
    loaded = []
    for model_path in _zoo_models(path, env_id):
        # rl-zoo3 names the algorithm by the folder: logs/<algo>/<env_id>_<run>/<env_id>.zip
        folder = model_path.parts[-3] if len(model_path.parts) >= 3 else model_path.stem
        known = folder.lower() if folder.lower() in algorithms() else None
        _, model = _load_model(spec.algo or known, model_path, env)
        # `algo:folder` keeps one label; a bare folder may hold several algorithms, labelled by folder
        loaded.append((spec.label or spec.algo or folder, model))
    return loaded


def _unfinished_runs(folder: Path, env_id: str) -> list[str]:
    """A line for each run folder below ``folder`` without its final model (a killed run)."""
    lines = []
    candidates = [folder] if folder.name.startswith(f"{env_id}_") else sorted(folder.rglob(f"{env_id}_*"))
    for run in candidates:
        if not run.is_dir() or (run / f"{env_id}.zip").is_file():
            continue
        checkpoints = sorted(run.glob("rl_model_*_steps.zip"), key=lambda p: int(p.stem.split("_")[2]))
        offer = (
            f"; its last checkpoint is {checkpoints[-1]}: pass it as algo:path to evaluate it"
            if checkpoints
            else ""
        )
        lines.append(f"skipping {run}: no {env_id}.zip (the run did not finish){offer}")
    return lines


def _zoo_models(folder: Path, env_id: str) -> list[Path]:
    found = sorted(folder.rglob(f"{env_id}.zip")) or sorted(folder.rglob("best_model.zip"))
    if not found:
        raise FileNotFoundError(f"no model ({env_id}.zip or best_model.zip) under the log folder {folder}")
    return found


def _infer_algorithm(path: Path) -> str:
    try:
        with zipfile.ZipFile(path) as archive:
            data = json.loads(archive.read("data"))
        module = data["policy_class"]["__module__"]
    except (KeyError, zipfile.BadZipFile, json.JSONDecodeError) as err:
        raise ValueError(
            f"{path} is not a Stable-Baselines3 model zip ({err}); give the algorithm as algo:{path}"
        ) from None
    algos = algorithms()
    named = [part for part in reversed(module.split(".")) if part in algos]
    if named:  # stable_baselines3.td3.policies, sb3_robust.rddpg.policies, ...
        if named[0] == "rddpg" and data.get("policy_delay") == 1 and not data.get("target_policy_noise"):
            return "rdpg"  # RDPG is RDDPG's code without the delay and the target smoothing
        return named[0]
    candidates = sorted(
        name
        for name, cls in algos.items()
        if any(getattr(policy, "__module__", None) == module for policy in cls.policy_aliases.values())
    )
    if len(candidates) == 1:
        return candidates[0]
    if len(candidates) > 1:
        raise ValueError(
            f"{path} could be any of {candidates} (they share the policy module {module}); "
            f"give the algorithm as {candidates[0]}:{path}"
        )
    raise ValueError(f"cannot tell the algorithm of {path} (policy module {module}); give it as algo:{path}")


def _load_model(algo: str | None, path: Path, env: gym.Env) -> tuple[str, PolicyLike]:
    """``(algorithm name, model)``: the zip loaded on the CPU, checked against ``env``'s spaces."""
    algos = algorithms()
    name = (algo or _infer_algorithm(path)).lower()
    if name not in algos:
        raise ValueError(f"unknown algorithm {name!r} for {path}; choose one of {sorted(algos)}")
    from sb3_robust.common.saved_zip import check_zip_algorithm
    from sb3_robust.common.two_player import TwoPlayerTD3

    if not issubclass(algos[name], TwoPlayerTD3):  # the two-player classes check in their own load
        check_zip_algorithm(path, algos[name].__name__)
    model = algos[name].load(path, device="cpu")
    _check_spaces(model, env, f"the model {path}")
    # rl-zoo3 keeps the statistics at <run>/<env_id>/vecnormalize.pkl, beside its config.yml. Only that
    # file counts: a pickle runs code when loaded, so nothing else near a model is ever opened.
    env_id = env.spec.id if env.spec else ""
    run_config = path.parent / env_id / "config.yml"
    stats_file = path.parent / env_id / "vecnormalize.pkl"
    if run_config.is_file():
        _check_force_filter(run_config, path)
    if env_id and run_config.is_file() and stats_file.is_file():
        print(
            f"{path}: applying the observation statistics of its rl-zoo3 run, {stats_file}", file=sys.stderr
        )
        with stats_file.open("rb") as handle:
            vec_normalize = pickle.load(handle)
        vec_normalize.training = False
        return name, NormalizedPolicy(model, vec_normalize)
    return name, model


class _ZooConfigLoader(yaml.SafeLoader):
    """rl-zoo3's ``config.yml`` as data: its one Python tag, an ``OrderedDict`` of pairs, becomes a dict."""


_ZooConfigLoader.add_constructor(
    "tag:yaml.org,2002:python/object/apply:collections.OrderedDict",
    lambda loader, node: dict(loader.construct_sequence(node.value[0], deep=True)),
)


def _check_force_filter(run_config: Path, path: Path) -> None:
    """Refuse a model whose run observed the force through another filter than the studies' one.

    The studies make the env with ``observe_force=True`` at the default ``force_time_constant``
    (``make_env_for``); a policy trained at another would read an estimate it never saw.
    """
    try:
        config = yaml.load(run_config.read_text(), Loader=_ZooConfigLoader)  # a SafeLoader: data only
        tau = dict(config.get("env_kwargs") or {}).get("force_time_constant", DEFAULT_TIME_CONSTANT)
    except (yaml.YAMLError, AttributeError, TypeError, ValueError):
        return  # not rl-zoo3's layout: nothing to check
    if float(tau) != DEFAULT_TIME_CONSTANT:
        raise ValueError(
            f"the model {path} was trained with force_time_constant={tau} ({run_config}); the studies "
            f"observe the force at the default {DEFAULT_TIME_CONSTANT} s: evaluate it on its own env, "
            "gymnasium.make('QuadTrack-v0', observe_force=True, force_time_constant=...)"
        )


def _stacks_other_frames(model: Any, env: gym.Env) -> bool:
    """Whether the model reads another number of ``env``'s stacked frames (the studies stack them for it)."""
    try:
        return frames_read(model, env) > 0
    except ValueError:
        return False


def _check_spaces(model: Any, env: gym.Env, where: str) -> None:
    for name in ("observation_space", "action_space"):
        mine, theirs = getattr(model, name, None), getattr(env, name)
        if mine is None:
            continue
        if name == "observation_space" and mine.shape != theirs.shape and _stacks_other_frames(model, env):
            continue  # a longer or shorter history of the same frames: make_env_for stacks what it reads
        same = mine.shape == theirs.shape
        if same and isinstance(mine, gym.spaces.Box) and isinstance(theirs, gym.spaces.Box):
            same = np.allclose(mine.low, theirs.low) and np.allclose(mine.high, theirs.high)
        if not same:
            raise ValueError(
                f"{where} was trained for another env: its {name} is {mine}, but the evaluation env "
                f"{env.spec.id if env.spec else type(env).__name__} has {theirs}; evaluate it on the env "
                "(and the kwargs) it was trained on"
            )


def _controller(source: str = "controller") -> PolicyLike:
    """The cascaded controller (``controller``), its observer-fed variant (``controller_dob``), or it with
    the gains for rotor lag (``controller_lag``)."""
    try:
        from gym_quad_adv import controllers
    except ImportError:
        raise ValueError("the classical controller (gym_quad_adv.controllers) is not available") from None
    # The nominal model: under model mismatch the controller, like a policy, does not know.
    if source == "controller_dob":
        return controllers.DisturbanceObserverController()
    if source == "controller_lag":
        return controllers.CascadedController(controllers.ControllerGains.for_rotor_lag())
    return controllers.CascadedController()
