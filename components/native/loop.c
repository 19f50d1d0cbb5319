/*
 * loop.c -- a closed loop as one block (components/loops.py): the instances of
 * the generated loop_plan.h, stepped as the master's Gauss-Seidel mode.
 *
 * At a communication point every instance is evaluated in the plan's order, in
 * which the sources of its feedthrough inputs come first (an input whose source
 * comes later is not read by the evaluation and is given 0); then every instance
 * gets all its inputs from those outputs and steps, for any step size.  A step
 * is all or nothing: each instance's state is saved before it steps, and if one
 * refuses, those already stepped are restored from their saves.  Tuning is all
 * or nothing too (an instance tuned already is tuned back, which it accepted
 * before).  A refusal names the instance ("idob1: ...").  The state is the
 * instances' states in the plan's order.
 *
 * LOOP_ROLLBACK (loop_plan.h) is 1 in every loop FMU; only the benchmark's
 * measure of the blocks' C work (components.native.build.build_c_work) builds
 * it with 0: no saves, so a refused step there may leave instances stepped.
 */
#include <stdlib.h>
#include <string.h>

#include "model.h"
#include "model_interface.h"
#include "submodel.h"
#include "loop_plan.h"

struct ModelBlock {
    void *block[LOOP_N_INSTANCES];
    double p[LOOP_N_INSTANCES][LOOP_MAX_VALUES]; /* each instance's parameter values */
    double t_start;
    Writer saved[LOOP_N_INSTANCES];              /* the states before a step */
};

typedef double Values[LOOP_N_INSTANCES][LOOP_MAX_VALUES];

static void vector(int k, const double *p, double *out)
{
    const LoopInstance *li = &LOOP[k];
    memcpy(out, li->vector, sizeof(double) * (size_t)li->model->n_parameters);
    for (int s = 0; s < li->n_settings; s++) out[li->settings[s][0]] = p[li->settings[s][1]];
}

void model_free(ModelBlock *b)
{
    if (!b) return;
    for (int k = 0; k < LOOP_N_INSTANCES; k++) {
        if (b->block[k]) LOOP[k].model->destroy(b->block[k]);
        free(b->saved[k].data);
    }
    free(b);
}

ModelBlock *model_new(const double *p, double t_start, Err *err)
{
    ModelBlock *b = (ModelBlock *)calloc(1, sizeof *b);
    if (!b) {
        err_set(err, "out of memory");
        return NULL;
    }
    b->t_start = t_start;
    for (int k = 0; k < LOOP_N_INSTANCES; k++) {
        vector(k, p, b->p[k]);
        b->block[k] = LOOP[k].model->create(b->p[k], t_start, err);
        if (!b->block[k]) {
            err_prefix(err, "%s: ", LOOP[k].name);
            model_free(b);
            return NULL;
        }
    }
    return b;
}

/* The inputs of instance k from the loop inputs and the outputs evaluated so far
 * (`known` instances); an output of a later instance gives 0 (it is not read). */
static void gather(int k, const double *in, Values out, int known, double *inputs)
{
    const LoopInstance *li = &LOOP[k];
    for (int j = 0; j < li->model->n_inputs; j++) {
        const int *s = li->sources[j];
        inputs[j] = s[0] == SOURCE_INPUT ? in[s[1]]
                    : s[0] == SOURCE_OUTPUT && s[1] < known ? out[s[1]][s[2]] : 0.0;
    }
}

/* Every instance's outputs at the current point, in the plan's order. */
static int propagate(const ModelBlock *b, const double *in, Values out, Err *err)
{
    double inputs[LOOP_MAX_VALUES];
    for (int k = 0; k < LOOP_N_INSTANCES; k++) {
        gather(k, in, out, k, inputs);
        if (LOOP[k].model->evaluate(b->block[k], inputs, out[k], err))
            return err_prefix(err, "%s: ", LOOP[k].name);
    }
    return 0;
}

int model_evaluate(const ModelBlock *b, const double *in, double *out, Err *err)
{
    Values outputs;
    if (propagate(b, in, outputs, err)) return -1;
    for (int j = 0; j < N_OUTPUTS; j++) out[j] = outputs[LOOP_OUTPUTS[j][0]][LOOP_OUTPUTS[j][1]];
    return 0;
}

/* Instances 0 .. count-1 back to their saved states (taken at time t). */
static void restore(ModelBlock *b, int count, double t)
{
    for (int k = 0; k < count; k++) {
        Err quiet;
        ERR_INIT(quiet);
        Reader r = {b->saved[k].data, b->saved[k].size, 0, &quiet};
        void *fresh = LOOP[k].model->create(b->p[k], b->t_start, &quiet);
        /* a block loads the state it saved; if memory ran out, the stepped one stays */
        if (fresh && LOOP[k].model->load(fresh, &r, t) == 0) {
            LOOP[k].model->destroy(b->block[k]);
            b->block[k] = fresh;
        } else if (fresh) {
            LOOP[k].model->destroy(fresh);
        }
    }
}

int model_step(ModelBlock *b, double t, double h, const double *in, const double *evaluated,
               Err *err)
{
    Values outputs;
    (void)evaluated; /* the loop's outputs; each block's own come from propagate */
    double inputs[LOOP_MAX_VALUES];
    if (propagate(b, in, outputs, err)) return -1;
    for (int k = 0; k < LOOP_N_INSTANCES; k++) {
#if LOOP_ROLLBACK
        b->saved[k].size = 0;
        b->saved[k].failed = 0;
        LOOP[k].model->save(b->block[k], &b->saved[k]);
        if (b->saved[k].failed) {
            restore(b, k, t);
            return err_set(err, "out of memory");
        }
#endif
        gather(k, in, outputs, LOOP_N_INSTANCES, inputs);
        /* outputs[k] depend only on k's feedthrough inputs, whose sources propagate
         * evaluated before k: they are k's outputs for these inputs */
        if (LOOP[k].model->step(b->block[k], t, h, inputs, outputs[k], err)) {
            restore(b, k, t);
            return err_prefix(err, "%s: ", LOOP[k].name);
        }
    }
    return 0;
}

int model_tune(ModelBlock *b, const double *p, Err *err)
{
    double old[LOOP_N_INSTANCES][LOOP_MAX_VALUES];
    memcpy(old, b->p, sizeof old);
    for (int k = 0; k < LOOP_N_INSTANCES; k++) {
        if (!LOOP[k].n_settings) continue;
        double next[LOOP_MAX_VALUES];
        vector(k, p, next);
        if (LOOP[k].model->tune(b->block[k], next, err)) {
            for (int j = 0; j < k; j++) {         /* the values each accepted before */
                Err quiet;
                ERR_INIT(quiet);
                if (LOOP[j].n_settings) LOOP[j].model->tune(b->block[j], old[j], &quiet);
            }
            memcpy(b->p, old, sizeof old);
            return err_prefix(err, "%s: ", LOOP[k].name);
        }
        memcpy(b->p[k], next, sizeof next);
    }
    return 0;
}

void model_save(const ModelBlock *b, Writer *w)
{
    for (int k = 0; k < LOOP_N_INSTANCES; k++) LOOP[k].model->save(b->block[k], w);
}

int model_load(ModelBlock *b, Reader *r, double time)
{
    for (int k = 0; k < LOOP_N_INSTANCES; k++)
        if (LOOP[k].model->load(b->block[k], r, time)) return err_prefix(r->err, "%s: ", LOOP[k].name);
    return 0;
}
