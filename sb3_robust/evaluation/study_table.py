"""The benchmark's studies as a table: name -> (run, write), and the loop that runs the chosen ones.

A study's ``run`` measures (it returns its tables), its ``write`` fills ``OUT/<name>/`` (tables, the
Markdown table, figures) and returns the tables with their Markdown. ``protocol``, the paper's
experiment, always runs; the others run when :attr:`BenchmarkConfig.studies` names them. They run in
the table's order, which is also the order of ``OUT/report.md``.
"""

from __future__ import annotations

import csv
import io
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Generic, TypeVar

import gymnasium as gym
import numpy as np
import pandas as pd

from sb3_robust.common.atomic_files import append_text, write_text
from sb3_robust.evaluation import report, stats, studies
from sb3_robust.evaluation.benchmark_config import BenchmarkConfig
from sb3_robust.evaluation.protocol import EpisodeRecord, PolicyLike
from sb3_robust.evaluation.studies import EnvFactory, PolicySet

__all__ = [
    "STUDY_TABLE",
    "BenchmarkRun",
    "PartialEpisodes",
    "Study",
    "check_writable",
    "l2_gain_table",
    "run_studies",
    "write_attack_tables",
]

Result = TypeVar("Result")


@dataclass(frozen=True)
class BenchmarkRun:
    """What every study of one run shares: the configuration, the policies and the env factory."""

    config: BenchmarkConfig
    policies: PolicySet
    make_env: EnvFactory

    @property
    def common(self) -> dict[str, Any]:
        """The rollout keywords every episode study takes."""
        c = self.config
        return {"seed": c.seed, "horizon": c.horizon, "progress": c.progress, "backend": c.rollout_backend}


@dataclass(frozen=True)
class Study(Generic[Result]):
    run: Callable[[BenchmarkRun], Result]
    write: Callable[[Path, Result, BenchmarkRun], dict[str, Any]]


def run_studies(config: BenchmarkConfig, policies: Mapping[str, list[PolicyLike]]) -> dict[str, Any]:
    """Run the protocol and the chosen studies, write every file under ``config.out``, return the tables."""
    out = check_writable(config.out)
    make_env = studies.env_factory(config.env_id, **config.env_kwargs)
    _check_trajectories(make_env, config.trajectories, config.bound)
    run = BenchmarkRun(config, dict(policies), make_env)
    results: dict[str, Any] = {}
    for name, study in STUDY_TABLE.items():
        if name == "protocol" or name in config.studies:
            results[name] = study.write(out / name, study.run(run), run)
    lines = ["# Benchmark results", ""]
    for name, result in results.items():
        lines += [f"## {name}", "", result["markdown"]]
    write_text(out / "report.md", "\n".join(lines))
    return results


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


def _check_trajectories(make_env: EnvFactory, trajectories: Sequence[str | None], bound: float) -> None:
    for trajectory in trajectories:
        try:
            make_env(trajectory, bound).close()
        except (ValueError, TypeError) as err:
            raise ValueError(f"cannot make the env for trajectory {trajectory!r}: {err}") from None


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
        buffer = io.StringIO()
        writer = csv.DictWriter(buffer, list(rows[0]))
        if not self.path.exists():
            writer.writeheader()
        writer.writerows(rows)
        # rewritten whole and renamed into place (append_text): a full disk leaves no half row at its end
        append_text(self.path, buffer.getvalue())

    def done(self) -> None:
        self.path.unlink(missing_ok=True)


def _write_tables(folder: Path, table: pd.DataFrame, seed: int) -> dict[str, Any]:
    """The episode, summary, seed and significance tables, and their Markdown (not yet written)."""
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
    return {"summary": summary, "seeds": per_seed, "significance": tests, "markdown": markdown}


def _write_markdown(folder: Path, result: dict[str, Any]) -> dict[str, Any]:
    write_text(folder / "table.md", result["markdown"])
    return result


# --- protocol: the paper's experiment ---------------------------------------------------------------


@dataclass
class _Protocol:
    table: pd.DataFrame
    records: dict[tuple[str, int, str | None], EpisodeRecord]
    errors: dict[tuple[str, int, str | None], np.ndarray]
    partial: PartialEpisodes


