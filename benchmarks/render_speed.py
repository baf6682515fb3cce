"""Cost of a rendered QuadTrack-v0 frame, beside the cost of a step, measured in one run.

    python benchmarks/render_speed.py [--frames 50] [--size 480 360]

Prints ms per ``render()`` at the given size, ms per ``step()`` without rendering, and their ratio.
"""

from __future__ import annotations

import argparse
import time

import gymnasium as gym
import numpy as np

import gym_quad_adv  # noqa: F401


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--frames", type=int, default=50)
    parser.add_argument("--size", type=int, nargs=2, default=(480, 360), metavar=("W", "H"))
    args = parser.parse_args()
    env = gym.make("QuadTrack-v0", render_mode="rgb_array", trajectory="traj1", render_size=tuple(args.size))
    plain = gym.make("QuadTrack-v0", trajectory="traj1")
    env.reset(seed=0)
    plain.reset(seed=0)
    env.render()  # the first frame builds the figure
    start = time.perf_counter()
    for _ in range(args.frames):
        env.step(np.zeros(4))
        env.render()
    render_ms = 1000 * (time.perf_counter() - start) / args.frames
    start = time.perf_counter()
    for _ in range(args.frames * 20):
        plain.step(np.zeros(4))
    step_ms = 1000 * (time.perf_counter() - start) / (args.frames * 20)
    print(f"frame {args.size[0]}x{args.size[1]}: {render_ms:.1f} ms per step + render()")
    print(f"step without rendering: {step_ms:.3f} ms;  ratio {render_ms / step_ms:.0f}x")


if __name__ == "__main__":
    main()
