"""Rendezvous points for tests that stop a process at a known place: fifos and barriers, never clocks.

A test that kills a worker "in the middle of a trial" must know the trial is running when the signal
lands. :class:`Rendezvous` is an SB3 callback that the trainings of a worker load from a ``-params
callback:`` override (this folder is on their ``PYTHONPATH``). The first training that reaches it passes
and leaves a marker file; the next one writes to the fifo ``arrived`` (which blocks until the test reads)
and then waits on the fifo ``release`` for ever. When the test's read of ``arrived`` returns, the earlier
trial has finished and this one is running, and it stays so until the test kills it.

:func:`wait_for` reads ``arrived``; if the process ends before it gets there, a watcher thread opens the
fifo so that the read returns empty instead of blocking for ever.
"""

from __future__ import annotations

import contextlib
import os
import subprocess
import threading
from collections.abc import Sequence
from pathlib import Path
from typing import Any

from stable_baselines3.common.callbacks import BaseCallback

ARRIVED = "arrived\n"


class Rendezvous(BaseCallback):
    """Let the first training through; block the next one at its first step (see the module doc)."""

    def __init__(self, folder: str, verbose: int = 0) -> None:
        super().__init__(verbose)
        self.folder = Path(folder)
        self.stops = False

    def _on_training_start(self) -> None:
        try:  # the first training creates the marker; "x" fails for every later one
            with open(self.folder / "first_passed", "x"):
                pass
        except FileExistsError:
            self.stops = True

    def _on_step(self) -> bool:
        if not self.stops:
            return True
        with open(self.folder / "arrived", "w") as fifo:  # blocks until the test opens it for reading
            fifo.write(ARRIVED)
        with open(self.folder / "release") as fifo:  # nobody writes: this training waits to be killed
            fifo.read()
        return True


def make_fifos(folder: Path) -> Path:
    folder.mkdir(parents=True, exist_ok=True)
    for name in ("arrived", "release"):
        os.mkfifo(folder / name)
    return folder


def callback_param(folder: Path, *callbacks: dict[str, Any]) -> str:
    """A ``callback:[...]`` value for ``-params``: ``callbacks`` and then the rendezvous."""
    rendezvous = {"rendezvous.Rendezvous": {"folder": str(folder)}}
    return f"callback:{[*callbacks, rendezvous]!r}"


def _unblock_when_done(process: subprocess.Popen, fifo: Path) -> None:
    """Once ``process`` has ended, open the fifo for writing and close it: a reader then reads nothing.

    The open waits for the reader, so the order of the two does not matter. After a rendezvous nobody
    reads again, and this daemon thread just waits until the test session ends.
    """
    process.wait()
    with open(fifo, "w"):
        pass


def wait_for(folder: Path, process: subprocess.Popen) -> bool:
    """Block until ``process``'s second training is at the rendezvous (True) or ``process`` ended (False)."""
    fifo = folder / "arrived"
    threading.Thread(target=_unblock_when_done, args=(process, fifo), daemon=True).start()
    with open(fifo) as reader:
        return reader.read() == ARRIVED


def train_at_barrier(barrier: Any, argv: Sequence[str], log: str) -> None:
    """A spawned process: import everything, wait for the others at ``barrier``, then train ``argv``.

    stdout goes to ``log``, so that the test can read which folder the run printed.
    """
    from sb3_robust.train import main

    with open(log, "w") as out, contextlib.redirect_stdout(out):
        barrier.wait()
        main(list(argv))
