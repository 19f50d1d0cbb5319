/*
 * fuzzy.c -- the sampled incremental Mamdani fuzzy PI (DESIGN section 6;
 * components/runtime/fuzzy_pi.py, fuzzy_engine.py, fuzzy_rules.py).
 *
 * At sample j: e = r - y, de = e - e_prev (0 at the first sample),
 * E = clip(GE e, -1, 1), DE = clip(GCE de, -1, 1), dU = f(E, DE) from the
 * 3x3 rule base, u0 = clip(u0_prev + GU dU, u_min, u_max), held between samples.
 * output_span 1: output terms N, Z, P cut to [-1, 1]; 2: full triangles on [-2, 2].
 * inference 0: min AND, min implication, max aggregation, exact centroid of the
 * clipped terms; 1: product AND, product implication, sum aggregation, whose
 * centroid is exactly sum_k W_k area_k centroid_k / sum_k W_k area_k.
 */
#include <stdlib.h>

#include "model.h"
#include "model_interface.h"

typedef struct {
    double a, b, c;
} Triangle;

/* input terms N, Z, P on [-1, 1] (fuzzy_rules.PI_TERMS) */
static const Triangle INPUT_TERMS[3] = {{-1.0, -1.0, 0.0}, {-1.0, 0.0, 1.0}, {0.0, 1.0, 1.0}};
static const Triangle WIDE_TERMS[3] = {{-2.0, -1.0, 0.0}, {-1.0, 0.0, 1.0}, {0.0, 1.0, 2.0}};
/* rows E = N, Z, P; columns DE = N, Z, P; entries dU (0 = N, 1 = Z, 2 = P) */
static const int TABLE[3][3] = {{0, 0, 1}, {0, 1, 2}, {1, 2, 2}};

struct ModelBlock {
    double GE, GCE, GU, u_min, u_max;
    int span, inference;
    SampleClock clock;
    double time, u0, e_prev;
    int sampled;
};

/* fuzzy_engine._memberships over INPUT_TERMS */
static void memberships(double x, double *m)
{
    for (int k = 0; k < 3; k++) {
        double a = INPUT_TERMS[k].a, b = INPUT_TERMS[k].b, c = INPUT_TERMS[k].c;
        if (x < a || x > c)
            m[k] = 0.0;
        else if (x <= b)
            m[k] = b > a ? (x - a) * (1.0 / (b - a)) : 1.0;
        else
            m[k] = c > b ? (c - x) * (1.0 / (c - b)) : 1.0;
    }
}

static int compare(const void *p, const void *q)
{
    double x = *(const double *)p, y = *(const double *)q;
    return x < y ? -1 : x > y;
}

