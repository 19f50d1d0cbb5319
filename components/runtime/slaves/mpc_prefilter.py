"""FMU adapter of the 2x2 DMC prefilter of IDOB-MPC (:mod:`components.runtime.mpc`)."""

from .. import mpc
from .base import ComponentSlave


class MpcPrefilter(ComponentSlave):
    """FMI 2.0 co-simulation slave of :class:`components.runtime.mpc.Mpc`."""

    interface = mpc.INTERFACE
    block_type = mpc.Mpc
