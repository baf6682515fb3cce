"""The empirical L2 gain under a fresh attacker, per policy over seeds, against the training's eta.

Reads the ``summary.csv`` of one or more benchmarks' ``l2`` studies
(``python -m sb3_robust.benchmark ... --studies l2``): per model the attacker's gain over a run from hover
that did not crash, and whether it crashed. A crashed run's gain measures how soon the drone fell, so it is
counted, not averaged. The issue's bar: RDDPG's gain is at most eta and below TD3's and PR-MDP's, each
difference's bootstrap CI over seeds below zero.

    python studies/robust_game/l2_table.py studies/robust_game/tables/l2_0.1/summary.csv --eta 10 \
        --reference rddpg_game --out docs/_static/l2_0.1.md

Several summaries (another study's models against the same attacker budget and runs) are read as one, a
policy already read (the controller) kept from the first; each ``--reference`` gets its differences.
"""

from __future__ import annotations

import argparse
from pathlib import Path

import pandas as pd

from sb3_robust.evaluation.stats import difference_ci
from sb3_robust.evaluation.study_table import l2_gain_table


def gain_table(summary: pd.DataFrame, eta: float) -> pd.DataFrame:
    """Per policy: the attacker's gain by seed (``crash`` for a crashed run), mean, max, within eta."""
    table = l2_gain_table(summary, eta)
    return table[["gain by seed", "crashed", "mean gain, flown", "max gain, flown",
                  f"every seed flies within eta = {eta:g}"]]  # fmt: skip


def differences(summary: pd.DataFrame, reference: str) -> pd.DataFrame:
    """The reference's mean gain minus each other policy's, over the seeds that flew, with a bootstrap CI."""
    flown = summary[~summary["attack_crashed"].astype(bool)]
    mine = flown.loc[flown["policy"] == reference, "attack_gain"].to_numpy()
    rows = []
    for policy, group in flown.groupby("policy", sort=False):
        if policy == reference:
            continue
        theirs = group["attack_gain"].to_numpy()
        low, high = difference_ci(mine, theirs)
        rows.append(
            {
                "policy": policy,
                f"{reference} minus it": f"{mine.mean() - theirs.mean():.1f}",
                "95 % CI": f"[{low:.1f}, {high:.1f}]",
                "below zero": bool(high < 0),
            }
        )
    return pd.DataFrame(rows).set_index("policy")


def read_summaries(paths: list[Path]) -> pd.DataFrame:
    """The summaries as one table; a policy found in an earlier file is not read again from a later one."""
    parts: list[pd.DataFrame] = []
    seen: set[str] = set()
    for path in paths:
        summary = pd.read_csv(path)
        parts.append(summary[~summary["policy"].isin(seen)])
        seen |= set(summary["policy"])
    return pd.concat(parts, ignore_index=True)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("summaries", nargs="+", type=Path, help="the l2 studies' summary.csv files")
    parser.add_argument("--eta", type=float, default=10.0, help="the training's eta (the paper's 10)")
    parser.add_argument("--reference", nargs="+", default=["rddpg_game"], help="the policies compared")
    parser.add_argument("--out", type=Path)
    args = parser.parse_args()
    summary = read_summaries(args.summaries)
    missing = sorted(set(args.reference) - set(summary["policy"]))
    if missing:
        parser.error(
            f"--reference {' '.join(missing)}: not a policy of the summaries; they hold "
            f"{', '.join(summary['policy'].unique())}"
        )
    text = gain_table(summary, args.eta).to_markdown() + "\n\nOver the seeds whose attacked run flew:\n"
    for reference in args.reference:
        text += "\n" + differences(summary, reference).to_markdown() + "\n"
    print(text)
    if args.out:
        args.out.write_text(text)


if __name__ == "__main__":
    main()
