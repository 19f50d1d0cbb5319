"""PlantPorts: where the loop's disturbances and noise meet a plant FMU that has none of its own.

A plant FMU from another tool (issue 17) has inputs ``u`` and outputs ``y`` only.
The loop puts this block on both of its sides, as the GrindingCircuit FMU adds them
inside (DESIGN 5)::

    v_i = u_i + d_in_i           (to the plant FMU's inputs)
    y_i = yp_i + d_out_i         (yp: the plant FMU's outputs)
    y_i_meas = y_i + n_i

Each output depends on its inputs at the same instant and on nothing else: the
Gauss-Seidel schedule (:mod:`components.schedule`) reads ``v`` after the Idobs and
``y`` after the plant FMU, so the loop equals the GrindingCircuit loop. A host that
steps in Jacobi fashion (libcosim) delays ``v`` and ``y`` by one step each. Only the
native FMU exists (``components/native/ports.c``, :func:`components.native.build.adapter_fmu`).
Standard library only.
"""

from __future__ import annotations

from .interface import Interface, Port

__all__ = ["INTERFACE"]

INTERFACE = Interface(
    name="PlantPorts",
    description="disturbances and noise around a plant FMU that has none of its own",
    inputs=tuple(Port(name, text) for name, text in (
        ("u1", "control input 1 from the loop"), ("u2", "control input 2 from the loop"),
        ("d_in1", "input disturbance added to u1"), ("d_in2", "input disturbance added to u2"),
        ("yp1", "output 1 of the plant FMU"), ("yp2", "output 2 of the plant FMU"),
        ("d_out1", "output disturbance added to y1"), ("d_out2", "output disturbance added to y2"),
        ("n1", "measurement noise added to y1"), ("n2", "measurement noise added to y2"))),
    outputs=(Port("v1", "u1 + d_in1: input 1 of the plant FMU", ("u1", "d_in1")),
             Port("v2", "u2 + d_in2: input 2 of the plant FMU", ("u2", "d_in2")),
             Port("y1", "yp1 + d_out1: the loop's output 1", ("yp1", "d_out1")),
             Port("y2", "yp2 + d_out2: the loop's output 2", ("yp2", "d_out2")),
             Port("y1_meas", "y1 + n1: measured output 1", ("yp1", "d_out1", "n1")),
             Port("y2_meas", "y2 + n2: measured output 2", ("yp2", "d_out2", "n2"))),
    parameters=(),
)

