"""The configured loops of a plant file: every instance's parameters at the recommended alphas,
as the table a user types into their own tool and as an ``.ssp`` archive per FMU set.

For each outer loop asked for (``fuzzy``: IDOB-FUZZY, ``mpc``: IDOB-MPC) the loop is the
topology of :mod:`components.system` with

- the Idobs designed on the file's nominal ``g11`` and ``g22`` at the alphas the design
  analysis recommends for that outer loop (:mod:`components.analysis.recommend`);
- the plant instance running the file's real plant (its nominal one without ``[real]``),
  and the Excitation making set-point steps of 0.1 on r1 at 0 s and on r2 at half the
  horizon (:func:`check_excitation`, the set-point scenario's test), so that a run of the
  archive checks the design against the plant;
- the MPC's model the nominal matrix (DESIGN 13), its other settings the paper's;
- the fuzzy gains: for the paper's plant :data:`~components.runtime.fuzzy_pi.DEFAULT_GAINS`
  (tuned on it); for any other plant only gains tuned on that plant, a JSON file of
  ``idobfuzzy tune --plant FILE --output gains.json`` (:func:`read_gains`: it must name
  the plant and its nominal model as the file has it now, have been tuned for the
  configured fuzzy block, span 1 and min-max inference, and hold finite gains with GE,
  GCE > 0 and each GU signed by its loop direction). Without one the fuzzy loop is not
  configured (:class:`ConfigureError` says how to get them): no other plant's gains are
  used.

Each loop is written as ``<plant>_idob_<outer>_parameters.csv`` (instance, FMU type,
parameter, value, description: the interface tables' own) and as
``<plant>_idob_<outer>_<set>.ssp`` for the FMU sets given (the FMUs inside; the
experiment's horizon and H = 0.1 s; libcosim steps it serially).
"""

from __future__ import annotations

import csv
import io
import json
import math
from pathlib import Path
from typing import Mapping

from .atomic import write_text
from .gains import checked_gains, loop_directions, recorded_model
from .plant_file import Plant
from .runtime.fuzzy_pi import DEFAULT_GAINS
from .runtime.plant import ELEMENTS, element_values
from .system import COMPONENTS, FUZZY_LOOP, MPC_LOOP, loop_parameters

__all__ = ["ConfigureError", "STOP_TIME", "FUZZY_SETTINGS", "check_excitation", "read_gains",
           "loop_settings", "fuzzy_gains_missing", "mpc_model_values", "parameter_rows",
           "read_parameter_table", "check_fmu_sets", "write_loop"]

_TOPOLOGIES = {"fuzzy": FUZZY_LOOP, "mpc": MPC_LOOP}
#: the horizon of the written archives in s (their H is 0.1 s)
STOP_TIME = 1500.0


class ConfigureError(ValueError):
    """A loop that cannot be configured for the plant, with the reason."""


def check_excitation(stop_time: float = STOP_TIME) -> dict[str, float]:
    """The Excitation of a configured loop.

    Parameters
    ----------
    stop_time : float
        The archive's horizon in s.

    Returns
    -------
    dict
        Steps of 0.1 on r1 at 0 and on r2 at ``stop_time / 2``.
    """
    return {"r1_step_amplitude": 0.1, "r1_step_time": 0.0,
            "r2_step_amplitude": 0.1, "r2_step_time": stop_time / 2}


#: the fuzzy block the configured loop runs (its defaults): what the gains must be tuned for
FUZZY_SETTINGS = {"output_span": 1, "inference": 0}


