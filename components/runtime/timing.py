"""The one time tolerance of the project (DESIGN section 2).

Communication points are ``t_start + k*H`` and carry round-off of a few ulps
of ``t``; two times closer than :data:`TIME_TOLERANCE` relative to their
magnitude (absolute below 1 s) are the same instant. The tolerance never
scales with a step size, so a huge step cannot widen it. Standard library
only: FMUs run this module.
"""

from __future__ import annotations

import math

__all__ = ["TIME_TOLERANCE", "time_tolerance", "is_close", "reached", "number_of_steps"]

#: relative tolerance of every time comparison
TIME_TOLERANCE = 1e-9


def time_tolerance(t: float) -> float:
    """Distance below which two times near ``t`` are the same instant."""
    return TIME_TOLERANCE * max(1.0, abs(t))


def is_close(t: float, s: float) -> bool:
    """True if ``t`` and ``s`` are the same instant (False if either is NaN)."""
    return abs(t - s) <= TIME_TOLERANCE * max(1.0, abs(t), abs(s))


def reached(t: float, t_event: float) -> bool:
    """True at the first communication point at or after ``t_event``."""
    return t >= t_event - time_tolerance(t_event)


def number_of_steps(start_time: float, stop_time: float, step_size: float) -> int:
    """Communication steps from ``start_time`` to ``stop_time``.

    Raises
    ------
    ValueError
        If the step is not positive or the interval not a whole number of
        steps (within :data:`TIME_TOLERANCE` of a step).
    """
    if not (math.isfinite(step_size) and step_size > 0.0):
        raise ValueError(f"step_size must be finite and > 0, got {step_size}")
    if not (math.isfinite(start_time) and math.isfinite(stop_time)) \
            or stop_time < start_time:
        raise ValueError(f"need finite start_time <= stop_time, got "
                         f"{start_time}, {stop_time}")
    ratio = (stop_time - start_time) / step_size
    steps = round(ratio)
    if abs(ratio - steps) > TIME_TOLERANCE * max(1.0, ratio):
        raise ValueError(f"stop_time - start_time = {stop_time - start_time} is "
                         f"not a whole number of steps of {step_size}")
    return int(steps)
