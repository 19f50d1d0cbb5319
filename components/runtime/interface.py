"""Block interfaces: the one table of every block's ports and parameters.

Each core block declares its inputs, outputs (with the inputs they depend on
at the same instant) and parameters (with defaults and descriptions) once,
as an :class:`Interface`. The FMU adapters register their variables and
write their modelDescription from it; the reference simulator orders its
blocks by the same dependencies. Standard library only.

Every runtime block follows one protocol, which the FMU adapters and the
reference simulator rely on:

- ``Block.from_parameters(values, t_start, work)`` builds it from parameter
  values (defaults for the rest); invalid values raise ``ValueError``; the
  block's bounded loops count their work on the
  :class:`~components.runtime.work.WorkMeter` ``work`` (issue 22);
- ``evaluate(inputs)`` returns the outputs (interface order) at the current
  communication point for the inputs (interface order), without
  committing anything, so it may be called any number of times;
- ``do_step(t, h, inputs, evaluated=None)`` commits the inputs held at ``t``
  and advances the block to ``t + h``; ``evaluated``, if given, is what
  ``evaluate`` returned for these inputs at ``t``, which the block reuses
  instead of computing it again (no hidden memo); a step that fails
  changes nothing;
- both check their inputs (:meth:`Interface.check_inputs`) and then call
  ``evaluate_trusted`` / ``do_step_trusted``, which a caller that has
  already checked them (the FMU adapter, at ``fmi2SetReal``) uses directly;
- ``tune(values)`` changes tunable parameters between steps (the table's
  ``tunable`` flag decides which; all of one call or none);
- ``reset()``, ``to_state()`` (plain Python values, a deep copy) and
  ``from_state(state, time=None)`` (validated, queued switches against the
  FMU's ``time`` when given; nothing changes if it is refused);
  ``fresh()``, a block of the same parameters in its initial state, which
  shares the design instead of computing it again.
"""

from __future__ import annotations

import copy
import math
from dataclasses import dataclass, field
from typing import Mapping

__all__ = ["Port", "Parameter", "Interface", "Block", "require_finite", "checked_limits"]


@dataclass(frozen=True)
class Port:
    """An input or output signal of a block.

    Attributes
    ----------
    name : str
        Variable name.
    description : str
        What the signal holds, with its unit.
    depends_on : tuple of str
        For outputs: the inputs this output depends on at the same instant
        (direct feedthrough). Empty for inputs.
    initial_parameters : tuple of str
        For outputs: the parameters its value at the start time depends on
        (with ``depends_on``, the InitialUnknowns dependencies).
    """

    name: str
    description: str
    depends_on: tuple[str, ...] = ()
    initial_parameters: tuple[str, ...] = ()


@dataclass(frozen=True)
class Parameter:
    """A parameter of a block.

    Attributes
    ----------
    name : str
        Variable name.
    default : float, int or bool
        Default value; its Python type is the parameter's type.
    description : str
        What the parameter means, with its unit.
    tunable : bool
        True if it may change between communication steps.
    minimum, maximum : int, optional
        Bounds of an Integer parameter (inclusive); every Integer has them,
        so that no value can make a call run for ever (DESIGN 11).
    """

    name: str
    default: float | int | bool
    description: str
    tunable: bool = False
    minimum: int | None = None
    maximum: int | None = None

    def __post_init__(self):
        if self.kind is int and (self.minimum is None or self.maximum is None):
            raise ValueError(f"Integer parameter {self.name} needs minimum and maximum")
        if self.kind is not int and (self.minimum is not None or self.maximum is not None):
            raise ValueError(f"only Integer parameters have bounds ({self.name})")

    @property
    def kind(self) -> type:
        """``float``, ``int`` or ``bool``."""
        return type(self.default)

    def coerce(self, value):
        """Convert ``value`` to this parameter's type, rejecting bad values.

        Raises
        ------
        TypeError
            If ``value`` cannot represent this parameter's type.
        ValueError
            If a Real is NaN or infinite.
        """
        kind = self.kind
        if kind is bool:
            if isinstance(value, (bool, int)) and value in (0, 1):
                return bool(value)
            raise TypeError(f"parameter {self.name} is a Boolean, got {value!r}")
        if kind is int:
            try:
                whole = not isinstance(value, bool) and float(value).is_integer()
            except (TypeError, ValueError, OverflowError):
                whole = False
            if not whole:
                raise TypeError(
                    f"parameter {self.name} is an Integer, got {value!r}")
            number = int(value)
            if not self.minimum <= number <= self.maximum:
                raise ValueError(f"parameter {self.name} must be in [{self.minimum}, "
                                 f"{self.maximum}], got {number}")
            return number
        try:
            number = float(value)
        except (TypeError, ValueError):
            raise TypeError(
                f"parameter {self.name} is a Real, got {value!r}") from None
        if not math.isfinite(number):
            raise ValueError(f"parameter {self.name} must be finite, got {number}")
        return number


