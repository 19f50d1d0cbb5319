"""The benchmark cases, each timed side by side in turns (see :mod:`scenarios.benchmark`).

1. Fig. 6 (six instances, H = 0.1 s): this master in Gauss-Seidel and Jacobi
   mode, libcosim on the same ``.ssp``, the reference simulator.
2. The FMI-call floor: trivial FMUs run by this master and by the
   hand-inlined bare loop (:mod:`scenarios.benchmark_floor`).
3. One fuzzy inference: the project's engine against scikit-fuzzy.
4. One ``doStep`` (inputs set, outputs read) of each FMU and of its core block.
5. Monte Carlo samples on Dask with 1 and 2 workers.
"""

from __future__ import annotations

import gc
import statistics
import time
from pathlib import Path

import numpy as np

from components.cosim.description import System, loop_system
from components.cosim.master import Master
from components.cosim.ssp import Experiment, write_ssp
from components.reference import BLOCKS
from components.reference import simulate as reference_simulate
from components.runtime.fuzzy_rules import PI_RULES, PI_SYSTEM, PI_TERMS
from components.system import COMPONENTS, CONNECTIONS, INSTANCES, loop_parameters

from .benchmark_floor import bare_loop, build_trivial_fmus, describe
from .sinusoidal_input_disturbance import EXCITATION as FIG6

__all__ = ["interleaved", "median_time", "fig6_case", "floor_case", "fuzzy_case",
           "per_block_case", "dask_case"]


def interleaved(runs: dict, repeat: int) -> dict:
    """Median wall time of each ``runs[label]()``, the runs taking turns.

    One warm-up round first; then ``repeat`` rounds in which every run goes
    once, so that a slow spell of the machine hits all of them alike. Before
    each run the garbage of the previous one is collected and its threads
    (libcosim's pool) get a moment to finish.
    """
    times = {label: [] for label in runs}
    for round_ in range(repeat + 1):
        for label, run in runs.items():
            gc.collect()        # the previous run's garbage and threads settle first
            time.sleep(0.2)
            start = time.perf_counter()
            run()
            if round_:
                times[label].append(time.perf_counter() - start)
    return {label: (statistics.median(t), t) for label, t in times.items()}


def median_time(run, repeat: int, warmup: int = 1) -> tuple[float, list[float]]:
    """Median wall time of ``run()`` over ``repeat`` runs after ``warmup`` runs."""
    for _ in range(warmup):
        run()
    times = []
    for _ in range(repeat):
        start = time.perf_counter()
        run()
        times.append(time.perf_counter() - start)
    return statistics.median(times), times


# -- case 1 ----------------------------------------------------------------------------
def libcosim_run(ssp: Path, stop: float) -> None:
    """The whole run in libcosim: load the archive, simulate to ``stop``."""
    from libcosimpy.CosimExecution import CosimExecution
    execution = CosimExecution.from_ssp_file(str(ssp))
    if not execution.simulate_until(int(round(stop * 1e9))):
        raise RuntimeError("libcosim failed to simulate the archive")


def fig6_case(fmus: Path, stop: float, repeat: int, work: Path) -> dict:
    parameters = loop_parameters(excitation=FIG6)
    system = loop_system(fmus, parameters)
    ssp = write_ssp(work / "fig6.ssp", system, Experiment(0.0, stop, 0.1))
    from libcosimpy.CosimLogging import CosimLogLevel, log_output_level
    log_output_level(CosimLogLevel.ERROR)
    with Master(system) as gauss_seidel, Master(system, "jacobi") as jacobi:
        return interleaved({
            "master_gauss_seidel": lambda: gauss_seidel.simulate(0.1, stop, progress=False),
            "reference": lambda: reference_simulate(parameters, 0.1, stop),
            "master_jacobi": lambda: jacobi.simulate(0.1, stop, progress=False),
            "libcosim": lambda: libcosim_run(ssp, stop),
        }, repeat)


