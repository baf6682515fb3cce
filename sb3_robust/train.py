"""``python -m sb3_robust.train`` / ``sb3-robust-train``: rl-zoo3's train with sb3-robust registered.

Every flag of ``python -m rl_zoo3.train`` keeps its meaning; see :mod:`sb3_robust.zoo.cli` for the
defaults the bridge adds. Each run gets a folder of its own (:mod:`sb3_robust.zoo.runs`), also when
several start at once into one ``-f``.
"""

from __future__ import annotations

from collections.abc import Sequence


def main(argv: Sequence[str] | None = None) -> None:
    """Register the algorithms, samplers and env ids, then train through rl-zoo3's ExperimentManager."""
    from sb3_robust.zoo.cli import train

    train(argv)


if __name__ == "__main__":
    main()
