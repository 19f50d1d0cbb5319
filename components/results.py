"""Results of a run: a numpy structured array, ``time`` first, written as CSV.

Shared by the reference simulator and the FMPy master. A CSV is written
atomically (:mod:`components.atomic`) and read back strictly: a header of
field names, then rows of exactly as many numbers; a file with no rows
(a run that failed at once) reads as an empty array, and a malformed line is
refused with its line number. numpy only.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from .atomic import write_text

__all__ = ["structured", "write_csv", "read_csv"]


def structured(data: np.ndarray, record) -> np.ndarray:
    """Rows ``[time, values...]`` as a structured array with fields ``time, *record``."""
    dtype = [("time", float)] + [(name, float) for name in record]
    out = np.zeros(data.shape[0], dtype=dtype)
    for j, (name, _) in enumerate(dtype):
        out[name] = data[:, j]
    return out


def write_csv(path: Path, results: np.ndarray) -> Path:
    """Write ``results`` with a header line of its field names; floats at full precision."""
    names = results.dtype.names
    table = np.column_stack([results[n] for n in names]) if len(results) else \
        np.zeros((0, len(names)))
    # what np.savetxt(fmt="%.17g", delimiter=",") writes: one format for the whole table
    row = ",".join(["%.17g"] * len(names))
    body = "".join(["\n" + row] * len(table)) % tuple(table.ravel().tolist())
    return write_text(path, ",".join(names) + body + "\n")


def read_csv(path: Path) -> np.ndarray:
    """Read a file written by :func:`write_csv` back into a structured array.

    Raises
    ------
    ValueError
        Naming the file and the line if the header is missing or repeats a
        name, or a row has another number of fields or a non-number.
    """
    path = Path(path)
    with open(path, encoding="utf-8") as handle:
        lines = handle.read().splitlines()
    if not lines or not lines[0].strip():
        raise ValueError(f"{path}: no header line")
    names = lines[0].strip().split(",")
    if len(set(names)) != len(names) or "" in names:
        raise ValueError(f"{path}, line 1: empty or repeated column names in {names}")
    rows = []
    for number, line in enumerate(lines[1:], start=2):
        fields = line.split(",")
        if len(fields) != len(names):
            raise ValueError(f"{path}, line {number}: {len(fields)} fields, the header "
                             f"has {len(names)}")
        try:
            rows.append([float(field) for field in fields])
        except ValueError:
            raise ValueError(f"{path}, line {number}: not a number in {line[:80]!r}") from None
    table = np.array(rows, dtype=float).reshape(len(rows), len(names))
    out = np.zeros(len(rows), dtype=[(n, float) for n in names])
    for j, name in enumerate(names):
        out[name] = table[:, j]
    return out
