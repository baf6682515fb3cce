r"""Every number of the page, as DataFrames: computed from the loaded inputs, before anything is drawn.

Per algorithm, condition and trajectory: the pooled mean and std of the episode cost and the failure rate,
over every episode of every seed (:func:`pooled`, a ``groupby`` over the episodes); across seeds, the mean
of the per-seed means with a 95 % percentile-bootstrap interval over seeds (seeds are the unit of
replication, :func:`across_seeds`); RDDPG minus each baseline, with the bootstrap interval of the
difference and Welch's t-test over seeds (:func:`differences`); the paper's two claims as verdicts
(:func:`claim_verdict`); the time to a policy from the learning curves; the robustness studies' tables; and
the robustness studies' tables.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
import pandas as pd

from sb3_robust.evaluation.report import percent
from sb3_robust.evaluation.stats import difference_ci, over_seeds, welch_p
from sb3_robust.reproduce import ALGORITHMS, CONDITIONS, SEEDS
from sb3_robust.results.data import learning_curves, load_episodes

__all__ = [
    "PAPER_BASELINES",
    "GridStatus",
    "Results",
    "Robustness",
    "across_seeds",
    "claim_verdict",
    "compute_results",
    "differences",
    "failure_verdict",
    "grid_status",
    "pooled",
    "precision_and_robustness",
    "robustness",
    "robustness_tables",
    "time_to_policy",
    "worst_force_verdict",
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
KEYS = ["algo", "condition", "trajectory"]


def name(algo: str) -> str:
    """The algorithm's name as the paper prints it (``td3_dr`` -> ``TD3-DR``); other labels as they are."""
    return NAMES.get(algo, algo)


def _ordered(frame: pd.DataFrame) -> pd.DataFrame:
    order = {a: k for k, a in enumerate(ALGORITHMS)}
    return frame.sort_values(
        ["condition", "trajectory", "algo"], key=lambda c: c.map(order) if c.name == "algo" else c
    ).reset_index(drop=True)


# ---------------------------------------------------------------------------------------------------
# The paper's comparison
# ---------------------------------------------------------------------------------------------------


def pooled(episodes: pd.DataFrame) -> pd.DataFrame:
    """Over all episodes of all seeds: seeds, episodes, mean and std of the cost, failures and their rate."""
    table = episodes.groupby(KEYS).agg(
        seeds=("seed", "nunique"),
        episodes=("cost", "size"),
        mean=("cost", "mean"),
        std=("cost", "std"),
        failed=("failed", "sum"),
        failure_rate=("failed", "mean"),
    )
    return _ordered(table.fillna({"std": 0.0}).reset_index())


def across_seeds(per_seed: pd.DataFrame, metric: str = "mean") -> pd.DataFrame:
    """The mean over seeds of each seed's ``metric``, with its 95 % bootstrap interval over seeds.

    With one seed there is no spread and no interval: those columns are NaN.
    """
    table = over_seeds(per_seed, KEYS, metric).rename(columns={"n_seeds": "seeds"})
    table.loc[table["seeds"] < 2, ["std_over_seeds", "ci_low", "ci_high"]] = np.nan
    return _ordered(table)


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
            rows.append(
                {
                    "condition": condition,
                    "trajectory": trajectory,
                    "algo": algo,
                    "metric": metric,
                    "reference": ref.mean(),
                    "other": other.mean(),
                    "difference": ref.mean() - other.mean(),
                    "ci_low": low,
                    "ci_high": high,
                    "welch_p": welch_p(ref, other),
                    "seeds": (len(ref), len(other)),
                }
            )
    if not rows:
        return pd.DataFrame()
    return _ordered(pd.DataFrame(rows)).rename(columns={"algo": "baseline"})


def claim_verdict(diffs: pd.DataFrame, baselines: Sequence[str] = PAPER_BASELINES) -> tuple[str, str]:
    """``(verdict, numbers)`` of "RDDPG has the lowest <metric> on both trajectories under +-0.2 N".

    On each trajectory and against each baseline, the 95 % bootstrap interval over seeds of RDDPG minus
    the baseline decides: *not reproduced* as soon as one interval lies above zero (a baseline is lower);
    *reproduced* when every interval lies below zero, for every baseline on both trajectories;
    *inconclusive* otherwise (an interval contains zero, a baseline is missing, or fewer than 2 seeds).
    """
    rows = diffs[diffs["condition"] == FORCES] if len(diffs) else diffs
    if len(rows) == 0:
        return "inconclusive", f"no {name(REFERENCE)} results under +-0.2 N"
    parts, missing, above, all_below = [], [], False, True
    for trajectory in TRAJECTORIES:
        for algo in baselines:
            row = rows[(rows["trajectory"] == trajectory) & (rows["baseline"] == algo)]
            if len(row) == 0:
                if name(algo) not in missing:
                    missing.append(name(algo))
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
                f"{trajectory}: {name(REFERENCE)} {r['reference']:.1f} vs {name(algo)} {r['other']:.1f}, "
                f"difference {r['difference']:+.1f} {ci}"
            )
    if missing:
        parts.append("missing: " + ", ".join(missing))
    verdict = "not reproduced" if above else "reproduced" if all_below else "inconclusive"
    return verdict, "; ".join(parts)


