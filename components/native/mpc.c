/*
 * mpc.c -- the MpcPrefilter: the 2x2 DMC outer loop of IDOB-MPC (DESIGN 6b;
 * components/runtime/mpc.py and mpc_design.py, whose words its messages use).
 *
 * Design, at initialisation: the model's elements in either form (element.h), the
 * settling horizon N from the analytic bound of mpc_design.settling_samples, or of
 * rational_settling_samples for an element in coefficient form (refused beyond
 * WORK_MAX_SETTLE samples before anything is stepped), the exact step responses S(l) of the four elements at
 * l T (the delayed LTI primitive, stepped sample by sample), the dynamic matrix
 * A, H = A'WY A + WU (its Cholesky factor checked like numpy's), and the gain
 * K_mpc = the first two rows of H^-1 A'WY.  At a sample: the free response of
 * the past moves, then du = K_mpc (R - Y0) without limits, or the moves of the
 * QP with limits (qp.c, the bound relaxed where the rate limit cannot reach it,
 * so the problem is always feasible), then u0 = u0(k-1) + du held to the next
 * sample.
 *
 * The free response is kept, not recomputed: P(j) = sum_{l=1..N} S(j+l) du(k-l),
 * j = 0 .. Np (R - Y0 = R - y - (P(j) - P(0)), the Python block's correlation).  A
 * committed move du(k) turns it into P'(j) = P(j+1) + S(j+1) du(k) - S(j+1+N) du(k-N)
 * for j < Np, and P'(Np) is summed afresh: O(Np + N) a sample instead of O(Np N).
 * Each P(j) is summed afresh at j = Np and updated at most Np times on its way to
 * j = 0, so its rounding never accumulates beyond Np updates.  The ring keeps the last
 * N + Np moves, all that P's arithmetic has used: the state holds the moves, not P, and
 * loading replays the last Np updates from them, so a restored P has the same bits as
 * the saved block's.  Work is counted as the iterations this block makes (4 (Np + N)
 * multiply-adds a sample; the Python block counts 4 N Np), within the same bound.
 */
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "element.h"
#include "lti.h"
#include "model.h"
#include "model_interface.h"
#include "qp.h"

#define NO_LIMIT 1e10            /* limits at or beyond are none (mpc_design.NO_LIMIT) */
#define SETTLE_TOLERANCE 1e-12   /* mpc_design.SETTLE_TOLERANCE */

static const ElementSlots SLOTS[4] = ELEMENT_SLOTS;
static const char *const INPUT_LABELS[4] = {"r1", "r2", "y1", "y2"};

struct ModelBlock {
    int Np, Nc, settle;
    double T, t_start, time, u0[2];
    double u_min, u_max, du_max;
    SampleClock clock;
    double *S;        /* S(l)[a][b] at S[(l * 2 + a) * 2 + b], l = 0 .. settle + Np */
    double *gain;     /* 2 x 2Np */
    double *weighted; /* A'WY, 2Nc x 2Np */
    double *H;        /* 2Nc x 2Nc */
    double *rows;     /* the QP's cumulative-sum rows, 2Nc x 2Nc */
    double *ring;     /* the realised moves: kept x 2, ring[head] = du(k-1) */
    int head, kept;   /* kept = settle + Np moves */
    double *free;     /* P(j)[a] at free[2 j + a], j = 0 .. Np: the past moves' response */
    double largest[4];  /* max_l |S(l)[a][b]| over l = 1 .. settle + Np, at [a * 2 + b] */
    double *scratch;  /* the QP's work and vectors */
};

static int limited(double v) { return fabs(v) < NO_LIMIT; }

/* mpc_design._too_slow: beyond WORK_MAX_SETTLE samples (`bound`: by the realisation's
 * bound, which may exceed the model's true settling time) */
static int too_slow(double seconds, double T, int bound, const char *name, Err *err)
{
    char text[32];
    snprintf(text, sizeof text, "%.6g", seconds);
    return err_set(err, "%s: %s %s s: it needs a step-response horizon of more than %d "
                        "samples at sample_time = %s s (limit %d)", name,
                   bound ? "the bound on the model's settling time reaches"
                         : "the model settles only after",
                   text, WORK_MAX_SETTLE, R(T), WORK_MAX_SETTLE);
}

