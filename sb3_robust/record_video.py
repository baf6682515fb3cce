"""``python -m sb3_robust.record_video`` / ``sb3-robust-record-video``: rl-zoo3's record_video, registered.

rl-zoo3 makes the env with ``render_mode="rgb_array"`` (offscreen: no display needed) and writes an mp4
through moviepy (declared in the ``zoo`` extra). Pass ``--no-render`` on a headless machine.
"""

from __future__ import annotations

from collections.abc import Sequence


def main(argv: Sequence[str] | None = None) -> None:
    """Register, then run the ``rl_zoo3.record_video`` script (a module-level script, not a function)."""
    import runpy

    from sb3_robust.zoo.cli import run

    run("record_video", lambda: runpy.run_module("rl_zoo3.record_video", run_name="__main__"), argv)


if __name__ == "__main__":
    main()