def time_to_policy(curves: pd.DataFrame) -> pd.DataFrame:
    """Per algorithm: training minutes, and the best in-training cost under +-0.2 N and when it came."""
    forces = (
        curves[curves["bound"] > 0]
        .groupby(["algo", "seed", "steps"], as_index=False)
        .agg(cost=("mean_cost", "mean"), seconds=("seconds", "max"))
    )
    best = forces.loc[forces.groupby(["algo", "seed"])["cost"].idxmin()].set_index(["algo", "seed"])
    per_run = pd.DataFrame(
        {
            "train_min": forces.groupby(["algo", "seed"])["seconds"].max() / 60,
            "best_cost": best["cost"],
            "best_min": best["seconds"] / 60,
            "best_steps": best["steps"],
        }
    ).reset_index()
    table = per_run.groupby("algo").agg(
        seeds=("seed", "count"),
        train_min=("train_min", "median"),
        best_cost=("best_cost", "median"),
        best_min=("best_min", "median"),
        best_steps=("best_steps", "median"),
    )
    return table.reindex([a for a in ALGORITHMS if a in table.index])


@dataclass
class GridStatus:
    """Which (algorithm, seed) pairs the page's numbers come from, and from where."""

    complete: bool
    pairs_in: int
    pairs_total: int
    #: per algorithm (in the page's order), ``{source: [seeds]}``; empty where none is in
    sources: dict[str, dict[str, list[int]]]
    #: complete study trials at a reduced budget (a test grid): listed, not used
    reduced_budget: int


def grid_status(per_seed: pd.DataFrame, trials: pd.DataFrame) -> GridStatus:
    """Whether the full grid (every algorithm, seeds 1-5, full budget) is in, and what the page shows."""
    pairs = {(a, int(s)) for a, s in per_seed[["algo", "seed"]].to_numpy()}
    sources: dict[str, dict[str, list[int]]] = {}
    for algo in ALGORITHMS:
        g = per_seed[per_seed["algo"] == algo].drop_duplicates("seed")
        sources[algo] = {str(src): sorted(s) for src, s in g.groupby("source")["seed"]}
    tiny = int((trials["state"].eq("COMPLETE") & ~trials["full_budget"]).sum()) if len(trials) else 0
    return GridStatus(
        complete=all((a, s) in pairs for a in ALGORITHMS for s in SEEDS),
        pairs_in=sum((a, s) in pairs for a in ALGORITHMS for s in SEEDS),
        pairs_total=len(ALGORITHMS) * len(SEEDS),
        sources=sources,
        reduced_budget=tiny,
    )


# ---------------------------------------------------------------------------------------------------
# The robustness studies (the output of make robustness)
# ---------------------------------------------------------------------------------------------------

#: each study of ``make robustness``, in the page's order, with what it measures
ROBUSTNESS_STUDIES = {
    "sweep": "the force bound swept from 0 to 0.4 N",
    "attack": "a fresh attacker trained against each frozen policy",
    "l2": "the empirical L2 gain against frequency",
    "mismatch": "the mass and K_F mismatch",
    "attack_0.1": "a fresh attacker at the training bound, 0.1 N",
    "attack_0.05": "a fresh attacker at half the training bound, 0.05 N",
    "wind": "forces that persist, at the training bound",
}


def _rate(failure_rate: float) -> str:
    """``"12 %"``; a rate that is not 0 never reads as 0 (:func:`percent`)."""
    return percent(failure_rate, decimals=0, unit=" %")


def _flown(flown_cost: float) -> str:
    """The mean cost of the episodes that flew to the end, or ``"all failed"`` when none did (NaN)."""
    return "all failed" if np.isnan(flown_cost) else f"{flown_cost:.0f}"


def _flown_cell(failure_rate: float, flown_cost: float) -> str:
    """``"12 % · 530"``: the failures, then the mean cost of the episodes that flew to the end."""
    return f"{_rate(failure_rate)} · {_flown(flown_cost)}"


