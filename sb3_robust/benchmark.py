"""``python -m sb3_robust.benchmark``: the paper's experiment, and the robustness studies, as one command.

Policies are given as

* ``path/to/model.zip`` (the algorithm is read from the zip) or ``algo:path/to/model.zip``;
* an rl-zoo3 log folder (``logs/`` or ``logs/rddpg`` or ``logs/rddpg/QuadTrack-v0_1``): every run
  found is one training seed of its algorithm. The ``vecnormalize.pkl`` of a model's own rl-zoo3 run
  (``<run>/<env_id>/vecnormalize.pkl``, beside its ``config.yml``) is applied, and the output says so;
  no other file is opened. Model zips and statistics are pickles: load them only from trusted sources;
* ``controller`` (the classical cascaded controller of :mod:`gym_quad_adv.controllers`) or ``zero``
  (the zero action: hover thrust on ``QuadTrack-v0``);
* ``label=spec`` to name any of the above; several specs with one label are seeds of one algorithm.

The Python API, :func:`run_benchmark`, also takes any object with ``predict(obs)``.

Defaults are the paper's protocol: ``QuadTrack-v0`` on Traj (1) and Traj (2), 500 episodes each,
i.i.d. uniform forces of ±0.2 N per body axis, and the total ``c_user`` per episode. ``--studies``
adds the beyond-the-paper studies (``sweep``, ``nominal``, ``attack``, ``l2``, ``mismatch``; ``all``),
each with its own table and figure in ``OUT/<study>/``. The across-seed statistics are always written.
"""

from __future__ import annotations

import argparse
import difflib
import json
import pickle
import sys
import zipfile
from collections.abc import Callable, Sequence
from pathlib import Path
from typing import Any

import gymnasium as gym
import numpy as np
import pandas as pd

import gym_quad_adv  # noqa: F401  (registers the environments)
from sb3_robust.evaluation import report, stats, studies
from sb3_robust.evaluation.protocol import PolicyLike

__all__ = ["algorithms", "load_policy", "main", "parse_policies", "run_benchmark"]

STUDIES = ("sweep", "nominal", "attack", "l2", "mismatch")


class PartialEpisodes:
    """Appends each rollout's episode rows to a CSV as they are measured, flushed to disk at once.

    An interrupted evaluation keeps every episode it finished in ``episodes.partial.csv``; a finished one
    writes its full tables and removes the partial file (:meth:`done`).
    """

    def __init__(self, path: Path) -> None:
        self.path = path
        self.path.parent.mkdir(parents=True, exist_ok=True)
        self.path.unlink(missing_ok=True)

    def __call__(self, rows: list[dict[str, Any]]) -> None:
        import csv
        import os

        new = not self.path.exists()
        with self.path.open("a", newline="") as handle:
            writer = csv.DictWriter(handle, list(rows[0]))
            if new:
                writer.writeheader()
            writer.writerows(rows)
            handle.flush()
            os.fsync(handle.fileno())

    def done(self) -> None:
        self.path.unlink(missing_ok=True)


def check_writable(out: Path) -> Path:
    """Create ``out`` and check that a file can be written there, before any episode runs."""
    try:
        out.mkdir(parents=True, exist_ok=True)
        probe = out / ".write_test"
        probe.write_text("")
        probe.unlink()
    except OSError as error:
        raise ValueError(
            f"--out {out} cannot be written ({error.strerror or error}); choose a writable folder"
        ) from None
    return out


def algorithms() -> dict[str, type]:
    """Stock SB3 algorithms plus every BaseAlgorithm class exported by ``sb3_robust``."""
    import stable_baselines3 as sb3
    from stable_baselines3.common.base_class import BaseAlgorithm

    import sb3_robust

    algos = {name.lower(): getattr(sb3, name) for name in ("A2C", "DDPG", "DQN", "PPO", "SAC", "TD3")}
    for name in dir(sb3_robust):
        obj = getattr(sb3_robust, name)
        if isinstance(obj, type) and issubclass(obj, BaseAlgorithm):
            algos[name.lower()] = obj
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


