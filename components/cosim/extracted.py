"""FMU files extracted for a run: into the run's own folder, or once per process and reused.

A master extracts what a host reads of an FMU (its modelDescription, this
platform's binaries, its resources) and parses the modelDescription. A study
runs many short simulations of the same FMUs in one worker process, so
:class:`SharedExtractions` keeps each FMU file extracted once per process
(keyed by its path, size and modification time: a rebuilt FMU is extracted
again), in a temporary folder removed when the process exits, and keeps its
library loaded: FMPy's ``FMU2Slave`` objects (each a loaded library with its
FMI functions bound, which costs FMPy about 6 ms) go back to a pool when their
instance is freed, and the next run's instance comes from one of them. The
instances of every run are still fresh (``fmi2Instantiate``), so no number
depends on the reuse.
"""

from __future__ import annotations

import atexit
import os
from pathlib import Path

from fmpy import extract, read_model_description
from fmpy import platform as fmpy_platform
from fmpy import platform_tuple as fmpy_platform_tuple

from ..tempdirs import make_temp, remove_folder

__all__ = ["needed_to_run", "model_description", "extract_fmu", "SHARED"]

#: prefix of the process-wide extraction folder in the system temp folder
SHARED_PREFIX = "idobfuzzy_fmus_"
#: how many parsed modelDescriptions :func:`model_description` keeps (the oldest go first)
DESCRIPTIONS_KEPT = 64
_descriptions: dict[tuple, object] = {}


def file_version(path: Path) -> tuple[str, int, int]:
    """``(resolved path, size, modification time)``: what tells a rebuilt FMU file apart."""
    path = Path(path).resolve()
    stat = path.stat()
    return str(path), stat.st_size, stat.st_mtime_ns


def model_description(path: Path):
    """FMPy's ``ModelDescription`` of the FMU file ``path``, parsed once per file version.

    A scenario's runs and their SSP archives read the same few FMUs again and
    again (eight parses of about 10 ms per case); the parse is kept by the
    file's resolved path, size and modification time, so a rebuilt FMU is read
    again. The object is shared: treat it as read-only.
    """
    key = file_version(path)
    if key not in _descriptions:
        while len(_descriptions) >= DESCRIPTIONS_KEPT:
            del _descriptions[next(iter(_descriptions))]
        _descriptions[key] = read_model_description(key[0])
    return _descriptions[key]


def needed_to_run(member: str) -> bool:
    """What a host reads of an FMU: the modelDescription, this platform's binaries (FMI 2's
    folder or FMI 3's platform tuple), resources."""
    return member == "modelDescription.xml" or member.startswith(
        (f"binaries/{fmpy_platform}/", f"binaries/{fmpy_platform_tuple}/", "resources/"))


def extract_fmu(path: Path, folder: Path) -> tuple[str, object]:
    """``(unzipdir, modelDescription)`` of the FMU ``path`` extracted into ``folder``.

    Raises
    ------
    ValueError
        If it is not a co-simulation FMU.
    """
    md = model_description(path)
    if md.coSimulation is None:
        raise ValueError(f"{Path(path).name} is not a co-simulation FMU")
    return extract(str(path), unzipdir=str(folder), include=needed_to_run), md


class SharedExtractions:
    """The FMUs this process has extracted, each once, for every later run to reuse."""

    def __init__(self):
        self._folder: Path | None = None
        self._done: dict[tuple, tuple[str, object]] = {}
        self._slaves: dict[tuple, list] = {}     # (unzipdir, guid) -> idle FMU2Slave objects
        self._pid = os.getpid()

    def get(self, path: Path) -> tuple[str, object]:
        """``(unzipdir, modelDescription)`` of ``path``, extracted on first use."""
        key = file_version(path)
        path = Path(key[0])
        if self._pid != os.getpid():          # a forked child: its own folder
            self.__init__()
        if key not in self._done:
            if self._folder is None:
                self._folder = make_temp(SHARED_PREFIX)
                atexit.register(self.close)
            self._done[key] = extract_fmu(path, self._folder / f"fmu{len(self._done)}")
        return self._done[key]

    def slave(self, unzipdir: str, model_description, name: str):
        """An FMPy ``FMU2Slave`` of the extracted FMU ``unzipdir``, without an instance:
        an idle one of this process, renamed ``name``, or a new one."""
        from fmpy.fmi2 import FMU2Slave
        if self._pid != os.getpid():
            self.__init__()
        idle = self._slaves.get((unzipdir, model_description.guid))
        if idle:
            fmu = idle.pop()
            fmu.instanceName = name
            return fmu
        return FMU2Slave(guid=model_description.guid, unzipDirectory=unzipdir,
                         modelIdentifier=model_description.coSimulation.modelIdentifier,
                         instanceName=name)

    def give_back(self, fmu) -> None:
        """Keep ``fmu``, whose instance has been freed, loaded for :meth:`slave`."""
        if self._pid == os.getpid():
            fmu.component = None
            self._slaves.setdefault((fmu.unzipDirectory, fmu.guid), []).append(fmu)

    def close(self) -> None:
        """Remove the folder (at exit: its libraries are never unloaded before)."""
        if self._folder is not None and self._pid == os.getpid():
            remove_folder(self._folder)
        self._folder, self._done, self._slaves = None, {}, {}


#: the one cache of the process
SHARED = SharedExtractions()
