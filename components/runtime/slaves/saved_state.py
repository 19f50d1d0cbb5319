"""FMU state of the shared slave base: saved whole, restored only when valid.

An FMU state (``fmi2GetFMUstate``, ``fmi2SerializeFMUstate``) is plain JSON
data: the FMI state, start and current time, inputs, parameters and the
block's own state. The experiment set-up of the instance (the stop time given
to ``fmi2SetupExperiment``) belongs to the instance, not to the state
(DESIGN 14): restoring a state keeps the instance's own stop time, and a
fresh instance never set up has none. States written before carry a
``stop_time`` entry; it is ignored. A restored or deserialized state is checked entry
by entry (exact keys, finite numbers, exact parameter types, shapes), and
NaN or Infinity literals are refused when bytes are parsed; a refused state
leaves the instance exactly as it was (DESIGN 11). Standard library only.
"""

from __future__ import annotations

import copy
import json

from ..errors import FmiError
from ..state import entries, finite, finite_list

__all__ = ["INSTANTIATED", "INITIALIZATION", "STEP_COMPLETE", "TERMINATED", "SavedState"]

INSTANTIATED = "instantiated"
INITIALIZATION = "initializationMode"
STEP_COMPLETE = "stepComplete"
TERMINATED = "terminated"

_STATE_KEYS = ("fmi_state", "start_time", "time", "inputs", "parameters", "block")
#: an entry of the states of earlier versions, which held the saving instance's stop time
_LEGACY_KEYS = ("stop_time",)


class SavedState:
    """Mixin of :class:`~components.runtime.slaves.base.ComponentSlave`: pythonfmu's state hooks."""

    def _get_fmu_state(self) -> dict:
        block = self._block.to_state() if self._block is not None else None
        return {"fmi_state": self._fmi_state, "start_time": self._start_time,
                "time": self._time,
                "inputs": list(self._inputs), "parameters": dict(self._parameters),
                "block": block}

    def _set_fmu_state(self, state: dict) -> None:
        # everything is parsed and checked into locals first: a refused state
        # leaves the instance exactly as it was
        try:
            if isinstance(state, dict):
                state = {k: v for k, v in state.items() if k not in _LEGACY_KEYS}
            state = entries(state, _STATE_KEYS, "of the FMU")
            fmi_state = state["fmi_state"]
            if fmi_state not in (INSTANTIATED, INITIALIZATION, STEP_COMPLETE, TERMINATED):
                raise ValueError(f"unknown FMI state {fmi_state!r}")
            parameters = self.interface.restore(state["parameters"])
            start_time = finite(state["start_time"], "start_time")
            now = finite(state["time"], "time")
            inputs = finite_list(state["inputs"], "inputs", len(self._inputs))
            block = None
            if state["block"] is not None:
                same = self._block is not None and parameters == self._parameters \
                    and start_time == self._start_time
                block = self._block.fresh() if same else \
                    self.block_type.from_parameters(parameters, start_time, self.work)
                block.from_state(copy.deepcopy(state["block"]), time=now)
            elif fmi_state == STEP_COMPLETE:
                raise ValueError(f"a state in {fmi_state} needs the block's state")
            outputs = None if block is None else self._evaluate(block, inputs)
        except (ValueError, TypeError, FmiError) as error:
            raise FmiError(f"invalid FMU state: {error}") from None
        self._fmi_state, self._parameters, self._block = fmi_state, parameters, block
        self._start_time, self._time = start_time, now
        self._inputs, self._outputs = inputs, outputs

    def _all_or_nothing(self, change) -> None:
        # run change(); if it is refused (FmiError), the instance is restored as it was
        saved = self._get_fmu_state()
        try:
            change()
        except FmiError:
            self._set_fmu_state(saved)
            raise

    @staticmethod
    def _fmu_state_to_bytes(state: dict) -> bytes:
        return json.dumps(state, allow_nan=False).encode("utf-8")

    @staticmethod
    def _fmu_state_from_bytes(data: bytes) -> dict:
        try:
            return json.loads(bytes(data).decode("utf-8"), parse_constant=_no_constant)
        except (ValueError, RecursionError) as error:
            raise FmiError(f"cannot deserialise the FMU state: {error}") from None


def _no_constant(name: str):
    raise ValueError(f"a serialized FMU state holds only finite numbers, not {name}")
