"""A one-repetition smoke of the benchmark: every case runs and every ratio is reported.

Timings are not asserted: benchmarks measure ratios side by side, tests do not time.
The C FMUs of the benchmark are built through the compiler cache
(:func:`scenarios.bench.cases.build_c`), as the smoke builds them: the quick
tests here fill it, the slow smoke then finds them built.
"""

from __future__ import annotations

import json
import math

import numpy as np
import pytest

from scenarios.bench import benchmark, floor


@pytest.mark.slow
def test_benchmark_smoke_writes_every_ratio(fmu_dir, tmp_path):
    result = benchmark.run(tmp_path, fmu_dir, smoke=True)
    saved = json.loads((tmp_path / "benchmark.json").read_text())
    assert set(saved["ratios"]) == {"master_vs_libcosim_pool", "master_vs_reference",
                                    "kernel_python_vs_libcosim_pool",
                                    "master_vs_bare_loop", "fuzzy_speedup_vs_skfuzzy",
                                    "dask_2_vs_1_workers", "native_master_vs_python_master",
                                    "native_master_vs_reference",
                                    "native_libcosim_vs_python_libcosim",
                                    "master_vs_libcosim_serial",
                                    "native_libcosim_vs_python_libcosim_pool",
                                    "native_libcosim_serial_vs_pool",
                                    "native_master_vs_c_floor",
                                    "native_idob_call_vs_python_idob_call",
                                    "monte_carlo_native_vs_python",
                                    "kernel_native_vs_libcosim_serial",
                                    "kernel_native_vs_master_native",
                                    "kernel_python_vs_master_python", "kernel_native_vs_c_floor",
                                    "native_mpc_call_vs_python_mpc_call",
                                    "monte_carlo_sample_vs_bare_run", "monte_carlo_1000_vs_100",
                                    "kernel_native_vs_c_work",
                                    "native_mpc_sample_call_vs_python_mpc_sample_call",
                                    "native_mpc_ctypes_call_vs_python_mpc_ctypes_call"}
    diagnostics = {"master_vs_libcosim_serial", "master_vs_libcosim_pool",
                   "native_libcosim_vs_python_libcosim_pool",
                   "native_libcosim_serial_vs_pool", "kernel_native_vs_c_floor",
                   "native_mpc_sample_call_vs_python_mpc_sample_call",
                   "native_mpc_ctypes_call_vs_python_mpc_ctypes_call"}
    assert set(saved["targets"]) == set(saved["ratios"]) - diagnostics
    assert all(math.isfinite(v) and v > 0 for v in saved["ratios"].values())
    assert set(saved["met"]) == set(saved["targets"]) and saved["smoke"] is True
    medians = {"master_gauss_seidel", "libcosim", "reference", "bare_loop",
               "Idob_fmu_per_step", "Idob_core_per_step", "native_master_gauss_seidel",
               "native_libcosim", "libcosim_serial", "native_libcosim_serial", "c_floor",
               "native_idob_call_per_step", "kernel_native", "kernel_python",
               "monte_carlo_native_samples_per_s", "native_mpc_call_per_step",
               "python_mpc_call_per_step", "native_mpc_kernel_call_per_step",
               "python_mpc_kernel_call_per_step", "monte_carlo_n", "monte_carlo_10n",
               "bare_sample_run", "c_work"}
    assert medians <= set(saved["medians_s"])
    assert all(math.isfinite(saved["medians_s"][k]) and saved["medians_s"][k] > 0
               for k in medians)
    # every case ran once: one counted time of each, and no warm-up round
    assert saved["repeat"] == 1
    assert all(len(times) == 1 for times in saved["samples_s"].values())
    assert saved["targets"]["monte_carlo_1000_vs_100"] == "in [8, 12]"
    assert "| master_vs_reference |" in benchmark.table(result)
    assert "| native_libcosim_serial_vs_pool |" in benchmark.table(result)


@pytest.mark.parametrize("kind", ["python", "c"])
def test_trivial_floor_loop_makes_the_masters_calls(tmp_path, kind):
    """The bare loop and the master give the same numbers on the trivial FMUs."""
    from components.cosim.master import simulate
    from scenarios.bench.cases import build_c
    build = floor.build_trivial_fmus if kind == "python" else \
        (lambda dest: build_c("trivial", dest, cached=True))
    system, unzipped, descriptions = floor.floor_system(build(tmp_path / "trivial"),
                                                                  tmp_path / "u")
    bare = floor.bare_loop(system, unzipped, 50, 0.1, descriptions)
    master = simulate(system, 0.1, 5.0)
    names = [n for n in master.dtype.names]
    assert bare.shape == (51, len(names))
    for j, name in enumerate(names):
        assert list(bare[:, j]) == list(master[name]), name
    assert master["plant.y1"][-1] != 0.0    # values really flow through the loop


def test_trivial_c_fmus_have_the_native_fmus_variables(tmp_path, native_dir):
    """Generated from the same tables: same variables, value references and dependencies."""
    from fmpy import read_model_description

    from components.native.build import MODELS
    from scenarios.bench.cases import build_c
    trivial = build_c("trivial", tmp_path / "trivial", cached=True)
    for name in MODELS:
        ours, theirs = (read_model_description(str(folder / f"{name}.fmu"))
                        for folder in (trivial, native_dir))
        assert [(v.name, v.valueReference, v.causality) for v in ours.modelVariables] == \
            [(v.name, v.valueReference, v.causality) for v in theirs.modelVariables]
        assert [[d.name for d in u.dependencies or ()] for u in ours.outputs] == \
            [[d.name for d in u.dependencies or ()] for u in theirs.outputs]
        assert ours.guid != theirs.guid


def test_the_c_work_loop_is_the_fig6_loop(tmp_path, native_dir):
    """kernel_native_vs_c_work compares the same work: the C-work loop FMU (no per-step
    saves) beside the Excitation gives the native Fig. 6 loop's outputs."""
    from components.cosim.description import loop_system
    from components.cosim.master import simulate
    from components.system import FIG6_EXCITATION, loop_parameters
    from scenarios.bench.cases import build_c, c_work_system
    parameters = loop_parameters(excitation=FIG6_EXCITATION)
    c_work = simulate(c_work_system(build_c("c_work", tmp_path / "c_work", cached=True),
                                    native_dir, parameters), 0.1, 300.0)
    fig6 = simulate(loop_system(native_dir, parameters), 0.1, 300.0)
    for name in ("y1", "y2", "u1", "u2", "d_hat1", "d_hat2"):
        source = {"y": "plant.", "u": "idob", "d": "idob"}[name[0]]
        source += name if name[0] == "y" else f"{name[-1]}.{name[:-1]}"
        assert np.max(np.abs(c_work[f"loop.{name}"] - fig6[source])) <= 1e-9, name
    assert np.ptp(fig6["plant.y2"]) > 0.01
