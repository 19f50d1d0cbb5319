/*
 * lti.c -- delayed LTI blocks solved exactly for piecewise-constant inputs
 * (lti.h; a line-by-line port of components/runtime/lti.py).
 */
#include "lti.h"

#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#define M_MAX (LTI_MAX_STATES + 1)

int poly_strip(const double *c, int n, double *out)
{
    int first = 0;
    while (first < n && c[first] == 0.0) first++;
    if (first == n) {
        out[0] = 0.0;
        return 1;
    }
    for (int k = first; k < n; k++) out[k - first] = c[k];
    return n - first;
}

int poly_mul(const double *a, int na, const double *b, int nb, double *out)
{
    double p[2 * M_MAX], q[2 * M_MAX];
    na = poly_strip(a, na, p);
    nb = poly_strip(b, nb, q);
    for (int k = 0; k < na + nb - 1; k++) {
        double s = 0.0;
        int started = 0;
        for (int j = 0; j < na; j++)
            if (k - j >= 0 && k - j < nb) {
                s = started ? s + p[j] * q[k - j] : p[j] * q[k - j];
                started = 1;
            }
        out[k] = s;
    }
    return na + nb - 1;
}

/* -- matrix exponential ----------------------------------------------------------- */

static const int DEGREES[] = {3, 5, 7, 9};
static const double THETA[] = {1.495585217958292e-2, 2.539398330063230e-1,
                               9.504178996162932e-1, 2.097847961257068e0};
static const double THETA13 = 5.371920351148152e0;
static const double PADE[][14] = {
    {120.0, 60.0, 12.0, 1.0},
    {30240.0, 15120.0, 3360.0, 420.0, 30.0, 1.0},
    {17297280.0, 8648640.0, 1995840.0, 277200.0, 25200.0, 1512.0, 56.0, 1.0},
    {17643225600.0, 8821612800.0, 2075673600.0, 302702400.0, 30270240.0, 2162160.0,
     110880.0, 3960.0, 90.0, 1.0},
    {64764752532480000.0, 32382376266240000.0, 7771770303897600.0, 1187353796428800.0,
     129060195264000.0, 10559470521600.0, 670442572800.0, 33522128640.0, 1323241920.0,
     40840800.0, 960960.0, 16380.0, 182.0, 1.0}};

static void matmul(const double *a, const double *b, int m, double *out)
{
    double r[M_MAX * M_MAX];
    for (int i = 0; i < m; i++)
        for (int j = 0; j < m; j++) {
            double s = 0.0;
            for (int k = 0; k < m; k++) s += a[i * m + k] * b[k * m + j];
            r[i * m + j] = s;
        }
    memcpy(out, r, (size_t)(m * m) * sizeof *out);
}

/* out = sum_k c[k] * mats[k] (left to right), plus c0 on the diagonal if `identity`. */
static void combine(int m, int count, const double *c, const double *const *mats, double c0,
                    int identity, double *out)
{
    for (int i = 0; i < m * m; i++) {
        double s = c[0] * mats[0][i];
        for (int k = 1; k < count; k++) s += c[k] * mats[k][i];
        if (identity) s += (i % (m + 1) == 0) ? c0 : 0.0;
        out[i] = s;
    }
}

/* Solve p X = q (m x m, m right-hand sides) by LU with partial pivoting; -1 if singular. */
static int solve(double *p, double *q, int m)
{
    for (int col = 0; col < m; col++) {
        int piv = col;
        for (int i = col + 1; i < m; i++)
            if (fabs(p[i * m + col]) > fabs(p[piv * m + col])) piv = i;
        if (p[piv * m + col] == 0.0) return -1;
        if (piv != col)
            for (int j = 0; j < m; j++) {
                double t = p[col * m + j];
                p[col * m + j] = p[piv * m + j];
                p[piv * m + j] = t;
                t = q[col * m + j];
                q[col * m + j] = q[piv * m + j];
                q[piv * m + j] = t;
            }
        for (int i = col + 1; i < m; i++) {
            double f = p[i * m + col] / p[col * m + col];
            if (f == 0.0) continue;
            for (int j = col + 1; j < m; j++) p[i * m + j] -= f * p[col * m + j];
            for (int j = 0; j < m; j++) q[i * m + j] -= f * q[col * m + j];
        }
    }
    for (int i = m - 1; i >= 0; i--)
        for (int j = 0; j < m; j++) {
            double s = q[i * m + j];
            for (int k = i + 1; k < m; k++) s -= p[i * m + k] * q[k * m + j];
            q[i * m + j] = s / p[i * m + i];
        }
    return 0;
}

