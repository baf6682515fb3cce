r"""The seven algorithms on one budget: the comparison of the issue on robustness, read from its levers.

The shipped models (the rest of the page) train each algorithm on its recipe for 300 000 steps. The
robustness work trained every algorithm again on 450 000 steps, 5 seeds each
(``studies/robust_game/game_lever.sh``, shipped by ``studies/robust_game/ship_lever.sh`` into
``trained_agents/robustness/levers/``):

* RDDPG, RDPG and RARL, the algorithms whose training the paper's game changes, on the game yml's game
  (``hyperparams/game/<algo>.yml``, the lever ``user_lr_3e-4_bound_0.15_budget_4.5e5``);
* TD3, TD3-DR, PR-MDP and NR-MDP on their recipe (``hyperparams/<algo>.yml``) with ``n_timesteps: 450000``
  (the lever ``recipe_budget_4.5e5``).

Each algorithm's folder holds the episodes of the same studies (``studies/robust_game/robust_game.sh``): the
protocol (``protocol_episodes.csv``), the wind at 0.1 N (``wind_episodes.csv``), the fresh attacker at 0.1 N
and at 0.05 N (``attack_episodes.csv``, ``attack05_episodes.csv``) and the :math:`L_2` gain
(``l2_summary.csv``). Each file holds the controller and that one learned policy, under the label its study
gave it; the controller's episodes are the same in every file (the same seeds), so it is read once.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path

import pandas as pd

from sb3_robust.evaluation.study_table import l2_gain_table
from sb3_robust.reproduce import ALGORITHMS
from sb3_robust.results.compute import (
    FORCES,
    PAPER_BASELINES,
    across_seeds,
    bound_attack_table,
    claim_verdict,
    differences,
    failure_verdict,
    name,
    wind_table,
    worst_force_verdict,
)

__all__ = [
    "BUDGET",
    "FOLDERS",
    "HELDOUT_LABELS",
    "LEVERS",
    "SETTLES",
    "SameBudget",
    "best_checkpoint",
    "every_attacker",
    "l2_table",
    "load_same_budget",
    "protocol_curve",
    "settling_table",
]

BUDGET = 450_000
GAME_LEVER, RECIPE_LEVER = "user_lr_3e-4_bound_0.15_budget_4.5e5", "recipe_budget_4.5e5"
#: per algorithm, its lever (a folder under ``levers/``); its models are in ``<lever>/<algo>/``
LEVERS: dict[str, str] = {
    "td3": RECIPE_LEVER,
    "td3_dr": RECIPE_LEVER,
    "rarl": GAME_LEVER,
    "prmdp": RECIPE_LEVER,
    "nrmdp": RECIPE_LEVER,
    "rddpg": GAME_LEVER,
    "rdpg": GAME_LEVER,
}
#: per algorithm, the folder of its studies' episodes: the models' folder, but the lever's own for RDDPG
#: (the lever's algorithm, whose studies ``robust_game.sh`` writes at the lever's top)
FOLDERS: dict[str, str] = {a: lever if a == "rddpg" else f"{lever}/{a}" for a, lever in LEVERS.items()}
#: the studies, each the file every algorithm's folder holds
STUDIES = {
    "protocol": "protocol_episodes.csv",
    "wind": "wind_episodes.csv",
    "attack_0.1": "attack_episodes.csv",
    "attack_0.05": "attack05_episodes.csv",
    "l2": "l2_summary.csv",
}
#: the held-out attackers (other attacker seeds) on the same models: per table, its study file and what the
#: claim calls it; their episodes name the policies by ``HELDOUT_LABELS``
HELDOUT = {
    "heldout": ("attack_0.1_heldout/episodes.csv", "a held-out attacker (another attacker seed)"),
    "heldout_2": ("attack_0.1_seed2/episodes.csv", "a third attacker (attacker seed 2)"),
}
#: a held-out study's label of each algorithm: ``<algo>_game`` on the game's lever, ``<algo>_budget`` on the
#: recipe's (the labels ``studies/robust_game/robust_game.sh`` gives the lever's own studies)
HELDOUT_LABELS = {f"{a}_{'game' if lever == GAME_LEVER else 'budget'}": a for a, lever in LEVERS.items()}
#: a run settles when its final checkpoint's cost is within 10 % of its best's (the issue's bar)
SETTLES = 1.1


def _learned_label(frame: pd.DataFrame, path: Path) -> str:
    learned = [p for p in dict.fromkeys(frame["policy"]) if p != "controller"]
    if len(learned) != 1:
        raise ValueError(
            f"{path} holds the policies {learned}: each algorithm's study file holds the controller and that "
            "one algorithm (studies/robust_game/robust_game.sh); split the file by policy"
        )
    return learned[0]


def _study(levers: Path, file: str) -> tuple[pd.DataFrame | None, list[str]]:
    """Every algorithm's episodes of one study, the policy column holding the algorithm; the controller
    once (from the first algorithm that has the study). Also the algorithms that lack it."""
    parts, missing = [], []
    for algo in ALGORITHMS:
        path = levers / FOLDERS[algo] / file
        if not path.is_file():
            missing.append(algo)
            continue
        frame = pd.read_csv(path)
        learned = _learned_label(frame, path)
        if not parts:
            parts.append(frame[frame["policy"] == "controller"])
        parts.append(frame[frame["policy"] == learned].assign(policy=algo))
    return (pd.concat(parts, ignore_index=True) if parts else None), missing


def every_attacker(episodes: dict[str, pd.DataFrame]) -> tuple[pd.DataFrame, int]:
    """The attackers' episodes at 0.1 N (the first and each held-out one) as one study, on the policies
    every attacker met, and the number of attackers: each seed's failure rate is then over all of them, the
    fairer test of the third claim (which seeds fall depends strongly on the attacker)."""
    studies = [episodes[key] for key in ("attack_0.1", *HELDOUT) if key in episodes]
    common = set.intersection(*(set(study["policy"]) for study in studies))
    pooled = pd.concat([study[study["policy"].isin(common)] for study in studies], ignore_index=True)
    return pooled, len(studies)


def protocol_per_seed(episodes: pd.DataFrame) -> pd.DataFrame:
    """One row per (algorithm, trajectory, seed) of the protocol's episodes: the mean and std of the cost
    and the failure rate, in the columns :func:`~sb3_robust.results.compute.differences` reads."""
    learned = episodes[episodes["policy"] != "controller"]
    per_seed = learned.groupby(["policy", "trajectory", "model"], sort=False).agg(
        mean=("cost", "mean"), std=("cost", "std"), failure_rate=("failed", "mean")
    )
    per_seed = per_seed.reset_index().rename(columns={"policy": "algo", "model": "seed"})
    return per_seed.assign(condition=FORCES, seed=per_seed["seed"] + 1)


def l2_table(summary: pd.DataFrame, eta: float) -> pd.DataFrame:
    """Per policy: the attacked runs that crashed, and the gains of those that flew (``eta``: the bar)."""
    within = f"flown runs within eta = {eta:g}"
    table = l2_gain_table(summary, eta)[["crashed", "gain of the flown runs", "mean gain, flown", within]]
    table = table.rename(columns={"crashed": "runs crashed", "mean gain, flown": "mean"})
    return table.rename(index=lambda policy: name(str(policy)))


def protocol_curve(evaluations: Path) -> pd.DataFrame:
    """A run's in-training evaluations (``evaluations.csv``) under +-0.2 N: per checkpoint (``steps``), the
    cost and the failed fraction, each the mean of Traj (1) and (2)."""
    curve = pd.read_csv(evaluations)
    return curve[curve["bound"] == 0.2].groupby("steps")[["mean_cost", "failure_rate"]].mean()


def best_checkpoint(curve: pd.DataFrame) -> tuple[int, float]:
    """The best checkpoint of a :func:`protocol_curve` (the lowest cost of those that failed no episode, or
    the lowest of all when each failed some), and the final checkpoint's cost over the best's."""
    flown = curve[curve["failure_rate"] == 0]
    best = int((flown if len(flown) else curve)["mean_cost"].idxmin())
    return best, float(curve["mean_cost"].iloc[-1] / curve.loc[best, "mean_cost"])


def settling_table(levers: Path) -> pd.DataFrame:
    """Per algorithm: each seed's final cost over its best checkpoint's, and the seeds that settle."""
    rows = {}
    for algo in ALGORITHMS:
        runs = sorted((levers / LEVERS[algo] / algo).glob("QuadTrack-v0_*/evaluations.csv"))
        if not runs:
            continue
        ratios = [best_checkpoint(protocol_curve(path))[1] for path in runs]
        rows[name(algo)] = {
            "final / best, by seed": ", ".join(f"{r:.2f}" for r in ratios),
            "seeds that settle": f"{sum(r <= SETTLES for r in ratios)} of {len(ratios)}",
        }
    return pd.DataFrame.from_dict(rows, orient="index").rename_axis("policy")


@dataclass
class SameBudget:
    """The numbers of the page's section on the seven algorithms at :data:`BUDGET` steps."""

    folder: Path
    #: per study, the episodes (the policy column holds the algorithm) and the algorithms that lack it
    episodes: dict[str, pd.DataFrame] = field(default_factory=dict)
    missing: dict[str, list[str]] = field(default_factory=dict)
    #: the protocol, per algorithm and trajectory: the mean over seeds with its bootstrap CI
    seeds: pd.DataFrame = field(default_factory=pd.DataFrame)
    #: the paper's two claims and the third, each ``(claim, verdict, numbers)``
    claims: list[tuple[str, str, str]] = field(default_factory=list)
    #: the tables: ``settling``, the attackers' (``attack_0.1``, ``attack_0.05``, ``heldout``,
    #: ``heldout_2``), ``wind``, ``l2``
    tables: dict[str, pd.DataFrame] = field(default_factory=dict)


