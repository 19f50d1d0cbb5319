"""SSP 1.0 archives of a :class:`System`: write once, run in any engine.

:mod:`.ssp_read` reads them back, safely.

The archive holds ``SystemStructure.ssd`` and the FMUs under ``resources/``.
Each instance is an ``ssd:Component`` with its inputs and outputs as
connectors and its parameter values bound inline (``ssd:ParameterBindings``
with an ``ssv:ParameterSet``, plain variable names). Every binding carries
the one set name :data:`PARAMETER_SET` (DESIGN 8): engines such as ecos
treat each name as a set to select, so per-instance names would bind only
one instance. The reader accepts any name. The connections are
``ssd:Connection`` elements. ``ssd:DefaultExperiment`` carries the start
and stop time and, as the OSP annotation libcosim reads, the fixed step
(``osp:FixedStepAlgorithm baseStepSize``) and, when given, libcosim's
``numWorkerThreads``. The prefixes ``ssd ssc ssv osp`` are written
literally because libcosim's parser matches them as text.

Worker threads: without ``numWorkerThreads`` libcosim steps the instances
from a pool of (hardware threads - 1) workers, synchronised at every step;
``0`` steps them one after the other in the calling thread. The scenarios
write :data:`LIBCOSIM_SERIAL`: this loop's six instances cost a few
microseconds a step (native) or hold one interpreter lock (Python), so the
pool only adds its synchronisation (measured in ``scenarios.bench.benchmark``).
"""

from __future__ import annotations

import zipfile
from dataclasses import dataclass
from pathlib import Path
from xml.etree import ElementTree as ET

from ..atomic import atomic_zip
from .description import System
from .extracted import model_description

__all__ = ["Experiment", "LIBCOSIM_SERIAL", "PARAMETER_SET", "write_ssp", "fmpy_parameter_set"]

NS = {
    "ssd": "http://ssp-standard.org/SSP1/SystemStructureDescription",
    "ssc": "http://ssp-standard.org/SSP1/SystemStructureCommon",
    "ssv": "http://ssp-standard.org/SSP1/SystemStructureParameterValues",
    "osp": "http://opensimulationplatform.com/SSP/OSPAnnotations",
}
for _prefix, _uri in NS.items():
    ET.register_namespace(_prefix, _uri)

SSD_NAME = "SystemStructure.ssd"
#: the one ParameterSet name of every component's binding (DESIGN 8)
PARAMETER_SET = "parameters"
#: ``numWorkerThreads`` of an archive whose instances libcosim steps in its calling thread
LIBCOSIM_SERIAL = 0


@dataclass(frozen=True)
class Experiment:
    """The run an archive describes.

    Attributes
    ----------
    start_time, stop_time, step_size : float
        The interval and the fixed communication step (``None``: not written).
    worker_threads : int or None
        libcosim's ``numWorkerThreads`` (written with the step): ``None``
        leaves libcosim's default pool, :data:`LIBCOSIM_SERIAL` (0) steps
        every instance in libcosim's calling thread.
    """

    start_time: float = 0.0
    stop_time: float | None = None
    step_size: float | None = None
    worker_threads: int | None = None

    def __post_init__(self):
        threads = self.worker_threads
        if threads is not None and (isinstance(threads, bool) or not isinstance(threads, int)
                                    or threads < 0):
            raise ValueError(f"worker_threads must be None or an int >= 0, got {threads!r}")


def _q(prefix: str, tag: str) -> str:
    return f"{{{NS[prefix]}}}{tag}"


#: SSP 1.0's type of an FMI 3.0 variable type (an FMI 2.0 type is its own)
_SSP_TYPE = {"Float64": "Real", "Int32": "Integer"}


def _ssp_type(fmi_type: str) -> str:
    return _SSP_TYPE.get(fmi_type, fmi_type)


def _literal(kind: str, value) -> str:
    if kind == "Boolean":
        return "true" if bool(value) else "false"
    if kind == "Integer":
        return str(int(value))
    return repr(float(value))


