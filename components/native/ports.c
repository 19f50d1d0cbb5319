/*
 * ports.c -- PlantPorts (components/runtime/ports.py): the loop's disturbances and noise
 * around a plant FMU that has none of its own.  v = u + d_in, y = yp + d_out,
 * y_meas = y + n, each at the same instant; no state beyond the time.
 */
#include <stdlib.h>

#include "model.h"
#include "model_interface.h"

struct ModelBlock {
    double time;
};

ModelBlock *model_new(const double *p, double t_start, Err *err)
{
    (void)p;
    ModelBlock *b = (ModelBlock *)calloc(1, sizeof *b);
    if (!b) err_set(err, "out of memory");
    else b->time = t_start;
    return b;
}

void model_free(ModelBlock *b) { free(b); }

int model_evaluate(const ModelBlock *b, const double *in, double *out, Err *err)
{
    (void)b;
    (void)err;
    out[OUT_v1] = in[IN_u1] + in[IN_d_in1];
    out[OUT_v2] = in[IN_u2] + in[IN_d_in2];
    out[OUT_y1] = in[IN_yp1] + in[IN_d_out1];
    out[OUT_y2] = in[IN_yp2] + in[IN_d_out2];
    out[OUT_y1_meas] = out[OUT_y1] + in[IN_n1];
    out[OUT_y2_meas] = out[OUT_y2] + in[IN_n2];
    return 0;
}

MODEL_TIME_STATE("ports")
MODEL_NOT_TUNABLE