static void pade(const double *a, int m, int which, int squarings, double *out)
{
    const double *b = PADE[which];
    int degree = which < 4 ? DEGREES[which] : 13;
    double a2[M_MAX * M_MAX] = {0}, u[M_MAX * M_MAX] = {0}, v[M_MAX * M_MAX] = {0};
    matmul(a, a, m, a2);
    if (degree < 13) {
        double power[M_MAX * M_MAX];
        for (int i = 0; i < m * m; i++) {
            int diag = i % (m + 1) == 0;
            power[i] = diag ? 1.0 : 0.0;
            u[i] = diag ? b[1] : 0.0;
            v[i] = diag ? b[0] : 0.0;
        }
        for (int k = 1; k <= degree / 2; k++) {
            matmul(power, a2, m, power);
            for (int i = 0; i < m * m; i++) {
                u[i] = u[i] + b[2 * k + 1] * power[i];
                v[i] = v[i] + b[2 * k] * power[i];
            }
        }
        matmul(a, u, m, u);
    } else {
        double a4[M_MAX * M_MAX] = {0}, a6[M_MAX * M_MAX] = {0}, t[M_MAX * M_MAX] = {0};
        matmul(a2, a2, m, a4);
        matmul(a4, a2, m, a6);
        const double *inner[] = {a6, a4, a2};
        double cu[] = {b[13], b[11], b[9]}, cv[] = {b[12], b[10], b[8]};
        combine(m, 3, cu, inner, 0.0, 0, t);
        matmul(a6, t, m, t);
        double cu2[] = {1.0, b[7], b[5], b[3]};
        const double *outer[] = {t, a6, a4, a2};
        combine(m, 4, cu2, outer, b[1], 1, u);
        matmul(a, u, m, u);
        combine(m, 3, cv, inner, 0.0, 0, t);
        matmul(a6, t, m, t);
        double cv2[] = {1.0, b[6], b[4], b[2]};
        combine(m, 4, cv2, outer, b[0], 1, v);
    }
    double p[M_MAX * M_MAX];
    for (int i = 0; i < m * m; i++) {
        p[i] = v[i] - u[i];
        out[i] = v[i] + u[i];
    }
    if (solve(p, out, m) != 0)
        for (int i = 0; i < m * m; i++) out[i] = NAN; /* numpy: "Singular matrix" */
    for (int s = 0; s < squarings; s++) matmul(out, out, m, out);
}

int lti_expm(const double *a, int m, double *out, double *norm_out,
             unsigned long long *work_out)
{
    double norm = 0.0;
    for (int j = 0; j < m; j++) {
        double s = 0.0;
        for (int i = 0; i < m; i++) s += fabs(a[i * m + j]);
        if (s > norm || j == 0) norm = s;
    }
    if (norm_out) *norm_out = norm;
    if (!isfin(norm)) return -1;
    for (int k = 0; k < 4; k++)
        if (norm <= THETA[k]) {
            if (work_out) *work_out += WORK_COST_EXPM;
            pade(a, m, k, 0, out);
            return 0;
        }
    double e = ceil(log2(norm / THETA13));
    int squarings = e > 0.0 ? (int)e : 0;
    if (squarings > LTI_MAX_SQUARINGS) return squarings;
    if (work_out) *work_out += WORK_COST_EXPM + WORK_COST_SQUARING * (unsigned long long)squarings;
    double scaled[M_MAX * M_MAX];
    for (int i = 0; i < m * m; i++) scaled[i] = a[i] / ldexp(1.0, squarings);
    pade(scaled, m, 4, squarings, out);
    return 0;
}

