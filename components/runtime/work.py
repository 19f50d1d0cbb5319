"""The work bound of every FMU call (issue 22): the limits of each bounded loop, and the counter.

Every loop whose length depends on a parameter, an input or a restored
state is bounded before it runs, and a call that would need more is
refused with the parameter or input named and the limit stated:

=========================  ==========================================  ====================
loop                       limit                                       where it is refused
=========================  ==========================================  ====================
delayed switches queued    :data:`MAX_PENDING` per delayed LTI block   the input write or
                                                                       step that would queue
                                                                       one more
matrix exponential         :data:`MAX_SQUARINGS` squarings             the step (or the
                           (1-norm of ``A tau`` up to 5.4 * 2**64)     parameters) needing more
DMC step responses         ``settle + Np`` samples per element,        ``fmi2ExitInitialization``
                           ``settle <=`` MAX_SETTLE, ``Np <=`` 500,    ``Mode`` (the parameters)
                           ``Nc <=`` 100
DMC past moves             ``settle * Np`` multiply-adds per element   (bounded by the above)
                           at a sample
QP with limits             :data:`MAX_QP_ITERATIONS` daqp iterations   the sample (the solver
                                                                       stops, the call fails)
sample-clock catch-up      none: one division (``floor``)              --
fuzzy inference            9 rules, 3 output terms: fixed              --
=========================  ==========================================  ====================

What each loop counts is its iterations, weighted by a fixed cost in *work
units* (:data:`COST`, one unit is about a nanosecond of the Python FMUs on
the 2-core reference machine; the native FMUs are 10 to 50 times faster per
unit). A count is deterministic: tests assert it against the bound of the
call (:func:`call_bound`), never against a clock. The FMU binaries report an
instance's total through the exported C function ``idobfuzzy_work``
(:class:`WorkMeter` in the Python FMUs).

Standard library only: FMUs run this module.
"""

from __future__ import annotations

__all__ = ["MAX_PENDING", "MAX_SQUARINGS", "MAX_SETTLE", "MAX_HORIZON", "MAX_CONTROL_HORIZON",
           "MAX_QP_ITERATIONS",
           "COST", "WorkMeter", "expm_cost", "call_bound"]

#: delayed input switches one delayed LTI block may hold: a delay of 10 s at a step
#: of 1 ms, 1000 s at 0.1 s (the grinding circuit needs 90 at 0.1 s); more is refused
MAX_PENDING = 10_000
#: squarings of one matrix exponential: ||A tau||_1 <= 5.37 * 2**64 (a time
#: constant of 1 us stepped by up to 1e14 s); more is refused
MAX_SQUARINGS = 64
#: the DMC past-move horizon N in samples (the slowest element settled to 1e-12)
MAX_SETTLE = 20000
#: bound of Np in samples (2500 s at T = 5, four times the slowest settling time)
MAX_HORIZON = 500
#: bound of Nc in samples: the QP with limits has 2 Nc <= 200 moves (the seed's Nc
#: is 20; at Nc = 500 one sample with limits took 2738 iterations and 5 s)
MAX_CONTROL_HORIZON = 100
#: iterations of the QP solver daqp at one sample: ten times the 4 Nc constraints of
#: the largest problem (the tightest limits tried at Nc = 100 needed 525, the seed's
#: Nc = 20 fewer than 100); a problem that needs more fails the sample
MAX_QP_ITERATIONS = 4000

#: work units of one iteration of each bounded loop: upper bounds of its nanoseconds
#: in the Python FMUs on the reference machine (benchmark ``work_unit_seconds``)
COST = {
    "interval": 5_000,        # one exact propagation x <- Phi x + Gamma v of a delayed LTI
    "expm": 100_000,          # one matrix exponential (Pade 13) before its squarings
    "squaring": 3_000,        # one squaring of it
    "response_sample": 200,   # one sample of a DMC step response (vectorised)
    "multiply_add": 1,        # one multiply-add of a dense matrix product (BLAS: 0.05 ns)
    "qp_iteration": 2,        # per squared QP size n**2: one daqp iteration (measured 1.8 ns)
}


class WorkMeter:
    """The work units an FMU instance has spent: a plain counter the bounded loops add to.

    Attributes
    ----------
    units : int
        Work units since the meter was made (see :data:`COST`).
    """

    __slots__ = ("units",)

    def __init__(self) -> None:
        self.units = 0

    def add(self, kind: str, count: int = 1) -> None:
        """Count ``count`` iterations of the loop ``kind`` (a key of :data:`COST`)."""
        self.units += COST[kind] * int(count)


def expm_cost(squarings: int) -> int:
    """Work units of one matrix exponential with ``squarings`` squarings."""
    return COST["expm"] + COST["squaring"] * squarings


def _lti_step(blocks: int) -> int:
    """One step of ``blocks`` delayed LTI blocks: each crosses up to MAX_PENDING + 1
    switches, every interval at most one fresh matrix exponential."""
    return blocks * (MAX_PENDING + 2) * (COST["interval"] + expm_cost(MAX_SQUARINGS))


def _mpc_sample() -> int:
    """One DMC sample with limits: the past moves and the largest QP."""
    n = 2 * MAX_CONTROL_HORIZON
    past = 4 * MAX_SETTLE * MAX_HORIZON * COST["multiply_add"]
    qp = MAX_QP_ITERATIONS * n * n * COST["qp_iteration"]
    return past + qp + n * n * n * COST["multiply_add"]


def _mpc_design() -> int:
    """The DMC design: four step responses, their realisations, the dense problem, and the
    settling bound of an element in coefficient form (two exponentials, an elimination
    and up to ``MAX_SETTLE.bit_length()`` squarings of its at most 8 x 8 ``Phi``)."""
    samples = 4 * 2 * (MAX_SETTLE + MAX_HORIZON + 1) * COST["response_sample"]
    n, rows = 2 * MAX_CONTROL_HORIZON, 2 * MAX_HORIZON
    dense = (n * rows * n + 2 * n * n * n) * COST["multiply_add"]   # A'WY A, Cholesky, solve
    settling = 2 * expm_cost(MAX_SQUARINGS) + \
        (MAX_SETTLE.bit_length() + 1) * 8 ** 3 * COST["multiply_add"]
    return samples + 4 * (3 * expm_cost(MAX_SQUARINGS) + settling) + dense


#: the most work one call of each FMU may do, in units (derivation in the functions above)
_BOUNDS = {
    "Excitation": 0,
    "FuzzyPrefilter": 0,
    "GrindingCircuit": _lti_step(4) + 4 * expm_cost(MAX_SQUARINGS),
    "Idob": _lti_step(3) + 3 * expm_cost(MAX_SQUARINGS),
    "MpcPrefilter": _mpc_design() + _mpc_sample(),
}


def call_bound(model: str) -> int:
    """The most work units one FMI call of ``model`` may spend (0: no bounded loop)."""
    return _BOUNDS[model]