/* mpc_design.settling_samples: the first sample N with every S(l >= N) within 1e-12 |K| */
static int settling(const double *p, int e, double T, int *out, Err *err)
{
    const int *f = SLOTS[e].field;
    double K = p[f[0]], zero = p[f[1]], T1 = p[f[2]], T2 = p[f[3]], delay = p[f[4]];
    double lag = T1 > T2 ? T1 : T2, tau = 0.0;
    if (K != 0.0 && lag > 0.0) {
        double c = fabs(lag - zero) / lag, lo = 2.0, hi = 2.0, limit = log(SETTLE_TOLERANCE);
#define SETTLED(u) ((c * (u) < 1e300 ? log1p(c * (u)) : log(c) + log(u)) - (u) <= limit)
        if (!isfin(c))
            return err_set(err, "%s: zero = %s over the lag %s overflows", SLOTS[e].name, R(zero),
                           R(lag));
        while (!SETTLED(hi)) {
            lo = hi;
            hi = 2.0 * hi;
        }
        for (int k = 0; k < 60; k++) {
            double mid = (lo + hi) / 2;
            if (SETTLED(mid)) hi = mid;
            else lo = mid;
        }
#undef SETTLED
        tau = hi * lag;
    }
    double samples = (delay + tau) / T;
    if (!(samples < WORK_MAX_SETTLE)) return too_slow(delay + tau, T, 0, SLOTS[e].name, err);
    *out = (int)floor(samples) + 1;
    return 0;
}

static double frobenius(const double *a, int count)
{
    double sum = 0.0;
    for (int i = 0; i < count; i++) sum += a[i] * a[i];
    return sqrt(sum);
}

/* mpc_design.rational_settling_samples for the realised element g (its words and its
 * work); the squarings of Phi stop at L = 2^k, k the bit length of WORK_MAX_SETTLE */
static int rational_settling(const Lti *g, const AnyElement *model, double T, const char *name,
                             int *out, Err *err)
{
    if (!(g->delay / T < WORK_MAX_SETTLE)) return too_slow(g->delay, T, 0, name, err);
    int n = g->n, first = (int)ceil(g->delay / T), doublings = 0, limit = 0;
    double c_norm = frobenius(g->C, n);
    unsigned long long cube = WORK_COST_MULTIPLY_ADD * (unsigned long long)(n * n * n);
    for (int v = WORK_MAX_SETTLE; v; v >>= 1) limit++;
    if (n == 0 || c_norm == 0.0) {           /* settled once the delay is over */
        double samples = floor(g->delay / T) + 1.0;
        if (!(samples < WORK_MAX_SETTLE)) return too_slow(samples * T, T, 0, name, err);
        *out = (int)samples;
        return 0;
    }
    double m[LTI_MAX_STATES * (LTI_MAX_STATES + 1)], x_inf[LTI_MAX_STATES];
    for (int i = 0; i < n; i++) {              /* [A | -B], eliminated with partial pivoting */
        for (int j = 0; j < n; j++) m[i * (n + 1) + j] = g->A[i * n + j];
        m[i * (n + 1) + n] = -g->B[i];
    }
    for (int k = 0; k < n; k++) {              /* A is regular: D(0) != 0 (D is stable) */
        int pivot = k;
        for (int i = k + 1; i < n; i++)
            if (fabs(m[i * (n + 1) + k]) > fabs(m[pivot * (n + 1) + k])) pivot = i;
        for (int j = 0; j <= n; j++) {
            double t = m[k * (n + 1) + j];
            m[k * (n + 1) + j] = m[pivot * (n + 1) + j];
            m[pivot * (n + 1) + j] = t;
        }
        for (int i = k + 1; i < n; i++) {
            double f = m[i * (n + 1) + k] / m[k * (n + 1) + k];
            for (int j = k; j <= n; j++) m[i * (n + 1) + j] -= f * m[k * (n + 1) + j];
        }
    }
    for (int i = n - 1; i >= 0; i--) {
        double sum = m[i * (n + 1) + n];
        for (int j = i + 1; j < n; j++) sum -= m[i * (n + 1) + j] * x_inf[j];
        x_inf[i] = sum / m[i * (n + 1) + i];
    }
    err->work += cube;                         /* the elimination */
    double gain = model->num[model->nnum - 1] / model->den[model->nden - 1];  /* N(0)/D(0) */
    double scale = gain != 0.0 ? fabs(gain) : c_norm * frobenius(x_inf, n);
    if (!(SETTLE_TOLERANCE * scale > 0.0))
        return err_set(err, "%s: the gain %s is too small to settle within %s of it", name,
                       R(gain), R(SETTLE_TOLERANCE));
    double scaled[LTI_MAX_STATES * LTI_MAX_STATES], phi[LTI_MAX_STATES * LTI_MAX_STATES];
    double shift[LTI_MAX_STATES * LTI_MAX_STATES], square[LTI_MAX_STATES * LTI_MAX_STATES];
    double e0[LTI_MAX_STATES] = {0};
    for (int i = 0; i < n * n; i++) scaled[i] = g->A[i] * T;
    int failed = lti_expm(scaled, n, phi, NULL, &err->work) != 0;
    for (int i = 0; i < n * n; i++) scaled[i] = g->A[i] * (first * T - g->delay);
    failed = failed || lti_expm(scaled, n, shift, NULL, &err->work) != 0;
    if (failed)
        return err_set(err, "%s: the settling bound: its matrix exponential overflows or "
                            "needs more than %d squarings", name, LTI_MAX_SQUARINGS);
    for (int i = 0; i < n; i++)
        for (int j = 0; j < n; j++) e0[i] += shift[i * n + j] * x_inf[j];
    double log_m = 0.0, rho = frobenius(phi, n * n);
    while (!(rho <= 0.5)) {
        if (++doublings > limit || !isfin(rho))
            return too_slow(ldexp(1.0, limit) * T, T, 1, name, err);
        log_m += log(rho > 1.0 ? rho : 1.0);
        for (int i = 0; i < n; i++)
            for (int j = 0; j < n; j++) {
                double sum = 0.0;
                for (int k = 0; k < n; k++) sum += phi[i * n + k] * phi[k * n + j];
                square[i * n + j] = sum;
            }
        memcpy(phi, square, sizeof(double) * (size_t)(n * n));
        err->work += cube;
        rho = frobenius(phi, n * n);
    }
    double bound = c_norm * frobenius(e0, n);
    double excess = (bound > 0.0 ? log(bound) : -INFINITY) + log_m -
                    log(SETTLE_TOLERANCE * scale);
    double blocks = !(excess > 0.0) ? 0.0 : rho > 0.0 ? ceil(excess / -log(rho)) : 1.0;
    double samples = first + blocks * ldexp(1.0, doublings);
    if (!(samples < WORK_MAX_SETTLE)) return too_slow(samples * T, T, 1, name, err);
    *out = (int)samples;
    return 0;
}

