"""A 2x2 plant identified from a step test, written as a plant file (issue 17).

A step test is a CSV file with the columns ``time, u1, u2, y1, y2`` (a header row, then
one row per sample, time strictly increasing): each input steps once, in turn, and the
other input stays constant meanwhile. The step of an input is taken at the first row
with its new value. Element ``g_ij`` (output ``i``, input ``j``) is fitted
(:func:`components.identification.fit_element`) to ``(y_i - y_i before the first step)
/ du_j`` after input ``j``'s step; for the input that steps second, the first input's
fitted response is subtracted first (the plant is linear: superposition).

Refused, with the reason (:class:`StepTestError`): a missing column, a non-finite value
(its line and column named), time not increasing, an input that never steps or steps more
than once, both inputs stepping in the same row, a fit that did not converge, and a
record too short after a step: shorter than :data:`MIN_SAMPLES` samples, or than the
fitted element's delay plus :data:`SETTLE_LAGS` times its slowest lag (its final value
was not seen). The samples before the first step (at least one) give each output's
baseline.
"""

from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np

from .identification import Fit, fit_element, step_model
from .runtime.plant import ELEMENTS, FIELDS

__all__ = ["StepTestError", "COLUMNS", "MIN_SAMPLES", "SETTLE_LAGS", "read_step_test",
           "write_step_test", "identify", "plant_toml", "run_on_fmu"]

COLUMNS = ("time", "u1", "u2", "y1", "y2")
#: fewest samples after a step
MIN_SAMPLES = 20
#: the record after a step must last the delay plus this many of the slowest lag (98 %)
SETTLE_LAGS = 4.0


class StepTestError(ValueError):
    """Step-test data that cannot be identified; the message says why."""


def read_step_test(path) -> dict[str, np.ndarray]:
    """The columns of the step-test CSV file ``path``, checked.

    Parameters
    ----------
    path : str or Path
        A CSV file with a header row naming at least :data:`COLUMNS` (read by
        :func:`components.results.read_csv`, the project's one CSV reader).

    Returns
    -------
    dict of str to ndarray
        ``time, u1, u2, y1, y2``.

    Raises
    ------
    StepTestError
        If the file is missing or malformed, a column is missing, a value is not finite
        (its row and column named) or time does not increase strictly.
    """
    from .results import read_csv
    path = Path(path)
    try:
        table = read_csv(path)
    except FileNotFoundError:
        raise StepTestError(f"{path}: no such step-test file") from None
    except ValueError as error:
        raise StepTestError(str(error)) from None
    missing = [c for c in COLUMNS if c not in table.dtype.names]
    if missing:
        raise StepTestError(f"{path}: no column {missing[0]!r} (needs {', '.join(COLUMNS)})")
    data = {c: np.array(table[c]) for c in COLUMNS}
    for column, values in data.items():
        bad = np.flatnonzero(~np.isfinite(values))
        if bad.size:
            raise StepTestError(f"{path}, line {bad[0] + 2}: {column} = {values[bad[0]]} is not "
                                f"finite")
    if not np.all(np.diff(data["time"]) > 0.0):
        line = int(np.argmin(np.diff(data["time"]) > 0.0)) + 3
        raise StepTestError(f"{path}, line {line}: time must increase strictly")
    return data


def write_step_test(path, data: dict[str, np.ndarray]) -> Path:
    """Write the step test ``data`` (:data:`COLUMNS`) to ``path`` atomically, full precision."""
    from .results import write_csv
    table = np.zeros(len(data["time"]), dtype=[(c, float) for c in COLUMNS])
    for c in COLUMNS:
        table[c] = data[c]
    return write_csv(Path(path), table)


def _step_row(u: np.ndarray, name: str) -> int:
    changes = np.flatnonzero(np.diff(u) != 0.0) + 1
    if changes.size == 0:
        raise StepTestError(f"{name} never steps: step each input once, in turn")
    if changes.size > 1:
        raise StepTestError(f"{name} changes {changes.size} times: a step test steps each "
                            f"input once")
    return int(changes[0])


def identify(data: dict[str, np.ndarray]) -> dict[str, Fit]:
    """Every element ``g11 .. g22`` fitted to a step test.

    Parameters
    ----------
    data : dict of str to ndarray
        The columns :data:`COLUMNS`, as :func:`read_step_test` returns them.

    Returns
    -------
    dict of str to Fit
        The chosen fit of each element (:func:`components.identification.fit_element`).

    Raises
    ------
    StepTestError
        For data that cannot be identified (the module docstring).
    """
    t = data["time"]
    rows = {j: _step_row(data[f"u{j}"], f"u{j}") for j in (1, 2)}
    if rows[1] == rows[2]:
        raise StepTestError(f"u1 and u2 step at the same time t = {t[rows[1]]:g}: step them "
                            f"in turn, each while the other is constant")
    first, second = sorted((1, 2), key=rows.get)
    ends = {first: rows[second], second: len(t)}
    base = {i: float(np.mean(data[f"y{i}"][:rows[first]])) for i in (1, 2)}
    steps = {j: float(data[f"u{j}"][rows[j]] - data[f"u{j}"][rows[j] - 1]) for j in (1, 2)}
    fits = {}
    for j in (first, second):
        k, end, du = rows[j], ends[j], steps[j]
        if end - k < MIN_SAMPLES:
            raise StepTestError(f"too short a record after the u{j} step: {end - k} samples "
                                f"(at least {MIN_SAMPLES})")
        tau = t[k:end] - t[k]
        for i in (1, 2):
            y = data[f"y{i}"][k:end] - base[i]
            if j == second:       # the first input's response goes on: subtract its model
                earlier = fits[f"g{i}{first}"].parameters
                y = y - steps[first] * step_model(earlier, t[k:end] - t[rows[first]])
            try:
                chosen, _ = fit_element(tau, y / du)
            except ValueError as error:
                raise StepTestError(f"g{i}{j}: {error}") from None
            p = chosen.parameters
            settle = p.delay + SETTLE_LAGS * max(p.T1, p.T2)
            if tau[-1] < settle:
                raise StepTestError(f"too short a record after the u{j} step: {tau[-1]:g} s, "
                                    f"but the fitted g{i}{j} settles only after about "
                                    f"{settle:.3g} s (its delay + {SETTLE_LAGS:g} lags)")
            fits[f"g{i}{j}"] = chosen
    return {e: fits[e] for e in ELEMENTS}