@dataclass(frozen=True)
class Interface:
    """Ports and parameters of one block type."""

    name: str
    description: str
    inputs: tuple[Port, ...]
    outputs: tuple[Port, ...]
    parameters: tuple[Parameter, ...]
    _by_name: dict = field(init=False, repr=False, compare=False)
    #: the input and output names, in table order
    input_names: tuple = field(init=False, repr=False, compare=False)
    output_names: tuple = field(init=False, repr=False, compare=False)

    def __post_init__(self):
        names = [p.name for p in self.inputs + self.outputs + self.parameters]
        duplicates = {n for n in names if names.count(n) > 1}
        if duplicates:
            raise ValueError(f"{self.name}: duplicate variable names {sorted(duplicates)}")
        inputs = {p.name for p in self.inputs}
        parameters = {p.name for p in self.parameters}
        for port in self.outputs:
            unknown = set(port.depends_on) - inputs
            if unknown:
                raise ValueError(
                    f"{self.name}.{port.name} depends on unknown inputs {sorted(unknown)}")
            unknown = set(port.initial_parameters) - parameters
            if unknown:
                raise ValueError(f"{self.name}.{port.name} depends initially on "
                                 f"unknown parameters {sorted(unknown)}")
        object.__setattr__(self, "_by_name", {p.name: p for p in self.parameters})
        object.__setattr__(self, "input_names", tuple(p.name for p in self.inputs))
        object.__setattr__(self, "output_names", tuple(p.name for p in self.outputs))

    def parameter(self, name: str) -> Parameter:
        """The parameter called ``name``; ``KeyError`` names the block."""
        try:
            return self._by_name[name]
        except KeyError:
            raise KeyError(f"{self.name} has no parameter {name!r}; it has "
                           f"{sorted(self._by_name)}") from None

    def check_inputs(self, values) -> list[float]:
        """The inputs as floats, in interface order, each checked finite.

        Raises
        ------
        ValueError
            If the count is wrong or a value is NaN or infinite; the message
            names the block and the signal.
        """
        names = self.input_names
        if len(values) != len(names):
            raise ValueError(f"{self.name} needs {len(names)} inputs {names}, "
                             f"got {len(values)}")
        numbers = [float(value) for value in values]
        for name, number in zip(names, numbers):
            if number - number != 0.0:          # NaN or infinite
                require_finite(self.name, name, number)
        return numbers

    def restore(self, values) -> dict:
        """Parameter values of a restored state: every name, each of exactly its type.

        Unlike :meth:`resolve`, nothing falls back to a default and an
        Integer given as ``2.0`` or a Boolean given as ``1`` is refused.

        Raises
        ------
        ValueError
            Naming the missing, unknown or mistyped parameter.
        """
        if not isinstance(values, dict):
            raise ValueError(f"{self.name}: parameters must be a mapping, got "
                             f"{type(values).__name__}")
        names = [p.name for p in self.parameters]
        missing = [n for n in names if n not in values]
        unknown = sorted(set(values) - set(names))
        if missing or unknown:
            raise ValueError(f"{self.name}: parameters missing {missing}, unknown {unknown}")
        out = {}
        for p in self.parameters:
            value = values[p.name]
            exact = isinstance(value, bool) if p.kind is bool else \
                (isinstance(value, int) and not isinstance(value, bool)) if p.kind is int else \
                (isinstance(value, (int, float)) and not isinstance(value, bool))
            if not exact:
                raise ValueError(f"{self.name}: parameter {p.name} is a "
                                 f"{p.kind.__name__}, got {value!r}")
            try:
                out[p.name] = p.coerce(value)
            except TypeError as error:
                raise ValueError(str(error)) from None
        return out

    def defaults(self) -> dict:
        """A fresh dict of every parameter's default value."""
        return {p.name: p.default for p in self.parameters}

    def resolve(self, values: Mapping | None = None) -> dict:
        """Defaults overridden by ``values``, each checked and converted.

        Raises
        ------
        KeyError
            If ``values`` names a parameter the block does not have.
        TypeError, ValueError
            If a value does not fit its parameter.
        """
        resolved = self.defaults()
        for name, value in (values or {}).items():
            resolved[name] = self.parameter(name).coerce(value)
        return resolved


