"""A process described in one TOML file: its signals, its nominal 2x2 model and, optionally,
the "real" plant of the mismatch study and the Monte Carlo spread (DESIGN 13).

Each element ``g11 g12 g21 g22`` is written in one of two forms:

- section 5's ``K, zero, T1, T2, delay``: ``K (zero s + 1) e^{-delay s} / ((T1 s + 1)(T2 s + 1))``
  (``zero``, ``T1``, ``T2`` default to 0, ``delay`` too);
- DESIGN 13's ``num, den, delay``: ``N(s) e^{-delay s} / D(s)``, highest power first as in
  ``scipy.signal``, ``deg N <= deg D <= 8``.

The rule that picks the form: a table with ``num`` or ``den`` is in coefficient form and
must have both and none of ``K zero T1 T2``; any other table is in section 5's form and
must have ``K``. A table that names keys of both forms is refused, naming one key of each.

Every element must be stable (every root of ``D`` in the open left half-plane) and one of
relative degree 0 needs a delay (section 4). The diagonal nominal elements are the Idobs'
models: ``K != 0`` and Eq. (1)'s rules (no zero on the imaginary axis), checked by
:func:`~components.runtime.idob_design.design_eq1`. An off-diagonal element may be zero
(``K = 0``, or ``num = [0]``): a SISO process is the 2x2 with both off-diagonal elements
zero. Without a ``[real]`` table the real plant is the nominal one.

A malformed file raises :class:`PlantFileError`, naming the file, the key and the rule.
Standard library (``tomllib``) and numpy only.
"""

from __future__ import annotations

import math
import re
import tomllib
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from .runtime.idob_design import MAX_DEGREE, design_eq1
from .runtime.polynomials import check_stable
from .runtime.plant import (
    ELEMENTS, FIELDS, ElementParameters, RationalElement, element_transfer_function,
    element_values,
)

__all__ = ["PlantFileError", "Element", "Signal", "Plant", "load_plant", "plant_from_text",
           "PLANTS", "DEFAULT_PLANT"]

#: the shipped plant files
PLANTS = Path(__file__).resolve().parents[1] / "plants"
#: the paper's grinding circuit, the default everywhere
DEFAULT_PLANT = PLANTS / "grinding_circuit.toml"

_TOP = ("name", "title", "source", "signals", "nominal", "real", "monte_carlo")
_PAPER_FORM = FIELDS
_COEFFICIENT_FORM = ("num", "den", "delay")


class PlantFileError(ValueError):
    """A plant file that breaks a rule; the message names the file, the key and the rule."""


@dataclass(frozen=True)
class Element:
    """One element ``N(s) e^{-delay s} / D(s)``; ``parameters`` when given in section 5's form."""

    num: tuple[float, ...]
    den: tuple[float, ...]
    delay: float
    parameters: ElementParameters | None = None

    @property
    def is_zero(self) -> bool:
        """Whether the element is identically zero (no coupling)."""
        return not any(self.num)

    @property
    def gain(self) -> float:
        """``g(0) = N(0) / D(0)``: its sign is the loop's direction."""
        return self.num[-1] / self.den[-1]

    @property
    def runtime(self):
        """The element as the runtime and the analysis take it: its section 5
        :class:`ElementParameters`, or a :class:`RationalElement` in coefficient form."""
        if self.parameters is not None:
            return self.parameters
        return RationalElement(tuple(self.num), tuple(self.den), self.delay)


@dataclass(frozen=True)
class Signal:
    """An input or output of the process: its name, unit and what it is."""

    name: str
    unit: str = ""
    description: str = ""


