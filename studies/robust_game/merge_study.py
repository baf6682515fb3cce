"""Merge attack studies of the same condition, run on different algorithms, into one study folder.

``python -m sb3_robust.robustness --studies attack_0.05 --algos ...`` run twice on two sets of algorithms
(each run with the controller, the studies' reference) gives two folders of the same condition. This
writes their episodes as one study, with the tables, Markdown and figure the benchmark writes:

    python studies/robust_game/merge_study.py runs/rob_05a/attack_0.05 runs/rob_05b/attack_0.05 \
        --out trained_agents/robustness/attack_0.05

A policy in several folders must have flown the same episodes in each (the controller: the same reset
seeds and the same attacker's seed give the same episodes); it is kept once. Its costs may differ in the
last bits between runs, so they are compared at a relative tolerance, not bit for bit.
"""

from __future__ import annotations

import argparse
from pathlib import Path

import numpy as np
import pandas as pd

from sb3_robust.evaluation.report import prune_for_shipping
from sb3_robust.evaluation.study_table import write_attack_tables

#: the episode's identity in a study's episodes.csv; a policy's rows in two runs must agree on these
EPISODE_KEYS = ["trajectory", "attack", "policy", "model", "episode", "reset_seed"]


def _episodes_of(table: pd.DataFrame, policy: str) -> pd.DataFrame:
    """``policy``'s rows of ``table`` in episode order, so that two runs' rows compare line by line."""
    return table[table["policy"] == policy].sort_values(EPISODE_KEYS).reset_index(drop=True)


def merge(tables: list[pd.DataFrame], rtol: float = 1e-3) -> pd.DataFrame:
    """The episodes of ``tables`` as one table; a policy in several is kept from the first, once checked.

    :raises ValueError: when a policy in two tables flew other episodes, failed others, or at other costs.
    """
    merged = tables[0]
    for table in tables[1:]:
        shared = sorted(set(table["policy"]) & set(merged["policy"]))
        for policy in shared:
            first, again = _episodes_of(merged, policy), _episodes_of(table, policy)
            same = (
                len(first) == len(again)
                and first[EPISODE_KEYS].equals(again[EPISODE_KEYS])
                and first["failed"].equals(again["failed"])
                and np.allclose(first["cost"], again["cost"], rtol=rtol)
            )
            if not same:
                raise ValueError(
                    f"policy {policy!r} flew other episodes in two of the studies (another condition, "
                    "episode count or seed): merge only runs of one condition with the same --study-episodes"
                )
        merged = pd.concat([merged, table[~table["policy"].isin(shared)]], ignore_index=True)
    return merged


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("studies", nargs="+", type=Path, help="study folders, each with its episodes.csv")
    parser.add_argument("--out", type=Path, required=True, help="the merged study's folder")
    parser.add_argument("--seed", type=int, default=0, help="the bootstrap CIs' seed (the benchmark's: 0)")
    args = parser.parse_args()
    missing = [str(s) for s in args.studies if not (s / "episodes.csv").is_file()]
    if missing:
        parser.error(f"no episodes.csv in {', '.join(missing)}: give the folders of finished studies")
    table = merge([pd.read_csv(s / "episodes.csv") for s in args.studies])
    args.out.mkdir(parents=True, exist_ok=True)
    write_attack_tables(args.out, table, args.seed)
    prune_for_shipping(args.out)  # as make robustness ships a study: its CSVs and PNGs only
    commands = [(s / "command.txt").read_text().strip() for s in args.studies if (s / "command.txt").exists()]
    studies = " ".join(map(str, args.studies))
    merged_by = f"python studies/robust_game/merge_study.py {studies} --out {args.out}"
    (args.out / "command.txt").write_text("\n".join([*commands, merged_by]) + "\n")
    print(f"{len(table)} episodes of {table['policy'].nunique()} policies in {args.out}")


if __name__ == "__main__":
    main()
