"""Input checks shared by the environments, the channel and the backends, on plain Python floats."""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import Any

import numpy as np

__all__ = ["all_finite", "check_options", "check_seed"]

_isfinite = math.isfinite


def all_finite(values: Sequence[float]) -> bool:
    """Whether every value is finite (no NaN, no infinity).

    The per-step path's check: numpy's ``isfinite`` costs more than the arithmetic on a 3- to 7-vector.
    The sum is finite only if every value is (an infinity or a NaN makes it infinite or NaN), so the usual
    case is one pass in C; finite values whose sum overflows fall back to the value-by-value check.
    """
    return _isfinite(sum(values)) or all(map(_isfinite, values))


def check_seed(seed: Any) -> None:
    """``reset(seed=...)``: ``None`` or a non-negative integer (not a bool)."""
    if seed is not None and (isinstance(seed, bool) or not isinstance(seed, (int, np.integer)) or seed < 0):
        raise ValueError(f"reset(seed=...) must be a non-negative integer or None, got seed={seed!r}")


def check_options(options: Any, example: str | None = None) -> None:
    """``reset(options=...)``: ``None`` or a dict (a string would be read key by key, letter by letter)."""
    if options is not None and not isinstance(options, dict):
        such_as = f" such as {example}" if example else ""
        raise ValueError(f"reset(options=...) must be a dict{such_as}, got {options!r}")
