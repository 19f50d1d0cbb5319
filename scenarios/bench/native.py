"""The benchmark cases of the native FMUs against the Python ones (see :mod:`scenarios.bench.benchmark`).

6. One Idob instance: set inputs, doStep, get outputs, native against Python,
   the two loops taking turns (only the calls are timed).
7. The Monte Carlo study (:func:`scenarios.studies.monte_carlo.run_monte_carlo`) on
   each FMU set, the two studies taking turns on one running Dask cluster
   (so that no study pays the cluster's start).

The Fig. 6 loop on both sets, libcosim on both and the C call floor are in
:func:`scenarios.bench.cases.fig6_case`.
"""

from __future__ import annotations

import tempfile
from pathlib import Path

import numpy as np

from components.system import COMPONENTS

from .timing import call_loop, extracted, interleaved

__all__ = ["idob_call_case", "monte_carlo_case"]


def idob_call_case(fmus: Path, native: Path, steps: int, repeat: int, work: Path) -> dict:
    """Seconds per step of set, doStep and get on one Idob, Python and native FMU."""
    itf = COMPONENTS["Idob"]
    table = np.random.default_rng(2).normal(scale=0.05, size=(steps, len(itf.inputs))).tolist()
    # a fresh folder per call: a binary still loaded must never be extracted over
    folder = Path(tempfile.mkdtemp(prefix="idob_call_", dir=work))
    opened = {label: extracted(fmu_set / "Idob.fmu", folder / label)
              for label, fmu_set in (("python", fmus), ("native", native))}
    times = interleaved({f"{label}_idob_call": (lambda u=u, md=md: call_loop(u, md, itf, table))
                         for label, (u, md) in opened.items()}, repeat, self_timed=True)
    return {f"{label}_per_step": (median / steps, [t / steps for t in samples])
            for label, (median, samples) in times.items()}


def monte_carlo_case(fmus: Path, native: Path, samples: int, stop: float, repeat: int,
                     work: Path) -> dict:
    """Samples per second of the Monte Carlo study on each FMU set (two Dask workers)."""
    from dask.distributed import LocalCluster

    from ..studies.monte_carlo import run_monte_carlo
    out = {}
    with LocalCluster(n_workers=2, threads_per_worker=1, processes=True,
                      dashboard_address=None) as cluster:
        address = cluster.scheduler_address

        def study(label: str, folder: Path):
            with tempfile.TemporaryDirectory(prefix=f"mc_{label}_", dir=work) as results:
                # the IDOB-FUZZY loop's schemes: every one of their FMUs has a native build
                # (the MPC schemes take the Python MpcPrefilter on either set)
                summary = run_monte_carlo(samples, fmus=folder, out=Path(results),
                                          scheduler=address, stop=stop, progress=False,
                                          schemes=("idob_fuzzy", "fuzzy"))
            if summary["failed_samples"]:
                raise RuntimeError(f"Monte Carlo samples failed on the {label} FMUs: "
                                   f"{summary['failed_samples']}")

        times = interleaved({f"monte_carlo_{label}": (lambda label=label, f=f: study(label, f))
                             for label, f in (("python", fmus), ("native", native))}, repeat)
    for label in ("python", "native"):
        median, elapsed = times[f"monte_carlo_{label}"]
        out[f"monte_carlo_{label}"] = (median, elapsed)
        out[f"monte_carlo_{label}_samples_per_s"] = (samples / median,
                                                     [samples / e for e in elapsed])
    return out