@dataclass(frozen=True)
class Plant:
    """A plant file, read and checked: ``nominal`` and ``real`` map ``g11 .. g22`` to elements."""

    path: Path
    name: str
    title: str
    source: str
    inputs: tuple[Signal, Signal]
    outputs: tuple[Signal, Signal]
    nominal: dict[str, Element]
    real: dict[str, Element]
    spread: float | None
    real_given: bool = False        # False: no [real] table, the real plant is the nominal

    def paper_parameters(self, which: str = "nominal") -> dict[str, ElementParameters] | None:
        """``{g11: ElementParameters ...}`` if every element of ``which`` is in section 5's
        form (what the loop FMUs take), else ``None``; every other block and study takes
        either form (:meth:`elements`)."""
        elements = getattr(self, which)
        found = {k: e.parameters for k, e in elements.items()}
        return found if all(p is not None for p in found.values()) else None

    def elements(self, which: str = "nominal") -> dict:
        """``{g11: element ...}`` of ``which`` (``"nominal"`` or ``"real"``), each in its own
        form (:attr:`Element.runtime`)."""
        return {name: element.runtime for name, element in getattr(self, which).items()}

    def robust_family(self) -> dict[int, list] | None:
        """Loop -> the elements the robust bound of ``g_ii`` is taken against: ``None`` (the
        real plant's, or none) unless the file states a spread and no ``[real]`` table,
        then the corners of that spread (:func:`components.spread.corners`)."""
        if self.real_given or self.spread is None:
            return None
        from .spread import corners
        return {i: corners(self.nominal[f"g{i}{i}"].runtime, self.spread) for i in (1, 2)}

    def robust_source(self) -> str:
        """What the robust bound is taken against (:meth:`robust_family`), as a clause."""
        if self.real_given:
            return "the real plant is the file's [real] table"
        if self.spread is not None:
            return (f"no [real] table: the real plant is the nominal one, and the robust bound "
                    f"is taken against the corners of the stated spread (each parameter times "
                    f"1 +- {self.spread:g}; in coefficient form the gain, the time scale and "
                    f"the delay)")
        return ("no [real] table and no spread: the real plant is the nominal one, so the "
                "robust bound is 0")

    def plant_values(self, which: str = "real") -> dict[str, float]:
        """The GrindingCircuit FMU's parameters that make it the ``which`` plant.

        Each element in its own form: ``g11_K ... g11_delay``, or ``g11_num[1..9]``,
        ``g11_den[1..9]`` and ``g11_delay`` (:mod:`components.runtime.coefficients`).
        """
        values = {}
        for name, element in self.elements(which).items():
            values.update(element_values(element, name, f"{name}_"))
        return values

    def idob_values(self, loop: int) -> dict[str, float]:
        """The Idob FMU's model parameters for loop ``loop`` (1 or 2): the nominal ``g_ii``."""
        return element_values(self.nominal[f"g{loop}{loop}"].runtime, "nominal", "")


def _number(where: str, key: str, value, low: float | None = None) -> float:
    try:
        number = float(value) if isinstance(value, (int, float)) else math.nan
    except OverflowError:                # an integer beyond a double
        number = math.inf
    if isinstance(value, bool) or not math.isfinite(number):
        raise PlantFileError(f"{where} {key}: must be a finite number, got {str(value)[:40]}")
    value = number
    if low is not None and value < low:
        raise PlantFileError(f"{where} {key}: must be >= {low:g}, got {value!r}")
    return float(value)


def _coefficients(where: str, key: str, value) -> np.ndarray:
    if not isinstance(value, list) or not value:
        raise PlantFileError(f"{where} {key}: must be a list of numbers, highest power first "
                             f"(as scipy.signal), got {value!r}")
    c = np.trim_zeros(np.array([_number(where, f"{key}[{k}]", v)
                                for k, v in enumerate(value)]), "f")
    return c if c.size else np.zeros(1)


