"""``python -m sb3_robust.enjoy`` / ``sb3-robust-enjoy``: rl-zoo3's enjoy with sb3-robust registered.

Headless: pass ``--no-render``. ``--folder`` defaults to ``logs`` (where train writes) instead of
rl-zoo3's ``rl-trained-agents``, whose missing models rl-zoo3 would try to download.
"""

from __future__ import annotations

from collections.abc import Sequence


def main(argv: Sequence[str] | None = None) -> None:
    """Register, then run ``rl_zoo3.enjoy.enjoy()``."""
    from rl_zoo3.enjoy import enjoy

    from sb3_robust.zoo.cli import run

    run("enjoy", enjoy, argv)


if __name__ == "__main__":
    main()
