"""Build-time parts of the Python FMUs (not bundled into them).

:mod:`components.fmu.native` builds the loader and C bridge that replace
pythonfmu's binary (``components/fmu/bridge/``), :mod:`components.fmu.python_runtime`
records the Python an FMU runs on, :mod:`components.fmu.documentation` writes
each FMU's ``documentation/index.html``. The FMU adapters themselves live in
:mod:`components.runtime.slaves` (one shared base, one module per FMU), which
the FMUs bundle with the core blocks.
"""