def _check_spaces(model: Any, env: gym.Env, where: str) -> None:
    for name in ("observation_space", "action_space"):
        mine, theirs = getattr(model, name, None), getattr(env, name)
        if mine is None:
            continue
        same = mine.shape == theirs.shape
        if same and isinstance(mine, gym.spaces.Box) and isinstance(theirs, gym.spaces.Box):
            same = np.allclose(mine.low, theirs.low) and np.allclose(mine.high, theirs.high)
        if not same:
            raise ValueError(
                f"{where} was trained for another env: its {name} is {mine}, but the evaluation env "
                f"{env.spec.id if env.spec else type(env).__name__} has {theirs}; evaluate it on the env "
                "(and the kwargs) it was trained on"
            )


def load_policy(spec: str, env: gym.Env) -> list[PolicyLike]:
    """Load one policy spec (see the module docstring); a log folder may give several seeds."""
    if spec == "zero":
        return [ZeroPolicy(env.action_space)]
    if spec == "controller":
        return [_controller(env)]
    algo, _, path_text = spec.rpartition(":") if ":" in spec and not Path(spec).exists() else ("", "", spec)
    path = Path(path_text)
    if not path.exists():
        raise FileNotFoundError(
            f"model file or log folder {path} does not exist (from the policy spec {spec!r})"
        )
    if path.is_dir():
        for line in _unfinished_runs(path, env.spec.id if env.spec else ""):
            print(line, file=sys.stderr)
        # rl-zoo3 names the algorithm by the folder: logs/<algo>/<env_id>_<run>/<env_id>.zip
        return [
            _load_model(algo or _zoo_algo_name(model_path), model_path, env)
            for model_path in _zoo_models(path, env)
        ]
    return [_load_model(algo or None, path, env)]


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


def _zoo_models(folder: Path, env: gym.Env) -> list[Path]:
    env_id = env.spec.id if env.spec else ""
    found = sorted(folder.rglob(f"{env_id}.zip")) or sorted(folder.rglob("best_model.zip"))
    if not found:
        raise FileNotFoundError(f"no model ({env_id}.zip or best_model.zip) under the log folder {folder}")
    return found


def _load_model(algo: str | None, path: Path, env: gym.Env) -> PolicyLike:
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
    if env_id and run_config.is_file() and stats_file.is_file():
        print(
            f"{path}: applying the observation statistics of its rl-zoo3 run, {stats_file}", file=sys.stderr
        )
        with stats_file.open("rb") as handle:
            vec_normalize = pickle.load(handle)
        vec_normalize.training = False
        return NormalizedPolicy(model, vec_normalize)
    return model


def _controller(env: gym.Env) -> PolicyLike:
    try:
        from gym_quad_adv import controllers
    except ImportError:
        raise ValueError("the classical controller (gym_quad_adv.controllers) is not available") from None
    if not hasattr(controllers, "CascadedController"):
        raise ValueError("gym_quad_adv.controllers defines no CascadedController")
    # The nominal model and gains: under model mismatch the controller, like a policy, does not know.
    return controllers.CascadedController()


def parse_policies(specs: Sequence[str], env: gym.Env) -> dict[str, list[PolicyLike]]:
    """``label=spec`` or ``spec`` -> ``{label: [models]}`` (one label with several models: seeds)."""
    policies: dict[str, list[PolicyLike]] = {}
    for spec in specs:
        label, sep, rest = spec.partition("=")
        if not sep:
            rest = spec
            label = _default_label(spec)
        models = load_policy(rest, env)
        if Path(rest).is_dir() and not sep:
            # A zoo folder holding several algorithms: label each run by its algorithm folder.
            for path, model in zip(_zoo_models(Path(rest), env), models, strict=True):
                policies.setdefault(_zoo_algo(path), []).append(model)
            continue
        policies.setdefault(label, []).extend(models)
    return policies