def bound_attack_table(episodes: pd.DataFrame) -> pd.DataFrame:
    """Per policy: failures under i.i.d. forces and under the attacker (pooled and by seed), flown cost.

    A cost under failure holds the failure penalty and measures how soon the drone fell, so the attacked
    cost is the mean over the episodes that flew to the end.
    """
    rows = {}
    for policy, own in episodes.groupby("policy", sort=False):
        attacked, uniform = own[own["attack"] == "td3"], own[own["attack"] == "uniform"]
        by_seed = attacked.groupby("model")["failed"].mean()
        rows[name(str(policy))] = {
            "failures under i.i.d. forces": _rate(uniform["failed"].mean()),
            "failures under the attacker": _rate(attacked["failed"].mean()),
            "by seed": ", ".join(f"{100 * r:.0f}" for r in by_seed) + " %",
            "cost of the flown episodes": _flown(attacked.loc[~attacked["failed"], "cost"].mean()),
        }
    return pd.DataFrame.from_dict(rows, orient="index").rename_axis("policy")


def wind_table(episodes: pd.DataFrame) -> pd.DataFrame:
    """Policies as rows, conditions as columns: failures and the flown cost, pooled over trajectories."""
    keys = ["policy", "condition"]
    failures = episodes.groupby(keys, sort=False)["failed"].mean()
    flown = episodes[~episodes["failed"]].groupby(keys, sort=False)["cost"].mean().reindex(failures.index)
    cells = pd.Series(
        [_flown_cell(f, c) for f, c in zip(failures, flown, strict=True)], index=failures.index
    ).unstack("condition")
    return cells[list(dict.fromkeys(episodes["condition"]))].rename(index=name)


def _mean_cell(mean: float, failure_rate: float) -> str:
    return f"{mean:.0f}" + (f" ({percent(failure_rate, unit=' %')} failed)" if failure_rate > 0 else "")


def _worst_seed(episodes: pd.DataFrame) -> str:
    """``"3 % (worst seed 10 %)"``: the pooled failure rate and the worst model's."""
    by_seed = episodes.groupby("model")["failed"].mean()
    pooled_rate = _rate(episodes["failed"].mean())
    return pooled_rate if len(by_seed) < 2 else f"{pooled_rate} (worst seed {_rate(by_seed.max())})"


def precision_and_robustness(
    pooled_table: pd.DataFrame, controller: dict[tuple[str, str], float], folder: Path | None
) -> pd.DataFrame:
    """Per policy, precision beside robustness: the cost over the controller's (the mean over both
    trajectories of the ratio of pooled means) under +-0.2 N and nominal, then the failures under the fresh
    attacker at 0.1 N and in the wind at 0.1 N (``folder``'s ``attack_0.1`` and ``wind`` studies), pooled
    over seeds with the worst seed's, and the wind's flown cost."""
    studies = {}
    for study in ("attack_0.1", "wind"):
        path = folder / study / "episodes.csv" if folder is not None else None
        if path is not None and path.is_file():
            studies[study] = pd.read_csv(path)
    if "attack_0.1" in studies:  # the attacker's episodes, not the i.i.d. ones flown beside them
        attack = studies["attack_0.1"]
        studies["attack_0.1"] = attack[attack["attack"] == "td3"]
    policies = ["controller", *dict.fromkeys(pooled_table["algo"])] if len(pooled_table) else ["controller"]
    rows = {}
    for policy in policies:
        row: dict[str, str] = {}
        for condition, label in ((FORCES, "+-0.2 N"), (NOMINAL, "nominal")):
            references = [controller.get((condition, t)) for t in TRAJECTORIES]
            if policy == "controller":
                ratio = 1.0 if all(references) else np.nan
            elif all(references):
                mine = pooled_table[
                    (pooled_table["algo"] == policy) & (pooled_table["condition"] == condition)
                ]
                costs = mine.set_index("trajectory")["mean"].reindex(TRAJECTORIES)
                ratio = float(np.mean([costs[t] / r for t, r in zip(TRAJECTORIES, references, strict=True)]))
            else:
                ratio = np.nan
            row[f"{label}: cost / controller's"] = "n/a" if np.isnan(ratio) else f"{ratio:.2f}x"
        for study, label in (("attack_0.1", "attacker at 0.1 N: failed"), ("wind", "wind at 0.1 N: failed")):
            own = studies[study][studies[study]["policy"] == policy] if study in studies else pd.DataFrame()
            row[label] = _worst_seed(own) if len(own) else "not run"
        wind = studies.get("wind")
        flown = wind[(wind["policy"] == policy) & ~wind["failed"]] if wind is not None else pd.DataFrame()
        row["wind: flown cost"] = _flown(flown["cost"].mean()) if len(flown) else "n/a"
        rows[name(policy)] = row
    return pd.DataFrame.from_dict(rows, orient="index").rename_axis("policy")


