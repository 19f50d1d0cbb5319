"""WrappedPlant: the interface of a plant FMU from elsewhere inside our plant's ports.

A plant FMU from another tool (issue 17) has inputs ``u`` and outputs ``y`` only. The
WrappedPlant FMU (:mod:`components.native.wrapper`, ``components/native/wrapper.c``)
holds it under ``resources/`` and gives it the GrindingCircuit's ports (DESIGN 4), so
the loop's disturbances and noise enter as they do in our plant::

    v_i = u_i + d_in_i           (the plant FMU's inputs over each step)
    y_i = yp_i + d_out_i         (yp: the plant FMU's outputs)
    y_i_meas = y_i + n_i

The sums happen inside one FMU, so every host (the master in either order, libcosim,
ecos) sees the same loop as with our plant. Only the native FMU exists. Standard
library only here (the GrindingCircuit's table it takes the port names from is numpy's).
"""

from __future__ import annotations

from . import plant
from .interface import Interface, Port

__all__ = ["INTERFACE", "ROLES"]

#: the loop's names for the wrapped plant FMU's variables, in the order they are given
ROLES = ("u1", "u2", "y1", "y2")

def _ports():
    """The GrindingCircuit's ports (names, dependencies), described for any plant."""
    text = {"u": "control input {i} (to the plant FMU's input for u{i}, plus d_in{i})",
            "d_in": "input disturbance added to u{i}",
            "d_out": "output disturbance added to y{i}",
            "n": "measurement noise added to y{i}_meas"}
    inputs = tuple(Port(p.name, text[p.name.rstrip("12")].format(i=p.name[-1]))
                   for p in plant.INTERFACE.inputs)
    outputs = tuple(Port(p.name, (f"measured output {p.name[1]}: y{p.name[1]} + n{p.name[1]}"
                                  if p.name.endswith("meas") else
                                  f"output {p.name[1]}: the plant FMU's output for y{p.name[1]}"
                                  f", plus d_out{p.name[1]}"), p.depends_on)
                    for p in plant.INTERFACE.outputs)
    return inputs, outputs


_INPUTS, _OUTPUTS = _ports()
INTERFACE = Interface(
    name="WrappedPlant",
    description="a plant FMU from another tool (under resources/plant/) with the "
                "GrindingCircuit's disturbance and noise inputs",
    inputs=_INPUTS,
    outputs=_OUTPUTS,
    parameters=(),
)
