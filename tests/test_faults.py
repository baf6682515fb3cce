"""Faults from outside: a training killed with SIGKILL leaves none of its processes behind (issue: faults)."""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import textwrap
import time
from pathlib import Path

import pytest

pytestmark = pytest.mark.skipif(not sys.platform.startswith("linux"), reason="reads /proc; SIGKILL semantics")

#: a short training with the asynchronous paper evaluation: its first evaluation comes after 100 steps,
#: and it would go on for far longer than the test waits
TRAINING = textwrap.dedent(
    """
    import sys

    import gymnasium as gym
    from stable_baselines3 import TD3

    import gym_quad_adv  # noqa: F401
    from sb3_robust.evaluation.callbacks import PaperEvalCallback

    if __name__ == "__main__":  # spawn imports this file in the worker: train in the parent only
        callback = PaperEvalCallback(
            eval_freq=100, n_episodes=1, bounds=(0.0,), trajectories=("traj1",), log_path=sys.argv[1],
            asynchronous=True, save_best=False, verbose=0,
        )
        model = TD3("MlpPolicy", gym.make("QuadTrack-v0"), learning_starts=50, train_freq=10,
                    policy_kwargs={"net_arch": [8]}, seed=0)
        model.learn(10_000_000, callback=callback)
    """
)


def _children() -> dict[int, list[int]]:
    """Every live process's children, from ``/proc/<pid>/stat`` (no psutil needed)."""
    children: dict[int, list[int]] = {}
    for entry in Path("/proc").iterdir():
        if not entry.name.isdigit():
            continue
        try:
            stat = (entry / "stat").read_text()
        except OSError:  # it ended while we looked
            continue
        # the name in parentheses may hold spaces: the fields after its closing one are state, ppid, ...
        ppid = int(stat.rsplit(")", 1)[1].split()[1])
        children.setdefault(ppid, []).append(int(entry.name))
    return children


def _descendants(pid: int) -> set[int]:
    children, found, todo = _children(), set(), [pid]
    while todo:
        for child in children.get(todo.pop(), []):
            if child not in found:
                found.add(child)
                todo.append(child)
    return found


def _alive(pid: int) -> bool:
    """Whether ``pid`` runs (a zombie has exited: only its parent has not read its status yet)."""
    try:
        stat = Path(f"/proc/{pid}/stat").read_text()
    except OSError:
        return False
    return stat.rsplit(")", 1)[1].split()[0] != "Z"


def _wait_for(condition, timeout: float, interval: float = 0.2) -> bool:
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        if condition():
            return True
        time.sleep(interval)
    return condition()


def test_a_training_killed_with_sigkill_leaves_no_process_behind(tmp_path):
    script = tmp_path / "train.py"
    script.write_text(TRAINING)
    log = tmp_path / "run"
    training = subprocess.Popen(
        [sys.executable, str(script), str(log)],
        cwd=tmp_path,
        stdout=subprocess.DEVNULL,
        stderr=subprocess.PIPE,
    )
    descendants: set[int] = set()
    try:

        def first_evaluation_done() -> bool:
            assert training.poll() is None, training.stderr.read().decode()[-2000:]
            curve = log / "evaluations.csv"
            return curve.is_file() and len(curve.read_text().splitlines()) > 1  # the header and a row

        assert _wait_for(first_evaluation_done, timeout=45), "no evaluation finished in 45 s"
        # the spawned evaluation worker and multiprocessing's resource tracker, at least
        descendants = _descendants(training.pid)
        assert len(descendants) >= 2, descendants
        os.kill(training.pid, signal.SIGKILL)
        training.wait(timeout=10)
        assert _wait_for(lambda: not any(_alive(pid) for pid in descendants), timeout=5), [
            Path(f"/proc/{pid}/cmdline").read_bytes().replace(b"\0", b" ")[:200]
            for pid in descendants
            if _alive(pid)
        ]
    finally:  # never leave a process of this test behind, whatever failed
        for pid in [training.pid, *descendants]:
            if _alive(pid):
                os.kill(pid, signal.SIGKILL)
        training.wait(timeout=10)
