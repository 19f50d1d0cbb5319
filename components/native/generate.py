"""What the native FMUs take from the interface tables: the C header and the modelDescriptions.

All are written from the same :class:`~components.runtime.interface.Interface`
the Python FMU of the block is registered from (``components.system.COMPONENTS``),
with the same rules: value references are the table order (inputs, outputs,
parameters), inputs and outputs are continuous Reals, parameters are fixed or
tunable with ``initial="exact"``, and the output ``dependencies``, the Integer
bounds and the ``InitialUnknowns`` come from
:func:`components.runtime.slaves.model_structure.add_model_structure`, the
function the Python FMUs use. The FMI 3.0 edition (:func:`model_description_fmi3`,
with ``sources/buildDescription.xml`` from :func:`build_description`) is the FMI 2
description in FMI 3's words, derived from it element by element (DESIGN 14: the
same names, value references, defaults, bounds and dependencies; ``Float64`` for
Real, ``Int32`` for Integer), and the capability flags of both come from
:data:`COSIMULATION`. No variable is listed by hand anywhere else. Standard library
only.
"""

from __future__ import annotations

import hashlib
import uuid
from xml.etree.ElementTree import Element, SubElement, indent, tostring

from ..runtime import work
from ..runtime.interface import Interface
from ..runtime.slaves.model_structure import add_model_structure

__all__ = ["guid_for", "interface_header", "guid_header", "work_header", "model_description",
           "model_description_fmi3", "build_description", "LOG_CATEGORIES", "COSIMULATION"]

#: the log categories of the Python FMUs (pythonfmu's), in the same order
LOG_CATEGORIES = (
    ("logStatusWarning", "Log messages with fmi2Warning status."),
    ("logStatusDiscard", "Log messages with fmi2Discard status."),
    ("logStatusError", "Log messages with fmi2Error status."),
    ("logStatusFatal", "Log messages with fmi2Fatal status."),
    ("logAll", "Log all messages."),
)
_TYPE = {float: "Real", int: "Integer", bool: "Boolean"}
#: what every native FMU can do, in both standards' attribute names (FMI 2, FMI 3); a
#: name is None where the standard has no such attribute
COSIMULATION = (
    (("needsExecutionTool", "needsExecutionTool"), False),
    (("canHandleVariableCommunicationStepSize",) * 2, True),
    (("canInterpolateInputs", None), False),
    (("canBeInstantiatedOnlyOncePerProcess",) * 2, False),
    (("canNotUseMemoryManagementFunctions", None), True),
    (("canGetAndSetFMUstate", "canGetAndSetFMUState"), True),
    (("canSerializeFMUstate", "canSerializeFMUState"), True),
    ((None, "providesDirectionalDerivatives"), False),
    ((None, "providesAdjointDerivatives"), False),
    ((None, "providesPerElementDependencies"), False),
    ((None, "maxOutputDerivativeOrder"), 0),
    ((None, "providesIntermediateUpdate"), False),
    ((None, "mightReturnEarlyFromDoStep"), False),
    ((None, "canReturnEarlyAfterIntermediateUpdate"), False),
    ((None, "hasEventMode"), False),
    ((None, "providesEvaluateDiscreteStates"), False),
)
#: FMI 2 type element -> FMI 3 variable element
_FMI3_TYPE = {"Real": "Float64", "Integer": "Int32", "Boolean": "Boolean"}


def cosimulation_attributes(name: str, version: int) -> dict[str, str]:
    """The ``<CoSimulation>`` attributes of a native FMU in FMI ``version`` (2 or 3)."""
    out = {"modelIdentifier": name}
    for names, value in COSIMULATION:
        attribute = names[version - 2]
        if attribute is not None:
            out[attribute] = str(value).lower() if isinstance(value, bool) else str(value)
    return out


