r"""``python -m sb3_robust.results`` (``make results``): the results page from the stored runs, no training.

It reads what exists and writes ``docs/guide/results.md`` and its figures under ``docs/_static/results/``:

* the shipped models, ``trained_agents/<algo>/QuadTrack-v0_<seed>/benchmark/{protocol,nominal}/`` (the
  models a user has, so they come first);
* the trials of the ``make reproduce`` study (:mod:`sb3_robust.reproduce`), for the (algorithm, seed) pairs
  not shipped: each complete trial's user attributes hold its benchmark numbers, per condition and
  trajectory, and its run folder.

Per algorithm, condition and trajectory it reports the pooled mean and std of the episode cost, the
failure rate and the distribution over episodes (the paper's figure); across seeds, the mean of the
per-seed means with a 95 % percentile-bootstrap interval over seeds (seeds are the unit of replication);
RDDPG minus each baseline, with the bootstrap interval of the difference and Welch's t-test over seeds;
the paper's two claims as verdicts (:func:`claim_verdict`); the learning curves against training wall
time; and the robustness studies' figures where the benchmark wrote them.
"""

from __future__ import annotations

import argparse
import shutil
import subprocess
import sys
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd
import scipy.stats

from sb3_robust.evaluation.stats import bootstrap_ci
from sb3_robust.reproduce import ALGORITHMS, CONDITIONS, ENV, SEEDS, STUDY_NAME, summary_records

__all__ = [
    "PAPER_BASELINES",
    "across_seeds",
    "claim_verdict",
    "differences",
    "load_per_seed",
    "main",
    "pooled",
    "write_page",
]

FORCES, NOMINAL = CONDITIONS["protocol"], CONDITIONS["nominal"]
TRAJECTORIES = ("traj1", "traj2")
#: the baselines of the paper's claims (TD3-DR is this project's addition, RDPG the paper's second method)
PAPER_BASELINES = ("td3", "rarl", "prmdp", "nrmdp")
REFERENCE = "rddpg"
NAMES = {
    "td3": "TD3",
    "td3_dr": "TD3-DR",
    "rarl": "RARL",
    "prmdp": "PR-MDP",
    "nrmdp": "NR-MDP",
    "rddpg": "RDDPG",
    "rdpg": "RDPG",
}
ROBUSTNESS_STUDIES = {
    "sweep": "the force bound swept from 0 to 0.4 N",
    "attack": "a fresh attacker trained against each frozen policy",
    "l2": "the empirical L2 gain against frequency",
    "mismatch": "the mass and K_F mismatch",
}
#: the bar of the learning-to-fly issue, which the grid's recipe met before the grid started
BAR = (
    "the learning-to-fly bar (0 % failures, and at most 2x the controller's cost under +-0.2 N, for TD3 "
    "and RDDPG over 3 seeds; see {doc}`learning_to_fly`)"
)


def _name(algo: str) -> str:
    return NAMES.get(algo, algo)


# ---------------------------------------------------------------------------------------------------
# Loading: one row per (algorithm, seed, condition, trajectory)
# ---------------------------------------------------------------------------------------------------


def _study_trials(storage: str, study_name: str) -> list[Any]:
    import optuna

    from sb3_robust.zoo.study import make_storage

    if not storage.endswith(".log") or Path(storage).is_file():
        try:
            return optuna.load_study(study_name=study_name, storage=make_storage(storage)).get_trials()
        except KeyError:  # no such study in the storage
            return []
    return []


def full_budget(attrs: dict[str, Any]) -> bool:
    """A trial run with the yml's own budget and the paper's 500 evaluation episodes."""
    return attrs.get("n_timesteps") is None and int(attrs.get("episodes", 0)) >= 500


