"""Typed results of a run: the metrics per output and the record of a case.

:class:`RunRecord` is what :func:`scenarios.runner.run_case` returns and what
``metrics.json`` stores (``to_json`` / ``from_json``); the report reads it by
attribute. A metric that cannot be a finite number is stored as ``null``
with its reason in ``RunRecord.null_reasons``, never as NaN or infinity.
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass, field, fields

__all__ = ["OutputMetrics", "RunRecord", "finite_or_none"]


def finite_or_none(value, name: str, reasons: dict) -> float | None:
    """``value`` as a float if finite; else None, with the reason recorded under ``name``."""
    if value is None:
        return None
    number = float(value)
    if math.isfinite(number):
        return number
    reasons[name] = f"not finite ({number})"
    return None


@dataclass
class OutputMetrics:
    """The metrics of one output ``y_i`` on the true plant output (DESIGN 9)."""

    IAE: float | None
    ISE: float | None
    peak_deviation: float | None
    #: None: not settled (still outside the 5 % band in the last 5 % of the run)
    settling_time: float | None
    total_variation_u: float | None
    #: RMS of ``d_hat - d_in`` after the transient (input disturbances only)
    rms_d_hat_minus_d_in: float | None = None


@dataclass
class RunRecord:
    """One case of an experiment, as run.

    Attributes
    ----------
    key, label : str
        File stem of the case's CSV and SSP, and its legend text.
    idob : bool
        Whether the Idobs were enabled.
    error : str or None
        Why the run failed (its CSV holds the rows before the failure).
    stable : bool
        :func:`scenarios.runner.classify_stability`.
    stability : str
        The reason of that verdict.
    metrics : dict of str to OutputMetrics, or None
        ``"y1"``, ``"y2"``; None if the run failed.
    rows : int
        Communication points recorded.
    null_reasons : dict
        ``"y1.IAE"`` -> why that metric is null.
    extra : dict
        Metrics of the scenario itself (JSON values).
    """

    key: str
    label: str
    idob: bool
    error: str | None
    stable: bool
    stability: str
    metrics: dict[str, OutputMetrics] | None
    rows: int
    null_reasons: dict = field(default_factory=dict)
    extra: dict = field(default_factory=dict)

    def output(self, name: str) -> OutputMetrics:
        """The metrics of output ``name``; ``KeyError`` naming the case if it has none."""
        if not self.metrics or name not in self.metrics:
            raise KeyError(f"case {self.key} has no metrics for {name}"
                           + (f" (it failed: {self.error})" if self.error else ""))
        return self.metrics[name]

    def to_json(self) -> dict:
        """Plain JSON data (``allow_nan=False`` safe)."""
        return asdict(self)

    @classmethod
    def from_json(cls, data: dict) -> "RunRecord":
        """Back from :meth:`to_json`; ``ValueError`` names a missing or unknown entry."""
        names = {f.name for f in fields(cls)}
        missing = sorted(n for n in names if n not in data and n not in ("null_reasons", "extra"))
        unknown = sorted(set(data) - names)
        if missing or unknown:
            raise ValueError(f"run record {data.get('key')!r}: missing {missing}, "
                             f"unknown {unknown}")
        values = dict(data)
        if values["metrics"] is not None:
            values["metrics"] = {k: OutputMetrics(**v) for k, v in values["metrics"].items()}
        return cls(**values)