/* fuzzy_engine.clipped_centroid: exact centroid of max_k min(levels[k], terms[k]) */
static int clipped_centroid(const Triangle *terms, const double *levels, double lo, double hi,
                            double *out, Err *err)
{
    double shape[3][5], edge[3][3][4], points[64];
    int nshape = 0, nedge[3], np = 0;
    points[np++] = lo;
    points[np++] = hi;
    for (int k = 0; k < 3; k++) {
        double h = levels[k];
        if (!(h > 0.0)) continue;
        double a = terms[k].a, b = terms[k].b, c = terms[k].c;
        double left = a + h * (b - a), right = c - h * (c - b);
        double *s = shape[nshape];
        s[0] = a, s[1] = left, s[2] = right, s[3] = c, s[4] = h;
        points[np++] = a, points[np++] = left, points[np++] = right, points[np++] = c;
        int ne = 0;
        double *e = edge[nshape][ne++];
        e[0] = left, e[1] = right, e[2] = 0.0, e[3] = h;
        if (left > a) {
            double slope = h / (left - a);
            e = edge[nshape][ne++];
            e[0] = a, e[1] = left, e[2] = slope, e[3] = -slope * a;
        }
        if (c > right) {
            double slope = -h / (c - right);
            e = edge[nshape][ne++];
            e[0] = right, e[1] = c, e[2] = slope, e[3] = -slope * c;
        }
        nedge[nshape++] = ne;
    }
    if (!nshape) return err_set(err, "no rule fires: the aggregated output set is empty");
    for (int i = 0; i < nshape; i++)
        for (int j = i + 1; j < nshape; j++) {
            if (shape[i][3] <= shape[j][0] || shape[j][3] <= shape[i][0]) continue;
            for (int p = 0; p < nedge[i]; p++)
                for (int q = 0; q < nedge[j]; q++) {
                    const double *e1 = edge[i][p], *e2 = edge[j][q];
                    if (e1[2] == e2[2]) continue;
                    double x = (e2[3] - e1[3]) / (e1[2] - e2[2]);
                    if (e1[0] < x && x < e1[1] && e2[0] < x && x < e2[1]) points[np++] = x;
                }
        }
    double grid[64], values[64];
    int ng = 0;
    for (int k = 0; k < np; k++)
        if (lo <= points[k] && points[k] <= hi) grid[ng++] = points[k];
    qsort(grid, (size_t)ng, sizeof *grid, compare);
    int unique = 0;
    for (int k = 0; k < ng; k++)
        if (!unique || grid[k] != grid[unique - 1]) grid[unique++] = grid[k];
    ng = unique;
    for (int g = 0; g < ng; g++) {
        double p = grid[g], best = 0.0;
        for (int k = 0; k < nshape; k++) {
            const double *s = shape[k];
            double a = s[0], top_left = s[1], r = s[2], c = s[3], h = s[4], m;
            if (a < p && p < c) {
                if (p < top_left)
                    m = h * (p - a) / (top_left - a);
                else if (p > r)
                    m = h * (c - p) / (c - r);
                else
                    m = h;
            } else if ((p == a && top_left == a) || (p == c && r == c)) {
                m = h;
            } else {
                continue;
            }
            if (m > best) best = m;
        }
        values[g] = best;
    }
    double area = 0.0, moment = 0.0, p = grid[0], fp = values[0];
    for (int g = 1; g < ng; g++) {
        double q = grid[g], fq = values[g], width = q - p;
        area += width * (fp + fq);
        moment += width * (p * (2.0 * fp + fq) + q * (fp + 2.0 * fq));
        p = q;
        fp = fq;
    }
    if (area <= 0.0) return err_set(err, "no rule fires: the aggregated output set is empty");
    *out = moment / (3.0 * area);
    return 0;
}

/* dU = f(E, DE) */
static int infer(const ModelBlock *b, double E, double DE, double *du, Err *err)
{
    double first[3], second[3], levels[3] = {0.0, 0.0, 0.0};
    memberships(E, first);
    memberships(DE, second);
    const Triangle *terms = b->span == 2 ? WIDE_TERMS : INPUT_TERMS;
    for (int i = 0; i < 3; i++)
        for (int j = 0; j < 3; j++) {
            int out = TABLE[i][j];
            if (b->inference == 1) {
                levels[out] += first[i] * second[j];
            } else {
                double w = first[i] < second[j] ? first[i] : second[j];
                if (w > levels[out]) levels[out] = w;
            }
        }
    if (b->inference == 0)
        return clipped_centroid(terms, levels, b->span == 2 ? -2.0 : -1.0,
                                b->span == 2 ? 2.0 : 1.0, du, err);
    double area = 0.0, moment = 0.0;
    for (int k = 0; k < 3; k++) {
        double mass = levels[k] * (0.5 * (terms[k].c - terms[k].a));
        area += mass;
        moment += mass * ((terms[k].a + terms[k].b + terms[k].c) / 3.0);
    }
    if (!(area > 0.0)) return err_set(err, "no rule fires: the aggregated output set is empty");
    *du = moment / area;
    return 0;
}

static int set_gains(ModelBlock *b, double GE, double GCE, double GU, Err *err)
{
    const char *names[3] = {"GE", "GCE", "GU"};
    double values[3] = {GE, GCE, GU};
    for (int k = 0; k < 3; k++)
        if (!isfin(values[k]))
            return err_set(err, "%s must be finite, got %s", names[k], R(values[k]));
    b->GE = GE, b->GCE = GCE, b->GU = GU;
    return 0;
}

