"""``python -m sb3_robust.train`` / ``sb3-robust-train``: rl-zoo3's train with sb3-robust registered.

Every flag of ``python -m rl_zoo3.train`` keeps its meaning; see :mod:`sb3_robust.zoo.cli` for the
defaults the bridge adds.
"""

from __future__ import annotations

from collections.abc import Sequence


def main(argv: Sequence[str] | None = None) -> None:
    """Register the algorithms, samplers and env ids, then run ``rl_zoo3.train.train()``."""
    from rl_zoo3.train import train

    from sb3_robust.zoo.cli import run

    run("train", train, argv)


if __name__ == "__main__":
    main()
