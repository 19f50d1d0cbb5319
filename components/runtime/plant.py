"""The 2x2 ball-mill grinding circuit (DESIGN section 4).

``y_i = sum_j g_ij (u_j + d_in_j) + d_out_i`` and ``y_i_meas = y_i + n_i``
with ``g_ij(s) = K (zero*s + 1) exp(-delay*s) / ((T1 s + 1)(T2 s + 1))`` (section 5's
form, :class:`ElementParameters`) or any stable ``N(s) exp(-delay*s) / D(s)`` with
``deg N <= deg D <= 8`` (DESIGN 13's coefficient form, :class:`RationalElement`; the
FMU's ``g11_num[1..9]``, ``g11_den[1..9]``, picked by :mod:`.coefficients`' rule).
All signals are deviations from the operating point: y1 product particle
size, y2 circulating load, u1 fresh ore feed rate, u2 dilution water flow.
``NOMINAL`` is the paper's first matrix (what the Idobs are designed on),
``REAL`` its second (the plant's default). Standard library and numpy only.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from .coefficients import coefficient_form, coefficient_parameters, coefficient_values
from .interface import Block, Interface, Parameter, Port
from .lti import DelayedLTI
from .polynomials import check_stable
from .realisation import strip_leading_zeros
from .state import entries

#: the fields of an element (:class:`ElementParameters`), in its order
FIELDS = ("K", "zero", "T1", "T2", "delay")

__all__ = ["ElementParameters", "RationalElement", "NOMINAL", "REAL", "ELEMENTS", "FIELDS",
           "element_transfer_function", "element_values", "elements_from_values",
           "describe_element", "GrindingCircuit", "INTERFACE"]


def _feedthrough(name: str) -> ValueError:
    """The refusal of a relative-degree-0 element without delay (native: element.c)."""
    return ValueError(f"{name}: without a delay an element of relative degree 0 passes u "
                      f"straight to y, but the plant's outputs declare no same-instant "
                      f"dependence on u; give {name}_delay > 0 or a lag")


@dataclass(frozen=True)
class ElementParameters:
    """``K (zero s + 1) exp(-delay s) / ((T1 s + 1)(T2 s + 1))``.

    Attributes
    ----------
    K : float
        Static gain.
    zero : float
        Numerator time constant in s; negative means a right-half-plane
        zero at ``-1/zero``.
    T1, T2 : float
        Lag time constants in s (>= 0; 0 drops the factor).
    delay : float
        Dead time in s (>= 0).
    """

    K: float
    zero: float
    T1: float
    T2: float
    delay: float

    def validate(self, name: str = "element") -> None:
        """Raise ``ValueError`` naming ``name`` if a value is not allowed."""
        for field_name in FIELDS:
            value = getattr(self, field_name)
            if not math.isfinite(value):
                raise ValueError(f"{name}_{field_name} must be finite, got {value}")
        for field_name in ("T1", "T2", "delay"):
            value = getattr(self, field_name)
            if value < 0.0:
                raise ValueError(
                    f"{name}_{field_name} must be >= 0 (a time constant or "
                    f"delay), got {value}")
        if self.T1 == 0.0 and self.T2 == 0.0 and self.zero != 0.0:
            raise ValueError(
                f"{name}: zero={self.zero} with T1 = T2 = 0 makes the element "
                f"improper")
        lags = int(self.T1 != 0.0) + int(self.T2 != 0.0)
        if lags == int(self.zero != 0.0) and self.delay == 0.0:
            raise _feedthrough(name)


@dataclass(frozen=True)
class RationalElement:
    """``N(s) exp(-delay s) / D(s)``: an element in DESIGN 13's coefficient form.

    Attributes
    ----------
    num, den : tuple of float
        ``N`` and ``D``, highest power first; ``deg N <= deg D <= 8``, ``D`` stable.
        ``N = (0,)`` is a zero element.
    delay : float
        Dead time in s (>= 0).
    """

    num: tuple
    den: tuple
    delay: float

    def validate(self, name: str = "element") -> None:
        """Raise ``ValueError`` naming ``name`` if the element is not allowed."""
        N, D = strip_leading_zeros(self.num), strip_leading_zeros(self.den)
        if not (np.all(np.isfinite(N)) and np.all(np.isfinite(D)) and
                math.isfinite(self.delay)):
            raise ValueError(f"{name}: the coefficients and the delay must be finite")
        if D[0] == 0.0:
            raise ValueError(f"{name}: the denominator D is the zero polynomial")
        if D.size > 9:
            raise ValueError(f"{name}: deg D = {D.size - 1} exceeds 8 (deg N <= deg D <= 8)")
        if N.size > D.size:
            raise ValueError(f"{name}: deg N = {N.size - 1} > deg D = {D.size - 1} makes "
                             f"the element improper")
        if self.delay < 0.0:
            raise ValueError(f"{name}_delay must be >= 0 (a time constant or delay), got "
                             f"{self.delay}")
        check_stable(D, name)
        if N.size == D.size and N[0] != 0.0 and self.delay == 0.0:
            raise _feedthrough(name)


ELEMENTS = ("g11", "g12", "g21", "g22")

NOMINAL = {
    "g11": ElementParameters(-0.5, -2.2, 1.2, 20.0, 8.5),
    "g12": ElementParameters(0.057, 70.0, 1.8, 17.0, 1.5),
    "g21": ElementParameters(2.67, 0.0, 14.0, 2.0, 6.0),
    "g22": ElementParameters(0.91, -4.8, 3.6, 2.2, 0.8),
}

REAL = {
    "g11": ElementParameters(-0.45, -1.8, 0.9, 17.0, 9.0),
    "g12": ElementParameters(0.06, 64.0, 2.0, 20.0, 1.8),
    "g21": ElementParameters(3.15, 0.0, 16.0, 2.5, 6.4),
    "g22": ElementParameters(1.05, -5.0, 4.0, 2.8, 1.1),
}


def element_transfer_function(p):
    """``(num, den, delay)`` of an element (either form), polynomials highest power first."""
    if isinstance(p, RationalElement):
        return np.array(p.num, float), np.array(p.den, float), p.delay
    num = p.K * np.array([p.zero, 1.0])
    den = np.polymul([p.T1, 1.0], [p.T2, 1.0])
    return num, den, p.delay


def element_values(element, prefix: str, head: str) -> dict[str, float]:
    """An element (either form) as FMU parameter values.

    Parameters
    ----------
    element : ElementParameters or RationalElement
    prefix : str
        The coefficient form's prefix: ``"g11"`` for the plant's element, ``"nominal"``
        for an Idob's model (:mod:`.coefficients`).
    head : str
        Before the section 5 names and ``delay``: ``"g11_"`` for the plant, ``""`` for an
        Idob.

    Returns
    -------
    dict
        ``<head>K ... <head>delay``, or ``<prefix>_num[i]``, ``<prefix>_den[i]`` and
        ``<head>delay``.
    """
    if isinstance(element, RationalElement):
        return {**coefficient_values(prefix, element.num, element.den),
                f"{head}delay": float(element.delay)}
    return {f"{head}{f}": float(getattr(element, f)) for f in FIELDS}


def elements_from_values(p, defaults) -> dict:
    """``g11 .. g22`` of resolved FMU parameters, each in the form :mod:`.coefficients`'
    rule picks (``ValueError`` names a contradiction); ``defaults`` are the FMU's."""
    elements = {}
    for name in ELEMENTS:
        form = coefficient_form(p, name, defaults, tuple(f"{name}_{f}" for f in FIELDS[:4]))
        elements[name] = ElementParameters(*(p[f"{name}_{f}"] for f in FIELDS)) \
            if form is None else RationalElement(*map(tuple, form), p[f"{name}_delay"])
    return elements


