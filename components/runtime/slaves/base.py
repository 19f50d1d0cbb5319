"""The one FMI 2.0 co-simulation slave base that every FMU of the project shares.

A concrete FMU is a thin adapter: it names a core block class and its
:class:`~components.runtime.interface.Interface` table, and this base does the rest:

- registers one FMI variable per table row (inputs, outputs, parameters,
  in that order; value references follow it) and writes the output
  ``dependencies`` and the ``InitialUnknowns`` into the modelDescription;
- keeps the FMI state machine (instantiated, initialization mode, step
  complete, terminated) and refuses calls out of order;
- checks every value it is given (inputs and outputs finite, parameters,
  steps, communication points, the stop time) and refuses it with
  :class:`FmiError` (the bridge returns ``fmi2Error`` with the message
  logged); a refused call changes nothing (DESIGN section 11);
- saves and restores the state (block, inputs, parameters, time, FMI state;
  not the stop time, the instance's own: DESIGN 14) as checked JSON data.

Runs inside the FMU: standard library, numpy and pythonfmu only.
"""

from __future__ import annotations

import math
from typing import Any
from xml.etree.ElementTree import Element

from pythonfmu import Fmi2Slave

from ..errors import FmiError
from ..interface import Interface
from ..timing import is_close, time_tolerance
from ..work import WorkMeter
from .model_structure import add_model_structure, interface_variables
from .saved_state import (INITIALIZATION, INSTANTIATED, STEP_COMPLETE, TERMINATED,
                          SavedState)

__all__ = ["FmiError", "ComponentSlave"]


