"""The benchmark cases of the native FMUs against the Python ones (see :mod:`scenarios.bench.benchmark`).

6. One Idob and one MpcPrefilter instance: set inputs, doStep, get outputs,
   native against Python, the two loops taking turns (only the calls are timed),
   made from Python through FMPy's ctypes wrappers (:func:`block_call_case`) and,
   for the MpcPrefilter, made by the master's C kernel (:func:`kernel_call_case`):
   the block stepped alone, the kernel's loop and the recording in both.
7. The Monte Carlo study (:func:`scenarios.studies.monte_carlo.run_monte_carlo`) on
   each FMU set, the two studies taking turns on one running Dask cluster
   (so that no study pays the cluster's start).
8. The Monte Carlo study at scale on the native set, all four schemes: ``N`` and
   ``10 N`` samples on one running cluster of two workers, and one bare run of a
   sample (its four schemes simulated one after the other in this process, the
   FMUs extracted and loaded once, as a study's worker has them), taking turns.

The Fig. 6 loop on both sets, libcosim on both and the C call floor are in
:func:`scenarios.bench.cases.fig6_case`. Every case takes ``warmup`` uncounted
rounds first (the smoke: none) and its Dask clusters from ``clusters``
(:mod:`scenarios.bench.clusters`: a fresh one per case; the smoke: one shared).
"""

from __future__ import annotations

import tempfile
from pathlib import Path

import numpy as np

from components.system import COMPONENTS

from .clusters import Clusters
from .timing import call_loop, extracted, interleaved

__all__ = ["block_call_case", "kernel_call_case", "monte_carlo_case",
           "monte_carlo_scale_case"]


def block_call_case(kind: str, label: str, fmus: Path, native: Path, steps: int, repeat: int,
                    work: Path, parameters: dict | None = None, warmup: int = 1) -> dict:
    """Seconds per step of set, doStep and get on one ``kind`` instance (H = 0.1 s, the
    ``parameters`` set before the start), Python and native FMU:
    ``python_<label>_call_per_step``, ``native_<label>_call_per_step``."""
    itf = COMPONENTS[kind]
    table = np.random.default_rng(2).normal(scale=0.05, size=(steps, len(itf.inputs))).tolist()
    # a fresh folder per call: a binary still loaded must never be extracted over
    folder = Path(tempfile.mkdtemp(prefix=f"{label}_call_", dir=work))
    opened = {fmu_set: extracted(where / f"{kind}.fmu", folder / fmu_set)
              for fmu_set, where in (("python", fmus), ("native", native))}
    times = interleaved({f"{fmu_set}_{label}_call": (lambda u=u, md=md: call_loop(
                            u, md, itf, table, parameters))
                         for fmu_set, (u, md) in opened.items()}, repeat, self_timed=True,
                        warmup=warmup)
    return {f"{key}_per_step": (median / steps, [t / steps for t in samples])
            for key, (median, samples) in times.items()}


def kernel_call_case(kind: str, label: str, fmus: Path, native: Path, steps: int,
                     repeat: int, warmup: int = 1) -> dict:
    """Seconds per step of one ``kind`` instance (default parameters) stepped alone by the
    master's C kernel, Python and native FMU: ``python_<label>_kernel_call_per_step``,
    ``native_<label>_kernel_call_per_step``. Its inputs keep their start values (the
    MpcPrefilter's unconstrained sample does the same arithmetic for any values); the
    kernel's loop and the recorded rows are in both, so the ratio is an upper bound of
    the blocks' own."""
    from components.cosim.description import System
    from components.cosim.master import Master

    stop = steps * 0.1
    with Master(System({"block": fmus / f"{kind}.fmu"}, [])) as python, \
            Master(System({"block": native / f"{kind}.fmu"}, [])) as compiled:
        times = interleaved({f"python_{label}_kernel_call": lambda: python.simulate(
                                 0.1, stop, progress=False),
                             f"native_{label}_kernel_call": lambda: compiled.simulate(
                                 0.1, stop, progress=False)}, repeat, warmup=warmup)
    return {f"{key}_per_step": (median / steps, [t / steps for t in samples])
            for key, (median, samples) in times.items()}


def monte_carlo_case(fmus: Path, native: Path, samples: int, stop: float, repeat: int,
                     work: Path, warmup: int = 1, clusters: Clusters | None = None) -> dict:
    """Samples per second of the Monte Carlo study on each FMU set (two Dask workers)."""
    from ..studies.monte_carlo import run_monte_carlo
    out = {}
    clusters = Clusters() if clusters is None else clusters
    with clusters(2) as cluster:
        address = cluster.scheduler_address

        def study(label: str, folder: Path):
            with tempfile.TemporaryDirectory(prefix=f"mc_{label}_", dir=work) as results:
                # the IDOB-FUZZY loop's schemes (the ratio's definition since it was set;
                # the Python MPC schemes would dominate the Python set's time)
                summary = run_monte_carlo(samples, fmus=folder, out=Path(results),
                                          scheduler=address, stop=stop, progress=False,
                                          schemes=("idob_fuzzy", "fuzzy"))
            if summary["failed_samples"]:
                raise RuntimeError(f"Monte Carlo samples failed on the {label} FMUs: "
                                   f"{summary['failed_samples']}")

        times = interleaved({f"monte_carlo_{label}": (lambda label=label, f=f: study(label, f))
                             for label, f in (("python", fmus), ("native", native))}, repeat,
                            warmup=warmup)
    for label in ("python", "native"):
        median, elapsed = times[f"monte_carlo_{label}"]
        out[f"monte_carlo_{label}"] = (median, elapsed)
        out[f"monte_carlo_{label}_samples_per_s"] = (samples / median,
                                                     [samples / e for e in elapsed])
    return out


def monte_carlo_scale_case(native: Path, samples: int, stop: float, repeat: int,
                           work: Path, warmup: int = 1, clusters: Clusters | None = None) -> dict:
    """The native study of ``samples`` and ``10 samples`` plants (four schemes, two workers)
    and one bare run of a sample, taking turns.

    ``monte_carlo_sample_s`` is the study's cost per sample in worker-seconds (its wall
    time, cluster start excluded, times its two workers, over ``samples``);
    ``bare_sample_run`` the four schemes of one sample, simulated alone.
    """
    from components.cosim.description import loop_system
    from components.cosim.master import simulate

    from ..studies import monte_carlo

    def bare():
        plant = monte_carlo.draw_plant(1, 0, 0.1)
        for scheme in monte_carlo.SCHEMES:
            case = monte_carlo.case(0, plant, scheme)
            simulate(loop_system(native, case.parameters, case.topology), 0.1, stop,
                     progress=False, reuse=True)

    clusters = Clusters() if clusters is None else clusters
    with clusters(2) as cluster:
        def study(count: int):
            with tempfile.TemporaryDirectory(prefix="mc_scale_", dir=work) as results:
                summary = monte_carlo.run_monte_carlo(
                    count, fmus=native, out=Path(results), scheduler=cluster.scheduler_address,
                    stop=stop, progress=False)
            if summary["failed_samples"]:
                raise RuntimeError(f"Monte Carlo samples failed: {summary['failed_samples']}")

        times = interleaved({"monte_carlo_n": lambda: study(samples),
                             "monte_carlo_10n": lambda: study(10 * samples),
                             "bare_sample_run": bare}, repeat, warmup=warmup)
    median, elapsed = times["monte_carlo_n"]
    return {**times, "monte_carlo_sample_s": (2 * median / samples,
                                              [2 * e / samples for e in elapsed])}