def load_per_seed(trials: Sequence[Any], shipped: Path | None) -> tuple[pd.DataFrame, pd.DataFrame]:
    """The per-seed table (the shipped models first, full-budget study trials for the rest) and the trials.

    A shipped model is the one a user has: where the study also trained its (algorithm, seed), the page
    keeps the shipped model's numbers, so that they are the repository's models' own.
    """
    from optuna.trial import TrialState

    rows, listing, have = [], [], set()
    if shipped is not None and shipped.is_dir():
        for run in sorted(shipped.glob(f"*/{ENV}_*")):
            algo, seed = run.parent.name, int(run.name.rsplit("_", 1)[1])
            if (algo, seed) in have or not (run / "benchmark" / "nominal" / "summary.csv").is_file():
                continue
            have.add((algo, seed))
            for record in summary_records(run / "benchmark"):
                rows.append(
                    {
                        "algo": algo,
                        "seed": seed,
                        **record,
                        "source": "shipped",
                        "run": str(run),
                        "train_wall_s": np.nan,
                    }
                )
    for t in trials:
        algo, seed = t.params.get("algo"), t.params.get("seed")
        attrs = t.user_attrs
        full = full_budget(attrs) if t.state == TrialState.COMPLETE else False
        listing.append(
            {
                "trial": t.number,
                "state": t.state.name,
                "algo": algo,
                "seed": seed,
                "full_budget": full,
                "train_min": (attrs.get("train_wall_s") or np.nan) / 60,
                "eval_min": (attrs.get("eval_wall_s") or np.nan) / 60,
                "reused": bool(attrs.get("reused", False)),
                "run": attrs.get("run", ""),
            }
        )
        if not full or (algo, seed) in have:
            continue
        have.add((algo, seed))
        for record in attrs["summary"]:
            rows.append(
                {
                    "algo": algo,
                    "seed": int(seed),
                    **record,
                    "source": "study",
                    "run": attrs["run"],
                    "train_wall_s": attrs.get("train_wall_s"),
                }
            )
    columns = [
        "algo",
        "seed",
        "condition",
        "trajectory",
        "mean",
        "std",
        "median",
        "failure_rate",
        "n_episodes",
        "source",
        "run",
        "train_wall_s",
    ]
    return pd.DataFrame(rows, columns=columns), pd.DataFrame(listing)


# ---------------------------------------------------------------------------------------------------
# Statistics
# ---------------------------------------------------------------------------------------------------

KEYS = ["algo", "condition", "trajectory"]


def _ordered(frame: pd.DataFrame) -> pd.DataFrame:
    order = {a: k for k, a in enumerate(ALGORITHMS)}
    return frame.sort_values(
        ["condition", "trajectory", "algo"], key=lambda c: c.map(order) if c.name == "algo" else c
    ).reset_index(drop=True)


def pooled(per_seed: pd.DataFrame) -> pd.DataFrame:
    """Over all episodes of all seeds: mean, std (from the per-seed means and stds) and failure rate."""
    rows = []
    for key, g in per_seed.groupby(KEYS):
        n, m, s = (g[c].to_numpy(dtype=np.float64) for c in ("n_episodes", "mean", "std"))
        total = n.sum()
        mean = float((n * m).sum() / total)
        within = ((n - 1) * s**2).sum() + (n * (m - mean) ** 2).sum()
        rows.append(
            {
                **dict(zip(KEYS, key, strict=True)),
                "seeds": len(g),
                "episodes": int(total),
                "mean": mean,
                "std": float(np.sqrt(within / (total - 1))) if total > 1 else 0.0,
                "failure_rate": float((n * g["failure_rate"].to_numpy()).sum() / total),
            }
        )
    return _ordered(pd.DataFrame(rows))


def across_seeds(per_seed: pd.DataFrame, metric: str = "mean") -> pd.DataFrame:
    """The mean over seeds of each seed's ``metric``, with its 95 % bootstrap interval over seeds."""
    rows = []
    for key, g in per_seed.groupby(KEYS):
        values = g[metric].to_numpy(dtype=np.float64)
        low, high = bootstrap_ci(values) if len(values) > 1 else (np.nan, np.nan)
        rows.append(
            {
                **dict(zip(KEYS, key, strict=True)),
                "seeds": len(values),
                "mean_over_seeds": values.mean(),
                "std_over_seeds": values.std(ddof=1) if len(values) > 1 else np.nan,
                "ci_low": low,
                "ci_high": high,
            }
        )
    return _ordered(pd.DataFrame(rows))


def difference_ci(
    a: np.ndarray, b: np.ndarray, seed: int = 0, n_resamples: int = 10_000
) -> tuple[float, float]:
    """95 % percentile-bootstrap interval of ``mean(a) - mean(b)``, each resampled over its own seeds."""
    if len(a) < 2 or len(b) < 2:
        return np.nan, np.nan
    rng = np.random.default_rng(seed)
    diff = rng.choice(a, (n_resamples, len(a))).mean(axis=1) - rng.choice(b, (n_resamples, len(b))).mean(
        axis=1
    )
    low, high = np.percentile(diff, [2.5, 97.5])
    return float(low), float(high)


def differences(per_seed: pd.DataFrame, metric: str = "mean", reference: str = REFERENCE) -> pd.DataFrame:
    """``reference`` minus each other algorithm, over seeds of ``metric``: difference, CI and Welch p."""
    rows = []
    for (condition, trajectory), g in per_seed.groupby(["condition", "trajectory"]):
        ref = g.loc[g["algo"] == reference, metric].to_numpy(dtype=np.float64)
        if len(ref) == 0:
            continue
        for algo in [a for a in ALGORITHMS if a != reference and a in set(g["algo"])]:
            other = g.loc[g["algo"] == algo, metric].to_numpy(dtype=np.float64)
            low, high = difference_ci(ref, other)
            p_value = np.nan
            if len(ref) > 1 and len(other) > 1 and (np.ptp(ref) > 0 or np.ptp(other) > 0):
                p_value = float(scipy.stats.ttest_ind(ref, other, equal_var=False).pvalue)
            rows.append(
                {
                    "condition": condition,
                    "trajectory": trajectory,
                    "baseline": algo,
                    "metric": metric,
                    "reference": ref.mean(),
                    "other": other.mean(),
                    "difference": ref.mean() - other.mean(),
                    "ci_low": low,
                    "ci_high": high,
                    "welch_p": p_value,
                    "seeds": (len(ref), len(other)),
                }
            )
    return _ordered(pd.DataFrame(rows).rename(columns={"baseline": "algo"})).rename(
        columns={"algo": "baseline"}
    )


