"""IDOB design analysis: pure functions a control engineer runs before deploying.

- :mod:`.robustness` -- SISO robust stability ``||q Delta||_inf < 1``: the
  smallest alpha per loop and the margin at a given alpha;
- :mod:`.inner_loop` -- the plant and both Idobs of a sampled loop as one
  exact linear step (delays exact), shared by both outer loops;
- :mod:`.sampled_loop` -- stability of the full sampled 2x2 IDOB-FUZZY loop
  at a communication step H (the fuzzy PIs linearised about the origin) and
  the alpha below which it is unstable;
- :mod:`.mpc_loop` -- the same, exactly, for IDOB-MPC (the unconstrained
  MPC is linear: no linearisation), and MPC alone;
- :mod:`.ise` -- the ISE of a unit output step under the nominal Idob;
- :mod:`.recommend` -- a recommended alpha per loop with its reasons.

Not run by the FMUs (scipy is allowed here).
"""
