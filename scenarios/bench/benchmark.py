"""Benchmarks: the co-simulation's cost against what a user would use instead, side by side.

Every case (:mod:`scenarios.bench.cases`, :mod:`scenarios.bench.native`;
timing in :mod:`scenarios.bench.timing`) runs several times in this one
process (one warm-up round first, not counted) and reports the median; the
runs that a ratio compares take turns, so the ratio compares runs made
seconds apart on the same machine, never timings from another run.

Writes ``results/benchmark.json`` (``ratios``, ``targets``, raw medians) and
prints a table. The native FMUs are those in ``<fmus>/native``; the trivial C
FMUs of the call floor are built into a temporary folder.

``--smoke`` (for CI, ``tests/test_benchmark.py``) is a miniature of the same run
that writes every ratio and times nothing worth comparing: every case runs once
(one counted round, no warm-up round, no pause between runs), briefly (5 s of
simulated time, 50 steps of each block, 100 calls (10 with an MPC sample each), 100
kernel steps of the MPC alone, 10 fuzzy inferences, 2 Dask samples, 1 Monte Carlo
plant: 1 and 10 in the scale study); its C FMUs come through the compiler cache (``build/native-cache/``),
its trivial Python FMUs take the bridge the project's FMUs carry instead of
compiling it, and its three Dask cases share one cluster, started with one
worker and scaled to two (:mod:`scenarios.bench.clusters`).

    python -m scenarios.bench.benchmark [--repeat 5] [--smoke] [--out results]
"""

from __future__ import annotations

if __name__ == "__main__" and not __package__:
    raise SystemExit("run it as a module from the project folder:\n"
                     "    python -m scenarios.bench.benchmark")

import json
import os
import platform
import sys
import tempfile
from pathlib import Path

from components.atomic import write_text
from components.commands import Parser, Progress, quiet
from components.system import COMPONENTS

from ..api import DEFAULT_FMUS, DEFAULT_RESULTS, ensure_fmus
from .cases import dask_case, fig6_case, floor_case, fuzzy_case, per_block_case
from .clusters import Clusters
from .floor import project_bridge
from .native import (block_call_case, kernel_call_case, monte_carlo_case,
                     monte_carlo_scale_case)

#: ratio -> (target or None, numerator, denominator): medians of runs that took turns.
#: "libcosim" runs an archive without numWorkerThreads (libcosim's default worker
#: pool), "libcosim_serial" the archive the scenarios write (numWorkerThreads = 0).
RATIOS = {
    # "master_vs_libcosim" before issue 19, redefined there: its target is now the master's
    # C kernel (its default) against libcosim's default worker pool; "master_*" stays the
    # master's Python loop, against the pool and the serial archive: diagnostics
    "kernel_python_vs_libcosim_pool": (("<=", 0.3), "kernel_python", "libcosim"),
    "master_vs_libcosim_pool": (None, "master_gauss_seidel", "libcosim"),
    "master_vs_libcosim_serial": (None, "master_gauss_seidel", "libcosim_serial"),
    "master_vs_reference": (("<=", 1.5), "master_gauss_seidel", "reference"),
    "master_vs_bare_loop": (("<=", 1.2), "master_trivial", "bare_loop"),
    "fuzzy_speedup_vs_skfuzzy": ((">=", 300.0), "skfuzzy_per_inference",
                                 "project_per_inference"),
    "dask_2_vs_1_workers": ((">=", 1.7), "throughput_2_workers_samples_per_s",
                            "throughput_1_workers_samples_per_s"),
    "native_master_vs_python_master": (("<=", 0.2), "native_master_gauss_seidel",
                                       "master_gauss_seidel"),
    "native_master_vs_reference": (("<=", 0.25), "native_master_gauss_seidel", "reference"),
    "native_libcosim_vs_python_libcosim": (("<=", 0.1), "native_libcosim_serial",
                                           "libcosim_serial"),
    "native_libcosim_vs_python_libcosim_pool": (None, "native_libcosim", "libcosim"),
    "native_libcosim_serial_vs_pool": (None, "native_libcosim_serial", "native_libcosim"),
    "native_master_vs_c_floor": (("<=", 1.5), "native_master_gauss_seidel", "c_floor"),
    "native_idob_call_vs_python_idob_call": (("<=", 0.1), "native_idob_call_per_step",
                                             "python_idob_call_per_step"),
    "monte_carlo_native_vs_python": ((">=", 4.0), "monte_carlo_native_samples_per_s",
                                     "monte_carlo_python_samples_per_s"),
    # issue 19: the master's C kernel against libcosim serial, the Python loop, the C floor
    "kernel_native_vs_libcosim_serial": (("<=", 0.5), "kernel_native",
                                         "native_libcosim_serial"),
    "kernel_native_vs_master_native": (("<=", 0.3), "kernel_native",
                                       "native_master_gauss_seidel"),
    "kernel_python_vs_master_python": (("<=", 1.0), "kernel_python", "master_gauss_seidel"),
    "kernel_native_vs_c_floor": (None, "kernel_native", "c_floor"),
    "kernel_native_vs_c_work": (("<=", 3.0), "kernel_native", "c_work"),
    # a call as the master makes it (its C kernel, the default since issue 19); the same
    # calls made from Python through FMPy's ctypes wrappers are the diagnostic after it
    "native_mpc_call_vs_python_mpc_call": (("<=", 0.1), "native_mpc_kernel_call_per_step",
                                           "python_mpc_kernel_call_per_step"),
    "native_mpc_ctypes_call_vs_python_mpc_ctypes_call": (None, "native_mpc_call_per_step",
                                                         "python_mpc_call_per_step"),
    "native_mpc_sample_call_vs_python_mpc_sample_call": (
        None, "native_mpc_sample_call_per_step", "python_mpc_sample_call_per_step"),
    # the study's cost per sample (worker-seconds) against a bare run of the sample
    "monte_carlo_sample_vs_bare_run": (("<=", 1.3), "monte_carlo_sample_s", "bare_sample_run"),
    "monte_carlo_1000_vs_100": (("in", (8.0, 12.0)), "monte_carlo_10n", "monte_carlo_n"),
}
TARGETS = {name: target for name, (target, _, _) in RATIOS.items() if target is not None}