def claim_verdict(diffs: pd.DataFrame, baselines: Sequence[str] = PAPER_BASELINES) -> tuple[str, str]:
    """``(verdict, numbers)`` of "RDDPG has the lowest <metric> on both trajectories under +-0.2 N".

    On each trajectory and against each baseline, the 95 % bootstrap interval over seeds of RDDPG minus
    the baseline decides: *not reproduced* as soon as one interval lies above zero (a baseline is lower);
    *reproduced* when every interval lies below zero, for every baseline on both trajectories;
    *inconclusive* otherwise (an interval contains zero, a baseline is missing, or fewer than 2 seeds).
    """
    rows = diffs[diffs["condition"] == FORCES] if len(diffs) else diffs
    if len(rows) == 0:
        return "inconclusive", f"no {_name(REFERENCE)} results under +-0.2 N"
    parts, missing, above, all_below = [], [], False, True
    for trajectory in TRAJECTORIES:
        for algo in baselines:
            row = rows[(rows["trajectory"] == trajectory) & (rows["baseline"] == algo)]
            if len(row) == 0:
                if _name(algo) not in missing:
                    missing.append(_name(algo))
                all_below = False
                continue
            r = row.iloc[0]
            above = above or bool(r["ci_low"] > 0)
            all_below = all_below and bool(r["ci_high"] < 0)
            ci = (
                "no CI (fewer than 2 seeds)"
                if np.isnan(r["ci_low"])
                else f"[{r['ci_low']:+.1f}, {r['ci_high']:+.1f}]"
            )
            parts.append(
                f"{trajectory}: {_name(REFERENCE)} {r['reference']:.1f} vs {_name(algo)} {r['other']:.1f}, "
                f"difference {r['difference']:+.1f} {ci}"
            )
    if missing:
        parts.append("missing: " + ", ".join(missing))
    verdict = "not reproduced" if above else "reproduced" if all_below else "inconclusive"
    return verdict, "; ".join(parts)


# ---------------------------------------------------------------------------------------------------
# Figures
# ---------------------------------------------------------------------------------------------------


def _episodes(per_seed: pd.DataFrame, folder: str) -> pd.DataFrame:
    frames = []
    for (algo, seed, run), _ in per_seed.groupby(["algo", "seed", "run"]):
        path = Path(run) / "benchmark" / folder / "episodes.csv"
        if path.is_file():
            frame = pd.read_csv(path)
            frames.append(frame.assign(algo=algo, seed=seed))
    return pd.concat(frames, ignore_index=True) if frames else pd.DataFrame()


def plot_distributions(per_seed: pd.DataFrame, stem: Path) -> Path | None:
    """Box plots of the episode cost per algorithm, under +-0.2 N and nominal, both trajectories."""
    import matplotlib.pyplot as plt

    panels = [(folder, condition, t) for folder, condition in CONDITIONS.items() for t in TRAJECTORIES]
    data = {folder: _episodes(per_seed, folder) for folder in CONDITIONS}
    if all(frame.empty for frame in data.values()):
        return None
    fig, axes = plt.subplots(2, 2, figsize=(11, 7), squeeze=False)
    for ax, (folder, condition, trajectory) in zip(axes.ravel(), panels, strict=True):
        frame = data[folder]
        if frame.empty:
            ax.set_visible(False)
            continue
        frame = frame[frame["trajectory"] == trajectory]
        algos = [a for a in ALGORITHMS if a in set(frame["algo"])]
        ax.boxplot([frame.loc[frame["algo"] == a, "cost"] for a in algos], showfliers=True)
        ax.set_xticks(range(1, len(algos) + 1), [_name(a) for a in algos])
        ax.set_yscale("log")
        ax.set_ylabel("episode cost")
        ax.set_title(f"{trajectory}, {condition} (all seeds' episodes)")
        ax.grid(True, which="both", alpha=0.3)
    fig.tight_layout()
    path = stem.with_suffix(".png")
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path


