"""Input checks shared by the environments, the channel and the backends, on plain Python floats."""

from __future__ import annotations

import math
from collections.abc import Sequence

__all__ = ["all_finite"]

_isfinite = math.isfinite


def all_finite(values: Sequence[float]) -> bool:
    """Whether every value is finite (no NaN, no infinity).

    The per-step path's check: numpy's ``isfinite`` costs more than the arithmetic on a 3- to 7-vector.
    The sum is finite only if every value is (an infinity or a NaN makes it infinite or NaN), so the usual
    case is one pass in C; finite values whose sum overflows fall back to the value-by-value check.
    """
    return _isfinite(sum(values)) or all(map(_isfinite, values))
