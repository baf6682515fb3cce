#!/usr/bin/env bash
# The Robustness page's two lever tables, rebuilt from the committed models and episodes
# (studies/robust_game/tables/, written by studies/robust_game/ship_lever.sh): each lever's training curves
# (docs/_static/lever_curves.md) and its final models against the wind, the protocol and the attackers
# (docs/_static/levers_summary.md). A minute or so; nothing is trained.
#
#   bash studies/robust_game/levers_tables.sh
set -euo pipefail
cd "$(dirname "$0")/../.."
PY=${PY:-.venv/bin/python}
T=studies/robust_game/tables/levers
GAME=user_lr_3e-4_bound_0.15_budget_4.5e5
$PY studies/robust_game/levers_summary.py --out docs/_static/levers_summary.md >/dev/null
curves=(
    "the first game yml (user at 1e-3)=studies/robust_game/tables/game/rddpg"
    "user_lr_3e-4, the game yml before the budget lever=$T/user_lr_3e-4/rddpg"
    "user_lr_3e-4_delay_4=$T/user_lr_3e-4_delay_4/rddpg"
    "user_lr_3e-4_bound_0.15=$T/user_lr_3e-4_bound_0.15/rddpg"
    "user_lr_3e-4_bound_0.15_delay_4=$T/user_lr_3e-4_bound_0.15_delay_4/rddpg"
    "$GAME, the game yml=$T/$GAME/rddpg"
    "history_16=$T/history_16/rddpg"
    "force_estimate=$T/force_estimate/rddpg"
    "eta_schedule (seeds 1 to 3)=$T/eta_schedule/rddpg"
    "adversary_fast=$T/adversary_fast/rddpg"
    "TD3 on the game's reward (ALGO=td3, none)=$T/none/td3"
)
# the recipe's baselines on the game yml's budget, and RDPG and RARL on its game, where trained
declare -A NAMES=([td3]=TD3 [td3_dr]=TD3-DR [prmdp]=PR-MDP [nrmdp]=NR-MDP)
for algo in td3 td3_dr prmdp nrmdp; do
    [[ -d $T/recipe_budget_4.5e5/$algo ]] &&
        curves+=("the recipe's ${NAMES[$algo]} on 450 000 steps (ALGO=$algo, recipe_budget_4.5e5)=$T/recipe_budget_4.5e5/$algo")
done
curves+=("RDPG on the game yml's game (ALGO=rdpg)=$T/$GAME/rdpg" "RARL on the game yml's game (ALGO=rarl)=$T/$GAME/rarl")
$PY studies/robust_game/lever_curves.py "${curves[@]}" --out docs/_static/lever_curves.md >/dev/null
echo "wrote docs/_static/levers_summary.md and docs/_static/lever_curves.md"
