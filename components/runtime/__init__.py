"""What every FMU bundles and runs: the core blocks and the FMU adapters.

``build_fmus.py`` copies this whole package into each FMU (as
``idobfuzzy_<hash>_<model>``), so nothing here may import from outside it
but the standard library, numpy and, in :mod:`.slaves`, pythonfmu.

- :mod:`.lti`, :mod:`.expm` -- delayed LTI blocks, exact for piecewise-constant input
- :mod:`.plant` -- the 2x2 grinding circuit
- :mod:`.idob_design`, :mod:`.idob` -- improved disturbance observer design (Eq. (1) for
  any stable delayed rational model, :mod:`.polynomials`) and runtime
- :mod:`.fuzzy_engine`, :mod:`.fuzzy_rules`, :mod:`.fuzzy_pi` -- the Mamdani
  engine, the paper's knowledge bases as data, the sampled fuzzy PI
- :mod:`.mpc_design`, :mod:`.mpc` -- the 2x2 DMC-form MPC of IDOB-MPC (design, block)
- :mod:`.signals` -- excitation signals
- :mod:`.sampling` -- the sample clock of the discrete blocks
- :mod:`.interface` -- the one table of each block's variables
- :mod:`.state` -- checks of restored block states
- :mod:`.timing` -- the one time tolerance
- :mod:`.errors` -- the project's exceptions
- :mod:`.slaves` -- the thin pythonfmu adapters: one shared base, one module per FMU
"""