def _default_label(spec: str) -> str:
    if spec in ("zero", "controller"):
        return spec
    algo, _, _ = spec.rpartition(":")
    if algo and not Path(spec).exists():
        return algo.lower()
    try:
        return _infer_algorithm(Path(spec))
    except (ValueError, FileNotFoundError, OSError):
        return Path(spec).stem


def _zoo_algo_name(path: Path) -> str | None:
    name = _zoo_algo(path).lower()
    return name if name in algorithms() else None


def _zoo_algo(path: Path) -> str:
    # rl-zoo3 layout: logs/<algo>/<env_id>_<run>/<env_id>.zip
    parts = path.parts
    return parts[-3] if len(parts) >= 3 else path.stem


def _mismatch_kwargs(mass: float, kf: float) -> dict[str, Any]:
    """``QuadTrack-v0``'s mismatch: the simulated drone's mass and K_F scaled (the policy is unchanged)."""
    from gym_quad_adv.crazyflie import CF2X

    return {"params": CF2X.scaled(mass=mass, k_f=kf)}


def _flight_videos(
    out: Path,
    policies: dict[str, list[PolicyLike]],
    env_id: str,
    trajectories: Sequence[str | None],
    bound: float,
    seed: int,
    seconds: float,
) -> None:
    """``flight_<trajectory>.gif``: every policy's first model on one episode, side by side, the same
    uniform forces for all (:mod:`sb3_robust.evaluation.video`)."""
    from sb3_robust.evaluation.video import CONTROL_HZ, fly, write_video

    first = {label: models[0] for label, models in policies.items()}
    for trajectory in trajectories:
        if trajectory is None:
            continue
        frames = fly(
            first, env_id, trajectory, bound, max(1, round(seconds * CONTROL_HZ)), seed, every=6,
            env_kwargs={"render_size": (320, 240)},
        )  # fmt: skip
        write_video(frames, out / f"flight_{trajectory}.gif", fps=CONTROL_HZ / 6)