def read_gains(path, plant: Plant) -> dict[int, tuple[float, float, float]]:
    """The fuzzy gains of a ``tune_gains --plant`` result file, checked against ``plant``.

    Parameters
    ----------
    path : path
        The JSON file ``idobfuzzy tune --plant FILE --output`` wrote.
    plant : Plant
        The plant file the loop is configured for (its elements in either form).

    Returns
    -------
    dict
        Loop (1, 2) -> ``(GE, GCE, GU)``.

    Raises
    ------
    ConfigureError
        If the file cannot be read, is not such a result, names another plant or another
        nominal model, was tuned for another fuzzy block (:data:`FUZZY_SETTINGS`), holds
        a gain that is not finite, a GE or GCE that is not > 0, or a GU whose sign is not
        the loop direction of ``plant`` (the sign of its nominal ``g_ii(0)``).
    """
    nominal = plant.elements("nominal")
    try:
        data = json.loads(Path(path).read_text(encoding="utf-8"))
        older = [key for key in ("nominal", *FUZZY_SETTINGS) if key not in data]
        if "gains" in data and older:
            raise ConfigureError(f"{path}: written by an older idobfuzzy tune (no {older[0]!r}); "
                                 f"run idobfuzzy tune --plant {plant.path} --output again")
        gains = checked_gains({int(k): v for k, v in data["gains"].items()})
        tuned_on = dict(data["nominal"])
        settings = {key: data[key] for key in FUZZY_SETTINGS}
    except ConfigureError:
        raise
    except (OSError, ValueError, TypeError, KeyError, AttributeError) as error:
        raise ConfigureError(f"{path}: not a result of idobfuzzy tune --output "
                             f"({type(error).__name__}: {error})") from None
    if data.get("plant") != plant.name:
        raise ConfigureError(f"{path}: the gains were tuned on the plant "
                             f"{data.get('plant')!r}, not on {plant.name!r} ({plant.path})")
    recorded = recorded_model(nominal)
    for name in ELEMENTS:
        if tuned_on.get(name) != recorded[name]:
            raise ConfigureError(f"{path}: the gains were tuned on another nominal {name} "
                                 f"({tuned_on.get(name)}) than {plant.path} has now "
                                 f"({recorded[name]})")
    if settings != FUZZY_SETTINGS or any(type(v) is not int for v in settings.values()):
        raise ConfigureError(f"{path}: the gains were tuned for the fuzzy block with "
                             f"{settings}; the configured loop runs {FUZZY_SETTINGS}")
    directions = loop_directions(nominal)
    for loop, (ge, gce, gu) in gains.items():
        if not all(math.isfinite(g) for g in (ge, gce, gu)) or ge <= 0 or gce <= 0:
            raise ConfigureError(f"{path}: loop {loop} has GE = {ge}, GCE = {gce}, GU = {gu}; "
                                 "the gains must be finite and GE, GCE > 0")
        if not gu * directions[loop] > 0:
            raise ConfigureError(f"{path}: GU of loop {loop} is {gu}, but the loop direction "
                                 f"of {plant.name} is {directions[loop]:+g} (the sign of its "
                                 f"nominal g{loop}{loop}(0))")
    return gains


def loop_settings(plant: Plant, outer: str, alphas: Mapping[int, float], paper: bool,
                  gains: Mapping | None = None) -> dict[str, dict]:
    """Every instance's parameters of the ``outer`` loop on ``plant`` (module docstring).

    Parameters
    ----------
    plant : Plant
        Its elements in either form.
    outer : {"fuzzy", "mpc"}
    alphas : mapping
        Loop (1, 2) -> the Idob's alpha.
    paper : bool
        Whether ``plant`` is the paper's (then the fuzzy gains default to ``DEFAULT_GAINS``).
    gains : mapping, optional
        Fuzzy gains tuned on ``plant`` (:func:`read_gains`).

    Raises
    ------
    ConfigureError
        For the fuzzy loop of a plant other than the paper's without ``gains``.
    """
    nominal, real = plant.elements("nominal"), plant.elements("real")
    if outer == "fuzzy" and gains is None and not paper:
        raise ConfigureError(f"the IDOB-FUZZY loop of {plant.name} is not configured: "
                             + fuzzy_gains_missing(plant))
    return loop_parameters(alpha=(alphas[1], alphas[2]), nominal=nominal, plant_elements=real,
                           gains=gains if gains is not None else DEFAULT_GAINS,
                           excitation=check_excitation(), topology=_TOPOLOGIES[outer],
                           mpc_extra=mpc_model_values(nominal) if outer == "mpc" else None)


def fuzzy_gains_missing(plant: Plant) -> str:
    """Why a plant other than the paper's has no fuzzy loop without gains, and the remedy."""
    return (f"its fuzzy gains must be tuned on this plant (idobfuzzy tune --plant {plant.path} "
            "--output gains.json, then --gains gains.json); the paper's gains are not used "
            "for another plant")


def mpc_model_values(nominal: Mapping) -> dict[str, float]:
    """The MpcPrefilter's model parameters of a nominal matrix, each element in its own form
    (``g11_K ... g11_delay`` or ``g11_num[1..9] ...``; DESIGN 13: the MPC's model is the
    nominal plant)."""
    return {k: v for name in ELEMENTS for k, v in element_values(nominal[name], name,
                                                                 f"{name}_").items()}


