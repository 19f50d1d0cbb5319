"""Checks of restored block states: exact keys, finite numbers, types, shapes.

A state comes from ``to_state()`` (or from bytes a host hands back to
``fmi2DeSerializeFMUstate``), so it may be corrupted: every ``from_state``
reads its entries through these functions, which raise ``ValueError``
naming the entry (``"state g11.x[1]"``) instead of accepting NaN, a wrong
type, a missing key or an unknown one. Standard library only.
"""

from __future__ import annotations

import math

__all__ = ["entries", "finite", "integer", "boolean", "finite_list"]


def entries(state, keys, where: str) -> dict:
    """``state`` as a dict with exactly ``keys``; ``ValueError`` names the difference."""
    if not isinstance(state, dict):
        raise ValueError(f"state {where} must be a mapping, got {type(state).__name__}")
    missing = [k for k in keys if k not in state]
    if missing:
        raise ValueError(f"state {where} has no entry {missing[0]!r}")
    unknown = sorted(set(state) - set(keys))
    if unknown:
        raise ValueError(f"state {where} has unknown entries {unknown}")
    return state


def finite(value, where: str) -> float:
    """A finite Real (an int or float, not a bool)."""
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        raise ValueError(f"state {where} must be a number, got {value!r}")
    number = float(value)
    if not math.isfinite(number):
        raise ValueError(f"state {where} must be finite, got {number}")
    return number


def integer(value, where: str, minimum: int | None = None, maximum: int | None = None) -> int:
    """An int (not a bool) within ``[minimum, maximum]``."""
    if isinstance(value, bool) or not isinstance(value, int):
        raise ValueError(f"state {where} must be an integer, got {value!r}")
    if (minimum is not None and value < minimum) or (maximum is not None and value > maximum):
        raise ValueError(f"state {where} = {value} is outside [{minimum}, {maximum}]")
    return int(value)


def boolean(value, where: str) -> bool:
    """A bool."""
    if not isinstance(value, bool):
        raise ValueError(f"state {where} must be true or false, got {value!r}")
    return value


def finite_list(value, where: str, length: int | None = None) -> list[float]:
    """A list of finite Reals, of ``length`` items if given."""
    if not isinstance(value, list):
        raise ValueError(f"state {where} must be a list, got {type(value).__name__}")
    if length is not None and len(value) != length:
        raise ValueError(f"state {where} must have {length} entries, got {len(value)}")
    return [finite(v, f"{where}[{k}]") for k, v in enumerate(value)]
