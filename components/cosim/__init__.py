"""FMPy-side co-simulation: system description, master algorithm, SSP, other engines.

Not bundled into the FMUs. :mod:`.description` holds a system of FMU
instances, :mod:`.master` runs it on FMPy's ``FMU2Slave``, :mod:`.ssp`
writes and reads it as an SSP archive, :mod:`.ecos` runs an archive in
ecos; results are written as CSV by :mod:`components.results`.
"""
