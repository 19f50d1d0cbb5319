"""FMU adapter of the excitation source (:mod:`components.runtime.signals`)."""

from .. import signals
from .base import ComponentSlave


class Excitation(ComponentSlave):
    """FMI 2.0 co-simulation slave of :class:`components.runtime.signals.Excitation`."""

    interface = signals.INTERFACE
    block_type = signals.Excitation
