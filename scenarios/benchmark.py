"""Benchmarks: the co-simulation's cost against what a user would use instead, side by side.

Every case runs several times in this one process (one warm-up round
first, not counted) and reports the median; the runs that a ratio compares
take turns, so the ratio compares runs made seconds apart on the same
machine, never timings from another run.

1. Fig. 6 (six instances, H = 0.1 s, 1500 s): this master in Gauss-Seidel
   and Jacobi mode, libcosim on the same ``.ssp``, the reference simulator
   (the same numerics without FMI).
2. The FMI-call floor: trivial FMUs (outputs copied from inputs at each
   step, the same variables and wiring) run by this master and by a bare
   loop making the same ``fmi2SetReal`` / ``fmi2GetReal`` / ``fmi2DoStep``
   calls through FMPy's raw ctypes functions.
3. One fuzzy inference: the project's engine against scikit-fuzzy's
   ``ControlSystemSimulation.compute()`` on the same rule base.
4. One ``doStep`` (with its inputs set and outputs read) of each FMU, and of
   its core block without FMI.
5. The Monte Carlo study with 1 and 2 Dask workers (samples per second,
   the cluster started and warmed up before timing).

Writes ``results/benchmark.json`` (``ratios``, ``targets``, raw medians) and
prints a table. ``--smoke`` runs everything once, briefly (for CI).

    python -m scenarios.benchmark [--repeat 5] [--smoke]
"""

from __future__ import annotations

import argparse
import gc
import json
import os
import platform
import statistics
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

from components.cosim.description import System, loop_system
from components.cosim.master import Master
from components.cosim.ssp import Experiment, write_ssp
from components.runtime.fuzzy_rules import PI_RULES, PI_SYSTEM, PI_TERMS
from components.reference import BLOCKS
from components.reference import simulate as reference_simulate
from components.schedule import gauss_seidel_schedule
from components.system import COMPONENTS, CONNECTIONS, INSTANCES, loop_parameters

from .api import DEFAULT_FMUS, DEFAULT_RESULTS, ensure_fmus
from .sinusoidal_input_disturbance import EXCITATION as FIG6

TARGETS = {"master_vs_libcosim": ("<=", 0.3), "master_vs_reference": ("<=", 1.5),
           "master_vs_bare_loop": ("<=", 1.2), "fuzzy_speedup_vs_skfuzzy": (">=", 300.0),
           "dask_2_vs_1_workers": (">=", 1.7)}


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


# -- case 2 ----------------------------------------------------------------------------
TRIVIAL_TEMPLATE = '''
"""Trivial {name}: outputs copied from inputs at each step (benchmark only)."""
from xml.etree.ElementTree import SubElement
from pythonfmu import Fmi2Causality, Fmi2Slave, Fmi2Variability, Real


class {name}(Fmi2Slave):
    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        self.values = [0.0] * {count}
        for vr, (label, causality) in enumerate({variables!r}):
            self.register_variable(Real(label, causality=getattr(Fmi2Causality, causality),
                                        variability=Fmi2Variability.continuous,
                                        description=label,
                                        getter=lambda vr=vr: self.values[vr],
                                        setter=lambda v, vr=vr: self.values.__setitem__(vr, v),
                                        **({{"start": 0.0}} if causality == "input" else {{}})))

    def get_real(self, vrs):
        values = self.values
        return [values[vr] for vr in vrs]

    def set_real(self, vrs, values):
        mine = self.values
        for vr, value in zip(vrs, values):
            mine[vr] = value

    def do_step(self, current_time, step_size):
        values = self.values
        for output, source in {copies!r}:
            values[output] = values[source] if source is not None else 1.0
        return True

    def to_xml(self, model_options=dict()):
        root = super().to_xml(model_options)
        structure = root.find("ModelStructure")
        for unknown in structure.find("Outputs"):
            unknown.set("dependencies", "")
            unknown.set("dependenciesKind", "")
        initial = SubElement(structure, "InitialUnknowns")
        for unknown in structure.find("Outputs"):
            SubElement(initial, "Unknown", index=unknown.get("index"), dependencies="")
        return root
'''


def build_trivial_fmus(dest: Path) -> Path:
    """Trivial FMUs with the variables of the project's four, into ``dest``."""
    from pythonfmu import FmuBuilder

    from components.fmu.native import install_bridge
    dest.mkdir(parents=True, exist_ok=True)
    for name, itf in COMPONENTS.items():
        variables = [(p.name, "input") for p in itf.inputs] + \
                    [(p.name, "output") for p in itf.outputs]
        n_in = len(itf.inputs)
        copies = [(n_in + k, k if k < n_in else None) for k in range(len(itf.outputs))]
        source = dest / "src" / f"trivial_{name.lower()}_bench.py"
        source.parent.mkdir(exist_ok=True)
        source.write_text(TRIVIAL_TEMPLATE.format(name=name, count=len(variables),
                                                  variables=variables, copies=copies))
        fmu = Path(FmuBuilder.build_FMU(source, dest=dest))
        sys.modules.pop(source.stem, None)
        install_bridge(fmu)
    return dest


