"""Training speed: stock SB3 TD3 against RDDPG (and the other robust algorithms) on QuadTrack-v0.

Every model gets the same networks, batch size, ``train_freq``, ``gradient_steps``, ``policy_delay`` and
buffer size. After a short warm-up past ``learning_starts``, the models take turns: each round runs
``--steps`` training env steps of every model in turn (``learn(..., reset_num_timesteps=False)``), so that
the load of a shared machine falls on all of them alike. The script prints each model's median env-steps/s
and the median over rounds of the per-round ratio to TD3, all from this one run.

``--widths`` adds a sweep of training steps/s against the network width (two hidden layers of that width,
TD3 and RDDPG side by side in the same way) and writes it to ``docs/_static/training_scaling.png``.

Usage::

    python benchmarks/training_speed.py    # the table (all algorithms) and RDDPG / TD3 at widths 64 and 256
    python benchmarks/training_speed.py --algos TD3 RDDPG --rounds 7 --steps 300 --widths   # table only
    python benchmarks/training_speed.py --algos --widths 64 128 256 400 --sweep-rounds 5   # sweep only

``TD3 (fused Adam)`` is stock TD3 given the fused optimizer that the two-player policies use by default,
to show what of the difference a TD3 user could have too.
"""

from __future__ import annotations

import argparse
import platform
import time
from collections.abc import Callable
from pathlib import Path
from typing import Any

import gymnasium as gym
import numpy as np
import torch as th
from stable_baselines3 import TD3
from stable_baselines3.common.base_class import BaseAlgorithm
from stable_baselines3.common.noise import NormalActionNoise

import gym_quad_adv  # noqa: F401  (registers QuadTrack-v0)
from sb3_robust import NRMDP, PRMDP, RARL, RDDPG, RDPG

ENV_ID = "QuadTrack-v0"
FIGURE = Path(__file__).resolve().parent.parent / "docs" / "_static" / "training_scaling.png"


def make_model(name: str, width: int, seed: int, learning_starts: int, batch_size: int) -> BaseAlgorithm:
    """One model with two hidden layers of ``width``, batch ``batch_size``, train_freq 1, 1 gradient step."""
    env = gym.make(ENV_ID)
    common: dict[str, Any] = dict(
        batch_size=batch_size,
        learning_starts=learning_starts,
        train_freq=1,
        gradient_steps=1,
        buffer_size=100_000,
        seed=seed,
        policy_delay=2,
        policy_kwargs=dict(net_arch=[width, width]),
    )
    n_actions = int(np.prod(env.action_space.shape))
    if name.startswith("TD3"):
        if name == "TD3 (fused Adam)":
            common["policy_kwargs"]["optimizer_kwargs"] = dict(fused=True)
        noise = NormalActionNoise(np.zeros(n_actions), 0.2 * np.ones(n_actions))
        return TD3("MlpPolicy", env, action_noise=noise, **common)
    if name == "RDPG":
        del common["policy_delay"]
        return RDPG("MlpPolicy", env, **common)
    classes: dict[str, Callable[..., BaseAlgorithm]] = {
        "RDDPG": RDDPG,
        "RARL": RARL,
        "PR-MDP": PRMDP,
        "NR-MDP": NRMDP,
    }
    return classes[name]("MlpPolicy", env, **common)


def multiply_adds(width: int, obs_dim: int = 52, u_dim: int = 4, w_dim: int = 3) -> dict[str, int]:
    """Multiply-adds per sample of two consecutive gradient steps (one delayed actor step), by algorithm.

    Each linear layer ``i -> o`` costs ``i * o`` for its forward pass, its weight gradient and its input
    gradient; an input gradient is skipped where autograd skips it (the observation needs none). TD3 is
    stock SB3's (its actor step computes the critic's weight gradients, then discards them); RDDPG is its
    ``train()`` (simultaneous actor step, gradients to the actors' parameters only). The ratio TD3 / RDDPG
    is the speed ratio a machine bound by its matrix products would show.
    """

    def cost(i: int, o: int) -> list[int]:
        return [i * width, width * width, width * o]

    actor, adversary = cost(obs_dim, u_dim), cost(obs_dim, w_dim)
    td3_critic, game_critic = cost(obs_dim + u_dim, 1), cost(obs_dim + u_dim + w_dim, 1)

    def critic_step(actors: list[list[int]], critic: list[int]) -> int:
        # target actors and twin target critics forward; twin critics forward, weight and input gradients
        return sum(map(sum, actors)) + 2 * (4 * sum(critic) - critic[0])

    def backward(net: list[int]) -> int:  # weight gradients, and input gradients below the first layer
        return 2 * sum(net) - net[0]

    td3 = 2 * critic_step([actor], td3_critic) + sum(actor) + 3 * sum(td3_critic) + backward(actor)
    rddpg = (
        2 * critic_step([actor, adversary], game_critic)
        + sum(actor)
        + sum(adversary)
        + 2 * sum(game_critic)
        + backward(actor)
        + backward(adversary)
    )
    return {"TD3": td3, "RDDPG": rddpg}


def race(
    names: list[str], width: int, rounds: int, steps: int, args: argparse.Namespace
) -> dict[str, list[float]]:
    """Env-steps/s of each model in each round, the models taking turns within every round."""
    models = {
        name: make_model(name, width, args.seed, args.learning_starts, args.batch_size) for name in names
    }
    for model in models.values():  # past the warm-up, and every lazy allocation done
        model.learn(args.learning_starts + args.warmup_steps)
    rates: dict[str, list[float]] = {name: [] for name in names}
    for _ in range(rounds):
        for name, model in models.items():
            start = time.perf_counter()
            model.learn(steps, reset_num_timesteps=False)
            rates[name].append(steps / (time.perf_counter() - start))
    for model in models.values():
        model.env.close()
    return rates


