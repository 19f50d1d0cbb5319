"""Thin pythonfmu adapters: one shared base (FMI state machine), one module per FMU.

:mod:`.base` holds the state machine, checks and variable registration,
:mod:`.saved_state` the FMU states, :mod:`.model_structure` the parts of the
modelDescription pythonfmu does not write; each other module names a block
and its interface table.
"""
