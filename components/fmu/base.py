"""The one FMI 2.0 co-simulation slave base that every FMU of the project shares.

A concrete FMU is a thin adapter: it names a core block class and its
:class:`~components.interface.Interface` table, and this base does the rest:

- registers one FMI variable per table row (inputs, outputs, parameters,
  in that order; value references follow it) and writes the output
  ``dependencies`` and the ``InitialUnknowns`` into the modelDescription;
- keeps the FMI state machine (instantiated, initialization mode, step
  complete, terminated) and refuses calls out of order;
- checks every value it is given (non-finite inputs, bad parameters,
  non-positive steps, a communication point other than the current time)
  and refuses it with :class:`FmiError`, which the project's FMI bridge
  returns as ``fmi2Error`` with the message logged; the refused value is
  not applied, so nothing is lost;
- saves and restores the complete state (block state, inputs, parameters,
  time, FMI state) as plain JSON-compatible data.

Runs inside the FMU: standard library, numpy and pythonfmu only.
"""

from __future__ import annotations

import copy
import json
import math
from typing import Any
from xml.etree.ElementTree import Element, SubElement

from pythonfmu import Boolean, Fmi2Causality, Fmi2Slave, Integer, Real
from pythonfmu.enums import Fmi2Initial, Fmi2Variability

from ..interface import Interface

__all__ = ["FmiError", "ComponentSlave"]

INSTANTIATED = "instantiated"
INITIALIZATION = "initializationMode"
STEP_COMPLETE = "stepComplete"
TERMINATED = "terminated"


class FmiError(Exception):
    """Refuse an FMI call: the bridge returns ``fmi2_status`` and logs the message."""

    fmi2_status = 3  # fmi2Error


