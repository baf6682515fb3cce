#!/usr/bin/env bash
# The comparison on the paper's game, shipped into trained_agents/game/ in the layout that
# `make reproduce SHIPPED=trained_agents/game REPRODUCE_ARGS=--game` reads: each grid point's final model
# with the benchmark a reproduce trial runs on it (the protocol and nominal, 500 episodes per trajectory),
# from the runs of benchmarks/game_lever.sh that reproduce --game trains bit for bit (docs/guide/zoo.md):
# RDDPG, RDPG and RARL on the game yml (the lever user_lr_3e-4_bound_0.15_budget_4.5e5, the game yml's
# settings), the others on their recipe at 450 000 steps (recipe_budget_4.5e5). A grid point already
# shipped is skipped; about 30 s of one core each.
#
#   bash benchmarks/ship_game.sh
set -euo pipefail
cd "$(dirname "$0")/.."
PY=${PY:-.venv/bin/python}
TO=trained_agents/game
declare -A LEVER=([rddpg]=user_lr_3e-4_bound_0.15_budget_4.5e5 [rdpg]=user_lr_3e-4_bound_0.15_budget_4.5e5
    [rarl]=user_lr_3e-4_bound_0.15_budget_4.5e5 [td3]=recipe_budget_4.5e5 [td3_dr]=recipe_budget_4.5e5
    [prmdp]=recipe_budget_4.5e5 [nrmdp]=recipe_budget_4.5e5)
for algo in rddpg rdpg rarl td3 td3_dr prmdp nrmdp; do
    for seed in 1 2 3 4 5; do
        [[ -f $TO/$algo/QuadTrack-v0_$seed/benchmark/nominal/summary.csv ]] && continue
        run=runs/levers/${LEVER[$algo]}/${algo}_$seed/$algo/QuadTrack-v0_1
        [[ -f $run/QuadTrack-v0.zip ]] || { echo "no run $run: train it with benchmarks/game_lever.sh" >&2; exit 2; }
        # what a reproduce --game trial runs on its final model (sb3_robust.reproduce.benchmark_command)
        $PY -m sb3_robust.benchmark "$algo:$run/QuadTrack-v0.zip" --episodes 500 --studies nominal \
            --out "$run/benchmark" --no-progress >"$run/benchmark.log" 2>&1
        $PY -m sb3_robust.zoo.ship "$run" --to $TO --model final
    done
done