def robustness_tables(folder: Path) -> dict[str, pd.DataFrame]:
    """One compact table per study found in ``folder``: the policies as rows, over both trajectories.

    * ``sweep``: the mean episode cost at each force bound (and the failure rate where not 0);
    * ``attack``: the mean cost under uniform forces and under the fresh attacker, same bound;
    * ``l2``: the peak gain of the sinusoid sweep and the attacker's gain, from hover;
    * ``mismatch``: the worst mean cost over the mass and K_F grid, and where it lies.
    """
    tables: dict[str, pd.DataFrame] = {}
    sweep, attack = folder / "sweep" / "summary.csv", folder / "attack" / "summary.csv"
    for study, path, column in (("sweep", sweep, "bound"), ("attack", attack, "attack")):
        if not path.is_file():
            continue
        summary = pd.read_csv(path)
        means = summary.groupby(["policy", column], sort=False)[["mean", "failure_rate"]].mean()
        cells = means.apply(lambda r: _mean_cell(r["mean"], r["failure_rate"]), axis=1).unstack(column)
        attacks = {"uniform": "uniform forces", "td3": "a fresh TD3 attacker"}
        cells.columns = [
            f"{c:g} N" if study == "sweep" else attacks.get(str(c), str(c)) for c in cells.columns
        ]
        tables[study] = cells.rename(index=name)
    if (folder / "l2" / "summary.csv").is_file():
        l2 = pd.read_csv(folder / "l2" / "summary.csv")
        gains = l2.groupby("policy", sort=False)[
            [c for c in ("peak_sinusoid_gain", "attack_gain") if c in l2]
        ]
        tables["l2"] = gains.mean().round(3).rename(index=name)
    for study in ("attack_0.1", "attack_0.05"):
        if (folder / study / "episodes.csv").is_file():
            tables[study] = bound_attack_table(pd.read_csv(folder / study / "episodes.csv"))
    if (folder / "wind" / "episodes.csv").is_file():
        wind = tables["wind"] = wind_table(pd.read_csv(folder / "wind" / "episodes.csv"))
        if (folder / "wind" / "calibration.csv").is_file():  # the bound at which the controller survives all
            calibration = pd.read_csv(folder / "wind" / "calibration.csv").set_index("condition")
            survives = calibration["controller_survives_up_to_N"].map(lambda b: f"{b:g} N")
            wind.loc["controller survives up to"] = survives.reindex(wind.columns).fillna("")
    if (folder / "mismatch" / "worst_case.csv").is_file():
        worst = pd.read_csv(folder / "mismatch" / "worst_case.csv")
        if "worst_failure_rate" in worst:  # a fraction: shown in percent, so that 0.004 does not read 0.0
            worst["worst_failure_rate"] = worst["worst_failure_rate"].map(lambda r: percent(r, unit=" %"))
        tables["mismatch"] = (
            worst.set_index([c for c in ("policy", "trajectory") if c in worst])
            .rename(index=name, level=0)
            .round(1)
        )
    return tables


def worst_force_verdict(episodes: pd.DataFrame | None, reference: str = REFERENCE) -> tuple[str, str]:
    """``(verdict, numbers)`` of "RDDPG is the most robust learned policy under the worst force within its
    bound": the fresh attacker at the training bound (``attack_0.1``), failure rates per seed.

    Against each other learned policy of the study, the 95 % bootstrap interval over seeds of RDDPG's
    failure rate minus the policy's decides, as for the paper's claims: *reproduced* when every interval
    lies below zero, *not reproduced* as soon as one lies above, *inconclusive* otherwise (fewer than 2
    seeds, an interval containing zero, or no study).
    """
    where = "under the fresh attacker at 0.1 N"
    if episodes is None:
        return "inconclusive", f"no {name(reference)} episodes {where}"
    return failure_verdict(episodes[episodes["attack"] == "td3"], reference, where)


