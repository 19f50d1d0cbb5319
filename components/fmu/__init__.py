"""Thin FMI adapters over the core blocks: one shared base, one module per FMU.

:mod:`components.fmu.base` holds the FMI state machine and the variable
registration; each FMU module only names its interface table and block.
:mod:`components.fmu.native` builds the C bridge that replaces pythonfmu's
binary, :mod:`components.fmu.documentation` writes each FMU's
``documentation/index.html``; neither is bundled into the FMUs.
"""
