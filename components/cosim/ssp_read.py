"""Reading an SSP archive safely: the system and experiment it describes.

An archive may come from anywhere, so :func:`read_ssp` trusts nothing in it:

- every member name and every component ``source`` must stay inside the
  archive (no absolute path, no ``..``), and a source must be a member;
- members are extracted with a cap on their total size (200 MB by default),
  never as symlinks and never through a symlink already in the folder;
- every parameter binding must have the type of the FMU's variable
  (``ssv:Boolean`` for the Real ``alpha`` is refused);
- every error is a ``ValueError`` that names the element: component,
  connector, parameter and the offending value.

Both forms of our archives read the same: one ParameterSet name for the
whole system (DESIGN 8) and the older one set per instance.
"""

from __future__ import annotations

import os
import posixpath
import stat
import zipfile
from pathlib import Path
from xml.etree import ElementTree as ET

from fmpy import read_model_description

from .description import System
from .ssp import NS, SSD_NAME, Experiment

__all__ = ["MAX_TOTAL_BYTES", "read_ssp"]

#: default cap on the extracted size of an archive
MAX_TOTAL_BYTES = 200 * 1024 * 1024

_BINDINGS = ("ssd:ParameterBindings/ssd:ParameterBinding/ssd:ParameterValues/"
             "ssv:ParameterSet/ssv:Parameters/ssv:Parameter")


def _safe_member(name: str, where: str) -> str:
    normal = posixpath.normpath(name)
    if name.startswith(("/", "\\")) or ":" in name.split("/")[0] or normal == ".." \
            or normal.startswith("../") or "\\" in name:
        raise ValueError(f"{where} {name!r} points outside the archive")
    return normal


def _extract(archive: zipfile.ZipFile, path, directory: Path, max_bytes: int) -> None:
    infos = archive.infolist()
    total = sum(info.file_size for info in infos)
    if total > max_bytes:
        raise ValueError(f"{path}: the members unpack to {total} bytes, more than the cap "
                         f"of {max_bytes} (read_ssp(max_bytes=...))")
    directory.mkdir(parents=True, exist_ok=True)
    for info in infos:
        name = _safe_member(info.filename, f"{path}: member")
        if stat.S_ISLNK(info.external_attr >> 16):
            raise ValueError(f"{path}: member {info.filename!r} is a symlink")
        target = directory
        parts = name.split("/")
        for part in parts[:-1]:
            target = target / part
            if target.is_symlink():
                raise ValueError(f"{path}: {target} is a symlink; refusing to write through it")
            target.mkdir(exist_ok=True)
        target = target / parts[-1]
        if info.is_dir():
            if target.is_symlink():
                raise ValueError(f"{path}: {target} is a symlink; refusing to write through it")
            target.mkdir(exist_ok=True)
            continue
        flags = os.O_WRONLY | os.O_CREAT | os.O_TRUNC | getattr(os, "O_NOFOLLOW", 0)
        try:
            fd = os.open(target, flags, 0o644)
        except OSError as error:
            raise ValueError(f"{path}: cannot write member {info.filename!r} to {target} "
                             f"({error.strerror}; a symlink there is not followed)") from None
        written = 0
        with os.fdopen(fd, "wb") as out, archive.open(info) as source:
            while chunk := source.read(1 << 20):
                written += len(chunk)
                if written > info.file_size:
                    raise ValueError(f"{path}: member {info.filename!r} is larger than "
                                     f"its header says")
                out.write(chunk)


def _typed_value(kind: str, text, where: str):
    if text is None:
        raise ValueError(f"{where}: the ssv:{kind} element has no value attribute")
    try:
        if kind == "Boolean":
            if text not in ("true", "false", "1", "0"):
                raise ValueError
            return text in ("true", "1")
        if kind == "Integer":
            return int(text)
        if kind == "Real":
            return float(text)
    except ValueError:
        raise ValueError(f"{where}: {text!r} is not an ssv:{kind} literal") from None
    raise ValueError(f"{where}: unsupported type ssv:{kind}")


