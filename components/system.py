"""The closed loop of DESIGN section 1, as data.

Six instances (excitation, plant, fuzzy1, fuzzy2, idob1, idob2), their
component types, the connections between them and the parameter values of
a run. The reference simulator, the FMPy master and the SSP writer all read
the loop from here, so it is written once.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path
from typing import Mapping

from .runtime import fuzzy_pi, idob, mpc, plant, ports, signals

__all__ = ["BLOCK_TYPES", "COMPONENTS", "Topology", "INSTANCES", "CONNECTIONS", "FUZZY_LOOP",
           "MPC_LOOP", "FIG6_EXCITATION", "loop_parameters", "foreign_plant_loop"]

#: component type -> its core block class (the FMU of the same name runs it)
BLOCK_TYPES = {
    "Excitation": signals.Excitation,
    "GrindingCircuit": plant.GrindingCircuit,
    "FuzzyPrefilter": fuzzy_pi.FuzzyPI,
    "Idob": idob.Idob,
    "MpcPrefilter": mpc.Mpc,
}

#: component type -> its interface table
COMPONENTS = {kind: block.interface for kind, block in BLOCK_TYPES.items()}


@dataclass(frozen=True)
class Topology:
    """A closed loop as data: instance name -> component type, and the connections.

    The reference simulator, the FMPy master (:func:`components.cosim.description.loop_system`),
    the SSP writer and the runner all take one, so every topology goes through them alike.
    """

    name: str
    instances: Mapping[str, str]
    connections: tuple[tuple[str, str], ...]
    #: instance -> the FMU file of an instance whose type is no component of ours (a plant
    #: FMU from elsewhere in its WrappedPlant: :func:`foreign_plant_loop`)
    fmus: Mapping[str, object] = field(default_factory=dict)

    def __post_init__(self):
        unknown = sorted({kind for name, kind in self.instances.items()
                          if kind not in COMPONENTS and name not in self.fmus})
        if unknown:
            raise ValueError(f"topology {self.name}: unknown component types {unknown}")
        stray = sorted(set(self.fmus) - set(self.instances))
        if stray:
            raise ValueError(f"topology {self.name}: FMU files for unknown instances {stray}")


#: instance name -> component type, in a valid Gauss-Seidel order
INSTANCES = {
    "excitation": "Excitation",
    "plant": "GrindingCircuit",
    "fuzzy1": "FuzzyPrefilter",
    "fuzzy2": "FuzzyPrefilter",
    "idob1": "Idob",
    "idob2": "Idob",
}


def _loop_connections(i: int):
    return (
        (f"excitation.r{i}", f"fuzzy{i}.r"),
        (f"plant.y{i}_meas", f"fuzzy{i}.y"),
        (f"fuzzy{i}.u0", f"idob{i}.u0"),
        (f"plant.y{i}_meas", f"idob{i}.y"),
        (f"idob{i}.u", f"plant.u{i}"),
        (f"excitation.d_in{i}", f"plant.d_in{i}"),
        (f"excitation.d_out{i}", f"plant.d_out{i}"),
        (f"excitation.n{i}", f"plant.n{i}"),
    )


#: (source "instance.output", target "instance.input")
CONNECTIONS = _loop_connections(1) + _loop_connections(2)

#: the IDOB-FUZZY loop of DESIGN section 1 (FUZZY alone: both Idobs disabled)
FUZZY_LOOP = Topology("fuzzy", INSTANCES, CONNECTIONS)

def _inner_connections(i: int):
    return ((f"plant.y{i}_meas", f"idob{i}.y"), (f"idob{i}.u", f"plant.u{i}"),
            (f"excitation.d_in{i}", f"plant.d_in{i}"),
            (f"excitation.d_out{i}", f"plant.d_out{i}"), (f"excitation.n{i}", f"plant.n{i}"))


#: the IDOB-MPC loop of DESIGN section 1: one 2x2 MpcPrefilter as the outer loop
#: (MPC alone: both Idobs disabled)
MPC_LOOP = Topology(
    "mpc", {"excitation": "Excitation", "plant": "GrindingCircuit", "mpc": "MpcPrefilter",
            "idob1": "Idob", "idob2": "Idob"},
    tuple(c for i in (1, 2) for c in (
        (f"excitation.r{i}", f"mpc.r{i}"), (f"plant.y{i}_meas", f"mpc.y{i}"),
        (f"mpc.u0{i}", f"idob{i}.u0"))) + _inner_connections(1) + _inner_connections(2))

#: the paper's Fig. 6 case: d_in1 = d_in2 = 0.1 sin(0.01 t) from t = 0
FIG6_EXCITATION = {"d_in1_sine_amplitude": 0.1, "d_in1_sine_frequency": 0.01,
                   "d_in2_sine_amplitude": 0.1, "d_in2_sine_frequency": 0.01}


def loop_parameters(alpha=(idob.DEFAULT_ALPHA, idob.DEFAULT_ALPHA),
                    idob_enabled: bool = True, nominal=None, plant_elements=None,
                    gains=None, excitation: Mapping | None = None,
                    idob_extra: Mapping | None = None,
                    fuzzy_extra: Mapping | None = None,
                    topology: Topology = FUZZY_LOOP,
                    mpc_extra: Mapping | None = None) -> dict[str, dict]:
    """Parameter values of every instance for one run of the loop.

    Parameters
    ----------
    alpha : (float, float)
        Idob filter time constants of loops 1 and 2.
    idob_enabled : bool
        False gives the FUZZY-only baseline (estimation continues).
    nominal : mapping, optional
        Nominal elements the Idobs are designed on (``g11`` for loop 1,
        ``g22`` for loop 2), each an ``ElementParameters`` or a ``RationalElement``
        (:func:`components.runtime.plant.element_values`); the paper's nominal model by
        default.
    plant_elements : mapping, optional
        Plant elements (either form); the plant's defaults (the real plant) if omitted.
    gains : mapping int -> (GE, GCE, GU), optional
        Fuzzy gains per loop; :data:`components.runtime.fuzzy_pi.DEFAULT_GAINS` by default.
    excitation : mapping, optional
        Excitation parameters (``d_in1_sine_amplitude`` ...).
    idob_extra, fuzzy_extra : mapping, optional
        Further parameters applied to both Idobs or both fuzzy blocks
        (``order``, ``sample_time``, ``u_min`` ...).
    topology : Topology
        :data:`FUZZY_LOOP` (default) or :data:`MPC_LOOP` (then ``gains`` and
        ``fuzzy_extra`` do not apply and ``mpc_extra`` goes to the MPC).

    Returns
    -------
    dict
        instance name -> {parameter name: value}; only non-default values
        need to appear, but every value given is applied.
    """
    nominal = plant.NOMINAL if nominal is None else nominal
    gains = fuzzy_pi.DEFAULT_GAINS if gains is None else gains
    params: dict[str, dict] = {name: {} for name in topology.instances}
    if plant_elements is not None:
        for element, p in plant_elements.items():
            params["plant"].update(plant.element_values(p, element, f"{element}_"))
    for i in (1, 2):
        params[f"idob{i}"].update(plant.element_values(nominal[f"g{i}{i}"], "nominal", ""),
                                  alpha=float(alpha[i - 1]), enabled=bool(idob_enabled))
        params[f"idob{i}"].update(idob_extra or {})
        if f"fuzzy{i}" in params:
            GE, GCE, GU = gains[i]
            params[f"fuzzy{i}"].update(GE=GE, GCE=GCE, GU=GU)
            params[f"fuzzy{i}"].update(fuzzy_extra or {})
    if "mpc" in params:
        params["mpc"].update(mpc_extra or {})
    params["excitation"].update(excitation or {})
    return params


def foreign_plant_loop(base: Topology, plant_fmu, names=ports.ROLES) -> Topology:
    """``base`` (:data:`FUZZY_LOOP` or :data:`MPC_LOOP`) around a plant FMU from elsewhere.

    The instance ``plant`` becomes the WrappedPlant FMU built around the plant FMU
    (:func:`components.native.wrapper.wrapped_plant_fmu`: ``v = u + d_in`` into it,
    ``y = yp + d_out``, ``y_meas = y + n`` out of it, inside one FMU), so every connection
    and every recorded name (``plant.y1``, ``plant.y1_meas``) of ``base`` stays, and every
    host steps the same loop as with our plant.

    Parameters
    ----------
    base : Topology
        The loop; it has an instance ``plant``.
    plant_fmu : path
        The FMI 2.0 co-simulation plant FMU.
    names : (str, str, str, str)
        Its variables for u1, u2 (inputs) and y1, y2 (outputs). The WrappedPlant is built
        once per plant FMU and names, then found again (a few milliseconds).

    Returns
    -------
    Topology
        Named ``<base.name>_foreign``; the parameters of a run give ``plant`` none.

    Raises
    ------
    ValueError
        If ``base`` has no ``plant``, or the plant FMU or ``names`` break a rule of
        :mod:`components.native.wrapper` (the message names it).
    FileNotFoundError
        If ``plant_fmu`` is missing.
    """
    if "plant" not in base.instances:
        raise ValueError(f"topology {base.name}: needs an instance 'plant'")
    from .native.wrapper import wrapped_plant_fmu
    wrapped_fmu = wrapped_plant_fmu(plant_fmu, names)
    return Topology(f"{base.name}_foreign", {**base.instances, "plant": "WrappedPlant"},
                    base.connections, {"plant": Path(wrapped_fmu).resolve()})
