/*
 * plant.c -- the 2x2 grinding circuit (DESIGN section 4; components/runtime/plant.py):
 * y_i = sum_j g_ij (u_j + d_in_j) + d_out_i, y_i_meas = y_i + n_i, each g_ij
 * K (zero s + 1) exp(-delay s) / ((T1 s + 1)(T2 s + 1)) as an exact delayed LTI block.
 */
#include <stdlib.h>

#include "lti.h"
#include "model.h"
#include "model_interface.h"

static const char *const NAMES[4] = {"g11", "g12", "g21", "g22"};
static const char *const FIELDS[5] = {"K", "zero", "T1", "T2", "delay"};
/* parameter index of field f of element e */
static const int FIELD[4][5] = {
    {P_g11_K, P_g11_zero, P_g11_T1, P_g11_T2, P_g11_delay},
    {P_g12_K, P_g12_zero, P_g12_T1, P_g12_T2, P_g12_delay},
    {P_g21_K, P_g21_zero, P_g21_T1, P_g21_T2, P_g21_delay},
    {P_g22_K, P_g22_zero, P_g22_T1, P_g22_T2, P_g22_delay}};

struct ModelBlock {
    Lti g[4]; /* g11, g12, g21, g22 */
};

/* ElementParameters.validate */
static int validate(const double *p, int e, Err *err)
{
    const char *name = NAMES[e];
    for (int f = 0; f < 5; f++)
        if (!isfin(p[FIELD[e][f]]))
            return err_set(err, "%s_%s must be finite, got %s", name, FIELDS[f], R(p[FIELD[e][f]]));
    for (int f = 2; f < 5; f++)
        if (p[FIELD[e][f]] < 0.0)
            return err_set(err, "%s_%s must be >= 0 (a time constant or delay), got %s", name,
                           FIELDS[f], R(p[FIELD[e][f]]));
    double zero = p[FIELD[e][1]], T1 = p[FIELD[e][2]], T2 = p[FIELD[e][3]];
    if (T1 == 0.0 && T2 == 0.0 && zero != 0.0)
        return err_set(err, "%s: zero=%s with T1 = T2 = 0 makes the element improper", name,
                       R(zero));
    int lags = (T1 != 0.0) + (T2 != 0.0);
    if (lags == (zero != 0.0) && p[FIELD[e][4]] == 0.0)
        return err_set(err, "%s: without a delay an element of relative degree 0 passes u "
                            "straight to y, but the plant's outputs declare no same-instant "
                            "dependence on u; give %s_delay > 0 or a lag", name, name);
    return 0;
}

static int element(Lti *g, const double *p, int e, Err *err)
{
    const int *f = FIELD[e];
    double K = p[f[0]], zero = p[f[1]], T1 = p[f[2]], T2 = p[f[3]], delay = p[f[4]];
    double num[2] = {K * zero, K}, den[LTI_MAX_COEFFS];
    double l1[2] = {T1, 1.0}, l2[2] = {T2, 1.0};
    int nden = poly_mul(l1, 2, l2, 2, den);
    if (lti_init(g, num, 2, den, nden, delay, err) == 0) return 0;
    const char *n = NAMES[e];
    return err_prefix(err, "%s_K = %s, %s_zero = %s, %s_T1 = %s, %s_T2 = %s, %s_delay = %s: ", n,
                      R(K), n, R(zero), n, R(T1), n, R(T2), n, R(delay));
}

ModelBlock *model_new(const double *p, double t_start, Err *err)
{
    (void)t_start;
    for (int e = 0; e < 4; e++)
        if (validate(p, e, err)) return NULL;
    ModelBlock *b = (ModelBlock *)calloc(1, sizeof *b);
    if (!b) {
        err_set(err, "out of memory");
        return NULL;
    }
    for (int e = 0; e < 4; e++)
        if (element(&b->g[e], p, e, err)) {
            model_free(b);
            return NULL;
        }
    return b;
}

void model_free(ModelBlock *b)
{
    if (!b) return;
    for (int e = 0; e < 4; e++) lti_free(&b->g[e]);
    free(b);
}

int model_evaluate(const ModelBlock *b, const double *in, double *out, Err *err)
{
    double d_out1 = in[IN_d_out1], d_out2 = in[IN_d_out2], n1 = in[IN_n1], n2 = in[IN_n2];
    double y1 = lti_output(&b->g[0]) + lti_output(&b->g[1]) + d_out1;
    double y2 = lti_output(&b->g[2]) + lti_output(&b->g[3]) + d_out2;
    out[OUT_y1] = y1;
    out[OUT_y2] = y2;
    out[OUT_y1_meas] = y1 + n1;
    out[OUT_y2_meas] = y2 + n2;
    for (int k = 0; k < 4; k++)
        if (!isfin(out[k]))
            return err_set(err, "GrindingCircuit: the inputs d_out1 = %s, d_out2 = %s, n1 = %s, "
                                "n2 = %s make an output non-finite", R(d_out1), R(d_out2),
                           R(n1), R(n2));
    return 0;
}

int model_step(ModelBlock *b, double t, double h, const double *in, Err *err)
{
    double u1 = in[IN_u1], u2 = in[IN_u2], d_in1 = in[IN_d_in1], d_in2 = in[IN_d_in2];
    double w[2] = {u1 + d_in1, u2 + d_in2}, t_next = t + h;
    LtiStep s[4];
    int failed = 0;
    for (int e = 0; e < 4 && !failed; e++)
        failed = lti_stepped(&b->g[e], w[e % 2], t, t_next, &s[e], err) != 0;
    for (int i = 0; i < 2 && !failed; i++)
        if (!isfin(s[2 * i].y + s[2 * i + 1].y)) {
            err_set(err, "an output is not finite");
            failed = 1;
        }
    if (failed)
        return err_prefix(err, "GrindingCircuit: the step to t = %s with u1 = %s, u2 = %s, "
                               "d_in1 = %s, d_in2 = %s is refused: ", R(t_next), R(u1), R(u2),
                          R(d_in1), R(d_in2));
    for (int e = 0; e < 4; e++) lti_commit(&b->g[e], &s[e]);
    return 0;
}

int model_tune(ModelBlock *b, const double *p, Err *err)
{
    (void)b;
    (void)p;
    (void)err;
    return 0; /* no tunable parameters: the FMI layer refuses changes of fixed ones */
}

void model_save(const ModelBlock *b, Writer *w)
{
    for (int e = 0; e < 4; e++) lti_save(&b->g[e], w);
}

int model_load(ModelBlock *b, Reader *r, double time)
{
    for (int e = 0; e < 4; e++)
        if (lti_load(&b->g[e], r, NAMES[e], time)) return -1;
    return 0;
}