_FIELD_TEXT = {
    "K": "static gain",
    "zero": "numerator time constant in s (negative: right-half-plane zero)",
    "T1": "first lag time constant in s",
    "T2": "second lag time constant in s",
    "delay": "dead time in s",
}

INTERFACE = Interface(
    name="GrindingCircuit",
    description="2x2 grinding circuit with delays and right-half-plane zeros",
    inputs=(
        Port("u1", "fresh ore feed rate (deviation)"),
        Port("u2", "dilution water flow (deviation)"),
        Port("d_in1", "input disturbance added to u1"),
        Port("d_in2", "input disturbance added to u2"),
        Port("d_out1", "output disturbance added to y1"),
        Port("d_out2", "output disturbance added to y2"),
        Port("n1", "measurement noise added to y1_meas"),
        Port("n2", "measurement noise added to y2_meas"),
    ),
    outputs=(
        Port("y1", "product particle size (deviation), true", ("d_out1",)),
        Port("y2", "circulating load (deviation), true", ("d_out2",)),
        Port("y1_meas", "measured product particle size y1 + n1", ("d_out1", "n1")),
        Port("y2_meas", "measured circulating load y2 + n2", ("d_out2", "n2")),
    ),
    parameters=tuple(
        Parameter(f"{element}_{field_name}", float(getattr(REAL[element], field_name)),
                  f"{element} {_FIELD_TEXT[field_name]}")
        for element in ELEMENTS for field_name in FIELDS) + sum(
        (coefficient_parameters(element, f"{element} N(s) exp(-{element}_delay s)/D(s)")
         for element in ELEMENTS), ()),
)
_DEFAULTS = INTERFACE.defaults()