def require_finite(block: str, signal: str, value) -> float:
    """``float(value)``, or ``ValueError`` naming ``block.signal`` if not finite.

    Every runtime block passes its inputs through this, so no block silently
    propagates NaN or infinity.
    """
    number = float(value)
    if not math.isfinite(number):
        raise ValueError(f"{block}: input {signal} must be finite, got {number}")
    return number


def checked_limits(u_min, u_max) -> tuple[float, float]:
    """``(u_min, u_max)`` as floats; ``ValueError`` if not finite or ``u_min > u_max``."""
    if not (math.isfinite(u_min) and math.isfinite(u_max)):
        raise ValueError(f"u_min and u_max must be finite, got {u_min}, {u_max}")
    if u_min > u_max:
        raise ValueError(f"u_min must be <= u_max, got u_min={u_min} > u_max={u_max}")
    return float(u_min), float(u_max)


class Block:
    """Base of the runtime blocks: checked ``evaluate``/``do_step`` over trusted ones.

    Subclasses set ``interface`` and implement ``evaluate_trusted(inputs)``
    and ``do_step_trusted(t, h, inputs, evaluated)`` for a list of finite
    floats in interface order, and ``retune(values)`` if they have tunable
    parameters.
    """

    interface: Interface

    def evaluate(self, inputs=()) -> tuple:
        """Outputs at the current communication point; inputs checked first."""
        return self.evaluate_trusted(self.interface.check_inputs(inputs))

    def do_step(self, t: float, h: float, inputs=(), evaluated: tuple | None = None) -> None:
        """Commit the inputs held at ``t`` and advance to ``t + h``; inputs checked first."""
        self.do_step_trusted(t, h, self.interface.check_inputs(inputs), evaluated)

    def tune(self, values: Mapping) -> None:
        """Change tunable parameters between steps: all of them, or none.

        Raises
        ------
        ValueError
            If a parameter is fixed after initialisation (its table row is
            not ``tunable``) or a value is refused; nothing changes then.
        """
        fixed = sorted(n for n in values if not self.interface.parameter(n).tunable)
        if fixed:
            raise ValueError(f"{self.interface.name} parameters {fixed} are fixed after "
                             f"initialisation")
        if values:
            self.retune(dict(values))

    def retune(self, values: dict) -> None:
        """Apply checked tunable ``values`` (blocks with tunable parameters override it)."""
        raise ValueError(f"{self.interface.name} has no tunable parameters")

    def fresh(self) -> "Block":
        """A block of the same parameters in its initial state (what ``reset`` gives).

        Blocks whose design is costly (delayed LTI realisations, the DMC problem)
        override it to share that design instead of copying or redoing it.
        """
        new = copy.deepcopy(self)
        new.reset()
        return new
