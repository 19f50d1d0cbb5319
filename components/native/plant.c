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

static const ElementSlots SLOTS[4] = ELEMENT_SLOTS;

struct ModelBlock {
    Lti g[4]; /* g11, g12, g21, g22 */
};

ModelBlock *model_new(const double *p, double t_start, Err *err)
{
    (void)t_start;
    AnyElement g[4];
    for (int e = 0; e < 4; e++)
        if (element_read(p, &SLOTS[e], &g[e], err)) return NULL;
    for (int e = 0; e < 4; e++)
        if (element_check(p, &SLOTS[e], &g[e], err)) return NULL;
    ModelBlock *b = (ModelBlock *)calloc(1, sizeof *b);
    if (!b) {
        err_set(err, "out of memory");
        return NULL;
    }
    for (int e = 0; e < 4; e++)
        if (element_init(&b->g[e], p, &SLOTS[e], &g[e], err)) {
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
        if (lti_load(&b->g[e], r, SLOTS[e].name, time)) return -1;
    return 0;
}
