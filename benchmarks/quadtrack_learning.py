"""Train RDDPG on QuadTrack-v0 and evaluate it beside the cascaded controller.

Writes, under ``--out`` (default ``runs/quadtrack_learning``): ``model.zip`` and checkpoints,
``curve.csv`` (training episode cost against env steps and wall-clock seconds), ``evaluation.md``
(Traj (1) and Traj (2), nominal and under the paper's uniform +-0.2 N forces, batched protocol on common
random numbers), and the figures ``learning_curve.png`` and ``evaluation.png`` (copied to
``docs/_static/`` with ``--docs``).

Choices, and why (2 CPU cores): networks [256, 256] (the hyperparameter files' size; the width sweep of
``benchmarks/training_speed.py`` measured 400-wide layers at about 0.53x the steps/s of 256-wide ones);
8 environments on the vectorized numpy backend with one gradient step per vector step (8 transitions per
update: the updates, not the physics, are the bottleneck); user exploration noise 0.1 on the normalized
motor command instead of the paper's 0.2 (0.2 is about +-40 % thrust per motor); adversary noise 0.1;
eta = 10 and the other values
as the paper.

Training aids (the evaluation uses the paper's env and cost; see the docs' RDDPG page): the user acts
with authority ``--action-scale`` around hover (its normalized action times 0.3: a saturated, untrained
actor cannot flip the drone in one step), and training episodes fail at ``--train-max-error`` with
penalty ``--train-zeta`` (see :func:`train`).

Run: ``python benchmarks/quadtrack_learning.py --steps 400000 --docs`` (about 230 env steps/s measured on
the shared 2-core machine, so about half an hour).
"""

from __future__ import annotations

import argparse
import csv
import shutil
import time
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt
import numpy as np
import torch
from stable_baselines3.common.callbacks import BaseCallback, CallbackList, CheckpointCallback

import gym_quad_adv  # noqa: F401
from sb3_robust import RDDPG
from sb3_robust.quickstart import evaluate_against_controller, make_model, make_training_env

DOCS = Path(__file__).resolve().parent.parent / "docs" / "_static"


class CurveLogger(BaseCallback):
    """Episode cost (total c_user) against env steps and wall-clock time, flushed to CSV as it goes."""

    def __init__(self, path: Path) -> None:
        super().__init__()
        self.path = path
        self.start = time.perf_counter()
        self.file = path.open("w", newline="")
        self.writer = csv.writer(self.file)
        self.writer.writerow(["steps", "seconds", "episode_cost", "episode_length"])

    def _on_step(self) -> bool:
        for info in self.locals["infos"]:
            episode = info.get("episode")
            if episode is not None:
                self.writer.writerow(
                    [
                        self.num_timesteps,
                        round(time.perf_counter() - self.start, 2),
                        -episode["r"],
                        episode["l"],
                    ]
                )
        self.file.flush()
        return True

    def _on_training_end(self) -> None:
        self.file.close()


