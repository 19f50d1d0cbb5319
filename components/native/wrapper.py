"""The WrappedPlant FMU: a plant FMU from another tool inside our plant's ports (issue 17).

:func:`wrapped_plant_fmu` checks the plant FMU against what the loop needs, then builds
one native FMU (``wrapper.c``; the interface :mod:`components.runtime.ports`) that holds
it under ``resources/plant/``: inputs ``u1 u2 d_in1 d_in2 d_out1 d_out2 n1 n2``, outputs
``y1 y2 y1_meas y2_meas``, the GrindingCircuit's names and dependencies. The build is
kept in ``build/wrapped/<hash>/`` (a hash of the plant FMU's bytes, the names and our
sources) and reused. What the plant FMU must be:

- a readable FMI 2.0 co-simulation FMU with a ``linux64`` binary (the wrapper runs where
  it is built), a C identifier as its modelIdentifier and a GUID without quotes or
  backslashes;
- ``canGetAndSetFMUstate`` and ``canSerializeFMUstate`` (a refused step is put back, and
  the runner's states hold the plant's), several instances per process and no execution
  tool (a restored state instantiates it again beside the running one);
- the four named variables Reals of the right causality, and ``y1``, ``y2`` not
  depending on ``u1``, ``u2`` at the same instant, in ``<Outputs>`` and
  ``<InitialUnknowns>`` (declared ``dependencies`` without them: FMI 2.0 reads a missing
  entry or ``dependencies`` as "on every input").

If the plant FMU fails fatally, or refuses a step and then cannot put its state back,
the wrapper refuses every later call, saying why (only freeing the instance is left).
The plant FMU's own log messages are not passed on to the host; the last warning or
error of a refused call is part of the wrapper's message.

The wrapper takes the plant FMU's ``canHandleVariableCommunicationStepSize``. Standard
library and FMPy (to read the modelDescription).
"""

from __future__ import annotations

import hashlib
import re
import tempfile
import zipfile
from pathlib import Path

from ..runtime.ports import ROLES
from .build import WRAPPER, _write_fmu, checked, stage_sources
from .generate import model_description
from .toolchain import CACHE, compile_target

__all__ = ["wrapped_plant_fmu", "WRAPPED_FOLDER", "ROLES"]

#: where the wrappers are built
WRAPPED_FOLDER = Path(__file__).resolve().parents[2] / "build" / "wrapped"
_NAME = "WrappedPlant"


def _read(plant_fmu: Path):
    """The plant FMU's model description and member names; ``ValueError`` names the FMU."""
    from fmpy import read_model_description
    try:
        with zipfile.ZipFile(plant_fmu) as archive:
            members = set(archive.namelist())
        return read_model_description(str(plant_fmu)), members
    except Exception as error:      # noqa: BLE001 - a bad zip or XML: one message
        raise ValueError(f"{plant_fmu.name}: not a readable FMU ({type(error).__name__}: "
                         f"{error})") from None


def _checked(plant_fmu: Path, names) -> tuple:
    """``(model description, value references of u1 u2 y1 y2)``; ``ValueError`` says why not."""
    if len(names) != 4 or len(set(names)) != 4:
        raise ValueError(f"names must be four different variables for u1 u2 y1 y2, got {names!r}")
    md, members = _read(plant_fmu)
    where = plant_fmu.name
    if md.fmiVersion != "2.0" or md.coSimulation is None:
        raise ValueError(f"{where}: the loop takes an FMI 2.0 co-simulation plant FMU, this is "
                         f"FMI {md.fmiVersion} without co-simulation" if md.coSimulation is None
                         else f"{where}: the loop takes FMI 2.0, this is FMI {md.fmiVersion}")
    cs = md.coSimulation
    if not (cs.canGetAndSetFMUstate and cs.canSerializeFMUstate):
        raise ValueError(f"{where}: the plant FMU must get, set and serialize its state "
                         f"(canGetAndSetFMUstate, canSerializeFMUstate): the loop puts a "
                         f"refused step back and keeps the plant's state in its own")
    if cs.canBeInstantiatedOnlyOncePerProcess or cs.needsExecutionTool:
        raise ValueError(f"{where}: the plant FMU must allow several instances in a process "
                         f"and need no execution tool (restoring a state instantiates it "
                         f"again beside the running one)")
    if not re.fullmatch(r"[A-Za-z_][A-Za-z0-9_]*", cs.modelIdentifier) or \
            not re.fullmatch(r"[ -!#-\[\]-~]+", md.guid or ""):
        raise ValueError(f"{where}: its modelIdentifier {cs.modelIdentifier!r} must be a C "
                         f"identifier and its guid {md.guid!r} printable ASCII without a quote "
                         f"or a backslash")
    if f"binaries/linux64/{cs.modelIdentifier}.so" not in members:
        raise ValueError(f"{where}: no binaries/linux64/{cs.modelIdentifier}.so (the "
                         f"wrapper runs the plant FMU on this platform)")
    variables = {v.name: v for v in md.modelVariables}
    for name, role, wanted in zip(names, ROLES, ("input", "input", "output", "output")):
        variable = variables.get(name)
        if variable is None or variable.causality != wanted or variable.type != "Real":
            found = ("no variable of it" if variable is None else
                     f"its {variable.type} {variable.causality}")
            raise ValueError(f"{where}: {name!r} (for {role}) must be a Real {wanted} of the "
                             f"plant FMU; it is {found}")
    _check_no_feedthrough(where, md, {variables[n] for n in names[:2]}, names[2:])
    return md, [variables[n].valueReference for n in names]


