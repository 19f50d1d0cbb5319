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
        self._kinds: list[type] = []   # value reference -> float, int or bool
        # tuple of value references -> indices, for reads of outputs only and
        # writes of inputs only (checked once, then reused every step)
        self._output_plans: dict[tuple, tuple] = {}
        self._input_plans: dict[tuple, tuple] = {}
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
                           ("parameter", p.name), p.kind)

    def _register(self, variable, slot, kind: type = float) -> None:
        vr = len(self._slots)
        # pythonfmu's own accessors (used for start values) take our paths too
        variable.getter = lambda: self._get([vr], kind)[0]
        variable.setter = lambda value: self._set([vr], [value], kind)
        self.register_variable(variable)
        self._slots.append(slot)
        self._kinds.append(kind)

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
    # get_real/set_real run several times per communication step: they
    # check the value references once per call and touch nothing else
    def _checked_slots(self, vrs, kind: type) -> list:
        slots, kinds = self._slots, self._kinds
        try:
            found = [slots[vr] for vr in vrs]
        except (IndexError, TypeError):
            bad = [vr for vr in vrs if not (isinstance(vr, int) and 0 <= vr < len(slots))]
            raise FmiError(f"unknown value reference {bad[0] if bad else vrs}") from None
        for vr in vrs:
            if kinds[vr] is not kind:
                raise FmiError(f"value reference {vr} ({self.vars[vr].name}) is a "
                               f"{kinds[vr].__name__}, not a {kind.__name__}")
        return found

    def _get(self, vrs, kind: type) -> list:
        outputs = None
        values = []
        for role, key in self._checked_slots(vrs, kind):
            if role == "output":
                if outputs is None:
                    outputs = self._current_outputs()
                values.append(outputs[key])
            elif role == "input":
                values.append(self._inputs[key])
            else:
                values.append(self._parameters[key])
        return values

    def _set(self, vrs, values, kind: type) -> None:
        # check every value first, then apply: a refused call changes nothing
        if len(vrs) != len(values):
            raise FmiError(f"{len(vrs)} value references but {len(values)} values")
        slots = self._checked_slots(vrs, kind)
        if self._fmi_state == TERMINATED:
            raise FmiError("cannot set values: the FMU is terminated")
        checked = []
        for vr, (role, key), value in zip(vrs, slots, values):
            if role == "input":
                number = float(value)
                if number - number != 0.0:   # NaN or infinite
                    raise FmiError(f"input {self.vars[vr].name} must be finite, got {number}")
                checked.append((role, key, number))
            elif role == "output":
                raise FmiError(f"{self.vars[vr].name} is an output and cannot be set")
            else:
                parameter = self.interface.parameter(key)
                if self._fmi_state == STEP_COMPLETE and not parameter.tunable:
                    raise FmiError(f"parameter {key} is fixed and cannot change after "
                                   f"fmi2ExitInitializationMode")
                try:
                    checked.append((role, key, parameter.coerce(value)))
                except (TypeError, ValueError) as error:
                    raise FmiError(str(error)) from None
        changes = {key: value for role, key, value in checked if role == "parameter"}
        if changes:
            self._set_parameters(changes)
        inputs = self._inputs
        for role, key, value in checked:
            if role == "input" and value != inputs[key]:
                inputs[key] = value
                self._outputs = None

    def _set_parameters(self, changes: dict) -> None:
        # after initialisation the block takes all tunable changes of one
        # call at once (it refuses them together), before they are recorded
        if self._fmi_state == STEP_COMPLETE:
            try:
                self._block.tune(changes)
            except ValueError as error:
                raise FmiError(f"parameters {sorted(changes)}: {error}") from None
        else:
            self._block = None  # rebuilt from the new values when needed
        self._parameters.update(changes)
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
            if self._fmi_state == INSTANTIATED:
                raise FmiError("outputs can be read from initialization mode on "
                               "(call fmi2EnterInitializationMode first)")
            try:
                # inputs were checked finite when they were set
                self._outputs = self._checked_block().evaluate_trusted(self._inputs)
            except ValueError as error:
                raise FmiError(str(error)) from None
        return self._outputs

    def get_real(self, vrs):
        # hot path: a repeated read of outputs only (the master's every step);
        # the bridge passes a tuple, pythonfmu's own binary a list
        try:
            plan = self._output_plans.get(vrs)
        except TypeError:
            plan = self._output_plans.get(tuple(vrs))
        if plan is not None:
            outputs = self._outputs if self._outputs is not None else self._current_outputs()
            return [outputs[k] for k in plan]
        values = self._get(vrs, float)
        slots = [self._slots[vr] for vr in vrs]
        if all(role == "output" for role, _ in slots):
            self._output_plans[tuple(vrs)] = tuple(key for _, key in slots)
        return values

    def get_integer(self, vrs):
        return self._get(vrs, int)

    def get_boolean(self, vrs):
        return self._get(vrs, bool)

    def set_real(self, vrs, values):
        # hot path: a repeated write of finite values to inputs only
        try:
            plan = self._input_plans.get(vrs)
        except TypeError:
            plan = self._input_plans.get(tuple(vrs))
        if plan is None or self._fmi_state == TERMINATED or len(values) != len(plan):
            self._set(vrs, values, float)
            slots = [self._slots[vr] for vr in vrs]
            if all(role == "input" for role, _ in slots):
                self._input_plans[tuple(vrs)] = tuple(key for _, key in slots)
            return
        for value in values:
            if value - value != 0.0:   # NaN or infinite: the full path refuses it by name
                self._set(vrs, values, float)
                return
        inputs = self._inputs
        for k, value in zip(plan, values):
            if inputs[k] != value:
                inputs[k] = value
                self._outputs = None

    def set_integer(self, vrs, values):
        self._set(vrs, values, int)

    def set_boolean(self, vrs, values):
        self._set(vrs, values, bool)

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
        if self._fmi_state != STEP_COMPLETE:
            self._require("fmi2DoStep", STEP_COMPLETE)
        t, h = float(current_time), float(step_size)
        if not (math.isfinite(h) and h > 0.0):
            raise FmiError(f"communication step size must be finite and > 0, got {h}")
        if not math.isfinite(t) or abs(t - self._time) > 1e-9 * max(1.0, abs(t), h):
            raise FmiError(f"currentCommunicationPoint {t!r} is not the FMU's "
                           f"current time {self._time!r}")
        try:
            self._block.do_step_trusted(t, h, self._inputs)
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
        # everything is parsed and checked into locals first: a refused state
        # leaves the instance exactly as it was
        try:
            state = {key: state[key] for key in ("fmi_state", "parameters", "start_time",
                                                 "time", "inputs", "block")}
        except KeyError as missing:
            raise FmiError(f"invalid FMU state: it has no entry {missing}") from None
        except TypeError:
            raise FmiError(f"invalid FMU state: a dict is needed, got "
                           f"{type(state).__name__}") from None
        try:
            fmi_state = state["fmi_state"]
            if fmi_state not in (INSTANTIATED, INITIALIZATION, STEP_COMPLETE, TERMINATED):
                raise ValueError(f"unknown FMI state {fmi_state!r}")
            parameters = self.interface.resolve(state["parameters"])
            start_time, now = float(state["start_time"]), float(state["time"])
            inputs = [float(v) for v in state["inputs"]]
            if len(inputs) != len(self._inputs) or any(v - v != 0.0 for v in inputs):
                raise ValueError(f"inputs must be {len(self._inputs)} finite numbers")
            block = None
            if state["block"] is not None:
                block = self.block_type.from_parameters(parameters, start_time)
                block.from_state(copy.deepcopy(state["block"]))
        except (KeyError, TypeError, ValueError) as error:
            raise FmiError(f"invalid FMU state: {error}") from None
        self._fmi_state, self._parameters, self._block = fmi_state, parameters, block
        self._start_time, self._time, self._inputs = start_time, now, inputs
        self._outputs = None

    @property
    def current_time(self) -> float:
        """The FMU's time: the end of its last step (the bridge reports it as
        fmi2LastSuccessfulTime, also after fmi2SetFMUstate)."""
        return self._time

    @staticmethod
    def _fmu_state_to_bytes(state: dict) -> bytes:
        return json.dumps(state, allow_nan=False).encode("utf-8")

    @staticmethod
    def _fmu_state_from_bytes(data: bytes) -> dict:
        try:
            return json.loads(bytes(data).decode("utf-8"))
        except ValueError as error:
            raise FmiError(f"cannot deserialise the FMU state: {error}") from None