/* mpc_design.step_response: s(l T), l = 0 .. count, of element e into S[.][a][b] */
static int response(ModelBlock *b, const double *p, const AnyElement *model, int e, int count,
                    Err *err)
{
    Lti g;
    if (element_init(&g, p, &SLOTS[e], model, err)) return -1;
    int a = e / 2, c = e % 2, status = 0;
    double T = b->T;
    LtiStep s;
    status = lti_stepped(&g, 1.0, 0.0, 0.0, &s, err);  /* the unit step at t = 0, held */
    if (!status) lti_commit(&g, &s);
    b->S[a * 2 + c] = lti_output(&g);
    int first = (int)floor(g.delay / T) - 1;          /* every sample before is 0 */
    first = first < 1 ? 1 : first;
    for (int l = 1; l < first && l <= count; l++) b->S[(l * 2 + a) * 2 + c] = 0.0;
    if (!status && first > 1) {                        /* x and the delayed input stay 0 */
        status = lti_stepped(&g, 1.0, 0.0, (first - 1) * T, &s, err);
        if (!status) lti_commit(&g, &s);
    }
    for (int l = first; l <= count && !status; l++) {
        status = lti_stepped(&g, 1.0, (l - 1) * T, l * T, &s, err);
        if (!status) {
            lti_commit(&g, &s);
            b->S[(l * 2 + a) * 2 + c] = s.y;
        }
        if (!status && !isfin(s.y))
            status = err_set(err, "the step response is not finite (it overflows after %d "
                                  "samples)", l);
    }
    lti_free(&g);
    err->work += WORK_COST_RESPONSE_SAMPLE * (unsigned long long)count;
    if (status) return element_describe(err, p, &SLOTS[e], model);
    return 0;
}

