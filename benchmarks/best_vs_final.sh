#!/usr/bin/env bash
# The best in-training checkpoint (best_model.zip) of each seed against its final model, for the game yml
# (the budget lever) and the force lever: the wind at 0.1 N, the protocol and the fresh attacker at 0.1 N,
# with the same commands and seeds as benchmarks/robust_game.sh's studies of the final models, so that the
# episodes pair up (common random numbers; the controller's are equal in both). Needs the levers' run
# folders (benchmarks/game_lever.sh). Resumable by done/; about 35 min of one core.
# docs/guide/robustness.md, "Why the game does not settle".
#
#   bash benchmarks/best_vs_final.sh
set -euo pipefail
cd "$(dirname "$0")/.."
PY=${PY:-.venv/bin/python}
OUT=${OUT:-runs/best_vs_final}
mkdir -p $OUT
for lever in user_lr_3e-4_bound_0.15_budget_4.5e5 force_estimate; do
    tag=$([[ $lever == force_estimate ]] && echo force || echo game)
    models=()
    for s in 1 2 3 4 5; do models+=("rddpg_${tag}_best=rddpg:runs/levers/$lever/rddpg_$s/rddpg/QuadTrack-v0_1/best_model.zip"); done
    if [[ ! -d $OUT/wind_$tag/done ]]; then
        $PY -m sb3_robust.evaluation.wind controller "${models[@]}" --bound 0.1 --episodes 20 --out $OUT/wind_$tag >$OUT/wind_$tag.log 2>&1
        mkdir -p $OUT/wind_$tag/done; echo "$(date -u +%FT%TZ) wind $tag" >>$OUT/log.txt
    fi
    if [[ ! -d $OUT/protocol_$tag/done ]]; then
        $PY -m sb3_robust.benchmark controller "${models[@]}" --episodes 100 --bound 0.2 --out $OUT/protocol_$tag --no-progress >$OUT/protocol_$tag.log 2>&1
        mkdir -p $OUT/protocol_$tag/done; echo "$(date -u +%FT%TZ) protocol $tag" >>$OUT/log.txt
    fi
done
for lever in user_lr_3e-4_bound_0.15_budget_4.5e5 force_estimate; do
    tag=$([[ $lever == force_estimate ]] && echo force || echo game)
    models=()
    for s in 1 2 3 4 5; do models+=("rddpg_${tag}_best=rddpg:runs/levers/$lever/rddpg_$s/rddpg/QuadTrack-v0_1/best_model.zip"); done
    if [[ ! -d $OUT/attack_$tag/done ]]; then
        $PY -m sb3_robust.benchmark controller "${models[@]}" --studies attack --bound 0.1 --attack-steps 10000 --trajectories traj1 \
            --study-episodes 20 --episodes 20 --out $OUT/attack_$tag --no-progress >$OUT/attack_$tag.log 2>&1
        mkdir -p $OUT/attack_$tag/done; echo "$(date -u +%FT%TZ) attack $tag" >>$OUT/log.txt
    fi
done
echo "$(date -u +%FT%TZ) all done" >>$OUT/log.txt
