"""The studies on a plant FMU from elsewhere: the options and the cases around it (issue 17).

``--plant-fmu PLANT.fmu [--fmu-names U1 U2 Y1 Y2]`` on a scenario script, the alpha
sweep and the Monte Carlo study closes every case's loop around that FMU
(:func:`components.system.foreign_plant_loop`: our WrappedPlant FMU holds it and adds
the disturbances and the noise as our plant does). The FMU is the plant of every case:
a case's own plant settings (the paper's real plant, or the nominal one where a
scenario asks for no mismatch) do not apply to it and are dropped, and each case's label
says which FMU it ran on. The results go to ``<out>/<the FMU's name>/``, and each study's
``metrics.json`` records the FMU and its names (``plant_fmu``, ``fmu_names``). The
reference simulator knows only our blocks: a scenario with ``--engine reference`` refuses
``--plant-fmu``. Standard library only here.
"""

from __future__ import annotations

from dataclasses import replace
from pathlib import Path

from components.runtime.ports import ROLES

from .runner import Case

__all__ = ["ROLES", "add_plant_fmu_options", "plant_fmu_out", "around_plant_fmu"]


def add_plant_fmu_options(parser) -> None:
    """``--plant-fmu`` and ``--fmu-names`` on a study's parser."""
    parser.add_argument("--plant-fmu", type=Path, metavar="PLANT.fmu",
                        help="close the loops around this plant FMU (results under "
                             "<out>/<its name>/)")
    parser.add_argument("--fmu-names", nargs=4, metavar=("U1", "U2", "Y1", "Y2"),
                        help="the plant FMU's variables for u1 u2 y1 y2 (default those names)")


def plant_fmu_out(parser, args) -> Path:
    """The results folder of ``args`` (``<out>/<FMU name>`` with ``--plant-fmu``), checked.

    A ``--fmu-names`` without ``--plant-fmu``, or a plant FMU that does not exist, ends the
    command through ``parser.error``. ``args.fmu_names`` gets its default (:data:`ROLES`).
    """
    if args.fmu_names is not None and args.plant_fmu is None:
        parser.error("--fmu-names belongs to --plant-fmu")
    args.fmu_names = tuple(args.fmu_names or ROLES)
    if args.plant_fmu is None:
        return args.out
    if not args.plant_fmu.is_file():
        parser.error(f"--plant-fmu {args.plant_fmu}: no such file")
    return args.out / args.plant_fmu.stem


def around_plant_fmu(cases, plant_fmu, names=ROLES) -> list[Case]:
    """``cases`` with each loop closed around ``plant_fmu`` (one topology per base loop).

    Parameters
    ----------
    cases : sequence of Case
    plant_fmu : path
        The plant FMU (the rules: :mod:`components.native.wrapper`).
    names : (str, str, str, str)
        Its variables for u1 u2 y1 y2.

    Returns
    -------
    list of Case
        The same keys; the label ends with ``around <FMU name>``; the parameters give the
        plant instance none.

    Raises
    ------
    ValueError, FileNotFoundError
        From :func:`components.native.wrapper.wrapped_plant_fmu`, naming the rule.
    """
    from components.system import foreign_plant_loop
    stem = Path(plant_fmu).stem
    loops = {}                                  # one topology per base loop
    for case in cases:
        if case.topology.name not in loops:
            loops[case.topology.name] = foreign_plant_loop(case.topology, plant_fmu, names)
    return [replace(case, label=f"{case.label} around {stem}",
                    parameters={**case.parameters, "plant": {}},
                    topology=loops[case.topology.name]) for case in cases]
