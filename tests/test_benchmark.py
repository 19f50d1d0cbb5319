"""A one-repetition smoke of the benchmark: every case runs and every ratio is reported.

Timings are not asserted: benchmarks measure ratios side by side, tests do not time.
"""

from __future__ import annotations

import pytest

import json
import math

from scenarios import benchmark, benchmark_floor


@pytest.mark.slow
def test_benchmark_smoke_writes_every_ratio(fmu_dir, tmp_path):
    result = benchmark.run(tmp_path, fmu_dir, smoke=True)
    saved = json.loads((tmp_path / "benchmark.json").read_text())
    assert set(saved["ratios"]) == {"master_vs_libcosim", "master_vs_reference",
                                    "master_vs_bare_loop", "fuzzy_speedup_vs_skfuzzy",
                                    "dask_2_vs_1_workers"}
    assert all(math.isfinite(v) and v > 0 for v in saved["ratios"].values())
    assert set(saved["met"]) == set(saved["ratios"]) and saved["smoke"] is True
    assert {"master_gauss_seidel", "libcosim", "reference", "bare_loop",
            "Idob_fmu_per_step", "Idob_core_per_step"} <= set(saved["medians_s"])
    assert "| master_vs_reference |" in benchmark.table(result)


def test_trivial_floor_loop_makes_the_masters_calls(tmp_path):
    """The bare loop and the master give the same numbers on the trivial FMUs."""
    from fmpy import extract

    from components.cosim.description import System
    from components.cosim.master import simulate
    from components.system import CONNECTIONS, INSTANCES
    trivial = benchmark_floor.build_trivial_fmus(tmp_path / "trivial")
    system = System({n: trivial / f"{kind}.fmu" for n, kind in INSTANCES.items()},
                    list(CONNECTIONS))
    unzipped = {n: extract(str(p), unzipdir=str(tmp_path / "u" / n))
                for n, p in system.components.items()}
    bare = benchmark_floor.bare_loop(system, unzipped, 50, 0.1)
    master = simulate(system, 0.1, 5.0)
    names = [n for n in master.dtype.names]
    assert bare.shape == (51, len(names))
    for j, name in enumerate(names):
        assert list(bare[:, j]) == list(master[name]), name
    assert master["plant.y1"][-1] != 0.0    # values really flow through the loop