/* mpc_design.mpc_gain: H, A'WY and K_mpc from the dynamic matrix */
static int gain(ModelBlock *b, const double *wy, const double *wu, Err *err)
{
    int Np = b->Np, Nc = b->Nc, n = 2 * Nc, rows = 2 * Np;
    double *A = (double *)calloc((size_t)rows * (size_t)n, sizeof(double));
    double *L = (double *)calloc((size_t)n * (size_t)n, sizeof(double));
    int status = 0;
    if (!A || !L) {
        free(A);
        free(L);
        return err_set(err, "out of memory");
    }
    double largest_S = 0.0;
    for (int j = 1; j <= Np; j++)           /* A[j, m] = S(j - m), j > m (rows y(k+j)) */
        for (int m = 0; m < Nc && m < j; m++)
            for (int a = 0; a < 2; a++)
                for (int c = 0; c < 2; c++)
                    A[(long)(2 * (j - 1) + a) * n + 2 * m + c] = b->S[((j - m) * 2 + a) * 2 + c];
    for (long k = 0; k < (long)rows * n; k++) largest_S = fmax(largest_S, fabs(A[k]));
    int finite = 1;
    for (int i = 0; i < n; i++)
        for (int j = 0; j < rows; j++) {
            b->weighted[(long)i * rows + j] = A[(long)j * n + i] * wy[j % 2];
            finite &= isfin(b->weighted[(long)i * rows + j]);
        }
    for (int i = 0; i < n; i++)
        for (int j = 0; j <= i; j++) {
            double s = 0.0;
            for (int k = 0; k < rows; k++) s += b->weighted[(long)i * rows + k] * A[(long)k * n + j];
            if (i == j) s += wu[i % 2];
            b->H[(long)i * n + j] = b->H[(long)j * n + i] = s;
            finite &= isfin(s);
        }
    err->work += WORK_COST_MULTIPLY_ADD * (unsigned long long)n * (unsigned long long)rows *
                 (unsigned long long)n;
    if (!finite) {
        int worst = 0;
        double top[4] = {0.0, 0.0, 0.0, 0.0};
        for (int l = 0; l <= Np; l++)
            for (int e = 0; e < 4; e++) top[e] = fmax(top[e], fabs(b->S[l * 4 + e]));
        for (int e = 1; e < 4; e++)
            if (top[e] > top[worst]) worst = e;
        char text[32];
        snprintf(text, sizeof text, "%.3g", largest_S);
        status = err_set(err, "wy1 = %s, wy2 = %s, wu1 = %s, wu2 = %s and the step responses "
                              "(up to %s) make A'WY A + WU non-finite (the largest step "
                              "response is %s's)", R(wy[0]), R(wy[1]), R(wu[0]), R(wu[1]), text,
                         SLOTS[worst].name);
    }
    /* Cholesky, with numpy's test: a pivot below 1e-12 of the largest diagonal is singular */
    double diagonal = 0.0;
    for (int i = 0; i < n && !status; i++) diagonal = fmax(diagonal, b->H[(long)i * n + i]);
    for (int i = 0; i < n && !status; i++)
        for (int j = 0; j <= i && !status; j++) {
            double s = b->H[(long)i * n + j];
            for (int k = 0; k < j; k++) s -= L[(long)i * n + k] * L[(long)j * n + k];
            if (i == j) {
                if (!(s > 1e-12 * diagonal))
                    status = err_set(err, "the MPC problem is singular (A'WY A + WU is not "
                                          "positive definite): make wu1, wu2 > 0 or lower Nc "
                                          "(late moves must reach the horizon)");
                else L[(long)i * n + i] = sqrt(s);
            } else {
                L[(long)i * n + j] = s / L[(long)j * n + j];
            }
        }
    if (!status) {           /* the first two rows of H^-1: solve H X = [e1 e2] */
        double column[2 * WORK_MAX_CONTROL_HORIZON];
        for (int c = 0; c < 2; c++) {
            for (int i = 0; i < n; i++) {
                double s = i == c ? 1.0 : 0.0;
                for (int k = 0; k < i; k++) s -= L[(long)i * n + k] * column[k];
                column[i] = s / L[(long)i * n + i];
            }
            for (int i = n - 1; i >= 0; i--) {
                double s = column[i];
                for (int k = i + 1; k < n; k++) s -= L[(long)k * n + i] * column[k];
                column[i] = s / L[(long)i * n + i];
            }
            for (int j = 0; j < rows; j++) {
                double s = 0.0;
                for (int i = 0; i < n; i++) s += column[i] * b->weighted[(long)i * rows + j];
                b->gain[(long)c * rows + j] = s;
            }
        }
        err->work += WORK_COST_MULTIPLY_ADD * 2ULL * (unsigned long long)n *
                     (unsigned long long)n * (unsigned long long)n;
    }
    free(A);
    free(L);
    return status;
}

static int checked(double u_min, double u_max, double du_max, Err *err)
{
    if (checked_limits(u_min, u_max, err)) return -1;
    if (!(isfin(du_max) && du_max > 0.0))
        return err_set(err, "du_max must be finite and > 0, got %s", R(du_max));
    return 0;
}

