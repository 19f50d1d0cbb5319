"""FMU adapter of the improved disturbance observer (:mod:`components.runtime.idob`)."""

from .. import idob
from .base import ComponentSlave


class Idob(ComponentSlave):
    """FMI 2.0 co-simulation slave of :class:`components.runtime.idob.Idob`."""

    interface = idob.INTERFACE
    block_type = idob.Idob
