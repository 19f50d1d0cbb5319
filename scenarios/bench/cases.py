"""The benchmark cases, each timed side by side in turns (see :mod:`scenarios.bench.benchmark`).

1. Fig. 6 (six instances, H = 0.1 s): this master in Gauss-Seidel mode on the
   Python and on the native FMUs with its Python loop, and with its C kernel
   (``kernel_*``), in Jacobi mode, libcosim on the same
   ``.ssp`` of each FMU set (with libcosim's default worker pool, and
   serial as the scenarios write it), the reference simulator, and the C
   call floor (the bare loop on trivial C FMUs with the native FMUs' variables), and the
   C work (``c_work``): the same native blocks stepped by the loop FMU's C loop
   (``components/native/loop.c``: each block's model functions called directly, no FMI
   layer between them, built without the loop's per-step saves), which the kernel
   steps beside the native Excitation that drives its ``d_in`` inputs.
2. The Python FMI-call floor: trivial Python FMUs run by this master and by
   the hand-inlined bare loop (:mod:`scenarios.bench.floor`).
3. One fuzzy inference: the project's engine against scikit-fuzzy.
4. One ``doStep`` (inputs set, outputs read) of each FMU and of its core block.
5. Monte Carlo samples on Dask with 1 and 2 workers.

The native-against-Python cases of one block and of the Monte Carlo study
are in :mod:`scenarios.bench.native`. Every case takes ``warmup`` uncounted
rounds first (the smoke: none); in the smoke the C FMUs come through the
compiler cache (:func:`build_c`), the trivial Python FMUs take the bridge the
project's FMUs carry (:func:`scenarios.bench.floor.project_bridge`) and the Dask
cases share one cluster (:mod:`scenarios.bench.clusters`).
"""

from __future__ import annotations

import statistics
import time
from pathlib import Path

import numpy as np

from components.cosim import libcosim
from components.cosim.description import System, loop_system
from components.cosim.master import Master
from components.cosim.ssp import LIBCOSIM_SERIAL, Experiment, write_ssp
from components.native.build import C_WORK, TRIVIAL, build_c_work, build_native, build_trivial
from components.reference import BLOCKS
from components.reference import simulate as reference_simulate
from components.runtime.fuzzy_rules import PI_RULES, PI_SYSTEM, PI_TERMS
from components.system import COMPONENTS, FIG6_EXCITATION, loop_parameters

from .clusters import Clusters
from .floor import bare_loop, build_trivial_fmus, floor_system
from .timing import call_loop, extracted, interleaved, median_time

__all__ = ["fig6_case", "build_c", "c_work_system", "floor_case", "fuzzy_case",
           "per_block_case", "dask_case"]


