"""Faults from outside: a training killed with SIGKILL leaves none of its processes behind (issue: faults)."""

from __future__ import annotations

import errno
import io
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


# --- Saves that are whole or absent: a full disk partway through a write --------------------------------


class _FullDisk(io.FileIO):
    """A file on a disk with ``left`` bytes free (shared by every file): past them, ``write`` raises ENOSPC.

    The last write that fits is short (a partial write, as a real full disk gives), so a writer that does
    not rename into place would leave a truncated file under its final name.
    """

    left = 0

    def write(self, data) -> int:  # type: ignore[override]
        data = bytes(memoryview(data).cast("B"))
        if _FullDisk.left <= 0:
            raise OSError(errno.ENOSPC, os.strerror(errno.ENOSPC))
        taken = data[: _FullDisk.left]
        _FullDisk.left -= len(taken)
        return super().write(taken)


def _fill_disk_after(monkeypatch, folder: Path, free: int) -> None:
    """Make every file opened for writing under ``folder`` (through ``io.open``, as ``Path.open`` and SB3's
    ``save`` open theirs) live on a disk with ``free`` bytes left."""
    original = io.open
    _FullDisk.left = free

    def fake_open(file, mode="r", buffering=-1, encoding=None, errors=None, newline=None, *args, **kwargs):
        writing = any(flag in mode for flag in "wax+")
        if not writing or not str(file).startswith(str(folder)):
            return original(file, mode, buffering, encoding, errors, newline, *args, **kwargs)
        raw = _FullDisk(file, mode.replace("b", "").replace("t", ""))
        buffered = io.BufferedRandom(raw) if "+" in mode else io.BufferedWriter(raw)
        return buffered if "b" in mode else io.TextIOWrapper(buffered, encoding or "utf-8", errors, newline)

    monkeypatch.setattr(io, "open", fake_open)


def _check_whole(folder: Path) -> list[str]:
    """Every file under a final name loads (zips as SB3 models, CSVs as tables of whole rows); no temporary
    file is left. Returns the names checked."""
    import pandas as pd
    from stable_baselines3 import TD3

    names = []
    for path in sorted(p for p in folder.rglob("*") if p.is_file()):
        assert not path.name.endswith(".tmp"), f"a temporary file was left: {path}"
        names.append(path.name)
        if path.suffix == ".zip":
            TD3.load(path, device="cpu")  # raises on a truncated or empty zip
        elif path.name == "evaluations.csv":
            table = pd.read_csv(path)
            assert not table.isna().any().any(), f"{path} holds a partial row"
    return names


def _paper_eval_training(folder: Path) -> None:
    """TD3 with SB3's CheckpointCallback and a synchronous PaperEvalCallback (which keeps best_model.zip),
    its SB3 saves made whole as the zoo bridge's training makes them."""
    import gymnasium as gym
    from stable_baselines3 import TD3
    from stable_baselines3.common.callbacks import CheckpointCallback

    import gym_quad_adv  # noqa: F401
    from sb3_robust.common.atomic_files import atomic_model_saves
    from sb3_robust.evaluation.callbacks import PaperEvalCallback

    callbacks = [
        CheckpointCallback(save_freq=40, save_path=str(folder), name_prefix="rl_model"),
        PaperEvalCallback(
            eval_freq=40,
            n_episodes=1,
            bounds=(0.0,),
            trajectories=("traj1",),
            log_path=str(folder),
            verbose=0,
        ),
    ]
    model = TD3("MlpPolicy", gym.make("QuadTrack-v0"), learning_starts=20, train_freq=10,
                policy_kwargs={"net_arch": [8]}, seed=0)  # fmt: skip
    with atomic_model_saves():
        model.learn(120, callback=callbacks)


def test_a_full_disk_leaves_every_file_whole_or_absent(tmp_path, monkeypatch):
    from sb3_robust.common.atomic_files import WriteFailed

    _paper_eval_training(tmp_path / "free")  # the whole run, on a disk with room: how much it writes
    written = sum(p.stat().st_size for p in (tmp_path / "free").rglob("*") if p.is_file())
    for fraction in (0.05, 0.3, 0.6, 0.9):  # the disk fills during a checkpoint, a table, a best model...
        folder = tmp_path / f"full_{fraction}"
        folder.mkdir()
        _fill_disk_after(monkeypatch, folder, int(fraction * written))
        with pytest.raises(WriteFailed) as failed:
            _paper_eval_training(folder)
        monkeypatch.undo()
        assert str(failed.value).startswith("could not write ") and f"to {folder}" in str(failed.value)
        assert "No space left on device" in str(failed.value)
        _check_whole(folder)


def test_a_training_on_a_full_disk_stops_with_one_line(tmp_path, monkeypatch, capsys):
    from sb3_robust import train

    argv = ["--algo", "td3", "--env", "LinearGame-v0", "-n", "200", "--eval-freq", "-1", "--num-threads", "1",
            "--save-freq", "50", "-params", "learning_starts:50", "-f", str(tmp_path)]  # fmt: skip
    _fill_disk_after(monkeypatch, tmp_path, 600_000)  # room for some checkpoints, not for all of them
    with pytest.raises(SystemExit) as exit_info:
        train.main(argv)
    monkeypatch.undo()
    assert exit_info.value.code == 1
    err = capsys.readouterr().err
    run = tmp_path / "td3" / "LinearGame-v0_1"
    assert "sb3-robust-train: error: could not write " in err and f"to {run}: No space left on device" in err
    assert "free space there or pass another --log-folder" in err and "Traceback" not in err
    names = _check_whole(run)
    assert "rl_model_50_steps.zip" in names  # the checkpoints that fitted are there, whole
