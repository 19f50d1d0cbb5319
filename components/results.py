"""Results of a run: a numpy structured array, ``time`` first, written as CSV.

Shared by the reference simulator and the FMPy master. numpy only.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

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
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    names = results.dtype.names
    table = np.column_stack([results[n] for n in names]) if len(results) else \
        np.zeros((0, len(names)))
    np.savetxt(path, table, delimiter=",", header=",".join(names), comments="", fmt="%.17g")
    return path


def read_csv(path: Path) -> np.ndarray:
    """Read a file written by :func:`write_csv` back into a structured array."""
    with open(path, encoding="utf-8") as handle:
        names = handle.readline().strip().split(",")
    table = np.loadtxt(path, delimiter=",", skiprows=1, ndmin=2)
    out = np.zeros(table.shape[0], dtype=[(n, float) for n in names])
    for j, name in enumerate(names):
        out[name] = table[:, j]
    return out
