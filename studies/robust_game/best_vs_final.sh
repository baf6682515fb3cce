#!/usr/bin/env bash
# The best in-training checkpoint (best_model.zip) of each seed against its final model, for the game yml
# (the budget lever) and the force lever: the wind at 0.1 N, the protocol and the fresh attacker at 0.1 N,
# with the same commands and seeds as robust_game.sh's studies of the final models, so that the
# episodes pair up (common random numbers; the controller's are equal in both). Needs the levers' run
# folders (studies/robust_game/game_lever.sh). Resumable by done/; about 35 min of one core.
# docs/studies/robustness.md, "Why the game does not settle".
#
#   bash studies/robust_game/best_vs_final.sh
set -euo pipefail
cd "$(dirname "$0")/../.."
PY=${PY:-.venv/bin/python}
OUT=${OUT:-runs/best_vs_final}
mkdir -p $OUT
# one study of one lever's best checkpoints, once: study <name> <command...> (done/ marks it finished)
study() {
    local name=$1
    shift
    [[ -d $OUT/$name/done ]] && return
    "$@" --out "$OUT/$name" >"$OUT/$name.log" 2>&1
    mkdir -p "$OUT/$name/done"
    echo "$(date -u +%FT%TZ) $name" >>$OUT/log.txt
}
declare -A TAG=([user_lr_3e-4_bound_0.15_budget_4.5e5]=game [force_estimate]=force)
for lever in "${!TAG[@]}"; do
    tag=${TAG[$lever]}
    models=()
    for s in 1 2 3 4 5; do models+=("rddpg_${tag}_best=rddpg:runs/levers/$lever/rddpg_$s/rddpg/QuadTrack-v0_1/best_model.zip"); done
    study wind_$tag $PY -m sb3_robust.evaluation.wind controller "${models[@]}" --bound 0.1 --episodes 20
    study protocol_$tag $PY -m sb3_robust.benchmark controller "${models[@]}" --episodes 100 --bound 0.2 --no-progress
    study attack_$tag $PY -m sb3_robust.benchmark controller "${models[@]}" --studies attack --bound 0.1 \
        --attack-steps 10000 --trajectories traj1 --study-episodes 20 --episodes 20 --no-progress
done
echo "$(date -u +%FT%TZ) all done" >>$OUT/log.txt
