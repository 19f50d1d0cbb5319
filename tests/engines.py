"""Other engines run on our SSP archives, each in a subprocess (tests only).

A crashing engine then fails a test instead of taking pytest down.
"""

from __future__ import annotations

import json
import subprocess
import sys
import textwrap

import numpy as np

LIBCOSIM_SCRIPT = textwrap.dedent("""
    import json, sys
    from libcosimpy.CosimExecution import CosimExecution
    from libcosimpy.CosimLogging import CosimLogLevel, log_output_level
    from libcosimpy.CosimObserver import CosimObserver
    log_output_level(CosimLogLevel.ERROR)
    execution = CosimExecution.from_ssp_file(sys.argv[1])
    index = {s.name.decode(): s.index for s in execution.slave_infos()}
    observer = CosimObserver.create_last_value()
    execution.add_observer(observer)
    wanted = []
    for signal in json.loads(sys.argv[2]):
        instance, variable = signal.split(".")
        ref = [v.reference for v in execution.slave_variables(index[instance])
               if v.name.decode() == variable][0]
        wanted.append((index[instance], ref))
    rows = []
    for _ in range(int(sys.argv[3])):
        execution.step(1)
        rows.append([observer.last_real_values(s, [r])[0] for s, r in wanted])
    print(json.dumps(rows))
""")


def run_libcosim(archive, signals, steps: int, timeout: float = 300.0) -> np.ndarray:
    """libcosim on ``archive``: ``signals`` observed after each of ``steps`` steps.

    Row k holds the values at t_{k+1} (libcosim observes after each step).
    """
    result = subprocess.run([sys.executable, "-c", LIBCOSIM_SCRIPT, str(archive),
                             json.dumps(list(signals)), str(steps)],
                            capture_output=True, text=True, timeout=timeout)
    assert result.returncode == 0, result.stderr[-3000:]
    return np.array(json.loads(result.stdout.strip().splitlines()[-1]))
