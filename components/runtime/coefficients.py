"""The coefficient form of a delayed rational model as FMU parameters (DESIGN 13).

A model ``N(s) e^{-delay s} / D(s)`` with ``deg N <= deg D <= 8`` is given to an
FMU as the structured parameters ``<prefix>_num[1..9]`` and ``<prefix>_den[1..9]``:
nine coefficients each, highest power first as in ``scipy.signal`` (leading zeros
are dropped, so ``[0, ..., 0, T, 1]`` is ``T s + 1``). The section 5 parameters
``K, zero, T1, T2`` remain; the rule that picks the form is:

- every ``<prefix>_den[i]`` is 0 (the default): the section 5 form, and every
  ``<prefix>_num[i]`` must be 0 too;
- some ``<prefix>_den[i]`` is nonzero: the coefficient form, and ``K, zero, T1,
  T2`` must keep their defaults.

A setting that breaks the rule is an error naming both parameters. ``delay`` is
shared by both forms. Standard library only.
"""

from __future__ import annotations

from typing import Mapping

from .interface import Parameter

__all__ = ["COEFFICIENTS", "coefficient_names", "coefficient_parameters", "coefficient_form",
           "coefficient_values"]

#: coefficients per polynomial: degree 8 at most (DESIGN 13)
COEFFICIENTS = 9
#: the section 5 parameters the coefficient form replaces
SECTION5 = ("K", "zero", "T1", "T2")


def coefficient_names(prefix: str) -> tuple[tuple[str, ...], tuple[str, ...]]:
    """``(num names, den names)``: ``<prefix>_num[1..9]`` and ``<prefix>_den[1..9]``."""
    return tuple(tuple(f"{prefix}_{part}[{i}]" for i in range(1, COEFFICIENTS + 1))
                 for part in ("num", "den"))


def coefficient_parameters(prefix: str, what: str) -> tuple[Parameter, ...]:
    """The 18 interface rows of the coefficient form of ``what`` (e.g. "the nominal model").

    Parameters
    ----------
    prefix : str
        Name prefix, e.g. ``"nominal"`` or ``"g11"``.
    what : str
        The model, as the descriptions name it.

    Returns
    -------
    tuple of Parameter
        The numerator's nine rows, then the denominator's; every default 0.
    """
    rows = []
    for names, part in zip(coefficient_names(prefix), ("numerator N", "denominator D")):
        for i, name in enumerate(names):
            power = COEFFICIENTS - 1 - i
            rows.append(Parameter(
                name, 0.0, f"{what}: coefficient of s^{power} of the {part}, highest "
                f"power first; any {prefix}_den[i] != 0 selects this form over K, zero, "
                f"T1, T2"))
    return tuple(rows)


def coefficient_form(values: Mapping, prefix: str, defaults: Mapping,
                     section5: tuple[str, ...] = SECTION5):
    """The model's ``(num, den)`` if ``values`` select the coefficient form, else None.

    Parameters
    ----------
    values : mapping
        Parameter name -> value, every parameter present (resolved).
    prefix : str
        As in :func:`coefficient_names`.
    defaults : mapping
        Parameter name -> default, for the section 5 parameters.
    section5 : tuple of str
        The names of the section 5 parameters in ``values`` (``K, zero, T1, T2``
        or, for a plant element, ``g11_K, ...``).

    Returns
    -------
    (list of float, list of float) or None

    Raises
    ------
    ValueError
        Naming both parameters of a contradictory setting: a numerator coefficient
        without a denominator, or a section 5 parameter changed from its default
        while the coefficient form is selected.
    """
    num_names, den_names = coefficient_names(prefix)
    num = [float(values[n]) for n in num_names]
    den = [float(values[n]) for n in den_names]
    chosen = next((n for n, c in zip(den_names, den) if c != 0.0), None)
    if chosen is None:
        given = next((n for n, c in zip(num_names, num) if c != 0.0), None)
        if given is not None:
            raise ValueError(f"{given} = {values[given]} is set but every {prefix}_den[i] "
                             f"is 0: the coefficient form needs its denominator")
        return None
    for name in section5:
        if float(values[name]) != float(defaults[name]):
            raise ValueError(f"{name} = {values[name]} contradicts {chosen} = "
                             f"{values[chosen]}: the coefficient form ({prefix}_num, "
                             f"{prefix}_den) replaces {', '.join(section5)}; leave "
                             f"{name} at its default {defaults[name]}")
    return num, den


def coefficient_values(prefix: str, num, den) -> dict[str, float]:
    """The parameter values that give the model ``num/den`` in the coefficient form.

    Parameters
    ----------
    prefix : str
        As in :func:`coefficient_names`.
    num, den : sequence of float
        ``N`` and ``D``, highest power first, at most nine coefficients each.

    Returns
    -------
    dict
        ``<prefix>_num[i]`` and ``<prefix>_den[i]`` -> value for every ``i``; the
        coefficients are right-aligned (the last one is the constant term).

    Raises
    ------
    ValueError
        If a polynomial has more than nine coefficients or ``den`` is all zero (which
        would select the section 5 form).
    """
    values = {}
    for names, part, c in zip(coefficient_names(prefix), ("num", "den"), (num, den)):
        c = [float(v) for v in c]
        if len(c) > COEFFICIENTS:
            raise ValueError(f"{prefix}_{part}: {len(c)} coefficients, at most {COEFFICIENTS}")
        c = [0.0] * (COEFFICIENTS - len(c)) + c
        values.update(zip(names, c))
    if not any(values[n] for n in coefficient_names(prefix)[1]):
        raise ValueError(f"{prefix}_den: the zero polynomial selects no coefficient form")
    return values