def plot_seeds(per_seed: pd.DataFrame, stem: Path) -> Path:
    """Each seed's mean cost (dots) and the mean over seeds with its bootstrap interval (bar)."""
    import matplotlib.pyplot as plt

    summary = across_seeds(per_seed)
    fig, axes = plt.subplots(2, 2, figsize=(11, 7), squeeze=False)
    panels = [(c, t) for c in (FORCES, NOMINAL) for t in TRAJECTORIES]
    for ax, (condition, trajectory) in zip(axes.ravel(), panels, strict=True):
        g = per_seed[(per_seed["condition"] == condition) & (per_seed["trajectory"] == trajectory)]
        algos = [a for a in ALGORITHMS if a in set(g["algo"])]
        for k, algo in enumerate(algos):
            values = g.loc[g["algo"] == algo, "mean"]
            ax.scatter(np.full(len(values), k), values, color="grey", s=14, zorder=2)
            s = summary[
                (summary["algo"] == algo)
                & (summary["condition"] == condition)
                & (summary["trajectory"] == trajectory)
            ].iloc[0]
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
        ax.set_xticks(range(len(algos)), [_name(a) for a in algos])
        ax.set_ylabel("mean episode cost of a seed")
        ax.set_title(f"{trajectory}, {condition}")
        ax.grid(True, alpha=0.3)
    fig.tight_layout()
    path = stem.with_suffix(".png")
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path


def learning_curves(per_seed: pd.DataFrame) -> pd.DataFrame:
    """Every selected run's ``evaluations.csv``, with its algorithm and seed."""
    frames = []
    for (algo, seed, run), _ in per_seed.groupby(["algo", "seed", "run"]):
        path = Path(run) / "evaluations.csv"
        if path.is_file():
            frames.append(pd.read_csv(path).assign(algo=algo, seed=seed))
    return pd.concat(frames, ignore_index=True) if frames else pd.DataFrame()


def time_to_policy(curves: pd.DataFrame) -> pd.DataFrame:
    """Per algorithm: training minutes, and the best in-training cost under +-0.2 N and when it came."""
    forces = (
        curves[curves["bound"] > 0]
        .groupby(["algo", "seed", "steps"], as_index=False)
        .agg(cost=("mean_cost", "mean"), seconds=("seconds", "max"))
    )
    rows = []
    for (algo, seed), g in forces.groupby(["algo", "seed"]):
        best = g.loc[g["cost"].idxmin()]
        rows.append(
            {
                "algo": algo,
                "seed": seed,
                "train_min": g["seconds"].max() / 60,
                "best_cost": best["cost"],
                "best_min": best["seconds"] / 60,
                "best_steps": best["steps"],
            }
        )
    per_run = pd.DataFrame(rows)
    table = per_run.groupby("algo").agg(
        seeds=("seed", "count"),
        train_min=("train_min", "median"),
        best_cost=("best_cost", "median"),
        best_min=("best_min", "median"),
        best_steps=("best_steps", "median"),
    )
    return table.reindex([a for a in ALGORITHMS if a in table.index])


def controller_reference(folder: Path | None) -> dict[tuple[str, str], float]:
    """The controller's mean cost per (condition, trajectory), from a benchmark output folder."""
    if folder is None or not (folder / "nominal" / "summary.csv").is_file():
        return {}
    return {(r["condition"], r["trajectory"]): r["mean"] for r in summary_records(folder)}


# ---------------------------------------------------------------------------------------------------
# The page
# ---------------------------------------------------------------------------------------------------


def _f(value: float, digits: int = 1) -> str:
    return "n/a" if value is None or np.isnan(value) else f"{value:.{digits}f}"


def _ci(low: float, high: float, sign: str = "") -> str:
    return "n/a (fewer than 2 seeds)" if np.isnan(low) else f"[{low:{sign}.1f}, {high:{sign}.1f}]"


def _table(header: str, rows: Sequence[Sequence[Any]]) -> str:
    """A Markdown table; ``header`` is its column names joined by ``" | "``."""
    lines = [f"| {header} |", "|" + "---|" * len(header.split(" | "))]
    lines += ["| " + " | ".join(str(c) for c in row) + " |" for row in rows]
    return "\n".join(lines) + "\n"