def floor_case(stop: float, repeat: int, work: Path) -> dict:
    from fmpy import extract
    trivial = build_trivial_fmus(work / "trivial")
    system = System({n: trivial / f"{kind}.fmu" for n, kind in INSTANCES.items()},
                    list(CONNECTIONS))
    steps = int(round(stop / 0.1))
    unzipped = {n: extract(str(p), unzipdir=str(work / "trivial_unzipped" / n))
                for n, p in system.components.items()}
    descriptions = describe(system)
    with Master(system) as master:
        return interleaved({
            "master_trivial": lambda: master.simulate(0.1, stop, progress=False),
            "bare_loop": lambda: bare_loop(system, unzipped, steps, 0.1, descriptions),
        }, repeat)


# -- case 3 ----------------------------------------------------------------------------
def fuzzy_case(count: int, repeat: int) -> dict:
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
            t_theirs = median_time(theirs, repeat)
    t_ours = median_time(ours, repeat)
    return {"project_per_inference": (t_ours[0] / count, [t / count for t in t_ours[1]]),
            "skfuzzy_per_inference": (t_theirs[0] / count, [t / count for t in t_theirs[1]])}


# -- case 4 ----------------------------------------------------------------------------
def per_block_case(fmus: Path, steps: int, repeat: int, work: Path) -> dict:
    from fmpy import extract, read_model_description
    from fmpy.fmi2 import fmi2Real, fmi2True, fmi2ValueReference

    from components.cosim.session import FmuSession
    out = {}
    rng = np.random.default_rng(1)
    for kind, itf in COMPONENTS.items():
        path = fmus / f"{kind}.fmu"
        md = read_model_description(str(path))
        unzipdir = extract(str(path), unzipdir=str(work / "blocks" / kind))
        vr = {v.name: v.valueReference for v in md.modelVariables}
        n_in, n_out = len(itf.inputs), len(itf.outputs)
        table = (rng.normal(scale=0.05, size=(steps, n_in))).tolist()
        in_vrs = (fmi2ValueReference * max(n_in, 1))(*[vr[p.name] for p in itf.inputs])
        out_vrs = (fmi2ValueReference * n_out)(*[vr[p.name] for p in itf.outputs])
        in_values = [(fmi2Real * max(n_in, 1))(*row) for row in table]
        out_values = (fmi2Real * n_out)()

        def with_fmi():
            session = FmuSession(unzipdir, md, kind)
            session.start(0.0)
            fmu, c, dll = session.fmu, session.component, session.fmu.dll
            start = time.perf_counter()
            for k in range(steps):
                if n_in:
                    dll.fmi2SetReal(c, in_vrs, n_in, in_values[k])
                dll.fmi2GetReal(c, out_vrs, n_out, out_values)
                dll.fmi2DoStep(c, k * 0.1, 0.1, fmi2True)
            elapsed = time.perf_counter() - start
            fmu.terminate()
            session.close()
            return elapsed

        def core():
            block = BLOCKS[kind].from_parameters()
            start = time.perf_counter()
            for k in range(steps):
                block.evaluate(table[k])
                block.do_step(k * 0.1, 0.1, table[k])
            return time.perf_counter() - start

        for label, run in (("fmu", with_fmi), ("core", core)):
            run()
            samples = [run() / steps for _ in range(repeat)]
            out[f"{kind}_{label}_per_step"] = (statistics.median(samples), samples)
    return out


# -- case 5 ----------------------------------------------------------------------------
def dask_case(fmus: Path, samples: int, stop: float, repeat: int, work: Path) -> dict:
    from dask.distributed import Client, LocalCluster

    from . import monte_carlo
    from .parallel import run_case_task, run_tasks
    out = {}
    for workers in (1, 2):
        with LocalCluster(n_workers=workers, threads_per_worker=1, processes=True,
                          dashboard_address=None) as cluster, Client(cluster) as client:
            items = [{"case": monte_carlo.case(i, monte_carlo.draw_plant(1, i, 0.1), "idob_fuzzy"),
                      "experiment": monte_carlo.experiment(stop), "folder": str(work / "mc"),
                      "fmus": str(fmus.resolve())} for i in range(samples)]
            run_tasks(run_case_task, items[:workers], client=client, progress=False)  # warm up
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
