"""The fresh attacker's learning curve: how large a budget the attack needs before it stops improving.

The attack study (:func:`~sb3_robust.evaluation.studies.worst_case_study`) trains one stock-SB3 TD3
attacker per frozen policy for a fixed budget. That budget is only fair if the attack has converged by
then: an attacker still improving at its end understates the worst force. This module trains one attacker
per policy for a long budget and, every ``every`` steps, flies the current attacker against the policy on
the same episodes (common random numbers), so that each checkpoint's failure rate and the cost of the
episodes that fly are measured alike. The budget to report is the first checkpoint after which the failure
rate and the flown cost stop moving.

The attacker is :func:`~sb3_robust.evaluation.attacks.train_attacker`'s, with its learning start fixed
(``learning_starts``, 1 000 by default, the 10 000-step study's) so that the curve's early part is the
study's attacker at that budget.

    python -m sb3_robust.evaluation.attack_curve controller rddpg:trained_agents/rddpg/QuadTrack-v0_1 \\
        --bound 0.1 --budget 40000 --every 5000 --out runs/attack_curve

Resumable: a policy whose curve is in ``<out>/curve.csv`` is not trained again.
"""

from __future__ import annotations

import argparse
import sys
from collections.abc import Callable, Sequence
from pathlib import Path

import numpy as np
import pandas as pd
import torch
from stable_baselines3.common.callbacks import BaseCallback

from sb3_robust.common.atomic_files import atomic_write
from sb3_robust.evaluation.attacks import train_attacker
from sb3_robust.evaluation.policy_specs import parse_policies_on
from sb3_robust.evaluation.protocol import PolicyLike, make_env_for
from sb3_robust.evaluation.studies import EnvFactory, env_factory, evaluate

__all__ = ["AttackCheckpoints", "attack_curve", "converged_budget", "plot_curves"]


Measure = Callable[[PolicyLike | None], dict[str, float]]


class AttackCheckpoints(BaseCallback):
    """Every ``every`` attacker steps, the current attacker flown against the policy: one row each.

    :param measure: ``measure(attacker) -> {"failure_rate", "flown_mean_cost", "mean_cost"}``.
    """

    def __init__(self, every: int, measure: Measure) -> None:
        super().__init__()
        self.every = int(every)
        self.measure = measure
        self.rows: list[dict[str, float]] = []

    def _on_step(self) -> bool:
        if self.num_timesteps % self.every == 0:
            self.rows.append({"steps": self.num_timesteps, **self.measure(self.model)})
        return True


def attack_curve(
    policy: PolicyLike,
    make_env: EnvFactory,
    *,
    trajectory: str = "traj1",
    bound: float = 0.1,
    budget: int = 40_000,
    every: int = 5_000,
    n_episodes: int = 20,
    seed: int = 0,
    learning_starts: int = 1_000,
) -> pd.DataFrame:
    """One attacker trained for ``budget`` steps against ``policy``; a row per checkpoint (and step 0).

    :return: ``steps``, ``failure_rate``, ``flown_mean_cost`` (NaN when every episode fails) and
        ``mean_cost``; step 0 is the policy under no attack (the attacker's untrained actor is not
        zero, so the row holds the nominal flight, ``w = 0``).
    """
    if not 0 < every <= budget:
        raise ValueError(f"need 0 < every <= budget, got every={every}, budget={budget}")

    def measure(attacker: PolicyLike | None) -> dict[str, float]:
        adversaries = {} if attacker is None else {("policy", 0, trajectory): attacker}
        episodes, _ = evaluate(
            {"policy": [policy]},
            make_env,
            trajectories=[trajectory],
            n_episodes=n_episodes,
            disturbance="none",
            bound=bound,
            seed=seed,
            adversaries=adversaries,
            record=(),
            progress=False,
            backend="batched",
        )
        flown = episodes.loc[~episodes["failed"], "cost"]
        return {
            "failure_rate": float(episodes["failed"].mean()),
            "flown_mean_cost": float(flown.mean()) if len(flown) else float("nan"),
            "mean_cost": float(episodes["cost"].mean()),
        }

    nominal = {"steps": 0, **measure(None)}
    checkpoints = AttackCheckpoints(every, measure)
    attacker = train_attacker(
        policy,
        make_env_for([policy], make_env, trajectory, bound),
        budget,
        seed=seed,
        td3_kwargs={"learning_starts": min(int(learning_starts), int(budget))},
        callback=checkpoints,
    )
    attacker.get_env().close()
    return pd.DataFrame([nominal, *checkpoints.rows])


