"""``python -m sb3_robust.plots {plot_train,all_plots,plot_from_file} ...`` / ``sb3-robust-plots``.

rl-zoo3's plotting scripts read the ``logs/<algo>/<env>_<id>`` folders that train writes; they need no
registration, only the plotting packages of the ``zoo`` extra (seaborn). The sub-command picks the script
and the remaining flags are rl-zoo3's.
"""

from __future__ import annotations

import sys
from collections.abc import Sequence

SCRIPTS = ("plot_train", "all_plots", "plot_from_file")


def main(argv: Sequence[str] | None = None) -> None:
    """Run the rl-zoo3 plotting script named by the first argument with the rest of the command line."""
    import argparse

    parser = argparse.ArgumentParser(prog="sb3-robust-plots", add_help=True)
    parser.add_argument("script", choices=SCRIPTS, help="rl-zoo3 plotting script")
    known, rest = parser.parse_known_args(sys.argv[1:] if argv is None else list(argv))

    from rl_zoo3 import plots

    sys.argv = [f"{parser.prog} {known.script}", *rest]
    getattr(plots, known.script)()


if __name__ == "__main__":
    main()