def train(args: argparse.Namespace, out: Path) -> RDDPG:
    """The quickstart's recipe (:mod:`sb3_robust.quickstart`), longer, with a curve and checkpoints."""
    overrides = {
        "zeta": args.train_zeta,
        "max_position_error": args.train_max_error,
        "action_scale": args.action_scale,
    }
    venv = make_training_env(args.n_envs, args.seed, args.normalize_reward, **overrides)
    model = make_model(
        venv,
        seed=args.seed,
        noise=args.noise,
        policy_kwargs={"net_arch": [args.width, args.width]},
        gradient_steps=args.gradient_steps,
    )
    callbacks = CallbackList(
        [
            CurveLogger(out / "curve.csv"),
            CheckpointCallback(max(args.steps // 10 // args.n_envs, 1), str(out / "checkpoints"), "rddpg"),
        ]
    )
    model.learn(args.steps, callback=callbacks, progress_bar=args.progress)
    model.save(out / "model.zip")
    return model


def plot_curve(out: Path) -> None:
    rows = np.genfromtxt(out / "curve.csv", delimiter=",", names=True)
    if rows.size < 2:
        return
    window = max(1, rows.size // 40)
    kernel = np.ones(window) / window
    smooth = np.convolve(rows["episode_cost"], kernel, mode="valid")
    fig, axes = plt.subplots(1, 2, figsize=(9, 3.5), sharey=True)
    for ax, key, label in ((axes[0], "steps", "env steps"), (axes[1], "seconds", "wall-clock s (2 cores)")):
        ax.plot(rows[key], rows["episode_cost"], ".", ms=2, alpha=0.3, color="C0")
        ax.plot(rows[key][window - 1 :], smooth, color="C0", label=f"mean of {window} episodes")
        ax.set_xlabel(label)
        ax.set_yscale("log")
        ax.grid(alpha=0.3)
    axes[0].set_ylabel("training episode cost (random targets)")
    axes[0].legend()
    fig.suptitle(
        "RDDPG on QuadTrack-v0: training cost (penalty and radius of --train-zeta, --train-max-error)"
    )
    fig.tight_layout()
    fig.savefig(out / "learning_curve.png", dpi=110, metadata={"Software": None})
    plt.close(fig)


def evaluate_both(model: RDDPG, args: argparse.Namespace, out: Path) -> str:
    """Nominal and uniform +-0.2 N, Traj (1) and (2), beside the controller (the cost figure: 0.2 N)."""
    nominal, _ = evaluate_against_controller(model, args.eval_episodes, out / "nominal", args.seed, bound=0.0)
    text, _ = evaluate_against_controller(model, args.eval_episodes, out, args.seed, bound=0.2)
    text = f"### nominal (w = 0)\n\n{nominal}\n### uniform +-0.2 N\n\n{text}"
    (out / "evaluation.md").write_text(text)
    return text


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--steps", type=int, default=200_000, help="env steps (all envs together)")
    parser.add_argument("--n-envs", type=int, default=8)
    parser.add_argument(
        "--width", type=int, default=256, help="hidden units of the two layers of every network"
    )
    parser.add_argument(
        "--gradient-steps",
        type=int,
        default=1,
        help="gradient steps per vector step (n_envs for one per transition)",
    )
    parser.add_argument("--noise", type=float, default=0.1, help="exploration noise of both players")
    parser.add_argument("--eval-episodes", type=int, default=100)
    parser.add_argument("--train-zeta", type=float, default=5000.0, help="failure penalty in training")
    parser.add_argument("--train-max-error", type=float, default=2.0, help="failure radius in training (m)")
    parser.add_argument("--action-scale", type=float, default=0.3, help="user authority around hover")
    parser.add_argument("--normalize-reward", action=argparse.BooleanOptionalAction, default=True)
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--out", type=Path, default=Path("runs/quadtrack_learning"))
    parser.add_argument("--docs", action="store_true", help="copy the figures and tables to docs/_static")
    parser.add_argument("--progress", action="store_true", help="show a progress bar")
    parser.add_argument("--evaluate-only", type=Path, default=None, help="evaluate a saved model.zip")
    args = parser.parse_args()
    torch.set_num_threads(1)
    args.out.mkdir(parents=True, exist_ok=True)
    if args.evaluate_only is not None:
        model = RDDPG.load(args.evaluate_only, device="cpu")
    else:
        model = train(args, args.out)
    plot_curve(args.out)
    (args.out / "nominal").mkdir(exist_ok=True)
    print(evaluate_both(model, args, args.out))
    if args.docs:
        for name in ("learning_curve.png", "evaluation.png"):
            if (args.out / name).exists():
                shutil.copy(args.out / name, DOCS / f"quadtrack_{name}")
        shutil.copy(args.out / "evaluation.md", DOCS / "quadtrack_evaluation.md")


if __name__ == "__main__":
    main()