def status(per_seed: pd.DataFrame, trials: pd.DataFrame) -> tuple[bool, str]:
    """Whether the full grid (every algorithm, seeds 1-5, full budget) is in, and what the page shows."""
    pairs = {(a, int(s)) for a, s in per_seed[["algo", "seed"]].to_numpy()}
    complete = all((a, s) in pairs for a in ALGORITHMS for s in SEEDS)
    shown = []
    for algo in ALGORITHMS:
        g = per_seed[per_seed["algo"] == algo].drop_duplicates("seed")
        if len(g):
            by_source = g.groupby("source")["seed"].apply(lambda s: ", ".join(map(str, sorted(s))))
            shown.append(
                f"{_name(algo)}: " + "; ".join(f"{src} seeds {seeds}" for src, seeds in by_source.items())
            )
        else:
            shown.append(f"{_name(algo)}: none")
    tiny = int((trials["state"].eq("COMPLETE") & ~trials["full_budget"]).sum()) if len(trials) else 0
    text = (
        ""
        if complete
        else (
            "```{important}\n**The full grid is not complete**: "
            f"{sum((a, s) in pairs for a in ALGORITHMS for s in SEEDS)} of {len(ALGORITHMS) * len(SEEDS)} "
            f"(algorithm, seed) pairs are in. The grid (7 algorithms x 5 seeds) runs the recipe that met "
            f"{BAR}; `make reproduce` resumes it where it stopped. This page shows what exists, and every "
            "verdict below is computed from it alone.\n```\n\n"
        )
    )
    text += "What the numbers below are computed from, per algorithm: " + "; ".join(shown) + ".\n"
    if tiny:
        text += (
            f"\n{tiny} complete study trial(s) at a reduced budget (a test grid) are listed but not used.\n"
        )
    return complete, text


