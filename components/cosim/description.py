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

__all__ = ["System", "loop_system", "set_fallback"]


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
                topology: Topology = FUZZY_LOOP, fallback_dir: Path | None = None) -> System:
    """The closed loop ``topology`` (the six-instance IDOB-FUZZY loop by default) on the
    FMUs ``<fmu_dir>/<type>.fmu``.

    A type with no FMU in ``fmu_dir`` comes from ``fallback_dir`` when one is given
    (:func:`set_fallback`: the native set has no MpcPrefilter, so its IDOB-MPC runs take
    the Python one; the system, and so the ``.ssp``, names the file used).

    Raises
    ------
    FileNotFoundError
        Naming every FMU that is in neither folder.
    """
    fmu_dir = Path(fmu_dir)

    def path(kind):
        own = fmu_dir / f"{kind}.fmu"
        if own.is_file() or fallback_dir is None:
            return own
        return Path(fallback_dir) / f"{kind}.fmu"
    components = {name: path(kind) for name, kind in topology.instances.items()}
    missing = sorted({str(p) for p in components.values() if not p.is_file()})
    if missing:
        raise FileNotFoundError(f"FMUs not found: {missing} (run python build_fmus.py)")
    return System(components, list(topology.connections),
                  {name: dict(values) for name, values in (parameters or {}).items()})


def set_fallback(fmu_dir: Path) -> Path | None:
    """Where a model missing from the FMU set ``fmu_dir`` comes from.

    The native set (``fmus/native``) falls back to the Python set beside it
    (``fmus``) for the models it has no C build of (MpcPrefilter); the Python
    set falls back to nothing.
    """
    fmu_dir = Path(fmu_dir)
    return fmu_dir.parent if fmu_dir.name == "native" else None