def ratio_to(rates: dict[str, list[float]], name: str, reference: str) -> float:
    """Median over rounds of the per-round ratio ``name / reference``."""
    return float(np.median(np.array(rates[name]) / np.array(rates[reference])))


def print_table(rates: dict[str, list[float]], reference: str = "TD3") -> None:
    print(f"{'algorithm':<20} {'env-steps/s (median)':>22} {'ratio to ' + reference:>14}")
    for name, values in rates.items():
        print(f"{name:<20} {np.median(values):>22.1f} {ratio_to(rates, name, reference):>14.3f}")


def sweep(args: argparse.Namespace) -> None:
    import matplotlib
    import matplotlib.ticker

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    names = ["TD3", "RDDPG"]
    medians: dict[str, list[float]] = {name: [] for name in names}
    ratios = []
    for width in args.widths:
        rates = race(names, width, args.sweep_rounds, args.sweep_steps, args)
        for name in names:
            medians[name].append(float(np.median(rates[name])))
        ratios.append(ratio_to(rates, "RDDPG", "TD3"))
        work = multiply_adds(width)
        print(
            f"width {width:>4}: TD3 {medians['TD3'][-1]:7.1f}  RDDPG {medians['RDDPG'][-1]:7.1f}  "
            f"steps/s, ratio {ratios[-1]:.3f} (multiply-adds TD3 / RDDPG {work['TD3'] / work['RDDPG']:.3f})",
            flush=True,
        )
    fig, (ax, ax_ratio) = plt.subplots(1, 2, figsize=(9, 3.5))
    for name, marker in zip(names, "os", strict=True):
        ax.plot(args.widths, medians[name], marker=marker, label=name)
    ax.set_xscale("log", base=2)
    ax.set_yscale("log")
    ax.set_xticks(args.widths, [str(w) for w in args.widths])
    ax.yaxis.set_major_formatter(matplotlib.ticker.ScalarFormatter())
    ax.yaxis.set_minor_formatter(matplotlib.ticker.NullFormatter())
    ax.set_xlabel("hidden width (two layers)")
    ax.set_ylabel("training env-steps/s")
    ax.set_title(f"{ENV_ID}, batch {args.batch_size}, 1 thread")
    ax.legend()
    ax_ratio.plot(args.widths, ratios, marker="o", color="C2", label="measured")
    work = [multiply_adds(w)["TD3"] / multiply_adds(w)["RDDPG"] for w in args.widths]
    ax_ratio.plot(args.widths, work, ls=":", color="C3", label="multiply-adds TD3 / RDDPG")
    ax_ratio.axhline(1.0, color="gray", lw=0.8, ls="--")
    ax_ratio.set_ylim(0.75, max(1.1, 1.05 * max(ratios)))
    ax_ratio.legend(loc="lower left")
    ax_ratio.set_xscale("log", base=2)
    ax_ratio.set_xticks(args.widths, [str(w) for w in args.widths])
    ax_ratio.set_xlabel("hidden width (two layers)")
    ax_ratio.set_ylabel("RDDPG / TD3 (median of rounds)")
    ax_ratio.set_title("side-by-side ratio")
    fig.tight_layout()
    args.figure.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(args.figure, dpi=120)
    print(f"wrote {args.figure}")


def main() -> None:
    parser = argparse.ArgumentParser(
        description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter
    )
    parser.add_argument(
        "--algos",
        nargs="*",
        default=["TD3", "RDDPG", "TD3 (fused Adam)", "RDPG", "RARL", "PR-MDP", "NR-MDP"],
        help="models of the main table (TD3 first: the ratios are to it)",
    )
    parser.add_argument("--width", type=int, default=256, help="hidden width of the main table")
    parser.add_argument("--rounds", type=int, default=5)
    parser.add_argument("--steps", type=int, default=150, help="env steps per model and round")
    parser.add_argument(
        "--widths", nargs="*", type=int, default=[64, 256], help="widths of the sweep (none: skip)"
    )
    parser.add_argument("--sweep-rounds", type=int, default=5)
    parser.add_argument("--sweep-steps", type=int, default=150)
    parser.add_argument("--batch-size", type=int, default=256)
    parser.add_argument("--learning-starts", type=int, default=100)
    parser.add_argument("--warmup-steps", type=int, default=20, help="training steps before timing")
    parser.add_argument("--threads", type=int, default=1)
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--figure", type=Path, default=FIGURE)
    args = parser.parse_args()
    th.set_num_threads(args.threads)
    print(
        f"torch {th.__version__}, {th.get_num_threads()} thread(s), {platform.machine()}, "
        f"{ENV_ID}, net_arch [{args.width}, {args.width}], batch {args.batch_size}, train_freq 1, "
        f"gradient_steps 1, {args.rounds} rounds x {args.steps} steps",
        flush=True,
    )
    if args.algos:
        print_table(race(args.algos, args.width, args.rounds, args.steps, args))
        work = multiply_adds(args.width)
        ratio = work["TD3"] / work["RDDPG"]
        print(f"multiply-adds per sample and two steps: {work}; TD3 / RDDPG {ratio:.3f}")
    if args.widths:
        sweep(args)


if __name__ == "__main__":
    main()
