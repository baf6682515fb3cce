"""``python -m sb3_robust.benchmark``: the paper's experiment, and the robustness studies, as one command.

Policies are given as specs (:mod:`sb3_robust.evaluation.policy_specs`): ``path/to/model.zip`` or
``algo:path/to/model.zip``, an rl-zoo3 log folder (every run in it is one training seed of its
algorithm), ``controller`` (the classical cascaded controller), ``controller_dob`` (it with the
disturbance observer's estimate fed forward) or ``zero`` (the zero action), each optionally named as
``label=spec``; several specs with one label are seeds of one algorithm.

The Python API, :func:`run_benchmark`, also takes any object with ``predict(obs)``.

Defaults are the paper's protocol: ``QuadTrack-v0`` on Traj (1) and Traj (2), 500 episodes each,
i.i.d. uniform forces of ±0.2 N per body axis, and the total ``c_user`` per episode. ``--studies``
adds the beyond-the-paper studies (``sweep``, ``nominal``, ``attack``, ``l2``, ``mismatch``; ``all``),
each with its own table and figure in ``OUT/<study>/``. The across-seed statistics are always written.

The jobs live in :mod:`sb3_robust.evaluation`: specs in ``policy_specs``, the options in
``benchmark_config``, the studies in ``study_table``, the figures in ``report``. This module is the
command line, whose flags are named after :meth:`BenchmarkConfig.from_options`'s keywords.
"""

from __future__ import annotations

import argparse
import difflib
import json
import sys
from collections.abc import Mapping, Sequence
from typing import Any

import gymnasium as gym
import torch

import gym_quad_adv  # noqa: F401  (registers the environments)
from sb3_robust.common.atomic_files import WriteFailed
from sb3_robust.evaluation.benchmark_config import STUDIES, BenchmarkConfig
from sb3_robust.evaluation.policy_specs import (
    NormalizedPolicy,
    ZeroPolicy,
    algorithms,
    load_policy,
    parse_policies,
    parse_policies_on,
)
from sb3_robust.evaluation.protocol import PolicyLike
from sb3_robust.evaluation.study_table import run_studies

__all__ = [
    "STUDIES",
    "BenchmarkConfig",
    "NormalizedPolicy",
    "ZeroPolicy",
    "algorithms",
    "build_parser",
    "config_from_args",
    "load_policy",
    "main",
    "parse_policies",
    "run_benchmark",
]


def run_benchmark(
    policies: Mapping[str, Sequence[PolicyLike] | PolicyLike],
    config: BenchmarkConfig | None = None,
    **options: Any,
) -> dict[str, Any]:
    """Run the protocol (and the chosen studies), write every file under ``out``, return the tables.

    :param policies: ``{label: model}`` or ``{label: [models]}`` (several models: training seeds).
    :param config: the whole configuration; or give ``options`` instead, the keywords of
        :meth:`~sb3_robust.evaluation.benchmark_config.BenchmarkConfig.from_options`: ``out``,
        ``env_id``, ``trajectories``, ``episodes``, ``disturbance``, ``bound``, ``seed``,
        ``studies_to_run``, ``env_kwargs``, ``horizon``, ``backend``, ``progress``, ``video_seconds``,
        and per study ``sweep_bounds``, ``sweep_episodes``, ``attack_steps``, ``attack_episodes``,
        ``attack_eta``, ``mismatch_scales``, ``mismatch_episodes``, ``mismatch_kwargs``, ``l2_frequencies``,
        ``l2_amplitude``, ``l2_env_kwargs``, ``l2_reset_options``, ``l2_dt``, ``l2_sweep_kwargs``, ``eta``.
    :return: per study, its tables and ``"markdown"``.

    ``backend="auto"`` is the batched rollout for ``QuadTrack-v0`` (all episodes together, the same
    per-episode costs as one at a time) and the sequential one for other envs.
    """
    if config is not None and options:
        raise TypeError(f"give a config or options, not both (got options {sorted(options)})")
    config = config if config is not None else BenchmarkConfig.from_options(**options)
    policy_set = {k: (list(v) if isinstance(v, list | tuple) else [v]) for k, v in policies.items()}
    return run_studies(config, policy_set)