def guid_for(name: str, interface: Interface, sources: dict[str, bytes]) -> str:
    """A GUID that changes whenever the interface or a source file changes.

    Parameters
    ----------
    name : str
        Model name.
    interface : Interface
        Its table.
    sources : dict
        File name -> content of every file under ``sources/`` but the
        generated header (which contains the GUID).

    Returns
    -------
    str
        ``"{xxxxxxxx-xxxx-5xxx-xxxx-xxxxxxxxxxxx}"``.
    """
    digest = hashlib.sha256(name.encode() + repr(interface).encode() + work_lines().encode())
    for file_name in sorted(sources):
        digest.update(file_name.encode() + b"\0" + sources[file_name] + b"\0")
    return "{" + str(uuid.UUID(bytes=digest.digest()[:16], version=5)) + "}"


def work_lines() -> str:
    """The work bounds and costs of :mod:`components.runtime.work` as C macros."""
    lines = ["/* work bounds and costs: components/runtime/work.py (issue 22) */"]
    lines += [f"#define WORK_{name} {getattr(work, name)}" for name in work.__all__
              if name.startswith("MAX_")]
    lines += [f"#define WORK_COST_{kind.upper()} {cost}ULL" for kind, cost in work.COST.items()]
    return "\n".join(lines) + "\n"


def _c_number(value) -> str:
    return repr(float(value))      # a C double literal that reads back exactly


def work_header() -> str:
    """Text of ``work_bounds.h``: :func:`work_lines`, the same for every model.

    Its own header, so the model-independent C files that need the bounds (``lti.c``)
    include it without ``model_interface.h`` and compile once for every model.
    """
    return ("/* work_bounds.h of the native FMUs: generated by components/native/generate.py; "
            "do not edit. */\n#ifndef WORK_BOUNDS_H\n#define WORK_BOUNDS_H\n"
            + work_lines() + "#endif\n")


def guid_header(name: str, guid: str) -> str:
    """Text of ``model_guid.h``: ``MODEL_GUID``, the modelDescription's guid (FMI 3's
    instantiationToken), which only ``model_table.c`` reads.

    Kept out of ``model_interface.h``, so every other file of a model compiles to the
    same object in its FMI 2.0 and its FMI 3.0 edition (the compiler's object cache,
    :mod:`components.native.toolchain`).
    """
    return (f"/* model_guid.h of the native {name} FMU: generated by "
            "components/native/generate.py; do not edit. */\n"
            f'#define MODEL_GUID "{guid}"\n')


def interface_header(name: str, interface: Interface) -> str:
    """Text of ``model_interface.h`` (see ``fmi_core.h`` for what it defines).

    Parameters
    ----------
    name : str
        Model name and modelIdentifier.
    interface : Interface
        Its table.

    Returns
    -------
    str
    """
    lines = [f"/* model_interface.h of the native {name} FMU: generated by",
             " * components/native/generate.py from components.system.COMPONENTS"
             f"[{name!r}];", " * do not edit. */",
             "#ifndef MODEL_INTERFACE_H", "#define MODEL_INTERFACE_H", "",
             f'#define MODEL_IDENTIFIER "{name}"',
             f"#define N_INPUTS {len(interface.inputs)}",
             f"#define N_OUTPUTS {len(interface.outputs)}",
             f"#define N_PARAMETERS {len(interface.parameters)}", "",
             '#include "work_bounds.h"', ""]
    feedthrough = {d for port in interface.outputs for d in port.depends_on}
    macros = [c_identifier(v.name) for v in interface.inputs + interface.outputs +
              interface.parameters]
    if len(set(macros)) != len(macros):
        raise ValueError(f"{name}: two variable names give one C macro name: "
                         f"{sorted({m for m in macros if macros.count(m) > 1})}")
    for prefix, items in (("IN", interface.inputs), ("OUT", interface.outputs),
                          ("P", interface.parameters)):
        lines += [f"#define {prefix}_{c_identifier(item.name)} {k}"
                  for k, item in enumerate(items)]
    lines += ["", "/* the parameters' defaults */"]
    lines += [f"#define DEFAULT_{c_identifier(p.name)} ({_c_number(p.default)})"
              for p in interface.parameters]
    rows = [f'X("{p.name}", {int(p.name in feedthrough)})' for p in interface.inputs]
    lines += ["", "/* X(name, feedthrough) */",
              "#define MODEL_INPUTS(X) " + " ".join(rows)]
    lines += ["/* X(name) */",
              "#define MODEL_OUTPUTS(X) " + " ".join(f'X("{p.name}")' for p in interface.outputs)]
    rows = []
    for p in interface.parameters:
        kind = _TYPE[p.kind][0]
        low, high = (float(p.minimum), float(p.maximum)) if p.kind is int else (0.0, 0.0)
        rows.append(f'X("{p.name}", \'{kind}\', {int(p.tunable)}, {_c_number(p.default)}, '
                    f'{_c_number(low)}, {_c_number(high)})')
    lines += ["/* X(name, type, tunable, start, min, max) */",
              "#define MODEL_PARAMETERS(X) \\"] + [f"    {row} \\" for row in rows] + [""]
    lines += ["#endif", ""]
    return "\n".join(lines)


