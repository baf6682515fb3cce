"""The evaluation protocol: the paper's experiment and the robustness studies a reviewer asks for.

``python -m sb3_robust.benchmark`` runs it from the command line; this package is its Python API.
The core is generic over any env that offers the disturbance channel (:mod:`gym_quad_adv.wrappers`).
"""

from sb3_robust.evaluation import batched  # noqa: F401  (registers the "batched" rollout backend)
from sb3_robust.evaluation.attacks import FrozenPolicyAttackEnv, train_attacker
from sb3_robust.evaluation.benchmark_config import STUDIES, BenchmarkConfig
from sb3_robust.evaluation.l2_gain import hinf_norm, l2_gain, measure_l2_gain, sinusoid_sweep
from sb3_robust.evaluation.policy_specs import PolicySpec, load_policy, parse_policies, parse_spec
from sb3_robust.evaluation.protocol import (
    ROLLOUT_BACKENDS,
    EpisodeRecord,
    Rollouts,
    Scenarios,
    draw_scenarios,
    policy_action,
    register_backend,
    rollout,
)
from sb3_robust.evaluation.report import markdown_table, plot_costs, plot_curve, plot_trajectory, write_table
from sb3_robust.evaluation.stats import bootstrap_ci, compare, seed_summary, summarize
from sb3_robust.evaluation.studies import (
    env_factory,
    evaluate,
    l2_gain_study,
    magnitude_sweep,
    mismatch_study,
    worst_case_study,
    worst_of,
)
from sb3_robust.evaluation.study_table import STUDY_TABLE, run_studies

__all__ = [
    "ROLLOUT_BACKENDS",
    "STUDIES",
    "STUDY_TABLE",
    "BenchmarkConfig",
    "EpisodeRecord",
    "FrozenPolicyAttackEnv",
    "PolicySpec",
    "Rollouts",
    "Scenarios",
    "bootstrap_ci",
    "compare",
    "draw_scenarios",
    "env_factory",
    "evaluate",
    "hinf_norm",
    "l2_gain",
    "l2_gain_study",
    "load_policy",
    "magnitude_sweep",
    "markdown_table",
    "measure_l2_gain",
    "mismatch_study",
    "parse_policies",
    "parse_spec",
    "plot_costs",
    "plot_curve",
    "plot_trajectory",
    "policy_action",
    "register_backend",
    "rollout",
    "run_studies",
    "seed_summary",
    "sinusoid_sweep",
    "summarize",
    "train_attacker",
    "worst_case_study",
    "worst_of",
    "write_table",
]