/* -- the block ------------------------------------------------------------------------ */

static double cache_key(double tau)
{
    int exponent;
    double mantissa = frexp(tau, &exponent);
    return ldexp(nearbyint(mantissa * 35184372088832.0), exponent - 45); /* 2**45 */
}

/* (Phi, Gamma) over tau: a block of n*n + n doubles in the cache, or NULL with the message. */
static const double *transition(Lti *b, double tau, Err *err)
{
    int n = b->n, m = n + 1;
    double key = cache_key(tau);
    for (int k = 0; k < b->cache_count; k++)
        if (b->cache_key[k] == key) return b->cache + (size_t)k * (size_t)(n * n + n);
    double scaled[M_MAX * M_MAX] = {0}, exp[M_MAX * M_MAX] = {0};
    int finite_scaled = 1;
    for (int i = 0; i < m; i++)
        for (int j = 0; j < m; j++) {
            double aug = i < n ? (j < n ? b->A[i * n + j] : b->B[i]) : 0.0;
            scaled[i * m + j] = aug * key;
            finite_scaled &= isfin(scaled[i * m + j]);
        }
    double norm;
    int status = finite_scaled ? lti_expm(scaled, m, exp, &norm, &err->work) : 0;
    if (!finite_scaled) {
        memcpy(exp, scaled, sizeof scaled);
    } else if (status == -1) {
        err_set(err, "expm: the matrix norm overflows");
        return NULL;
    } else if (status > 0) {
        char text[32];
        snprintf(text, sizeof text, "%.3g", norm);
        err_set(err, "over %s s: the matrix exponential needs %d squarings (1-norm %s), more "
                     "than the limit of %d (a step this long for time constants this short)",
                R(tau), status, text, LTI_MAX_SQUARINGS);
        return NULL;
    }
    for (int i = 0; i < m * m; i++)
        if (!isfin(exp[i])) {
            err_set(err, "the matrix exponential over %s s is not finite", R(tau));
            return NULL;
        }
    int slot = b->cache_count < LTI_CACHE ? b->cache_count++ : b->cache_next;
    if (b->cache_count == LTI_CACHE && slot == b->cache_next)
        b->cache_next = (b->cache_next + 1) % LTI_CACHE;
    double *entry = b->cache + (size_t)slot * (size_t)(n * n + n);
    for (int i = 0; i < n; i++) {
        for (int j = 0; j < n; j++) entry[i * n + j] = exp[i * m + j];
        entry[n * n + i] = exp[i * m + n];
    }
    b->cache_key[slot] = key;
    return entry;
}

int lti_init(Lti *b, const double *num, int nnum, const double *den, int nden, double delay,
             Err *err)
{
    memset(b, 0, sizeof *b);
    if (!isfin(delay) || delay < 0.0)
        return err_set(err, "delay must be finite and >= 0, got %s", R(delay));
    double p[2 * M_MAX], q[2 * M_MAX];
    nnum = poly_strip(num, nnum, p);
    nden = poly_strip(den, nden, q);
    for (int k = 0; k < nnum; k++)
        if (!isfin(p[k])) return err_set(err, "transfer function coefficients must be finite");
    for (int k = 0; k < nden; k++)
        if (!isfin(q[k])) return err_set(err, "transfer function coefficients must be finite");
    if (q[0] == 0.0) return err_set(err, "the denominator polynomial is zero");
    int n = nden - 1;
    if (nnum - 1 > n)
        return err_set(err, "transfer function is improper: numerator degree %d exceeds "
                            "denominator degree %d", nnum - 1, n);
    if (n > LTI_MAX_STATES)
        return err_set(err, "a realisation of order %d exceeds the %d states of this FMU", n,
                       LTI_MAX_STATES);
    double bb[M_MAX] = {0.0};
    for (int k = 0; k < nnum; k++) bb[n + 1 - nnum + k] = p[k] / q[0];
    b->n = n;
    b->D = bb[0];
    int finite_all = isfin(b->D);
    for (int k = 0; k < n; k++) {
        double a = q[k + 1] / q[0];
        b->A[k] = -a; /* first row */
        b->C[k] = bb[k + 1] - b->D * a;
        finite_all &= isfin(b->A[k]) && isfin(b->C[k]);
    }
    for (int i = 1; i < n; i++) b->A[i * n + i - 1] = 1.0;
    if (n) b->B[0] = 1.0;
    if (!finite_all)
        return err_set(err, "the transfer function realises into non-finite state-space "
                            "coefficients (a coefficient ratio overflows)");
    b->delay = delay;
    b->cache = (double *)malloc(sizeof(double) * LTI_CACHE * (size_t)(n * n + n + 1));
    if (!b->cache) return err_set(err, "out of memory");
    if (n && !transition(b, 1.0, err)) { /* refuses a non-finite exponential now */
        lti_free(b);
        return -1;
    }
    return 0;
}

