/*
 * foreign_plant.c -- a 2x2 delayed plant as an FMI 2.0 co-simulation FMU written by hand
 * in the style of the Modelica Reference FMUs, sharing no code with this project's FMUs
 * (tests/test_identification.py, tests/test_foreign_loop.py: a plant FMU "from another
 * toolchain", in a step test and in the closed loop).
 *
 * The paper's perturbed grinding circuit (the second matrix):
 *   g_ij = K (zero s + 1) e^{-delay s} / ((T1 s + 1)(T2 s + 1)),
 * inputs "ore_feed" and "water" (value references 0, 1), outputs "particle_size" and
 * "circulating_load" (2, 3). The inputs are held between communication points, and
 * the plant starts at rest at zero inputs (its outputs 0). Each element
 * is the sum of its two lags in modal form, c_a / (T1 s + 1) + c_b / (T2 s + 1), driven
 * by the input held a whole number of steps ago (its delay must be a multiple of the
 * step, which must not change) and stepped exactly for a held input: exact, in work
 * that does not grow, so it closes a loop as well as it answers a step test.
 */
#include <math.h>
#include <stdlib.h>
#include <string.h>

#include "fmi2Functions.h"

#define N_DELAY_MAX 4096   /* steps of the longest delay */

typedef struct { double K, zero, T1, T2, delay; } Element;

/* [output][input] */
static const Element PLANT[2][2] = {
    {{-0.45, -1.8, 0.9, 17.0, 9.0}, {0.06, 64.0, 2.0, 20.0, 1.8}},
    {{3.15, 0.0, 16.0, 2.5, 6.4}, {1.05, -5.0, 4.0, 2.8, 1.1}},
};

typedef struct {
    double time, h, pending[2];
    double past[2][N_DELAY_MAX];    /* the inputs held over each step, ring by step index */
    long steps;                      /* steps made */
    int delay_steps[2][2];
    double lag[2][2][2], decay[2][2][2], weight[2][2][2];   /* [output][input][a, b] */
    fmi2CallbackFunctions callbacks;
    char name[64];
} Plant;

static double output(const Plant *p, int i)
{
    double y = 0.0;
    for (int j = 0; j < 2; j++)
        y += PLANT[i][j].K * (p->weight[i][j][0] * p->lag[i][j][0] +
                              p->weight[i][j][1] * p->lag[i][j][1]);
    return y;
}

static void say(const Plant *p, fmi2Status status, const char *message)
{
    if (p && p->callbacks.logger)
        p->callbacks.logger(p->callbacks.componentEnvironment, p->name, status,
                            "logStatusError", "%s", message);
}

const char *fmi2GetTypesPlatform(void) { return fmi2TypesPlatform; }
const char *fmi2GetVersion(void) { return fmi2Version; }

fmi2Component fmi2Instantiate(fmi2String name, fmi2Type type, fmi2String guid,
                              fmi2String resources, const fmi2CallbackFunctions *callbacks,
                              fmi2Boolean visible, fmi2Boolean logging)
{
    (void)resources, (void)visible, (void)logging;
    if (type != fmi2CoSimulation || !guid || strcmp(guid, "{5f1c2a4e-9b7d-4e3a-8c21-7d9e0a6b3f14}"))
        return NULL;
    Plant *p = (Plant *)calloc(1, sizeof *p);
    if (!p) return NULL;
    if (callbacks) p->callbacks = *callbacks;
    strncpy(p->name, name ? name : "", sizeof p->name - 1);
    return p;
}

void fmi2FreeInstance(fmi2Component c) { free(c); }

fmi2Status fmi2SetDebugLogging(fmi2Component c, fmi2Boolean on, size_t n, const fmi2String cats[])
{
    (void)c, (void)on, (void)n, (void)cats;
    return fmi2OK;
}

fmi2Status fmi2SetupExperiment(fmi2Component c, fmi2Boolean tolDef, fmi2Real tol,
                               fmi2Real start, fmi2Boolean stopDef, fmi2Real stop)
{
    (void)tolDef, (void)tol, (void)stopDef, (void)stop;
    ((Plant *)c)->time = start;
    return fmi2OK;
}

