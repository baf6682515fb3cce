#!/usr/bin/env bash
# The fast path's learning test: the recipes of hyperparams/ trained with the fast path's settings, seed by
# seed, into runs/train_at_the_floor/<name>/<algo>_<seed>/ (git-ignored). Resumable: a run whose final model
# exists is skipped; an interrupted one starts again.
#
#   bash studies/train_at_the_floor/train.sh rddpg_game_fast 1 2 3 4 5
#   bash studies/train_at_the_floor/train.sh rddpg_relu 1 2 3 4 5
#   python studies/train_at_the_floor/summary.py      # the learning table (learning.md) from the runs
set -euo pipefail
cd "$(dirname "$0")/../.."
PY=${PY:-.venv/bin/python}
# the fast path: ReLU networks, 40 drones, one update of a batch of 1024 per step of the batch (0.025 updates
# of 1024 per env step: the recipe's 0.1 updates of 256, the same samples per env step, in a quarter of the ops)
FAST="n_envs:40 batch_size:1024 train_freq:1 gradient_steps:1 policy_kwargs:dict(net_arch=[64,64],activation_fn=nn.ReLU)"
declare -A SETTINGS=(
    [rddpg_fast]="rddpg hyperparams/recipe/rddpg.yml $FAST"
    [td3_fast]="td3 hyperparams/td3.yml $FAST policy_kwargs:dict(net_arch=[64,64],activation_fn=nn.ReLU,optimizer_kwargs=dict(fused=True))"
    # the two halves of the fast path apart: ReLU alone at the recipe's cadence, and the big batch alone
    [rddpg_relu]="rddpg hyperparams/recipe/rddpg.yml policy_kwargs:dict(net_arch=[64,64],activation_fn=nn.ReLU)"
    [rddpg_batch_1024]="rddpg hyperparams/recipe/rddpg.yml n_envs:40 batch_size:1024 train_freq:1 gradient_steps:1"
    # the default (hyperparams/rddpg.yml, the game with the faster adversary) under the same levers
    [rddpg_game_fast]="rddpg studies/robust_game/hyperparams/rddpg.yml $FAST adversary_learning_rate:'lin_1e-3'"
    [default_relu]="rddpg hyperparams/rddpg.yml policy_kwargs:dict(net_arch=[64,64],activation_fn=nn.ReLU)"
    [default_batch_1024]="rddpg hyperparams/rddpg.yml n_envs:40 batch_size:1024 train_freq:1 gradient_steps:1"
)
name=$1
shift
[[ -n ${SETTINGS[$name]+set} ]] || { echo "unknown setting $name; choose one of: ${!SETTINGS[*]}" >&2; exit 2; }
read -r algo conf params <<<"${SETTINGS[$name]}"
read -r -a params <<<"$params"
OUT=runs/train_at_the_floor/$name
mkdir -p "$OUT"
for seed in "$@"; do
    folder="$OUT/${algo}_$seed"
    [[ -f $folder/$algo/QuadTrack-v0_1/QuadTrack-v0.zip ]] && continue
    rm -rf "$folder"
    command=($PY -m sb3_robust.train --algo "$algo" --env QuadTrack-v0 --seed "$seed" -f "$folder"
        --conf-file "$conf" --num-threads 1 --hyperparams "${params[@]}")
    echo "$(date -u +%FT%TZ) train $name seed $seed: ${command[*]}" | tee -a "$OUT/log.txt"
    start=$SECONDS
    "${command[@]}" >"$OUT/train_$seed.log" 2>&1
    echo "$(date -u +%FT%TZ) trained $name seed $seed in $((SECONDS - start)) s" | tee -a "$OUT/log.txt"
done
