"""One row per lever of the game yml: its final models against the wind, the protocol and the attacker.

Read from the committed episodes (``studies/robust_game/tables/game/`` for the game yml,
``studies/robust_game/tables/levers/<lever>/`` for each lever, ``studies/robust_game/ship_lever.sh``), so
that the table is rebuilt from the repository alone:

    python studies/robust_game/levers_summary.py --out docs/_static/levers_summary.md
"""

from __future__ import annotations

import argparse
from pathlib import Path

import pandas as pd

from sb3_robust.evaluation.report import percent

ROOT = Path(__file__).resolve().parents[2]
TABLES = ROOT / "studies" / "robust_game" / "tables"
#: the recipe's robustness studies (make robustness on the recipe's models)
RECIPE = ROOT / "studies" / "recipe_comparison" / "robustness"
#: the wind's five hardest conditions for the learned policies (docs/studies/robustness.md)
HARDEST = ("constant", "gusts 0.5 s", "gusts 2 s", "sine 0.2 Hz", "sine 0.5 Hz")
#: a lever's policies as robust_game.sh labels them (LABEL), and what each is beside the lever's name
POLICIES = {
    "rddpg_game": "",
    "td3_game": " = TD3 on the game's reward",
    "td3_budget": " = the recipe's TD3 on 450 000 steps",
    "prmdp_budget": " = the recipe's PR-MDP on 450 000 steps",
    "td3_dr_budget": " = the recipe's TD3-DR on 450 000 steps",
    "nrmdp_budget": " = the recipe's NR-MDP on 450 000 steps",
    "rdpg_game": " = RDPG on the game yml's game",
    "rarl_game": " = RARL on the game yml's game",
}
# what the game yml (studies/robust_game/hyperparams/rddpg.yml) was when each lever was the yml
GAME_YML = {"user_lr_3e-4": " = the game yml before the budget lever",
            "user_lr_3e-4_bound_0.15_budget_4.5e5": " = the game yml"}  # fmt: skip


def _pct(rate: float) -> str:
    return percent(rate, decimals=0, unit=" %")


def _episodes(path: Path, policy: str) -> pd.DataFrame | None:
    if not path.is_file():
        return None
    episodes = pd.read_csv(path)
    episodes = episodes[episodes["policy"] == policy]
    return episodes if len(episodes) else None


def lever_row(folder: Path, policy: str = "rddpg_game") -> dict[str, str]:
    """The cells of ``policy``'s models in ``folder``: each a pooled rate or cost."""
    row: dict[str, str] = {}
    _learned = lambda path: _episodes(path, policy)  # noqa: E731
    wind = _learned(folder / "wind_episodes.csv")
    if wind is not None:
        per_seed = wind.groupby(["model", "condition"])["failed"].mean().unstack()
        hardest = wind[wind["condition"].isin(HARDEST)]
        row["seeds that fail no wind episode"] = (
            f"{int((per_seed.max(axis=1) == 0).sum())} of {len(per_seed)}"
        )
        row["wind, failed per seed (worst condition)"] = ", ".join(_pct(r) for r in per_seed.max(axis=1))
        row["wind, five hardest: failed, pooled"] = _pct(hardest["failed"].mean())
        row["wind, five hardest: flown cost"] = f"{hardest.loc[~hardest['failed'], 'cost'].mean():.0f}"
    protocol = _learned(folder / "protocol_episodes.csv")
    if protocol is not None:
        seeds = protocol["model"].nunique()
        flown = protocol[~protocol["failed"]].groupby("trajectory")["cost"].mean()
        row["±0.2 N: failed"] = f"{_pct(protocol['failed'].mean())} ({seeds} models)"
        row["±0.2 N: flown cost, Traj (1) / (2)"] = " / ".join(f"{c:.0f}" for c in flown)
    for study, label in (("attack", "0.1 N"), ("attack05", "0.05 N")):
        attack = _learned(folder / f"{study}_episodes.csv")
        if attack is not None:
            row.update(attack_cells(attack, label))
    return row


def attack_cells(attack: pd.DataFrame, label: str) -> dict[str, str]:
    """The fresh attacker's failures by seed and the cost of the episodes that flew, at ``label``'s bound."""
    attacked = attack[attack["attack"] == "td3"]
    by_seed = attacked.groupby("model")["failed"].mean()
    flown = attacked.loc[~attacked["failed"], "cost"]
    return {
        f"attacker {label}: failed by seed": ", ".join(f"{100 * r:.0f}" for r in by_seed) + " %",
        f"attacker {label}: flown cost": f"{flown.mean():.0f}" if len(flown) else "all failed",
    }


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--out", type=Path)
    args = parser.parse_args()
    game = TABLES / "game"
    columns = {"controller": lever_row(game, "controller"), "the recipe's TD3": lever_row(game, "td3"),
               "the recipe's RDDPG": lever_row(game, "rddpg"),
               "the first game yml (user at 1e-3)": lever_row(game)}  # fmt: skip
    # the recipe's models under the attacker: all 5 seeds of make robustness --studies attack_0.1
    recipe_attack = pd.read_csv(RECIPE / "attack_0.1" / "episodes.csv")
    for label, policy in (
        ("controller", "controller"),
        ("the recipe's TD3", "td3"),
        ("the recipe's RDDPG", "rddpg"),
    ):
        columns[label].update(attack_cells(recipe_attack[recipe_attack["policy"] == policy], "0.1 N"))
    for folder in sorted(f for f in (TABLES / "levers").glob("*") if f.is_dir()):
        # RDDPG's studies in the lever's folder; another algorithm's in its own (robust_game.sh's ALGO)
        for studies in (folder, *sorted(f for f in folder.glob("*") if f.is_dir())):
            for policy, what in POLICIES.items():
                if row := lever_row(studies, policy):
                    label = f"`{folder.name}`" + what
                    yml = GAME_YML.get(folder.name, "") if policy == "rddpg_game" else ""
                    columns[label + yml] = row
    table = pd.DataFrame(columns).fillna("")
    text = (
        "Final models, seeds 1 to 5 unless a cell says otherwise; wind at 0.1 N (20 episodes per condition, "
        "trajectory and seed), the protocol at ±0.2 N, the fresh 10 000-step attacker on Traj (1) (20 "
        "episodes per seed). Flown cost: the mean over the episodes that flew to the end.\n\n"
        + table.rename_axis("").reset_index().to_markdown(index=False)
        + "\n"
    )
    print(text)
    if args.out:
        args.out.write_text(text)


if __name__ == "__main__":
    main()
