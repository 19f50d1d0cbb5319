"""Run one engine function in a fresh Python process (ecos, libcosim).

A crash of the engine or of an FMU then fails the call with the caller's
error instead of killing the caller's process.
"""

from __future__ import annotations

import json
import os
import subprocess
import sys
import tempfile
from pathlib import Path

import numpy as np

__all__ = ["run_isolated"]

ROOT = str(Path(__file__).resolve().parents[2])


def run_isolated(module: str, function: str, spec: list, error: type, what: str,
                 timeout: float, own_temp: bool = False) -> np.ndarray:
    """``module.function(*spec)`` in a fresh process; the array it returns.

    Parameters
    ----------
    module, function : str
        E.g. ``"components.cosim.ecos"``, ``"_run"``; it returns an ndarray.
    spec : list
        JSON-compatible arguments.
    error : type
        Exception raised if the process fails, dies or times out.
    what : str
        What runs (for the messages), e.g. ``"ecos run of fig6.ssp"``.
    timeout : float
        Seconds allowed.
    own_temp : bool
        Give the process a temporary folder of its own (``TMPDIR``), removed
        afterwards, for engines that leave files there.

    Returns
    -------
    ndarray
        What the function returned, saved and loaded with ``numpy.save``/``load``.
    """
    with tempfile.TemporaryDirectory(prefix="idobfuzzy_isolated_") as tmp:
        out = Path(tmp) / "results.npy"
        code = (f"import sys; sys.path.insert(0, {ROOT!r}); import numpy, json; "
                f"from {module} import {function}; "
                f"numpy.save({str(out)!r}, {function}(*json.loads(sys.argv[1])))")
        env = {**os.environ, "TMPDIR": tmp} if own_temp else None
        try:
            result = subprocess.run([sys.executable, "-c", code, json.dumps(spec)],
                                    capture_output=True, text=True, timeout=timeout, env=env)
        except subprocess.TimeoutExpired as exceeded:
            raise error(f"{what} exceeded {timeout} s") from exceeded
        if result.returncode != 0 or not out.is_file():
            raise error(f"{what}: the process exited with status {result.returncode}:\n"
                        f"{result.stderr[-3000:]}")
        return np.load(out)
