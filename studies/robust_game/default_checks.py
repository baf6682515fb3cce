"""The shipped default's measures against the issue's goals, per seed, beside the two controllers.

Reads what ``default_checks.sh`` wrote (``runs/default_checks/``, or the copies kept in
``studies/robust_game/default_checks/``) and the default's first studies in ``trained_agents/rddpg/``:

* the benchmark of each seed (the paper's protocol and nominal, 500 episodes per trajectory);
* the fresh attackers at 0.1 N (seeds 0, 1 and 2: the first one is ``attack_episodes.csv``) and at 0.05 N,
  Traj (1), 20 episodes per policy and model;
* the empirical L2 gain under the attacker at 0.1 N, from hover.

    python studies/robust_game/default_checks.py          # prints the table: docs/_static/default_checks.md
    python studies/robust_game/default_checks.py --keep   # also copies the small tables from runs/
"""

from __future__ import annotations

import argparse
import shutil
from pathlib import Path

import pandas as pd

REPO = Path(__file__).resolve().parents[2]
DEFAULT = REPO / "trained_agents" / "rddpg"
RUNS = REPO / "runs" / "default_checks"
KEPT = Path(__file__).resolve().parent / "default_checks"
#: attack study -> its episodes, relative to runs/default_checks/ (or to the kept copies)
ATTACKS = {
    "attacker 0, 0.1 N": None,  # the first attacker: trained_agents/rddpg/attack_episodes.csv
    "attacker 1, 0.1 N": "attack_s1/attack/episodes.csv",
    "attacker 2, 0.1 N": "attack_s2/attack/episodes.csv",
    "attacker 0, 0.05 N": "attack05/attack/episodes.csv",
}
L2 = "l2/l2/summary.csv"
POLICY = "rddpg_default"


def _table(relative: str) -> Path | None:
    for root in (RUNS, KEPT):
        if (root / relative).is_file():
            return root / relative
    return None


def benchmark_rows() -> pd.DataFrame:
    """Per seed: the protocol's and nominal's mean cost per trajectory and their failed episodes."""
    rows = {}
    for seed in range(1, 6):
        row = {}
        for condition in ("protocol", "nominal"):
            path = DEFAULT / f"QuadTrack-v0_{seed}" / "benchmark" / condition / "episodes.csv"
            episodes = pd.read_csv(path)
            means = episodes.groupby("trajectory")["cost"].mean()
            row[f"{condition} (1) / (2)"] = f"{means['traj1']:.0f} / {means['traj2']:.0f}"
            row[f"{condition} failed"] = int(episodes["failed"].sum())
        rows[seed] = row
    return pd.DataFrame.from_dict(rows, orient="index")


def attack_rows() -> tuple[pd.DataFrame, dict[str, str]]:
    """Per seed and attacker: failed of 20 and the mean cost; and each policy's line for the controllers."""
    per_seed, controllers = {}, {}
    for name, relative in ATTACKS.items():
        path = DEFAULT / "attack_episodes.csv" if relative is None else _table(relative)
        if path is None:
            continue
        episodes = pd.read_csv(path).query("attack == 'td3'")
        mine = episodes[episodes["policy"] == POLICY].groupby("model")
        per_seed[name] = [f"{int(group['failed'].sum())} / {group['cost'].mean():.0f}" for _, group in mine]
        others = episodes[episodes["policy"] != POLICY].groupby("policy")
        controllers[name] = ", ".join(
            f"{policy} {int(g['failed'].sum())} / {g['cost'].mean():.0f}" for policy, g in others
        )
    table = pd.DataFrame(per_seed, index=range(1, 6))
    return table.rename(columns=lambda c: f"{c}: failed / cost"), controllers


def l2_rows() -> tuple[pd.DataFrame | None, list[str]]:
    """Per seed: the L2 gain from hover under the attacker and under the 0.5 Hz sinusoid at 0.1 N; and a
    line for each controller."""
    path = _table(L2)
    if path is None:
        return None, []
    summary = pd.read_csv(path)
    mine = summary[summary["policy"] == POLICY].reset_index(drop=True)
    attacked = [
        "crash" if crashed else f"{gain:.1f}"
        for gain, crashed in zip(mine["attack_gain"], mine["attack_crashed"].astype(bool), strict=True)
    ]
    sinusoid = [f"{gain:.1f}" for gain in mine["peak_sinusoid_gain"]]
    columns = {"L2 gain, attacker 0.1 N": attacked, "L2 gain, 0.5 Hz sinusoid 0.1 N": sinusoid}
    controllers = [
        f"- L2 gain, {row.policy}: attacker {row.attack_gain:.1f}, sinusoid {row.peak_sinusoid_gain:.1f}"
        for row in summary[summary["policy"] != POLICY].itertuples()
    ]
    return pd.DataFrame(columns, index=range(1, 6)), controllers


def keep() -> None:
    """Copy the small tables of runs/default_checks/ beside this script (they are committed)."""
    for relative in [r for r in ATTACKS.values() if r] + [L2]:
        source = RUNS / relative
        if source.is_file():
            target = KEPT / relative
            target.parent.mkdir(parents=True, exist_ok=True)
            shutil.copyfile(source, target)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--keep", action="store_true", help="copy the small tables from runs/ first")
    args = parser.parse_args()
    if args.keep:
        keep()
    attacks, controllers = attack_rows()
    l2, l2_controllers = l2_rows()
    parts = [benchmark_rows(), attacks] + ([l2] if l2 is not None else [])
    table = pd.concat(parts, axis=1).rename_axis("seed")
    lines = [table.to_markdown(), ""]
    lines += [
        f"- {name}, the controllers (failed / cost): {line}" for name, line in controllers.items() if line
    ]
    lines += l2_controllers
    text = "\n".join(lines) + "\n"
    print(text)
    (REPO / "docs" / "_static" / "default_checks.md").write_text(text)


if __name__ == "__main__":
    main()
