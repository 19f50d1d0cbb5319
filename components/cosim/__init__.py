"""FMPy-side co-simulation: system description, master algorithm, SSP, results.

Not bundled into the FMUs. :mod:`.description` holds a system of FMU
instances, :mod:`.master` runs it on FMPy's ``FMU2Slave``, :mod:`.ssp`
writes and reads it as an SSP archive, :mod:`.results` writes CSV.
"""
