"""The third claim, "RDDPG is the most robust learned policy under the worst force within its bound",
tested on models trained apart from the shipped ones (a lever and the baselines on its budget).

The results page tests it on the shipped recipe models (``sb3_robust.results.compute.worst_force_verdict``:
the fresh attacker's failure rate per seed, a 95 % bootstrap interval over seeds of each difference).
This applies the same test to attack studies run in separate folders, each policy named by its label:

    L=studies/robust_game/tables/levers
    python studies/robust_game/worst_force_claim.py --reference rddpg_budget \
        rddpg_budget=$L/user_lr_3e-4_bound_0.15_budget_4.5e5/attack_episodes.csv:rddpg_game \
        td3_budget=$L/recipe_budget_4.5e5/td3/attack_episodes.csv:td3_budget
"""

from __future__ import annotations

import argparse
from pathlib import Path

import pandas as pd

from sb3_robust.results.compute import worst_force_verdict


def read_policies(specs: list[str]) -> pd.DataFrame:
    """``label=episodes.csv:policy`` each: that policy's episodes of that file, named ``label``."""
    parts = []
    for spec in specs:
        label, _, rest = spec.partition("=")
        path, _, policy = rest.rpartition(":")
        if not (label and path and policy):
            raise SystemExit(f"{spec!r}: write each policy as label=episodes.csv:policy")
        if not Path(path).is_file():
            raise SystemExit(f"{path}: no such episodes file (a finished attack study's episodes.csv)")
        episodes = pd.read_csv(path)
        if policy not in set(episodes["policy"]):
            known = ", ".join(sorted(set(episodes["policy"])))
            raise SystemExit(f"{path} has no policy {policy!r}; it has {known}")
        parts.append(episodes[episodes["policy"] == policy].assign(policy=label))
    return pd.concat(parts, ignore_index=True)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("policies", nargs="+", help="label=episodes.csv:policy, one per policy compared")
    parser.add_argument("--reference", required=True, help="the label of the claim's RDDPG")
    args = parser.parse_args()
    episodes = read_policies(args.policies)
    if args.reference not in set(episodes["policy"]):
        parser.error(f"--reference {args.reference!r} is none of the labels given")
    verdict, numbers = worst_force_verdict(episodes, args.reference)
    print(f"{verdict}: {numbers}")


if __name__ == "__main__":
    main()
