#!/usr/bin/env bash
# The issue's measures that the shipped default's first studies (protocol, wind, the first fresh attacker)
# left out, on its 5 shipped models beside the controller and the observer-fed controller:
#   benchmark  per seed, the benchmark of a reproduce trial: the paper's protocol and no force, 500 episodes
#              per trajectory (python -m sb3_robust.benchmark rddpg:<model> --episodes 500 --studies nominal),
#              shipped beside each model in trained_agents/rddpg/QuadTrack-v0_<seed>/benchmark/
#   attack_s1  the fresh attacker at 0.1 N with --seed 1 (a held-out attacker: other seed, other episodes)
#   attack_s2  the same with --seed 2 (the third attacker)
#   attack05   the fresh attacker at 0.05 N
#   l2         the empirical L2 gain under the attacker at 0.1 N, from hover (the l2_0.1 study's flags)
#
#   bash studies/robust_game/default_checks.sh [MODELS]     # MODELS: the shipped default (trained_agents/rddpg)
#
# Resumable: a study with its done/ marker is not run again. Outputs in runs/default_checks/ (git-ignored);
# the tables the page shows are copied into studies/robust_game/default_checks/.
set -euo pipefail
cd "$(dirname "$0")/../.."
PY=${PY:-.venv/bin/python}
MODELS=${1:-trained_agents/rddpg}
OUT=runs/default_checks
STUDIES=" ${STUDIES:-benchmark attack_s1 attack_s2 attack05 l2} "
mkdir -p "$OUT"
policies=(controller controller_dob)
for seed in 1 2 3 4 5; do
    policies+=("rddpg_default=rddpg:$MODELS/QuadTrack-v0_$seed/QuadTrack-v0.zip")
done
attack=(--studies attack --attack-steps 10000 --trajectories traj1 --study-episodes 20 --episodes 20)
run() {  # run <name> <benchmark flags...>: once, timed, logged
    local name=$1
    shift
    [[ $STUDIES == *" $name "* && ! -d $OUT/$name/done ]] || return 0
    local start=$SECONDS
    $PY -m sb3_robust.benchmark "${policies[@]}" "$@" --out "$OUT/$name" --no-progress >"$OUT/$name.log" 2>&1
    mkdir -p "$OUT/$name/done"
    echo "$(date -u +%FT%TZ) $name in $((SECONDS - start)) s" | tee -a "$OUT/log.txt"
}
for seed in 1 2 3 4 5; do
    folder=$OUT/benchmark_$seed
    [[ $STUDIES == *" benchmark "* && ! -d $folder/done ]] || continue
    start=$SECONDS
    $PY -m sb3_robust.benchmark "rddpg:$MODELS/QuadTrack-v0_$seed/QuadTrack-v0.zip" --episodes 500 \
        --studies nominal --out "$folder" --no-progress >"$folder.log" 2>&1
    mkdir -p "$folder/done"
    echo "$(date -u +%FT%TZ) benchmark seed $seed in $((SECONDS - start)) s" | tee -a "$OUT/log.txt"
done
run attack_s1 "${attack[@]}" --bound 0.1 --seed 1
run attack_s2 "${attack[@]}" --bound 0.1 --seed 2
run attack05 "${attack[@]}" --bound 0.05
run l2 --studies l2 --bound 0.1 --attack-steps 10000 --l2-frequencies 0.5 --episodes 1 --trajectories traj1 --eta 10
