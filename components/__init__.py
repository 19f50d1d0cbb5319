"""IDOB-FUZZY co-simulation components.

The package boundary is the folder layout:

- :mod:`components.runtime` -- what every FMU bundles and runs (standard
  library, numpy, pythonfmu): the core blocks, their interface tables and
  the thin FMU adapters (:mod:`components.runtime.slaves`);
- :mod:`components.fmu` -- build time: the loader and C bridge, the recorded
  Python, the FMU documentation;
- :mod:`components.cosim` -- the FMPy side: FMU session, master, SSP, ecos;
- :mod:`components.analysis` -- design analysis (scipy allowed);
- beside them, shared by the simulators and scenarios: :mod:`.system` (the
  loop as data), :mod:`.schedule` (Gauss-Seidel order), :mod:`.plan` (the
  one plan executor), :mod:`.reference` (the loop without FMI),
  :mod:`.metrics`, :mod:`.results` and :mod:`.atomic` (files written whole).
"""
