#!/usr/bin/env bash
# Copy a lever's final models, curves and studies from runs/levers/<lever>/ (git-ignored) into
# studies/robust_game/tables/levers/<lever>/ (committed), in rl-zoo3's layout: <algo>/QuadTrack-v0_<seed>/.
#
#   bash studies/robust_game/ship_lever.sh user_lr_3e-4
set -euo pipefail
cd "$(dirname "$0")/../.."
lever=$1
from=runs/levers/$lever
to=studies/robust_game/tables/levers/$lever
mkdir -p "$to"
for run in "$from"/*_[0-9]*/; do
    name=$(basename "$run")
    algo=${name%_*} seed=${name##*_}
    model=$run$algo/QuadTrack-v0_1
    [[ -f $model/QuadTrack-v0.zip ]] || continue
    mkdir -p "$to/$algo/QuadTrack-v0_$seed"
    cp "$model/QuadTrack-v0.zip" "$model/evaluations.csv" "$to/$algo/QuadTrack-v0_$seed/"
    cp -r "$model/QuadTrack-v0" "$to/$algo/QuadTrack-v0_$seed/" 2>/dev/null || true  # config.yml, args.yml
done
# each finished study's own episodes (robust_game.sh marks a finished benchmark with done/)
declare -A FILES=([wind]=episodes.csv [protocol]=protocol/episodes.csv [attack]=attack/episodes.csv
    [attack05]=attack/episodes.csv)
for study in "$from"/{wind,protocol,attack,attack05}_*/; do
    [[ -d $study ]] || continue
    name=$(basename "$study")
    kind=${name%%_*} rest=${name#*_}
    [[ $kind == wind || -d $study/done ]] || continue
    dest=$to
    # another algorithm's (robust_game.sh's ALGO, named before the seeds: wind_td3_dr_1_2_3/): in its folder
    algo=$(sed -E 's/(^|_)[0-9]+(_[0-9]+)*$//' <<<"$rest")
    [[ -n $algo ]] && dest=$to/$algo
    mkdir -p "$dest"
    [[ -f $study${FILES[$kind]} ]] && cp "$study${FILES[$kind]}" "$dest/${kind}_episodes.csv"
done
[[ -f $from/log.txt ]] && cp "$from/log.txt" "$to/train_log.txt"
du -sh "$to"
