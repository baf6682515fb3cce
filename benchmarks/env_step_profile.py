"""Where a ``QuadTrack-v0`` step's time goes: the benchmark's loop, for a sampling profiler.

``python -m gym_quad_adv.speed`` says how fast the environment is; this script says where its time
goes. It runs the same loop (``gymnasium.make("QuadTrack-v0")``, uniformly random actions, resets
included) for ``--seconds``, and with ``--summarize`` it reads a raw profile of that loop written by
`py-spy <https://github.com/benfred/py-spy>`_ (a sampling profiler, not a dependency of this package)
and prints CPU microseconds per control step for each function, and for each line of the backend's
step, scaled by the loop's measured speed.

Usage::

    pip install py-spy==0.4.1   # anywhere: it only attaches to the process
    py-spy record -r 1000 -f raw -o profile.txt -- python benchmarks/env_step_profile.py --seconds 40
    python benchmarks/env_step_profile.py --summarize profile.txt

Samples outside the loop (imports, start-up) are left out. A sampled profile is an estimate: a few
percent of the step either way, and it slows the process it samples a little.
"""

from __future__ import annotations

import argparse
import time
from collections import Counter
from pathlib import Path

import gymnasium as gym
import numpy as np

import gym_quad_adv  # noqa: F401  (registers QuadTrack-v0)

_LOOP = "run_loop"  # the profiled function, which the summary looks for in each sampled stack


def run_loop(seconds: float, seed: int = 0) -> float:
    """Step ``QuadTrack-v0`` with random actions for ``seconds``; return the CPU µs per step."""
    env = gym.make("QuadTrack-v0")
    env.reset(seed=seed)
    actions = np.random.default_rng(seed).uniform(-1.0, 1.0, size=(2000, 4)).astype(np.float32)
    steps, start, cpu_start = 0, time.perf_counter(), time.process_time()
    while time.perf_counter() - start < seconds:
        for action in actions:
            _, _, terminated, truncated, _ = env.step(action)
            if terminated or truncated:
                env.reset()
        steps += len(actions)
    env.close()
    return 1e6 * (time.process_time() - cpu_start) / steps


def summarize(profile: Path, us_per_step: float, top: int = 12) -> None:
    """Print the loop's sampled time per function and per line of the backend's step, in µs per step."""
    by_function, by_line, in_loop = Counter(), Counter(), 0
    for row in profile.read_text().splitlines():
        stack, _, count = row.rpartition(" ")
        if _LOOP not in stack:
            continue
        in_loop += int(count)
        leaf = stack.split(";")[-1]  # "function (file:line)"
        function, _, line = leaf.rpartition(":")
        by_function[function] += int(count)
        if "pybullet_backend.py" in function and function.startswith("step "):
            by_line[int(line.rstrip(")"))] += int(count)
    if not in_loop:
        raise SystemExit(f"{profile} holds no sample of {_LOOP}(); record it as the docstring shows")
    scale = us_per_step / in_loop
    print(f"{in_loop} samples in the loop, scaled to {us_per_step:.1f} CPU µs per step")
    for function, count in by_function.most_common(top):
        print(f"  {count * scale:6.2f} µs  {function}")
    lines = ", ".join(f"{line}: {count * scale:.2f}" for line, count in sorted(by_line.items()))
    print(f"  the backend's step, per line: {lines}")


def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seconds", type=float, default=40.0, help="how long the loop runs")
    parser.add_argument("--summarize", type=Path, help="a raw py-spy profile of this script to summarize")
    parser.add_argument(
        "--us-per-step", type=float, help="CPU µs per step to scale by (default: measure 5 s of the loop)"
    )
    args = parser.parse_args(argv)
    if args.summarize is None:
        print(f"{run_loop(args.seconds):.1f} CPU µs per step")
        return
    if not args.summarize.is_file():
        raise SystemExit(f"no profile at {args.summarize}; record one as the docstring shows")
    summarize(args.summarize, args.us_per_step or run_loop(5.0))


if __name__ == "__main__":
    main()
