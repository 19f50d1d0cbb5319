"""Scenario scripts reproducing the paper's section IV on the FMUs.

Each script (``python -m scenarios.<name>``) runs its cases through the FMPy
master and writes ``results/<name>/``; ``python -m scenarios.run_all`` runs
them all and writes ``results/REPORT.md``. The shared API is
:mod:`scenarios.api`.
"""