def _met(value: float, target: tuple) -> bool:
    op, bound = target
    if op == "in":
        return bound[0] <= value <= bound[1]
    return value <= bound if op == "<=" else value >= bound


def _target_text(target: tuple) -> str:
    op, bound = target
    return f"in [{bound[0]:g}, {bound[1]:g}]" if op == "in" else f"{op} {bound:g}"


def run(out_dir: Path = DEFAULT_RESULTS, fmus: Path = DEFAULT_FMUS, repeat: int = 5,
        smoke: bool = False) -> dict:
    """Run every case and write ``benchmark.json``; returns its content.

    ``smoke``: every case once, briefly (see the module's docstring).
    """
    ensure_fmus(fmus)
    native = Path(fmus) / "native"
    ensure_fmus(native)
    size = {"fig6_stop": 5.0 if smoke else 1500.0, "floor_stop": 5.0 if smoke else 1500.0,
            "fuzzy_inferences": 10 if smoke else 400, "block_steps": 50 if smoke else 3000,
            "call_steps": 100 if smoke else 20000,
            "dask_samples": 2 if smoke else 8, "dask_stop": 5.0 if smoke else 300.0,
            "mc_samples": 1 if smoke else 6, "mc_stop": 5.0 if smoke else 1500.0,
            "mc_scale_samples": 1 if smoke else 100, "mc_scale_stop": 5.0 if smoke else 1500.0}
    repeat = 1 if smoke else repeat
    few = max(1, min(repeat, 3))      # the studies' rounds
    # the smoke: no warm-up round, one Dask cluster for the three Dask cases
    warmup, clusters = (0, Clusters(shared=True)) if smoke else (1, Clusters())
    medians = {}
    with tempfile.TemporaryDirectory(prefix="idobfuzzy_bench_") as tmp, clusters:
        work = Path(tmp)
        bridge = project_bridge(fmus, work / "bridge") if smoke else None
        cases = {
            "fig6": lambda: fig6_case(fmus, native, size["fig6_stop"], repeat, work, warmup,
                                      cached=smoke),
            # a 0.25 s run whose spread here is as wide as its target's margin: 3 x the rounds
            "floor": lambda: floor_case(size["floor_stop"], 3 * repeat if not smoke else 1,
                                        work, warmup, bridge),
            "fuzzy": lambda: fuzzy_case(size["fuzzy_inferences"], repeat, warmup),
            "per_block": lambda: per_block_case(fmus, size["block_steps"], repeat, work, warmup),
            "idob_call": lambda: block_call_case("Idob", "idob", fmus, native,
                                                 size["call_steps"], repeat, work, warmup=warmup),
            # the default parameters (T = 5 s: 49 of 50 calls hold), and, as a diagnostic,
            # a sample at every call (sample_time = H: the free response over 6326 samples)
            "mpc_call": lambda: block_call_case("MpcPrefilter", "mpc", fmus, native,
                                                size["call_steps"], repeat, work, warmup=warmup),
            "mpc_kernel_call": lambda: kernel_call_case("MpcPrefilter", "mpc", fmus, native,
                                                        size["call_steps"], repeat, warmup),
            "mpc_sample_call": lambda: block_call_case(
                "MpcPrefilter", "mpc_sample", fmus, native, size["call_steps"] // 10, repeat,
                work, {"sample_time": 0.1}, warmup),
            "dask": lambda: dask_case(fmus, size["dask_samples"], size["dask_stop"], few, work,
                                      warmup, clusters),
            "monte_carlo": lambda: monte_carlo_case(fmus, native, size["mc_samples"],
                                                    size["mc_stop"], few, work, warmup, clusters),
            # 100 and 1,000 samples of 1,500 s: about 4 minutes a round
            "monte_carlo_scale": lambda: monte_carlo_scale_case(
                native, size["mc_scale_samples"], size["mc_scale_stop"], min(few, 2), work,
                warmup, clusters)}
        with Progress(len(cases), "benchmark") as progress:
            for name, case in cases.items():
                medians.update(case())
                progress.done(name)
    m = {k: v[0] for k, v in medians.items()}
    ratios = {name: m[top] / m[bottom] for name, (_, top, bottom) in RATIOS.items()}
    met = {k: _met(ratios[k], target) for k, target in TARGETS.items()}
    result = {"ratios": ratios, "targets": {k: _target_text(t) for k, t in TARGETS.items()},
              "met": met, "medians_s": m, "samples_s": {k: v[1] for k, v in medians.items()},
              "sizes": size, "repeat": repeat, "smoke": smoke,
              "machine": {"python": platform.python_version(), "cpus": os.cpu_count(),
                          "platform": platform.platform()}}
    Path(out_dir).mkdir(parents=True, exist_ok=True)
    write_text(Path(out_dir) / "benchmark.json", json.dumps(result, indent=2))
    return result


