/*
 * eq1.c -- Eq. (1) for N(s) e^{-delay s} / D(s) (eq1.h; DESIGN 13), the C twin of
 * components/runtime/idob_design.py.design_eq1 with the same checks and messages:
 *
 *   F_y = q/g_n = D(s) / (N(0) l(s) r(-s) (alpha s + 1)^order),
 *
 * where N = N(0) l r, l(0) = r(0) = 1 and r holds the right-half-plane zeros. The
 * roots are found by the Aberth-Ehrlich iteration (degree <= 8: no library is worth
 * bringing into an FMU for it), real roots made exactly real and pairs exactly
 * conjugate, as LAPACK returns them to numpy.
 */
#include <float.h>
#include <math.h>
#include <stdio.h>
#include <string.h>

#include "eq1.h"

/* polynomials.AXIS_TOLERANCE: |Re s| <= this * |s| lies on the imaginary axis */
#define AXIS_TOLERANCE 1e-8
#define ABERTH_PASSES 500

typedef struct {
    double re, im;
} Cx;

static Cx c_sub(Cx a, Cx b) { return (Cx){a.re - b.re, a.im - b.im}; }
static Cx c_mul(Cx a, Cx b) { return (Cx){a.re * b.re - a.im * b.im, a.re * b.im + a.im * b.re}; }
static Cx c_div(Cx a, Cx b)
{
    double m = b.re * b.re + b.im * b.im;
    return (Cx){(a.re * b.re + a.im * b.im) / m, (a.im * b.re - a.re * b.im) / m};
}

int poly_roots(const double *c, int n, double *re, double *im)
{
    int degree = n - 1, zeros = 0;
    while (degree > 0 && c[degree] == 0.0) degree--, zeros++; /* exact roots at s = 0 */
    for (int k = 0; k < zeros; k++) re[degree + k] = im[degree + k] = 0.0;
    if (degree == 0) return 0;
    double a[EQ1_COEFFS] = {0.0};
    for (int k = 0; k <= degree; k++) a[k] = c[k] / c[0];
    Cx z[EQ1_MAX_DEGREE];
    double radius = pow(fabs(a[degree]), 1.0 / degree);
    for (int k = 0; k < degree; k++) {
        double angle = 2.0 * 3.14159265358979323846 * k / degree + 0.4;
        z[k] = (Cx){radius * cos(angle), radius * sin(angle)};
    }
    int settled = 0;
    for (int pass = 0; pass < ABERTH_PASSES && settled < 2; pass++) {
        double largest = 0.0;
        for (int k = 0; k < degree; k++) {
            Cx p = {1.0, 0.0}, dp = {0.0, 0.0};
            for (int j = 1; j <= degree; j++) {
                dp = (Cx){dp.re * z[k].re - dp.im * z[k].im + p.re,
                          dp.re * z[k].im + dp.im * z[k].re + p.im};
                p = c_mul(p, z[k]);
                p.re += a[j];
            }
            if (p.re == 0.0 && p.im == 0.0) continue;
            Cx ratio = c_div(p, dp), sum = {0.0, 0.0};
            for (int j = 0; j < degree; j++)
                if (j != k) {
                    Cx inverse = c_div((Cx){1.0, 0.0}, c_sub(z[k], z[j]));
                    sum.re += inverse.re;
                    sum.im += inverse.im;
                }
            Cx w = c_div(ratio, c_sub((Cx){1.0, 0.0}, c_mul(ratio, sum)));
            if (!isfin(w.re) || !isfin(w.im)) continue; /* a coincident guess: left as is */
            z[k] = c_sub(z[k], w);
            double size = hypot(z[k].re, z[k].im), step = hypot(w.re, w.im);
            if (size > 0.0 && step / size > largest) largest = step / size;
        }
        settled = largest <= 4.0 * DBL_EPSILON ? settled + 1 : 0;
    }
    for (int k = 0; k < degree; k++)
        if (!isfin(z[k].re) || !isfin(z[k].im)) return -1;
    /* conjugate pairs: a root nearer its own mirror image than any other root's is real
     * (a multiple real root converges only to ~eps^(1/m), off the axis) */
    int used[EQ1_MAX_DEGREE] = {0}, out = 0;
    for (int k = 0; k < degree; k++) {
        if (used[k]) continue;
        used[k] = 1;
        int partner = -1; /* the nearest conjugate of z[k] */
        double best = INFINITY;
        for (int j = 0; j < degree; j++)
            if (!used[j]) {
                double gap = hypot(z[j].re - z[k].re, z[j].im + z[k].im);
                if (gap < best) best = gap, partner = j;
            }
        if (partner < 0 || 2.0 * fabs(z[k].im) <= best) {
            re[out] = z[k].re, im[out++] = 0.0;
            continue;
        }
        used[partner] = 1;
        double mean_re = 0.5 * (z[k].re + z[partner].re);
        double mean_im = 0.5 * (fabs(z[k].im) + fabs(z[partner].im));
        re[out] = mean_re, im[out++] = mean_im;
        re[out] = mean_re, im[out++] = -mean_im;
    }
    return 0;
}