def describe(system: System) -> dict:
    """Each instance's parsed modelDescription (done once, like the master's constructor)."""
    from fmpy import read_model_description
    return {n: read_model_description(str(p)) for n, p in system.components.items()}


def bare_loop(system: System, unzipped: dict, steps: int, step: float,
              descriptions: dict | None = None) -> np.ndarray:
    """The master's calls, hand-inlined: the floor the master is measured against.

    Like one ``Master.simulate``: instantiate and initialise every instance,
    run the Gauss-Seidel calls with the same arrays and recording, free them.
    """
    from fmpy.fmi2 import FMU2Slave, fmi2Real, fmi2True, fmi2ValueReference
    descriptions = describe(system) if descriptions is None else descriptions
    names = list(system.components)
    fmus, variables, outputs, inputs = {}, {}, {}, {}
    for n in names:
        md = descriptions[n]
        variables[n] = {v.name: v.valueReference for v in md.modelVariables}
        outputs[n] = {u.variable.name: () for u in md.outputs}
        inputs[n] = [v.name for v in md.modelVariables if v.causality == "input"]
        fmu = FMU2Slave(guid=md.guid, unzipDirectory=unzipped[n],
                        modelIdentifier=md.coSimulation.modelIdentifier, instanceName=n)
        fmu.instantiate()
        fmu.setupExperiment(startTime=0.0)
        fmu.enterInitializationMode()
        fmu.exitInitializationMode()
        fmus[n] = fmu
    schedule = gauss_seidel_schedule(names, outputs, inputs, system.connections)
    arrays, calls = {}, []
    for n in names:
        outs = list(outputs[n])
        vrs = (fmi2ValueReference * len(outs))(*[variables[n][o] for o in outs])
        values = (fmi2Real * len(outs))()
        arrays.update({f"{n}.{o}": (values, k) for k, o in enumerate(outs)})
        calls.append((n, vrs, values))
    gets = {n: (fmus[n].dll.fmi2GetReal, fmus[n].component, vrs, len(values), values)
            for n, vrs, values in calls}
    plan = []
    for action in schedule:
        n = action.instance
        if action.kind == "get":
            plan.append((*gets[n], ()))
        else:
            vrs = (fmi2ValueReference * len(action.variables))(
                *[variables[n][v] for v in action.variables])
            values = (fmi2Real * len(action.variables))()
            plan.append((fmus[n].dll.fmi2SetReal, fmus[n].component, vrs, len(values), values,
                         [(k, *arrays[s]) for k, s in enumerate(action.sources)]))
    stepping = [(fmus[n].dll.fmi2DoStep, fmus[n].component) for n in names]
    recorded = [arrays[f"{n}.{o}"] for n in names for o in outputs[n]]
    data = np.zeros((steps + 1, len(recorded) + 1))
    for k in range(steps + 1):
        t = k * step
        for call, component, vrs, count, values, sources in plan:
            for j, array, index in sources:
                values[j] = array[index]
            if call(component, vrs, count, values) > 1:
                raise RuntimeError("FMI call failed")
        row = data[k]
        row[0] = t
        row[1:] = [array[index] for array, index in recorded]
        if k == steps:
            break
        for do_step, component in stepping:
            if do_step(component, t, step, fmi2True) > 1:
                raise RuntimeError("fmi2DoStep failed")
    for fmu in fmus.values():
        fmu.terminate()
        fmu.freeInstance()
    return data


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
    from fmpy.fmi2 import FMU2Slave, fmi2Real, fmi2True, fmi2ValueReference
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
            fmu = FMU2Slave(guid=md.guid, unzipDirectory=unzipdir,
                            modelIdentifier=md.coSimulation.modelIdentifier, instanceName=kind)
            fmu.instantiate()
            fmu.setupExperiment(startTime=0.0)
            fmu.enterInitializationMode()
            fmu.exitInitializationMode()
            c, dll = fmu.component, fmu.dll
            start = time.perf_counter()
            for k in range(steps):
                if n_in:
                    dll.fmi2SetReal(c, in_vrs, n_in, in_values[k])
                dll.fmi2GetReal(c, out_vrs, n_out, out_values)
                dll.fmi2DoStep(c, k * 0.1, 0.1, fmi2True)
            elapsed = time.perf_counter() - start
            fmu.terminate()
            fmu.freeInstance()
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
def dask_case(fmus: Path, samples: int, stop: float, repeat: int) -> dict:
    from dask.distributed import Client, LocalCluster

    from .monte_carlo import _sample
    from .parallel import run_tasks
    out = {}
    for workers in (1, 2):
        with LocalCluster(n_workers=workers, threads_per_worker=1, processes=True,
                          dashboard_address=None) as cluster, Client(cluster) as client:
            items = [{"index": i, "seed": 1, "spread": 0.1, "stop": stop,
                      "fmus": str(fmus.resolve()), "invalid": False} for i in range(samples)]
            run_tasks(_sample, items[:workers], client=client, progress=False)  # warm up
            elapsed = []
            for _ in range(repeat):
                start = time.perf_counter()
                results = run_tasks(_sample, items, client=client, progress=False)
                elapsed.append(time.perf_counter() - start)
                failed = [r for r in results if r.get("error")]
                if failed:
                    raise RuntimeError(f"Monte Carlo samples failed: {failed[0]['error']}")
            median = statistics.median(elapsed)
            out[f"monte_carlo_{workers}_workers"] = (median, elapsed)
            out[f"throughput_{workers}_workers_samples_per_s"] = (samples / median,
                                                                  [samples / e for e in elapsed])
    return out