fmi2Status fmi2EnterInitializationMode(fmi2Component c) { (void)c; return fmi2OK; }
fmi2Status fmi2ExitInitializationMode(fmi2Component c)
{
    (void)c;
    return fmi2OK;
}
fmi2Status fmi2Terminate(fmi2Component c) { (void)c; return fmi2OK; }
fmi2Status fmi2Reset(fmi2Component c)
{
    Plant *p = (Plant *)c;
    fmi2CallbackFunctions callbacks = p->callbacks;
    char name[64];
    memcpy(name, p->name, sizeof name);
    memset(p, 0, sizeof *p);
    p->callbacks = callbacks;
    memcpy(p->name, name, sizeof name);
    return fmi2OK;
}

fmi2Status fmi2GetReal(fmi2Component c, const fmi2ValueReference vr[], size_t n, fmi2Real v[])
{
    Plant *p = (Plant *)c;
    for (size_t k = 0; k < n; k++) {
        if (vr[k] < 2) v[k] = p->pending[vr[k]];
        else if (vr[k] < 4) v[k] = output(p, (int)vr[k] - 2);
        else return say(p, fmi2Error, "unknown value reference"), fmi2Error;
    }
    return fmi2OK;
}

fmi2Status fmi2SetReal(fmi2Component c, const fmi2ValueReference vr[], size_t n,
                       const fmi2Real v[])
{
    Plant *p = (Plant *)c;
    for (size_t k = 0; k < n; k++)
        if (vr[k] >= 2 || !isfinite(v[k])) return say(p, fmi2Error, "not a finite input"), fmi2Error;
    for (size_t k = 0; k < n; k++) p->pending[vr[k]] = v[k];
    return fmi2OK;
}

/* the first step fixes h: each element's delay in steps, its modal weights and decays;
 * the reason it cannot, or NULL */
static const char *prepare(Plant *p, double h)
{
    for (int i = 0; i < 2; i++)
        for (int j = 0; j < 2; j++) {
            const Element *e = &PLANT[i][j];
            double steps = e->delay / h, a = e->T1, b = e->T2;
            if (!(steps >= 0.0) || fabs(steps - floor(steps + 0.5)) > 1e-9 * (1.0 + steps))
                return "a delay is no whole number of steps";
            if (steps + 0.5 >= N_DELAY_MAX) return "a delay is longer than 4095 steps";
            if (!(a > 0.0 && b > 0.0 && a != b)) return "an element is not two distinct lags";
            p->delay_steps[i][j] = (int)floor(steps + 0.5);
            p->weight[i][j][0] = (a - e->zero) / (a - b);
            p->weight[i][j][1] = (e->zero - b) / (a - b);
            p->decay[i][j][0] = exp(-h / a);
            p->decay[i][j][1] = exp(-h / b);
        }
    p->h = h;
    return NULL;
}

fmi2Status fmi2DoStep(fmi2Component c, fmi2Real t, fmi2Real h, fmi2Boolean noSetPrior)
{
    Plant *p = (Plant *)c;
    (void)noSetPrior;
    if (fabs(t - p->time) > 1e-9 * (1.0 + fabs(t)) || !(h > 0.0))
        return say(p, fmi2Error, "not the current time, or h <= 0"), fmi2Error;
    const char *why = p->steps == 0 ? prepare(p, h) : NULL;
    if (why) return say(p, fmi2Error, why), fmi2Error;
    if (fabs(h - p->h) > 1e-9 * p->h)    /* the step is fixed (modelDescription) */
        return say(p, fmi2Error, "the step size changed"), fmi2Error;
    long k = p->steps;
    for (int j = 0; j < 2; j++) p->past[j][k % N_DELAY_MAX] = p->pending[j];
    for (int i = 0; i < 2; i++)
        for (int j = 0; j < 2; j++) {
            long from = k - p->delay_steps[i][j];     /* the input held over this step */
            double w = from >= 0 ? p->past[j][from % N_DELAY_MAX] : 0.0;
            for (int m = 0; m < 2; m++)
                p->lag[i][j][m] = p->decay[i][j][m] * p->lag[i][j][m] +
                                  (1.0 - p->decay[i][j][m]) * w;
        }
    p->steps = k + 1;
    p->time = t + h;
    return fmi2OK;
}

/* -- FMU states: a copy of the plant (the callbacks and the name stay the instance's) -- */
fmi2Status fmi2GetFMUstate(fmi2Component c, fmi2FMUstate *s)
{
    Plant *copy = *s ? (Plant *)*s : (Plant *)malloc(sizeof(Plant));
    if (!copy) return say((Plant *)c, fmi2Error, "out of memory"), fmi2Error;
    memcpy(copy, c, sizeof(Plant));
    *s = copy;
    return fmi2OK;
}