def _element(where: str, table, diagonal: bool, nominal: bool) -> Element:
    """The element of the table at ``where`` (e.g. ``"x.toml [nominal.g11]"``), checked."""
    if not isinstance(table, dict):
        raise PlantFileError(f"{where}: must be a table of {', '.join(_PAPER_FORM)} or of "
                             f"{', '.join(_COEFFICIENT_FORM)}")
    coefficient = [k for k in ("num", "den") if k in table]
    paper = [k for k in ("K", "zero", "T1", "T2") if k in table]
    if coefficient and paper:
        raise PlantFileError(f"{where}: {paper[0]!r} and {coefficient[0]!r} are both given: an "
                             f"element is either K, zero, T1, T2, delay or num, den, delay")
    allowed = _COEFFICIENT_FORM if coefficient else _PAPER_FORM
    unknown = sorted(set(table) - set(allowed))
    if unknown:
        raise PlantFileError(f"{where}: unknown key {unknown[0]!r} (allowed: {', '.join(allowed)})")
    delay = _number(where, "delay", table.get("delay", 0.0), 0.0)
    parameters = None
    if coefficient:
        missing = [k for k in ("num", "den") if k not in table]
        if missing:
            raise PlantFileError(f"{where}: {missing[0]!r} is missing (num and den go together)")
        num, den = (_coefficients(where, k, table[k]) for k in ("num", "den"))
    else:
        if "K" not in table:
            raise PlantFileError(f"{where}: 'K' is missing (or give num, den, delay)")
        values = {k: _number(where, k, table.get(k, 0.0), 0.0 if k in ("T1", "T2") else None)
                  for k in ("K", "zero", "T1", "T2")}
        parameters = ElementParameters(values["K"], values["zero"], values["T1"], values["T2"],
                                       delay)
        num, den, _ = element_transfer_function(parameters)
        num, den = np.trim_zeros(num, "f"), np.trim_zeros(den, "f")
        num = num if num.size else np.zeros(1)
    if not np.any(den):
        raise PlantFileError(f"{where} den: must not be zero")
    if den.size - 1 > MAX_DEGREE or num.size > den.size:
        raise PlantFileError(f"{where}: needs deg N <= deg D <= {MAX_DEGREE}, got deg N = "
                             f"{num.size - 1}, deg D = {den.size - 1}")
    try:                            # the FMUs' own rule (a repeated root by its cluster)
        check_stable(den, where)    # a zero element's too: the plant FMU realises it
    except ValueError as error:
        raise PlantFileError(f"{error} (DESIGN 13)") from None
    element = Element(tuple(map(float, num)), tuple(map(float, den)), delay, parameters)
    if element.is_zero:
        if diagonal and nominal:
            raise PlantFileError(f"{where}: a diagonal nominal element must not be zero: the "
                                 f"Idob divides by it (F_y = q / g_n)")
        return element
    if num.size == den.size and delay == 0.0:
        raise PlantFileError(f"{where}: an element of relative degree 0 needs delay > 0 "
                             f"(DESIGN 4: no algebraic loop through the plant)")
    if diagonal and nominal:
        try:
            design_eq1(num, den, delay, name=where)
        except ValueError as error:
            raise PlantFileError(str(error)) from None
    return element


def _signals(where: str, value) -> tuple[Signal, Signal]:
    if not isinstance(value, list) or len(value) != 2 or not all(isinstance(s, dict) for s in value):
        raise PlantFileError(f"{where}: must be a list of two tables {{name, unit, description}}")
    out = []
    for k, item in enumerate(value):
        unknown = sorted(set(item) - {"name", "unit", "description"})
        if unknown:
            raise PlantFileError(f"{where}[{k}]: unknown key {unknown[0]!r} "
                                 f"(allowed: name, unit, description)")
        if not isinstance(item.get("name"), str) or not item["name"]:
            raise PlantFileError(f"{where}[{k}] name: must be a non-empty string")
        for key in ("unit", "description"):
            if not isinstance(item.get(key, ""), str):
                raise PlantFileError(f"{where}[{k}] {key}: must be a string")
        out.append(Signal(item["name"], item.get("unit", ""), item.get("description", "")))
    if out[0].name == out[1].name:
        raise PlantFileError(f"{where}: both are named {out[0].name!r}")
    return out[0], out[1]


