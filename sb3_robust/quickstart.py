"""``make quickstart``: train RDDPG on QuadTrack-v0 briefly, save it, and evaluate it beside the controller.

The main job in a few minutes on 2 CPU cores (``python -m sb3_robust.quickstart --help``):

1. train RDDPG (``--timesteps``, default 30 000 env steps, with a progress bar) on 8 QuadTrack-v0
   drones stepped together by :class:`~gym_quad_adv.vector_env.QuadTrackVecEnv`, its adversary acting
   through the disturbance channel within the paper's training bound (0.1 N);
2. save the model to ``--out`` (default ``runs/quickstart/rddpg_quadtrack.zip``);
3. evaluate it and the classical cascaded controller on Traj (1) and Traj (2) under the paper's
   evaluation forces (i.i.d. uniform +-0.2 N per body axis), on common random numbers with the batched
   protocol, print the table and write the cost figure ``evaluation.png`` beside the model.

Training aids, all evaluated away (the evaluation uses the paper's env and cost): the user acts with
authority ``action_scale = 0.3`` around hover, and training episodes fail at 2 m with penalty 5000
(with the paper's 5 m and 1000 an untrained policy pays less by crashing than by flying badly). At this
budget RDDPG does not fly yet: the table shows how far it is from the controller. The RDDPG page of the
docs reports the longer run of ``benchmarks/quadtrack_learning.py`` and what we found.
"""

from __future__ import annotations

import argparse
import time
from pathlib import Path
from typing import Any

import numpy as np
import torch

import gym_quad_adv  # noqa: F401 - registers QuadTrack-v0
from gym_quad_adv.controllers import CascadedController
from gym_quad_adv.vector_env import QuadTrackVecEnv
from sb3_robust.rddpg import RDDPG

__all__ = ["ScaledPolicy", "evaluate_against_controller", "main", "make_model", "make_training_env"]

#: training aids (see the module docstring); the evaluation uses the paper's values
TRAINING_ENV: dict[str, Any] = {
    "trajectory": "random",
    "disturbance_bound": 0.1,
    "zeta": 5000.0,
    "max_position_error": 2.0,
    "action_scale": 0.3,
}


def make_training_env(n_envs: int = 8, seed: int = 0, normalize_reward: bool = True, **overrides: Any):
    """The vectorized training env, monitored, reward normalized (the buffer scales eta's term too)."""
    from stable_baselines3.common.vec_env import VecMonitor, VecNormalize

    venv = VecMonitor(QuadTrackVecEnv(n_envs, seed=seed, **{**TRAINING_ENV, **overrides}))
    return VecNormalize(venv, norm_obs=False, norm_reward=True, gamma=0.99) if normalize_reward else venv


def make_model(env: Any, seed: int = 0, noise: float = 0.1, **kwargs: Any) -> RDDPG:
    """RDDPG with the paper's table: learning rates 1e-4 (user, adversary) and 1e-3 (critic), batch 256,
    gamma 0.99, eta 10; networks [256, 256]; exploration noise ``noise`` for both players."""
    settings: dict[str, Any] = {
        "learning_rate": 1e-4,
        "adversary_learning_rate": 1e-4,
        "critic_learning_rate": 1e-3,
        "eta": 10.0,
        "batch_size": 256,
        "gamma": 0.99,
        "learning_starts": 2_000,
        "action_noise": noise,
        "adversary_noise": noise,
        "policy_kwargs": {"net_arch": [256, 256]},
        "seed": seed,
        "device": "cpu",
    }
    return RDDPG("MlpPolicy", env, **{**settings, **kwargs})


class ScaledPolicy:
    """A model trained with authority ``scale``: ``predict`` returns ``scale`` times its action."""

    def __init__(self, model: Any, scale: float = TRAINING_ENV["action_scale"]) -> None:
        self.model, self.scale = model, float(scale)

    def predict(
        self, observation: np.ndarray, deterministic: bool = True, **_: Any
    ) -> tuple[np.ndarray, None]:
        action, _state = self.model.predict(observation, deterministic=deterministic)
        return self.scale * action, None


def evaluate_against_controller(
    model: Any, episodes: int, out: Path, seed: int = 0, bound: float = 0.2
) -> tuple[str, Any]:
    """Traj (1) and Traj (2) under uniform +-``bound`` N: a Markdown table and the per-episode frame."""
    from sb3_robust.evaluation import env_factory, evaluate
    from sb3_robust.evaluation.report import markdown_table, plot_costs
    from sb3_robust.evaluation.stats import summarize

    policies = {"RDDPG": [ScaledPolicy(model)], "controller": [CascadedController()]}
    table, _ = evaluate(
        policies,
        env_factory("QuadTrack-v0"),
        trajectories=("traj1", "traj2"),
        n_episodes=episodes,
        disturbance="uniform",
        bound=bound,
        seed=seed,
        progress=False,
        backend="batched",
    )
    plot_costs(table, out / "evaluation", title=f"QuadTrack-v0, uniform +-{bound} N forces")
    return markdown_table(summarize(table)), table


def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(
        description="Train RDDPG on QuadTrack-v0 and evaluate it (make quickstart)."
    )
    parser.add_argument("--timesteps", type=int, default=30_000, help="training env steps (default 30000)")
    parser.add_argument("--n-envs", type=int, default=8, help="drones stepped together in training")
    parser.add_argument("--episodes", type=int, default=100, help="evaluation episodes per trajectory")
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--out", type=Path, default=Path("runs/quickstart"), help="output folder")
    args = parser.parse_args(argv)
    if args.timesteps < 1 or args.n_envs < 1 or args.episodes < 1:
        parser.error("--timesteps, --n-envs and --episodes must be positive")
    torch.set_num_threads(1)
    args.out.mkdir(parents=True, exist_ok=True)

    print(f"Training RDDPG on QuadTrack-v0 for {args.timesteps} steps ({args.n_envs} drones at once)...")
    start = time.perf_counter()
    model = make_model(make_training_env(args.n_envs, args.seed), seed=args.seed)
    model.learn(args.timesteps, progress_bar=True)
    path = args.out / "rddpg_quadtrack.zip"
    model.save(path)  # SB3 writes the zip in one piece at the end: an interrupted run leaves no half file
    print(f"trained in {time.perf_counter() - start:.0f} s; saved {path}")

    print(f"Evaluating on Traj (1) and Traj (2), {args.episodes} episodes each, uniform +-0.2 N forces...")
    text, _ = evaluate_against_controller(model, args.episodes, args.out, seed=args.seed)
    print(text)
    print(f"figure: {args.out / 'evaluation.png'}")


if __name__ == "__main__":
    main()
