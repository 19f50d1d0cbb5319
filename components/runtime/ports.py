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
library only.
"""

from __future__ import annotations

from . import plant
from .interface import Interface

__all__ = ["INTERFACE", "ROLES"]

#: the loop's names for the wrapped plant FMU's variables, in the order they are given
ROLES = ("u1", "u2", "y1", "y2")

INTERFACE = Interface(
    name="WrappedPlant",
    description="a plant FMU from another tool with the GrindingCircuit's disturbance and "
                "noise inputs",
    inputs=plant.INTERFACE.inputs,
    outputs=plant.INTERFACE.outputs,
    parameters=(),
)
