"""The project's exceptions, in one place.

- :class:`FmiError`: an FMU refuses a call; the bridge returns its
  ``fmi2_status`` (fmi2Error) and logs the message (runs inside the FMUs);
- :class:`SimulationError`: a run failed; it keeps the results so far;
- :class:`SimulationInterrupted`: a run was interrupted (a ``KeyboardInterrupt``,
  never counted as a model failure); it keeps the results so far;
- :class:`MasterError`: an FMU call failed in the master (a SimulationError
  naming the instance, call and time, with the FMU's log);
- :class:`AlgebraicLoopError`: the feedthrough graph has a cycle;
- :class:`EcosError`: ecos refused an archive or its process died;
- :class:`LibcosimError`: the same for libcosim.

:func:`interrupt_behind` finds a ``KeyboardInterrupt`` that another
exception replaced (a library's clean-up failing while Ctrl-C unwound it).

Standard library only: FMUs run this module.
"""

from __future__ import annotations

from typing import Sequence

__all__ = ["FmiError", "SimulationError", "SimulationInterrupted", "MasterError",
           "AlgebraicLoopError", "EcosError", "LibcosimError", "interrupt_behind"]


class FmiError(Exception):
    """Refuse an FMI call: the bridge returns ``fmi2_status`` and logs the message."""

    fmi2_status = 3  # fmi2Error


class SimulationError(RuntimeError):
    """A run failed; ``results`` holds every communication point before the failure."""

    def __init__(self, message: str, results):
        super().__init__(message)
        self.results = results


class SimulationInterrupted(KeyboardInterrupt):
    """A run was interrupted (Ctrl-C, or SystemExit inside an FMU call).

    A ``KeyboardInterrupt``, so it stops whatever runs the simulation and is
    never counted as a failure of the model; ``results`` holds every
    communication point recorded before the interrupt.
    """

    def __init__(self, message: str, results):
        super().__init__(message)
        self.results = results


class MasterError(SimulationError):
    """An FMU call failed during a run.

    Attributes
    ----------
    instance, call : str
        Where it failed (``"plant"``, ``"fmi2DoStep"``).
    time : float
        The communication point.
    log : list of str
        The instance's log lines.
    results : ndarray
        Every communication point recorded before the failure.
    """

    def __init__(self, instance: str, call: str, time: float, status, log: list[str],
                 results):
        self.instance, self.call, self.time, self.log = instance, call, time, list(log)
        lines = "\n".join(f"  {line}" for line in log[-20:]) or "  (no log lines)"
        super().__init__(f"{instance}: {call} failed at t = {time} (status {status})\n"
                         f"FMU log of {instance}:\n{lines}", results)


class AlgebraicLoopError(ValueError):
    """The feedthrough graph has a cycle; ``loop`` lists its variables."""

    def __init__(self, loop: Sequence[str]):
        self.loop = list(loop)
        super().__init__("algebraic loop: " + " -> ".join(self.loop))


class EcosError(RuntimeError):
    """ecos refused the archive, failed a call, or its process died."""


class LibcosimError(RuntimeError):
    """libcosim refused an archive, a step failed, or its process failed or died."""


def interrupt_behind(error: BaseException) -> KeyboardInterrupt | None:
    """The ``KeyboardInterrupt`` among ``error``'s causes and contexts, if any.

    An exception raised while an interrupt unwound the stack (e.g. a
    ``ValueError`` from ``zipfile`` closing a half-written archive) replaces
    the interrupt; a caller that records failures must stop on it instead.
    """
    seen = set()
    while error is not None and id(error) not in seen:
        if isinstance(error, KeyboardInterrupt):
            return error
        seen.add(id(error))
        error = error.__cause__ or error.__context__
    return None
