"""Deterministic result files, Markdown tables and figures.

The same episodes give byte-identical files: CSV floats are written with ``%.10g``, JSON with sorted
keys and the same rounding, nothing records a time or a path, and SVGs use a fixed ``svg.hashsalt``
and no ``Date`` metadata (PNGs carry no time stamp either).
"""

from __future__ import annotations

import json
import math
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt
import numpy as np
import pandas as pd
from tabulate import DataRow, TableFormat

from sb3_robust.common.atomic_files import atomic_write, write_text

__all__ = [
    "frame_markdown",
    "markdown_table",
    "percent",
    "plot_costs",
    "plot_curve",
    "plot_error_band",
    "plot_gain",
    "plot_mismatch",
    "plot_trajectory",
    "prune_for_shipping",
    "save_figure",
    "to_markdown",
    "write_json",
    "write_table",
]

FLOAT_FORMAT = "%.10g"


def _clean(value: Any) -> Any:
    if isinstance(value, dict):
        return {str(k): _clean(v) for k, v in value.items()}
    if isinstance(value, list | tuple):
        return [_clean(v) for v in value]
    if isinstance(value, np.generic):
        value = value.item()
    if isinstance(value, float):
        return None if not math.isfinite(value) else float(FLOAT_FORMAT % value)
    if isinstance(value, np.ndarray):
        return _clean(value.tolist())
    return value


