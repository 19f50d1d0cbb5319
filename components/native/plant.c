/*
 * plant.c -- the 2x2 grinding circuit (DESIGN section 4; components/runtime/plant.py):
 * y_i = sum_j g_ij (u_j + d_in_j) + d_out_i, y_i_meas = y_i + n_i, each g_ij
 * K (zero s + 1) exp(-delay s) / ((T1 s + 1)(T2 s + 1)) or, in the coefficient form
 * g_num[1..9], g_den[1..9] (DESIGN 13), any stable N(s) exp(-delay s) / D(s), as an
 * exact delayed LTI block.
 */
#include <stdlib.h>

#include "element.h"
#include "eq1.h"
#include "model.h"
#include "model_interface.h"

#if OUT_y1 != 0 || OUT_y2 != 1 || OUT_y1_meas != 2 || OUT_y2_meas != 3
#error "plant_outputs (support.c) writes y1, y2, y1_meas, y2_meas in this order"
#endif

static const char *const NAMES[4] = ELEMENT_NAMES;
static const int FIELD[4][5] = ELEMENT_FIELDS;
/* the coefficient form (DESIGN 13): the first index of g_num[1..9] and g_den[1..9] */
static const int COEFFS[4][2] = {{P_g11_num_1, P_g11_den_1}, {P_g12_num_1, P_g12_den_1},
                                 {P_g21_num_1, P_g21_den_1}, {P_g22_num_1, P_g22_den_1}};
static const char *const SECTION5[4][4] = {{"g11_K", "g11_zero", "g11_T1", "g11_T2"},
                                           {"g12_K", "g12_zero", "g12_T1", "g12_T2"},
                                           {"g21_K", "g21_zero", "g21_T1", "g21_T2"},
                                           {"g22_K", "g22_zero", "g22_T1", "g22_T2"}};
static const double DEFAULTS[4][4] = {
    {DEFAULT_g11_K, DEFAULT_g11_zero, DEFAULT_g11_T1, DEFAULT_g11_T2},
    {DEFAULT_g12_K, DEFAULT_g12_zero, DEFAULT_g12_T1, DEFAULT_g12_T2},
    {DEFAULT_g21_K, DEFAULT_g21_zero, DEFAULT_g21_T1, DEFAULT_g21_T2},
    {DEFAULT_g22_K, DEFAULT_g22_zero, DEFAULT_g22_T1, DEFAULT_g22_T2}};

struct ModelBlock {
    Lti g[4]; /* g11, g12, g21, g22 */
};

/* one element in coefficient form */
typedef struct {
    int chosen, nnum, nden;
    double num[EQ1_COEFFS], den[EQ1_COEFFS], delay;
} Rational;

/* RationalElement.validate */
static int rational_validate(const Rational *g, const char *name, Err *err)
{
    if (g->nnum > g->nden)
        return err_set(err, "%s: deg N = %d > deg D = %d makes the element improper", name,
                       g->nnum - 1, g->nden - 1);
    if (g->delay < 0.0)
        return err_set(err, "%s_delay must be >= 0 (a time constant or delay), got %s", name,
                       R(g->delay));
    if (eq1_check_poles(g->den, g->nden, name, err)) return -1;
    if (g->nnum == g->nden && g->num[0] != 0.0 && g->delay == 0.0)
        return element_feedthrough(name, err);
    return 0;
}

ModelBlock *model_new(const double *p, double t_start, Err *err)
{
    (void)t_start;
    Rational g[4];
    for (int e = 0; e < 4; e++) {
        g[e].chosen = coefficient_form(p, COEFFS[e][0], COEFFS[e][1], NAMES[e], FIELD[e],
                                       SECTION5[e], DEFAULTS[e], 4, g[e].num, &g[e].nnum,
                                       g[e].den, &g[e].nden, err);
        if (g[e].chosen < 0) return NULL;
        g[e].delay = p[FIELD[e][4]];
    }
    for (int e = 0; e < 4; e++)
        if (g[e].chosen ? rational_validate(&g[e], NAMES[e], err)
                        : element_validate(p, FIELD[e], NAMES[e], err))
            return NULL;
    ModelBlock *b = (ModelBlock *)calloc(1, sizeof *b);
    if (!b) {
        err_set(err, "out of memory");
        return NULL;
    }
    for (int e = 0; e < 4; e++) {
        int failed = g[e].chosen ? lti_init(&b->g[e], g[e].num, g[e].nnum, g[e].den, g[e].nden,
                                            g[e].delay, err) &&
                                       err_prefix(err, "%s in coefficient form with %s_delay = "
                                                       "%s: ", NAMES[e], NAMES[e], R(g[e].delay))
                                 : element_block(&b->g[e], p, FIELD[e], NAMES[e], err);
        if (failed) {
            model_free(b);
            return NULL;
        }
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
    double yp[2] = {lti_output(&b->g[0]) + lti_output(&b->g[1]),
                    lti_output(&b->g[2]) + lti_output(&b->g[3])};
    return plant_outputs("GrindingCircuit", yp, in[IN_d_out1], in[IN_d_out2], in[IN_n1],
                         in[IN_n2], out, err);
}

int model_step(ModelBlock *b, double t, double h, const double *in, const double *evaluated,
               Err *err)
{
    (void)evaluated; /* computed again here: cheap */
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

/* no tunable parameters: the FMI layer refuses changes of fixed ones */
MODEL_NOT_TUNABLE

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
