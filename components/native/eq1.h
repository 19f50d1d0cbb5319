/*
 * eq1.h -- the Idob filters of the paper's Eq. (1) for any stable delayed model
 * N(s) e^{-delay s} / D(s), deg N <= deg D <= 8 (DESIGN 13), as
 * components/runtime/idob_design.py designs them, and the rule that picks the
 * section 5 form or the coefficient form of the FMU parameters
 * (components/runtime/coefficients.py).
 */
#ifndef IDOBFUZZY_EQ1_H
#define IDOBFUZZY_EQ1_H

#include "lti.h"

#define EQ1_MAX_DEGREE 8
#define EQ1_COEFFS (EQ1_MAX_DEGREE + 1)
#define EQ1_MAX_ORDER 8

/* The n - 1 roots of the real polynomial c[0..n-1] (highest power first, c[0] != 0,
 * n <= EQ1_COEFFS): real ones with im = 0, complex ones in exact conjugate pairs.
 * Roots are sorted as polynomials.ordered_roots sorts them. 0, or -1 if the iteration
 * did not converge (a root's backward error above rounding, or a value not finite). */
int poly_roots(const double *c, int n, double *re, double *im);

/* The coefficient form of the FMU parameters p: the model's stripped num/den in
 * num[0..*nnum-1], den[0..*nden-1] and 1 when some p[first_den + i] != 0; 0 (the
 * section 5 form) when every p[first_den + i] and p[first_num + i] is 0; -1 naming
 * both parameters of a contradictory setting. `section5` lists the indices of the
 * section 5 parameters, `names` their names and `defaults` their defaults. */
int coefficient_form(const double *p, int first_num, int first_den, const char *prefix,
                     const int *section5, const char *const *names, const double *defaults,
                     int count, double *num, int *nnum, double *den, int *nden, Err *err);

/* polynomials.check_stable: -1 naming `name` and a pole of D (stripped, nD
 * coefficients) on the imaginary axis or in the right half-plane. */
int eq1_check_poles(const double *D, int nD, const char *name, Err *err);

/* Eq. (1) for the model num/den (stripped by the callee) with the low-pass
 * (alpha s + 1)^order (order 0: max(1, relative degree)): F_y = fy_num / fy_den.
 * -1 naming `name` and the rule it breaks: an unstable or imaginary-axis pole, a
 * zero on the imaginary axis, degrees out of range, relative degree 0 without
 * delay, or an order out of range. */
int eq1_design(const double *num, int nnum, const double *den, int nden, double delay,
               double alpha, int order, const char *name, double *fy_num, int *nfy_num,
               double *fy_den, int *nfy_den, Err *err);

#endif