ModelBlock *model_new(const double *p, double t_start, Err *err)
{
    double T = p[P_sample_time], wy[2] = {p[P_wy1], p[P_wy2]}, wu[2] = {p[P_wu1], p[P_wu2]};
    int Np = (int)p[P_Np], Nc = (int)p[P_Nc], settle = 1;
    const char *weights[4] = {"wy1", "wy2", "wu1", "wu2"};
    double values[4] = {wy[0], wy[1], wu[0], wu[1]};
    if (!(isfin(T) && T > 0.0)) {
        err_set(err, "sample_time must be finite and > 0 (the model's sampling period), got %s",
                R(T));
        return NULL;
    }
    if (Np < 1 || Np > WORK_MAX_HORIZON || Nc < 1 || Nc > WORK_MAX_CONTROL_HORIZON) {
        err_set(err, Np < 1 || Np > WORK_MAX_HORIZON ? "Np must be an integer in [1, %d], got %d"
                                                      : "Nc must be an integer in [1, %d], got %d",
                Np < 1 || Np > WORK_MAX_HORIZON ? WORK_MAX_HORIZON : WORK_MAX_CONTROL_HORIZON,
                Np < 1 || Np > WORK_MAX_HORIZON ? Np : Nc);
        return NULL;
    }
    if (Nc > Np) {
        err_set(err, "Nc = %d must be <= Np = %d", Nc, Np);
        return NULL;
    }
    for (int k = 0; k < 4; k++)
        if (!(isfin(values[k]) && values[k] >= 0.0)) {
            err_set(err, "%s must be finite and >= 0, got %s", weights[k], R(values[k]));
            return NULL;
        }
    AnyElement model[4];
    for (int e = 0; e < 4; e++)
        if (element_read(p, &SLOTS[e], &model[e], err)) return NULL;
    for (int e = 0; e < 4; e++) {
        int n_e = 1;
        if (element_check(p, &SLOTS[e], &model[e], err)) return NULL;
        if (model[e].chosen) {
            Lti g;
            if (element_init(&g, p, &SLOTS[e], &model[e], err)) return NULL;
            int failed = rational_settling(&g, &model[e], T, SLOTS[e].name, &n_e, err);
            lti_free(&g);
            if (failed) return NULL;
        } else if (settling(p, e, T, &n_e, err)) {
            return NULL;
        }
        settle = n_e > settle ? n_e : settle;
    }
    ModelBlock *b = (ModelBlock *)calloc(1, sizeof *b);
    int n = 2 * Nc, count = settle + Np;
    if (b) {
        b->S = (double *)calloc((size_t)(count + 1) * 4, sizeof(double));
        b->gain = (double *)calloc((size_t)2 * 2 * Np, sizeof(double));
        b->weighted = (double *)calloc((size_t)n * 2 * Np, sizeof(double));
        b->H = (double *)calloc((size_t)n * n, sizeof(double));
        b->rows = (double *)calloc((size_t)n * n, sizeof(double));
        b->ring = (double *)calloc((size_t)count * 2, sizeof(double));   /* kept moves */
        b->free = (double *)calloc((size_t)(Np + 1) * 2, sizeof(double));   /* no moves: 0 */
        b->scratch = (double *)calloc((size_t)qp_work_size(n, n) + 8 * (size_t)n, sizeof(double));
    }
    if (!b || !b->S || !b->gain || !b->weighted || !b->H || !b->rows || !b->ring || !b->free ||
        !b->scratch) {
        model_free(b);
        err_set(err, "out of memory");
        return NULL;
    }
    b->Np = Np;
    b->Nc = Nc;
    b->settle = settle;
    b->kept = settle + Np;
    b->T = T;
    b->t_start = b->time = t_start;
    b->u_min = p[P_u_min];
    b->u_max = p[P_u_max];
    b->du_max = p[P_du_max];
    for (int i = 0; i < Nc; i++)             /* kron(tril(ones(Nc, Nc)), eye(2)) */
        for (int j = 0; j <= i; j++)
            for (int c = 0; c < 2; c++) b->rows[(long)(2 * i + c) * n + 2 * j + c] = 1.0;
    int status = clock_init(&b->clock, T, t_start, err);
    for (int e = 0; e < 4 && !status; e++) status = response(b, p, &model[e], e, count, err);
    for (int l = 1; l <= count && !status; l++)         /* for bounded(), once */
        for (int e = 0; e < 4; e++) b->largest[e] = fmax(b->largest[e], fabs(b->S[l * 4 + e]));
    if (!status) status = gain(b, wy, wu, err);
    if (!status) status = checked(b->u_min, b->u_max, b->du_max, err);   /* as Mpc.__init__ */
    if (status) {
        model_free(b);
        return NULL;
    }
    return b;
}

