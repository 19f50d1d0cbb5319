/*
 * foreign_plant.c -- a 2x2 delayed plant as an FMI 2.0 co-simulation FMU written by hand
 * in the style of the Modelica Reference FMUs, sharing no code with this project's FMUs
 * (tests/test_identification.py: a plant FMU "from another toolchain").
 *
 * The paper's perturbed grinding circuit (the second matrix):
 *   g_ij = K (zero s + 1) e^{-delay s} / ((T1 s + 1)(T2 s + 1)),
 * inputs "ore_feed" and "water" (value references 0, 1), outputs "particle_size" and
 * "circulating_load" (2, 3). The inputs are held between communication points; an input
 * that differs at fmi2DoStep(t) from the one held before is a step of the difference at
 * t, and the outputs at time t are the sum over every step so far of the step times the
 * element's analytic step response at t minus the step's time. Exact for held inputs;
 * the work per output grows with the number of steps (it is meant for step tests).
 */
#include <math.h>
#include <stdlib.h>
#include <string.h>

#include "fmi2Functions.h"

#define N_STEPS_MAX 4096

typedef struct { double K, zero, T1, T2, delay; } Element;

/* [output][input] */
static const Element PLANT[2][2] = {
    {{-0.45, -1.8, 0.9, 17.0, 9.0}, {0.06, 64.0, 2.0, 20.0, 1.8}},
    {{3.15, 0.0, 16.0, 2.5, 6.4}, {1.05, -5.0, 4.0, 2.8, 1.1}},
};

typedef struct {
    double time, held[2], pending[2];
    double step_time[2][N_STEPS_MAX], step_size[2][N_STEPS_MAX];
    int steps[2];
    fmi2CallbackFunctions callbacks;
    char name[64];
} Plant;

/* the unit-step response of e at tau after the step (0 before its delay) */
static double step_response(const Element *e, double tau)
{
    double t = tau - e->delay, a = e->T1 > e->T2 ? e->T1 : e->T2, b = e->T1 > e->T2 ? e->T2 : e->T1;
    if (t <= 0.0) return 0.0;
    if (a == 0.0) return e->K;
    if (b == 0.0) return e->K * (1.0 - (1.0 - e->zero / a) * exp(-t / a));
    if (a - b <= 1e-6 * a) {
        double m = 0.5 * (a + b);
        return e->K * (1.0 - (1.0 + (m - e->zero) * t / (m * m)) * exp(-t / m));
    }
    return e->K * (1.0 - ((a - e->zero) * exp(-t / a) - (b - e->zero) * exp(-t / b)) / (a - b));
}

static double output(const Plant *p, int i)
{
    double y = 0.0;
    for (int j = 0; j < 2; j++)
        for (int k = 0; k < p->steps[j]; k++)
            y += p->step_size[j][k] * step_response(&PLANT[i][j], p->time - p->step_time[j][k]);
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
    Plant *p = (Plant *)c;
    p->held[0] = p->pending[0], p->held[1] = p->pending[1]; /* the rest it starts from */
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

fmi2Status fmi2DoStep(fmi2Component c, fmi2Real t, fmi2Real h, fmi2Boolean noSetPrior)
{
    Plant *p = (Plant *)c;
    (void)noSetPrior;
    if (fabs(t - p->time) > 1e-9 * (1.0 + fabs(t)) || !(h > 0.0))
        return say(p, fmi2Error, "not the current time, or h <= 0"), fmi2Error;
    for (int j = 0; j < 2; j++) {
        if (p->pending[j] == p->held[j]) continue;
        if (p->steps[j] == N_STEPS_MAX) return say(p, fmi2Error, "too many input steps"), fmi2Error;
        p->step_time[j][p->steps[j]] = t;
        p->step_size[j][p->steps[j]++] = p->pending[j] - p->held[j];
        p->held[j] = p->pending[j];
    }
    p->time = t + h;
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
fmi2Status fmi2GetFMUstate(fmi2Component c, fmi2FMUstate *s) REFUSE()
fmi2Status fmi2SetFMUstate(fmi2Component c, fmi2FMUstate s) REFUSE()
fmi2Status fmi2FreeFMUstate(fmi2Component c, fmi2FMUstate *s) REFUSE()
fmi2Status fmi2SerializedFMUstateSize(fmi2Component c, fmi2FMUstate s, size_t *n) REFUSE()
fmi2Status fmi2SerializeFMUstate(fmi2Component c, fmi2FMUstate s, fmi2Byte b[], size_t n) REFUSE()
fmi2Status fmi2DeSerializeFMUstate(fmi2Component c, const fmi2Byte b[], size_t n, fmi2FMUstate *s) REFUSE()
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
