/*
 * model.h -- what each block's model file (plant.c, idob.c, fuzzy.c,
 * excitation.c) provides to the shared FMI layer (fmi2_layer.c).
 *
 * A model knows its parameters, inputs and outputs by the index macros of
 * the generated model_interface.h (P_<name>, IN_<name>, OUT_<name>) and
 * nothing about FMI: it builds a block from parameter values, evaluates
 * its outputs without committing anything, steps atomically (a refused step
 * changes nothing), takes tunable parameter changes atomically, and saves
 * and restores its own state.  Every refusal writes its reason to `err`, in
 * the words of the Python block (components/runtime/).
 */
#ifndef IDOBFUZZY_MODEL_H
#define IDOBFUZZY_MODEL_H

#include "support.h"

typedef struct ModelBlock ModelBlock;

/* A block for the parameter values `p` (every parameter, table order; Integers
 * and Booleans as doubles) with its first sample at t_start; NULL if invalid. */
ModelBlock *model_new(const double *p, double t_start, Err *err);
void model_free(ModelBlock *b);
/* Outputs at the current communication point for the inputs `in`. */
int model_evaluate(const ModelBlock *b, const double *in, double *out, Err *err);
/* Commit the inputs held at t and advance to t + h; nothing changes if refused.
 * `evaluated`, if not NULL, is what model_evaluate returned for these inputs at t: a block
 * takes it instead of computing it again (as the Python blocks' `evaluated`). */
int model_step(ModelBlock *b, double t, double h, const double *in, const double *evaluated,
               Err *err);
/* Take the new values of the tunable parameters in `p` (all or none). */
int model_tune(ModelBlock *b, const double *p, Err *err);
void model_save(const ModelBlock *b, Writer *w);
/* Restore a saved state into a block fresh from model_new; `time` is the FMU's time
 * in the same state.  Every invariant that stepping relies on is checked, so a
 * state that loads steps, saves and loads again. */
int model_load(ModelBlock *b, Reader *r, double time);

/* For a block whose only state is `b->time` (its outputs come from the time and the
 * inputs alone): its step, save and load; `label` names the state's item. */
#define MODEL_TIME_STATE(label)                                                   \
    int model_step(ModelBlock *b, double t, double h, const double *in,          \
                   const double *evaluated, Err *err)                             \
    {                                                                             \
        (void)in;                                                                 \
        (void)evaluated;                                                          \
        (void)err;                                                                \
        b->time = t + h;                                                          \
        return 0;                                                                 \
    }                                                                             \
    void model_save(const ModelBlock *b, Writer *w) { w_real(w, b->time); }       \
    int model_load(ModelBlock *b, Reader *r, double time)                         \
    {                                                                             \
        (void)time;                                                               \
        return r_real(r, &b->time, label ".time");                                \
    }

/* For a block without tunable parameters: model_tune takes every value as it is. */
#define MODEL_NOT_TUNABLE                                        \
    int model_tune(ModelBlock *b, const double *p, Err *err)     \
    {                                                            \
        (void)b;                                                 \
        (void)p;                                                 \
        (void)err;                                               \
        return 0;                                                \
    }

#endif