def plant_toml(name: str, fits: dict[str, Fit], source: str) -> str:
    """The text of a plant file (components/plant_file.py) of the fitted elements.

    Parameters
    ----------
    name : str
        The plant's name (letters, digits, ``_`` and ``-``).
    fits : dict of str to Fit
        The element fits, as :func:`identify` returns them.
    source : str
        Where the data came from (a path), kept in the file.

    Returns
    -------
    str
    """
    quoted = {key: json.dumps(value) for key, value in
              (("name", name), ("title", f"{name} (identified from a step test)"),
               ("source", source))}        # JSON's string escapes are TOML's basic ones
    lines = ["# Identified from a step test (the source below)",
             f"name = {quoted['name']}", f"title = {quoted['title']}",
             f"source = {quoted['source']}", "", "[signals]",
             'inputs = [{ name = "u1" }, { name = "u2" }]',
             'outputs = [{ name = "y1" }, { name = "y2" }]']
    for element, fit in fits.items():
        p = fit.parameters
        lines += ["", f"# {fit.structure}: RMS error {fit.rms:.3g}, largest {fit.max_error:.3g}",
                  f"[nominal.{element}]"]
        lines += [f"{field} = {getattr(p, field)!r}" for field in FIELDS]
    return "\n".join(lines) + "\n"


def run_on_fmu(fmu, names=("u1", "u2", "y1", "y2"), sizes=(1.0, 1.0), horizon: float = 200.0,
               step: float = 0.1, lead: float = 10.0) -> dict[str, np.ndarray]:
    """The step test run on the FMI 2.0 (or 3.0) co-simulation FMU ``fmu``.

    ``names`` are the FMU's variables for u1, u2, y1, y2. At rest (every input at its
    start value) for ``lead`` s, u1 steps by ``sizes[0]``, ``horizon`` s later u2 by
    ``sizes[1]``, and the record ends ``horizon`` s after that: ``time`` from the integer
    step count, every output read before the step from it (the one FMU session,
    :class:`components.cosim.session.FmuSession`).

    Raises
    ------
    StepTestError
        If a name is not an input (u1, u2) or an output (y1, y2) of the FMU, or a size is
        zero; the FMU's own failures as FMPy raises them.
    """
    import tempfile

    from .cosim.extracted import extract_fmu
    from .cosim.session import FmuSession
    if not all(math.isfinite(s) and s != 0.0 for s in sizes):
        raise StepTestError(f"the step sizes must be finite and nonzero, got {tuple(sizes)}")
    for what, value in (("horizon", horizon), ("step", step), ("lead", lead)):
        if not (math.isfinite(value) and value > 0.0):
            raise StepTestError(f"the {what} must be finite and > 0 s, got {value}")
    with tempfile.TemporaryDirectory(prefix="step_test_") as folder:
        unzipdir, md = extract_fmu(Path(fmu), Path(folder))
        real = ("Real", "Float64")
        causality = {v.name: v.causality for v in md.modelVariables if v.type in real}
        for role, name in zip(("u1", "u2", "y1", "y2"), names):
            wanted = "input" if role[0] == "u" else "output"
            if causality.get(name) != wanted:
                offered = [n for n, c in causality.items() if c == wanted]
                raise StepTestError(f"{Path(fmu).name} has no Real {wanted} {name!r} for "
                                    f"{role} (its Real {wanted}s: {', '.join(offered)})")
        session = FmuSession(unzipdir, md, name="plant")
        try:
            session.start(0.0)
            n = round((lead + 2 * horizon) / step)
            onsets = (round(lead / step), round((lead + horizon) / step))
            rows = np.empty((n + 1, 5))
            base = session.get(names[0], names[1])
            for k in range(n + 1):
                t = k * step
                u = [base[j] + (sizes[j] if k >= onsets[j] else 0.0) for j in (0, 1)]
                session.set(**{names[0]: u[0], names[1]: u[1]})
                rows[k] = (t, *u, *session.get(names[2], names[3]))
                if k < n:
                    session.fmu.doStep(currentCommunicationPoint=t, communicationStepSize=step)
        finally:
            session.close()
    return dict(zip(COLUMNS, rows.T))
