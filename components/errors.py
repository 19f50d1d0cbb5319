"""The project's exceptions, in one place.

- :class:`FmiError`: an FMU refuses a call; the bridge returns its
  ``fmi2_status`` (fmi2Error) and logs the message (runs inside the FMUs);
- :class:`SimulationError`: a run failed; it keeps the results so far;
- :class:`SimulationInterrupted`: a run was interrupted (a ``KeyboardInterrupt``,
  never counted as a model failure); it keeps the results so far.

Standard library only: FMUs run this module.
"""

from __future__ import annotations

__all__ = ["FmiError", "SimulationError", "SimulationInterrupted"]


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