def write_page(
    per_seed: pd.DataFrame,
    trials: pd.DataFrame,
    page: Path,
    figures: Path,
    controller: dict[tuple[str, str], float] | None = None,
    robustness: Path | None = None,
    eta_tuning: Path | None = None,
) -> Path:
    """Compute every number and write the Markdown page and its figures.

    ``robustness`` is the output of ``make robustness`` (:mod:`sb3_robust.robustness`), ``eta_tuning`` that
    of ``benchmarks/eta_tuning.py --report``, if any.
    """
    from sb3_robust.evaluation.curves import plot_learning_curves

    figures.mkdir(parents=True, exist_ok=True)
    for old in figures.glob("*.png"):
        old.unlink()
    rel = Path("..") / "_static" / figures.name
    controller = controller or {}
    _complete, intro = status(per_seed, trials)
    out = [
        "# Results: the paper's comparison\n",
        "This page is generated by `make results` (`python -m sb3_robust.results`) from the stored runs "
        "of `make reproduce` and the shipped models; {doc}`zoo` says how to run the grid. Do not edit it "
        "by hand.\n",
        intro,
    ]
    if per_seed.empty:
        out.append("\nNo evaluated model was found: nothing to show yet.\n")
        page.write_text("\n".join(out))
        return page

    # The paper's figure
    out.append("\n## The paper's figure\n")
    out.append(
        "Per algorithm and trajectory, over all episodes of all its seeds (500 per trajectory and seed, "
        "common random numbers): the mean and standard deviation of the episode cost and the failure rate.\n"
    )
    p = pooled(per_seed)
    rows = []
    for r in p.itertuples():
        ref = controller.get((r.condition, r.trajectory))
        rows.append(
            [
                r.condition,
                r.trajectory,
                _name(r.algo),
                r.seeds,
                r.episodes,
                f"{r.mean:.1f} ± {r.std:.1f}",
                f"{r.failure_rate:.1%}",
                _f(ref),
            ]
        )
    out.append(
        _table(
            "condition | trajectory | algorithm | seeds | episodes | mean ± std | failures | controller",
            rows,
        )
    )
    path = plot_distributions(per_seed, figures / "costs")
    if path is not None:
        out.append(f"\n![The episode cost's distribution per algorithm]({rel / path.name})\n")
    else:
        out.append("\nNo per-episode file (`benchmark/*/episodes.csv`) was found: no distribution figure.\n")

    # Across seeds
    out.append("\n## Across seeds\n")
    out.append(
        "The mean over seeds of each seed's mean episode cost, with a 95 % percentile-bootstrap interval "
        "over seeds.\n"
    )
    s = across_seeds(per_seed)
    out.append(
        _table(
            "condition | trajectory | algorithm | seeds | mean of seed means | std over seeds | "
            "95 % CI over seeds",
            [
                [
                    r.condition,
                    r.trajectory,
                    _name(r.algo),
                    r.seeds,
                    _f(r.mean_over_seeds),
                    _f(r.std_over_seeds),
                    _ci(r.ci_low, r.ci_high),
                ]
                for r in s.itertuples()
            ],
        )
    )
    seeds_png = plot_seeds(per_seed, figures / "seeds")
    out.append(f"\n![Each seed's mean cost and the mean over seeds]({rel / seeds_png.name})\n")

    # RDDPG against each baseline
    out.append(f"\n## {_name(REFERENCE)} against each baseline\n")
    d_mean = differences(per_seed, "mean")
    d_std = differences(per_seed, "std")
    if d_mean.empty:
        out.append(f"\nNo {_name(REFERENCE)} results: no comparison.\n")
    else:
        out.append(
            f"{_name(REFERENCE)}'s mean over seeds minus the baseline's (negative: {_name(REFERENCE)} is "
            "lower), the 95 % bootstrap interval of that difference, each algorithm resampled over its own "
            "seeds, and Welch's t-test on the per-seed means. Seeds are the unit of replication: a "
            "per-episode paired test would treat one training run's luck as evidence.\n"
        )
        out.append(
            _table(
                f"condition | trajectory | baseline | {_name(REFERENCE)} | baseline's | difference | "
                "95 % CI | Welch p",
                [
                    [
                        r.condition,
                        r.trajectory,
                        _name(r.baseline),
                        _f(r.reference),
                        _f(r.other),
                        f"{r.difference:+.1f}",
                        _ci(r.ci_low, r.ci_high, "+"),
                        _f(r.welch_p, 3),
                    ]
                    for r in d_mean.itertuples()
                ],
            )
        )

    # The claims
    out.append("\n## The paper's two claims\n")
    out.append(
        f"Under uniform +-0.2 N, against the paper's baselines ({', '.join(map(_name, PAPER_BASELINES))}). "
        "Per trajectory and baseline, the 95 % bootstrap interval over seeds of the difference decides: "
        "**reproduced** when every interval lies below zero; **not reproduced** as soon as one lies above "
        "zero (a baseline is lower); **inconclusive** otherwise. The std is each seed's standard deviation "
        "over its episodes.\n"
    )
    claims = [
        ("lowest mean episode cost on both trajectories", d_mean),
        ("smallest std of the episode cost on both trajectories", d_std),
    ]
    out.append(
        _table(
            "claim | verdict | numbers (difference, 95 % CI over seeds)",
            [[c, f"**{v}**", n] for c, (v, n) in [(c, claim_verdict(d)) for c, d in claims]],
        )
    )

    # Time to a policy
    out.append("\n## Time to a policy\n")
    curves = learning_curves(per_seed)
    if curves.empty:
        out.append("\nNo `evaluations.csv` was found beside the models: no learning curves.\n")
    else:
        t = time_to_policy(curves)
        out.append(
            "From each run's in-training evaluations (`evaluations.csv`, 50 episodes per trajectory): "
            "training wall-clock time on one core (evaluation time excluded), and the best evaluation "
            "cost under +-0.2 N (mean of both trajectories) with when it came; medians over seeds.\n"
        )
        out.append(
            _table(
                "algorithm | seeds | training min | best cost under +-0.2 N | reached after (min) | "
                "reached after (env steps)",
                [
                    [
                        _name(a),
                        int(r.seeds),
                        _f(r.train_min),
                        _f(r.best_cost),
                        _f(r.best_min),
                        f"{r.best_steps:.0f}",
                    ]
                    for a, r in t.iterrows()
                ],
            )
        )
        references = {
            b: np.mean([controller[(c, tr)] for tr in TRAJECTORIES])
            for b, c in ((0.0, NOMINAL), (0.2, FORCES))
            if all((c, tr) in controller for tr in TRAJECTORIES)
        }
        paths = plot_learning_curves(curves, figures / "curves", references=references or None)
        out.append(
            f"\n![Evaluation cost against env steps and training wall time]({rel / paths[0].name})\n\n"
            "Median over seeds as a line, their range as a band; dashed: the controller.\n"
        )

    out.extend(robustness_section(robustness, figures, rel))
    out.extend(eta_section(eta_tuning, figures, rel))

    # The grid
    out.append("\n## The study's trials\n")
    if len(trials):
        out.append(
            _table(
                "trial | state | algorithm | seed | full budget | training min",
                [
                    [
                        r.trial,
                        r.state,
                        _name(str(r.algo)),
                        r.seed,
                        "yes" if r.full_budget else "no",
                        "shipped model" if r.reused else _f(r.train_min),
                    ]
                    for r in trials.itertuples()
                ],
            )
        )
        trained = trials[trials["state"].eq("COMPLETE") & trials["full_budget"] & ~trials["reused"]]
        if len(trained):
            hours, minutes = trained["train_min"].sum() / 60, trained["eval_min"].sum()
            out.append(
                f"\nMeasured: the {len(trained)} full-budget trials the study trained took "
                f"{hours:.1f} h of training and {minutes:.0f} min "
                "of evaluation in all (wall clock, one core each, two workers on the 2-core machine, often "
                "beside other jobs). A trial marked *shipped model* is a model shipped before the grid ran "
                "(`--reuse-shipped`), counted with its own benchmark tables.\n"
            )
    else:
        out.append("No `make reproduce` study was found.\n")
    page.write_text("\n".join(out))
    return page


def _mean_cell(mean: float, failure_rate: float) -> str:
    return f"{mean:.0f}" + (f" ({100 * failure_rate:.1f} % failed)" if failure_rate > 0 else "")


