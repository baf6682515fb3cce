#!/usr/bin/env bash
# The default RDDPG and TD3's recipe trained for the real drone, flown in L2F's simulator (issue 42, goal 5).
#
#   bash studies/real_drone/run.sh            # trains what is missing, then the transfer table
#   EPISODES=5 bash studies/real_drone/run.sh
#
# Both train on QuadTrack-v0 with L2F's identified rotor lag (55 ms rising, 249 ms falling) and each
# episode's drone drawn from gym_quad_adv.model_randomisation.CRAZYFLIE_RANGES: the levers lag_randomised
# and lag_randomised_td3 of studies/robust_game/game_lever.sh (5 seeds each, runs/levers/, git-ignored;
# resumable: a seed whose final model exists is not trained again). The final models then fly
# benchmarks/l2f_transfer.py's conditions with that lag, on our numpy backend and on L2F's Crazyflie
# (backend="l2f", needs pip install -e .[l2f]), beside the controller with the gains for rotor lag:
# Traj (1), Traj (2) and hover; nominal, i.i.d. +-0.2 N and the wind study's conditions at 0.1 N.
# The table goes to docs/_static/real_drone.md and the episodes to studies/real_drone/episodes.csv.gz.
set -euo pipefail
cd "$(dirname "$0")/../.."
PY=${PY:-.venv/bin/python}
EPISODES=${EPISODES:-2}
bash studies/robust_game/game_lever.sh lag_randomised 1 2 3 4 5
ALGO=td3 bash studies/robust_game/game_lever.sh lag_randomised_td3 1 2 3 4 5 || true
policies=()
for seed in 1 2 3 4 5; do
    policies+=("rddpg_lag=rddpg:runs/levers/lag_randomised/rddpg_$seed/rddpg/QuadTrack-v0_1/QuadTrack-v0.zip")
done
for seed in 1 2 3 4 5; do
    model=runs/levers/lag_randomised_td3/td3_$seed/td3/QuadTrack-v0_1/QuadTrack-v0.zip
    # TD3's seed 2 stops at 28 400 steps: its drone's state overflows float32 and the actions turn NaN
    [[ -f $model ]] && policies+=("td3_lag=td3:$model") || echo "no final model for TD3 seed $seed" >&2
done
OMP_NUM_THREADS=1 $PY benchmarks/l2f_transfer.py --episodes "$EPISODES" --trajectories traj1 traj2 hover \
    --lags l2f --wind --policies controller_lag "${policies[@]}" --out studies/real_drone/episodes.csv.gz \
    | tee docs/_static/real_drone.md
