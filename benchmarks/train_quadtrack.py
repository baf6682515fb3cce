"""Train RDDPG briefly on QuadTrack-v0: the learning curve, then the paper's evaluation beside the controller.

    .venv/bin/python benchmarks/train_quadtrack.py --steps 30000      # about 15 minutes on one core

Writes under ``--out`` (default ``runs/train_quadtrack``): ``model.zip`` and ten checkpoints, ``curve.csv``
(episode cost against env steps and wall-clock seconds, written as episodes end), ``learning_curve.png``,
and the evaluation folders ``nominal/`` and ``uniform/`` of :func:`sb3_robust.benchmark.run_benchmark`
(Traj (1) and Traj (2), no force and i.i.d. uniform +-0.2 N per axis), each with its ``table.md``.

The defaults are the paper's table (learning rates 1e-4 / 1e-4 / 1e-3, batch 256, gamma 0.99, sigma 0.2
for both players, eta 10) with a smaller network, ``[64, 64]``, so that a short budget fits one core.
"""

from __future__ import annotations

import argparse
from pathlib import Path

import gymnasium as gym
import numpy as np
import torch as th
from quadtrack_learning import CurveLogger  # this folder: the script's own directory is on sys.path
from stable_baselines3 import TD3
from stable_baselines3.common.callbacks import CallbackList, CheckpointCallback
from stable_baselines3.common.monitor import Monitor
from stable_baselines3.common.noise import NormalActionNoise

import gym_quad_adv  # noqa: F401  (registers QuadTrack-v0)
from sb3_robust import RDDPG
from sb3_robust.benchmark import load_policy, run_benchmark


class AliveBonus(gym.RewardWrapper):
    """Adds ``bonus`` to every training reward, so that ending the episode forfeits ``bonus / (1 - gamma)``.

    With positive costs and termination, a crash (penalty 1000, then nothing) is cheaper in discounted
    cost than surviving at more than ``1000 (1 - gamma) = 10`` per step: early policies learn to crash.
    The channel stays reachable through this wrapper; evaluation uses the unmodified env.
    """

    def __init__(self, env: gym.Env, bonus: float) -> None:
        super().__init__(env)
        self.bonus = float(bonus)

    def reward(self, reward: float) -> float:
        return float(reward) + self.bonus


def plot_curve(curve: Path, path: Path, title: str = "RDDPG") -> None:
    """The episode costs of ``curve`` (CurveLogger's CSV) against env steps and wall-clock seconds."""
    import matplotlib.pyplot as plt

    data = np.atleast_2d(np.loadtxt(curve, delimiter=",", skiprows=1))
    fig, axes = plt.subplots(1, 2, figsize=(10, 3.6), sharey=True)
    for ax, column, label in ((axes[0], 0, "environment steps"), (axes[1], 1, "wall-clock seconds")):
        ax.plot(data[:, column], data[:, 2], ".", alpha=0.4, label="episode")
        if len(data) >= 10:
            window = max(5, len(data) // 20)
            smooth = np.convolve(data[:, 2], np.ones(window) / window, mode="valid")
            ax.plot(data[window - 1 :, column], smooth, label=f"mean of {window}")
        ax.set_xlabel(label)
        ax.set_yscale("log")
        ax.grid(alpha=0.3)
    axes[0].set_ylabel("episode user cost (training, with the adversary)")
    axes[0].legend()
    fig.suptitle(f"{title} on QuadTrack-v0")
    fig.tight_layout()
    fig.savefig(path, dpi=120)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--steps", type=int, default=30_000)
    parser.add_argument("--eta", type=float, default=10.0)
    parser.add_argument("--net", type=int, nargs="+", default=[64, 64])
    parser.add_argument("--learning-starts", type=int, default=2_000)
    parser.add_argument("--episodes", type=int, default=20, help="evaluation episodes per trajectory")
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--alive-bonus", type=float, default=0.0, help="added to each training reward")
    parser.add_argument("--actor-lr", type=float, default=None, help="RDDPG: both actors' rate (paper: 1e-4)")
    parser.add_argument(
        "--algo", choices=["rddpg", "td3"], default="rddpg", help="td3: stock TD3 without the adversary"
    )
    parser.add_argument("--out", type=Path, default=Path("runs/train_quadtrack"))
    args = parser.parse_args()
    th.set_num_threads(1)
    args.out.mkdir(parents=True, exist_ok=True)

    env: gym.Env = Monitor(gym.make("QuadTrack-v0"))  # inside the bonus: the curve is the env's own cost
    if args.alive_bonus:
        env = AliveBonus(env, args.alive_bonus)
    common = dict(
        learning_starts=args.learning_starts, policy_kwargs=dict(net_arch=list(args.net)), seed=args.seed
    )
    if args.algo == "td3":  # the no-adversary diagnostic: stock TD3 as in hyperparams/td3.yml (lr 1e-3)
        n_actions = int(np.prod(env.action_space.shape))
        noise = NormalActionNoise(np.zeros(n_actions), 0.2 * np.ones(n_actions))
        model = TD3("MlpPolicy", env, learning_rate=1e-3, action_noise=noise, **common)
    else:
        rates = {}
        if args.actor_lr is not None:  # both actors; the critic keeps the paper's 1e-3
            rates = {"learning_rate": args.actor_lr, "adversary_learning_rate": args.actor_lr}
        model = RDDPG("MlpPolicy", env, eta=args.eta, **rates, **common)
    recorder = CurveLogger(args.out / "curve.csv")
    checkpoints = CheckpointCallback(max(args.steps // 10, 1), str(args.out / "checkpoints"), args.algo)
    model.learn(args.steps, callback=CallbackList([recorder, checkpoints]), progress_bar=True)
    model.save(args.out / "model.zip")
    plot_curve(args.out / "curve.csv", args.out / "learning_curve.png", args.algo.upper())

    eval_env = gym.make("QuadTrack-v0")
    policies = {args.algo: model, "controller": load_policy("controller", eval_env)}
    for name, disturbance in (("nominal", "none"), ("uniform", "uniform")):
        result = run_benchmark(
            policies, out=args.out / name, episodes=args.episodes, disturbance=disturbance, bound=0.2, seed=0
        )
        print(f"## {name}\n\n{result['protocol']['markdown']}")


if __name__ == "__main__":
    main()