/* polynomials.format_root */
static const char *root_text(char *buf, double re, double im)
{
    double real = fabs(re) <= AXIS_TOLERANCE * hypot(re, im) ? 0.0 : re;
    if (im == 0.0)
        snprintf(buf, 64, "%.6g", real);
    else
        snprintf(buf, 64, "%.6g \xc2\xb1 %.6gj", real, fabs(im));
    return buf;
}
#define ROOT(re, im) root_text((char[64]){0}, (re), (im))

int coefficient_form(const double *p, int first_num, int first_den, const char *prefix,
                     const int *section5, const char *const *names, const double *defaults,
                     int count, double *num, int *nnum, double *den, int *nden, Err *err)
{
    int chosen = -1, given = -1;
    for (int i = EQ1_COEFFS - 1; i >= 0; i--) {
        if (p[first_den + i] != 0.0) chosen = i;
        if (p[first_num + i] != 0.0) given = i;
    }
    if (chosen < 0) {
        if (given < 0) return 0;
        return err_set(err, "%s_num[%d] = %s is set but every %s_den[i] is 0: the "
                            "coefficient form needs its denominator",
                       prefix, given + 1, R(p[first_num + given]), prefix);
    }
    for (int k = 0; k < count; k++) {
        if (p[section5[k]] == defaults[k]) continue;
        char list[128] = "";
        for (int j = 0; j < count; j++) {
            strncat(list, j ? ", " : "", sizeof list - strlen(list) - 1);
            strncat(list, names[j], sizeof list - strlen(list) - 1);
        }
        return err_set(err, "%s = %s contradicts %s_den[%d] = %s: the coefficient form "
                            "(%s_num, %s_den) replaces %s; leave %s at its default %s",
                       names[k], R(p[section5[k]]), prefix, chosen + 1,
                       R(p[first_den + chosen]), prefix, prefix, list, names[k],
                       R(defaults[k]));
    }
    *nnum = poly_strip(p + first_num, EQ1_COEFFS, num);
    *nden = poly_strip(p + first_den, EQ1_COEFFS, den);
    return 1;
}

/* polynomials.unit_dc_factor: the real factor of the root (and its conjugate), 1 at s = 0 */
static int unit_dc_factor(double re, double im, double *out)
{
    if (im == 0.0) {
        out[0] = -1.0 / re, out[1] = 1.0;
        return 2;
    }
    double m2 = re * re + im * im;
    out[0] = 1.0 / m2, out[1] = -2.0 * re / m2, out[2] = 1.0;
    return 3;
}

static int product_of_factors(const double *re, const double *im, int n, double *out)
{
    int size = 1;
    out[0] = 1.0;
    for (int k = 0; k < n; k++) {
        if (im[k] < 0.0) continue; /* the pair's representative carries both */
        double factor[3];
        int nf = unit_dc_factor(re[k], im[k], factor);
        size = poly_mul(out, size, factor, nf, out);
    }
    return size;
}

int eq1_check_poles(const double *D, int nD, const char *name, Err *err)
{
    double re[EQ1_MAX_DEGREE], im[EQ1_MAX_DEGREE];
    if (poly_roots(D, nD, re, im)) return err_set(err, "%s: the roots of D did not converge", name);
    for (int k = 0; k < nD - 1; k++) {
        if (fabs(re[k]) <= AXIS_TOLERANCE * hypot(re[k], im[k]))
            return err_set(err, "%s: the pole s = %s lies on the imaginary axis: Eq. (1) is "
                                "for stable plants", name, ROOT(re[k], im[k]));
        if (re[k] > 0.0)
            return err_set(err, "%s: unstable pole s = %s (right half-plane): Eq. (1) is for "
                                "stable plants", name, ROOT(re[k], im[k]));
    }
    return 0;
}

