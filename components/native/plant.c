/*
 * plant.c -- the 2x2 grinding circuit (DESIGN section 4; components/runtime/plant.py):
 * y_i = sum_j g_ij (u_j + d_in_j) + d_out_i, y_i_meas = y_i + n_i, each g_ij
 * K (zero s + 1) exp(-delay s) / ((T1 s + 1)(T2 s + 1)) as an exact delayed LTI block.
 */
#include <stdlib.h>

#include "element.h"
#include "model.h"
#include "model_interface.h"

static const char *const NAMES[4] = ELEMENT_NAMES;
static const int FIELD[4][5] = ELEMENT_FIELDS;

struct ModelBlock {
    Lti g[4]; /* g11, g12, g21, g22 */
};

ModelBlock *model_new(const double *p, double t_start, Err *err)
{
    (void)t_start;
    for (int e = 0; e < 4; e++)
        if (element_validate(p, FIELD[e], NAMES[e], err)) return NULL;
    ModelBlock *b = (ModelBlock *)calloc(1, sizeof *b);
    if (!b) {
        err_set(err, "out of memory");
        return NULL;
    }
    for (int e = 0; e < 4; e++)
        if (element_block(&b->g[e], p, FIELD[e], NAMES[e], err)) {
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
