"""PR-MDP and NR-MDP (action-robust MDPs, Tessler, Efroni and Mannor 2019) on TD3's machinery."""

from sb3_robust.ar_mdp.ar_mdp import NRMDP, PRMDP, ActionRobustTD3
from sb3_robust.ar_mdp.policies import ActionRobustPolicy, MlpPolicy

__all__ = ["NRMDP", "PRMDP", "ActionRobustPolicy", "ActionRobustTD3", "MlpPolicy"]
