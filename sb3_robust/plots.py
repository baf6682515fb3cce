"""``python -m sb3_robust.plots {plot_train,all_plots,plot_from_file} ...`` / ``sb3-robust-plots``.

rl-zoo3's plotting scripts read the ``logs/<algo>/<env>_<id>`` folders that train writes; they need no
registration, only the plotting packages of the ``zoo`` extra (seaborn). The sub-command picks the script
and the remaining flags are rl-zoo3's.

The scripts take no arguments in Python (each parses ``sys.argv`` itself), so each runs as its own module,
``python -m rl_zoo3.plots.<script> <flags>``, with the flags passed explicitly: this process's
``sys.argv`` is never rewritten.
"""

from __future__ import annotations

import argparse
import subprocess
import sys
from collections.abc import Sequence

__all__ = ["SCRIPTS", "main", "script_command"]

SCRIPTS = ("plot_train", "all_plots", "plot_from_file")


def script_command(script: str, flags: Sequence[str]) -> list[str]:
    """The command line that runs rl-zoo3's plotting ``script`` with ``flags``."""
    if script not in SCRIPTS:
        raise ValueError(f"unknown plotting script {script!r}: choose one of {list(SCRIPTS)}")
    return [sys.executable, "-m", f"rl_zoo3.plots.{script}", *flags]


def main(argv: Sequence[str] | None = None) -> int:
    """Run the rl-zoo3 plotting script named by the first argument with the rest; its exit status."""
    parser = argparse.ArgumentParser(prog="sb3-robust-plots", add_help=True)
    parser.add_argument("script", choices=SCRIPTS, help="rl-zoo3 plotting script")
    known, rest = parser.parse_known_args(sys.argv[1:] if argv is None else list(argv))
    return subprocess.run(script_command(known.script, rest), check=False).returncode


if __name__ == "__main__":
    sys.exit(main())