# -- case 1 ----------------------------------------------------------------------------
def fig6_case(fmus: Path, native: Path, stop: float, repeat: int, work: Path,
              warmup: int = 1, cached: bool = False) -> dict:
    """The Fig. 6 loop (default parameters) in every engine, on both FMU sets, and its C floor
    (its C FMUs built by :func:`build_c`, through the compiler cache if ``cached``)."""
    parameters = loop_parameters(excitation=FIG6_EXCITATION)
    system, native_system = loop_system(fmus, parameters), loop_system(native, parameters)
    # each FMU set as libcosim runs it by default (a worker pool) and as the scenarios
    # write it (numWorkerThreads = 0: stepped in libcosim's calling thread)
    archives = {f"{label}{suffix}": write_ssp(work / f"fig6_{label}{suffix}.ssp", chosen,
                                              Experiment(0.0, stop, 0.1, threads))
                for label, chosen in (("libcosim", system), ("native_libcosim", native_system))
                for suffix, threads in (("", None), ("_serial", LIBCOSIM_SERIAL))}
    floor, unzipped, descriptions = floor_system(build_c("trivial", work / "trivial_c", cached),
                                                 work / "trivial_c_unzipped")
    steps = int(round(stop / 0.1))
    c_work = c_work_system(build_c("c_work", work / "c_work", cached), native, parameters)
    # "master_*": the master's Python loop (the round before the kernel); "kernel_*": the same
    # master with its C kernel (the default)
    with Master(system, kernel=False) as gauss_seidel, \
            Master(system, "jacobi", kernel=False) as jacobi, \
            Master(native_system, kernel=False) as native_gauss_seidel, \
            Master(system) as kernel_python, Master(native_system) as kernel_native, \
            Master(c_work) as c_work_loop:
        return interleaved({
            "master_gauss_seidel": lambda: gauss_seidel.simulate(0.1, stop, progress=False),
            "native_master_gauss_seidel": lambda: native_gauss_seidel.simulate(
                0.1, stop, progress=False),
            "kernel_python": lambda: kernel_python.simulate(0.1, stop, progress=False),
            "kernel_native": lambda: kernel_native.simulate(0.1, stop, progress=False),
            "reference": lambda: reference_simulate(parameters, 0.1, stop),
            "c_floor": lambda: bare_loop(floor, unzipped, steps, 0.1, descriptions),
            "c_work": lambda: c_work_loop.simulate(0.1, stop, progress=False),
            "master_jacobi": lambda: jacobi.simulate(0.1, stop, progress=False),
            **{key: (lambda path=path: libcosim.run_ssp(path, 0.1, stop))
               for key, path in archives.items()},
        }, repeat, warmup=warmup)


def build_c(kind: str, dest: Path, cached: bool = False) -> Path:
    """The trivial C FMUs (``"trivial"``: :func:`build_trivial`) or the C-work FMUs
    (``"c_work"``: :func:`build_c_work`), built into ``dest``.

    ``cached`` (the smoke, the tests): the same build (linux64, not validated) through
    the native FMUs' compiler cache (``build/native-cache/``, by a hash of every
    source, the command and the compiler), so that a second build costs nothing.
    """
    if not cached:
        return {"trivial": build_trivial, "c_work": build_c_work}[kind](dest)
    build_native(dest, validate=False, verbose=False, platforms=("linux64",),
                 models={"trivial": TRIVIAL, "c_work": C_WORK}[kind])
    return Path(dest)


def c_work_system(c_work: Path, native: Path, parameters: dict) -> System:
    """Fig. 6 as the C-work loop FMU of ``c_work`` (:func:`build_c_work`) beside the native
    Excitation of ``native``, which drives its ``d_in`` inputs (``parameters``: the loop's)."""
    return System({"excitation": native / "Excitation.fmu",
                   "loop": c_work / "IdobFuzzyLoop.fmu"},
                  [(f"excitation.d_in{i}", f"loop.d_in{i}") for i in (1, 2)],
                  {"excitation": dict(parameters["excitation"])})


def floor_case(stop: float, repeat: int, work: Path, warmup: int = 1,
               bridge: Path | None = None) -> dict:
    """Trivial Python FMUs: this master against the hand-inlined bare loop (the FMUs
    with the compiled ``bridge`` if given, see :func:`build_trivial_fmus`)."""
    system, unzipped, descriptions = floor_system(build_trivial_fmus(work / "trivial", bridge),
                                                  work / "trivial_unzipped")
    steps = int(round(stop / 0.1))
    with Master(system) as master:
        return interleaved({
            "master_trivial": lambda: master.simulate(0.1, stop, progress=False),
            "bare_loop": lambda: bare_loop(system, unzipped, steps, 0.1, descriptions),
        }, repeat, warmup=warmup)


