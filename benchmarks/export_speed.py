"""Size and speed of the exported C policies, and their closed loop on the paper's protocol.

    python benchmarks/export_speed.py [--algos td3 rddpg ...] [--episodes 20] [--calls 20000]

For each shipped algorithm (seed 1), its user actor exported to C (``sb3_robust.export``):

* the weights' bytes (every float the source holds, 4 bytes each) and the multiply-adds of a forward pass;
* the microseconds per forward pass of the C code on this machine (``cc -O2``, the fastest of 5 runs of
  ``--calls`` calls over observations of its own episodes);
* an estimate for the Crazyflie's STM32F405 (Cortex-M4F at 168 MHz) from the multiply-adds, at 3 to 8
  cycles each (the TRM's 3-cycle VMLA/VFMA with the loads hidden; two 2-cycle VLDRs, the VMLA and a branch
  with nothing overlapped), as a share of one tick of the firmware's 1 kHz and 500 Hz loops and of the
  CPU when it runs at 48 Hz;
* the largest differences of the C and the ONNX actions from ``predict`` on those observations;
* the closed loop: ``--episodes`` per trajectory under +-0.2 N (seed 0, the benchmark's batched rollout),
  the C policy against the torch model, and, as the yardstick of what rounding alone does in that loop,
  torch's own ``predict`` one observation at a time against the batch (``--no-baseline`` skips it).

``--part speed`` measures the first three only (seconds), ``--part loop`` the closed loop only.
"""

from __future__ import annotations

import argparse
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
    OnnxPolicy,
    c_sources,
    compile_shared,
    deployed_actor,
    load_model,
    onnx_model,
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
    """The fastest of ``runs`` of ns per ``policy_forward`` call (the machine is shared: the fastest run is
    the one least disturbed), compiled with the tests' flags."""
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
    return min(float(line) for line in done.stdout.split())


def episodes_of(model: Any, trajectory: str, episodes: int, record: int = 0) -> tuple[Any, Any, Any]:
    """``(env, scenarios, torch's rollouts)``: the protocol's draws (+-0.2 N, seed 0) on ``trajectory``."""
    env = env_factory("QuadTrack-v0")(trajectory, 0.2)
    scenarios = draw_scenarios(episodes, 480, 3, "uniform", 0.2, seed=0)
    return env, scenarios, rollout(model, env, scenarios, record=range(record), backend="batched")


def closed_loop(model: Any, c_policy: CPolicy, episodes: int, baseline: bool) -> list[dict]:
    """Per trajectory: the C policy's costs and failures against torch's (and torch's one at a time)."""
    rows = []
    for trajectory in ("traj1", "traj2"):
        env, scenarios, torch_run = episodes_of(model, trajectory, episodes)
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
    return rows


def size_and_speed(algo: str, model: Any, actor: Any, folder: Path, calls: int) -> dict:
    """The weights' bytes, the multiply-adds, the µs here, the STM32F405 estimate from the multiply-adds,
    and the largest differences of the C and ONNX actions from ``predict`` on the model's own episodes."""
    frames = []
    for trajectory in ("traj1", "traj2"):  # observations of the model's own episodes, 2 per trajectory
        env, _, run = episodes_of(model, trajectory, 2, record=2)
        frames += [record.observations for record in run.records.values()]
        env.close()
    observations = np.concatenate(frames).astype(np.float32)
    macs = actor.multiply_adds()
    size = {"algorithm": algo, "weights (bytes)": 4 * actor.parameter_count(), "multiply-adds": macs}
    size["C forward here (µs)"] = forward_ns(folder, observations, calls) / 1000
    low, high = (macs * cycles / STM32_HZ * 1e6 for cycles in CYCLES_PER_MAC)
    size["STM32F405 estimate (µs)"] = f"{low:.0f} to {high:.0f}"
    for hz in LOOP_HZ:
        size[f"of a {hz} Hz tick"] = f"{100 * low * hz / 1e6:.0f} to {100 * high * hz / 1e6:.0f} %"
    size["of the CPU at 48 Hz"] = f"{100 * low * 48 / 1e6:.1f} to {100 * high * 48 / 1e6:.1f} %"
    expected = model.predict(observations, deterministic=True)[0]
    c_policy = CPolicy(compile_shared([folder / "policy.c"], folder / "libpolicy.so"), 52, 4)
    (folder / "policy.onnx").write_bytes(onnx_model(actor).SerializeToString())
    size["observations"] = len(observations)
    size["C: largest difference"] = float(np.abs(c_policy.predict(observations)[0] - expected).max())
    onnx_actions = OnnxPolicy(folder / "policy.onnx").predict(observations)[0]
    size["ONNX: largest difference"] = float(np.abs(onnx_actions - expected).max())
    return size


def measure(algo: str, args: argparse.Namespace) -> tuple[list[dict], list[dict]]:
    """``([size row], closed-loop rows)`` of one shipped algorithm, as ``args.part`` asks."""
    loaded = load_model(ROOT / "trained_agents" / algo / "QuadTrack-v0_1" / "QuadTrack-v0.zip")
    actor = deployed_actor(loaded)
    with tempfile.TemporaryDirectory() as tmp:
        folder = Path(tmp)
        header, source = c_sources(actor, "policy", f"{algo} seed 1")
        (folder / "policy.h").write_text(header)
        (folder / "policy.c").write_text(source)
        sizes = [size_and_speed(algo, loaded.model, actor, folder, args.calls)] if args.part != "loop" else []
        if args.part == "speed":
            return sizes, []
        c_policy = CPolicy(compile_shared([folder / "policy.c"], folder / "libpolicy.so"), 52, 4)
        loop = closed_loop(loaded.model, c_policy, args.episodes, args.baseline)
    return sizes, [{"algorithm": algo, **row} for row in loop]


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
    parser.add_argument("--part", choices=("all", "speed", "loop"), default="all", help="what to measure")
    args = parser.parse_args()
    torch.set_num_threads(1)
    sizes, loops = [], []
    for algo in args.algos:
        size, loop = measure(algo, args)
        sizes += size
        loops += loop
        print(f"{algo}: done", file=sys.stderr, flush=True)
    if sizes:
        print(f"## Size and speed (cc {' '.join(C_FLAGS)})\n")
        print(frame_markdown(pd.DataFrame(sizes), digits=3))
    if loops:
        print(f"\n## Closed loop: {args.episodes} episodes per trajectory, +-0.2 N, against torch's batch\n")
        print(frame_markdown(pd.DataFrame(loops), digits=2))


if __name__ == "__main__":
    main()
