"""The FMI-call floor: trivial FMUs and the bare loop the master is measured against.

The trivial FMUs have the variables and wiring of the project's four, and
copy inputs to outputs at each step: Python ones (:func:`build_trivial_fmus`)
and C ones (:func:`components.native.build.build_trivial`, generated from the
same interface tables as the native FMUs, with the shared FMI layer). :func:`bare_loop` is a deliberate,
hand-inlined copy of the master's calls (instantiate, Gauss-Seidel
set/get/doStep as the master binds them, :mod:`components.cosim.calls`,
free): it is the floor, so it does not use the project's FMU session or
plan executor on purpose. The benchmark's smoke builds the trivial Python FMUs
with the bridge the project's FMUs carry (:func:`project_bridge`) instead of
compiling it again.
"""

from __future__ import annotations

import sys
from pathlib import Path

import numpy as np

from components.cosim.calls import StepCells, step_call, value_arrays, value_call
from components.cosim.description import System
from components.schedule import gauss_seidel_schedule
from components.system import COMPONENTS, CONNECTIONS, INSTANCES

__all__ = ["TRIVIAL_TEMPLATE", "build_trivial_fmus", "project_bridge", "floor_system",
           "describe", "bare_loop"]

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


def build_trivial_fmus(dest: Path, bridge: Path | None = None) -> Path:
    """Trivial FMUs with the variables of the project's four, into ``dest``.

    ``bridge``: the compiled bridge to install (:func:`project_bridge`); by default
    :func:`components.fmu.native.install_bridge` compiles it.
    """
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
        install_bridge(fmu, bridge_library=bridge)
    return dest


def project_bridge(fmus: Path, work: Path) -> Path | None:
    """The bridge library in the project's Python FMUs of ``fmus``, copied into ``work``.

    That of the running sources and Python (the name
    :func:`components.fmu.native.bridge_file_name` gives), which the trivial FMUs
    would otherwise compile again; they load it anyway in a process that has loaded a
    project FMU, the loader finding a loaded bridge by its name. None if the FMUs
    hold another bridge (built from other sources).
    """
    import zipfile

    from components.fmu.native import bridge_file_name
    member = f"binaries/linux64/{bridge_file_name()}"
    with zipfile.ZipFile(Path(fmus) / f"{next(iter(COMPONENTS))}.fmu") as fmu:
        if member not in fmu.namelist():
            return None
        path = Path(work) / bridge_file_name()
        path.parent.mkdir(parents=True, exist_ok=True)
        path.write_bytes(fmu.read(member))
    return path


def floor_system(trivial: Path, work: Path) -> tuple:
    """The Fig. 6 wiring on the trivial FMUs in ``trivial``, ready for :func:`bare_loop`.

    Returns
    -------
    (System, dict, dict)
        The system, each instance's unzipped folder (in ``work``) and its
        parsed modelDescription.
    """
    from fmpy import extract
    system = System({n: trivial / f"{kind}.fmu" for n, kind in INSTANCES.items()},
                    list(CONNECTIONS))
    unzipped = {n: extract(str(p), unzipdir=str(work / n)) for n, p in system.components.items()}
    return system, unzipped, describe(system)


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
    from fmpy.fmi2 import FMU2Slave
    descriptions = describe(system) if descriptions is None else descriptions
    names = list(system.components)
    fmus, variables, outputs, inputs = {}, {}, {}, {}
    for n in names:
        md = descriptions[n]
        variables[n] = {v.name: v.valueReference for v in md.modelVariables}
        # the declared dependencies, so the calls come in the master's order
        outputs[n] = {u.variable.name: [v.name for v in u.dependencies or ()
                                        if v.causality == "input"] for u in md.outputs}
        inputs[n] = [v.name for v in md.modelVariables if v.causality == "input"]
        fmu = FMU2Slave(guid=md.guid, unzipDirectory=unzipped[n],
                        modelIdentifier=md.coSimulation.modelIdentifier, instanceName=n)
        fmu.instantiate()
        fmu.setupExperiment(startTime=0.0)
        fmu.enterInitializationMode()
        fmu.exitInitializationMode()
        fmus[n] = fmu
    schedule = gauss_seidel_schedule(names, outputs, inputs, system.connections)
    arrays, gets = {}, {}
    for n in names:
        outs = list(outputs[n])
        vrs, values = value_arrays([variables[n][o] for o in outs])
        arrays.update({f"{n}.{o}": (values, k) for k, o in enumerate(outs)})
        gets[n] = (value_call(fmus[n].dll.fmi2GetReal, fmus[n].component, vrs, values),
                   values, ())
    plan = []
    for action in schedule:
        n = action.instance
        if action.kind == "get":
            plan.append(gets[n])
        else:
            vrs, values = value_arrays([variables[n][v] for v in action.variables])
            plan.append((value_call(fmus[n].dll.fmi2SetReal, fmus[n].component, vrs, values),
                         values, [(k, *arrays[s]) for k, s in enumerate(action.sources)]))
    cells = StepCells()
    stepping = [step_call(fmus[n].dll.fmi2DoStep, fmus[n].component, cells) for n in names]
    recorded = [arrays[f"{n}.{o}"] for n in names for o in outputs[n]]
    data = np.zeros((steps + 1, len(recorded) + 1))
    for k in range(steps + 1):
        t = k * step
        for call, values, sources in plan:
            for j, array, index in sources:
                values[j] = array[index]
            if call() > 1:
                raise RuntimeError("FMI call failed")
        row = data[k]
        row[0] = t
        row[1:] = [array[index] for array, index in recorded]
        if k == steps:
            break
        cells.set(t, step)
        for do_step in stepping:
            if do_step() > 1:
                raise RuntimeError("fmi2DoStep failed")
    for fmu in fmus.values():
        fmu.terminate()
        fmu.freeInstance()
    return data
