"""A system of FMU instances: which FMU each instance is, how they connect, parameters.

:func:`loop_system` gives the closed loop of DESIGN section 1 on the FMUs
built by ``build_fmus.py``; the same description is written to SSP by
:mod:`components.cosim.ssp` and run by :mod:`components.cosim.master`.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path
from typing import Mapping

from ..system import FUZZY_LOOP, Topology

__all__ = ["System", "loop_system", "FMU_SETS", "fmu_folder"]

#: FMU sets: the pythonfmu FMUs in ``fmus/``, the C ones in ``fmus/native/``
FMU_SETS = ("python", "native")


def fmu_folder(fmus: Path, fmu_set: str = "python") -> Path:
    """The folder of ``fmu_set`` (one of :data:`FMU_SETS`) under the FMU folder ``fmus``."""
    if fmu_set not in FMU_SETS:
        raise ValueError(f"fmu_set must be one of {FMU_SETS}, got {fmu_set!r}")
    return Path(fmus) / "native" if fmu_set == "native" else Path(fmus)


@dataclass
class System:
    """FMU instances, their connections and their parameter values.

    Attributes
    ----------
    components : dict
        instance name -> path of its FMU, in a valid evaluation order.
    connections : list of (str, str)
        ``("source.output", "target.input")``.
    parameters : dict
        instance name -> {parameter name: value}.
    """

    components: dict[str, Path]
    connections: list[tuple[str, str]]
    parameters: dict[str, dict] = field(default_factory=dict)

    def __post_init__(self):
        self.components = {name: Path(path) for name, path in self.components.items()}
        self.connections = [tuple(c) for c in self.connections]
        unknown = set(self.parameters) - set(self.components)
        if unknown:
            raise ValueError(f"parameters for unknown instances {sorted(unknown)}")
        for source, target in self.connections:
            for end in (source, target):
                instance = end.split(".", 1)[0]
                if "." not in end or instance not in self.components:
                    raise ValueError(f"connection {source} -> {target}: {end!r} is not "
                                     f"'instance.variable' of a known instance")


def loop_system(fmu_dir: Path, parameters: Mapping[str, Mapping] | None = None,
                topology: Topology = FUZZY_LOOP) -> System:
    """The closed loop ``topology`` (the six-instance IDOB-FUZZY loop by default) on the
    FMUs ``<fmu_dir>/<type>.fmu``.

    Raises
    ------
    FileNotFoundError
        Naming every FMU that is missing from ``fmu_dir``.
    """
    fmu_dir = Path(fmu_dir)
    components = {name: Path(topology.fmus[name]) if name in topology.fmus
                  else fmu_dir / f"{kind}.fmu" for name, kind in topology.instances.items()}
    missing = sorted({str(p) for p in components.values() if not p.is_file()})
    if missing:
        raise FileNotFoundError(f"FMUs not found: {missing} (run python build_fmus.py)")
    return System(components, list(topology.connections),
                  {name: dict(values) for name, values in (parameters or {}).items()})