def run(out_dir: Path = DEFAULT_RESULTS, fmus: Path = DEFAULT_FMUS, repeat: int = 5,
        smoke: bool = False) -> dict:
    """Run every case and write ``benchmark.json``; returns its content."""
    ensure_fmus(fmus)
    size = {"fig6_stop": 20.0 if smoke else 1500.0, "floor_stop": 20.0 if smoke else 1500.0,
            "fuzzy_inferences": 50 if smoke else 400, "block_steps": 200 if smoke else 3000,
            "dask_samples": 2 if smoke else 8, "dask_stop": 10.0 if smoke else 300.0}
    repeat = 1 if smoke else repeat
    medians = {}
    with tempfile.TemporaryDirectory(prefix="idobfuzzy_bench_") as tmp:
        work = Path(tmp)
        for case in (lambda: fig6_case(fmus, size["fig6_stop"], repeat, work),
                     lambda: floor_case(size["floor_stop"], repeat, work),
                     lambda: fuzzy_case(size["fuzzy_inferences"], repeat),
                     lambda: per_block_case(fmus, size["block_steps"], repeat, work),
                     lambda: dask_case(fmus, size["dask_samples"], size["dask_stop"],
                                       max(1, min(repeat, 3)))):
            medians.update(case())
    m = {k: v[0] for k, v in medians.items()}
    ratios = {
        "master_vs_libcosim": m["master_gauss_seidel"] / m["libcosim"],
        "master_vs_reference": m["master_gauss_seidel"] / m["reference"],
        "master_vs_bare_loop": m["master_trivial"] / m["bare_loop"],
        "fuzzy_speedup_vs_skfuzzy": m["skfuzzy_per_inference"] / m["project_per_inference"],
        "dask_2_vs_1_workers": m["throughput_2_workers_samples_per_s"]
        / m["throughput_1_workers_samples_per_s"],
    }
    met = {k: (ratios[k] <= bound if op == "<=" else ratios[k] >= bound)
           for k, (op, bound) in TARGETS.items()}
    result = {"ratios": ratios, "targets": {k: f"{op} {b:g}" for k, (op, b) in TARGETS.items()},
              "met": met, "medians_s": m, "samples_s": {k: v[1] for k, v in medians.items()},
              "sizes": size, "repeat": repeat, "smoke": smoke,
              "machine": {"python": platform.python_version(), "cpus": os.cpu_count(),
                          "platform": platform.platform()}}
    Path(out_dir).mkdir(parents=True, exist_ok=True)
    (Path(out_dir) / "benchmark.json").write_text(json.dumps(result, indent=2))
    return result


def table(result: dict) -> str:
    """The ratios and the main medians as a Markdown table."""
    m = result["medians_s"]
    lines = ["| ratio | measured | target | met |", "|---|---|---|---|"]
    for key, value in result["ratios"].items():
        lines.append(f"| {key} | {value:.3g} | {result['targets'][key]} | "
                     f"{'yes' if result['met'][key] else 'no'} |")
    lines += ["", "| case | median |", "|---|---|"]
    for key in ("master_gauss_seidel", "master_jacobi", "libcosim", "reference",
                "master_trivial", "bare_loop"):
        lines.append(f"| {key} | {m[key]:.3f} s |")
    lines.append(f"| project fuzzy inference | {m['project_per_inference'] * 1e6:.2f} us |")
    lines.append(f"| scikit-fuzzy compute() | {m['skfuzzy_per_inference'] * 1e6:.0f} us |")
    for kind in COMPONENTS:
        lines.append(f"| {kind} doStep with set/get, FMU / core | "
                     f"{m[f'{kind}_fmu_per_step'] * 1e6:.1f} us / "
                     f"{m[f'{kind}_core_per_step'] * 1e6:.1f} us |")
    lines.append(f"| Monte Carlo, 1 / 2 workers | "
                 f"{m['throughput_1_workers_samples_per_s']:.2f} / "
                 f"{m['throughput_2_workers_samples_per_s']:.2f} samples/s |")
    return "\n".join(lines)


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description="co-simulation benchmarks, side by side")
    parser.add_argument("--out", type=Path, default=DEFAULT_RESULTS)
    parser.add_argument("--fmus", type=Path, default=DEFAULT_FMUS)
    parser.add_argument("--repeat", type=int, default=5)
    parser.add_argument("--smoke", action="store_true", help="one short repetition (CI)")
    args = parser.parse_args(argv)
    result = run(args.out, args.fmus, args.repeat, args.smoke)
    print(table(result))
    print(f"wrote {Path(args.out) / 'benchmark.json'}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