def _matrix(file: str, data: dict, which: str) -> dict[str, Element]:
    table = data[which]
    if not isinstance(table, dict):
        raise PlantFileError(f"{file} [{which}]: must be a table of the elements {ELEMENTS}")
    unknown = sorted(set(table) - set(ELEMENTS))
    if unknown:
        raise PlantFileError(f"{file} [{which}]: unknown element {unknown[0]!r} "
                             f"(allowed: {', '.join(ELEMENTS)})")
    missing = [e for e in ELEMENTS if e not in table]
    if missing:
        raise PlantFileError(f"{file} [{which}]: the element {missing[0]!r} is missing (give "
                             f"every element of the 2x2; K = 0 for no coupling)")
    return {e: _element(f"{file} [{which}.{e}]", table[e], e[1] == e[2], which == "nominal")
            for e in ELEMENTS}


def load_plant(path=DEFAULT_PLANT) -> Plant:
    """Read and check the plant file ``path``.

    Raises
    ------
    PlantFileError
        If the file is missing, is not TOML, or breaks a rule of the module docstring;
        the message names the file, the key and the rule.
    """
    path = Path(path)
    try:
        text = path.read_text(encoding="utf-8")
    except FileNotFoundError:
        raise PlantFileError(f"{path}: no such plant file") from None
    except UnicodeDecodeError as error:
        raise PlantFileError(f"{path}: not a TOML file: {error}") from None
    return plant_from_text(text, path)


def plant_from_text(text: str, path) -> Plant:
    """The plant file ``text`` (named ``path`` in its messages and kept as its path), checked.

    Raises
    ------
    PlantFileError
        As :func:`load_plant`.
    """
    path = Path(path)
    file = str(path)
    try:
        data = tomllib.loads(text)
    except tomllib.TOMLDecodeError as error:
        raise PlantFileError(f"{file}: not a TOML file: {error}") from None
    unknown = sorted(set(data) - set(_TOP))
    if unknown:
        raise PlantFileError(f"{file}: unknown key {unknown[0]!r} (allowed: {', '.join(_TOP)})")
    for key in ("name", "signals", "nominal"):
        if key not in data:
            raise PlantFileError(f"{file}: {key!r} is missing")
    name = data["name"]
    if not isinstance(name, str) or not re.fullmatch(r"[A-Za-z0-9_-]+", name):
        raise PlantFileError(f"{file} name: must be letters, digits, '_' or '-' (it names the "
                             f"results folder), got {name!r}")
    signals = data["signals"]
    if not isinstance(signals, dict) or sorted(signals) != ["inputs", "outputs"]:
        raise PlantFileError(f"{file} [signals]: must have exactly 'inputs' and 'outputs'")
    nominal = _matrix(file, data, "nominal")
    real = _matrix(file, data, "real") if "real" in data else dict(nominal)
    spread = None
    if "monte_carlo" in data:
        table = data["monte_carlo"]
        if not isinstance(table, dict) or sorted(table) != ["spread"]:
            raise PlantFileError(f"{file} [monte_carlo]: must have exactly 'spread'")
        spread = _number(f"{file} [monte_carlo]", "spread", table["spread"], 0.0)
        if not spread < 1.0:
            raise PlantFileError(f"{file} [monte_carlo] spread: must be in [0, 1) (every "
                                 f"parameter times U[1 - spread, 1 + spread]), got {spread}")
    for key in ("title", "source"):
        if not isinstance(data.get(key, ""), str):
            raise PlantFileError(f"{file} {key}: must be a string")
    return Plant(path, name, data.get("title", name), data.get("source", ""),
                 _signals(f"{file} [signals] inputs", signals["inputs"]),
                 _signals(f"{file} [signals] outputs", signals["outputs"]),
                 nominal, real, spread, "real" in data)
