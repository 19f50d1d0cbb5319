"""FMU adapter of the 2x2 grinding-circuit plant (:mod:`components.runtime.plant`)."""

from .. import plant
from .base import ComponentSlave


class GrindingCircuit(ComponentSlave):
    """FMI 2.0 co-simulation slave of :class:`components.runtime.plant.GrindingCircuit`."""

    interface = plant.INTERFACE
    block_type = plant.GrindingCircuit
