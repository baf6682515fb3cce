"""The tables of docs/studies/robustness.md from ``studies/robust_game/robust_game.sh``'s outputs in
``runs/game/``.

For each study (the wind at 0.1 N, the paper's protocol at +-0.2 N, the fresh attacker at 0.1 N), per
policy: the failure rate pooled over its seeds and episodes, the worst seed's, and the mean cost of the
episodes that flew to the end (a failed episode's cost holds the failure penalty, so it is left out).

    python studies/robust_game/robust_game_report.py 1 2 3     # the seeds robust_game.sh ran; the table
    python studies/robust_game/robust_game_report.py --merge-wind 1_2_3 4_5   # wind run on seed groups
    python studies/robust_game/robust_game_report.py 1 2 3 4 5 --runs runs/levers/user_lr_3e-4 \
        --table docs/_static/robust_game_user_lr.md       # a lever's (LEVER=... robust_game.sh)
"""

from __future__ import annotations

import argparse
from pathlib import Path

import pandas as pd

from sb3_robust.evaluation.report import percent

ROOT = Path(__file__).resolve().parents[2]
GAME = ROOT / "runs" / "game"
TABLE = ROOT / "docs" / "_static" / "robust_game.md"
ORDER = ["controller", "rddpg_game", "rddpg", "td3"]


def seed_failures(episodes: pd.DataFrame, keys: list[str]) -> pd.Series:
    """The failed fraction of each (``keys``, policy, model): one model per seed."""
    return episodes.groupby([*keys, "policy", "model"], sort=False)["failed"].mean()


def per_policy(episodes: pd.DataFrame, keys: list[str]) -> pd.DataFrame:
    """Failures pooled and by worst seed, and the flown episodes' mean cost, per ``keys`` and policy."""
    groups = [*keys, "policy"]
    table = episodes.groupby(groups, sort=False).agg(failed=("failed", "mean"), episodes=("failed", "size"))
    table["worst_seed_failed"] = seed_failures(episodes, keys).groupby(level=groups, sort=False).max()
    table["flown_cost"] = episodes[~episodes["failed"]].groupby(groups, sort=False)["cost"].mean()
    table = table.reset_index()
    table["policy"] = pd.Categorical(table["policy"], [p for p in ORDER if p in set(table["policy"])])
    return table.sort_values([*keys, "policy"])


def by_seed(episodes: pd.DataFrame, keys: list[str], seeds: list[int]) -> str:
    """The failed fraction of each learned policy's seeds, one column per (policy, seed)."""
    rates = seed_failures(episodes[episodes["policy"] != "controller"], keys).map(_percent)
    wide = rates.unstack(["policy", "model"])
    wide.columns = [f"{policy} {seeds[model]}" for policy, model in wide.columns]
    ordered = [f"{p} {s}" for p in ORDER for s in seeds if f"{p} {s}" in wide.columns]
    return wide[ordered].reset_index().to_markdown(index=False)


def _percent(rate: float) -> str:
    return percent(rate, decimals=0, unit=" %")  # a rate that is not 0 never reads as 0


def _markdown(table: pd.DataFrame, keys: list[str]) -> str:
    """One row per ``keys``, one column per policy: "failed (worst seed) · flown cost"."""
    cells = table.assign(
        cell=[
            f"{_percent(r.failed)} ({_percent(r.worst_seed_failed)}) · {r.flown_cost:.0f}"
            for r in table.itertuples()
        ]
    )
    wide = cells.pivot(index=keys, columns="policy", values="cell")
    return wide.reset_index().to_markdown(index=False)


def _study_seeds(runs: Path, study: str, seeds: list[int]) -> list[int] | None:
    """The longest leading run of ``seeds`` that has a ``<study>_<tag>`` folder (``None`` if none)."""
    for n in range(len(seeds), 0, -1):
        if (runs / f"{study}_{'_'.join(map(str, seeds[:n]))}").is_dir():
            return seeds[:n]
    return None


def report(runs: Path, seeds: list[int]) -> str:
    parts = [
        f"Final models of each learned policy (`{runs.relative_to(ROOT)}/`). Each cell: the failed episodes "
        "pooled over seeds (the worst seed's) · the mean cost of the episodes that flew to the end.\n"
    ]
    studies = {
        "wind": ("Wind at 0.1 N, both trajectories, 20 episodes per condition, trajectory and seed",
                 "episodes.csv", ["condition"]),
        "protocol": ("The paper's protocol, i.i.d. +-0.2 N, 100 episodes per trajectory and seed",
                     "protocol/episodes.csv", ["trajectory"]),
        "attack": ("A fresh 10 000-step TD3 attacker at 0.1 N, Traj (1), 20 episodes per seed",
                   "attack/episodes.csv", ["attack", "trajectory"]),
        "attack05": ("A fresh 10 000-step TD3 attacker at 0.05 N, Traj (1), 20 episodes per seed",
                     "attack/episodes.csv", ["attack", "trajectory"]),
    }  # fmt: skip
    for study, (title, file, keys) in studies.items():
        ran = _study_seeds(runs, study, seeds)
        if ran is None or not (runs / f"{study}_{'_'.join(map(str, ran))}" / file).is_file():
            continue
        episodes = pd.read_csv(runs / f"{study}_{'_'.join(map(str, ran))}" / file)
        table = _markdown(per_policy(episodes, keys), keys)
        parts.append(f"**{title}; seeds {', '.join(map(str, ran))}**\n\n{table}\n")
        parts.append(f"Failed episodes by seed:\n\n{by_seed(episodes, keys, ran)}\n")
    return "\n".join(parts)


def merge_wind(runs: Path, groups: list[str]) -> list[int]:
    """One ``wind_<all seeds>`` table from studies run on groups of seeds (``1_2_3``, ``4_5``), in order."""
    tables: list[pd.DataFrame] = []
    seeds: list[int] = []
    for group in groups:
        table = pd.read_csv(runs / f"wind_{group}" / "episodes.csv")
        learned = table["policy"] != "controller"
        table.loc[learned, "model"] += len(seeds)  # each group's models follow the earlier groups'
        tables.append(table if not seeds else table[learned])  # the controller once
        seeds += [int(seed) for seed in group.split("_")]
    folder = runs / f"wind_{'_'.join(map(str, seeds))}"
    folder.mkdir(exist_ok=True)
    pd.concat(tables, ignore_index=True).to_csv(folder / "episodes.csv", index=False)
    return seeds


def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(
        description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter
    )
    parser.add_argument("seeds", nargs="*", type=int)
    parser.add_argument("--merge-wind", nargs="+", metavar="GROUP", help="e.g. 1_2_3 4_5: their wind studies")
    parser.add_argument("--runs", type=Path, default=GAME, help="robust_game.sh's output (default runs/game)")
    parser.add_argument("--table", type=Path, default=TABLE, help="the Markdown file written")
    args = parser.parse_args(argv)
    runs = args.runs.resolve()
    text = report(runs, merge_wind(runs, args.merge_wind) if args.merge_wind else args.seeds)
    args.table.write_text(text)
    print(text)


if __name__ == "__main__":
    main()