void model_free(ModelBlock *b)
{
    if (!b) return;
    free(b->S);
    free(b->gain);
    free(b->weighted);
    free(b->H);
    free(b->rows);
    free(b->ring);
    free(b->free);
    free(b->scratch);
    free(b);
}

/* du(k-1-l): the move l samples before the newest (l = 0 .. kept - 1) */
static const double *newest(const ModelBlock *b, int l)
{
    return b->ring + 2 * (((b->head - l) % b->kept + b->kept) % b->kept);
}

/* P(j) row a of the N moves from `offset` samples back (0: now):
 * sum_{l=0..N-1} S(j+l+1) du(k-1-offset-l), over the ring newest first, then from its
 * end after the wrap (no modulo in the inner loops; the same order of sums wherever the
 * wrap falls, so a replay gives the same bits) */
static double window_response(const ModelBlock *b, int j, int a, int offset)
{
    const double *S0 = b->S + ((j + 1) * 2 + a) * 2;    /* S(j + l + 1) row a: S0[4 l] */
    int i = (int)(newest(b, offset) - b->ring) / 2;    /* the ring index of l = 0 */
    double s = 0.0;
    int l = 0;
    for (; l < b->settle && i >= 0; l++, i--)
        s += S0[4 * l] * b->ring[2 * i] + S0[4 * l + 1] * b->ring[2 * i + 1];
    for (i = b->kept - 1; l < b->settle; l++, i--)
        s += S0[4 * l] * b->ring[2 * i] + S0[4 * l + 1] * b->ring[2 * i + 1];
    return s;
}

/* P after the move `move` = du(k) enters and `dropped` = du(k-N) leaves the window:
 * P'(j) = P(j+1) + S(j+1) du(k) - S(j+1+N) du(k-N), j < Np; P'(Np) summed afresh from the
 * window `offset` samples back (0 once the ring holds du(k) as its newest) */
static void shift_free(ModelBlock *b, const double *move, const double *dropped, int offset)
{
    int N = b->settle, Np = b->Np;
    for (int j = 0; j < Np; j++)
        for (int a = 0; a < 2; a++) {
            const double *in = b->S + ((j + 1) * 2 + a) * 2, *out = b->S + ((j + 1 + N) * 2 + a) * 2;
            b->free[2 * j + a] = b->free[2 * (j + 1) + a] + (in[0] * move[0] + in[1] * move[1]) -
                                 (out[0] * dropped[0] + out[1] * dropped[1]);
        }
    for (int a = 0; a < 2; a++) b->free[2 * Np + a] = window_response(b, Np, a, offset);
}

/* P from the kept moves alone: P(Np) of the window Np samples back, then the Np updates
 * the block made since, with the same arithmetic (model_load) */
static void replay_free(ModelBlock *b, Err *err)
{
    int N = b->settle, Np = b->Np;
    memset(b->free, 0, sizeof(double) * 2 * (size_t)(Np + 1));
    for (int a = 0; a < 2; a++) b->free[2 * Np + a] = window_response(b, Np, a, Np);
    for (int m = Np; m >= 1; m--)        /* the move du(k-m) enters, du(k-m-N) leaves */
        shift_free(b, newest(b, m - 1), newest(b, m - 1 + N), m - 1);
    err->work += WORK_COST_MULTIPLY_ADD * 4ULL * (unsigned long long)(Np + 1) *
                 (unsigned long long)(Np + N);
}

/* Mpc._error: R - Y0 (2Np, rows y1, y2 per sample): the set point minus the free response */
static void prediction_error(const ModelBlock *b, const double *in, double *error, Err *err)
{
    for (int j = 0; j < b->Np; j++)
        for (int a = 0; a < 2; a++)
            error[2 * j + a] = (in[a] - in[2 + a]) - (b->free[2 * (j + 1) + a] - b->free[a]);
    err->work += WORK_COST_MULTIPLY_ADD * 2ULL * (unsigned long long)b->Np;
}

static const char *named_inputs(const double *in, char *text, size_t size)
{
    size_t o = 0;
    for (int k = 0; k < 4 && o < size; k++)
        o += (size_t)snprintf(text + o, size - o, "%s%s = %s", k ? ", " : "", INPUT_LABELS[k],
                              R(in[k]));
    return text;
}

/* Mpc._sample: u0(k) for the inputs at a sample (checked finite, within the limits) */
/* Whether the free response of the moves in the ring (`move`, if not NULL, in place of
 * the oldest, which the next sample overwrites) stays finite: its bound 2 max|S| sum|du|
 * is (Mpc._bounded, over all N + Np kept moves, which the free response's updates have
 * used: near 1e308 this block refuses a little before the Python one, which sums N).
 * The sum runs newest first at the step and at the load alike, so every state a step
 * makes, model_load takes. */
