"""``python -m sb3_robust.export MODEL --format onnx|c [--out DIR] [--adversary]``."""

from __future__ import annotations

import argparse
import sys
from collections.abc import Sequence

from sb3_robust.export.actor import EXPORTABLE_ALGORITHMS
from sb3_robust.export.api import FORMATS, export_policy


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="python -m sb3_robust.export",
        description="Export the deterministic actor of a saved model to ONNX or to a C99 header and source.",
    )
    parser.add_argument(
        "model",
        help=f"[algo:]path.zip of {', '.join(EXPORTABLE_ALGORITHMS)} (the algorithm is read from the zip)",
    )
    parser.add_argument(
        "--format", required=True, choices=FORMATS, help="onnx: <name>.onnx; c: <name>.h and <name>.c"
    )
    parser.add_argument("--out", default=".", help="output folder (default: the current one)")
    parser.add_argument("--adversary", action="store_true", help="export the adversary instead of the user")
    parser.add_argument("--name", default=None, help="file stem and C prefix (default: policy, or adversary)")
    parser.add_argument("--env", dest="env_id", default="QuadTrack-v0", help="the env it was trained on")
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    """The command line; exit status 2, with one line on stderr, on bad input."""
    args = build_parser().parse_args(argv)
    try:
        written = export_policy(
            args.model, args.format, args.out, adversary=args.adversary, name=args.name, env_id=args.env_id
        )
    except (ValueError, FileNotFoundError, ImportError, RuntimeError) as err:
        print(f"error: {err}", file=sys.stderr)
        return 2
    for path in written:
        print(path)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
