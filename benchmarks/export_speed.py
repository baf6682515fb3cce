"""Size and speed of the exported C policies, and their closed loop on the paper's protocol.

    python benchmarks/export_speed.py [--algos td3 rddpg ...] [--episodes 20] [--calls 20000]

For each shipped algorithm (seed 1), its user actor exported to C (``sb3_robust.export``):

* the weights' bytes (every float the source holds, 4 bytes each) and the multiply-adds of a forward pass;
* the microseconds per forward pass of the C code on this machine (``cc -O2``, the median of 5 runs of
  ``--calls`` calls over observations of its own episodes);
* an estimate for the Crazyflie's STM32F405 (Cortex-M4F at 168 MHz) from the multiply-adds, at 3 and at 8
  cycles each (the TRM's 3-cycle VMLA/VFMA with the loads hidden; two 2-cycle VLDRs, the VMLA and a branch
  with nothing overlapped), as a share of one tick of the firmware's 1 kHz and 500 Hz loops;
* the closed loop: ``--episodes`` per trajectory under +-0.2 N (seed 0, the benchmark's batched rollout),
  the C policy against the torch model, and, as the yardstick of what rounding alone does in that loop,
  torch's own ``predict`` one observation at a time against the batch (``--no-baseline`` skips it).
"""

from __future__ import annotations

import argparse
import statistics
import subprocess
import sys
import tempfile
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd
import torch

import gym_quad_adv  # noqa: F401
from sb3_robust.evaluation import draw_scenarios, env_factory, rollout
from sb3_robust.evaluation.report import frame_markdown
from sb3_robust.export import (
    C_FLAGS,
    EXPORTABLE_ALGORITHMS,
    CPolicy,
    c_sources,
    compile_shared,
    deployed_actor,
    load_model,
)

ROOT = Path(__file__).resolve().parents[1]
STM32_HZ = 168e6  # the Crazyflie 2.x's STM32F405
CYCLES_PER_MAC = (3, 8)
LOOP_HZ = (1000, 500)  # the firmware's main loop, and its attitude rate
REL_TOL = 1e-4  # the tolerance on an episode's cost

TIMING_MAIN = r"""
#define _POSIX_C_SOURCE 199309L
#include <stdio.h>
#include <stdlib.h>
#include <time.h>
#include "policy.h"

/* argv: observations (raw float32), their count, calls per run, runs; prints ns per call per run */
int main(int argc, char **argv)
{
    if (argc != 5) return 2;
    const long n = atol(argv[2]), calls = atol(argv[3]), runs = atol(argv[4]);
    const size_t floats = (size_t)n * POLICY_OBS_DIM;
    float *obs = malloc(floats * sizeof(float));
    FILE *file = fopen(argv[1], "rb");
    if (!obs || !file || fread(obs, sizeof(float), floats, file) != floats)
        return 1;
    fclose(file);
    float action[POLICY_ACTION_DIM];
    volatile float sink = 0.0f;
    for (long r = 0; r < runs; ++r) {
        struct timespec start, stop;
        clock_gettime(CLOCK_MONOTONIC, &start);
        for (long i = 0; i < calls; ++i) {
            policy_forward(obs + (i % n) * POLICY_OBS_DIM, action);
            sink += action[0];
        }
        clock_gettime(CLOCK_MONOTONIC, &stop);
        printf("%.1f\n", ((stop.tv_sec - start.tv_sec) * 1e9 + (stop.tv_nsec - start.tv_nsec)) / calls);
    }
    free(obs);
    return 0;
}
"""


class RowWise:
    """Torch's own ``predict``, one observation at a time: the same network, other rounding than a batch."""

    def __init__(self, model: Any) -> None:
        self.model = model

    def predict(self, observation: np.ndarray, deterministic: bool = True) -> tuple[np.ndarray, None]:
        rows = [self.model.predict(row, deterministic=True)[0] for row in np.atleast_2d(observation)]
        return np.stack(rows), None


def forward_ns(folder: Path, observations: np.ndarray, calls: int, runs: int = 5) -> float:
    """The median over ``runs`` of the ns per ``policy_forward`` call, compiled with the tests' flags."""
    (folder / "timing_main.c").write_text(TIMING_MAIN)
    binary = folder / "timing"
    command = [
        "cc",
        *C_FLAGS,
        "-o",
        str(binary),
        str(folder / "timing_main.c"),
        str(folder / "policy.c"),
        "-lm",
    ]
    subprocess.run(command, check=True)
    data = folder / "observations.f32"
    np.ascontiguousarray(observations, dtype=np.float32).tofile(data)
    done = subprocess.run(
        [str(binary), str(data), str(len(observations)), str(calls), str(runs)],
        capture_output=True,
        text=True,
        check=True,
    )
    return statistics.median(float(line) for line in done.stdout.split())


