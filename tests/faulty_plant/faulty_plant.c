/*
 * faulty_plant.c -- a first-order 2x2 plant FMU (FMI 2.0 CS, hand-written, tests only)
 * that fails on purpose, for tests/test_foreign_loop.py: what the WrappedPlant does when
 * the plant FMU inside it refuses a step, cannot put its state back, fails fatally or
 * cannot serialize its state.
 *
 * y_i(k+1) = 0.9 y_i(k) + 0.1 v_i(k): no feedthrough. The environment variable
 * FAULTY_PLANT, read at fmi2Instantiate, holds comma-separated faults:
 *   refuse  -- the fourth fmi2DoStep returns fmi2Error (after changing the state)
 *   fatal   -- the fourth fmi2DoStep returns fmi2Fatal
 *   norestore -- fmi2SetFMUstate returns fmi2Error
 *   noserialize -- fmi2SerializeFMUstate returns fmi2Error
 */
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "fmi2Functions.h"

typedef struct {
    double v[2], y[2], time;
    long steps;
    char faults[64];
    fmi2CallbackFunctions callbacks;
} Plant;

static int has(const Plant *p, const char *fault)
{
    char list[80], want[80];
    snprintf(list, sizeof list, ",%s,", p->faults);
    snprintf(want, sizeof want, ",%s,", fault);
    return strstr(list, want) != NULL;
}

static fmi2Status say(const Plant *p, fmi2Status status, const char *message)
{
    if (p->callbacks.logger)
        p->callbacks.logger(p->callbacks.componentEnvironment, "faulty", status, "log", "%s",
                            message);
    return status;
}

const char *fmi2GetTypesPlatform(void) { return fmi2TypesPlatform; }
const char *fmi2GetVersion(void) { return fmi2Version; }

fmi2Component fmi2Instantiate(fmi2String name, fmi2Type type, fmi2String guid,
                              fmi2String resources, const fmi2CallbackFunctions *callbacks,
                              fmi2Boolean visible, fmi2Boolean logging)
{
    (void)name, (void)resources, (void)visible, (void)logging;
    if (type != fmi2CoSimulation || !guid || strcmp(guid, "{faulty-plant-1}")) return NULL;
    Plant *p = (Plant *)calloc(1, sizeof *p);
    if (!p) return NULL;
    if (callbacks) p->callbacks = *callbacks;
    const char *faults = getenv("FAULTY_PLANT");
    snprintf(p->faults, sizeof p->faults, "%s", faults ? faults : "");
    return p;
}

void fmi2FreeInstance(fmi2Component c) { free(c); }
fmi2Status fmi2SetupExperiment(fmi2Component c, fmi2Boolean a, fmi2Real b, fmi2Real start,
                               fmi2Boolean d, fmi2Real e)
{
    (void)a, (void)b, (void)d, (void)e;
    ((Plant *)c)->time = start;
    return fmi2OK;
}
fmi2Status fmi2EnterInitializationMode(fmi2Component c) { (void)c; return fmi2OK; }
fmi2Status fmi2ExitInitializationMode(fmi2Component c) { (void)c; return fmi2OK; }
fmi2Status fmi2Terminate(fmi2Component c) { (void)c; return fmi2OK; }

fmi2Status fmi2GetReal(fmi2Component c, const fmi2ValueReference vr[], size_t n, fmi2Real v[])
{
    Plant *p = (Plant *)c;
    for (size_t k = 0; k < n; k++) {
        if (vr[k] > 3) return say(p, fmi2Error, "unknown value reference");
        v[k] = vr[k] < 2 ? p->v[vr[k]] : p->y[vr[k] - 2];
    }
    return fmi2OK;
}

fmi2Status fmi2SetReal(fmi2Component c, const fmi2ValueReference vr[], size_t n,
                       const fmi2Real v[])
{
    Plant *p = (Plant *)c;
    for (size_t k = 0; k < n; k++) {
        if (vr[k] > 1) return say(p, fmi2Error, "not an input");
        p->v[vr[k]] = v[k];
    }
    return fmi2OK;
}

fmi2Status fmi2DoStep(fmi2Component c, fmi2Real t, fmi2Real h, fmi2Boolean no_prior)
{
    Plant *p = (Plant *)c;
    (void)t, (void)no_prior;
    for (int i = 0; i < 2; i++) p->y[i] = 0.9 * p->y[i] + 0.1 * p->v[i];
    p->time += h;
    if (++p->steps == 4 && has(p, "fatal")) return say(p, fmi2Fatal, "a fatal fault, on purpose");
    if (p->steps == 4 && has(p, "refuse")) return say(p, fmi2Error, "a refused step, on purpose");
    return fmi2OK;
}

fmi2Status fmi2GetFMUstate(fmi2Component c, fmi2FMUstate *s)
{
    Plant *copy = *s ? (Plant *)*s : (Plant *)malloc(sizeof(Plant));
    if (!copy) return fmi2Error;
    memcpy(copy, c, sizeof(Plant));
    *s = copy;
    return fmi2OK;
}

fmi2Status fmi2SetFMUstate(fmi2Component c, fmi2FMUstate s)
{
    Plant *p = (Plant *)c;
    if (has(p, "norestore")) return say(p, fmi2Error, "a state not put back, on purpose");
    fmi2CallbackFunctions callbacks = p->callbacks;
    memcpy(p, s, sizeof(Plant));
    p->callbacks = callbacks;
    return fmi2OK;
}

fmi2Status fmi2FreeFMUstate(fmi2Component c, fmi2FMUstate *s)
{
    (void)c;
    free(*s);
    *s = NULL;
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
    Plant *p = (Plant *)c;
    if (has(p, "noserialize") || n < sizeof(Plant))
        return say(p, fmi2Error, "a state not serialized, on purpose");
    memcpy(b, s, sizeof(Plant));
    return fmi2OK;
}

fmi2Status fmi2DeSerializeFMUstate(fmi2Component c, const fmi2Byte b[], size_t n,
                                   fmi2FMUstate *s)
{
    if (n != sizeof(Plant)) return say((Plant *)c, fmi2Error, "not a state of this plant");
    Plant *copy = (Plant *)malloc(sizeof(Plant));
    if (!copy) return fmi2Error;
    memcpy(copy, b, sizeof(Plant));
    *s = copy;
    return fmi2OK;
}