def failure_verdict(episodes: pd.DataFrame, reference: str, where: str) -> tuple[str, str]:
    """``(verdict, numbers)`` of "``reference`` fails fewest of ``episodes``": each policy's failure rate
    per seed (``model``), and against each other learned policy the 95 % bootstrap interval over seeds of
    the difference, decided as :func:`worst_force_verdict` says. ``where`` names the episodes."""
    rates = episodes.groupby(["policy", "model"], sort=False)["failed"].mean()
    if reference not in rates.index.get_level_values("policy"):
        return "inconclusive", f"no {name(reference)} episodes {where}"
    ours = rates.loc[reference].to_numpy()
    parts, above, all_below = [], False, True
    for policy in dict.fromkeys(episodes["policy"]):
        if policy in (reference, "controller"):
            continue
        theirs = rates.loc[policy].to_numpy()
        low, high = difference_ci(100 * ours, 100 * theirs)
        above = above or bool(low > 0)
        all_below = all_below and bool(high < 0)
        ci = "no CI (fewer than 2 seeds)" if np.isnan(low) else f"[{low:+.0f}, {high:+.0f}] points"
        parts.append(
            f"{name(reference)} {100 * ours.mean():.0f} % vs {name(str(policy))} {100 * theirs.mean():.0f} % "
            f"failed ({len(ours)} / {len(theirs)} seeds): {ci}"
        )
    if not parts:
        return "inconclusive", f"no other learned policy {where}"
    verdict = "not reproduced" if above else "reproduced" if all_below else "inconclusive"
    return verdict, "; ".join(parts)


@dataclass
class Robustness:
    """The studies of ``make robustness`` found in ``folder``: tables, commands, figures."""

    folder: Path
    tables: dict[str, pd.DataFrame]
    #: per study, the command that wrote it (its ``command.txt``)
    commands: dict[str, str]
    #: per study, its figures (PNG files in its folder)
    figures: dict[str, list[Path]]


def robustness(folder: Path | None) -> Robustness | None:
    """What ``make robustness`` left in ``folder``; None when it has not run."""
    if folder is None or not folder.is_dir():
        return None
    commands = {
        study: (folder / study / "command.txt").read_text().strip()
        for study in ROBUSTNESS_STUDIES
        if (folder / study / "command.txt").is_file()
    }
    figures = {study: sorted((folder / study).glob("*.png")) for study in ROBUSTNESS_STUDIES}
    return Robustness(folder, robustness_tables(folder), commands, figures)


# ---------------------------------------------------------------------------------------------------
# All of it
# ---------------------------------------------------------------------------------------------------


@dataclass
class Results:
    """Every number the page shows; :func:`compute_results` fills it from the loaded inputs."""

    per_seed: pd.DataFrame
    trials: pd.DataFrame
    status: GridStatus
    episodes: pd.DataFrame
    pooled: pd.DataFrame
    seeds: pd.DataFrame
    #: RDDPG minus each baseline, per metric (``mean``, ``std``)
    differences: dict[str, pd.DataFrame]
    curves: pd.DataFrame
    time_to_policy: pd.DataFrame
    #: the controller's mean cost per (condition, trajectory)
    controller: dict[tuple[str, str], float]
    robustness: Robustness | None = None
    #: per policy, the cost over the controller's beside the failures within the bound
    side_by_side: pd.DataFrame = field(default_factory=pd.DataFrame)

    @property
    def curve_references(self) -> dict[float, float]:
        """The controller's cost per force bound, over both trajectories (the curves' dashed lines)."""
        return {
            bound: float(np.mean([self.controller[(c, t)] for t in TRAJECTORIES]))
            for bound, c in ((0.0, NOMINAL), (0.2, FORCES))
            if all((c, t) in self.controller for t in TRAJECTORIES)
        }


def compute_results(
    per_seed: pd.DataFrame,
    trials: pd.DataFrame,
    controller: dict[tuple[str, str], float] | None = None,
    robustness_folder: Path | None = None,
) -> Results:
    """Every number of the page from the per-seed table, the trials and the studies' folders."""
    episodes = load_episodes(per_seed) if len(per_seed) else pd.DataFrame()
    curves = learning_curves(per_seed) if len(per_seed) else pd.DataFrame()
    pooled_table = pooled(episodes) if len(episodes) else pd.DataFrame()
    return Results(
        per_seed=per_seed,
        trials=trials,
        status=grid_status(per_seed, trials),
        episodes=episodes,
        pooled=pooled_table,
        seeds=across_seeds(per_seed) if len(per_seed) else pd.DataFrame(),
        differences={m: differences(per_seed, m) for m in ("mean", "std")} if len(per_seed) else {},
        curves=curves,
        time_to_policy=time_to_policy(curves) if len(curves) else pd.DataFrame(),
        controller=controller or {},
        robustness=robustness(robustness_folder),
        side_by_side=precision_and_robustness(pooled_table, controller or {}, robustness_folder),
    )