def robustness_tables(folder: Path) -> dict[str, pd.DataFrame]:
    """One compact table per study found in ``folder``: the policies as rows, over both trajectories.

    * ``sweep``: the mean episode cost at each force bound (and the failure rate where not 0);
    * ``attack``: the mean cost under uniform forces and under the fresh attacker, same bound;
    * ``l2``: the peak gain of the sinusoid sweep and the attacker's gain, from hover;
    * ``mismatch``: the worst mean cost over the mass and K_F grid, and where it lies.
    """
    tables: dict[str, pd.DataFrame] = {}
    sweep, attack = folder / "sweep" / "summary.csv", folder / "attack" / "summary.csv"
    for name, path, column in (("sweep", sweep, "bound"), ("attack", attack, "attack")):
        if not path.is_file():
            continue
        summary = pd.read_csv(path)
        means = summary.groupby(["policy", column], sort=False)[["mean", "failure_rate"]].mean()
        cells = means.apply(lambda r: _mean_cell(r["mean"], r["failure_rate"]), axis=1).unstack(column)
        attacks = {"uniform": "uniform forces", "td3": "a fresh TD3 attacker"}
        cells.columns = [
            f"{c:g} N" if name == "sweep" else attacks.get(str(c), str(c)) for c in cells.columns
        ]
        tables[name] = cells.rename(index=_name)
    if (folder / "l2" / "summary.csv").is_file():
        l2 = pd.read_csv(folder / "l2" / "summary.csv")
        gains = l2.groupby("policy", sort=False)[
            [c for c in ("peak_sinusoid_gain", "attack_gain") if c in l2]
        ]
        tables["l2"] = gains.mean().round(3).rename(index=_name)
    if (folder / "mismatch" / "worst_case.csv").is_file():
        worst = pd.read_csv(folder / "mismatch" / "worst_case.csv")
        tables["mismatch"] = (
            worst.set_index([c for c in ("policy", "trajectory") if c in worst])
            .rename(index=_name, level=0)
            .round(1)
        )
    return tables


def robustness_section(folder: Path | None, figures: Path, rel: Path) -> list[str]:
    """The page's robustness section: each study's table and figures, copied under ``figures``."""
    out = ["\n## Robustness studies\n"]
    if folder is None or not folder.is_dir():
        out.append(
            "Not run yet. `make robustness` runs the four studies on the shipped models (seed 1 of every "
            "algorithm, and the controller) and writes them to `trained_agents/robustness/`.\n"
        )
        return out
    out.append(
        f"From `{folder}`, written by `make robustness`; each study names the command that ran it. Without "
        "`--seeds` a study ran on seed 1 of every algorithm; with several seeds an algorithm's row pools the "
        "episodes of all of them. Costs are means over both trajectories.\n"
    )
    tables = robustness_tables(folder)
    for study, what in ROBUSTNESS_STUDIES.items():
        out.append(f"\n### {what[0].upper() + what[1:]}\n")
        if study not in tables:
            out.append(f"Not in `{folder}`: run `make robustness` with `--studies {study}`.\n")
            continue
        command = folder / study / "command.txt"
        if command.is_file():
            out.append(f"`{command.read_text().strip()}`\n\n")
        table = tables[study]
        index = " / ".join(str(n) for n in table.index.names if n) or "policy"
        rows = []
        for key, values in zip(table.index, table.astype(object).fillna("").to_numpy().tolist(), strict=True):
            rows.append([" / ".join(map(str, key)) if isinstance(key, tuple) else key, *values])
        out.append(_table(" | ".join([index, *map(str, table.columns)]), rows))
        for png in sorted((folder / study).glob("*.png")):
            target = figures / f"robustness_{study}_{png.stem}.png"
            shutil.copyfile(png, target)
            out.append(f"\n![{what}: {png.stem}]({rel / target.name})\n")
    return out


#: the groups of the eta study's protocol (benchmarks/eta_tuning.py), in the page's order
ETA_GROUPS = {
    "controller": "controller",
    "tuned": "RDDPG, the study's best trial",
    "eta10": "RDDPG, eta = 10 (the paper's)",
    "eta5": "RDDPG, eta = 5 (the recipe, shipped)",
}


