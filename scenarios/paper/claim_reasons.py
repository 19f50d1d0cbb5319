"""Why a claim of the paper does not hold in our reproduction, per outer loop.

Each text was written from an analysis of the runs (the CSVs, the design
analysis, the sweep); the report shows it only when the claim's check on
the current measurements fails. Keys: the claim ids of
:data:`scenarios.paper.claims._TABLE`, per scheme (``"fuzzy"``, ``"mpc"``).
"""

from __future__ import annotations

__all__ = ["REASONS"]

_FUZZY = {
    "fig4_iae": "the Idob answers an output step through the high-frequency gain of F_y = q/g_n "
                "and, with the strong coupling g21, the two Idob loops ring before they settle; "
                "FUZZY, tuned on the nominal plant, rejects the step smoothly",
    "fig4_settling": "the same ringing keeps the outputs outside the 5 % band longer",
    "fig4_peak": "the step itself sets the first peak for every scheme, and the Idob's "
                 "correction overshoots through the coupling",
    "fig4_estimation": "an output disturbance has no exact input equivalent; the estimate "
                       "approaches its steady-state value G(0)^-1 d_out only slowly",
    "alpha_speed": "with the strong coupling the smaller alpha rings longer, so its IAE is not "
                   "smaller on both outputs",
    "alpha_noise": "the measured loop did not behave as stated",
    "alpha_bound": "the prediction and the simulated boundary differ by more than one grid step",
    "fig6_estimation": "d_hat estimates everything that makes y differ from the nominal model: "
                       "besides d_in it carries the cross-coupling (g21 u1 in loop 2, g12 u2 in "
                       "loop 1) and the model error, so it does not coincide with d_in",
    "fig6_peak": "the reduction is less than half",
    "fig6_frequency": "the dominant frequencies differ by more than 10 %",
    "fig6_iae": "the measured IAE is not smaller on both outputs",
    "remark3": "the Idobs also cancel the cross-coupling, which the nominal plant has: the real "
               "plant with the Idobs behaves like the nominal plant with the Idobs (decoupled "
               "nominal diagonal), not like the nominal plant without them",
    "remark4": "noise passes into the outputs",
}

_MPC = {
    "fig4_iae": "the MPC already rejects an output step by itself: its DMC correction (measured "
                "y minus predicted y) is an output-disturbance estimate on the full 2x2 model. "
                "The Idobs estimate the same step a second time as an input disturbance, through "
                "the high-frequency gain of F_y and the coupling g21, and the two estimators "
                "work against each other: at alpha = 15 s, next to the loop's stability bound, "
                "it does not settle; at 23 s and 40 s it settles, with a larger IAE than MPC alone",
    "fig4_settling": "the same interaction of the two disturbance estimators keeps the outputs "
                     "outside the 5 % band longer (at alpha = 15 s they never settle)",
    "fig4_peak": "the step itself sets the first peak for every scheme, and the Idob's "
                 "correction overshoots through the coupling",
    "fig4_estimation": "close to the loop's stability bound (alpha = 15 s) the estimate keeps "
                       "oscillating and does not reach G(0)^-1 d_out",
    "alpha_speed": "alpha = 15 s lies close to the IDOB-MPC loop's stability bound: it rings "
                   "instead of rejecting faster, so its IAE is larger",
    "alpha_noise": "the measured loop did not behave as stated",
    "alpha_bound": "the prediction and the simulated boundary differ by more than one grid step",
    "fig6_estimation": "as under FUZZY, d_hat carries the cross-coupling and the model error "
                       "besides d_in, so it does not coincide with d_in",
    "fig6_peak": "the MPC alone already keeps the fluctuations small with its 2x2 prediction; "
                 "the Idobs cut the peak by less than half",
    "fig6_frequency": "close to its stability bound (alpha = 15 s) the IDOB-MPC loop rings at "
                      "its own frequency, which dominates the outputs' spectrum",
    "fig6_iae": "the measured IAE is not smaller on both outputs",
    "remark3": "as under FUZZY, the Idobs make the real plant behave like the nominal plant "
               "with the Idobs, not like the nominal plant without them: the Idobs' own "
               "dynamics (F_y, the cancelled coupling) change the response of the MPC loop, "
               "while the MPC alone, on its 2x2 model, is already close to the nominal one",
    "remark4": "the MPC samples y every T = 5 s and holds its move for T: a noise sample enters "
               "its DMC correction at full gain and acts for 5 s, so the noise passes into the "
               "outputs with or without the Idobs",
}

#: scheme -> claim id -> reason
REASONS = {"fuzzy": _FUZZY, "mpc": _MPC}