static int bounded(const ModelBlock *b, const double *move)
{
    double reach[2] = {0.0, 0.0}, moved[2] = {0.0, 0.0};
    if (move)                             /* the next move, newest, in place of the oldest */
        for (int c = 0; c < 2; c++) moved[c] += fabs(move[c]);
    /* the kept moves newest first, as at load: ring[head] down to ring[0], then from the
     * end (no modulo), the oldest left out when `move` takes its place */
    int l = 0, count = b->kept - (move != NULL);
    for (int i = b->head; i >= 0 && l < count; i--, l++)
        for (int c = 0; c < 2; c++) moved[c] += fabs(b->ring[2 * i + c]);
    for (int i = b->kept - 1; l < count; i--, l++)
        for (int c = 0; c < 2; c++) moved[c] += fabs(b->ring[2 * i + c]);
    for (int a = 0; a < 2; a++)
        for (int c = 0; c < 2; c++) reach[a] += 2.0 * b->largest[a * 2 + c] * moved[c];
    return isfin(reach[0]) && isfin(reach[1]);
}

static int sample(const ModelBlock *b, const double *in, double *u0, Err *err)
{
    int Np = b->Np, Nc = b->Nc, n = 2 * Nc, rows = 2 * Np, status = 0;
    double error[2 * WORK_MAX_HORIZON], du[2] = {0.0, 0.0};
    prediction_error(b, in, error, err);
    int with_limits = limited(b->u_min) || limited(b->u_max) || limited(b->du_max);
    double *lo = b->scratch + qp_work_size(n, n), *hi = lo + n, *rlo = hi + n, *rhi = rlo + n,
           *f = rhi + n, *x = f + n;
    if (!with_limits) {
        for (int c = 0; c < 2; c++) {
            double s = 0.0;
            for (int j = 0; j < rows; j++) s += b->gain[(long)c * rows + j] * error[j];
            du[c] = s;
        }
    } else {
        int finite = 1;
        for (int i = 0; i < n; i++) {
            double s = 0.0;
            for (int j = 0; j < rows; j++) s += b->weighted[(long)i * rows + j] * error[j];
            f[i] = -s;
            finite &= isfin(f[i]);
        }
        if (!finite) {
            status = err_set(err, "the prediction error overflows the problem");
        } else {                      /* Mpc._bounds */
            double rate = limited(b->du_max) ? b->du_max : QP_INFINITY;
            int m = limited(b->u_min) || limited(b->u_max) ? n : 0;
            for (int i = 0; i < n; i++) {
                lo[i] = -rate;
                hi[i] = rate;
                double reach = (double)(i / 2 + 1) * rate, prev = b->u0[i % 2];
                double low = limited(b->u_min) ? b->u_min - prev : -QP_INFINITY;
                double high = limited(b->u_max) ? b->u_max - prev : QP_INFINITY;
                rlo[i] = low < reach ? low : reach;
                rhi[i] = high > -reach ? high : -reach;
            }
            QpInfo info = {0, WORK_MAX_QP_ITERATIONS};
            int solved = qp_solve(n, b->H, f, lo, hi, m, b->rows, rlo, rhi, x, b->scratch, &info);
            err->work += WORK_COST_MULTIPLY_ADD * (unsigned long long)n * n * n +
                         WORK_COST_QP_ITERATION * (unsigned long long)info.iterations * n * n;
            for (int i = 0; i < n && solved == QP_OK; i++)
                if (!isfin(x[i])) solved = QP_NOT_CONVEX;
            if (solved == QP_INFEASIBLE)
                status = err_set(err, "the QP is infeasible: no moves meet u_min = %s, u_max = %s, "
                                      "du_max = %s", R(b->u_min), R(b->u_max), R(b->du_max));
            else if (solved == QP_ITERATIONS)
                status = err_set(err, "the QP solver failed: no solution within %d iterations "
                                      "(the work bound)", WORK_MAX_QP_ITERATIONS);
            else if (solved != QP_OK)
                status = err_set(err, "the QP solver failed (status %d)", solved);
            for (int c = 0; c < 2 && !status; c++) {   /* exactly within the bounds */
                double prev = b->u0[c], v = prev + (x[c] < lo[c] ? lo[c] : x[c] > hi[c] ? hi[c]
                                                                                   : x[c]);
                if (m) {
                    double low = prev + rlo[c], high = prev + rhi[c];
                    v = v < low ? low : v > high ? high : v;
                }
                u0[c] = v;
            }
        }
    }
    char names[256];
    if (status)
        return err_prefix(err, "MpcPrefilter: the inputs %s are refused: ",
                          named_inputs(in, names, sizeof names));
    if (!with_limits) {
        u0[0] = b->u0[0] + du[0];
        u0[1] = b->u0[1] + du[1];
    }
    if (!isfin(u0[0]) || !isfin(u0[1]))
        return err_set(err, "MpcPrefilter: the inputs %s make an output non-finite ([%s, %s])",
                       named_inputs(in, names, sizeof names), R(u0[0]), R(u0[1]));
    return 0;
}

