#!/usr/bin/env bash
# RDDPG on the paper's game (studies/robust_game/hyperparams/rddpg.yml), seed by seed, then the robustness conditions of
# docs/studies/robustness.md on the final models: the wind study at the training bound (0.1 N) and a fresh
# attacker at 0.1 N, beside the shipped recipe's RDDPG and TD3 of the same seeds and the controller.
#
#   bash studies/robust_game/robust_game.sh 1 2 3          # seeds; runs/game/ (git-ignored)
#   LEVER=user_lr_3e-4 bash studies/robust_game/robust_game.sh 1 2 3 4 5
#   ALGO=td3 LABEL=td3_budget LEVER=recipe_budget_4.5e5 bash studies/robust_game/robust_game.sh 1 2 3 4 5
#
# With LEVER, the models are a lever's of studies/robust_game/game_lever.sh (trained there if missing), the
# studies go to runs/levers/<lever>/, and only the controller flies beside them: the shipped models' episodes
# are the same without it (common random numbers, the same seed), in runs/game/ or studies/robust_game/tables/.
# ALGO (rddpg) picks the lever's algorithm and LABEL (<algo>_game) its name in the studies' tables; another
# algorithm's studies are named with it (wind_td3_1_2_3/), so that two algorithms share a lever's folder.
#
# STUDIES (default "wind protocol attack attack05") picks the studies to run.
#
# Resumable: a seed whose final model exists (in runs/, or a lever's shipped in
# studies/robust_game/tables/levers/) is not trained again (an unfinished run folder is started afresh), and
# a finished study (the wind's summary.csv, the benchmarks' done/ marker) is not run again.
set -euo pipefail
cd "$(dirname "$0")/../.."
PY=${PY:-.venv/bin/python}
LEVER=${LEVER:-}
ALGO=${ALGO:-rddpg}
LABEL=${LABEL:-${ALGO}_game}
[[ $ALGO == rddpg || -n $LEVER ]] || { echo "ALGO=$ALGO needs a LEVER (studies/robust_game/game_lever.sh)" >&2; exit 2; }
OUT=runs/game
[[ -n $LEVER ]] && OUT=runs/levers/$LEVER
EPISODES=${EPISODES:-20}
STUDIES=" ${STUDIES:-wind protocol attack attack05} "
mkdir -p "$OUT"
seeds=("$@")
game=() shipped_rddpg=() shipped_td3=()
for seed in "${seeds[@]}"; do
    folder="$OUT/${ALGO}_$seed"
    model="$folder/$ALGO/QuadTrack-v0_1/QuadTrack-v0.zip"
    shipped="studies/robust_game/tables/levers/$LEVER/$ALGO/QuadTrack-v0_$seed/QuadTrack-v0.zip"
    if [[ -n $LEVER && ! -f $model && -f $shipped ]]; then
        model=$shipped  # shipped by ship_lever.sh in an earlier session: its studies go on, no retraining
    elif [[ -n $LEVER && ! -f $model ]]; then
        bash studies/robust_game/game_lever.sh "$LEVER" "$seed"
    elif [[ ! -f $model ]]; then
        rm -rf "$folder"
        echo "$(date -u +%FT%TZ) train seed $seed" | tee -a "$OUT/log.txt"
        start=$SECONDS
        $PY -m sb3_robust.train --algo rddpg --env QuadTrack-v0 --seed "$seed" -f "$folder" \
            --conf-file studies/robust_game/hyperparams/rddpg.yml --num-threads 1 >"$OUT/train_$seed.log" 2>&1
        echo "$(date -u +%FT%TZ) trained seed $seed in $((SECONDS - start)) s" | tee -a "$OUT/log.txt"
    fi
    game+=("$LABEL=$ALGO:$model")
    if [[ -z $LEVER ]]; then
        shipped_rddpg+=("rddpg=rddpg:trained_agents/recipe/rddpg/QuadTrack-v0_$seed/QuadTrack-v0.zip")
        shipped_td3+=("td3=td3:trained_agents/recipe/td3/QuadTrack-v0_$seed/QuadTrack-v0.zip")
    fi
done
tag=$(IFS=_; echo "${seeds[*]}")
[[ $ALGO == rddpg ]] || tag=${ALGO}_$tag
if [[ $STUDIES == *" wind "* && ! -f $OUT/wind_$tag/summary.csv ]]; then
    $PY -m sb3_robust.evaluation.wind controller "${game[@]}" ${shipped_rddpg[@]+"${shipped_rddpg[@]}"} ${shipped_td3[@]+"${shipped_td3[@]}"} \
        --bound 0.1 --episodes "$EPISODES" --out "$OUT/wind_$tag" >"$OUT/wind_$tag.log" 2>&1
    echo "$(date -u +%FT%TZ) wind study seeds $tag" | tee -a "$OUT/log.txt"
fi
if [[ $STUDIES == *" protocol "* && ! -d $OUT/protocol_$tag/done ]]; then
    $PY -m sb3_robust.benchmark controller "${game[@]}" ${shipped_rddpg[@]+"${shipped_rddpg[@]}"} --episodes 100 \
        --bound 0.2 --out "$OUT/protocol_$tag" --no-progress >"$OUT/protocol_$tag.log" 2>&1
    mkdir -p "$OUT/protocol_$tag/done"
    echo "$(date -u +%FT%TZ) protocol seeds $tag" | tee -a "$OUT/log.txt"
fi
if [[ $STUDIES == *" attack "* && ! -d $OUT/attack_$tag/done ]]; then
    $PY -m sb3_robust.benchmark controller "${game[@]}" ${shipped_rddpg[@]+"${shipped_rddpg[@]}"} --studies attack --bound 0.1 \
        --attack-steps 10000 --trajectories traj1 --study-episodes "$EPISODES" --episodes "$EPISODES" \
        --out "$OUT/attack_$tag" --no-progress >"$OUT/attack_$tag.log" 2>&1
    mkdir -p "$OUT/attack_$tag/done"
    echo "$(date -u +%FT%TZ) attack seeds $tag" | tee -a "$OUT/log.txt"
fi
# the fresh attacker at half the training bound (the issue's second within-bound attack)
if [[ $STUDIES == *" attack05 "* && ! -d $OUT/attack05_$tag/done ]]; then
    $PY -m sb3_robust.benchmark controller "${game[@]}" ${shipped_rddpg[@]+"${shipped_rddpg[@]}"} --studies attack \
        --bound 0.05 --attack-steps 10000 --trajectories traj1 --study-episodes "$EPISODES" --episodes "$EPISODES" \
        --out "$OUT/attack05_$tag" --no-progress >"$OUT/attack05_$tag.log" 2>&1
    mkdir -p "$OUT/attack05_$tag/done"
    echo "$(date -u +%FT%TZ) attack at 0.05 N seeds $tag" | tee -a "$OUT/log.txt"
fi
