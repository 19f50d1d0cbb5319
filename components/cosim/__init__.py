"""FMPy-side co-simulation: system description, master algorithm, SSP, other engines.

Not bundled into the FMUs. :mod:`.description` holds a system of FMU
instances, :mod:`.master` runs it on FMPy's ``FMU2Slave`` (its per-step
calls bound by :mod:`.calls`), :mod:`.ssp` writes and reads it as an SSP
archive, :mod:`.ecos` and :mod:`.libcosim` run an archive in ecos and in
libcosim (in a fresh process if asked, :mod:`.isolated`); results are
written as CSV by :mod:`components.results`.
"""