def converged_budget(
    curve: pd.DataFrame,
    failure_tolerance: float = 0.05,
    cost_tolerance: float = 0.1,
) -> int:
    """The first checkpoint after which the attack stops improving.

    That is the first step from which every later checkpoint's failure rate is within
    ``failure_tolerance`` of the final one, and its mean cost within ``cost_tolerance`` (relative) of the
    final one. The mean cost holds the failures' penalty, so it also moves when the drone falls sooner.
    """
    final = curve.iloc[-1]
    within = (curve["failure_rate"] - final["failure_rate"]).abs().le(failure_tolerance) & (
        (curve["mean_cost"] / final["mean_cost"] - 1).abs().le(cost_tolerance)
    )
    # the last checkpoint that was not within, plus one: from there on every checkpoint is
    outside = np.flatnonzero(~within.to_numpy())
    first = 0 if len(outside) == 0 else int(outside[-1]) + 1
    return int(curve["steps"].iloc[first])


def plot_curves(curves: pd.DataFrame, path: Path) -> None:
    """Failure rate and mean cost against the attacker's budget, one line per policy."""
    import matplotlib.pyplot as plt

    fig, (ax_fail, ax_cost) = plt.subplots(1, 2, figsize=(10, 3.8))
    for label, curve in curves.groupby("policy", sort=False):
        ax_fail.plot(curve["steps"], 100 * curve["failure_rate"], marker="o", label=label)
        ax_cost.plot(curve["steps"], curve["mean_cost"], marker="o", label=label)
    ax_fail.set(xlabel="attacker training steps", ylabel="failed episodes (%)", ylim=(-3, 103))
    ax_cost.set(xlabel="attacker training steps", ylabel="mean episode cost (failures included)")
    ax_cost.set_yscale("log")
    ax_fail.legend(fontsize=8)
    for ax in (ax_fail, ax_cost):
        ax.grid(alpha=0.3)
    fig.tight_layout()
    with atomic_write(path, "wb") as handle:
        fig.savefig(handle, format=Path(path).suffix.lstrip(".") or "png", dpi=120)
    plt.close(fig)


def main(argv: Sequence[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="python -m sb3_robust.evaluation.attack_curve", description=__doc__,
                                     formatter_class=argparse.RawDescriptionHelpFormatter)  # fmt: skip
    parser.add_argument("policies", nargs="+", help="policy specs, as for python -m sb3_robust.benchmark")
    parser.add_argument("--bound", type=float, default=0.1, help="the attacker's bound in N (default 0.1)")
    parser.add_argument("--budget", type=int, default=40_000, help="attacker training steps")
    parser.add_argument("--every", type=int, default=5_000, help="steps between checkpoints")
    parser.add_argument("--episodes", type=int, default=20, help="episodes per checkpoint")
    parser.add_argument("--trajectory", default="traj1")
    parser.add_argument("--out", type=Path, default=Path("runs/attack_curve"))
    args = parser.parse_args(argv)
    torch.set_num_threads(1)  # the attacker's [64, 64] networks: a second thread only spins
    if not args.bound > 0 or args.episodes < 1 or not 0 < args.every <= args.budget:
        parser.error("need --bound > 0, --episodes >= 1 and 0 < --every <= --budget")
    import gym_quad_adv  # noqa: F401  (registers QuadTrack-v0)

    try:
        policies = parse_policies_on("QuadTrack-v0", args.policies)
    except (ValueError, FileNotFoundError) as error:
        print(f"error: {error}", file=sys.stderr)
        return 2
    args.out.mkdir(parents=True, exist_ok=True)
    path = args.out / "curve.csv"
    done = pd.read_csv(path) if path.is_file() else pd.DataFrame(columns=["policy", "model"])
    for label, models in policies.items():
        for j, model in enumerate(models):
            if ((done["policy"] == label) & (done["model"] == j)).any():
                continue
            curve = attack_curve(
                model, env_factory("QuadTrack-v0"), trajectory=args.trajectory, bound=args.bound,
                budget=args.budget, every=args.every, n_episodes=args.episodes,
            )  # fmt: skip
            curve.insert(0, "model", j)
            curve.insert(0, "policy", label)
            done = pd.concat([done, curve], ignore_index=True)
            # after each policy, whole (renamed into place): an interrupted run keeps what it measured
            with atomic_write(path, "w", newline="") as handle:
                done.to_csv(handle, index=False)
            print(f"{label}#{j}: converged at {converged_budget(curve)} steps", flush=True)
    labelled = done.assign(policy=done["policy"] + "#" + done["model"].astype(str))
    plot_curves(labelled, args.out / "curve.png")
    print(done.to_markdown(index=False, floatfmt=".3g"))
    return 0


if __name__ == "__main__":
    sys.exit(main())