ModelBlock *model_new(const double *p, double t_start, Err *err)
{
    ModelBlock *b = (ModelBlock *)calloc(1, sizeof *b);
    if (!b) {
        err_set(err, "out of memory");
        return NULL;
    }
#ifdef P_output_span
    b->span = (int)p[P_output_span];
#else
    b->span = 1;
#endif
#ifdef P_inference
    b->inference = (int)p[P_inference];
#else
    b->inference = 0;
#endif
    double u_start = p[P_u_start];
    if (set_gains(b, p[P_GE], p[P_GCE], p[P_GU], err) ||
        checked_limits(p[P_u_min], p[P_u_max], err)) {
        free(b);
        return NULL;
    }
    if (!isfin(u_start)) err_set(err, "u_start must be finite, got %s", R(u_start));
    else if (clock_init(&b->clock, p[P_sample_time], t_start, err) == 0) {
        if (b->span != 1 && b->span != 2)
            err_set(err, "output_span must be 1 or 2, got %d", b->span);
        else if (b->inference != 0 && b->inference != 1)
            err_set(err, "inference must be 0 or 1, got %d", b->inference);
        else {
            b->u_min = p[P_u_min];
            b->u_max = p[P_u_max];
            b->time = t_start;
            b->u0 = clip(u_start, b->u_min, b->u_max);
            return b;
        }
    }
    free(b);
    return NULL;
}

void model_free(ModelBlock *b) { free(b); }

/* (u0, e) at a sample */
static int compute(const ModelBlock *b, double r, double y, double *u0, double *e, Err *err)
{
    *e = r - y;
    if (!isfin(*e))
        return err_set(err, "FuzzyPrefilter: the error r - y overflows (r = %s, y = %s)", R(r),
                       R(y));
    double de = b->sampled ? *e - b->e_prev : 0.0, du;
    double E = clip(b->GE * *e, -1.0, 1.0), DE = clip(b->GCE * de, -1.0, 1.0);
    if (infer(b, E, DE, &du, err)) return -1;
    *u0 = clip(b->u0 + b->GU * du, b->u_min, b->u_max);
    return 0;
}

int model_evaluate(const ModelBlock *b, const double *in, double *out, Err *err)
{
    double e;
    if (!clock_is_due(&b->clock, b->time)) {
        out[OUT_u0] = b->u0;
        return 0;
    }
    return compute(b, in[IN_r], in[IN_y], &out[OUT_u0], &e, err);
}

int model_step(ModelBlock *b, double t, double h, const double *in, const double *evaluated,
               Err *err)
{
    (void)evaluated; /* computed again here: cheap */
    if (clock_is_due(&b->clock, t)) {
        double u0, e;
        long long next_index;
        if (compute(b, in[IN_r], in[IN_y], &u0, &e, err) ||
            clock_index_after(&b->clock, t, &next_index, err))
            return -1;
        b->u0 = u0, b->e_prev = e, b->sampled = 1;
        b->clock.next_index = next_index;
    }
    b->time = t + h;
    return 0;
}

int model_tune(ModelBlock *b, const double *p, Err *err)
{
    ModelBlock trial = *b;
    if (checked_limits(p[P_u_min], p[P_u_max], err) ||
        set_gains(&trial, p[P_GE], p[P_GCE], p[P_GU], err))
        return -1;
    trial.u_min = p[P_u_min];
    trial.u_max = p[P_u_max];
    *b = trial;
    return 0;
}

void model_save(const ModelBlock *b, Writer *w)
{
    w_real(w, b->u0);
    w_real(w, b->e_prev);
    w_bool(w, b->sampled);
    w_real(w, b->time);
    clock_save(&b->clock, w);
}

int model_load(ModelBlock *b, Reader *r, double time)
{
    (void)time;
    return r_real(r, &b->u0, "fuzzy.u0") || r_real(r, &b->e_prev, "fuzzy.e_prev") ||
                   r_bool(r, &b->sampled, "fuzzy.sampled") || r_real(r, &b->time, "fuzzy.time") ||
                   clock_load(&b->clock, r, "fuzzy.clock")
               ? -1
               : 0;
}