def _run_protocol(run: BenchmarkRun) -> _Protocol:
    c = run.config
    errors: dict[tuple[str, int, str | None], np.ndarray] = {}
    partial = PartialEpisodes(c.out / "protocol" / "episodes.partial.csv")
    table, records = studies.evaluate(
        run.policies, run.make_env, c.trajectories, c.episodes, c.disturbance, c.bound, errors=errors,
        on_rows=partial, **run.common,
    )  # fmt: skip
    return _Protocol(table, records, errors, partial)


def _write_protocol(folder: Path, result: _Protocol, run: BenchmarkRun) -> dict[str, Any]:
    c = run.config
    written = _write_markdown(folder, _write_tables(folder, result.table, c.seed))
    report.plot_costs(result.table, folder / "costs", group="trajectory")
    result.partial.done()
    for trajectory in c.trajectories:
        paths = {  # episode 0 of each policy's first model: the same start and forces for all
            label: flown
            for (label, j, traj), record in result.records.items()
            if traj == trajectory and j == 0 and (flown := _positions(record)) is not None
        }
        by_label: dict[str, list[np.ndarray]] = {}
        for (label, _, traj), error in result.errors.items():
            if traj == trajectory:
                by_label.setdefault(label, []).append(error)
        if not (paths or by_label):
            continue  # the env reports no positions
        dt = _control_dt(run.make_env(trajectory, c.bound))
        if paths:
            title = f"{trajectory}: episode 0 (common to every policy)"
            report.plot_trajectory(paths, folder / f"trajectory_{trajectory}", dt=dt, title=title)
        if by_label:
            pooled = {label: np.concatenate(parts) for label, parts in by_label.items()}
            title = f"{trajectory}, +-{c.bound:g} N {c.disturbance}: median and 10-90 % band over episodes"
            report.plot_error_band(pooled, folder / f"error_{trajectory}", dt, title)
    if c.video_seconds > 0:
        _flight_videos(folder, run)
    return written


def _control_dt(env: gym.Env) -> float:
    dt = float(getattr(env.unwrapped, "control_dt", getattr(env.unwrapped, "dt", 1.0)))
    env.close()
    return dt


def _positions(record: EpisodeRecord) -> tuple[np.ndarray, np.ndarray] | None:
    """``(target, flown)`` positions from the recorded infos, or None when the env does not report them."""
    infos = record.infos
    for flown_key, target_key in (("position", "target_position"), ("pos", "target_pos")):
        if infos and flown_key in infos[0] and target_key in infos[0]:
            flown = np.array([np.asarray(i[flown_key], float)[:3] for i in infos])
            target = np.array([np.asarray(i[target_key], float)[:3] for i in infos])
            return target, flown
    return None


def _flight_videos(folder: Path, run: BenchmarkRun) -> None:
    """``flight_<trajectory>.gif``: every policy's first model on one episode, side by side, the same
    uniform forces for all (:mod:`sb3_robust.evaluation.video`)."""
    from sb3_robust.evaluation.video import CONTROL_HZ, fly, write_video

    c = run.config
    first = {label: models[0] for label, models in run.policies.items()}
    for trajectory in c.trajectories:
        if trajectory is None:
            continue
        frames = fly(
            first, c.env_id, trajectory, c.bound, max(1, round(c.video_seconds * CONTROL_HZ)), c.seed,
            every=6, env_kwargs={"render_size": (320, 240)},
        )  # fmt: skip
        write_video(frames, folder / f"flight_{trajectory}.gif", fps=CONTROL_HZ / 6)


# --- the studies beyond the paper ---------------------------------------------------------------------


def _run_nominal(run: BenchmarkRun) -> pd.DataFrame:
    c = run.config
    table, _ = studies.evaluate(
        run.policies, run.make_env, c.trajectories, c.episodes, "none", 0.0,
        columns={"disturbance": "none"}, record=(), **run.common,
    )  # fmt: skip
    return table


def _write_nominal(folder: Path, table: pd.DataFrame, run: BenchmarkRun) -> dict[str, Any]:
    written = _write_markdown(folder, _write_tables(folder, table, run.config.seed))
    report.plot_costs(table, folder / "costs", group="trajectory")
    return written