def build_parser() -> argparse.ArgumentParser:
    """The command line; each flag's ``dest`` is a :meth:`BenchmarkConfig.from_options` keyword."""
    parser = argparse.ArgumentParser(
        prog="python -m sb3_robust.benchmark", description=__doc__.split("\n\n")[0]
    )
    policies_help = (
        "policy specs: path.zip, algo:path.zip, a zoo log folder, controller, controller_dob, "
        "controller_lag, zero; "
        "label=spec"
    )
    parser.add_argument("policies", nargs="+", help=policies_help)
    add = parser.add_argument
    add(
        "--env",
        dest="env_id",
        metavar="ENV",
        default="QuadTrack-v0",
        help="gymnasium id (default: QuadTrack-v0)",
    )
    add("--env-kwargs", type=_json_object, default={}, help="extra env kwargs as a JSON object")
    add(
        "--trajectories",
        nargs="+",
        type=_trajectory,
        default=["traj1", "traj2"],
        help="trajectories (default: traj1 traj2); 'none' for envs without one",
    )
    add("--episodes", type=int, default=500, help="episodes per trajectory (default: 500)")
    add("--disturbance", default="uniform", help="disturbance model (default: uniform)")
    add("--bound", type=float, default=0.2, help="disturbance bound in N (default: 0.2)")
    add("--seed", type=int, default=0, help="seed of the common random numbers (default: 0)")
    add("--horizon", type=int, default=None, help="steps per episode (default: the env's)")
    add("--out", default="runs/benchmark", help="output folder (default: runs/benchmark)")
    add("--studies", nargs="*", default=[], help=f"extra studies: {' '.join(STUDIES)} or all")
    add("--sweep-bounds", type=float, nargs="+", default=[0.0, 0.05, 0.1, 0.15, 0.2, 0.25, 0.3])
    add(
        "--study-episodes",
        type=int,
        default=None,
        help="episodes per condition in the studies (default: --episodes)",
    )
    add("--attack-steps", type=int, default=20_000, help="attacker training budget per policy")
    add(
        "--attack-eta",
        type=float,
        default=0.0,
        help="the attacker's reward is c_user - eta^2 |w|^2 (default 0: the worst force within the bound)",
    )
    add("--mismatch-scales", type=float, nargs="+", default=[0.7, 0.85, 1.0, 1.15, 1.3])
    add("--l2-frequencies", type=float, nargs="+", default=[0.0, 0.25, 0.5, 1, 2, 4, 8, 16, 24])
    add("--l2-amplitude", type=float, default=None, help="sinusoid amplitude (default: --bound)")
    add("--l2-env-kwargs", type=json.loads, default=None, help="env kwargs of the equilibrium env")
    add("--l2-reset-options", type=json.loads, default=None, help="reset options: the equilibrium")
    add("--eta", type=float, default=None, help="draw eta on the gain figure")
    add(
        "--backend",
        default="auto",
        help="rollout backend: batched, sequential, or auto (batched for QuadTrack-v0; the default)",
    )
    add("--no-progress", dest="progress", action="store_false", help="hide the progress bars")
    add(
        "--video",
        dest="video_seconds",
        type=float,
        nargs="?",
        const=10.0,
        default=0.0,
        metavar="SECONDS",
        help="also write protocol/flight_<trajectory>.gif: the policies side by side (default 10 s)",
    )
    return parser


def config_from_args(args: argparse.Namespace) -> BenchmarkConfig:
    """The parsed flags (all but the policy specs) as a :class:`BenchmarkConfig`."""
    return BenchmarkConfig.from_options(**{k: v for k, v in vars(args).items() if k != "policies"})


def _json_object(text: str) -> dict[str, Any]:
    """``--env-kwargs``: a JSON object (argparse reports anything else in one line)."""
    try:
        value = json.loads(text)
    except json.JSONDecodeError as error:
        raise argparse.ArgumentTypeError(f"not valid JSON ({error.msg}): {text!r}") from None
    if not isinstance(value, dict):
        raise argparse.ArgumentTypeError(f"must be a JSON object such as '{{\"drag\": false}}', got {text!r}")
    return value


def _trajectory(text: str) -> str | None:
    return None if text.lower() == "none" else text


def _cli_problem(args: argparse.Namespace) -> str | None:
    """What the flags get wrong that the configuration cannot tell, in the flags' own words."""
    flags = {"disturbance": "--disturbance", "disturbance_bound": "--bound", "trajectory": "--trajectories"}
    clash = sorted(set(args.env_kwargs) & set(flags))
    if clash:
        return (
            f"--env-kwargs sets {clash}, which the benchmark takes from "
            f"{', '.join(flags[k] for k in clash)}: give them there"
        )
    if args.env_id not in gym.registry:
        close = difflib.get_close_matches(args.env_id, list(gym.registry), n=1)
        hint = f" Did you mean {close[0]!r}?" if close else ""
        return f"--env {args.env_id!r} is not a registered environment.{hint}"
    return None


def _load_for(config: BenchmarkConfig, specs: Sequence[str]) -> dict[str, list[PolicyLike]]:
    """Load the specs against the evaluation env of ``config`` (its spaces are checked)."""
    kwargs = {**config.env_kwargs, "disturbance": "none", "disturbance_bound": config.bound}
    if config.trajectories[0] is not None:
        kwargs["trajectory"] = config.trajectories[0]
    try:
        return parse_policies_on(config.env_id, specs, **kwargs)
    except TypeError as error:  # an unknown keyword, as gymnasium reports it
        raise ValueError(f"--env-kwargs {config.env_kwargs}: {str(error).split(' was raised')[0]}") from None


def main(argv: Sequence[str] | None = None) -> int:
    """The command line; exit status 2, with one line on stderr, on bad input."""
    args = build_parser().parse_args(argv)
    torch.set_num_threads(1)  # small networks on batches of <= 500: a second thread only spins beside others
    problem = _cli_problem(args)
    if problem:
        print(f"error: {problem}", file=sys.stderr)
        return 2
    try:
        config = config_from_args(args)
        run_studies(config, _load_for(config, args.policies))
    except (ValueError, FileNotFoundError) as err:
        print(f"error: {err}", file=sys.stderr)
        return 2
    except WriteFailed as err:  # a table or figure could not be written whole (a full disk): one line
        print(f"error: {err}; free space there or pass another --out", file=sys.stderr)
        return 1
    print((config.out / "report.md").read_text(encoding="utf-8"))
    print(f"results written to {args.out}/")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
