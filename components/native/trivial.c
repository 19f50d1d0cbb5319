/*
 * trivial.c -- the model of the FMI-call floor's trivial C FMUs (benchmark
 * only, scenarios/benchmark_floor.py; never built into fmus/).  Built with the
 * model_interface.h of any block, so it has that block's variables, value
 * references and dependencies, and the shared FMI layer: only the model work
 * is gone.  Like the trivial Python FMUs, each step copies input k to output
 * k (outputs beyond the inputs hold 1) and the outputs hold those values
 * until the next step.
 */
#include <stdlib.h>

#include "model.h"
#include "model_interface.h"

struct ModelBlock {
    double out[N_OUTPUTS];
};

ModelBlock *model_new(const double *p, double t_start, Err *err)
{
    (void)p;
    (void)t_start;
    ModelBlock *b = (ModelBlock *)calloc(1, sizeof *b);
    if (!b) err_set(err, "out of memory");
    return b;
}

void model_free(ModelBlock *b) { free(b); }

int model_evaluate(const ModelBlock *b, const double *in, double *out, Err *err)
{
    (void)in;
    (void)err;
    for (int k = 0; k < N_OUTPUTS; k++) out[k] = b->out[k];
    return 0;
}

int model_step(ModelBlock *b, double t, double h, const double *in, const double *evaluated,
               Err *err)
{
    (void)evaluated; /* computed again here: cheap */
    (void)t;
    (void)h;
    (void)err;
    for (int k = 0; k < N_OUTPUTS; k++) b->out[k] = k < N_INPUTS ? in[k] : 1.0;
    return 0;
}

MODEL_NOT_TUNABLE

void model_save(const ModelBlock *b, Writer *w)
{
    for (int k = 0; k < N_OUTPUTS; k++) w_real(w, b->out[k]);
}

int model_load(ModelBlock *b, Reader *r, double time)
{
    (void)time;
    for (int k = 0; k < N_OUTPUTS; k++)
        if (r_real(r, &b->out[k], "trivial.out[%d]", k)) return -1;
    return 0;
}