def write_ssp(path: Path, system: System, experiment: Experiment = Experiment(),
              name: str = "idob_fuzzy_loop") -> Path:
    """Write ``system`` as an SSP archive at ``path`` (parent folders are created).

    Raises
    ------
    ValueError
        If a parameter or connector is not a variable of its FMU.
    """
    path = Path(path)
    sources, descriptions = {}, {}
    for instance, fmu in system.components.items():
        fmu = Path(fmu).resolve()
        if fmu not in descriptions:
            descriptions[fmu] = model_description(fmu)
            taken = set(sources.values())       # two files of one name (FMI 2 and FMI 3)
            sources[fmu] = f"resources/{fmu.name}" if f"resources/{fmu.name}" not in taken \
                else f"resources/{len(sources)}_{fmu.name}"
    root = ET.Element(_q("ssd", "SystemStructureDescription"),
                      {"version": "1.0", "name": name})
    system_element = ET.SubElement(root, _q("ssd", "System"), {"name": name})
    elements = ET.SubElement(system_element, _q("ssd", "Elements"))
    for instance, fmu in system.components.items():
        fmu = Path(fmu).resolve()
        variables = {v.name: v for v in descriptions[fmu].modelVariables}
        component = ET.SubElement(elements, _q("ssd", "Component"), {
            "name": instance, "type": "application/x-fmu-sharedlibrary",
            "source": sources[fmu]})
        connectors = ET.SubElement(component, _q("ssd", "Connectors"))
        for v in descriptions[fmu].modelVariables:
            if v.causality in ("input", "output"):
                connector = ET.SubElement(connectors, _q("ssd", "Connector"),
                                          {"name": v.name, "kind": v.causality})
                ET.SubElement(connector, _q("ssc", _ssp_type(v.type)))
        values = system.parameters.get(instance, {})
        if values:
            bindings = ET.SubElement(component, _q("ssd", "ParameterBindings"))
            binding = ET.SubElement(bindings, _q("ssd", "ParameterBinding"))
            holder = ET.SubElement(binding, _q("ssd", "ParameterValues"))
            parameter_set = ET.SubElement(holder, _q("ssv", "ParameterSet"),
                                          {"version": "1.0", "name": PARAMETER_SET})
            parameters = ET.SubElement(parameter_set, _q("ssv", "Parameters"))
            for parameter, value in values.items():
                v = variables.get(parameter)
                if v is None or v.causality != "parameter":
                    raise ValueError(f"{instance} has no parameter {parameter!r}")
                element = ET.SubElement(parameters, _q("ssv", "Parameter"), {"name": parameter})
                kind = _ssp_type(v.type)
                ET.SubElement(element, _q("ssv", kind), {"value": _literal(kind, value)})
    connections = ET.SubElement(system_element, _q("ssd", "Connections"))
    for source, target in system.connections:
        start_element, start_connector = source.split(".", 1)
        end_element, end_connector = target.split(".", 1)
        ET.SubElement(connections, _q("ssd", "Connection"), {
            "startElement": start_element, "startConnector": start_connector,
            "endElement": end_element, "endConnector": end_connector})
    attributes = {"startTime": repr(float(experiment.start_time))}
    if experiment.stop_time is not None:
        attributes["stopTime"] = repr(float(experiment.stop_time))
    default = ET.SubElement(root, _q("ssd", "DefaultExperiment"), attributes)
    if experiment.step_size is not None:
        annotations = ET.SubElement(default, _q("ssd", "Annotations"))
        annotation = ET.SubElement(annotations, _q("ssc", "Annotation"),
                                   {"type": "com.opensimulationplatform"})
        algorithm = ET.SubElement(annotation, _q("osp", "Algorithm"))
        fixed_step = {"baseStepSize": repr(float(experiment.step_size))}
        if experiment.worker_threads is not None:
            fixed_step["numWorkerThreads"] = str(experiment.worker_threads)
        ET.SubElement(algorithm, _q("osp", "FixedStepAlgorithm"), fixed_step)
    ET.indent(root)
    xml = ET.tostring(root, encoding="utf-8", xml_declaration=True)
    with atomic_zip(path) as archive:
        archive.writestr(SSD_NAME, xml)
        for fmu, source in sources.items():   # an FMU is a zip already: stored as it is
            archive.write(fmu, source, compress_type=zipfile.ZIP_STORED)
    return path


def fmpy_parameter_set(system: System):
    """The parameters as the ``parameter_set`` that ``fmpy.ssp.simulate_ssp`` applies.

    FMPy's SSP runner ignores the parameter bindings of the SSD; it takes
    one set with names ``instance.parameter`` instead.
    """
    from fmpy.ssp.ssd import Parameter, ParameterSet
    parameter_set = ParameterSet(name=PARAMETER_SET)
    for instance, values in system.parameters.items():
        for name, value in values.items():
            kind = "Boolean" if isinstance(value, bool) else \
                "Integer" if isinstance(value, int) else "Real"
            parameter_set.parameters.append(Parameter(name=f"{instance}.{name}", type=kind,
                                                      value=value))
    return parameter_set