void lti_free(Lti *b)
{
    free(b->cache);
    free(b->pending);
    b->cache = NULL;
    b->pending = NULL;
    b->count = b->cap = b->head = 0;
}

static double dot_c(const Lti *b, const double *x)
{
    double s = 0.0;
    for (int k = 0; k < b->n; k++) s += b->C[k] * x[k];
    return s;
}

double lti_output(const Lti *b) { return b->n ? dot_c(b, b->x) + b->D * b->v : b->D * b->v; }

double lti_peek_output(const Lti *b, double u)
{
    double v = b->delay == 0.0 ? u : b->v;
    return (b->n ? dot_c(b, b->x) : 0.0) + b->D * v;
}

static const Switch *pending_at(const Lti *b, size_t k) { return &b->pending[(b->head + k) % b->cap]; }

static int propagate(Lti *b, double *x, double v, double tau, Err *err)
{
    if (!b->n) return 0;
    const double *entry = transition(b, tau, err);
    if (!entry) return -1;
    int n = b->n;
    double y[LTI_MAX_STATES];
    for (int i = 0; i < n; i++) {
        double s = 0.0;
        for (int j = 0; j < n; j++) s += entry[i * n + j] * x[j];
        y[i] = s + entry[n * n + i] * v;
    }
    memcpy(x, y, (size_t)n * sizeof *x);
    return 0;
}

/* Room for one more queued switch, up to LTI_MAX_PENDING (growing is not an
 * observable change; a full queue is refused by the caller). */
static int reserve(Lti *b, Err *err)
{
    if (b->count < b->cap || b->cap >= LTI_MAX_PENDING) return 0;
    size_t cap = b->cap ? 2 * b->cap : 16;
    if (cap > LTI_MAX_PENDING) cap = LTI_MAX_PENDING;
    Switch *grown = (Switch *)malloc(cap * sizeof *grown);
    if (!grown) return err_set(err, "out of memory");
    for (size_t k = 0; k < b->count; k++) grown[k] = *pending_at(b, k);
    free(b->pending);
    b->pending = grown;
    b->cap = cap;
    b->head = 0;
    return 0;
}

