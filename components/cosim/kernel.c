/*
 * kernel.c -- the master's fixed-step loop in C (components/cosim/kernel.py).
 *
 * The plan of one run, built once by the master: the get and set calls of a
 * communication point in their order (Gauss-Seidel or Jacobi), each with its
 * FMI function, component, value references and value array, a set's values
 * copied from the arrays of the calls before it; the doSteps; and where each
 * recorded column is read.  kernel_run makes exactly the calls the Python
 * loop makes, in the same order on the same arrays, for points k_from ..
 * k_to - 1: step every instance from t_(k-1) by H, propagate the values of
 * t_k, write row k.  Time comes from the integer k (t_start + k H).  It stops
 * at the first status above fmi2Warning and says which call, so the master
 * raises the same MasterError.  No Python: a Python FMU's bridge takes the
 * interpreter lock itself (the master calls this without holding it).
 */
#include <stddef.h>

typedef int (*ValueFn)(void *c, const unsigned int *vr, size_t n, double *values);
typedef int (*StepFn)(void *c, double t, double h, int no_set_prior);

typedef struct {
    void *fn;               /* fmi2GetReal or fmi2SetReal */
    void *component;
    const unsigned int *vr;
    size_t n;
    double *values;
    int first_source, sources; /* of a set: its sources in the source table */
} Call;

typedef struct {
    int target;             /* index in the set's values */
    const double *array;    /* the values of an earlier call */
    int index;
} Source;

typedef struct {
    StepFn fn;
    void *component;
} StepCall;

typedef struct {
    int calls;
    const Call *call;
    const Source *source;
    int steps;
    const StepCall *step;
    int columns;            /* recorded, after time */
    const double *const *column_array;
    const int *column_index;
    double t_start, h;
} Plan;

/* What stopped the run: the point and the call (the doStep of instance i is
 * calls + i); status 0 when every point ran. */
typedef struct {
    int status, k, call;
} Stop;

#define WARNING 1

static int propagate(const Plan *p, Stop *stop, int k)
{
    for (int i = 0; i < p->calls; i++) {
        const Call *c = &p->call[i];
        for (int s = c->first_source; s < c->first_source + c->sources; s++)
            c->values[p->source[s].target] = p->source[s].array[p->source[s].index];
        int status = ((ValueFn)c->fn)(c->component, c->vr, c->n, c->values);
        if (status > WARNING) {
            stop->status = status;
            stop->k = k;
            stop->call = i;
            return -1;
        }
    }
    return 0;
}

/* Points k_from .. k_to - 1 (k_from >= 1: point 0 is initialisation); row k of
 * `rows` (columns + 1 doubles each) is written after point k's propagation. */
int kernel_run(const Plan *p, int k_from, int k_to, double *rows, Stop *stop)
{
    stop->status = 0;
    stop->k = k_from;
    stop->call = -1;
    for (int k = k_from; k < k_to; k++) {
        double t = p->t_start + (double)(k - 1) * p->h;
        for (int i = 0; i < p->steps; i++) {
            int status = p->step[i].fn(p->step[i].component, t, p->h, 1);
            if (status > WARNING) {
                stop->status = status;
                stop->k = k;
                stop->call = p->calls + i;
                return -1;
            }
        }
        if (propagate(p, stop, k)) return -1;
        double *row = rows + (size_t)k * (size_t)(p->columns + 1);
        row[0] = p->t_start + (double)k * p->h;
        for (int j = 0; j < p->columns; j++) row[j + 1] = p->column_array[j][p->column_index[j]];
    }
    stop->k = k_to;
    return 0;
}