def closed_loop(
    model: Any, c_policy: CPolicy, episodes: int, baseline: bool
) -> tuple[list[dict], np.ndarray]:
    """Per trajectory: the C policy's and torch's costs compared; and observations of torch's episodes."""
    make_env = env_factory("QuadTrack-v0")
    rows, frames = [], []
    for trajectory in ("traj1", "traj2"):
        env = make_env(trajectory, 0.2)
        scenarios = draw_scenarios(episodes, 480, 3, "uniform", 0.2, seed=0)
        torch_run = rollout(model, env, scenarios, record=range(min(4, episodes)), backend="batched")
        frames += [record.observations for record in torch_run.records.values()]
        row = {"trajectory": trajectory, "episodes": episodes, "torch failures": int(torch_run.failed.sum())}
        others = {"C": c_policy, "torch one at a time": RowWise(model)} if baseline else {"C": c_policy}
        for label, policy in others.items():
            run = rollout(policy, env, scenarios, backend="batched")
            relative = np.abs(run.cost - torch_run.cost) / np.abs(torch_run.cost)
            row[f"{label}: same failures"] = bool((run.failed == torch_run.failed).all())
            row[f"{label}: within 1e-4"] = f"{int((relative <= REL_TOL).sum())}/{episodes}"
            row[f"{label}: largest"] = float(relative.max())
        rows.append(row)
        env.close()
    return rows, np.concatenate(frames)


def measure(algo: str, episodes: int, calls: int, baseline: bool) -> tuple[dict, list[dict]]:
    loaded = load_model(ROOT / "trained_agents" / algo / "QuadTrack-v0_1" / "QuadTrack-v0.zip")
    actor = deployed_actor(loaded)
    with tempfile.TemporaryDirectory() as tmp:
        folder = Path(tmp)
        header, source = c_sources(actor, "policy", f"{algo} seed 1")
        (folder / "policy.h").write_text(header)
        (folder / "policy.c").write_text(source)
        c_policy = CPolicy(compile_shared([folder / "policy.c"], folder / "libpolicy.so"), 52, 4)
        loop_rows, observations = closed_loop(loaded.model, c_policy, episodes, baseline)
        ns = forward_ns(folder, observations, calls)
    macs = actor.multiply_adds()
    size = {"algorithm": algo, "weights (bytes)": 4 * actor.parameter_count(), "multiply-adds": macs}
    size["C forward here (µs)"] = ns / 1000
    for cycles in CYCLES_PER_MAC:
        micros = macs * cycles / STM32_HZ * 1e6
        size[f"STM32F405 at {cycles} cycles/MAC (µs)"] = micros
        size[f"share of a 1 kHz / 500 Hz tick at {cycles}"] = " / ".join(
            f"{100 * micros * hz / 1e6:.0f} %" for hz in LOOP_HZ
        )
    return size, [{"algorithm": algo, **row} for row in loop_rows]


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument(
        "--algos", nargs="+", default=list(EXPORTABLE_ALGORITHMS), choices=EXPORTABLE_ALGORITHMS
    )
    parser.add_argument("--episodes", type=int, default=20, help="closed-loop episodes per trajectory")
    parser.add_argument("--calls", type=int, default=20_000, help="forward passes per timing run")
    parser.add_argument(
        "--no-baseline", dest="baseline", action="store_false", help="skip torch one at a time"
    )
    args = parser.parse_args()
    torch.set_num_threads(1)
    sizes, loops = [], []
    for algo in args.algos:
        size, loop = measure(algo, args.episodes, args.calls, args.baseline)
        sizes.append(size)
        loops += loop
        print(f"{algo}: done", file=sys.stderr, flush=True)
    print(f"## Size and speed (cc {' '.join(C_FLAGS)})\n")
    print(frame_markdown(pd.DataFrame(sizes), digits=3))
    print(f"\n## Closed loop: {args.episodes} episodes per trajectory, +-0.2 N, against torch's batch\n")
    print(frame_markdown(pd.DataFrame(loops), digits=2))


if __name__ == "__main__":
    main()
