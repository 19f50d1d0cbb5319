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
/* polynomials.CLUSTER: roots this close (relative) are one cluster in the axis test */
#define CLUSTER 1e-3
#define ABERTH_PASSES 500

typedef struct {
    double re, im;
} Cx;

static Cx c_sub(Cx a, Cx b) { return (Cx){a.re - b.re, a.im - b.im}; }
static Cx c_mul(Cx a, Cx b) { return (Cx){a.re * b.re - a.im * b.im, a.re * b.im + a.im * b.re}; }
/* a / b by Smith's method (no overflow from squaring b) */
static Cx c_div(Cx a, Cx b)
{
    if (fabs(b.re) >= fabs(b.im)) {
        double r = b.im / b.re, d = b.re + b.im * r;
        return (Cx){(a.re + a.im * r) / d, (a.im - a.re * r) / d};
    }
    double r = b.re / b.im, d = b.re * r + b.im;
    return (Cx){(a.re * r + a.im) / d, (a.im * r - a.re) / d};
}

/* p(x) and p'(x) of the monic a[0..n] (Horner) */
static void horner(const double *a, int n, Cx x, Cx *p, Cx *dp)
{
    *p = (Cx){1.0, 0.0}, *dp = (Cx){0.0, 0.0};
    for (int j = 1; j <= n; j++) {
        *dp = c_mul(*dp, x);
        dp->re += p->re, dp->im += p->im;
        *p = c_mul(*p, x);
        p->re += a[j];
    }
}

/* polynomials.ordered_roots' order: the origin first, then by falling real part, then
 * by falling imaginary part (a real part within the axis test taken as 0) */
static int before(double re1, double im1, double re2, double im2)
{
    int origin1 = re1 == 0.0 && im1 == 0.0, origin2 = re2 == 0.0 && im2 == 0.0;
    if (origin1 != origin2) return origin1;
    if (fabs(re1) <= AXIS_TOLERANCE * hypot(re1, im1)) re1 = 0.0; /* 0 within the axis test */
    if (fabs(re2) <= AXIS_TOLERANCE * hypot(re2, im2)) re2 = 0.0;
    return re1 != re2 ? re1 > re2 : im1 > im2;
}

/* Aberth-Ehrlich on the monic polynomial of x = s / scale (its roots about 1 in size);
 * each root's backward error is checked at the end */
static int aberth(const double *a, int degree, Cx *z)
{
    for (int k = 0; k < degree; k++) { /* guesses in conjugate pairs on the unit circle */
        double angle = 3.14159265358979323846 * (2 * (k / 2) + 1) / (degree + 1);
        z[k] = (Cx){cos(angle), k % 2 ? -sin(angle) : sin(angle)};
    }
    int settled = 0;
    for (int pass = 0; pass < ABERTH_PASSES && settled < 2; pass++) {
        int moved = 0;
        for (int k = 0; k < degree; k++) {
            Cx p, dp, sum = {0.0, 0.0};
            horner(a, degree, z[k], &p, &dp);
            if (p.re == 0.0 && p.im == 0.0) continue; /* exactly a root */
            for (int j = 0; j < degree; j++)
                if (j != k) {
                    Cx inverse = c_div((Cx){1.0, 0.0}, c_sub(z[k], z[j]));
                    sum.re += inverse.re, sum.im += inverse.im;
                }
            Cx w = c_div((Cx){1.0, 0.0}, c_sub(c_div(dp, p), sum)); /* 1/(p'/p - sum) */
            if (!isfin(w.re) || !isfin(w.im)) {
                moved = 1; /* not settled: a coincident guess, tried again next pass */
                continue;
            }
            z[k] = c_sub(z[k], w);
            moved |= hypot(w.re, w.im) > 4.0 * DBL_EPSILON * hypot(z[k].re, z[k].im);
        }
        settled = moved ? 0 : settled + 1;
    }
    for (int k = 0; k < degree; k++) { /* |p(z)| within rounding of sum |a_j| |z|^(n-j) */
        Cx p, dp;
        horner(a, degree, z[k], &p, &dp);
        double size = hypot(z[k].re, z[k].im), bound = 0.0;
        for (int j = 0; j <= degree; j++) bound = bound * size + fabs(a[j]);
        if (!isfin(p.re) || !isfin(p.im) || hypot(p.re, p.im) > 1e3 * DBL_EPSILON * bound)
            return -1;
    }
    return 0;
}

int poly_roots(const double *c, int n, double *re, double *im)
{
    int degree = n - 1, zeros = 0;
    while (degree > 0 && c[degree] == 0.0) degree--, zeros++; /* exact roots at s = 0 */
    int out = 0;
    for (int k = 0; k < zeros; k++) re[out] = im[out] = 0.0, out++;
    if (degree == 0) return 0;
    /* x = s / scale, scale the geometric mean of the roots' sizes (in logarithms: the
     * coefficients may span far more than a double's range) */
    double log_scale = (log(fabs(c[degree])) - log(fabs(c[0]))) / degree, a[EQ1_COEFFS] = {1.0};
    for (int k = 1; k <= degree; k++)
        a[k] = c[k] == 0.0 ? 0.0
                           : copysign(exp(log(fabs(c[k])) - log(fabs(c[0])) - k * log_scale),
                                      c[k] * c[0]);
    Cx z[EQ1_MAX_DEGREE];
    if (aberth(a, degree, z)) return -1;
    double scale = exp(log_scale);
    for (int k = 0; k < degree; k++) {
        z[k].re *= scale, z[k].im *= scale;
        if (!isfin(z[k].re) || !isfin(z[k].im)) return -1;
    }
    /* conjugate pairs: a root nearer its own mirror image than any other root's is real
     * (a multiple real root converges only to ~eps^(1/m), off the axis) */
    int used[EQ1_MAX_DEGREE] = {0};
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
    for (int k = 1; k < out; k++) /* insertion sort into the order of the refusals */
        for (int j = k; j > 0 && before(re[j], im[j], re[j - 1], im[j - 1]); j--) {
            double r = re[j], i = im[j];
            re[j] = re[j - 1], im[j] = im[j - 1], re[j - 1] = r, im[j - 1] = i;
        }
    return 0;
}

