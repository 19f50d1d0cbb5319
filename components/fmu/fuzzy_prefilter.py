"""FMU adapter of the sampled fuzzy PI prefilter (:mod:`components.fuzzy`)."""

from .. import fuzzy
from .base import ComponentSlave


class FuzzyPrefilter(ComponentSlave):
    """FMI 2.0 co-simulation slave of :class:`components.fuzzy.FuzzyPI`."""

    interface = fuzzy.INTERFACE
    block_type = fuzzy.FuzzyPI
