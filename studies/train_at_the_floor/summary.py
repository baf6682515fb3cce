"""The fast path's learning table: each run's in-training curve under +-0.2 N, beside today's models.

Each row is one seed of one setting: its final in-training evaluation (the paper's protocol, 50 episodes
per trajectory under +-0.2 N, both trajectories averaged), its best, and the first evaluation with no
failure. Today's models are the committed ones (the recipe's ``trained_agents/recipe/rddpg/``, the default's
``studies/robust_game/tables/levers/adversary_fast/rddpg/``); the others are ``train.sh``'s runs under
``runs/train_at_the_floor/`` (git-ignored).

    python studies/train_at_the_floor/summary.py           # prints the table, writes learning.md
"""

from __future__ import annotations

from pathlib import Path

import pandas as pd

REPO = Path(__file__).resolve().parents[2]
TODAY = "tanh, batch 256, 0.1 updates / step"
BIG_BATCH = "batch 1024, 0.025 updates / step"


def run(name: str) -> str:
    """The curve of ``train.sh``'s setting ``name``, seed ``{seed}``, under ``runs/``."""
    return f"runs/train_at_the_floor/{name}/rddpg_{{seed}}/rddpg/QuadTrack-v0_1/evaluations.csv"


#: (label, the yml it trains, the lever, where its curves are)
SETTINGS = [
    ("recipe, today", "recipe", TODAY, "trained_agents/recipe/rddpg/QuadTrack-v0_{seed}/evaluations.csv"),
    ("recipe, relu", "recipe", "ReLU", run("rddpg_relu")),
    ("recipe, relu + batch 1024", "recipe", f"ReLU, {BIG_BATCH}", run("rddpg_fast")),
    ("default, today", "default", TODAY,
     "studies/robust_game/tables/levers/adversary_fast/rddpg/QuadTrack-v0_{seed}/evaluations.csv"),
    ("default, relu", "default", "ReLU", run("default_relu")),
    ("default, batch 1024", "default", f"tanh, {BIG_BATCH}", run("default_batch_1024")),
    ("default, relu + batch 1024", "default", f"ReLU, {BIG_BATCH}", run("rddpg_game_fast")),
]  # fmt: skip


def row(label: str, yml: str, lever: str, seed: int, curve: Path) -> dict:
    """One seed's final, best and first-flying evaluation under +-0.2 N (both trajectories averaged)."""
    evaluations = pd.read_csv(curve)
    forced = evaluations[evaluations["bound"] == 0.2].groupby("steps")
    cost, failed = forced["mean_cost"].mean(), forced["failure_rate"].mean()
    flying = failed.index[failed == 0]
    return {
        "setting": label, "yml": yml, "lever": lever, "seed": seed, "steps": int(cost.index[-1]),
        "final cost": round(cost.iloc[-1]), "final failed": round(failed.iloc[-1], 3),
        "best cost": round(cost.min()), "first flying at": int(flying[0]) if len(flying) else None,
    }  # fmt: skip


def main() -> None:
    rows = [
        row(label, yml, lever, seed, REPO / pattern.format(seed=seed))
        for label, yml, lever, pattern in SETTINGS
        for seed in range(1, 6)
        if (REPO / pattern.format(seed=seed)).is_file()
    ]
    table = pd.DataFrame(rows).to_markdown(index=False)
    print(table)
    (Path(__file__).parent / "learning.md").write_text(table + "\n")


if __name__ == "__main__":
    main()