/* polynomials.cluster_mean: the mean of the roots within CLUSTER (relative) of root k,
 * and in *spread the largest distance of one of them from it */
static Cx cluster_mean(const double *re, const double *im, int n, int k, double *spread)
{
    double size = hypot(re[k], im[k]), sum_re = 0.0, sum_im = 0.0;
    int count = 0;
    for (int j = 0; j < n; j++)
        if (hypot(re[j] - re[k], im[j] - im[k]) <= CLUSTER * size)
            sum_re += re[j], sum_im += im[j], count++;
    Cx mean = {sum_re / count, sum_im / count};
    *spread = 0.0;
    for (int j = 0; j < n; j++)
        if (hypot(re[j] - re[k], im[j] - im[k]) <= CLUSTER * size) {
            double gap = hypot(re[j] - mean.re, im[j] - mean.im);
            if (gap > *spread) *spread = gap;
        }
    return mean;
}

/* polynomials.on_imaginary_axis */
static int on_axis(Cx z, double spread)
{
    return fabs(z.re) <= AXIS_TOLERANCE * hypot(z.re, z.im) + spread;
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
    if (poly_roots(D, nD, re, im))
        return err_set(err, "%s: the roots of D did not converge (the coefficients span too "
                            "wide a range)", name);
    for (int k = 0; k < nD - 1; k++) {
        double spread;
        Cx mean = cluster_mean(re, im, nD - 1, k, &spread);
        if (on_axis(mean, spread))
            return err_set(err, "%s: the pole s = %s lies on the imaginary axis: Eq. (1) is "
                                "for stable plants", name, ROOT(mean.re, mean.im));
        if (re[k] > 0.0)
            return err_set(err, "%s: unstable pole s = %s (right half-plane): Eq. (1) is for "
                                "stable plants", name, ROOT(re[k], im[k]));
    }
    return 0;
}

/* numpy.polydiv's quotient of a by b (na >= nb, b[0] != 0) */
static int poly_quotient(const double *a, int na, const double *b, int nb, double *q)
{
    double r[EQ1_COEFFS], scale = 1.0 / b[0];
    memcpy(r, a, sizeof(double) * na);
    int nq = na - nb + 1;
    for (int k = 0; k < nq; k++) {
        q[k] = scale * r[k];
        for (int j = 0; j < nb; j++) r[k + j] -= q[k] * b[j];
    }
    return nq;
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
        return err_set(err, "%s: the roots of N did not converge (the coefficients span too "
                            "wide a range)", name);
    double lhp_re[EQ1_MAX_DEGREE], lhp_im[EQ1_MAX_DEGREE], rhp_re[EQ1_MAX_DEGREE],
        rhp_im[EQ1_MAX_DEGREE];
    int nlhp = 0, nrhp = 0;
    for (int k = 0; k < nnum - 1; k++) {
        double spread;
        Cx mean = cluster_mean(re, im, nnum - 1, k, &spread);
        if (on_axis(mean, spread)) {
            if (mean.re == 0.0 && mean.im == 0.0)
                return err_set(err, "%s: the zero s = 0 lies on the imaginary axis: g_n(0) = "
                                    "0 leaves no inverse at steady state", name);
            return err_set(err, "%s: the zero s = %s lies on the imaginary axis: |Re s| <= "
                                "1e-08 |s|, so q cannot cancel it", name, ROOT(mean.re, mean.im));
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
    /* N = N(0) l r: taken from N itself when one side is empty (exact for section 5),
     * else the side with fewer roots from its roots and the other divided out of N */
    double gain = N[nnum - 1], unit[EQ1_COEFFS], lhp[EQ1_COEFFS], rhp[EQ1_COEFFS];
    int nl, nr;
    for (int k = 0; k < nnum; k++) unit[k] = N[k] / gain;
    if (nrhp == 0) {
        nl = nnum, nr = 1, rhp[0] = 1.0;
        memcpy(lhp, unit, sizeof(double) * nnum);
    } else if (nlhp == 0) {
        nl = 1, lhp[0] = 1.0, nr = nnum;
        memcpy(rhp, unit, sizeof(double) * nnum);
    } else if (nrhp <= nlhp) {
        nr = product_of_factors(rhp_re, rhp_im, nrhp, rhp);
        nl = poly_quotient(unit, nnum, rhp, nr, lhp);
    } else {
        nl = product_of_factors(lhp_re, lhp_im, nlhp, lhp);
        nr = poly_quotient(unit, nnum, lhp, nl, rhp);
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