def write_json(obj: Any, path: str | Path) -> Path:
    """Write ``obj`` as JSON with sorted keys and ``%.10g`` floats (NaN as null)."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    # whole or absent (a temporary file renamed into place): a full disk leaves no truncated table
    write_text(path, json.dumps(_clean(obj), sort_keys=True, indent=1) + "\n")
    return path


def write_table(table: pd.DataFrame, stem: str | Path) -> tuple[Path, Path]:
    """Write ``stem.csv`` and ``stem.json`` (a list of row records) deterministically."""
    stem = Path(stem)
    stem.parent.mkdir(parents=True, exist_ok=True)
    csv_path, json_path = stem.with_suffix(".csv"), stem.with_suffix(".json")
    with atomic_write(csv_path, "w", encoding="utf-8", newline="") as handle:
        table.to_csv(handle, index=False, float_format=FLOAT_FORMAT, lineterminator="\n")
    write_json(table.to_dict(orient="records"), json_path)
    return csv_path, json_path


def prune_for_shipping(folder: str | Path) -> None:
    """Remove the benchmark outputs that repeat others, before a folder is committed.

    :func:`write_table` writes each table as CSV and JSON, and :func:`save_figure` each figure as PNG and
    SVG: the large per-episode JSON and the SVGs go, the CSVs and PNGs (what the docs show) stay.
    """
    for duplicate in [*Path(folder).rglob("episodes.json"), *Path(folder).rglob("*.svg")]:
        duplicate.unlink()


def percent(rate: float, decimals: int = 1, unit: str = "%") -> str:
    """``rate`` (a fraction) in percent, to ``decimals`` digits or as many more as keep it honest.

    A rate that is not 0 never reads as 0, nor one that is not 1 as 100: 1 failure in 2500 episodes is
    ``0.04%``, not ``0.0%``; 2499 in 2500 is ``99.96%``, not ``100.0%``.
    """
    if not np.isfinite(rate):
        return "nan"
    value = 100 * float(rate)
    for gap in (value, 100 - value):
        if 0 < gap < 100:  # the first significant digit of the gap to 0 (or to 100) must show
            decimals = max(decimals, -math.floor(math.log10(gap)))
    return f"{value:.{decimals}f}{unit}"


def _fmt(x: float, digits: int = 4) -> str:
    return "nan" if not np.isfinite(x) else f"{x:.{digits}g}"


#: GitHub-flavoured Markdown without column padding: one changed cell changes one line of a generated page,
#: so a diff of two runs shows the numbers that moved and nothing else
COMPACT_PIPE = TableFormat(
    lineabove=None,
    linebelowheader=lambda widths, _aligns: "|" + "---|" * len(widths),
    linebetweenrows=None,
    linebelow=None,
    headerrow=DataRow("|", "|", "|"),
    datarow=DataRow("|", "|", "|"),
    padding=1,
    with_header_hide=None,
)


def to_markdown(table: pd.DataFrame) -> str:
    """``table`` as a Markdown table (``DataFrame.to_markdown``), its cells written as ``str`` gives them.

    The caller formats the numbers; nothing is re-parsed, aligned or padded.
    """
    cells = table.astype(object).map(str)
    text = cells.to_markdown(
        index=False, tablefmt=COMPACT_PIPE, disable_numparse=True, stralign=None, numalign=None
    )
    return text + "\n"


def markdown_table(summary: pd.DataFrame, by: Sequence[str] | None = None) -> str:
    """A Markdown table: the condition columns, then mean ± std, the 95 % CI, the median and failures."""
    cols = list(by) if by is not None else [c for c in summary.columns if c not in _SUMMARY_METRICS]
    table = summary[cols].astype(object).map(str)
    table["episodes"] = summary["n_episodes"].astype(int).astype(str)
    table["mean ± std"] = [
        f"{_fmt(m)} ± {_fmt(s)}" for m, s in zip(summary["mean"], summary["std"], strict=True)
    ]
    table["95 % CI of mean"] = [
        f"[{_fmt(lo)}, {_fmt(hi)}]" for lo, hi in zip(summary["ci_low"], summary["ci_high"], strict=True)
    ]
    table["median"] = summary["median"].map(_fmt)
    table["failure rate"] = summary["failure_rate"].map(lambda r: percent(r, unit=" %"))
    return to_markdown(table)


def frame_markdown(table: pd.DataFrame, digits: int = 4) -> str:
    """Any table as Markdown (floats to ``digits`` significant digits)."""
    return to_markdown(
        table.astype(object).map(lambda v: _fmt(v, digits) if isinstance(v, float) else str(v))
    )


_SUMMARY_METRICS = ("n_models", "n_episodes", "mean", "std", "median", "ci_low", "ci_high", "failure_rate")


def save_figure(fig: plt.Figure, stem: str | Path, formats: Sequence[str] = ("png", "svg")) -> list[Path]:
    """Save ``fig`` as ``stem.png`` and ``stem.svg``, both byte-reproducible, and close it."""
    stem = Path(stem)
    stem.parent.mkdir(parents=True, exist_ok=True)
    paths = []
    with plt.rc_context({"svg.hashsalt": "sb3-robust", "svg.fonttype": "path"}):
        for fmt in formats:
            path = stem.with_suffix("." + fmt)
            metadata = {"Date": None} if fmt in ("svg", "pdf") else {"Software": None}
            with atomic_write(path, "wb") as handle:  # the format is given: the temporary name has none
                fig.savefig(handle, format=fmt, metadata=metadata, dpi=120)
            paths.append(path)
    plt.close(fig)
    return paths


def plot_costs(
    episodes: pd.DataFrame,
    stem: str | Path,
    group: str = "trajectory",
    title: str = "Total c_user per episode",
) -> list[Path]:
    """Box plots of the per-episode cost, one panel per ``group`` value, one box per policy.

    The box spans the quartiles, the line is the median, whiskers reach 1.5 IQR; the dot and error bar
    are the mean ± one standard deviation (the paper's cost figure).
    """
    groups = list(dict.fromkeys(episodes[group])) if group in episodes else [None]
    policies = list(dict.fromkeys(episodes["policy"]))
    fig, axes = plt.subplots(
        1, len(groups), figsize=(3.2 + 1.2 * len(policies) * len(groups), 3.6), squeeze=False
    )
    for ax, value in zip(axes[0], groups, strict=True):
        sub = episodes if value is None else episodes[episodes[group] == value]
        data = [sub.loc[sub["policy"] == p, "cost"].to_numpy() for p in policies]
        positions = np.arange(1, len(policies) + 1)
        ax.boxplot(data, positions=positions, widths=0.5, showfliers=True, flierprops={"markersize": 2})
        means = [np.mean(d) if len(d) else np.nan for d in data]
        stds = [np.std(d, ddof=1) if len(d) > 1 else 0.0 for d in data]
        ax.errorbar(positions + 0.3, means, yerr=stds, fmt="o", color="C3", capsize=3, label="mean ± std")
        ax.set_xticks(positions, policies, rotation=20)
        ax.set_title(str(value) if value is not None else "")
        ax.set_ylabel("total c_user")
        ax.grid(axis="y", alpha=0.3)
    axes[0][0].legend(loc="upper left", fontsize=7)
    fig.suptitle(title)
    fig.tight_layout()
    return save_figure(fig, stem)


def plot_error_band(
    errors: dict[str, np.ndarray], stem: str | Path, dt: float = 1.0, title: str = ""
) -> list[Path]:
    """The position error against time: per policy, the median over episodes and its 10-90 % band.

    :param errors: ``{policy: (episodes, steps)}`` of ``||e_p||`` (m), NaN once an episode has ended;
        each step's statistics use the episodes still flying.
    """
    fig, ax = plt.subplots(figsize=(7.0, 3.4))
    for label, error in errors.items():
        error = np.asarray(error, dtype=np.float64)
        flying = ~np.isnan(error).all(axis=0)
        t = np.arange(error.shape[1])[flying] * dt
        with np.errstate(all="ignore"):
            low, median, high = np.nanpercentile(error[:, flying], [10, 50, 90], axis=0)
        (line,) = ax.plot(t, median, label=f"{label} ({error.shape[0]} episodes)")
        ax.fill_between(t, low, high, color=line.get_color(), alpha=0.2)
    ax.set_xlabel("time (s)" if dt != 1.0 else "step")
    ax.set_ylabel("position error ||e_p|| (m)")
    ax.set_title(title or "median and 10-90 % band over episodes")
    ax.grid(alpha=0.3)
    ax.legend(fontsize=7)
    fig.tight_layout()
    return save_figure(fig, stem)


def plot_curve(
    summary: pd.DataFrame,
    x: str,
    stem: str | Path,
    xlabel: str | None = None,
    panel: str | None = "trajectory",
    failure: bool = True,
    logy: bool = False,
) -> list[Path]:
    """Mean cost (with its bootstrap CI band) and failure rate against ``x``, one line per policy."""
    panels = list(dict.fromkeys(summary[panel])) if panel and panel in summary else [None]
    rows = 2 if failure else 1
    fig, axes = plt.subplots(rows, len(panels), figsize=(4.2 * len(panels), 3.0 * rows), squeeze=False)
    for j, value in enumerate(panels):
        sub = summary if value is None else summary[summary[panel] == value]
        for policy in dict.fromkeys(sub["policy"]):
            s = sub[sub["policy"] == policy].sort_values(x)
            (line,) = axes[0][j].plot(s[x], s["mean"], marker="o", ms=3, label=str(policy))
            axes[0][j].fill_between(s[x], s["ci_low"], s["ci_high"], color=line.get_color(), alpha=0.2)
            if failure:
                axes[1][j].plot(s[x], 100 * s["failure_rate"], marker="o", ms=3, color=line.get_color())
        axes[0][j].set_ylabel("mean total c_user")
        axes[0][j].set_title(str(value) if value is not None else "")
        if logy:
            axes[0][j].set_yscale("log")
        if failure:
            axes[1][j].set_ylabel("failure rate (%)")
        axes[-1][j].set_xlabel(xlabel or x)
        for ax in axes[:, j]:
            ax.grid(alpha=0.3)
    axes[0][0].legend(fontsize=7)
    fig.tight_layout()
    return save_figure(fig, stem)


def plot_mismatch(summary: pd.DataFrame, stem: str | Path) -> list[Path]:
    """Mean cost over the (mass scale, K_F scale) grid: one heat map per policy, for one trajectory."""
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
    return save_figure(fig, stem)


def plot_gain(
    sweep: pd.DataFrame,
    stem: str | Path,
    frequencies: Sequence[float],
    dt: float = 1.0,
    eta: float | None = None,
) -> list[Path]:
    """The empirical L2 gain against frequency, one line per policy (the mean over its models).

    :param frequencies: the swept frequencies; the smallest positive one sets the linear part of the
        symmetric-log axis, so that 0 Hz is drawn.
    :param eta: drawn as a horizontal line, the bound an H-infinity design promises.
    """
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
    return save_figure(fig, stem)


def plot_trajectory(
    paths: dict[str, tuple[np.ndarray, np.ndarray]], stem: str | Path, dt: float = 1.0, title: str = ""
) -> list[Path]:
    """Target against flown path, in 3-D and per axis.

    :param paths: ``{policy: (target (T, 3), flown (T, 3))}`` in metres, one episode each.
    :param dt: control period in seconds (the time axis of the per-axis panels).
    """
    fig = plt.figure(figsize=(13, 4.2))
    grid = fig.add_gridspec(1, 4, width_ratios=[1.5, 1, 1, 1])
    ax3d = fig.add_subplot(grid[0], projection="3d")
    axes = [fig.add_subplot(grid[k + 1]) for k in range(3)]
    first = next(iter(paths.values()))[0]
    ax3d.plot(*first.T, "k--", lw=1.2, label="target")
    for j, ax in enumerate(axes):
        ax.plot(np.arange(len(first)) * dt, first[:, j], "k--", lw=1.2, label="target")
    for name, (_, flown) in paths.items():
        ax3d.plot(*flown.T, lw=1, label=name)
        for j, ax in enumerate(axes):
            ax.plot(np.arange(len(flown)) * dt, flown[:, j], lw=1, label=name)
    ax3d.set_xlabel("x (m)")
    ax3d.set_ylabel("y (m)")
    ax3d.set_zlabel("z (m)")
    for j, ax in enumerate(axes):
        ax.set_xlabel("time (s)")
        ax.set_ylabel(f"{'xyz'[j]} (m)")
        ax.grid(alpha=0.3)
    axes[-1].legend(fontsize=7)
    fig.suptitle(title)
    fig.tight_layout()
    return save_figure(fig, stem)