def _run_sweep(run: BenchmarkRun) -> pd.DataFrame:
    c = run.config
    return studies.magnitude_sweep(
        run.policies, run.make_env, c.sweep.bounds, trajectories=c.trajectories,
        n_episodes=c.episodes_of(c.sweep), disturbance=c.disturbance, **run.common,
    )  # fmt: skip


def _write_sweep(folder: Path, table: pd.DataFrame, run: BenchmarkRun) -> dict[str, Any]:
    written = _write_markdown(folder, _write_tables(folder, table, run.config.seed))
    summary = written["summary"]
    logy = bool((summary["mean"] > 0).all())
    report.plot_curve(summary, "bound", folder / "curve", xlabel="disturbance bound (N)", logy=logy)
    return written


def _run_attack(run: BenchmarkRun) -> pd.DataFrame:
    c = run.config
    attacked, random = studies.worst_case_study(
        run.policies, run.make_env, c.trajectories, c.bound, c.attack.steps,
        attack_kwargs={"eta": c.attack.eta}, n_episodes=c.episodes_of(c.attack), **run.common,
    )  # fmt: skip
    return pd.concat([random, attacked], ignore_index=True)


def _write_attack(folder: Path, table: pd.DataFrame, run: BenchmarkRun) -> dict[str, Any]:
    return write_attack_tables(folder, table, run.config.seed)


def write_attack_tables(folder: Path, table: pd.DataFrame, seed: int) -> dict[str, Any]:
    """An attack study's tables, Markdown and figure in ``folder``, from its episodes (``seed``: the CIs')."""
    written = _write_markdown(folder, _write_tables(folder, table, seed))
    by_attack = table.assign(policy=table["policy"] + " / " + table["attack"])
    title = "Total c_user per episode (uniform forces vs a fresh TD3 attacker, same bound)"
    report.plot_costs(by_attack, folder / "costs", group="trajectory", title=title)
    return written


def _run_mismatch(run: BenchmarkRun) -> pd.DataFrame:
    c = run.config
    return studies.mismatch_study(
        run.policies, run.make_env, c.mismatch.scales, c.mismatch.scales, c.mismatch.kwargs,
        trajectories=c.trajectories, n_episodes=c.episodes_of(c.mismatch), disturbance="none", bound=0.0,
        **run.common,
    )  # fmt: skip


def _write_mismatch(folder: Path, table: pd.DataFrame, run: BenchmarkRun) -> dict[str, Any]:
    written = _write_tables(folder, table, run.config.seed)
    summary = written["summary"]
    worst = studies.worst_of(summary, keys=[c for c in ("trajectory", "policy") if c in summary])
    report.write_table(worst, folder / "worst_case")
    written["markdown"] += "\n" + report.frame_markdown(worst) + "\n"
    for trajectory in dict.fromkeys(summary["trajectory"]):
        report.plot_mismatch(summary[summary["trajectory"] == trajectory], folder / f"mismatch_{trajectory}")
    return _write_markdown(folder, written)


@dataclass
class _L2:
    sweep: pd.DataFrame
    attack: pd.DataFrame
    dt: float


def l2_defaults(env_id: str) -> dict[str, Any]:
    """The env kwargs of ``env_id``'s equilibrium, from which the L2 gain is measured."""
    if env_id == "QuadTrack-v0":
        # Hover at the target with no start perturbation, long enough for every window.
        return {"trajectory": "hover", "reset_noise_scale": 0.0, "max_episode_steps": 100_000}
    return {}


def _run_l2(run: BenchmarkRun) -> _L2:
    c, l2 = run.config, run.config.l2
    kwargs = {**c.env_kwargs, **(l2_defaults(c.env_id) if l2.env_kwargs is None else l2.env_kwargs)}

    def make_env(bound: float, **observation: Any) -> gym.Env:  # make_env_for may stack or observe more
        return gym.make(c.env_id, disturbance="none", disturbance_bound=float(bound), **kwargs, **observation)

    amplitude = l2.amplitude or c.bound
    dt = l2.dt if l2.dt is not None else _control_dt(make_env(amplitude))
    sweep, attack = studies.l2_gain_study(
        run.policies, make_env, l2.frequencies, amplitude, dt, attack_steps=c.attack.steps,
        attack_eta=c.attack.eta,
        reset_options=l2.reset_options, seed=c.seed, progress=c.progress, **l2.sweep_kwargs,
    )  # fmt: skip
    return _L2(sweep, attack, dt)


