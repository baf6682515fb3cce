"""Transfer to Learning to Fly's Crazyflie: our policies on ``backend="l2f"`` against our numpy backend.

    python benchmarks/l2f_transfer.py --episodes 5
    python benchmarks/l2f_transfer.py --episodes 5 --policies mine=rddpg:path/to/model.zip controller

Flies the cascaded controller, the observer-fed controller (``controller_dob``), the cascaded controller
with the gains for rotor lag (``controller_lag``, ``ControllerGains.for_rotor_lag``) and the shipped models
(``trained_agents/rddpg/``, the default RDDPG, and ``trained_agents/td3/``, 5 seeds each) on
``QuadTrack-v0`` with the ``numpy`` backend (our CF2X) and the ``l2f`` backend (L2F's own Crazyflie, in
its own simulator: ``gym_quad_adv.physics.l2f_backend``), on Traj (1) and Traj (2), nominal and under
i.i.d. uniform +-0.2 N, each without rotor lag and with L2F's identified lag (55 ms rising, 249 ms
falling; on the numpy backend it is our first-order lag with the same constants). Every condition
uses the evaluation protocol's common random numbers (``sb3_robust.evaluation.evaluate``, the
sequential rollout backend), so the two simulators meet the same starts and the same forces. Prints a
markdown table: the mean episode cost over every model and episode of a policy, and the failed
episodes out of all; ``--out`` writes the episodes as csv as well. Needs ``pip install -e .[l2f]``.
"""

from __future__ import annotations

import argparse
import time
from pathlib import Path

import pandas as pd

import gym_quad_adv  # noqa: F401
from sb3_robust.evaluation import env_factory, evaluate
from sb3_robust.evaluation.policy_specs import parse_policies_on
from sb3_robust.evaluation.wind import wind_conditions

ROOT = Path(__file__).resolve().parent.parent
ENV = "QuadTrack-v0"
#: label -> policy spec (sb3_robust.evaluation.policy_specs)
POLICIES = {
    "controller_lag": "controller_lag",
    "controller": "controller",
    "controller_dob": "controller_dob",
    "rddpg": str(ROOT / "trained_agents" / "rddpg"),
    "td3": str(ROOT / "trained_agents" / "td3"),
}
BACKENDS = ("numpy", "l2f")
#: rotor lag: label -> rotor_time_constants (L2F's identified Crazyflie, read from l2f 2.0.18)
LAGS = {"none": None, "l2f": (0.0555, 0.2494)}
#: disturbance: label -> (model, bound in N, the model's keyword arguments)
DISTURBANCES: dict[str, tuple[str, float, dict]] = {
    "nominal": ("none", 0.0, {}),
    "uniform 0.2 N": ("uniform", 0.2, {}),
}
#: ``--wind``: the wind study's conditions at the training bound (sb3_robust.evaluation.wind)
WIND = {f"wind {name} 0.1 N": (model, 0.1, kwargs) for name, (model, kwargs) in wind_conditions().items()}
TRAJECTORIES = ("traj1", "traj2")


def run(
    episodes: int,
    seed: int,
    specs: list[str] | None = None,
    trajectories: tuple[str, ...] = TRAJECTORIES,
    lags: tuple[str, ...] = tuple(LAGS),
    wind: bool = False,
) -> pd.DataFrame:
    """Every policy on every (backend, lag, disturbance, trajectory): the episodes table.

    ``specs`` (``label=spec``, :mod:`sb3_robust.evaluation.policy_specs`) replaces the default policies;
    ``wind`` adds the wind study's conditions at 0.1 N.
    """
    policies = parse_policies_on(ENV, specs or [f"{label}={spec}" for label, spec in POLICIES.items()])
    tables = []
    conditions = {**DISTURBANCES, **(WIND if wind else {})}
    for backend in BACKENDS:
        for lag in lags:
            make_env = env_factory(ENV, backend=backend, rotor_time_constants=LAGS[lag])
            for name, (disturbance, bound, kwargs) in conditions.items():
                table, _ = evaluate(
                    policies, make_env, trajectories, episodes, disturbance, bound, seed=seed, record=(),
                    progress=False, disturbance_kwargs=kwargs,
                    columns={"backend": backend, "lag": lag, "disturbance": name},
                )  # fmt: skip
                tables.append(table)
    return pd.concat(tables, ignore_index=True)


def summary(table: pd.DataFrame) -> pd.DataFrame:
    """One row per (policy, trajectory, disturbance, lag), a column pair per backend: cost and failures."""
    keys = ["policy", "trajectory", "disturbance", "lag", "backend"]
    grouped = table.groupby(keys, sort=False)
    cells = (
        grouped["cost"].mean().map("{:.1f}".format) + " (" + grouped["failed"].sum().astype(int).astype(str)
    )
    cells = cells + "/" + grouped["failed"].size().astype(str) + ")"
    wide = cells.unstack("backend")[list(BACKENDS)]
    wide.columns = [f"{b}: cost (failed)" for b in BACKENDS]
    return wide.reset_index()


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--episodes", type=int, default=20, help="episodes per model and condition")
    parser.add_argument("--seed", type=int, default=0, help="seed of the common random numbers")
    parser.add_argument("--out", type=Path, default=None, help="write the episodes table to this csv")
    parser.add_argument(
        "--policies", nargs="+", default=None, help="label=spec policies instead of the default set"
    )
    parser.add_argument("--trajectories", nargs="+", default=list(TRAJECTORIES), help="e.g. traj1 hover")
    parser.add_argument("--lags", nargs="+", choices=list(LAGS), default=list(LAGS), help="rotor lags")
    parser.add_argument("--wind", action="store_true", help="also the wind study's conditions at 0.1 N")
    args = parser.parse_args()
    if args.episodes < 1:
        parser.error(f"--episodes must be >= 1, got {args.episodes}")
    started = time.perf_counter()
    table = run(
        args.episodes, args.seed, args.policies, tuple(args.trajectories), tuple(args.lags), args.wind
    )
    if args.out is not None:
        args.out.parent.mkdir(parents=True, exist_ok=True)
        table.to_csv(args.out, index=False)
    print(summary(table).to_markdown(index=False))
    print(f"\n{args.episodes} episodes per model and condition, {time.perf_counter() - started:.0f} s")


if __name__ == "__main__":
    main()