fmi2Status fmi2SetFMUstate(fmi2Component c, fmi2FMUstate s)
{
    Plant *p = (Plant *)c;
    if (!s) return say(p, fmi2Error, "no state"), fmi2Error;
    fmi2CallbackFunctions callbacks = p->callbacks;
    char name[64];
    memcpy(name, p->name, sizeof name);
    memcpy(p, s, sizeof(Plant));
    p->callbacks = callbacks;
    memcpy(p->name, name, sizeof name);
    return fmi2OK;
}

fmi2Status fmi2FreeFMUstate(fmi2Component c, fmi2FMUstate *s)
{
    (void)c;
    if (s) free(*s), *s = NULL;
    return fmi2OK;
}

fmi2Status fmi2SerializedFMUstateSize(fmi2Component c, fmi2FMUstate s, size_t *n)
{
    (void)c, (void)s;
    *n = sizeof(Plant);
    return fmi2OK;
}

fmi2Status fmi2SerializeFMUstate(fmi2Component c, fmi2FMUstate s, fmi2Byte b[], size_t n)
{
    if (n < sizeof(Plant)) return say((Plant *)c, fmi2Error, "buffer too small"), fmi2Error;
    memcpy(b, s, sizeof(Plant));
    return fmi2OK;
}

fmi2Status fmi2DeSerializeFMUstate(fmi2Component c, const fmi2Byte b[], size_t n, fmi2FMUstate *s)
{
    if (n != sizeof(Plant)) return say((Plant *)c, fmi2Error, "not a state of this plant"), fmi2Error;
    Plant *copy = (Plant *)malloc(sizeof(Plant));
    if (!copy) return say((Plant *)c, fmi2Error, "out of memory"), fmi2Error;
    memcpy(copy, b, sizeof(Plant));
    *s = copy;
    return fmi2OK;
}

/* -- what a plant FMU for step tests does not need ------------------------------------ */
#define REFUSE(...) { (void)c; return fmi2Error; }
fmi2Status fmi2GetInteger(fmi2Component c, const fmi2ValueReference v[], size_t n, fmi2Integer x[]) REFUSE()
fmi2Status fmi2GetBoolean(fmi2Component c, const fmi2ValueReference v[], size_t n, fmi2Boolean x[]) REFUSE()
fmi2Status fmi2GetString(fmi2Component c, const fmi2ValueReference v[], size_t n, fmi2String x[]) REFUSE()
fmi2Status fmi2SetInteger(fmi2Component c, const fmi2ValueReference v[], size_t n, const fmi2Integer x[]) REFUSE()
fmi2Status fmi2SetBoolean(fmi2Component c, const fmi2ValueReference v[], size_t n, const fmi2Boolean x[]) REFUSE()
fmi2Status fmi2SetString(fmi2Component c, const fmi2ValueReference v[], size_t n, const fmi2String x[]) REFUSE()
fmi2Status fmi2GetDirectionalDerivative(fmi2Component c, const fmi2ValueReference a[], size_t na,
                                        const fmi2ValueReference b[], size_t nb,
                                        const fmi2Real x[], fmi2Real y[]) REFUSE()
fmi2Status fmi2SetRealInputDerivatives(fmi2Component c, const fmi2ValueReference v[], size_t n,
                                       const fmi2Integer o[], const fmi2Real x[]) REFUSE()
fmi2Status fmi2GetRealOutputDerivatives(fmi2Component c, const fmi2ValueReference v[], size_t n,
                                        const fmi2Integer o[], fmi2Real x[]) REFUSE()
fmi2Status fmi2CancelStep(fmi2Component c) REFUSE()
fmi2Status fmi2GetStatus(fmi2Component c, const fmi2StatusKind k, fmi2Status *x) REFUSE()
fmi2Status fmi2GetRealStatus(fmi2Component c, const fmi2StatusKind k, fmi2Real *x) REFUSE()
fmi2Status fmi2GetIntegerStatus(fmi2Component c, const fmi2StatusKind k, fmi2Integer *x) REFUSE()
fmi2Status fmi2GetBooleanStatus(fmi2Component c, const fmi2StatusKind k, fmi2Boolean *x) REFUSE()
fmi2Status fmi2GetStringStatus(fmi2Component c, const fmi2StatusKind k, fmi2String *x) REFUSE()