def l2_summary(sweep: pd.DataFrame, attack: pd.DataFrame) -> pd.DataFrame:
    """Per model, the peak sinusoid gain and the attacker's gain over the runs that flew; crashes apart.

    A run that crashes reports its gain over the steps before the crash, which measures how soon the
    drone fell as much as how it attenuates: such runs are left out of the gains (NaN when none flew)
    and counted in ``sinusoid_crashes`` (frequencies of the sweep with a failed axis) and
    ``attack_crashed``.
    """
    keys = ["policy", "model"]
    failed = sweep["failed"].astype(bool)
    peak = (
        sweep.assign(flown_gain=sweep["gain"].where(~failed), crashed=failed)
        .groupby(keys, sort=False)
        .agg(peak_sinusoid_gain=("flown_gain", "max"), sinusoid_crashes=("crashed", "sum"))
        .reset_index()
    )
    if not attack.empty:
        crashed = attack["failed"].astype(bool)
        attack_rows = attack[keys].assign(
            attack_gain=attack["gain"].where(~crashed), attack_crashed=crashed, attack_steps=attack["steps"]
        )
        peak = peak.merge(attack_rows)
    return peak


def l2_gain_table(summary: pd.DataFrame, eta: float) -> pd.DataFrame:
    """Per policy (index), over the rows of :func:`l2_summary` (one per seed), the attacker's gain with
    the crashes counted apart: ``gain by seed`` (``crash`` for a crashed run), ``crashed``, ``gain of the
    flown runs``, ``mean gain, flown``, ``max gain, flown``, ``flown runs within eta = <eta>`` and ``every
    seed flies within eta = <eta>`` (the design's promise: every run flies, each gain at most eta)."""
    rows = {}
    for policy, group in summary.groupby("policy", sort=False):
        crashed = group["attack_crashed"].astype(bool)
        flown = group.loc[~crashed, "attack_gain"]
        gains = zip(group["attack_gain"], crashed, strict=True)
        rows[policy] = {
            "gain by seed": ", ".join("crash" if c else f"{g:.1f}" for g, c in gains),
            "crashed": f"{int(crashed.sum())} of {len(group)}",
            "gain of the flown runs": ", ".join(f"{g:.1f}" for g in flown) or "none flew",
            "mean gain, flown": f"{flown.mean():.1f}" if len(flown) else "",
            "max gain, flown": f"{flown.max():.1f}" if len(flown) else "",
            f"flown runs within eta = {eta:g}": f"{int((flown <= eta).sum())} of {len(flown)}",
            f"every seed flies within eta = {eta:g}": bool(len(flown) == len(group) and (flown <= eta).all()),
        }
    return pd.DataFrame.from_dict(rows, orient="index").rename_axis("policy")


def _write_l2(folder: Path, result: _L2, run: BenchmarkRun) -> dict[str, Any]:
    eta = run.config.l2.eta
    report.write_table(result.sweep, folder / "sweep")
    report.write_table(result.attack, folder / "attack")
    report.plot_gain(result.sweep, folder / "gain_vs_frequency", run.config.l2.frequencies, result.dt, eta)
    peak = l2_summary(result.sweep, result.attack)
    if eta is not None:  # a loop that meets the H-infinity design has every gain <= eta
        peak["eta"] = float(eta)
        peak["within_eta"] = (
            peak[[c for c in ("peak_sinusoid_gain", "attack_gain") if c in peak]].max(axis=1) <= eta
        )
    report.write_table(peak, folder / "summary")
    written = {"sweep": result.sweep, "attack": result.attack, "summary": peak}
    return _write_markdown(folder, {**written, "markdown": report.frame_markdown(peak) + "\n"})


STUDY_TABLE: dict[str, Study[Any]] = {
    "protocol": Study(_run_protocol, _write_protocol),
    "nominal": Study(_run_nominal, _write_nominal),
    "sweep": Study(_run_sweep, _write_sweep),
    "attack": Study(_run_attack, _write_attack),
    "mismatch": Study(_run_mismatch, _write_mismatch),
    "l2": Study(_run_l2, _write_l2),
}