def load_same_budget(robustness: Path | None, eta: float = 10.0) -> SameBudget | None:
    """The section's numbers from ``robustness/levers/``; None when no algorithm's folder is there."""
    levers = None if robustness is None else robustness / "levers"
    if levers is None or not any((levers / f).is_dir() for f in FOLDERS.values()):
        return None
    result = SameBudget(folder=levers)
    for study, file in STUDIES.items():
        episodes, missing = _study(levers, file)
        result.missing[study] = missing
        if episodes is not None:
            result.episodes[study] = episodes
    if "protocol" in result.episodes:
        per_seed = protocol_per_seed(result.episodes["protocol"])
        result.seeds = across_seeds(per_seed)
        for claim, metric in (("lowest mean episode cost on both trajectories", "mean"),
                              ("smallest std of the episode cost on both trajectories", "std")):  # fmt: skip
            result.claims.append((claim, *claim_verdict(differences(per_seed, metric), PAPER_BASELINES)))
    for study in ("attack_0.1", "attack_0.05"):
        if study in result.episodes:
            result.tables[study] = bound_attack_table(result.episodes[study])
    if "attack_0.1" in result.episodes:
        claim = "the most robust learned policy under the worst force within its bound (0.1 N)"
        result.claims.append((claim, *worst_force_verdict(result.episodes["attack_0.1"])))
    for key, (file, attacker) in HELDOUT.items():
        if (robustness / file).is_file():
            episodes = pd.read_csv(robustness / file)
            episodes = episodes[episodes["policy"].isin([*HELDOUT_LABELS, "controller"])]
            result.episodes[key] = episodes.assign(policy=episodes["policy"].replace(HELDOUT_LABELS))
            result.tables[key] = bound_attack_table(result.episodes[key])
            verdict = worst_force_verdict(result.episodes[key])
            result.claims.append((f"the same, against {attacker}", *verdict))
    if "attack_0.1" in result.episodes and HELDOUT.keys() & result.episodes.keys():
        episodes, n = every_attacker(result.episodes)
        claim = f"the same, over {'both' if n == 2 else f'all {n}'} attackers ({n} attacker seeds per model)"
        result.claims.append((claim, *worst_force_verdict(episodes)))
    if "wind" in result.episodes:
        wind = result.episodes["wind"]
        result.tables["wind"] = wind_table(wind)
        persistent = wind[wind["condition"] != "iid"]
        claim = "the fewest failures under forces that persist at the training bound (the wind but i.i.d.)"
        result.claims.append((claim, *failure_verdict(persistent, "rddpg", "in the wind at 0.1 N")))
    if "l2" in result.episodes:
        result.tables["l2"] = l2_table(result.episodes["l2"], eta)
    settling = settling_table(levers)
    if len(settling):
        result.tables["settling"] = settling
    return result