def _check_no_feedthrough(where: str, md, inputs: set, outputs) -> None:
    """y1 and y2 declared (``<Outputs>``, ``<InitialUnknowns>``) without dependence on u."""
    for kind, unknowns in (("Outputs", md.outputs), ("InitialUnknowns", md.initialUnknowns)):
        declared = {u.variable.name: u for u in unknowns}
        for name in outputs:
            unknown = declared.get(name)
            if unknown is None and kind == "InitialUnknowns":
                continue             # an output with initial="exact" (FMI 2.0 lists none)
            if unknown is None or unknown.dependencies is None:
                raise ValueError(f"{where}: {name} declares no dependencies in "
                                 f"<ModelStructure><{kind}>, which FMI 2.0 reads as depending "
                                 f"on every input at the same instant; the loop needs a plant "
                                 f"without feedthrough from u")
            through = sorted(v.name for v in inputs & set(unknown.dependencies))
            if through:
                raise ValueError(f"{where}: {name} depends on {through} at the same instant "
                                 f"(<{kind}>); the loop needs a plant without feedthrough "
                                 f"from u")


def _wrapped_header(md, references, digest: str) -> str:
    u1, u2, y1, y2 = references
    return "\n".join([
        "/* wrapped.h of the WrappedPlant FMU: generated by components/native/wrapper.py */",
        "#ifndef WRAPPED_H", "#define WRAPPED_H",
        f'#define WRAPPED_IDENTIFIER "{md.coSimulation.modelIdentifier}"',
        f'#define WRAPPED_GUID "{md.guid}"',
        f'#define WRAPPED_SHA256 "{digest}" /* of the plant FMU: part of the GUID */',
        '#define WRAPPED_FOLDER "plant"',
        f"#define WRAPPED_U {{{u1}u, {u2}u}}", f"#define WRAPPED_Y {{{y1}u, {y2}u}}",
        "#endif", ""])


def wrapped_plant_fmu(plant_fmu, names=ROLES, folder: Path = WRAPPED_FOLDER,
                      cache: Path | None = CACHE) -> Path:
    """The WrappedPlant FMU around ``plant_fmu`` (built once, then reused).

    Parameters
    ----------
    plant_fmu : path
        The plant FMU (see the module docstring for what it must be).
    names : (str, str, str, str)
        Its variables for u1, u2 (inputs) and y1, y2 (outputs).
    folder : Path
        Where the builds go: ``<folder>/<hash>/<plant FMU's name>_wrapped.fmu`` (so an
        ``.ssp`` that holds it names the plant FMU); builders that race each
        write their own temporary file and rename the same bytes into place.
    cache : Path or None
        The compiler cache.

    Returns
    -------
    Path

    Raises
    ------
    FileNotFoundError
        If ``plant_fmu`` is missing.
    ValueError
        Naming the FMU and the rule it breaks.
    """
    plant_fmu = Path(plant_fmu).resolve()
    if not plant_fmu.exists():
        raise FileNotFoundError(f"the plant FMU {plant_fmu} does not exist")
    if not plant_fmu.is_file():
        raise ValueError(f"the plant FMU {plant_fmu} is not a file (give the .fmu archive)")
    names = tuple(names)
    md, references = _checked(plant_fmu, names)
    header = _wrapped_header(md, references,
                             hashlib.sha256(plant_fmu.read_bytes()).hexdigest()).encode()
    with tempfile.TemporaryDirectory(prefix="wrapped_") as tmp:
        sources = Path(tmp) / "sources"
        c_files, guid = stage_sources(_NAME, sources, WRAPPER, extra={"wrapped.h": header})
        digest = hashlib.sha256(guid.encode()).hexdigest()[:16]
        final = Path(folder) / digest / f"{plant_fmu.stem}_wrapped.fmu"
        if final.is_file():
            return final
        binary = compile_target("linux64", _NAME, sources, c_files, cache)
        from .build import _interface
        step = md.coSimulation.canHandleVariableCommunicationStepSize
        members = {"modelDescription.xml": model_description(
            _NAME, _interface(_NAME), guid, c_files,
            {"canHandleVariableCommunicationStepSize": str(bool(step)).lower()})}
        members.update({f"sources/{p.name}": p.read_bytes() for p in sorted(sources.iterdir())})
        members[f"binaries/linux64/{_NAME}.so"] = binary
        with zipfile.ZipFile(plant_fmu) as archive:
            members.update({f"resources/plant/{info.filename}": archive.read(info)
                            for info in archive.infolist() if not info.is_dir()})
    final.parent.mkdir(parents=True, exist_ok=True)
    return checked([_write_fmu(final, members)], validate=True, verbose=False, what="")[0]
