"""The one search the analyses share: the boundary of a monotone condition on a log scale."""

from __future__ import annotations

import math
from typing import Callable

__all__ = ["boundary"]


def boundary(unsafe: Callable[[float], bool], lo: float, hi: float,
             rel: float = 1e-3) -> float:
    """Smallest ``x`` in ``[lo, hi]`` (to a relative ``rel``) with ``unsafe(x)`` false.

    ``unsafe`` must hold at ``lo`` and fail at ``hi``, and flip once in
    between (safe above the boundary); the interval is halved geometrically.
    """
    while hi / lo > 1.0 + rel:
        mid = math.sqrt(lo * hi)
        lo, hi = (mid, hi) if unsafe(mid) else (lo, mid)
    return float(hi)
