"""Where a policy holds the drone with no force: its command at the target, and its nominal offset.

For each model: the user's motor command at the target state (no position or velocity error, level, at
rest, every stacked frame alike; the hover command is 0 and -1 is motors off), its collective (the mean of
the four), the adversary's force there (``predict_disturbance``, N, body frame), and over one nominal
Traj (1) episode (seed 0) the mean position error ``e_p = p_target - p`` after its first 100 steps with
its spread, and the episode's cost.

    python studies/robust_game/equilibrium.py   # the default, the recipe's RDDPG and TD3 (seeds 1 to 5),
                                                # into docs/_static/equilibrium.md
"""

from __future__ import annotations

import argparse
from pathlib import Path

import gymnasium as gym
import numpy as np
import pandas as pd
from stable_baselines3 import TD3

import gym_quad_adv  # noqa: F401  (registers QuadTrack-v0)
from sb3_robust import RDDPG

REPO = Path(__file__).resolve().parents[2]
MODELS = {
    "the default RDDPG": ("rddpg", REPO / "trained_agents" / "rddpg"),
    "the recipe's RDDPG": ("rddpg", REPO / "trained_agents" / "recipe" / "rddpg"),
    "the recipe's TD3": ("td3", REPO / "trained_agents" / "recipe" / "td3"),
}
SETTLED = 100  # control steps (about 2 s) before the offset is read


def at_target(width: int) -> np.ndarray:
    """The observation of a drone at rest on its target, level: 4 equal frames (and no force estimate)."""
    frame = np.zeros(13, dtype=np.float32)
    frame[6] = 1.0  # the quaternion (1, 0, 0, 0)
    frames = np.tile(frame, 4)
    return np.concatenate([np.zeros(width - len(frames), dtype=np.float32), frames])


def nominal_offset(model, env: gym.Env) -> tuple[np.ndarray, np.ndarray, float]:
    """One nominal Traj (1) episode: the mean and std of e_p after SETTLED steps, and its cost."""
    obs, _ = env.reset(seed=0)
    errors, cost, done = [], 0.0, False
    while not done:
        action, _ = model.predict(obs, deterministic=True)
        obs, reward, terminated, truncated, info = env.step(action)
        errors.append(np.asarray(info["target_position"]) - np.asarray(info["position"]))
        cost, done = cost - float(reward), terminated or truncated
    settled = np.array(errors[SETTLED:])
    return settled.mean(axis=0), settled.std(axis=0), cost


def _vector(values: np.ndarray) -> str:
    return "(" + ", ".join(f"{float(v):+.2f}" for v in values) + ")"


def row(algo: str, path: Path) -> dict[str, object]:
    model = (TD3 if algo == "td3" else RDDPG).load(path)
    obs = at_target(model.observation_space.shape[0])
    command, _ = model.predict(obs, deterministic=True)
    env = gym.make("QuadTrack-v0", trajectory="traj1", disturbance="none")
    mean, spread, cost = nominal_offset(model, env)
    force = model.predict_disturbance(obs) if algo != "td3" else None
    return {
        "command at the target": _vector(command),
        "collective": round(float(command.mean()), 2),
        "adversary's force there (N)": _vector(force) if algo != "td3" else "",
        "nominal e_p, mean (m)": _vector(mean),
        "its std (m)": round(float(np.linalg.norm(spread)), 3),
        "cost": round(cost),
    }


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--seeds", type=int, nargs="+", default=[1, 2, 3, 4, 5])
    parser.add_argument("--out", type=Path, default=REPO / "docs" / "_static" / "equilibrium.md")
    args = parser.parse_args()
    rows = []
    for name, (algo, folder) in MODELS.items():
        for seed in args.seeds:
            path = folder / f"QuadTrack-v0_{seed}" / "QuadTrack-v0.zip"
            rows.append({"models": name, "seed": seed, **row(algo, path)})
    text = pd.DataFrame(rows).to_markdown(index=False) + "\n"
    print(text)
    args.out.write_text(text)


if __name__ == "__main__":
    main()