def table(result: dict) -> str:
    """The ratios and the main medians as a Markdown table."""
    m = result["medians_s"]
    lines = ["| ratio | measured | target | met |", "|---|---|---|---|"]
    for key, value in result["ratios"].items():
        if key in result["targets"]:
            lines.append(f"| {key} | {value:.3g} | {result['targets'][key]} | "
                         f"{'yes' if result['met'][key] else 'no'} |")
        else:
            lines.append(f"| {key} | {value:.3g} | (none: diagnostic) | |")
    lines += ["", "| case | median |", "|---|---|"]
    for key in ("master_gauss_seidel", "native_master_gauss_seidel", "master_jacobi",
                "libcosim", "native_libcosim", "libcosim_serial", "native_libcosim_serial",
                "reference", "c_floor", "c_work", "master_trivial", "bare_loop",
                "kernel_python", "kernel_native"):
        lines.append(f"| {key} | {m[key]:.3f} s |")
    for label, kind in (("idob", "Idob"), ("mpc", "MpcPrefilter (T = 5 s)"),
                        ("mpc_sample", "MpcPrefilter (a sample every call)")):
        lines.append(f"| {kind} set/doStep/get, Python / native | "
                     f"{m[f'python_{label}_call_per_step'] * 1e6:.2f} us / "
                     f"{m[f'native_{label}_call_per_step'] * 1e6:.2f} us |")
    lines.append(f"| MpcPrefilter (T = 5 s) stepped by the C kernel, Python / native | "
                 f"{m['python_mpc_kernel_call_per_step'] * 1e6:.2f} us / "
                 f"{m['native_mpc_kernel_call_per_step'] * 1e6:.2f} us |")
    lines.append(f"| project fuzzy inference | {m['project_per_inference'] * 1e6:.2f} us |")
    lines.append(f"| scikit-fuzzy compute() | {m['skfuzzy_per_inference'] * 1e6:.0f} us |")
    for kind in COMPONENTS:
        lines.append(f"| {kind} doStep with set/get, FMU / core | "
                     f"{m[f'{kind}_fmu_per_step'] * 1e6:.1f} us / "
                     f"{m[f'{kind}_core_per_step'] * 1e6:.1f} us |")
    lines.append(f"| Monte Carlo, 1 / 2 workers | "
                 f"{m['throughput_1_workers_samples_per_s']:.2f} / "
                 f"{m['throughput_2_workers_samples_per_s']:.2f} samples/s |")
    lines.append(f"| Monte Carlo study (2 workers), Python / native FMUs | "
                 f"{m['monte_carlo_python_samples_per_s']:.2f} / "
                 f"{m['monte_carlo_native_samples_per_s']:.2f} samples/s |")
    samples = result["sizes"]["mc_scale_samples"]
    lines.append(f"| Monte Carlo study, native, 4 schemes, 2 workers: {samples} / "
                 f"{10 * samples} samples; bare run of a sample | "
                 f"{m['monte_carlo_n']:.1f} s / {m['monte_carlo_10n']:.1f} s; "
                 f"{m['bare_sample_run']:.3f} s |")
    return "\n".join(lines)


def main(argv=None, prog: str = "python -m scenarios.bench.benchmark") -> int:
    parser = Parser(prog, "co-simulation benchmarks, side by side",
                    f"{prog} --smoke   # every case once, briefly")
    parser.add_argument("--out", type=Path, default=DEFAULT_RESULTS)
    parser.add_argument("--fmus", type=Path, default=DEFAULT_FMUS)
    parser.add_argument("--repeat", type=int, default=5)
    parser.add_argument("--smoke", action="store_true",
                        help="every case once, briefly, no warm-up (CI)")
    args = parser.parse_args(argv)
    quiet(args.verbose)
    result = run(args.out, args.fmus, args.repeat, args.smoke)
    print(table(result))
    print(f"wrote {Path(args.out) / 'benchmark.json'}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
