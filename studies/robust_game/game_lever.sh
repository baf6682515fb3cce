#!/usr/bin/env bash
# One lever of the issue on robustness, tried on the game yml (studies/robust_game/hyperparams/rddpg.yml): the yml with
# rl-zoo3's --hyperparams overrides, seed by seed, into runs/levers/<lever>/ (git-ignored).
#
#   bash studies/robust_game/game_lever.sh user_lr_3e-4 2 4    # a lever named in LEVERS below, then seeds
#   ALGO=td3 bash studies/robust_game/game_lever.sh none 1 2   # another algorithm's game yml (studies/robust_game/hyperparams/)
#   ALGO=td3 bash studies/robust_game/game_lever.sh recipe_budget_4.5e5 1  # a lever on the recipe (CONFS)
#
# Each seed's in-training curve (evaluations.csv: the paper's protocol every 25 000 steps) is what the
# lever is judged on first (docs/studies/robustness.md, "Levers"); the wind and the attacker follow for the
# lever that settles. Resumable: a seed whose final model exists is not trained again. Seeds given
# together train side by side, one core each.
set -euo pipefail
cd "$(dirname "$0")/../.."
PY=${PY:-.venv/bin/python}
ALGO=${ALGO:-rddpg}
# The game yml these levers were measured on, before the budget lever was promoted into it: 300 000 steps
# and the adversary trained at the tests' 0.1 N (the env's default bound). Each lever below states what it
# changes from that base, so that its measured row stays reproducible.
OLD_STEPS="n_timesteps:300000"
OLD_BASE="$OLD_STEPS env_kwargs:dict(max_position_error=1.0)"
# the real drone's options (issue 42): L2F's identified rotor lag and the Crazyflie's model ranges
# (gym_quad_adv.model_randomisation.CRAZYFLIE_RANGES)
REAL_DRONE="rotor_time_constants=(0.0555,0.2494),model_randomisation=dict(mass=(0.9,1.2),inertia=(0.6,1.4),thrust=(0.85,1.15),torque=(0.15,1.2),rotor_rise=(0.03,0.1),rotor_fall=(0.03,0.3))"
declare -A LEVERS=(
    # the game yml as it is (the budget lever's settings since it was promoted)
    [none]=""
    # the game yml before the promotion, with the user at 3e-4 (what the levers' table calls the game yml)
    [game_3e5]="$OLD_BASE"
    # the user's actor at 3e-4 (the first game yml: the critics' 1e-3): the user moves more slowly too; the
    # game yml's setting since it was measured, so this lever is the game yml itself
    [user_lr_3e-4]="$OLD_BASE learning_rate:'lin_3e-4'"
    # the first game yml's user rate, the ablation of user_lr_3e-4 (its 5 seeds: studies/robust_game/tables/game)
    [user_lr_1e-3]="$OLD_BASE learning_rate:'lin_1e-3'"
    # the adversary trained at 1.5x the test's bound (0.15 N against the wind's and attacker's 0.1 N)
    [train_bound_0.15]="$OLD_STEPS learning_rate:'lin_1e-3' env_kwargs:dict(max_position_error=1.0,disturbance_bound=0.15)"
    # user_lr_3e-4 with the adversary trained at 1.5x the test's bound
    [user_lr_3e-4_bound_0.15]="$OLD_STEPS learning_rate:'lin_3e-4' env_kwargs:dict(max_position_error=1.0,disturbance_bound=0.15)"
    # user_lr_3e-4 with the actors every fourth critic update instead of every second
    [user_lr_3e-4_delay_4]="$OLD_BASE learning_rate:'lin_3e-4' policy_delay:4"
    # the two levers that each fixed part of the attacker at 0.1 N together: the adversary trained at 0.15 N
    # and the actors every fourth critic update
    [user_lr_3e-4_bound_0.15_delay_4]="$OLD_STEPS learning_rate:'lin_3e-4' env_kwargs:dict(max_position_error=1.0,disturbance_bound=0.15) policy_delay:4"
    # user_lr_3e-4_bound_0.15 on a budget of 450 000 steps instead of 300 000 (the rates decay to 0 over it);
    # the game yml's settings since it was measured, so this lever is the game yml itself
    [user_lr_3e-4_bound_0.15_budget_4.5e5]="learning_rate:'lin_3e-4' env_kwargs:dict(max_position_error=1.0,disturbance_bound=0.15) n_timesteps:450000"
    # both actors and the critics at 3e-4
    [all_lr_3e-4]="$OLD_BASE learning_rate:'lin_3e-4' critic_learning_rate:'lin_3e-4' adversary_learning_rate:'lin_3e-5'"
    # the actors every fourth update instead of every second
    [policy_delay_4]="$OLD_BASE learning_rate:'lin_1e-3' policy_delay:4"
    # both players see 16 stacked frames (0.33 s) instead of 4 (63 ms): enough history to sense a force
    # that persists; the studies stack 16 frames for it (sb3_robust.evaluation.protocol.make_env_for)
    [history_16]="$OLD_STEPS env_kwargs:dict(max_position_error=1.0,frame_stack=16)"
    # both players read the disturbance observer's estimate of the force in front of their 4 frames
    # (env_kwargs observe_force, gym_quad_adv.force_observer), on the game yml as it is: can a policy that
    # senses a persistent force reject it? The studies give it the estimate (protocol.make_env_for)
    [force_estimate]="env_kwargs:dict(max_position_error=1.0,disturbance_bound=0.15,observe_force=True)"
    # an eta schedule that ends at its target: the game yml's callbacks with EtaSchedule, eta = 20 (an adversary
    # whose force costs 16 times as much) until the freeze ends at 100 000 steps, then geometrically down to
    # the yml's 5 by 300 000 steps, and 5 to the end
    [eta_schedule]="callback:[{'sb3_robust.common.callbacks.FreezeAdversary':{'until':100000}},{'sb3_robust.common.callbacks.EtaSchedule':{'initial':20.0,'start':100000,'length':200000}},{'sb3_robust.evaluation.callbacks.PaperEvalCallback':{'eval_freq':25000,'n_episodes':50,'asynchronous':True}}]"
    # the players' timescales the other way round: the adversary at lin_1e-3, 3.3 times the user's lin_3e-4
    # (the game yml: lin_1e-4, a third of it). Two-timescale gradient play in a min-max game settles at a
    # local minimax point when the maximising player is the faster one; with the slower adversary the
    # training game cycles (docs/studies/robustness.md, "Why the game does not settle")
    [adversary_fast]="adversary_learning_rate:'lin_1e-3'"
    # adversary_fast (the default yml since it was measured) deploying the uniform average of the user's
    # iterates over the second half of training, one every 1000 env steps (AverageUserIterates; it trains
    # bit for bit as adversary_fast, and only the saved final model differs): the last iterate cycles
    [average_user]="adversary_learning_rate:'lin_1e-3' callback:[{'sb3_robust.common.callbacks.FreezeAdversary':{'until':100000}},{'sb3_robust.common.callbacks.AverageUserIterates':{'start':225000,'every':1000}},{'sb3_robust.evaluation.callbacks.PaperEvalCallback':{'eval_freq':25000,'n_episodes':50,'asynchronous':True}}]"
    # the default yml (CONFS below) with a quarter of the training episodes force-free (nominal_episodes):
    # there the stored w is 0, the critics' target takes w~ = 0 and the user descends Q(x, pi(x), 0), so the
    # user's objective mixes the game with the nominal task (the default leans against the adversary's
    # steady push: 0.1 to 0.2 m off the target with no force)
    [nominal_0.25]="nominal_episodes:0.25"
    # nominal_0.25 with both players reading the disturbance observer's estimate (observe_force): with
    # force-free episodes the estimate varies apart from the state, so the user can learn to cancel the force
    # it senses instead of the push it expects
    [nominal_0.25_force]="nominal_episodes:0.25 env_kwargs:dict(max_position_error=1.0,disturbance_bound=0.15,observe_force=True)"
    # the default yml with eta = 10 on the scaled cost (the paper's 20): the default's adversary sits at its
    # bound, pushing up at the target, and the user leans against it (studies/robust_game/equilibrium.py);
    # with a penalty 4 times as large the saddle's force falls inside the bound and towards 0 at the
    # target, as w* = eta^-2 B' P x does in the linear-quadratic game
    [eta_10]="eta:10.0"
    # the default yml trained for the real drone (issue 42, goal 5): L2F's identified rotor lag (55 ms up,
    # 249 ms down) and each episode's drone drawn from CRAZYFLIE_RANGES (gym_quad_adv.model_randomisation)
    [lag_randomised]="env_kwargs:dict(max_position_error=1.0,disturbance_bound=0.15,$REAL_DRONE)"
    # TD3's recipe beside it on the same drones and the default's budget (ALGO=td3)
    [lag_randomised_td3]="n_timesteps:450000 env_kwargs:dict(max_position_error=1.0,$REAL_DRONE)"
    # the recipe's yml (not the game's; CONFS below) on 450 000 steps: the baselines at the budget
    # lever's budget, the fair comparison of the issue ("the same budget for all")
    [recipe_budget_4.5e5]="n_timesteps:450000"
)
# the levers on another yml than the game's: the recipe's (hyperparams/<algo>.yml), for the baselines
declare -A CONFS=(
    [recipe_budget_4.5e5]="hyperparams/$ALGO.yml"
    [nominal_0.25]="hyperparams/rddpg.yml"
    [nominal_0.25_force]="hyperparams/rddpg.yml"
    [eta_10]="hyperparams/rddpg.yml"
    [lag_randomised]="hyperparams/rddpg.yml"
    [lag_randomised_td3]="hyperparams/td3.yml"
)
lever=$1
shift
[[ -n ${LEVERS[$lever]+set} ]] || { echo "unknown lever $lever; choose one of: ${!LEVERS[*]}" >&2; exit 2; }
conf=${CONFS[$lever]:-studies/robust_game/hyperparams/$ALGO.yml}
[[ $conf == hyperparams/rddpg.yml && $lever == recipe_* ]] && conf=hyperparams/recipe/rddpg.yml  # RDDPG's recipe
[[ -f $conf ]] || { echo "no yml $conf for ALGO=$ALGO; choose an ALGO with one" >&2; exit 2; }
read -r -a params <<<"${LEVERS[$lever]}"
OUT=runs/levers/$lever
mkdir -p "$OUT"
for seed in "$@"; do
    folder="$OUT/${ALGO}_$seed"
    if [[ ! -f $folder/$ALGO/QuadTrack-v0_1/QuadTrack-v0.zip ]]; then
        (
            rm -rf "$folder"
            command=($PY -m sb3_robust.train --algo "$ALGO" --env QuadTrack-v0 --seed "$seed" -f "$folder"
                --conf-file "$conf" --num-threads 1)
            ((${#params[@]})) && command+=(--hyperparams "${params[@]}")
            echo "$(date -u +%FT%TZ) train $ALGO seed $seed: ${command[*]}" | tee -a "$OUT/log.txt"
            start=$SECONDS
            "${command[@]}" >"$OUT/train_${ALGO}_$seed.log" 2>&1
            echo "$(date -u +%FT%TZ) trained $ALGO seed $seed in $((SECONDS - start)) s" | tee -a "$OUT/log.txt"
        ) &
    fi
done
wait
