r"""The seven algorithms on 450 000 steps on the game study's setting, read from its levers' studies.

The game study (``docs/studies/robustness.md``) trained every algorithm on 450 000 steps, 5 seeds each
(``studies/robust_game/game_lever.sh``, shipped by ``studies/robust_game/ship_lever.sh`` into
``studies/robust_game/tables/levers/``):

* RDDPG, RDPG and RARL on the game study's game with the adversary as the slower player
  (``hyperparams/game/rddpg.yml``, the lever ``user_lr_3e-4_bound_0.15_budget_4.5e5``);
* TD3, TD3-DR, PR-MDP and NR-MDP on their recipe with ``n_timesteps: 450000`` (the lever
  ``recipe_budget_4.5e5``).

Each algorithm's folder holds the episodes of the same studies (``studies/robust_game/robust_game.sh``): the
protocol (``protocol_episodes.csv``), the wind at 0.1 N (``wind_episodes.csv``), the fresh attacker at 0.1 N
and at 0.05 N (``attack_episodes.csv``, ``attack05_episodes.csv``) and the :math:`L_2` gain
(``l2_summary.csv``). Each file holds the controller and that one learned policy, under the label its study
gave it; the controller's episodes are the same in every file (the same seeds), so it is read once.

    python studies/robust_game/same_budget.py   # writes docs/_static/same_budget.md, the page's section
"""

from __future__ import annotations

import argparse
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import pandas as pd

from sb3_robust.evaluation.report import percent
from sb3_robust.evaluation.study_table import l2_gain_table
from sb3_robust.reproduce import ALGORITHMS
from sb3_robust.results.compute import (
    FORCES,
    PAPER_BASELINES,
    TRAJECTORIES,
    across_seeds,
    bound_attack_table,
    claim_verdict,
    differences,
    failure_verdict,
    name,
    wind_table,
    worst_force_verdict,
)
from sb3_robust.results.sections import _ci, _f, _indexed_table, _table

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

REPO = Path(__file__).resolve().parents[2]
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


#: the same-budget section's tables, in order, with what each shows
SAME_BUDGET_TABLES = {
    "settling": "Training settles: the final model's cost under +-0.2 N over its best checkpoint's",
    "attack_0.1": "A fresh attacker at the training bound, 0.1 N",
    "heldout": "A held-out attacker at 0.1 N (another attacker seed)",
    "heldout_2": "A third attacker at 0.1 N (attacker seed 2)",
    "attack_0.05": "A fresh attacker at half the training bound, 0.05 N",
    "wind": "Forces that persist, at the training bound (failures · flown cost)",
    "l2": "The empirical L2 gain under the fresh attacker at 0.1 N, from hover",
}


def _protocol_rows(same: SameBudget) -> list[list[Any]]:
    """The controller's pooled cost per trajectory (one model, no seeds), then each algorithm's mean over
    seeds with its interval."""
    protocol = same.episodes["protocol"]

    def failed(own: pd.DataFrame) -> str:
        return percent(own["failed"].mean(), decimals=0, unit=" %")

    controller = protocol[protocol["policy"] == "controller"]
    costs = controller.groupby("trajectory")["cost"].mean()
    rows = [["controller", "", failed(controller), *(_f(costs[t]) for t in TRAJECTORIES)]]
    for algo in [a for a in ALGORITHMS if a in set(protocol["policy"])]:
        own = protocol[protocol["policy"] == algo]
        seeds = same.seeds[same.seeds["algo"] == algo].set_index("trajectory").loc[list(TRAJECTORIES)]
        cells = [f"{_f(r.mean_over_seeds)} {_ci(r.ci_low, r.ci_high)}" for r in seeds.itertuples()]
        rows.append([name(algo), str(own["model"].nunique()), failed(own), *cells])
    return rows


def _shown(folder: Path) -> Path:
    """``folder`` relative to the repository when it is inside it (the page names repository paths)."""
    return folder.resolve().relative_to(REPO) if folder.resolve().is_relative_to(REPO) else folder


def section(same: SameBudget) -> list[str]:
    """The section's Markdown."""
    out = [
        "\n## The seven algorithms on one budget, on the game study's setting\n",
        "Before the default was chosen, every algorithm was trained on 450 000 steps, on the same 5 seeds: "
        "RDDPG, RDPG and RARL on the game study's game with the adversary as the slower player "
        "(`hyperparams/game/rddpg.yml`: the paper's cost up to a positive affine map, eta = 10, the "
        "adversary trained at 0.15 N at a third of the user's rate), and TD3, TD3-DR, PR-MDP and NR-MDP on "
        "their recipe with `n_timesteps: 450000`. Each model is its run's final one, not a chosen "
        f"checkpoint. Every episode is in `{_shown(same.folder)}/` "
        "(`studies/robust_game/same_budget.py` names each folder, `game_lever.sh` and `robust_game.sh` "
        "trained and studied the models); the 500-episode benchmark of each model is in "
        "`studies/robust_game/game_benchmark/`. The protocol here is 100 episodes per trajectory and seed "
        "under uniform +-0.2 N. The comparison on the default's game is the {doc}`../guide/results` page.\n",
    ]
    absent = sorted({a for m in same.missing.values() for a in m}, key=ALGORITHMS.index)
    if absent:
        lacking = "; ".join(
            f"{name(a)}: {', '.join(s for s, m in same.missing.items() if a in m)}" for a in absent
        )
        out.append(f"Not measured yet, so not in the tables below: {lacking}.\n")
    if "protocol" in same.episodes:
        out.append("\n### The paper's protocol\n")
        out.append("Failures pooled over both trajectories; the cost is the mean over seeds of each seed's "
                   "mean, with its 95 % bootstrap interval over seeds.\n")  # fmt: skip
        header = "policy | seeds | failed | Traj (1) cost [95 % CI] | Traj (2) cost [95 % CI]"
        out.append(_table(header, _protocol_rows(same)))
    if same.claims:
        out.append("\n### The claims on one budget\n")
        out.append("Decided as in the claims' section above, on these models.\n")
        rows = [[claim, f"**{verdict}**", numbers] for claim, verdict, numbers in same.claims]
        out.append(_table("claim | verdict | numbers (difference, 95 % CI over seeds)", rows))
    for key, title in SAME_BUDGET_TABLES.items():
        if key in same.tables:
            out.append(f"\n### {title}\n")
            out.append(_indexed_table(same.tables[key]))
    return out


def main() -> None:
    parser = argparse.ArgumentParser(
        description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter
    )
    parser.add_argument("--robustness", default=str(REPO / "studies" / "robust_game" / "tables"))
    parser.add_argument("--out", default=str(REPO / "docs" / "_static" / "same_budget.md"))
    args = parser.parse_args()
    same = load_same_budget(Path(args.robustness))
    if same is None:
        raise SystemExit(f"no lever under {args.robustness}/levers: run studies/robust_game/ship_lever.sh")
    Path(args.out).write_text("\n".join(section(same)) + "\n")
    print(f"wrote {args.out}")


if __name__ == "__main__":
    main()