def eta_section(folder: Path | None, figures: Path, rel: Path) -> list[str]:
    """The page's eta section, from the output of ``benchmarks/eta_tuning.py --report``."""
    out = ["\n## Eta tuned\n"]
    if folder is None or not (folder / "trials.csv").is_file():
        out.append(
            "Not run yet: `benchmarks/eta_tuning.py --run --report` runs the study and writes "
            "`trained_agents/eta_tuning/`.\n"
        )
        return out
    trials = pd.read_csv(folder / "trials.csv")
    done = trials[trials["state"] == "COMPLETE"]
    best = (folder / "best_trial.txt").read_text().strip() if (folder / "best_trial.txt").is_file() else ""
    out.append(
        f"An Optuna study of {len(trials)} trials ({len(done)} complete, "
        f"{int((trials['state'] == 'PRUNED').sum())} pruned) over eta (log-uniform on [1, 100]) and both "
        "players' exploration standard deviations, with the rest of the recipe fixed "
        "(`python -m sb3_robust.train --algo rddpg -optimize --search-space exploration`, 150 000 steps a "
        "trial, scored by rl-zoo3 at its end on the mean paper cost of 20 episodes under uniform +-0.2 N, "
        "which SB3's Monitor records below the training reward; "
        "`benchmarks/eta_tuning.py` holds the command). A pruned trial's cost is its last evaluation "
        f"before it was stopped. Best: {best}.\n"
    )
    params = [c for c in trials.columns if c.startswith("params_")]
    out.append(
        _table(
            " | ".join(["trial", "state", *(c[len("params_") :] for c in params), "evaluation cost"]),
            [
                [r["number"], r["state"], *(_f(r[c], 3) for c in params), _f(r["eval_cost"], 1)]
                for _, r in trials.iterrows()
            ],
        )
    )
    for name in ("history", "importances"):
        if (folder / f"{name}.png").is_file():
            shutil.copyfile(folder / f"{name}.png", figures / f"eta_{name}.png")
            out.append(f"\n![The eta study's {name}]({rel / f'eta_{name}.png'})\n")
    for condition, title in (("protocol", "under uniform +-0.2 N"), ("nominal", "nominal")):
        path = folder / "benchmark" / condition / "summary.csv"
        if not path.is_file():
            continue
        summary = pd.read_csv(path)
        out.append(
            f"\n**On the protocol, {title}** (500 episodes per trajectory, common random numbers):\n\n"
        )
        rows = []
        for group, label in ETA_GROUPS.items():
            mine = summary[summary["policy"] == group]
            if mine.empty:
                continue
            by_trajectory = mine.set_index("trajectory")
            cells = [
                f"{r['mean']:.1f} ± {r['std']:.1f} ({100 * r['failure_rate']:.1f} %)"
                for r in (by_trajectory.loc[trajectory] for trajectory in TRAJECTORIES)
            ]
            rows.append([label, int(mine["n_models"].iloc[0]), *cells])
        out.append(_table("policy | models | Traj (1): mean ± std (failures) | Traj (2)", rows))
        means = summary.groupby("policy")["mean"].mean()
        if condition == "protocol" and {"tuned", "eta10", "eta5"} <= set(means.index):
            out.append(
                f"\nOver both trajectories the best trial's mean cost under forces is {means['tuned']:.0f}: "
                f"{means['eta10'] - means['tuned']:+.0f} against eta = 10 and "
                f"{means['eta5'] - means['tuned']:+.0f} against the recipe's eta = 5 (positive: the best "
                "trial is lower). It is one seed at half the recipe's budget, chosen from 10 trials on 20 "
                "episodes, so its edge over eta = 10 is the finding, not its rank against eta = 5.\n"
            )
    return out


def main(argv: Sequence[str] | None = None) -> int:
    parser = argparse.ArgumentParser(
        prog="python -m sb3_robust.results",
        description=__doc__,
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    parser.add_argument("--storage", default="runs/reproduce/study.log", help="the make reproduce study")
    parser.add_argument("--study-name", default=STUDY_NAME)
    parser.add_argument("--shipped", default="trained_agents", help="shipped models (rl-zoo3 layout)")
    parser.add_argument("--page", default="docs/guide/results.md")
    parser.add_argument("--figures", default="docs/_static/results")
    parser.add_argument(
        "--controller",
        default="runs/reproduce/controller",
        help="the controller's benchmark output; evaluated there (a minute or so) when missing",
    )
    parser.add_argument("--no-controller", action="store_true", help="leave the controller out")
    parser.add_argument(
        "--robustness", default="trained_agents/robustness", help="the output of make robustness"
    )
    parser.add_argument(
        "--eta-tuning", default="trained_agents/eta_tuning", help="the output of benchmarks/eta_tuning.py"
    )
    parser.add_argument("--episodes", type=int, default=500, help="the controller's episodes")
    args = parser.parse_args(argv)
    controller_out = None if args.no_controller else Path(args.controller)
    if controller_out is not None and not (controller_out / "nominal" / "summary.csv").is_file():
        subprocess.run(
            [
                sys.executable,
                "-m",
                "sb3_robust.benchmark",
                "controller",
                "--episodes",
                str(args.episodes),
                "--studies",
                "nominal",
                "--out",
                str(controller_out),
                "--no-progress",
            ],
            check=True,
            stdout=subprocess.DEVNULL,
        )
    per_seed, trials = load_per_seed(_study_trials(args.storage, args.study_name), Path(args.shipped))
    page = write_page(
        per_seed,
        trials,
        Path(args.page),
        Path(args.figures),
        controller_reference(controller_out),
        Path(args.robustness),
        Path(args.eta_tuning),
    )
    print(f"wrote {page} and {args.figures}/")
    return 0


if __name__ == "__main__":
    sys.exit(main())
