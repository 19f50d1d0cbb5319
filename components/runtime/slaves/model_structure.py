"""Each FMU's variables and the parts of its modelDescription that pythonfmu does not write.

:func:`interface_variables` gives the pythonfmu variables of a table, one per
row (inputs, outputs, parameters: the value references follow that order).

From the block's :class:`~components.runtime.interface.Interface`: the output
``dependencies`` (direct feedthrough at the same instant), the
``InitialUnknowns`` with the parameters each output's start value depends
on, and the ``min``/``max`` bounds of every Integer parameter (DESIGN 11).
Standard library only.
"""

from __future__ import annotations

from xml.etree.ElementTree import Element, SubElement

from pythonfmu import Boolean, Fmi2Causality, Integer, Real
from pythonfmu.enums import Fmi2Initial, Fmi2Variability

from ..interface import Interface

__all__ = ["add_model_structure", "interface_variables"]


def interface_variables(interface: Interface):
    """Yield ``(pythonfmu variable, slot, type)`` for every row of ``interface``.

    ``slot`` is ``("input", index)``, ``("output", index)`` or
    ``("parameter", name)``; the type is ``float``, ``int`` or ``bool``.
    """
    for k, port in enumerate(interface.inputs):
        yield (Real(port.name, causality=Fmi2Causality.input,
                    variability=Fmi2Variability.continuous, description=port.description,
                    start=0.0), ("input", k), float)
    for k, port in enumerate(interface.outputs):
        yield (Real(port.name, causality=Fmi2Causality.output,
                    variability=Fmi2Variability.continuous, initial=Fmi2Initial.calculated,
                    description=port.description), ("output", k), float)
    for p in interface.parameters:
        kind = {float: Real, int: Integer, bool: Boolean}[p.kind]
        variability = Fmi2Variability.tunable if p.tunable else Fmi2Variability.fixed
        yield (kind(p.name, causality=Fmi2Causality.parameter, variability=variability,
                    initial=Fmi2Initial.exact, description=p.description, start=p.default),
               ("parameter", p.name), p.kind)


def add_model_structure(root: Element, interface: Interface) -> Element:
    """Complete pythonfmu's ``fmiModelDescription`` element ``root`` in place.

    Parameters
    ----------
    root : Element
        The modelDescription pythonfmu wrote for a slave registered from
        ``interface`` (one variable per table row, in table order).
    interface : Interface
        The block's variable table.

    Returns
    -------
    Element
        ``root``.
    """
    variables = list(root.find("ModelVariables"))
    index = {v.get("name"): k + 1 for k, v in enumerate(variables)}
    structure = root.find("ModelStructure")
    outputs = structure.find("Outputs")
    for unknown, port in zip(outputs.findall("Unknown"), interface.outputs):
        deps = [index[name] for name in port.depends_on]
        unknown.set("dependencies", " ".join(map(str, deps)))
        unknown.set("dependenciesKind", " ".join(["dependent"] * len(deps)))
    for variable in variables:
        integer = variable.find("Integer")
        if integer is not None and variable.get("causality") == "parameter":
            p = interface.parameter(variable.get("name"))
            integer.set("min", str(p.minimum))
            integer.set("max", str(p.maximum))
    initial = SubElement(structure, "InitialUnknowns")
    for port in interface.outputs:
        deps = sorted(index[name] for name in port.depends_on + port.initial_parameters)
        SubElement(initial, "Unknown", index=str(index[port.name]),
                   dependencies=" ".join(map(str, deps)))
    return root
