"""The one plan executor: the time loop that every simulator of the loop runs.

At every communication point ``t_k = t_start + k*H`` (time from the integer
``k``, never a running sum) the executor applies the parameter changes due
at ``t_k``, lets the simulator propagate the values of that point (read
outputs, set inputs), records one row, and then lets it step everything to
``t_{k+1}``. The reference simulator (core blocks) and the FMPy master (raw
FMI calls) differ only in those callables.

A simulator may also run whole stretches of points in one call (``chunk``,
the master's C kernel): the executor then hands it every stretch without a
parameter change, at most ``chunk_size`` points long, and runs the points
where a change is due itself.

A failure keeps the rows so far: an interrupt (``KeyboardInterrupt``, also
when an FMU re-raises it or :func:`~components.interrupts.raise_if_stopped`
raises again one that Python lost, or ``SystemExit``) becomes
:class:`~components.runtime.errors.SimulationInterrupted` ("interrupted at t
= ..."), any other exception goes through the simulator's ``failure``
callback, which names what failed.
"""

from __future__ import annotations

from typing import Callable, Sequence

import numpy as np

from .interrupts import raise_if_stopped
from .results import structured
from .runtime.errors import SimulationInterrupted
from .runtime.timing import reached

__all__ = ["execute"]


def execute(steps: int, start_time: float, step_size: float, record: Sequence[str],
            propagate: Callable[[int, float], None], read: Callable[[np.ndarray], None],
            advance: Callable[[float, float], None], *, initialise: Callable[[], None] = None,
            finish: Callable[[], None] = None, changes: Sequence[tuple] = (),
            apply_change: Callable[[str, object], None] = None,
            failure: Callable[[Exception, float, np.ndarray], Exception] = None,
            where: dict | None = None, progress: Callable[[int], None] = None,
            chunk: Callable[[int, int, np.ndarray], None] = None,
            chunk_size: int = 512) -> np.ndarray:
    """Run the loop and return its recorded rows.

    Parameters
    ----------
    steps : int
        Communication steps; ``steps + 1`` points are recorded.
    start_time, step_size : float
    record : sequence of str
        Names of the recorded columns after ``time``.
    propagate : callable
        ``propagate(k, t)``: read outputs and set inputs at point ``k``.
    read : callable
        ``read(row)``: fill ``row[1:]`` with the recorded values (the
        executor writes the time column).
    advance : callable
        ``advance(t, h)``: step every block from ``t`` to ``t + h``.
    initialise, finish : callable, optional
        Called before the first point and after the last one.
    changes : sequence of (time, target, value)
        Parameter changes, applied by ``apply_change(target, value)`` at the
        first point at or after their time (before its propagation).
    failure : callable, optional
        ``failure(error, t, partial)`` returns the exception to raise for an
        ``Exception`` (default: re-raise it).
    where : dict, optional
        The simulator keeps what it is calling in it; the executor adds the
        ``time`` of the point where the run stopped (failed, interrupted or
        finished) before it calls ``failure``.
    progress : callable, optional
        ``progress(k)`` after each step (after each stretch with ``chunk``).
    chunk : callable, optional
        ``chunk(k_from, k_to, data)``: for each point ``k`` of ``k_from ..
        k_to - 1`` advance from ``t_(k-1)``, propagate ``t_k`` and fill row
        ``k`` of ``data`` (the plain array, time first). An exception it
        raises with a ``point`` attribute stopped at that point (its rows
        before it are kept).
    chunk_size : int
        The longest stretch (Ctrl-C and progress come between stretches).

    Returns
    -------
    ndarray
        Structured array, ``time`` first.
    """
    where = {} if where is None else where
    data = np.zeros((steps + 1, len(record) + 1))
    changes = sorted(changes, key=lambda change: change[0])
    pending = len(changes)
    rows = k = 0

    def partial():
        # the rows so far, and where the run was: the time column from k, as in the loop
        where["time"] = start_time + k * step_size
        data[:rows, 0] = start_time + np.arange(rows) * step_size
        return structured(data[:rows], record)

    try:
        try:
            if initialise is not None:
                initialise()
            next_change = 0
            while True:
                raise_if_stopped()      # a Ctrl-C that Python lost stops the run here
                t = start_time + k * step_size
                while next_change < pending and reached(t, changes[next_change][0]):
                    apply_change(changes[next_change][1], changes[next_change][2])
                    next_change += 1
                propagate(k, t)
                read(data[k])
                rows = k + 1
                if k == steps:
                    break
                if chunk is not None:    # the next points, up to a change, in one stretch
                    end = min(steps + 1, k + 1 + chunk_size, steps + 1 if next_change == pending
                              else _point_of(changes[next_change][0], start_time, step_size,
                                             k + 1))
                    if end > k + 1:
                        chunk(k + 1, end, data)
                        k, rows = end - 1, end
                        if progress is not None:
                            progress(k)
                        if k == steps:
                            break
                advance(start_time + k * step_size, step_size)
                k += 1
                if progress is not None:
                    progress(k)
            if finish is not None:
                finish()
        except Exception as error:
            if failure is None:
                raise
            if getattr(error, "point", None) is not None:      # a stretch stopped there
                k = rows = error.point
            results = partial()
            raise failure(error, where["time"], results) from error
    except (KeyboardInterrupt, SystemExit) as stop:
        results = partial()
        detail = ", ".join(f"{k} {v}" for k, v in where.items() if k != "time")
        raise SimulationInterrupted(
            f"interrupted at t = {where['time']}" + (f" ({detail})" if detail else ""),
            results) from stop
    where["time"] = start_time + k * step_size
    data[:, 0] = start_time + np.arange(steps + 1) * step_size
    return structured(data, record)


def _point_of(time: float, start_time: float, step_size: float, first: int) -> int:
    """The first point ``k >= first`` at which an event at ``time`` is reached."""
    k = max(first, int((time - start_time) / step_size) - 1)
    while not reached(start_time + k * step_size, time):
        k += 1
    return k
