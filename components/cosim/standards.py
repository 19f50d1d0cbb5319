"""What a host loop needs to know of the FMI standard of an FMU: 2.0 or 3.0.

:func:`fmi_version` reads it from the modelDescription (FMI 1.0 is refused);
:class:`Api` names the functions of that standard that the session and the
master call, so that neither spells an FMI 2 name where an FMI 3 FMU is run.
The engines that read only FMI 1 and 2 (libcosim) refuse an FMI 3 system or FMU
found by :func:`fmi3_members`. Standard library only (the modelDescription is FMPy's).
"""

from __future__ import annotations

import zipfile
from pathlib import Path

__all__ = ["Api", "fmi_version", "fmi3_members"]


class Api:
    """The names of one standard's functions that a host loop calls.

    Parameters
    ----------
    version : int
        2 or 3.
    """

    def __init__(self, version: int):
        if version not in (2, 3):
            raise ValueError(f"FMI version must be 2 or 3, got {version!r}")
        self.version = version
        two = version == 2
        self.instantiate = "fmi2Instantiate" if two else "fmi3InstantiateCoSimulation"
        self.setup = "fmi2SetupExperiment" if two else "fmi3EnterInitializationMode"
        self.enter = f"fmi{version}EnterInitializationMode"
        self.exit = f"fmi{version}ExitInitializationMode"
        self.get_real = "fmi2GetReal" if two else "fmi3GetFloat64"
        self.set_real = "fmi2SetReal" if two else "fmi3SetFloat64"
        self.do_step = f"fmi{version}DoStep"
        self.terminate = f"fmi{version}Terminate"
        #: the type of a real-valued variable in FMPy's modelDescription
        self.real = "Real" if two else "Float64"


def fmi_version(model_description) -> int:
    """2 or 3: the major FMI version of an FMPy ``ModelDescription``.

    Raises
    ------
    ValueError
        For a version other than 2.0 and 3.0.
    """
    version = str(model_description.fmiVersion)
    if version.startswith(("2.", "3.")):
        return int(version[0])
    raise ValueError(f"FMI {version} is not supported: the FMUs must be FMI 2.0 or 3.0")


def fmi3_members(archive) -> list[str]:
    """The FMUs of FMI 3.0 in an ``.fmu`` file (itself) or an ``.ssp`` archive (its FMUs).

    Read from each FMU's ``modelDescription.xml`` (its ``fmiVersion`` attribute)
    without extracting anything.
    """
    import io
    from xml.etree import ElementTree

    def is_fmi3(fmu: zipfile.ZipFile) -> bool:
        root = ElementTree.fromstring(fmu.read("modelDescription.xml"))
        return str(root.get("fmiVersion", "")).startswith("3.")

    archive = Path(archive)
    with zipfile.ZipFile(archive) as outer:
        if "modelDescription.xml" in outer.namelist():
            return [archive.name] if is_fmi3(outer) else []
        found = []
        for member in outer.namelist():
            if member.lower().endswith(".fmu"):
                with zipfile.ZipFile(io.BytesIO(outer.read(member))) as fmu:
                    if is_fmi3(fmu):
                        found.append(Path(member).name)
        return found