int eq1_design(const double *num, int nnum, const double *den, int nden, double delay,
               double alpha, int order, const char *name, double *fy_num, int *nfy_num,
               double *fy_den, int *nfy_den, Err *err)
{
    double N[EQ1_COEFFS], D[EQ1_COEFFS], re[EQ1_MAX_DEGREE], im[EQ1_MAX_DEGREE];
    if (alpha <= 0.0)
        return err_set(err, "alpha must be > 0 (the time constant of q's low-pass "
                            "(alpha s + 1)^order), got %s", R(alpha));
    if (delay < 0.0)
        return err_set(err, "delay must be >= 0 (a time constant or delay of the nominal "
                            "model), got %s", R(delay));
    nnum = poly_strip(num, nnum, N);
    nden = poly_strip(den, nden, D);
    if (N[0] == 0.0) return err_set(err, "%s: the numerator N is the zero polynomial", name);
    if (D[0] == 0.0) return err_set(err, "%s: the denominator D is the zero polynomial", name);
    if (nden - 1 > EQ1_MAX_DEGREE)
        return err_set(err, "%s: deg D = %d exceeds %d (deg N <= deg D <= %d)", name, nden - 1,
                       EQ1_MAX_DEGREE, EQ1_MAX_DEGREE);
    if (nnum > nden)
        return err_set(err, "%s: deg N = %d > deg D = %d makes the nominal model improper "
                            "(deg N <= deg D <= %d)", name, nnum - 1, nden - 1, EQ1_MAX_DEGREE);
    if (eq1_check_poles(D, nden, name, err)) return -1;
    if (poly_roots(N, nnum, re, im))
        return err_set(err, "%s: the roots of N did not converge", name);
    double lhp_re[EQ1_MAX_DEGREE], lhp_im[EQ1_MAX_DEGREE], rhp_re[EQ1_MAX_DEGREE],
        rhp_im[EQ1_MAX_DEGREE];
    int nlhp = 0, nrhp = 0;
    for (int k = 0; k < nnum - 1; k++) {
        if (fabs(re[k]) <= AXIS_TOLERANCE * hypot(re[k], im[k])) {
            if (re[k] == 0.0 && im[k] == 0.0)
                return err_set(err, "%s: the zero s = 0 lies on the imaginary axis: g_n(0) = "
                                    "0 leaves no inverse at steady state", name);
            return err_set(err, "%s: the zero s = %s lies on the imaginary axis: |Re s| <= "
                                "1e-08 |s|, so q cannot cancel it", name, ROOT(re[k], im[k]));
        }
        if (re[k] > 0.0)
            rhp_re[nrhp] = re[k], rhp_im[nrhp++] = im[k];
        else
            lhp_re[nlhp] = re[k], lhp_im[nlhp++] = im[k];
    }
    int degree = nden - nnum;
    if (degree == 0 && delay == 0.0)
        return err_set(err, "%s: a nominal model of relative degree 0 needs delay > 0: the "
                            "observer compares y with the model's output before it sends u",
                       name);
    int least = degree > 1 ? degree : 1;
    if (order == 0) order = least;
    if (order > EQ1_MAX_ORDER) return err_set(err, "order must be <= %d, got %d", EQ1_MAX_ORDER, order);
    if (order < least)
        return err_set(err, "order must be >= max(1, relative degree %d) of the nominal model "
                            "so that F_y = q/g_n is proper and F_u = q strictly proper, got %d",
                       degree, order);
    /* N = N(0) l r: taken from N itself when one side is empty (exact for section 5) */
    double gain = N[nnum - 1], unit[EQ1_COEFFS], lhp[EQ1_COEFFS], rhp[EQ1_COEFFS];
    int nl, nr;
    for (int k = 0; k < nnum; k++) unit[k] = N[k] / gain;
    if (nrhp == 0) {
        nl = nnum, nr = 1, rhp[0] = 1.0;
        memcpy(lhp, unit, sizeof(double) * nnum);
    } else if (nlhp == 0) {
        nl = 1, lhp[0] = 1.0, nr = nnum;
        memcpy(rhp, unit, sizeof(double) * nnum);
    } else {
        nl = product_of_factors(lhp_re, lhp_im, nlhp, lhp);
        nr = product_of_factors(rhp_re, rhp_im, nrhp, rhp);
    }
    for (int k = 0; k < nr; k++) /* r(-s): the odd powers change sign */
        if ((nr - 1 - k) % 2 == 1) rhp[k] = -rhp[k];
    double lowpass[LTI_MAX_COEFFS] = {1.0}, factor[2] = {alpha, 1.0}, both[LTI_MAX_COEFFS];
    int nlow = 1;
    for (int k = 0; k < order; k++) nlow = poly_mul(lowpass, nlow, factor, 2, lowpass);
    int nboth = poly_mul(lhp, nl, rhp, nr, both);
    *nfy_den = poly_mul(both, nboth, lowpass, nlow, fy_den);
    for (int k = 0; k < *nfy_den; k++) fy_den[k] = gain * fy_den[k];
    memcpy(fy_num, D, sizeof(double) * nden);
    *nfy_num = nden;
    return 0;
}
