"""IDOB design analysis: pure functions a control engineer runs before deploying.

- :mod:`.robustness` -- SISO robust stability ``||q Delta||_inf < 1``: the
  smallest alpha per loop and the margin at a given alpha;
- :mod:`.sampled_loop` -- stability of the full sampled 2x2 loop at a
  communication step H (coupling, both Idobs, the fuzzy PIs linearised
  about the origin, delays exact) and the alpha below which it is unstable;
- :mod:`.ise` -- the ISE of a unit output step under the nominal Idob;
- :mod:`.recommend` -- a recommended alpha per loop with its reasons.

Not run by the FMUs (scipy is allowed here).
"""