int model_evaluate(const ModelBlock *b, const double *in, double *out, Err *err)
{
    double u0[2] = {b->u0[0], b->u0[1]};
    if (clock_is_due(&b->clock, b->time) && sample(b, in, u0, err)) return -1;
    out[OUT_u01] = u0[0];
    out[OUT_u02] = u0[1];
    return 0;
}

int model_step(ModelBlock *b, double t, double h, const double *in, const double *evaluated,
               Err *err)
{
    if (clock_is_due(&b->clock, t)) {
        double u0[2];
        long long next;
        if (evaluated) /* the sample's QP, solved when the outputs were evaluated */
            u0[0] = evaluated[OUT_u01], u0[1] = evaluated[OUT_u02];
        else if (sample(b, in, u0, err))
            return -1;
        const double move[2] = {u0[0] - b->u0[0], u0[1] - b->u0[1]};
        if (!bounded(b, move)) {
            char names[256];
            return err_set(err, "MpcPrefilter: the inputs %s make moves whose free response "
                                "overflows (u0 = [%s, %s])",
                           named_inputs(in, names, sizeof names), R(u0[0]), R(u0[1]));
        }
        if (clock_index_after(&b->clock, t, &next, err))
            return err_prefix(err, "MpcPrefilter: the step from t = %s is refused: ", R(t));
        b->head = (b->head + 1) % b->kept;           /* over du(k - kept), the oldest */
        b->ring[2 * b->head] = move[0];
        b->ring[2 * b->head + 1] = move[1];
        shift_free(b, move, newest(b, b->settle), 0);
        err->work += WORK_COST_MULTIPLY_ADD * 4ULL * (unsigned long long)(b->Np + b->settle);
        b->u0[0] = u0[0];
        b->u0[1] = u0[1];
        b->clock.next_index = next;
    }
    b->time = t + h;
    return 0;
}

int model_tune(ModelBlock *b, const double *p, Err *err)
{
    if (checked(p[P_u_min], p[P_u_max], p[P_du_max], err)) return -1;
    b->u_min = p[P_u_min];
    b->u_max = p[P_u_max];
    b->du_max = p[P_du_max];
    return 0;
}

void model_save(const ModelBlock *b, Writer *w)
{
    w_real(w, b->u0[0]);
    w_real(w, b->u0[1]);
    for (int l = 0; l < b->kept; l++) {     /* du(k-1), du(k-2) ... (N + Np of them) */
        const double *du = newest(b, l);
        w_real(w, du[0]);
        w_real(w, du[1]);
    }
    w_real(w, b->time);
    clock_save(&b->clock, w);
    w_real(w, b->u_min);
    w_real(w, b->u_max);
    w_real(w, b->du_max);
}

int model_load(ModelBlock *b, Reader *r, double time)
{
    double u0[2], now, limits[3];
    (void)time;
    if (r_real(r, &u0[0], "mpc.u0[0]") || r_real(r, &u0[1], "mpc.u0[1]")) return -1;
    for (int l = 0; l < b->kept; l++) {     /* stored newest first: ring[kept - l] */
        double *du = b->ring + 2 * ((b->kept - l) % b->kept);
        if (r_real(r, &du[0], "mpc.past_moves[%d][0]", l) ||
            r_real(r, &du[1], "mpc.past_moves[%d][1]", l))
            return -1;
    }
    b->head = 0;
    if (!bounded(b, NULL))
        return err_set(r->err, "state mpc.past_moves: the free response they predict overflows");
    replay_free(b, r->err);
    if (r_real(r, &now, "mpc.time") || clock_load(&b->clock, r, "mpc.clock")) return -1;
    for (int k = 0; k < 3; k++)
        if (r_real(r, &limits[k], "mpc.limits[%d]", k)) return -1;
    if (checked(limits[0], limits[1], limits[2], r->err)) return -1;
    b->u0[0] = u0[0];
    b->u0[1] = u0[1];
    b->time = now;
    b->u_min = limits[0];
    b->u_max = limits[1];
    b->du_max = limits[2];
    return 0;
}