def run_benchmark(
    policies: dict[str, list[PolicyLike] | PolicyLike],
    out: str | Path = "runs/benchmark",
    env_id: str = "QuadTrack-v0",
    trajectories: Sequence[str | None] = ("traj1", "traj2"),
    episodes: int = 500,
    disturbance: str = "uniform",
    bound: float = 0.2,
    seed: int = 0,
    studies_to_run: Sequence[str] = (),
    env_kwargs: dict[str, Any] | None = None,
    sweep_bounds: Sequence[float] = (0.0, 0.05, 0.1, 0.15, 0.2, 0.25, 0.3),
    sweep_episodes: int | None = None,
    attack_steps: int = 20_000,
    attack_episodes: int | None = None,
    mismatch_scales: Sequence[float] = (0.7, 0.85, 1.0, 1.15, 1.3),
    mismatch_episodes: int | None = None,
    mismatch_kwargs: Callable[[float, float], dict[str, Any]] = _mismatch_kwargs,
    l2_frequencies: Sequence[float] = (0.0, 0.25, 0.5, 1.0, 2.0, 4.0, 8.0, 16.0, 24.0),
    l2_amplitude: float | None = None,
    l2_env_kwargs: dict[str, Any] | None = None,
    l2_reset_options: dict[str, Any] | None = None,
    l2_dt: float | None = None,
    eta: float | None = None,
    l2_sweep_kwargs: dict[str, Any] | None = None,
    horizon: int | None = None,
    backend: str = "auto",
    progress: bool = True,
    video_seconds: float = 0.0,
) -> dict[str, Any]:
    """Run the protocol (and the chosen studies), write every file under ``out``, return the tables.

    ``backend="auto"`` is the batched rollout for ``QuadTrack-v0`` (all episodes together, the same
    per-episode costs as one at a time) and the sequential one for other envs.
    """
    if backend == "auto":
        backend = "batched" if env_id == "QuadTrack-v0" else "sequential"
    unknown = sorted(set(studies_to_run) - set(STUDIES))
    if unknown:
        raise ValueError(f"unknown studies {unknown}; choose from {list(STUDIES)} or 'all'")
    if episodes < 1:
        raise ValueError(f"episodes must be >= 1, got {episodes}")
    out = check_writable(Path(out))
    if len(set(trajectories)) != len(trajectories):
        raise ValueError(
            f"trajectories {list(trajectories)} repeat a name, whose episodes would count twice: "
            "give each once"
        )
    policy_set = {k: (list(v) if isinstance(v, list | tuple) else [v]) for k, v in policies.items()}
    make_env = studies.env_factory(env_id, **(env_kwargs or {}))
    _check_trajectories(make_env, trajectories, bound)
    common = {"seed": seed, "horizon": horizon, "progress": progress, "backend": backend}
    results: dict[str, Any] = {}

    errors: dict[tuple[str, int, str | None], np.ndarray] = {}
    partial = PartialEpisodes(out / "protocol" / "episodes.partial.csv")
    table, records = studies.evaluate(
        policy_set, make_env, trajectories, episodes, disturbance, bound, errors=errors, on_rows=partial,
        **common,
    )  # fmt: skip
    results["protocol"] = _write_study(out / "protocol", table, seed, group="trajectory")
    partial.done()
    _trajectory_figures(out / "protocol", records, make_env, trajectories, bound)
    _error_bands(out / "protocol", errors, make_env, trajectories, bound, f"+-{bound:g} N {disturbance}")
    if video_seconds > 0:
        _flight_videos(out / "protocol", policy_set, env_id, trajectories, bound, seed, video_seconds)

    if "nominal" in studies_to_run:
        table, _ = studies.evaluate(
            policy_set,
            make_env,
            trajectories,
            episodes,
            "none",
            0.0,
            columns={"disturbance": "none"},
            record=(),
            **common,
        )
        results["nominal"] = _write_study(out / "nominal", table, seed, group="trajectory")
    if "sweep" in studies_to_run:
        table = studies.magnitude_sweep(
            policy_set,
            make_env,
            sweep_bounds,
            trajectories=trajectories,
            n_episodes=sweep_episodes or episodes,
            disturbance=disturbance,
            **common,
        )
        results["sweep"] = _write_study(
            out / "sweep", table, seed, curve="bound", xlabel="disturbance bound (N)"
        )
    if "attack" in studies_to_run:
        attacked, random = studies.worst_case_study(
            policy_set,
            make_env,
            trajectories,
            bound,
            attack_steps,
            n_episodes=attack_episodes or episodes,
            **common,
        )
        table = pd.concat([random, attacked], ignore_index=True)
        results["attack"] = _write_study(out / "attack", table, seed, group="trajectory", by_attack=True)
    if "mismatch" in studies_to_run:
        table = studies.mismatch_study(
            policy_set,
            make_env,
            mismatch_scales,
            mismatch_scales,
            mismatch_kwargs,
            trajectories=trajectories,
            n_episodes=mismatch_episodes or episodes,
            disturbance="none",
            bound=0.0,
            **common,
        )
        results["mismatch"] = _write_study(out / "mismatch", table, seed, mismatch=True)
    if "l2" in studies_to_run:
        results["l2"] = _l2_study(
            out / "l2",
            policy_set,
            env_id,
            {**(env_kwargs or {}), **(_l2_defaults(env_id) if l2_env_kwargs is None else l2_env_kwargs)},
            reset_options=l2_reset_options,
            frequencies=l2_frequencies,
            amplitude=l2_amplitude or bound,
            dt=l2_dt,
            attack_steps=attack_steps,
            eta=eta,
            seed=seed,
            progress=progress,
            **(l2_sweep_kwargs or {}),
        )
    _write_index(out, results)
    return results