class ComponentSlave(Fmi2Slave):
    """Shared FMI base: subclasses set ``interface`` and ``block_type``.

    Attributes
    ----------
    interface : Interface
        The variable table of the component.
    block_type : type
        Core block with ``from_parameters(values, t_start)`` and the block
        protocol of :mod:`components.interface`.
    """

    interface: Interface
    block_type: type
    author = "IDOB-FUZZY co-simulation project"
    license = "MIT"
    version = "0.1.0"

    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        itf = self.interface
        self.description = itf.description
        self._parameters = itf.defaults()
        self._inputs = [0.0] * len(itf.inputs)
        self._outputs: tuple | None = None
        self._block = None
        self._fmi_state = INSTANTIATED
        self._start_time = 0.0
        self._time = 0.0
        # value reference -> ("input" | "output" | "parameter", index or name)
        self._slots: list[tuple[str, Any]] = []
        for k, port in enumerate(itf.inputs):
            self._register(Real(port.name, causality=Fmi2Causality.input,
                                variability=Fmi2Variability.continuous,
                                description=port.description, start=0.0),
                           ("input", k))
        for k, port in enumerate(itf.outputs):
            self._register(Real(port.name, causality=Fmi2Causality.output,
                                variability=Fmi2Variability.continuous,
                                initial=Fmi2Initial.calculated,
                                description=port.description), ("output", k))
        for p in itf.parameters:
            kind = {float: Real, int: Integer, bool: Boolean}[p.kind]
            variability = Fmi2Variability.tunable if p.tunable else Fmi2Variability.fixed
            self._register(kind(p.name, causality=Fmi2Causality.parameter,
                                variability=variability, initial=Fmi2Initial.exact,
                                description=p.description, start=p.default),
                           ("parameter", p.name))

    def _register(self, variable, slot) -> None:
        name = variable.name
        variable.getter = lambda: self._read(slot)
        variable.setter = lambda value: self._write(slot, name, value)
        self.register_variable(variable)
        self._slots.append(slot)

    # -- modelDescription -------------------------------------------------
    def to_xml(self, model_options=dict()) -> Element:
        """pythonfmu's modelDescription plus output dependencies and InitialUnknowns."""
        root = super().to_xml(model_options)
        index = {v.name: vr + 1 for vr, v in self.vars.items()}
        structure = root.find("ModelStructure")
        outputs = structure.find("Outputs")
        for unknown, port in zip(outputs.findall("Unknown"), self.interface.outputs):
            deps = [index[name] for name in port.depends_on]
            unknown.set("dependencies", " ".join(map(str, deps)))
            unknown.set("dependenciesKind", " ".join(["dependent"] * len(deps)))
        initial = SubElement(structure, "InitialUnknowns")
        for port in self.interface.outputs:
            deps = sorted(index[name] for name in port.depends_on + port.initial_parameters)
            SubElement(initial, "Unknown", index=str(index[port.name]),
                       dependencies=" ".join(map(str, deps)))
        return root

    # -- values -----------------------------------------------------------
    def _read(self, slot):
        kind, key = slot
        if kind == "input":
            return self._inputs[key]
        if kind == "parameter":
            return self._parameters[key]
        if self._fmi_state == INSTANTIATED:
            raise FmiError("outputs can be read from initialization mode on "
                           "(call fmi2EnterInitializationMode first)")
        return self._current_outputs()[key]

    def _write(self, slot, name: str, value) -> None:
        kind, key = slot
        if self._fmi_state == TERMINATED:
            raise FmiError(f"cannot set {name}: the FMU is terminated")
        if kind == "output":
            raise FmiError(f"{name} is an output and cannot be set")
        if kind == "input":
            number = float(value)
            if not math.isfinite(number):
                raise FmiError(f"input {name} must be finite, got {number}")
            if number != self._inputs[key]:
                self._inputs[key] = number
                self._outputs = None
            return
        parameter = self.interface.parameter(key)
        if self._fmi_state == STEP_COMPLETE and not parameter.tunable:
            raise FmiError(f"parameter {name} is fixed and cannot change after "
                           f"fmi2ExitInitializationMode")
        try:
            coerced = parameter.coerce(value)
        except (TypeError, ValueError) as error:
            raise FmiError(str(error)) from None
        if self._fmi_state == STEP_COMPLETE:
            try:
                self._block.tune({key: coerced})
            except ValueError as error:
                raise FmiError(f"parameter {name}: {error}") from None
        else:
            self._block = None  # rebuilt from the new values when needed
        self._parameters[key] = coerced
        self._outputs = None

    def _checked_block(self):
        if self._block is None:
            try:
                self._block = self.block_type.from_parameters(self._parameters,
                                                              self._start_time)
            except (TypeError, ValueError) as error:
                raise FmiError(f"invalid parameters: {error}") from None
        return self._block

    def _current_outputs(self) -> tuple:
        if self._outputs is None:
            try:
                self._outputs = tuple(self._checked_block().evaluate(self._inputs))
            except ValueError as error:
                raise FmiError(str(error)) from None
        return self._outputs

    def get_real(self, vrs):
        return [float(self._read(self._slot_of(vr, float))) for vr in vrs]

    def get_integer(self, vrs):
        return [int(self._read(self._slot_of(vr, int))) for vr in vrs]

    def get_boolean(self, vrs):
        return [bool(self._read(self._slot_of(vr, bool))) for vr in vrs]

    def set_real(self, vrs, values):
        self._set(vrs, values, float)

    def set_integer(self, vrs, values):
        self._set(vrs, values, int)

    def set_boolean(self, vrs, values):
        self._set(vrs, values, bool)

    def _slot_of(self, vr: int, kind: type):
        if not 0 <= vr < len(self._slots):
            raise FmiError(f"unknown value reference {vr}")
        slot = self._slots[vr]
        actual = float if slot[0] != "parameter" else \
            self.interface.parameter(slot[1]).kind
        if actual is not kind:
            raise FmiError(f"value reference {vr} ({self.vars[vr].name}) is a "
                           f"{actual.__name__}, not a {kind.__name__}")
        return slot

    def _set(self, vrs, values, kind: type) -> None:
        # validate all first, then apply: a refused call changes nothing
        if len(vrs) != len(values):
            raise FmiError(f"{len(vrs)} value references but {len(values)} values")
        slots = [self._slot_of(vr, kind) for vr in vrs]
        for vr, slot, value in zip(vrs, slots, values):
            self._write(slot, self.vars[vr].name, value)

    # -- FMI state machine ------------------------------------------------
    def _require(self, call: str, *states: str) -> None:
        if self._fmi_state not in states:
            raise FmiError(f"{call} is not allowed in state {self._fmi_state} "
                           f"(allowed in: {', '.join(states)})")

    def setup_experiment(self, start_time, stop_time=None, tolerance=None):
        self._require("fmi2SetupExperiment", INSTANTIATED)
        start_time = float(start_time)
        if not math.isfinite(start_time):
            raise FmiError(f"start time must be finite, got {start_time}")
        if stop_time is not None and not stop_time >= start_time:
            raise FmiError(f"stop time {stop_time} is before the start time {start_time}")
        self._start_time = self._time = start_time
        self._block = None

    def enter_initialization_mode(self):
        self._require("fmi2EnterInitializationMode", INSTANTIATED)
        self._fmi_state = INITIALIZATION

    def exit_initialization_mode(self):
        self._require("fmi2ExitInitializationMode", INITIALIZATION)
        self._checked_block()
        self._fmi_state = STEP_COMPLETE

    def do_step(self, current_time, step_size):
        self._require("fmi2DoStep", STEP_COMPLETE)
        t, h = float(current_time), float(step_size)
        if not (math.isfinite(h) and h > 0.0):
            raise FmiError(f"communication step size must be finite and > 0, got {h}")
        if not math.isfinite(t) or abs(t - self._time) > 1e-9 * max(1.0, abs(t), h):
            raise FmiError(f"currentCommunicationPoint {t!r} is not the FMU's "
                           f"current time {self._time!r}")
        try:
            self._block.do_step(t, h, self._inputs)
        except ValueError as error:
            raise FmiError(str(error)) from None
        self._time = t + h
        self._outputs = None
        return True

    def terminate(self):
        self._require("fmi2Terminate", STEP_COMPLETE, INITIALIZATION)
        self._fmi_state = TERMINATED

    # -- FMU state: everything, deep-copied --------------------------------
    def _get_fmu_state(self) -> dict:
        block = self._block.to_state() if self._block is not None else None
        return {"fmi_state": self._fmi_state, "start_time": self._start_time,
                "time": self._time, "inputs": list(self._inputs),
                "parameters": dict(self._parameters), "block": block}

    def _set_fmu_state(self, state: dict) -> None:
        try:
            parameters = {name: self.interface.parameter(name).coerce(value)
                          for name, value in state["parameters"].items()}
            self._start_time = float(state["start_time"])
            block = None
            if state["block"] is not None:
                block = self.block_type.from_parameters(parameters, self._start_time)
                block.from_state(copy.deepcopy(state["block"]))
        except (KeyError, TypeError, ValueError) as error:
            raise FmiError(f"invalid FMU state: {error}") from None
        self._parameters = parameters
        self._block = block
        self._fmi_state = state["fmi_state"]
        self._time = float(state["time"])
        self._inputs = [float(v) for v in state["inputs"]]
        self._outputs = None

    @staticmethod
    def _fmu_state_to_bytes(state: dict) -> bytes:
        return json.dumps(state, allow_nan=False).encode("utf-8")

    @staticmethod
    def _fmu_state_from_bytes(data: bytes) -> dict:
        try:
            return json.loads(bytes(data).decode("utf-8"))
        except ValueError as error:
            raise FmiError(f"cannot deserialise the FMU state: {error}") from None
