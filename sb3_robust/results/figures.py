"""The page's figures, drawn from :class:`~sb3_robust.results.compute.Results` into one folder.

:func:`draw` empties the folder's PNGs first (a figure that is no longer drawn must not linger), then
draws or copies each figure and returns them by key; the sections link to them by that key.
"""

from __future__ import annotations

import shutil
from pathlib import Path

import matplotlib.pyplot as plt
import numpy as np
import pandas as pd

from sb3_robust.evaluation.curves import plot_learning_curves
from sb3_robust.reproduce import ALGORITHMS, CONDITIONS
from sb3_robust.results.compute import FORCES, NOMINAL, TRAJECTORIES, Results, Robustness, name

__all__ = ["copy_robustness_figures", "draw", "plot_distributions", "plot_seeds"]


def _save(fig, stem: Path) -> Path:
    fig.tight_layout()
    path = stem.with_suffix(".png")
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path


def plot_distributions(episodes: pd.DataFrame, stem: Path) -> Path:
    """Box plots of the episode cost per algorithm, under +-0.2 N and nominal, both trajectories."""
    fig, axes = plt.subplots(2, 2, figsize=(11, 7), squeeze=False)
    panels = [(condition, t) for condition in CONDITIONS.values() for t in TRAJECTORIES]
    for ax, (condition, trajectory) in zip(axes.ravel(), panels, strict=True):
        frame = episodes[episodes["condition"] == condition]
        if frame.empty:
            ax.set_visible(False)
            continue
        frame = frame[frame["trajectory"] == trajectory]
        algos = [a for a in ALGORITHMS if a in set(frame["algo"])]
        ax.boxplot([frame.loc[frame["algo"] == a, "cost"] for a in algos], showfliers=True)
        ax.set_xticks(range(1, len(algos) + 1), [name(a) for a in algos])
        ax.set_yscale("log")
        ax.set_ylabel("episode cost")
        ax.set_title(f"{trajectory}, {condition} (all seeds' episodes)")
        ax.grid(True, which="both", alpha=0.3)
    return _save(fig, stem)


def plot_seeds(per_seed: pd.DataFrame, summary: pd.DataFrame, stem: Path) -> Path:
    """Each seed's mean cost (dots) and the mean over seeds with its bootstrap interval (bar)."""
    fig, axes = plt.subplots(2, 2, figsize=(11, 7), squeeze=False)
    panels = [(c, t) for c in (FORCES, NOMINAL) for t in TRAJECTORIES]
    for ax, (condition, trajectory) in zip(axes.ravel(), panels, strict=True):
        g = per_seed[(per_seed["condition"] == condition) & (per_seed["trajectory"] == trajectory)]
        here = summary[(summary["condition"] == condition) & (summary["trajectory"] == trajectory)]
        algos = [a for a in ALGORITHMS if a in set(g["algo"])]
        for k, algo in enumerate(algos):
            values = g.loc[g["algo"] == algo, "mean"]
            ax.scatter(np.full(len(values), k), values, color="grey", s=14, zorder=2)
            s = here[here["algo"] == algo].iloc[0]
            if not np.isnan(s["ci_low"]):
                ax.errorbar(
                    k + 0.15,
                    s["mean_over_seeds"],
                    fmt="o",
                    color="C0",
                    capsize=4,
                    zorder=3,
                    yerr=[[s["mean_over_seeds"] - s["ci_low"]], [s["ci_high"] - s["mean_over_seeds"]]],
                )
        ax.set_xticks(range(len(algos)), [name(a) for a in algos])
        ax.set_ylabel("mean episode cost of a seed")
        ax.set_title(f"{trajectory}, {condition}")
        ax.grid(True, alpha=0.3)
    return _save(fig, stem)


def copy_robustness_figures(studies: Robustness | None, folder: Path) -> dict[str, Path]:
    """Each robustness study's PNGs, copied as ``robustness_<study>_<name>.png``; keyed ``<study>/<name>``."""
    copied: dict[str, Path] = {}
    for study, pngs in (studies.figures if studies is not None else {}).items():
        for png in pngs:
            copied[f"{study}/{png.stem}"] = Path(
                shutil.copyfile(png, folder / f"robustness_{study}_{png.stem}.png")
            )
    return copied


def draw(results: Results, folder: Path) -> dict[str, Path]:
    """Every figure of the page into ``folder``, by key (``costs``, ``seeds``, ``curves``, copies)."""
    folder.mkdir(parents=True, exist_ok=True)
    for old in folder.glob("*.png"):
        old.unlink()
    if results.per_seed.empty:
        return {}
    drawn: dict[str, Path] = {}
    if not results.episodes.empty:
        drawn["costs"] = plot_distributions(results.episodes, folder / "costs")
    drawn["seeds"] = plot_seeds(results.per_seed, results.seeds, folder / "seeds")
    if not results.curves.empty:
        references = results.curve_references or None
        drawn["curves"] = plot_learning_curves(results.curves, folder / "curves", references=references)[0]
    drawn.update(copy_robustness_figures(results.robustness, folder))
    return drawn