def _check_trajectories(
    make_env: Callable[..., gym.Env], trajectories: Sequence[str | None], bound: float
) -> None:
    for trajectory in trajectories:
        try:
            make_env(trajectory, bound).close()
        except (ValueError, TypeError) as err:
            raise ValueError(f"cannot make the env for trajectory {trajectory!r}: {err}") from None


def _write_study(
    folder: Path,
    table: pd.DataFrame,
    seed: int,
    group: str | None = None,
    curve: str | None = None,
    xlabel: str | None = None,
    by_attack: bool = False,
    mismatch: bool = False,
) -> dict[str, Any]:
    summary = stats.summarize(table, seed=seed)
    per_seed = stats.seed_summary(table, seed=seed)
    tests = stats.compare(table)
    report.write_table(table, folder / "episodes")
    report.write_table(summary, folder / "summary")
    report.write_table(per_seed, folder / "seeds")
    report.write_table(tests, folder / "significance")
    markdown = report.markdown_table(summary)
    if int(per_seed["n_seeds"].max()) > 1:
        markdown += "\nAcross training seeds (95 % bootstrap CI over the seeds' means):\n\n"
        markdown += report.frame_markdown(per_seed)
    if not tests.empty:
        markdown += "\nSignificance (two-sided p-values):\n\n" + report.frame_markdown(tests)
    if mismatch:
        worst = studies.worst_of(summary, keys=[c for c in ("trajectory", "policy") if c in summary])
        report.write_table(worst, folder / "worst_case")
        markdown += "\n" + report.frame_markdown(worst) + "\n"
        for trajectory in dict.fromkeys(summary["trajectory"]):
            _mismatch_figure(summary[summary["trajectory"] == trajectory], folder / f"mismatch_{trajectory}")
    (folder / "table.md").write_text(markdown, encoding="utf-8")
    if curve is not None:
        report.plot_curve(
            summary, curve, folder / "curve", xlabel=xlabel, logy=bool((summary["mean"] > 0).all())
        )
    elif group is not None:
        title = "Total c_user per episode"
        if by_attack:
            table = table.assign(policy=table["policy"] + " / " + table["attack"])
            title += " (uniform forces vs a fresh TD3 attacker, same bound)"
        report.plot_costs(table, folder / "costs", group=group, title=title)
    return {"summary": summary, "seeds": per_seed, "significance": tests, "markdown": markdown}


def _mismatch_figure(summary: pd.DataFrame, stem: Path) -> None:
    import matplotlib.pyplot as plt

    policies = list(dict.fromkeys(summary["policy"]))
    masses, kfs = sorted(summary["mass_scale"].unique()), sorted(summary["kf_scale"].unique())
    fig, axes = plt.subplots(1, len(policies), figsize=(3.4 * len(policies), 3.0), squeeze=False)
    for ax, policy in zip(axes[0], policies, strict=True):
        s = summary[summary["policy"] == policy].pivot(index="mass_scale", columns="kf_scale", values="mean")
        image = ax.imshow(s.loc[masses, kfs].to_numpy(), origin="lower", cmap="viridis", aspect="auto")
        ax.set_xticks(range(len(kfs)), [f"{k:g}" for k in kfs])
        ax.set_yticks(range(len(masses)), [f"{m:g}" for m in masses])
        ax.set_xlabel("thrust-coefficient scale")
        ax.set_ylabel("mass scale")
        ax.set_title(policy)
        fig.colorbar(image, ax=ax, label="mean total c_user")
    fig.tight_layout()
    report.save_figure(fig, stem)