class ComponentSlave(SavedState, Fmi2Slave):
    """Shared FMI base: subclasses set ``interface`` and ``block_type``.

    Attributes
    ----------
    interface : Interface
        The variable table of the component.
    block_type : type
        Core block with ``from_parameters(values, t_start)`` and the block
        protocol of :mod:`components.runtime.interface`.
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
        self._made = None         # (parameters, start time) of the last block made: it, or why not
        self.work = WorkMeter()   # of the bounded loops: the bridge's idobfuzzy_work reads it
        self._fmi_state = INSTANTIATED
        self._start_time = 0.0
        self._stop_time: float | None = None
        self._time = 0.0
        # inputs some output depends on now: setting one re-evaluates (checks) the outputs
        self._feedthrough = frozenset(
            k for k, port in enumerate(itf.inputs)
            if any(port.name in out.depends_on for out in itf.outputs))
        # value reference -> ("input" | "output" | "parameter", index or name)
        self._slots: list[tuple[str, Any]] = []
        self._kinds: list[type] = []   # value reference -> float, int or bool
        # (value references, type) -> checked plan (see _plan)
        self._plans: dict[tuple, tuple] = {}
        for variable, slot, kind in interface_variables(itf):
            self._register(variable, slot, kind)

    def _register(self, variable, slot, kind: type = float) -> None:
        vr = len(self._slots)
        # pythonfmu's own accessors (for start values) take our paths too
        variable.getter = lambda: self._get([vr], kind)[0]
        variable.setter = lambda value: self._set([vr], [value], kind)
        self.register_variable(variable)
        self._slots.append(slot)
        self._kinds.append(kind)

    # -- modelDescription -------------------------------------------------
    def to_xml(self, model_options=dict()) -> Element:
        """pythonfmu's modelDescription plus dependencies, bounds and InitialUnknowns."""
        root = super().to_xml(model_options)
        add_model_structure(root, self.interface)
        return root

    # -- values -----------------------------------------------------------
    # Every get/set goes through one plan per (value references, type): the
    # references and types are checked once, the plan is reused every step.
    def _plan(self, vrs, kind: type) -> tuple:
        """``(slots, output keys, input keys, direct)`` (keys or None) of these references;
        ``direct``: every input key is a feedthrough input (True), none (False), some (None)."""
        key = (vrs if type(vrs) is tuple else tuple(vrs), kind)
        plan = self._plans.get(key)
        if plan is None:
            slots, kinds = self._slots, self._kinds
            bad = [vr for vr in key[0] if not (isinstance(vr, int) and 0 <= vr < len(slots))]
            if bad:
                raise FmiError(f"unknown value reference {bad[0]}")
            for vr in key[0]:
                if kinds[vr] is not kind:
                    raise FmiError(f"value reference {vr} ({self.vars[vr].name}) is a "
                                   f"{kinds[vr].__name__}, not a {kind.__name__}")
            found = tuple(slots[vr] for vr in key[0])
            roles = {role for role, _ in found}
            keys = tuple(k for _, k in found)
            inputs = roles == {"input"}
            through = {k in self._feedthrough for k in keys} if inputs else set()
            plan = (found, keys if roles == {"output"} else None, keys if inputs else None,
                    through.pop() if len(through) == 1 else None)
            if len(self._plans) < 256:
                self._plans[key] = plan
        return plan

    def _get(self, vrs, kind: type) -> list:
        plan = self._plans.get((vrs, kind)) if type(vrs) is tuple else None
        slots, output_keys, _, _ = plan if plan is not None else self._plan(vrs, kind)
        if output_keys is not None:
            outputs = self._outputs if self._outputs is not None else self._current_outputs()
            return [outputs[k] for k in output_keys]
        values = []
        for role, key in slots:
            if role == "output":
                values.append(self._current_outputs()[key])
            elif role == "input":
                values.append(self._inputs[key])
            else:
                values.append(self._parameters[key])
        return values

    def _set(self, vrs, values, kind: type) -> None:
        # check every value first, then apply: a refused call changes nothing
        plan = self._plans.get((vrs, kind)) if type(vrs) is tuple else None
        slots, _, input_keys, direct = plan if plan is not None else self._plan(vrs, kind)
        if len(slots) != len(values):
            raise FmiError(f"{len(slots)} value references but {len(values)} values")
        if self._fmi_state == TERMINATED:
            raise FmiError("cannot set values: the FMU is terminated")
        if input_keys is not None:
            numbers = list(map(float, values))
            total = sum(numbers)
            if total - total != 0.0:        # some value is NaN or infinite (or the sum overflows)
                for vr, number in zip(vrs, numbers):
                    if number - number != 0.0:
                        raise FmiError(f"input {self.vars[vr].name} must be finite, got {number}")
            self._apply_inputs(input_keys, numbers, direct)
            return
        keys, numbers, changes = [], [], {}
        for vr, (role, key), value in zip(vrs, slots, values):
            if role == "input":
                number = float(value)
                if number - number != 0.0:
                    raise FmiError(f"input {self.vars[vr].name} must be finite, got {number}")
                keys.append(key)
                numbers.append(number)
            elif role == "output":
                raise FmiError(f"{self.vars[vr].name} is an output and cannot be set")
            else:
                parameter = self.interface.parameter(key)
                if self._fmi_state == STEP_COMPLETE and not parameter.tunable:
                    raise FmiError(f"parameter {key} is fixed and cannot change after "
                                   f"fmi2ExitInitializationMode")
                try:
                    changes[key] = parameter.coerce(value)
                except (TypeError, ValueError) as error:
                    raise FmiError(str(error)) from None
        if changes and keys:       # the inputs are checked against the new parameters
            def both():
                self._set_parameters(changes)
                self._apply_inputs(keys, numbers, None)
            return self._all_or_nothing(both)
        if changes:
            self._set_parameters(changes)
        if keys:
            self._apply_inputs(keys, numbers, None)

    def _apply_inputs(self, keys, numbers, direct) -> None:
        # new inputs (the last value of a key wins); a feedthrough input changes the outputs
        # now: they are evaluated and checked before anything is applied (direct: see _plan)
        inputs = self._inputs
        trial = inputs.copy()
        for k, v in zip(keys, numbers):
            trial[k] = v
        if trial == inputs:
            return
        if direct is None:
            direct = any(trial[k] != inputs[k] for k in self._feedthrough)
        block = self._block if self._block is not None else self._buildable_block()
        if block is not None and direct:
            self._outputs = self._evaluate(block, trial)
        elif block is None or direct:
            self._outputs = None
        self._inputs = trial

    def _buildable_block(self):
        # the block once outputs may be read, or None (invalid parameters are reported by
        # the call that needs the block, not by an input write)
        if self._fmi_state not in (INITIALIZATION, STEP_COMPLETE):
            return None
        try:
            return self._checked_block()
        except FmiError:
            return None

    def _evaluate(self, block, inputs) -> tuple:
        """The outputs for ``inputs``, or ``FmiError`` with the block's message.

        Every block refuses an output that would not be finite, naming the
        inputs (the one finiteness check of an evaluation).
        """
        try:
            return block.evaluate_trusted(inputs)
        except (ValueError, ArithmeticError) as error:
            raise FmiError(str(error)) from None

    def _set_parameters(self, changes: dict) -> None:
        # after initialisation the block takes (or refuses) one call's tunable changes at once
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
        # the block of the current parameters; the last block made (or its refusal) is kept
        # with its parameters: asking again costs a fresh() copy of its design, or nothing
        if self._block is None:
            key = (tuple(self._parameters.values()), self._start_time)
            made = self._made[1] if self._made is not None and self._made[0] == key else None
            if isinstance(made, str):
                raise FmiError(made)
            try:
                self._block = made.fresh() if made is not None else \
                    self.block_type.from_parameters(self._parameters, self._start_time,
                                                    self.work)
            except (TypeError, ValueError) as error:
                self._made = (key, f"invalid parameters: {error}")
                raise FmiError(self._made[1]) from None
            self._made = (key, self._block)
        return self._block

    def _current_outputs(self) -> tuple:
        if self._outputs is None:
            if self._fmi_state == INSTANTIATED:
                raise FmiError("outputs can be read from initialization mode on "
                               "(call fmi2EnterInitializationMode first)")
            # inputs were checked finite when they were set
            self._outputs = self._evaluate(self._checked_block(), self._inputs)
        return self._outputs

    def get_real(self, vrs):
        return self._get(vrs, float)

    def set_real(self, vrs, values):
        self._set(vrs, values, float)

    def get_integer(self, vrs):
        return self._get(vrs, int)

    def set_integer(self, vrs, values):
        self._set(vrs, values, int)

    def get_boolean(self, vrs):
        return self._get(vrs, bool)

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
        if stop_time is not None:
            stop_time = float(stop_time)
            if not (math.isfinite(stop_time) and stop_time >= start_time):
                raise FmiError(f"stop time {stop_time} must be finite and not before the "
                               f"start time {start_time}")
        self._start_time = self._time = start_time
        self._stop_time = stop_time
        self._block = None
        self._outputs = None

    def enter_initialization_mode(self):
        self._require("fmi2EnterInitializationMode", INSTANTIATED)
        self._fmi_state = INITIALIZATION

    def exit_initialization_mode(self):
        self._require("fmi2ExitInitializationMode", INITIALIZATION)
        self._current_outputs()       # a valid block whose outputs are finite
        self._fmi_state = STEP_COMPLETE

    def do_step(self, current_time, step_size):
        if self._fmi_state != STEP_COMPLETE:
            self._require("fmi2DoStep", STEP_COMPLETE)
        t, h = float(current_time), float(step_size)
        if not (math.isfinite(h) and h > 0.0):
            raise FmiError(f"communication step size must be finite and > 0, got {h}")
        if not is_close(t, self._time):
            raise FmiError(f"currentCommunicationPoint {t!r} is not the FMU's "
                           f"current time {self._time!r}")
        t_next = t + h
        stop = self._stop_time
        if stop is not None and t_next > stop + time_tolerance(stop):
            raise FmiError(f"the step from {t!r} by {h!r} ends at {t_next!r}, after the stop "
                           f"time {stop!r} given to fmi2SetupExperiment")
        if not math.isfinite(t_next):
            raise FmiError(f"the step from {t!r} by {h!r} ends at a non-finite time")
        try:
            # the outputs evaluated for these inputs, if any, are reused by the block
            self._block.do_step_trusted(t, h, self._inputs, self._outputs)
        except (ValueError, ArithmeticError) as error:
            raise FmiError(str(error)) from None
        self._time = t_next
        self._outputs = None
        return True

    def terminate(self):
        self._require("fmi2Terminate", STEP_COMPLETE, INITIALIZATION)
        self._fmi_state = TERMINATED

    @property
    def current_time(self) -> float:
        """The FMU's time: the end of its last step (the bridge reports it as
        fmi2LastSuccessfulTime, also after fmi2SetFMUstate)."""
        return self._time