int lti_stepped(Lti *b, double u, double t_from, double t_to, LtiStep *s, Err *err)
{
    if (!isfin(u)) return err_set(err, "DelayedLTI: input must be finite, got %s", R(u));
    double v = b->v;
    s->appended = 0;
    if (u != b->last_input) {
        if (b->delay == 0.0) {
            v = u;
        } else {
            if (reserve(b, err)) return -1;
            s->appended = 1;
            s->append.time = t_from + b->delay;
            s->append.value = u;
        }
    }
    double tol = 1e-12 * (fabs(t_to) > 1.0 ? fabs(t_to) : 1.0); /* lti.switch_tolerance */
    double t = t_from;
    memcpy(s->x, b->x, sizeof s->x);
    size_t queued = b->count, total = queued + (size_t)s->appended, used = 0;
    unsigned long long intervals = 0;
    while (used < total) {
        const Switch *sw = used < queued ? pending_at(b, used) : &s->append;
        if (sw->time >= t_to - tol) break;
        if (sw->time > t + tol) {
            if (propagate(b, s->x, v, sw->time - t, err)) return -1;
            t = sw->time;
            intervals++;
        }
        v = sw->value;
        used++;
    }
    if (t_to - t > tol) {
        if (propagate(b, s->x, v, t_to - t, err)) return -1;
        intervals++;
    }
    err->work += WORK_COST_INTERVAL * intervals;
    if (s->appended && total - used > LTI_MAX_PENDING)
        return err_set(err, "the input %s at t = %s would be delayed switch number %d in the "
                            "queue of this block (limit %d: the delay %s s spans too many input "
                            "changes; use a longer step)", R(u), R(t_from), LTI_MAX_PENDING + 1,
                       LTI_MAX_PENDING, R(b->delay));
    while (used < total) {
        const Switch *sw = used < queued ? pending_at(b, used) : &s->append;
        if (sw->time > t_to + tol) break;
        v = sw->value;
        used++;
    }
    double y = (b->n ? dot_c(b, s->x) : 0.0) + b->D * v;
    if (!isfin(y))
        return err_set(err, "the state at t = %s is not finite (the input %s overflows it)",
                       R(t_to), R(u));
    s->v = v;
    s->last_input = u;
    s->used = used;
    s->y = y;
    return 0;
}

void lti_commit(Lti *b, const LtiStep *s)
{
    /* the crossed switches leave first: a full queue has room for the new one then
     * (lti_stepped refused a step that would leave more than LTI_MAX_PENDING) */
    size_t queued = b->count, popped = s->used < queued ? s->used : queued;
    b->head = b->cap ? (b->head + popped) % b->cap : 0;
    b->count -= popped;
    if (s->appended && s->used <= queued) { /* not crossed yet; room reserved by lti_stepped */
        b->pending[(b->head + b->count) % b->cap] = s->append;
        b->count++;
    }
    memcpy(b->x, s->x, sizeof b->x);
    b->v = s->v;
    b->last_input = s->last_input;
}

void lti_save(const Lti *b, Writer *w)
{
    for (int k = 0; k < b->n; k++) w_real(w, b->x[k]);
    w_real(w, b->v);
    w_real(w, b->last_input);
    w_int(w, (long long)b->count);
    for (size_t k = 0; k < b->count; k++) {
        w_real(w, pending_at(b, k)->time);
        w_real(w, pending_at(b, k)->value);
    }
}

int lti_load(Lti *b, Reader *r, const char *where, double time)
{
    for (int k = 0; k < b->n; k++)
        if (r_real(r, &b->x[k], "%s.x[%d]", where, k)) return -1;
    if (r_real(r, &b->v, "%s.v", where) || r_real(r, &b->last_input, "%s.last_input", where))
        return -1;
    long long count;
    if (r_int(r, 0, LTI_MAX_PENDING, &count, "%s.pending (its length)", where)) return -1;
    b->count = 0;
    for (long long k = 0; k < count; k++) {
        Switch sw;
        if (r_real(r, &sw.time, "%s.pending[%lld][0]", where, k) ||
            r_real(r, &sw.value, "%s.pending[%lld][1]", where, k) || reserve(b, r->err))
            return -1;
        if (b->count && sw.time < pending_at(b, b->count - 1)->time)
            return err_set(r->err, "state %s.pending: switch times must not decrease", where);
        if (!(sw.time > time && sw.time <= time + b->delay))
            return err_set(r->err, "state %s.pending[%lld][0] = %s is outside (time, time + "
                                   "delay] = (%s, %s]", where, k, R(sw.time), R(time),
                           R(time + b->delay));
        b->pending[(b->head + b->count) % b->cap] = sw;
        b->count++;
    }
    if (b->count && b->last_input != pending_at(b, b->count - 1)->value)
        return err_set(r->err, "state %s.last_input = %s must be the last pending switch's "
                               "value %s", where, R(b->last_input),
                       R(pending_at(b, b->count - 1)->value));
    if (!b->count && b->last_input != b->v)
        return err_set(r->err, "state %s.last_input = %s must be v = %s (no switch is pending)",
                       where, R(b->last_input), R(b->v));
    return 0;
}