def _trajectory_figures(folder: Path, records: dict, make_env, trajectories, bound: float) -> None:
    for trajectory in trajectories:
        paths = {}
        for (label, j, traj), record in records.items():
            if traj != trajectory or j != 0:
                continue
            flown = _positions(record)
            if flown is not None:
                paths[label] = flown
        if paths:
            title = f"{trajectory}: episode 0 (common to every policy)"
            dt = _dt(make_env, trajectory, bound)
            report.plot_trajectory(paths, folder / f"trajectory_{trajectory}", dt=dt, title=title)


def _error_bands(folder: Path, errors: dict, make_env, trajectories, bound: float, condition: str) -> None:
    """``error_<trajectory>.png``: each policy's position error over time, all its models' episodes."""
    for trajectory in trajectories:
        by_label: dict[str, list[np.ndarray]] = {}
        for (label, _j, traj), error in errors.items():
            if traj == trajectory:
                by_label.setdefault(label, []).append(error)
        if by_label:
            pooled = {label: np.concatenate(parts) for label, parts in by_label.items()}
            title = f"{trajectory}, {condition}: median and 10-90 % band over episodes"
            report.plot_error_band(
                pooled, folder / f"error_{trajectory}", _dt(make_env, trajectory, bound), title
            )


def _dt(make_env, trajectory, bound) -> float:
    env = make_env(trajectory, bound)
    dt = float(getattr(env.unwrapped, "control_dt", getattr(env.unwrapped, "dt", 1.0)))
    env.close()
    return dt


def _positions(record) -> tuple[np.ndarray, np.ndarray] | None:
    """``(target, flown)`` positions from the recorded infos, or None when the env does not report them."""
    infos = record.infos
    for flown_key, target_key in (("position", "target_position"), ("pos", "target_pos")):
        if infos and flown_key in infos[0] and target_key in infos[0]:
            flown = np.array([np.asarray(i[flown_key], float)[:3] for i in infos])
            target = np.array([np.asarray(i[target_key], float)[:3] for i in infos])
            return target, flown
    return None


def _l2_defaults(env_id: str) -> dict[str, Any]:
    if env_id == "QuadTrack-v0":
        # The equilibrium: hover at the target with no start perturbation, long enough for every window.
        return {"trajectory": "hover", "reset_noise_scale": 0.0, "episode_steps": 100_000}
    return {}


def _l2_study(
    folder: Path,
    policy_set: dict[str, list[PolicyLike]],
    env_id: str,
    kwargs: dict[str, Any],
    *,
    reset_options: dict[str, Any] | None,
    frequencies: Sequence[float],
    amplitude: float,
    dt: float | None,
    attack_steps: int,
    eta: float | None,
    seed: int,
    progress: bool,
    **sweep_kwargs: Any,
) -> dict[str, Any]:
    def make_env(bound: float) -> gym.Env:
        return gym.make(env_id, disturbance="none", disturbance_bound=float(bound), **kwargs)

    if dt is None:
        probe = make_env(amplitude)
        dt = float(getattr(probe.unwrapped, "control_dt", getattr(probe.unwrapped, "dt", 1.0)))
        probe.close()
    sweep, attack = studies.l2_gain_study(
        policy_set,
        make_env,
        frequencies,
        amplitude,
        dt,
        attack_steps=attack_steps,
        reset_options=reset_options,
        seed=seed,
        progress=progress,
        **sweep_kwargs,
    )
    report.write_table(sweep, folder / "sweep")
    report.write_table(attack, folder / "attack")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(5, 3.4))
    for policy in dict.fromkeys(sweep["policy"]):
        s = sweep[sweep["policy"] == policy].groupby("frequency")["gain"].mean()
        ax.plot(s.index, s.to_numpy(), marker="o", ms=3, label=str(policy))
    if eta is not None:
        ax.axhline(eta, color="k", ls="--", lw=1, label=f"eta = {eta:g}")
    ax.set_xlabel("frequency (Hz)" if dt != 1.0 else "frequency (cycles per step)")
    ax.set_ylabel("empirical L2 gain")
    ax.set_yscale("log")
    ax.set_xscale("symlog", linthresh=max(min((f for f in frequencies if f > 0), default=1.0), 1e-9))
    ax.grid(alpha=0.3)
    ax.legend(fontsize=7)
    fig.tight_layout()
    report.save_figure(fig, folder / "gain_vs_frequency")
    peak = sweep.groupby(["policy", "model"])["gain"].max().reset_index(name="peak_sinusoid_gain")
    if not attack.empty:
        peak = peak.merge(attack[["policy", "model", "gain"]].rename(columns={"gain": "attack_gain"}))
    if eta is not None:  # a loop that meets the H-infinity design has every gain <= eta
        peak["eta"] = float(eta)
        peak["within_eta"] = (
            peak[[c for c in ("peak_sinusoid_gain", "attack_gain") if c in peak]].max(axis=1) <= eta
        )
    report.write_table(peak, folder / "summary")
    markdown = report.frame_markdown(peak) + "\n"
    (folder / "table.md").write_text(markdown, encoding="utf-8")
    return {"sweep": sweep, "attack": attack, "summary": peak, "markdown": markdown}