def c_identifier(name: str) -> str:
    """The C macro suffix of a variable name: ``nominal_num[3]`` -> ``nominal_num_3``."""
    return name.replace("[", "_").replace("]", "")


def _start(p) -> str:
    if p.kind is bool:
        return "true" if p.default else "false"
    return str(int(p.default)) if p.kind is int else repr(float(p.default))


def model_description(name: str, interface: Interface, guid: str, source_files,
                      cosimulation=None) -> bytes:
    """``modelDescription.xml`` of the native FMU, as UTF-8 bytes.

    Parameters
    ----------
    name : str
        Model name and modelIdentifier.
    interface : Interface
        Its table.
    guid : str
        From :func:`guid_for`.
    source_files : sequence of str
        The C files under ``sources/`` a host compiles (``<SourceFiles>``).
    cosimulation : mapping, optional
        ``<CoSimulation>`` attributes that differ from :data:`COSIMULATION` (the
        WrappedPlant takes the wrapped FMU's step-size flag).

    Returns
    -------
    bytes
    """
    root = Element("fmiModelDescription", {
        "fmiVersion": "2.0", "modelName": name, "guid": guid,
        "description": interface.description,
        "generationTool": "idob-fuzzy-cosim components/native",
        "variableNamingConvention": "structured",
        "author": "IDOB-FUZZY co-simulation project", "license": "MIT", "version": "0.1.0"})
    cosim = SubElement(root, "CoSimulation",
                       {**cosimulation_attributes(name, 2), **(cosimulation or {})})
    files = SubElement(cosim, "SourceFiles")
    for file_name in source_files:
        SubElement(files, "File", name=file_name)
    categories = SubElement(root, "LogCategories")
    for category, text in LOG_CATEGORIES:
        SubElement(categories, "Category", name=category, description=text)
    variables = SubElement(root, "ModelVariables")
    vr = 0
    for port in interface.inputs:
        v = SubElement(variables, "ScalarVariable", name=port.name, valueReference=str(vr),
                       description=port.description, causality="input",
                       variability="continuous")
        SubElement(v, "Real", start="0.0")
        vr += 1
    for port in interface.outputs:
        v = SubElement(variables, "ScalarVariable", name=port.name, valueReference=str(vr),
                       description=port.description, causality="output",
                       variability="continuous", initial="calculated")
        SubElement(v, "Real")
        vr += 1
    for p in interface.parameters:
        v = SubElement(variables, "ScalarVariable", name=p.name, valueReference=str(vr),
                       description=p.description, causality="parameter",
                       variability="tunable" if p.tunable else "fixed", initial="exact")
        SubElement(v, _TYPE[p.kind], start=_start(p))
        vr += 1
    structure = SubElement(root, "ModelStructure")
    outputs = SubElement(structure, "Outputs")
    for k in range(len(interface.outputs)):
        SubElement(outputs, "Unknown", index=str(len(interface.inputs) + k + 1))
    add_model_structure(root, interface)
    return _xml(root)


