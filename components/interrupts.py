"""Ctrl-C and SIGTERM that stop a run even where Python would lose them.

CPython turns a signal into a ``KeyboardInterrupt`` raised at whatever
bytecode the main thread runs next. A few places swallow that exception and
go on, printing only "Exception ignored": a ctypes callback (an FMU's
logger), a ``__del__`` (``zipfile``'s, run as each case's archives close), a
weakref finalizer. A Ctrl-C that lands there is lost, and the run goes on to
its end (once in CI a run of eight cases finished with status 0 after Ctrl-C,
most likely so).

Inside :func:`stop_on_signals` each stop signal is also recorded, and
:func:`raise_if_stopped` raises it again: the plan executor calls it before
every point or stretch, and a scenario after every case. A stop that was
raised and heard only unwinds the run a little sooner; one that was lost
stops the run at the next check. Outside the context nothing is recorded
and the check does nothing.
"""

from __future__ import annotations

import contextlib
import signal

__all__ = ["raise_if_stopped", "stop_on_signals"]

_received: list[int] = []      # the stop signals that came inside stop_on_signals


def _message(signum: int) -> str:
    """The interrupt's text: empty for Ctrl-C (as Python's own), the signal otherwise."""
    return "" if signum == signal.SIGINT else f"signal {signum}"


def _stop(signum: int, frame) -> None:
    _received.append(signum)
    raise KeyboardInterrupt(_message(signum))


@contextlib.contextmanager
def stop_on_signals():
    """Within the block, SIGINT and SIGTERM stop the run and are never lost.

    Both raise ``KeyboardInterrupt`` (SIGTERM's says ``signal 15``), so the
    run cleans its temporary folders and keeps its results as on Ctrl-C. A
    SIGINT that the process ignores (a background job) stays ignored. The
    previous handlers come back at the end of the block. Main thread only.
    """
    take_sigint = signal.getsignal(signal.SIGINT) is signal.default_int_handler
    previous = {signum: signal.getsignal(signum) for signum in (signal.SIGINT, signal.SIGTERM)}
    _received.clear()
    try:
        if take_sigint:
            signal.signal(signal.SIGINT, _stop)
        signal.signal(signal.SIGTERM, _stop)
        yield
    finally:
        for signum, handler in previous.items():
            signal.signal(signum, handler)
        _received.clear()


def raise_if_stopped() -> None:
    """Raise ``KeyboardInterrupt`` if a stop signal came inside :func:`stop_on_signals`.

    Raises
    ------
    KeyboardInterrupt
        For the first stop signal that came, whether or not it was heard.
    """
    if _received:
        raise KeyboardInterrupt(_message(_received[0]))