def _write_index(out: Path, results: dict[str, Any]) -> None:
    lines = ["# Benchmark results", ""]
    for name, result in results.items():
        lines += [f"## {name}", "", result["markdown"]]
    (out / "report.md").write_text("\n".join(lines), encoding="utf-8")


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="python -m sb3_robust.benchmark", description=__doc__.split("\n\n")[0]
    )
    policies_help = "policy specs: path.zip, algo:path.zip, a zoo log folder, controller, zero; label=spec"
    parser.add_argument("policies", nargs="+", help=policies_help)
    parser.add_argument("--env", default="QuadTrack-v0", help="gymnasium id (default: QuadTrack-v0)")
    parser.add_argument(
        "--env-kwargs", type=_env_kwargs, default={}, help="extra env kwargs as a JSON object"
    )
    parser.add_argument(
        "--trajectories",
        nargs="+",
        default=["traj1", "traj2"],
        help="trajectories (default: traj1 traj2); 'none' for envs without one",
    )
    parser.add_argument("--episodes", type=int, default=500, help="episodes per trajectory (default: 500)")
    parser.add_argument("--disturbance", default="uniform", help="disturbance model (default: uniform)")
    parser.add_argument("--bound", type=float, default=0.2, help="disturbance bound in N (default: 0.2)")
    parser.add_argument("--seed", type=int, default=0, help="seed of the common random numbers (default: 0)")
    parser.add_argument("--horizon", type=int, default=None, help="steps per episode (default: the env's)")
    parser.add_argument("--out", default="runs/benchmark", help="output folder (default: runs/benchmark)")
    parser.add_argument("--studies", nargs="*", default=[], help=f"extra studies: {' '.join(STUDIES)} or all")
    parser.add_argument(
        "--sweep-bounds", type=float, nargs="+", default=[0.0, 0.05, 0.1, 0.15, 0.2, 0.25, 0.3]
    )
    parser.add_argument(
        "--study-episodes",
        type=int,
        default=None,
        help="episodes per condition in the studies (default: --episodes)",
    )
    parser.add_argument(
        "--attack-steps", type=int, default=20_000, help="attacker training budget per policy"
    )
    parser.add_argument("--mismatch-scales", type=float, nargs="+", default=[0.7, 0.85, 1.0, 1.15, 1.3])
    parser.add_argument(
        "--l2-frequencies", type=float, nargs="+", default=[0.0, 0.25, 0.5, 1, 2, 4, 8, 16, 24]
    )
    parser.add_argument(
        "--l2-amplitude", type=float, default=None, help="sinusoid amplitude (default: --bound)"
    )
    parser.add_argument(
        "--l2-env-kwargs", type=json.loads, default={}, help="env kwargs of the equilibrium env"
    )
    parser.add_argument(
        "--l2-reset-options", type=json.loads, default=None, help="reset options: the equilibrium"
    )
    parser.add_argument("--eta", type=float, default=None, help="draw eta on the gain figure")
    parser.add_argument(
        "--backend",
        default="auto",
        help="rollout backend: batched, sequential, or auto (batched for QuadTrack-v0; the default)",
    )
    parser.add_argument("--no-progress", action="store_true", help="hide the progress bars")
    parser.add_argument(
        "--video",
        type=float,
        nargs="?",
        const=10.0,
        default=0.0,
        metavar="SECONDS",
        help="also write protocol/flight_<trajectory>.gif: the policies side by side (default 10 s)",
    )
    return parser