class GrindingCircuit(Block):
    """The plant as four exact delayed LTI elements.

    Parameters
    ----------
    elements : mapping of str to ElementParameters or RationalElement, optional
        ``g11 g12 g21 g22``; the real plant by default.
    work : WorkMeter, optional
        Where the elements count their work (:mod:`.work`).
    """

    interface = INTERFACE

    def __init__(self, elements=None, work=None):
        self.work = work
        elements = dict(REAL if elements is None else elements)
        missing = set(ELEMENTS) - set(elements)
        if missing:
            raise ValueError(f"missing plant elements {sorted(missing)}")
        self.elements = {}
        for name in ELEMENTS:
            p = elements[name]
            p.validate(name)
            self.elements[name] = p
        self._blocks = [[_element_block(f"g{i}{j}", elements[f"g{i}{j}"], work)
                         for j in (1, 2)] for i in (1, 2)]

    @classmethod
    def from_parameters(cls, values=None, t_start: float = 0.0,
                        work=None) -> "GrindingCircuit":
        """Build from FMU-style parameters ``g11_K ... g22_delay`` or ``g11_num[1..9] ...``."""
        return cls(elements_from_values(INTERFACE.resolve(values), _DEFAULTS), work)

    def reset(self) -> None:
        for row in self._blocks:
            for block in row:
                block.reset()

    def fresh(self) -> "GrindingCircuit":
        """The plant relaxed, sharing the four realisations."""
        new = object.__new__(GrindingCircuit)
        new.work, new.elements = self.work, self.elements
        new._blocks = [[block.fresh() for block in row] for row in self._blocks]
        return new

    def evaluate_trusted(self, inputs) -> tuple[float, float, float, float]:
        """``(y1, y2, y1_meas, y2_meas)`` at the current time.

        ``inputs`` are ``u1 u2 d_in1 d_in2 d_out1 d_out2 n1 n2`` in that
        order; only ``d_out`` and ``n`` act at the same instant.

        Raises
        ------
        ValueError
            If ``d_out`` or ``n`` drive an output to a non-finite value.
        """
        _, _, _, _, d_out1, d_out2, n1, n2 = inputs
        (b11, b12), (b21, b22) = self._blocks
        y1 = b11.output() + b12.output() + d_out1
        y2 = b21.output() + b22.output() + d_out2
        outputs = y1, y2, y1 + n1, y2 + n2
        if any(v - v != 0.0 for v in outputs):
            raise ValueError(f"GrindingCircuit: the inputs d_out1 = {d_out1}, d_out2 = "
                             f"{d_out2}, n1 = {n1}, n2 = {n2} make an output non-finite")
        return outputs

    def do_step_trusted(self, t: float, h: float, inputs, evaluated=None) -> None:
        """Hold ``u + d_in`` over ``[t, t + h]`` and propagate exactly.

        Nothing changes if the step fails (the four elements are stepped
        into temporaries and committed together).

        Raises
        ------
        ValueError
            Naming the inputs if an output at ``t + h`` would not be finite.
        """
        u1, u2, d_in1, d_in2 = inputs[:4]
        w1, w2 = u1 + d_in1, u2 + d_in2
        t_next = t + h
        try:
            stepped = [(row[0].stepped(w1, t, t_next), row[1].stepped(w2, t, t_next))
                       for row in self._blocks]
            if any((a[-1] + b[-1]) - (a[-1] + b[-1]) != 0.0 for a, b in stepped):
                raise ValueError("an output is not finite")
        except ValueError as error:
            raise ValueError(f"GrindingCircuit: the step to t = {t_next} with u1 = {u1}, "
                             f"u2 = {u2}, d_in1 = {d_in1}, d_in2 = {d_in2} is refused: "
                             f"{error}") from None
        for row, pair in zip(self._blocks, stepped):
            row[0].commit(pair[0])
            row[1].commit(pair[1])

    def to_state(self) -> dict:
        return {f"g{i + 1}{j + 1}": self._blocks[i][j].to_state()
                for i in range(2) for j in range(2)}

    def from_state(self, state: dict, time: float | None = None) -> None:
        """Restore :meth:`to_state`; ``ValueError`` names a bad entry (nothing changes).

        Given the FMU's ``time``, every queued switch must lie in ``(time,
        time + delay]`` of its element (as native ``model_load`` checks).
        """
        state = entries(state, ELEMENTS, "plant")
        fresh = [[block.fresh() for block in row] for row in self._blocks]
        for i in range(2):
            for j in range(2):
                name = f"g{i + 1}{j + 1}"
                fresh[i][j].from_state(state[name], name, time)
        self._blocks = fresh


def describe_element(name: str, p) -> str:
    """An element's parameters before a refusal (the native element.c's words)."""
    if isinstance(p, RationalElement):
        return f"{name} in coefficient form with {name}_delay = {p.delay}"
    return ", ".join(f"{name}_{f} = {getattr(p, f)}" for f in FIELDS)


def _element_block(name: str, p, work=None) -> DelayedLTI:
    """The exact block of one element; ``ValueError`` names its parameters."""
    try:
        return DelayedLTI(*element_transfer_function(p), work)
    except ValueError as error:
        raise ValueError(f"{describe_element(name, p)}: {error}") from None

