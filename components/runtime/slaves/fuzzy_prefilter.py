"""FMU adapter of the sampled fuzzy PI prefilter (:mod:`components.runtime.fuzzy_pi`)."""

from .. import fuzzy_pi
from .base import ComponentSlave


class FuzzyPrefilter(ComponentSlave):
    """FMI 2.0 co-simulation slave of :class:`components.runtime.fuzzy_pi.FuzzyPI`."""

    interface = fuzzy_pi.INTERFACE
    block_type = fuzzy_pi.FuzzyPI
