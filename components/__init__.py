"""IDOB-FUZZY co-simulation components: the FMU-independent core.

Modules (one subject each):

- :mod:`components.lti` -- delayed LTI blocks, exact for piecewise-constant input
- :mod:`components.plant` -- the 2x2 grinding circuit
- :mod:`components.idob` -- improved disturbance observer design and runtime
- :mod:`components.fuzzy` -- Mamdani engine and the sampled fuzzy PI
- :mod:`components.signals` -- excitation signals
- :mod:`components.sampling` -- the sample clock of the discrete blocks
- :mod:`components.interface` -- the one table of each block's variables
- :mod:`components.state` -- checks of restored block states
- :mod:`components.timing` -- the one time tolerance
- :mod:`components.errors` -- the project's exceptions
- :mod:`components.reference` -- the closed loop without FMI (oracle)

Everything an FMU runs imports only the standard library and numpy.
"""
