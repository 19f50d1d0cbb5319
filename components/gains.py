"""Fuzzy gain sets ``{1: (GE, GCE, GU), 2: (...)}``: checked, signed by the loop directions
and rounded to significant digits (the tuning procedure's last step,
:mod:`scenarios.studies.tune_gains`; the configured loops, :mod:`components.configure`)."""

from __future__ import annotations

import math
from decimal import ROUND_HALF_UP, Decimal
from typing import Mapping

import numpy as np

__all__ = ["checked_gains", "loop_directions", "recorded_model", "round_significant",
           "round_gains"]


def loop_directions(nominal) -> dict[int, float]:
    """Sign of GU per loop: the sign of the nominal diagonal element's gain ``g_ii(0)``.

    Parameters
    ----------
    nominal : mapping
        ``g11`` and ``g22`` (at least) -> elements in either form
        (:class:`~components.runtime.plant.ElementParameters`, ``RationalElement``).

    Returns
    -------
    dict
        Loop (1, 2) -> +1.0 or -1.0.
    """
    from .runtime.plant import element_transfer_function
    directions = {}
    for i in (1, 2):
        num, den, _ = element_transfer_function(nominal[f"g{i}{i}"])
        directions[i] = math.copysign(1.0, num[-1] / den[-1])
    return directions


def recorded_model(nominal) -> dict:
    """The nominal model as a gain file records what its gains were tuned on: each element
    ``[K, zero, T1, T2, delay]`` (section 5's form) or ``{"num", "den", "delay"}``."""
    from .runtime.plant import FIELDS, RationalElement
    return {name: {"num": [float(c) for c in p.num], "den": [float(c) for c in p.den],
                   "delay": float(p.delay)} if isinstance(p, RationalElement)
            else [float(getattr(p, f)) for f in FIELDS] for name, p in nominal.items()}


def checked_gains(gains) -> dict[int, tuple[float, float, float]]:
    """``gains`` as floats.

    Parameters
    ----------
    gains : mapping
        Loops 1 and 2 -> ``(GE, GCE, GU)``.

    Returns
    -------
    dict
        Loop -> the three gains as floats.

    Raises
    ------
    TypeError, ValueError
        Naming what is wrong with ``gains``.
    """
    if not isinstance(gains, Mapping) or set(gains) != {1, 2}:
        raise TypeError(f"gains must map loops 1 and 2 to (GE, GCE, GU), got {gains!r}")
    out = {}
    for loop, values in gains.items():
        if len(values) != 3:
            raise ValueError(f"gains of loop {loop} must be (GE, GCE, GU), got {values!r}")
        out[loop] = tuple(float(v) for v in values)
    return out


def round_significant(value: float, digits: int = 2) -> float:
    """``value`` rounded to ``digits`` significant digits, halves away from zero.

    The decimal shown by ``repr`` is rounded (so 0.125 -> 0.13, 125 -> 130).

    Raises
    ------
    TypeError
        If ``value`` is not a real number or ``digits`` not an int.
    ValueError
        If ``value`` is not finite or ``digits < 1``.
    """
    if isinstance(value, bool) or not isinstance(value, (int, float, np.floating, np.integer)):
        raise TypeError(f"value must be a real number, got {type(value).__name__}")
    if isinstance(digits, bool) or not isinstance(digits, int):
        raise TypeError(f"digits must be an int, got {type(digits).__name__}")
    if digits < 1:
        raise ValueError(f"digits must be at least 1, got {digits}")
    if not math.isfinite(value):
        raise ValueError(f"cannot round the non-finite value {value}")
    if value == 0:
        return 0.0
    exact = Decimal(repr(float(value)))
    quantum = Decimal(1).scaleb(exact.adjusted() - digits + 1)
    rounded = exact.quantize(quantum, rounding=ROUND_HALF_UP)
    if rounded.adjusted() > exact.adjusted():       # 9.96 -> 10.0: one digit too many
        rounded = rounded.quantize(quantum.scaleb(1), rounding=ROUND_HALF_UP)
    return float(rounded)


def round_gains(gains, digits: int = 2) -> dict[int, tuple[float, float, float]]:
    """Every gain of ``gains`` rounded by :func:`round_significant`."""
    return {loop: tuple(round_significant(v, digits) for v in values)
            for loop, values in checked_gains(gains).items()}
