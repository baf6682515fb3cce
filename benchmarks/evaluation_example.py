"""The example figures and tables of the "Evaluation protocol" docs page, with a small budget.

    .venv/bin/python benchmarks/evaluation_example.py            # about 10 minutes on 2 cores

It runs ``sb3_robust.benchmark.run_benchmark`` on ``QuadTrack-v0`` for the classical controller and the
zero action (hover thrust), with every study switched on, into ``runs/evaluation_example/``, then copies
the figures and the report into ``docs/_static/evaluation/``. It also draws the L2-gain estimator's
validation: the sinusoid sweep of a resonant linear loop on ``LinearGame-v0`` against its analytic
frequency response (the same check as ``tests/test_evaluation.py``).
"""

from __future__ import annotations

import argparse
import shutil
import time
from pathlib import Path

import gymnasium as gym
import matplotlib.pyplot as plt
import numpy as np
import scipy.linalg
import torch

import gym_quad_adv  # noqa: F401
from sb3_robust import benchmark
from sb3_robust.evaluation import draw_scenarios, hinf_norm, report, rollout, sinusoid_sweep, train_attacker

DOCS = Path(__file__).resolve().parents[1] / "docs" / "_static" / "evaluation"


class Linear:
    def __init__(self, K: np.ndarray) -> None:
        self.K = K

    def predict(self, obs, deterministic=True):
        return self.K @ np.asarray(obs, dtype=np.float64), None


def l2_validation(out: Path) -> str:
    """The sweep of a resonant loop (spectral radius 0.97) against |T(e^{jw})|; returns a Markdown line."""
    theta = 0.5
    A = 0.97 * np.array([[np.cos(theta), -np.sin(theta)], [np.sin(theta), np.cos(theta)]])
    B, D, K = np.array([[0.0], [1.0]]), np.array([[1.0], [0.0]]), np.array([[0.0, -0.05]])
    A_cl = A + B @ K
    C = scipy.linalg.sqrtm(np.eye(2) + K.T @ K).real
    env = gym.make(
        "LinearGame-v0",
        A=A,
        B=B,
        D=D,
        Q=np.eye(2),
        R=np.eye(1),
        disturbance_bound=0.05,
        max_episode_steps=5000,
    )
    freqs = np.linspace(0.0, 0.5, 61)
    rows = sinusoid_sweep(
        Linear(K), env, freqs, 0.05, dt=1.0, min_steps=400, transient=300, reset_options={"state": [0.0, 0.0]}
    )
    fine = np.linspace(0.0, 0.5, 2001)
    exact = [np.linalg.norm(C @ np.linalg.solve(np.exp(2j * np.pi * f) * np.eye(2) - A_cl, D)) for f in fine]
    norm, w_peak = hinf_norm(A_cl, D, C)
    fig, ax = plt.subplots(figsize=(5.5, 3.4))
    ax.plot(fine, exact, "k-", lw=1, label=r"analytic $|T(e^{j2\pi f})|$")
    ax.plot(freqs, [r["gain"] for r in rows], "o", ms=3, label="sinusoid sweep (empirical)")
    ax.axhline(norm, color="C3", ls="--", lw=1, label=f"H∞ norm = {norm:.3f}")
    ax.set_xlabel("frequency (cycles per step)")
    ax.set_ylabel("L2 gain")
    ax.set_yscale("log")
    ax.grid(alpha=0.3)
    ax.legend(fontsize=7)
    fig.tight_layout()
    report.save_figure(fig, out / "l2_validation")
    peak = max(r["gain"] for r in rows)
    return (
        f"H-infinity norm {norm:.4f} at {w_peak / (2 * np.pi):.4f} cycles/step; the sweep's maximum over 61 "
        f"frequencies is {peak:.4f} ({100 * (peak / norm - 1):+.2f} %)."
    )


def attack_on_linear_game() -> str:
    """The attacker against the LQR gain on LinearGame-v0 (the test's setting); returns a Markdown line."""
    bound, policy = 0.5, Linear(np.array([[-0.657]]))
    env = gym.make("LinearGame-v0", disturbance_bound=bound)
    attacker = train_attacker(policy, gym.make("LinearGame-v0", disturbance_bound=bound), 800, seed=0)
    scenarios = draw_scenarios(8, 100, dim=1, bound=bound, seed=0)
    random = rollout(policy, env, scenarios).cost.mean()
    attacked = rollout(policy, env, scenarios, adversary=attacker).cost.mean()
    return (
        f"LinearGame-v0, u = -0.657 x, bound 0.5: mean cost {random:.2f} under uniform forces, "
        f"{attacked:.2f} under an attacker trained for 800 steps ({attacked / random:.1f}x)."
    )


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--out", default="runs/evaluation_example")
    parser.add_argument("--episodes", type=int, default=20)
    args = parser.parse_args()
    torch.set_num_threads(1)  # small networks: one thread is fastest, and the machine is shared
    out = Path(args.out)
    DOCS.mkdir(parents=True, exist_ok=True)
    started = time.perf_counter()
    probe = gym.make("QuadTrack-v0", trajectory="traj1", disturbance_bound=0.2)
    try:
        policies = benchmark.parse_policies(["controller", "zero"], probe)
    except ValueError as err:  # the classical controller is not built yet: the zero action alone
        print(f"warning: {err}; evaluating the zero action only")
        policies = benchmark.parse_policies(["zero"], probe)
    probe.close()
    benchmark.run_benchmark(
        policies,
        out=out,
        episodes=args.episodes,
        studies_to_run=benchmark.STUDIES,
        sweep_bounds=(0.0, 0.1, 0.2, 0.3),
        sweep_episodes=10,
        attack_steps=2000,
        attack_episodes=10,
        mismatch_scales=(0.7, 1.0, 1.3),
        mismatch_episodes=5,
        l2_frequencies=(0.0, 0.5, 1.0, 2.0, 4.0, 8.0, 16.0, 24.0),
        l2_sweep_kwargs={"periods": 4},
        eta=10.0,
    )
    elapsed = time.perf_counter() - started
    line = l2_validation(DOCS)
    attack_line = attack_on_linear_game()
    copies = {
        "protocol/costs": "costs",
        "protocol/trajectory_traj1": "trajectory_traj1",
        "protocol/trajectory_traj2": "trajectory_traj2",
        "sweep/curve": "sweep",
        "attack/costs": "attack",
        "mismatch/mismatch_traj1": "mismatch_traj1",
        "l2/gain_vs_frequency": "gain_vs_frequency",
    }
    for source, target in copies.items():
        for ext in (".png",):  # the docs show PNGs; the SVGs stay in --out
            if (out / (source + ext)).exists():
                shutil.copyfile(out / (source + ext), DOCS / (target + ext))
    text = (out / "report.md").read_text(encoding="utf-8")
    text += f"\n## L2-gain estimator on a linear loop\n\n{line}\n"
    text += f"\n## Attacker on a linear loop\n\n{attack_line}\n\nBenchmark wall time: {elapsed:.0f} s\n"
    (DOCS / "report.md").write_text(text, encoding="utf-8")
    print(text)


if __name__ == "__main__":
    main()
