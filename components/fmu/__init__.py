"""Thin FMI adapters over the core blocks: one shared base, one module per FMU.

:mod:`components.runtime.slaves.base` holds the FMI state machine and the variable
registration (with :mod:`.saved_state` for FMU states and
:mod:`.model_structure` for the modelDescription parts pythonfmu does not
write); each FMU module only names its interface table and block.
:mod:`components.fmu.native` builds the loader and C bridge that replace
pythonfmu's binary, :mod:`components.fmu.python_runtime` records the Python
an FMU runs on, :mod:`components.fmu.documentation` writes each FMU's
``documentation/index.html``; those three are not bundled into the FMUs.
"""
