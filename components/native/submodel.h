/*
 * submodel.h -- a block inside a loop FMU (loop.c; the plan in the generated
 * loop_plan.h, from components/loops.py).
 *
 * Each block type's model file (plant.c, idob.c ...) is compiled once more for the
 * loop, by a generated wrapper loop_<Type>.c that renames its model_* functions
 * (#define model_new GrindingCircuit_model_new ...), includes that type's own
 * generated header (<Type>_interface.h, whose guard keeps the loop's
 * model_interface.h out), includes the model file, then defines SUBMODEL_TABLE
 * and includes this header a second time, which writes the type's table of
 * functions.  loop.c calls the blocks through those tables only.
 */
#ifndef IDOBFUZZY_SUBMODEL_H
#define IDOBFUZZY_SUBMODEL_H

#include "support.h"

typedef struct {
    int n_inputs, n_outputs, n_parameters;
    void *(*create)(const double *p, double t_start, Err *err);
    void (*destroy)(void *b);
    int (*evaluate)(const void *b, const double *in, double *out, Err *err);
    int (*step)(void *b, double t, double h, const double *in, const double *evaluated,
                Err *err);
    int (*tune)(void *b, const double *p, Err *err);
    void (*save)(const void *b, Writer *w);
    int (*load)(void *b, Reader *r, double time);
} SubModel;

enum { SOURCE_START = 0, SOURCE_INPUT = 1, SOURCE_OUTPUT = 2 };

/* One instance of the loop, in the plan's order. */
typedef struct {
    const char *name;
    const SubModel *model;
    const double *vector;      /* its parameter values (the loop parameters' defaults) */
    int n_settings;
    const int (*settings)[2];  /* {index in its vector, loop parameter index} */
    const int (*sources)[3];   /* per input: {SOURCE_*, loop input or instance, output} */
} LoopInstance;

#endif

#ifdef SUBMODEL_TABLE
static void *sub_create(const double *p, double t_start, Err *err)
{
    return model_new(p, t_start, err);
}
static void sub_destroy(void *b) { model_free((ModelBlock *)b); }
static int sub_evaluate(const void *b, const double *in, double *out, Err *err)
{
    return model_evaluate((const ModelBlock *)b, in, out, err);
}
static int sub_step(void *b, double t, double h, const double *in, const double *evaluated,
                    Err *err)
{
    return model_step((ModelBlock *)b, t, h, in, evaluated, err);
}
static int sub_tune(void *b, const double *p, Err *err) { return model_tune((ModelBlock *)b, p, err); }
static void sub_save(const void *b, Writer *w) { model_save((const ModelBlock *)b, w); }
static int sub_load(void *b, Reader *r, double time) { return model_load((ModelBlock *)b, r, time); }

const SubModel SUBMODEL_TABLE = {N_INPUTS, N_OUTPUTS, N_PARAMETERS, sub_create, sub_destroy,
                                 sub_evaluate, sub_step, sub_tune, sub_save, sub_load};
#endif