def _env_kwargs(text: str) -> dict[str, Any]:
    """``--env-kwargs``: a JSON object (argparse reports anything else in one line)."""
    try:
        value = json.loads(text)
    except json.JSONDecodeError as error:
        raise argparse.ArgumentTypeError(f"not valid JSON ({error.msg}): {text!r}") from None
    if not isinstance(value, dict):
        raise argparse.ArgumentTypeError(f"must be a JSON object such as '{{\"drag\": false}}', got {text!r}")
    return value


def main(argv: Sequence[str] | None = None) -> int:
    args = build_parser().parse_args(argv)
    flags = {"disturbance": "--disturbance", "disturbance_bound": "--bound", "trajectory": "--trajectories"}
    clash = sorted(set(args.env_kwargs) & set(flags))
    if clash:
        print(
            f"error: --env-kwargs sets {clash}, which the benchmark takes from "
            f"{', '.join(flags[k] for k in clash)}: give them there",
            file=sys.stderr,
        )
        return 2
    if args.env not in gym.registry:
        close = difflib.get_close_matches(args.env, list(gym.registry), n=1)
        hint = f" Did you mean {close[0]!r}?" if close else ""
        print(f"error: --env {args.env!r} is not a registered environment.{hint}", file=sys.stderr)
        return 2
    trajectories = [None if t.lower() == "none" else t for t in args.trajectories]
    chosen = list(STUDIES) if "all" in args.studies else args.studies
    probe_kwargs = {**args.env_kwargs, "disturbance": "none", "disturbance_bound": args.bound}
    if trajectories[0] is not None:
        probe_kwargs["trajectory"] = trajectories[0]
    try:
        try:
            probe = gym.make(args.env, **probe_kwargs)
        except TypeError as error:  # an unknown keyword, as gymnasium reports it
            raise ValueError(
                f"--env-kwargs {args.env_kwargs}: {str(error).split(' was raised')[0]}"
            ) from None
        policies = parse_policies(args.policies, probe)
        probe.close()
        few = args.study_episodes
        run_benchmark(
            policies,
            out=args.out,
            env_id=args.env,
            trajectories=trajectories,
            episodes=args.episodes,
            disturbance=args.disturbance,
            bound=args.bound,
            seed=args.seed,
            studies_to_run=chosen,
            env_kwargs=args.env_kwargs,
            sweep_bounds=args.sweep_bounds,
            sweep_episodes=few,
            attack_steps=args.attack_steps,
            attack_episodes=few,
            mismatch_scales=args.mismatch_scales,
            mismatch_episodes=few,
            l2_frequencies=args.l2_frequencies,
            l2_amplitude=args.l2_amplitude,
            l2_env_kwargs=args.l2_env_kwargs,
            l2_reset_options=args.l2_reset_options,
            eta=args.eta,
            horizon=args.horizon,
            backend=args.backend,
            progress=not args.no_progress,
            video_seconds=args.video,
        )
    except (ValueError, FileNotFoundError) as err:
        print(f"error: {err}", file=sys.stderr)
        return 2
    print((Path(args.out) / "report.md").read_text(encoding="utf-8"))
    print(f"results written to {args.out}/")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