def parameter_rows(settings: Mapping[str, Mapping], outer: str) -> list[tuple]:
    """The parameter table of a configured loop.

    Parameters
    ----------
    settings : mapping
        Instance -> {parameter: value} (:func:`loop_settings`).
    outer : {"fuzzy", "mpc"}

    Returns
    -------
    list of tuple
        ``(instance, FMU type, parameter, value, description)`` of every set parameter
        (Booleans written ``true`` and ``false``, as FMI writes them).
    """
    instances = _TOPOLOGIES[outer].instances
    return [(instance, instances[instance], name,
             str(value).lower() if isinstance(value, bool) else value,
             COMPONENTS[instances[instance]].parameter(name).description)
            for instance, values in settings.items() for name, value in values.items()]


def read_parameter_table(path) -> dict[str, dict]:
    """A parameter table :func:`write_loop` wrote, as instance -> {parameter: value}.

    Parameters
    ----------
    path : path
        The ``*_parameters.csv`` file.

    Returns
    -------
    dict
        Values as numbers (``true``/``false`` as Booleans), ready for
        :func:`components.cosim.description.loop_system`.

    Raises
    ------
    ConfigureError
        Naming the file and the row that is not such a table's.
    """
    table: dict[str, dict] = {}
    try:
        with open(path, newline="", encoding="utf-8") as handle:
            for number, row in enumerate(csv.DictReader(handle), start=2):
                instance, name, value = row["instance"], row["parameter"], row["value"]
                number_value = (value == "true" if value in ("true", "false") else
                                int(value) if value.lstrip("-").isdigit() else float(value))
                if not math.isfinite(number_value):
                    raise ValueError(f"row {number}: {instance}.{name} = {value} is not finite")
                if name in table.get(instance, {}):
                    raise ValueError(f"row {number}: {instance}.{name} is given twice")
                table.setdefault(instance, {})[name] = number_value
    except (OSError, KeyError, TypeError, ValueError, AttributeError) as error:
        raise ConfigureError(f"{path}: not a parameter table of idobfuzzy design --configure "
                             f"({type(error).__name__}: {error})") from None
    return table


def check_fmu_sets(fmu_sets: Mapping[str, Path], outers) -> None:
    """Raise ``FileNotFoundError`` naming the FMUs of the ``outers`` loops (``"fuzzy"``,
    ``"mpc"``) that a set of ``fmu_sets`` (label -> folder) lacks: checked before the
    first file of a configuration is written."""
    from .cosim.description import loop_system
    for outer in outers:
        for fmus in fmu_sets.values():
            loop_system(fmus, None, _TOPOLOGIES[outer])


def write_loop(folder: Path, plant: Plant, outer: str, settings: Mapping[str, Mapping],
               fmu_sets: Mapping[str, Path], stop_time: float = STOP_TIME) -> list[Path]:
    """Write a configured loop's parameter table and an ``.ssp`` per FMU set.

    Every FMU of every set is looked for before anything is written.

    Parameters
    ----------
    folder : path
        Where the files go (created if missing).
    plant : Plant
        Names the files (``<plant.name>_idob_<outer>_...``).
    outer : {"fuzzy", "mpc"}
    settings : mapping
        Instance -> {parameter: value} (:func:`loop_settings`).
    fmu_sets : mapping
        Label (``python``, ``native``) -> the folder of that set's FMUs.
    stop_time : float
        The archives' horizon in s (H = 0.1 s).

    Returns
    -------
    list of Path
        The table, then the archives.

    Raises
    ------
    FileNotFoundError
        Naming the FMUs that a set lacks (nothing is written then).
    """
    from .cosim.description import loop_system
    from .cosim.ssp import LIBCOSIM_SERIAL, Experiment, write_ssp
    systems = {label: loop_system(fmus, settings, _TOPOLOGIES[outer])
               for label, fmus in fmu_sets.items()}
    folder = Path(folder)
    folder.mkdir(parents=True, exist_ok=True)
    stem = f"{plant.name}_idob_{outer}"
    text = io.StringIO()
    writer = csv.writer(text, lineterminator="\n")
    writer.writerow(["instance", "fmu", "parameter", "value", "description"])
    writer.writerows(parameter_rows(settings, outer))
    written = [write_text(folder / f"{stem}_parameters.csv", text.getvalue())]
    for label, system in systems.items():
        written.append(write_ssp(folder / f"{stem}_{label}.ssp", system,
                                 Experiment(0.0, stop_time, 0.1, LIBCOSIM_SERIAL),
                                 name=stem))
    return written
