"""Each lever's in-training curves (``evaluations.csv``) as the robustness page tables them.

Per seed: the cost under +-0.2 N (mean of Traj (1) and (2), 50 episodes each) and the failed fraction at
every 50 000 steps from the adversary's start to the run's budget, the best checkpoint, and whether the
run settles (its final cost within 10 % of its best, the issue's bar).

    python studies/robust_game/lever_curves.py "the game yml=studies/robust_game/tables/game/rddpg" \
        "user_lr_3e-4=runs/levers/user_lr_3e-4" --out docs/_static/lever_curves.md
"""

from __future__ import annotations

import argparse
from pathlib import Path

import pandas as pd
from same_budget import SETTLES, best_checkpoint, protocol_curve

#: the adversary starts learning here (the game yml's FreezeAdversary); the rows go every ROW_STEPS from it
ADVERSARY_START = 100_000
ROW_STEPS = 50_000


def seed_curves(folder: Path) -> pd.DataFrame:
    """One row per (seed, checkpoint) of the RDDPG or TD3 runs under ``folder``, at +-0.2 N."""
    rows, runs = [], {}
    for path in sorted(folder.glob("**/evaluations.csv")):
        # game_lever.sh's <algo>_<seed>/<algo>/QuadTrack-v0_1/, or the shipped <algo>/QuadTrack-v0_<seed>/
        lever_layout = path.parents[2].name.rsplit("_", 1)[0] == path.parents[1].name
        seed = (path.parents[2] if lever_layout else path.parent).name.rsplit("_", 1)[-1]
        if seed in runs:
            raise SystemExit(
                f"{folder} holds two runs of seed {seed} ({runs[seed]}, {path.parent}): give the folder of "
                "one algorithm's runs (a shipped lever's <lever>/<algo>/)"
            )
        runs[seed] = path.parent
        curve = protocol_curve(path)
        rows += [{"seed": int(seed), "steps": s, **r} for s, r in curve.iterrows()]
    if not rows:
        raise SystemExit(f"no evaluations.csv under {folder}: give a folder of finished runs")
    return pd.DataFrame(rows)


def table(curves: pd.DataFrame) -> str:
    def cell(r: pd.Series) -> str:
        return f"{r['mean_cost']:.0f}, {100 * r['failure_rate']:.0f} %"

    out = {}
    for seed, curve in curves.groupby("seed"):
        curve = curve.set_index("steps").sort_index()
        best, ratio = best_checkpoint(curve)
        final = curve.index.max()
        rows = range(ADVERSARY_START, final + 1, ROW_STEPS)
        column = {f"{s:,}".replace(",", " "): cell(curve.loc[s]) for s in rows if s in curve.index}
        column["best (steps)"] = f"{curve.loc[best, 'mean_cost']:.0f} ({best // 1000}k)"
        column["final / best"] = f"{ratio:.2f}" + (" settles" if ratio <= SETTLES else "")
        out[f"seed {seed}"] = column
    return pd.DataFrame(out).rename_axis("steps").reset_index().to_markdown(index=False)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("runs", nargs="+", help="label=folder (a lever's runs, or a shipped layout)")
    parser.add_argument("--out", type=Path, help="also write the tables to this Markdown file")
    args = parser.parse_args()
    parts = []
    for run in args.runs:
        label, _, folder = run.rpartition("=")
        parts.append(f"**{label or folder}** (`{folder}`)\n\n{table(seed_curves(Path(folder)))}\n")
    text = "\n".join(parts)
    print(text)
    if args.out:
        args.out.write_text(text)


if __name__ == "__main__":
    main()