def _component(element, directory: Path, path, descriptions: dict) -> tuple[str, Path, dict]:
    instance = element.get("name")
    if not instance:
        raise ValueError(f"{path}: an ssd:Component has no name")
    source = element.get("source")
    if not source:
        raise ValueError(f"{path}: component {instance} has no source")
    source = _safe_member(source, f"{path}: component {instance}: source")
    fmu = directory / source
    if not fmu.is_file():
        raise ValueError(f"{path}: component {instance}: source {source!r} is not in the "
                         f"archive")
    if fmu not in descriptions:
        try:
            descriptions[fmu] = read_model_description(str(fmu))
        except Exception as error:  # noqa: BLE001 - FMPy raises many kinds
            raise ValueError(f"{path}: component {instance}: {source} is not a readable "
                             f"FMU ({error})") from None
    variables = {v.name: v for v in descriptions[fmu].modelVariables}
    for connector in element.findall("ssd:Connectors/ssd:Connector", NS):
        name = connector.get("name")
        if name not in variables:
            raise ValueError(f"{path}: component {instance}: connector {name!r} is not a "
                             f"variable of {source}")
    values = {}
    for parameter in element.findall(_BINDINGS, NS):
        name = parameter.get("name")
        where = f"{path}: component {instance}: parameter {name!r}"
        variable = variables.get(name)
        if variable is None or variable.causality != "parameter":
            raise ValueError(f"{where} is not a parameter of {source}")
        typed = list(parameter)
        if len(typed) != 1 or "}" not in typed[0].tag:
            raise ValueError(f"{where} needs exactly one typed value element")
        kind = typed[0].tag.split("}", 1)[1]
        if kind != variable.type:
            raise ValueError(f"{where} is a {variable.type}, but the binding is ssv:{kind} "
                             f"= {typed[0].get('value')!r}")
        values[name] = _typed_value(kind, typed[0].get("value"), where)
    return instance, fmu, values


def _number(text, where: str) -> float:
    try:
        return float(text)
    except (TypeError, ValueError):
        raise ValueError(f"{where} = {text!r} is not a number") from None


def _count(text: str, where: str) -> int:
    if not text.isdigit():
        raise ValueError(f"{where} = {text!r} is not a whole number >= 0")
    return int(text)


def read_ssp(path: Path, directory: Path,
             max_bytes: int = MAX_TOTAL_BYTES) -> tuple[System, Experiment]:
    """Read an SSP archive; its members are extracted into ``directory``.

    Parameters
    ----------
    path : Path
        The ``.ssp`` archive.
    directory : Path
        Where its FMUs go (created if missing).
    max_bytes : int
        Cap on the total extracted size.

    Returns
    -------
    (System, Experiment)

    Raises
    ------
    ValueError
        Naming the archive and the element, if the archive is malformed or
        unsafe (see the module docstring).
    """
    directory = Path(directory)
    try:
        archive = zipfile.ZipFile(path)
    except (OSError, zipfile.BadZipFile) as error:
        raise ValueError(f"{path} is not a readable SSP archive: {error}") from None
    with archive:
        if SSD_NAME not in archive.namelist():
            raise ValueError(f"{path} has no {SSD_NAME}")
        _extract(archive, path, directory, max_bytes)
    try:
        root = ET.parse(directory / SSD_NAME).getroot()
    except ET.ParseError as error:
        raise ValueError(f"{path}: {SSD_NAME} is not well-formed XML: {error}") from None
    system_element = root.find("ssd:System", NS)
    if system_element is None:
        raise ValueError(f"{path}: no ssd:System")
    components, parameters, descriptions = {}, {}, {}
    for element in system_element.findall("ssd:Elements/ssd:Component", NS):
        instance, fmu, values = _component(element, directory, path, descriptions)
        if instance in components:
            raise ValueError(f"{path}: two components are named {instance}")
        components[instance] = fmu
        if values:
            parameters[instance] = values
    connections = []
    for c in system_element.findall("ssd:Connections/ssd:Connection", NS):
        ends = [c.get(k) for k in ("startElement", "startConnector", "endElement",
                                   "endConnector")]
        if None in ends or ends[0] not in components or ends[2] not in components:
            raise ValueError(f"{path}: connection {ends} names an unknown component or "
                             f"misses a connector")
        connections.append((f"{ends[0]}.{ends[1]}", f"{ends[2]}.{ends[3]}"))
    experiment = Experiment()
    default = root.find("ssd:DefaultExperiment", NS)
    if default is not None:
        step = default.find("ssd:Annotations/ssc:Annotation/osp:Algorithm/"
                            "osp:FixedStepAlgorithm", NS)
        stop = default.get("stopTime")
        threads = None if step is None else step.get("numWorkerThreads")
        experiment = Experiment(
            _number(default.get("startTime", 0.0), f"{path}: DefaultExperiment startTime"),
            None if stop is None else _number(stop, f"{path}: DefaultExperiment stopTime"),
            None if step is None else _number(step.get("baseStepSize"),
                                              f"{path}: FixedStepAlgorithm baseStepSize"),
            None if threads is None else _count(threads,
                                                f"{path}: FixedStepAlgorithm numWorkerThreads"))
    try:
        return System(components, connections, parameters), experiment
    except ValueError as error:
        raise ValueError(f"{path}: {error}") from None
