"""Sample clock of the discrete blocks (DESIGN section 2).

A discrete block with sample time ``Ts`` samples at the first communication
point at or after each sample instant ``t_start + j*Ts`` (tolerance
``1e-9*Ts``); several sample instants inside one communication step give a
single sample. ``Ts = 0`` samples at every communication point. The clock
counts sample instants with an integer, never by summing ``Ts``.
Standard library only.
"""

from __future__ import annotations

import math

from .state import entries, integer
from .timing import TIME_TOLERANCE

__all__ = ["SampleClock"]

#: sample instants are matched to 1e-9 of a sample time (DESIGN 2): the one time
#: tolerance, relative to Ts
SAMPLE_TOLERANCE = TIME_TOLERANCE
#: sample indices are 0 .. INDEX_LIMIT - 1: a sample that would take INDEX_LIMIT is
#: refused, and so is a state that holds it (components/native/support.c, the same)
INDEX_LIMIT = 2**62


class SampleClock:
    """Decides at which communication points a discrete block samples.

    Parameters
    ----------
    sample_time : float
        ``Ts`` in seconds; 0 means every communication point.
    t_start : float
        Time of sample instant 0.
    """

    def __init__(self, sample_time: float, t_start: float = 0.0):
        sample_time = float(sample_time)
        if not math.isfinite(sample_time) or sample_time < 0.0:
            raise ValueError(
                f"sample_time must be finite and >= 0, got {sample_time}")
        self.sample_time = sample_time
        self.t_start = float(t_start)
        self.next_index = 0

    def is_due(self, t: float) -> bool:
        """True if the communication point ``t`` is a sample point."""
        if self.sample_time == 0.0:
            return True
        instant = self.t_start + self.next_index * self.sample_time
        return t >= instant - SAMPLE_TOLERANCE * self.sample_time

    def consume(self, t: float) -> None:
        """Mark the sample taken at ``t``: skip every instant up to ``t``."""
        self.next_index = self.index_after(t)

    def index_after(self, t: float) -> int:
        """The next sample index once the sample at ``t`` is taken (nothing changes).

        Raises
        ------
        ValueError
            If ``t`` is so many sample times away that the index overflows, or
            the index would pass ``INDEX_LIMIT - 1``.
        """
        if self.sample_time == 0.0:
            return self.next_index
        ratio = (t - self.t_start) / self.sample_time + SAMPLE_TOLERANCE
        if not math.isfinite(ratio) or abs(ratio) > 2.0**62:
            raise ValueError(f"t = {t} is too many sample times "
                             f"(sample_time = {self.sample_time}) from the start")
        index = max(self.next_index + 1, math.floor(ratio) + 1)
        if index >= INDEX_LIMIT:
            raise ValueError(f"the sample at t = {t} would take sample index {index}, past the "
                             f"clock's last index {INDEX_LIMIT - 1} (sample_time = "
                             f"{self.sample_time})")
        return index

    def to_state(self) -> dict:
        return {"next_index": self.next_index}

    def from_state(self, state: dict, where: str = "clock") -> None:
        """Restore :meth:`to_state`; ``ValueError`` names a bad entry.

        ``next_index`` must be a sample index the clock can step from: 0 to
        ``INDEX_LIMIT - 1``, and 0 for ``sample_time = 0`` (which samples at
        every point without counting).
        """
        state = entries(state, ("next_index",), where)
        last = 0 if self.sample_time == 0.0 else INDEX_LIMIT - 1
        self.next_index = integer(state["next_index"], f"{where}.next_index", 0, last)