# -- case 3 ----------------------------------------------------------------------------
def fuzzy_case(count: int, repeat: int, warmup: int = 1) -> dict:
    import skfuzzy
    from skfuzzy import control as ctrl
    universe = np.linspace(-1.0, 1.0, 2001)
    e, de = ctrl.Antecedent(universe, "E"), ctrl.Antecedent(universe, "DE")
    du = ctrl.Consequent(universe, "dU")
    for var in (e, de, du):
        for name, tri in PI_TERMS.items():
            var[name] = skfuzzy.trimf(universe, [tri.a, tri.b, tri.c])
    # cache=False: scikit-fuzzy would otherwise return repeated inputs from a cache
    simulation = ctrl.ControlSystemSimulation(ctrl.ControlSystem(
        [ctrl.Rule(e[a] & de[b], du[c]) for (a, b), c in PI_RULES.items()]), cache=False)
    points = np.random.default_rng(0).uniform(-0.95, 0.95, size=(count, 2)).tolist()

    def ours():
        for E, DE in points:
            PI_SYSTEM(E, DE)

    def theirs():
        for E, DE in points:
            simulation.input["E"], simulation.input["DE"] = E, DE
            simulation.compute()

    with np.errstate(all="ignore"):
        import warnings
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            t_theirs = median_time(theirs, repeat, warmup)
    t_ours = median_time(ours, repeat, warmup)
    return {"project_per_inference": (t_ours[0] / count, [t / count for t in t_ours[1]]),
            "skfuzzy_per_inference": (t_theirs[0] / count, [t / count for t in t_theirs[1]])}


# -- case 4 ----------------------------------------------------------------------------
def per_block_case(fmus: Path, steps: int, repeat: int, work: Path, warmup: int = 1) -> dict:
    """Per step: set, get and doStep of each FMU against evaluate and do_step of its core."""
    out = {}
    rng = np.random.default_rng(1)
    for kind, itf in COMPONENTS.items():
        unzipdir, md = extracted(fmus / f"{kind}.fmu", work / "blocks" / kind)
        table = rng.normal(scale=0.05, size=(steps, len(itf.inputs))).tolist()

        def core():
            block = BLOCKS[kind].from_parameters()
            start = time.perf_counter()
            for k in range(steps):
                block.evaluate(table[k])
                block.do_step(k * 0.1, 0.1, table[k])
            return time.perf_counter() - start

        for label, run in (("fmu", lambda: call_loop(unzipdir, md, itf, table)), ("core", core)):
            for _ in range(warmup):
                run()
            samples = [run() / steps for _ in range(repeat)]
            out[f"{kind}_{label}_per_step"] = (statistics.median(samples), samples)
    return out


# -- case 5 ----------------------------------------------------------------------------
def dask_case(fmus: Path, samples: int, stop: float, repeat: int, work: Path,
              warmup: int = 1, clusters: Clusters | None = None) -> dict:
    """Samples per second of ``samples`` IDOB-FUZZY runs on 1 and on 2 Dask workers
    (the clusters from ``clusters``: a fresh one for each by default)."""
    from dask.distributed import Client

    from ..studies import monte_carlo
    from ..parallel import run_case_task, run_tasks
    out = {}
    clusters = Clusters() if clusters is None else clusters
    for workers in (1, 2):
        with clusters(workers) as cluster, Client(cluster) as client:
            items = [{"case": monte_carlo.case(i, monte_carlo.draw_plant(1, i, 0.1), "idob_fuzzy"),
                      "experiment": monte_carlo.experiment(stop), "folder": str(work / "mc"),
                      "fmus": str(fmus.resolve())} for i in range(samples)]
            for _ in range(warmup):
                run_tasks(run_case_task, items[:workers], client=client, progress=False)
            elapsed = []
            for _ in range(repeat):
                start = time.perf_counter()
                results = run_tasks(run_case_task, items, client=client, progress=False)
                elapsed.append(time.perf_counter() - start)
                failed = [r for r in results if r.get("error")]
                if failed:
                    raise RuntimeError(f"Monte Carlo samples failed: {failed[0]['error']}")
            median = statistics.median(elapsed)
            out[f"monte_carlo_{workers}_workers"] = (median, elapsed)
            out[f"throughput_{workers}_workers_samples_per_s"] = (samples / median,
                                                                  [samples / e for e in elapsed])
    return out
