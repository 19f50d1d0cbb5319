"""A scenario's ``metrics.json``, read back typed, and metric values as report text.

:func:`load_results` turns ``results/<name>/metrics.json`` into a
:class:`ScenarioResults` (typed :class:`~scenarios.records.RunRecord` per
case); a missing case or scenario metric is a ``KeyError`` that names where
it was looked for, so a claim on a failed case reports it.
"""

from __future__ import annotations

import json
from dataclasses import dataclass, field
from pathlib import Path

from .records import RunRecord

__all__ = ["ScenarioResults", "load_results", "format_value"]


class _Named(dict):
    """A dict whose missing key is a KeyError naming where it was looked for."""

    def __init__(self, where: str, values):
        super().__init__(values)
        self.where = where

    def __missing__(self, key):
        raise KeyError(f"{self.where} has no entry {key!r} (it has {sorted(self)})")


@dataclass
class ScenarioResults:
    """One scenario's ``metrics.json``, typed."""

    name: str
    title: str
    stop_time: float
    step_size: float
    interrupted: object
    cases: dict[str, RunRecord]
    extra: dict = field(default_factory=dict)
    figures: list = field(default_factory=list)
    errors: dict = field(default_factory=dict)

    def case(self, key: str) -> RunRecord:
        """The record of case ``key``; ``KeyError`` names the scenario and the case."""
        if key not in self.cases:
            raise KeyError(f"scenario {self.name} has no case {key!r} (it has "
                           f"{sorted(self.cases)})")
        return self.cases[key]

    def metric(self, key: str, output: str, metric: str):
        """``metric`` of ``output`` in case ``key`` (KeyError naming a failed case)."""
        return getattr(self.case(key).output(output), metric)

    def extra_of(self, key: str) -> dict:
        """The scenario's own metrics of case ``key``."""
        return self.extra[key]


def load_results(results: Path, name: str):
    """``results/<name>/metrics.json``: ScenarioResults for a scenario, a dict for the
    sweeps, None if it is absent; ``ValueError`` names a file it cannot read."""
    path = Path(results) / name / "metrics.json"
    if not path.is_file():
        return None
    try:
        data = json.loads(path.read_text())
        if "cases" not in data:
            return data
        return ScenarioResults(
            data["scenario"], data["title"], data["stop_time"], data["step_size"],
            data.get("interrupted", False),
            {k: RunRecord.from_json(v) for k, v in data["cases"].items()},
            _Named(f"the scenario metrics of {name}",
                   {k: _Named(f"the scenario metrics of {name}/{k}", v)
                    for k, v in (data.get("scenario_metrics") or {}).items()}),
            data.get("figures", []), data.get("errors", {}))
    except (OSError, ValueError, KeyError, TypeError) as error:
        raise ValueError(f"cannot read {path}: {type(error).__name__}: {error}") from None


def format_value(value) -> str:
    """A metric as report text (None: "not settled")."""
    if value is None:
        return "not settled"
    if isinstance(value, bool):
        return "yes" if value else "no"
    if isinstance(value, float):
        if value != 0.0 and (abs(value) >= 1e4 or abs(value) < 1e-3):
            return f"{value:.3g}"
        return f"{value:.4g}"
    return str(value)
