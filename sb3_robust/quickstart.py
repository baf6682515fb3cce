"""``make quickstart``: fly one Traj (1) episode of ``QuadTrack-v0`` under the paper's random forces.

For now the pilot is the classical cascaded controller of :mod:`gym_quad_adv.controllers`; the forces are
the paper's evaluation disturbance, drawn uniformly from [-0.2, 0.2] N per body axis at every control
step. The script prints the episode's cost, term by term (``python -m sb3_robust.quickstart --help``).
"""

from __future__ import annotations

import argparse

import gymnasium as gym

import gym_quad_adv  # noqa: F401 - registers QuadTrack-v0
from gym_quad_adv.controllers import CascadedController

TERMS = (
    ("cost_position", "position   alpha ||e_p||^2"),
    ("cost_velocity", "velocity   beta ||e_v||^2"),
    ("cost_angle", "attitude   epsilon ||(roll, pitch, yaw)||^2"),
    ("cost_penalty", "failure    c_tr"),
    ("cost_user", "total      c_user"),
)


def fly(trajectory: str = "traj1", bound: float = 0.2, seed: int = 0) -> dict[str, float]:
    """One episode with the cascaded controller; returns each cost term summed over the episode."""
    env = gym.make("QuadTrack-v0", trajectory=trajectory, disturbance="uniform", disturbance_bound=bound)
    controller = CascadedController()
    obs, _ = env.reset(seed=seed)
    totals = dict.fromkeys([name for name, _ in TERMS], 0.0)
    steps, terminated, truncated = 0, False, False
    while not (terminated or truncated):
        action, _ = controller.predict(obs)
        obs, _, terminated, truncated, info = env.step(action)
        for name in totals:
            totals[name] += info[name]
        steps += 1
    env.close()
    totals["steps"] = steps
    totals["failed"] = float(terminated)
    return totals


def _print(totals: dict[str, float], trajectory: str, bound: float, seed: int) -> None:
    title = (
        f"QuadTrack-v0, {trajectory}, uniform +-{bound} N forces, seed {seed}: "
        f"{int(totals['steps'])} steps ({totals['steps'] / 48:.1f} s), "
        f"{'FAILED' if totals['failed'] else 'no failure'}"
    )
    try:
        from rich.console import Console
        from rich.table import Table

        table = Table(title=title)
        table.add_column("cost term")
        table.add_column("episode total", justify="right")
        table.add_column("per step", justify="right")
        for name, label in TERMS:
            table.add_row(label, f"{totals[name]:.2f}", f"{totals[name] / totals['steps']:.4f}")
        Console().print(table)
    except ImportError:  # pragma: no cover - rich is a dependency, the plain table is a fallback
        print(title)
        for name, label in TERMS:
            print(f"  {label:45s} {totals[name]:10.2f} {totals[name] / totals['steps']:10.4f}")


def main(argv: list[str] | None = None) -> dict[str, float]:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--trajectory", default="traj1", help="traj1 (default), traj2, hover or random")
    parser.add_argument("--bound", type=float, default=0.2, help="force bound in N (default 0.2)")
    parser.add_argument("--seed", type=int, default=0)
    args = parser.parse_args(argv)
    totals = fly(args.trajectory, args.bound, args.seed)
    _print(totals, args.trajectory, args.bound, args.seed)
    return totals


if __name__ == "__main__":
    main()
