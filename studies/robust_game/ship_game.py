"""The game study's comparison at 450 000 steps, its benchmark tables kept in
``studies/robust_game/game_benchmark/``.

Each grid point is shipped as a ``make reproduce`` trial ships one: the run's final model, with the trial's
own benchmark on it (``sb3_robust.reproduce.benchmark_command``: the protocol and nominal, 500 episodes per
trajectory). The runs are ``studies/robust_game/game_lever.sh``'s: RDDPG, RDPG and RARL on the game study's
setting with the slower adversary (``studies/robust_game/hyperparams/``), the others on their recipe at
450 000 steps. A grid point already shipped is skipped; about 30 s of one core each.

    python studies/robust_game/ship_game.py
"""

from __future__ import annotations

import argparse
from pathlib import Path

from sb3_robust import reproduce
from sb3_robust.zoo.ship import chosen_model, ship_run

#: the lever of studies/robust_game/game_lever.sh whose runs each algorithm's grid points are
GAME_LEVER, RECIPE_LEVER = "user_lr_3e-4_bound_0.15_budget_4.5e5", "recipe_budget_4.5e5"
LEVER_OF = {a: GAME_LEVER if a in reproduce.GAME_ALGORITHMS else RECIPE_LEVER for a in reproduce.ALGORITHMS}


def lever_run(algo: str, seed: int, levers: Path = Path("runs/levers")) -> Path:
    """The rl-zoo3 run of ``game_lever.sh`` that is grid point (``algo``, ``seed``)."""
    return levers / LEVER_OF[algo] / f"{algo}_{seed}" / algo / f"{reproduce.ENV}_1"


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    folder = Path(__file__).resolve().parent / "game_benchmark"
    parser.add_argument("--to", type=Path, default=folder, help="the shipped folder")
    parser.add_argument("--algos", nargs="+", default=list(reproduce.ALGORITHMS))
    parser.add_argument("--seeds", nargs="+", type=int, default=list(reproduce.SEEDS))
    args = parser.parse_args()
    trial = reproduce.parse_args([])  # what a make reproduce trial evaluates and ships
    for algo in args.algos:
        for seed in args.seeds:
            shipped = reproduce.shipped_folder(args.to, algo, seed)
            if (shipped / "benchmark" / "nominal" / "summary.csv").is_file():
                continue
            run = lever_run(algo, seed)
            if not (run / f"{reproduce.ENV}.zip").is_file():
                raise SystemExit(f"no finished run {run}: train it with studies/robust_game/game_lever.sh")
            model = chosen_model(run, trial.model, reproduce.ENV)
            command = reproduce.benchmark_command(algo, model, run / "benchmark", trial)
            reproduce._run(command, run / "benchmark.log")
            print(f"{run} -> {ship_run(run, args.to, reproduce.ENV, trial.model)}", flush=True)


if __name__ == "__main__":
    main()
