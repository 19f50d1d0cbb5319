"""The parts of each FMU's modelDescription that pythonfmu does not write.

From the block's :class:`~components.runtime.interface.Interface`: the output
``dependencies`` (direct feedthrough at the same instant), the
``InitialUnknowns`` with the parameters each output's start value depends
on, and the ``min``/``max`` bounds of every Integer parameter (DESIGN 11).
Standard library only.
"""

from __future__ import annotations

from xml.etree.ElementTree import Element, SubElement

from ..interface import Interface

__all__ = ["add_model_structure"]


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
