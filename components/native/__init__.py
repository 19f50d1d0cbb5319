"""Native FMI 2.0 FMUs of the four blocks, in C, with no runtime dependency (DESIGN section 12).

The C sources beside this file: one shared FMI layer (``fmi2_layer.c``), the
helpers (``support.c``), one delayed-LTI and matrix-exponential implementation
(``lti.c``) and one model file per block (``plant.c``, ``idob.c``, ``fuzzy.c``,
``excitation.c``), free of FMI plumbing. :mod:`.generate` writes each FMU's
``model_interface.h`` and modelDescription from the interface tables,
:mod:`.toolchain` compiles the linux64, win64 and darwin64 binaries, and
:mod:`.build` assembles ``fmus/native/<Model>.fmu``.
"""