def _xml(root: Element) -> bytes:
    indent(root)
    return b'<?xml version="1.0" encoding="UTF-8"?>\n' + tostring(root, encoding="utf-8") + b"\n"


def model_description_fmi3(name: str, interface: Interface, token: str) -> bytes:
    """``modelDescription.xml`` of the FMI 3.0 edition, as UTF-8 bytes.

    The FMI 2 description of the same table (:func:`model_description`), element
    by element in FMI 3's words: ``instantiationToken`` for ``guid``, the
    capability flags of :data:`COSIMULATION`, one ``<Float64>``, ``<Int32>`` or
    ``<Boolean>`` element per variable with the same name, value reference,
    causality, variability, initial, start and bounds, the independent variable
    ``time`` after them (the next value reference; fmi3_layer.c), and the ``<Output>`` and
    ``<InitialUnknown>`` dependencies as value references instead of indices. The
    sources are listed in ``sources/buildDescription.xml`` (:func:`build_description`).
    Coefficient vectors (DESIGN 13) would be ``Float64`` elements with a
    ``<Dimension>`` child.

    Parameters
    ----------
    name : str
        Model name and modelIdentifier.
    interface : Interface
        Its table.
    token : str
        The instantiationToken (:func:`guid_for` of the FMI 3 sources).

    Returns
    -------
    bytes
    """
    from xml.etree.ElementTree import fromstring
    fmi2 = fromstring(model_description(name, interface, token, ()))
    root = Element("fmiModelDescription", {
        "fmiVersion": "3.0", "modelName": name, "instantiationToken": token,
        **{k: v for k, v in fmi2.attrib.items() if k not in ("fmiVersion", "modelName", "guid")}})
    SubElement(root, "CoSimulation", cosimulation_attributes(name, 3))
    root.append(fmi2.find("LogCategories"))
    variables = SubElement(root, "ModelVariables")
    vr_of_index = {}
    for index, scalar in enumerate(fmi2.find("ModelVariables"), start=1):
        (kind,) = list(scalar)
        vr_of_index[str(index)] = scalar.get("valueReference")
        SubElement(variables, _FMI3_TYPE[kind.tag], {**scalar.attrib, **kind.attrib})
    SubElement(variables, "Float64", name="time", valueReference=str(len(vr_of_index)),
               causality="independent", variability="continuous",
               description="Simulation time (read only)")
    structure = SubElement(root, "ModelStructure")
    old = fmi2.find("ModelStructure")
    for group, tag in (("Outputs", "Output"), ("InitialUnknowns", "InitialUnknown")):
        for unknown in old.find(group):
            attributes = {"valueReference": vr_of_index[unknown.get("index")]}
            if unknown.get("dependencies") is not None:
                attributes["dependencies"] = " ".join(
                    vr_of_index[k] for k in unknown.get("dependencies").split())
            if unknown.get("dependenciesKind") is not None:
                attributes["dependenciesKind"] = unknown.get("dependenciesKind")
            SubElement(structure, tag, attributes)
    return _xml(root)


def build_description(name: str, source_files) -> bytes:
    """``sources/buildDescription.xml`` (FMI 3.0) of a native FMU, as UTF-8 bytes.

    One build configuration: the C99 files ``source_files``, compiled with the
    folder ``sources/`` itself on the include path (every header is there), and
    linked with the C math library.
    """
    root = Element("fmiBuildDescription", fmiVersion="3.0")
    configuration = SubElement(root, "BuildConfiguration", modelIdentifier=name)
    files = SubElement(configuration, "SourceFileSet", language="C99")
    for file_name in source_files:
        SubElement(files, "SourceFile", name=file_name)
    SubElement(files, "IncludeDirectory", name=".")
    SubElement(configuration, "Library", name="m")
    return _xml(root)
