/*
 * fmi2_layer.c -- the FMI 2.0 co-simulation entry points of every native FMU: thin
 * calls of the shared core (fmi_core.h), which owns the state machine, the checks,
 * the handles and the FMU states.  What is FMI 2's alone is here: the logger's
 * type (a printf format), fmi2SetupExperiment before initialization mode, the
 * status functions, and the words of the messages (the Python FMUs' words).
 */
#include <stdio.h>
#include <string.h>

#include "fmi2Functions.h"
#include "fmi_core.h"

const Layer LAYER = {
    {"instantiated", "initializationMode", "stepComplete", "terminated"},
    {"float", "int", "bool"},
    0,
    "fmi2SetupExperiment",
    "fmi2EnterInitializationMode",
    "fmi2ExitInitializationMode",
    "fmi2FreeInstance",
};

void layer_log(HostLogger logger, void *env, const char *name, int status, const char *text)
{
    if (!logger) return;
    char escaped[2 * ERR_SIZE + 64]; /* the logger's message is a printf format */
    size_t o = 0;
    for (const char *p = text; *p && o + 2 < sizeof escaped; p++) {
        if (*p == '%') escaped[o++] = '%';
        escaped[o++] = *p;
    }
    escaped[o] = '\0';
    ((fmi2CallbackLogger)logger)(env, name, (fmi2Status)status,
                                 status == ST_ERROR ? "logStatusError" : "logStatusDiscard",
                                 escaped);
}

#define ENTER(c, call)                    \
    Instance *m = core_instance(c, call); \
    if (!m) return fmi2Error

/* Not FMI: the work units the instance's bounded loops spent since fmi2Instantiate
 * or fmi2Reset (components/runtime/work.py), for tests; 0 for an unknown handle. */
FMI2_Export unsigned long long idobfuzzy_work(fmi2Component c) { return core_work(c); }

FMI2_Export const char *fmi2GetTypesPlatform(void) { return fmi2TypesPlatform; }

FMI2_Export const char *fmi2GetVersion(void) { return fmi2Version; }

FMI2_Export fmi2Component fmi2Instantiate(fmi2String instanceName, fmi2Type fmuType,
                                          fmi2String fmuGUID, fmi2String fmuResourceLocation,
                                          const fmi2CallbackFunctions *functions,
                                          fmi2Boolean visible, fmi2Boolean loggingOn)
{
    (void)fmuResourceLocation;
    (void)visible;
    HostLogger logger = functions ? (HostLogger)functions->logger : NULL;
    void *env = functions ? functions->componentEnvironment : NULL;
    const char *name = instanceName ? instanceName : "";
    if (fmuType != fmi2CoSimulation) {
        layer_log(logger, env, name, ST_ERROR,
                  "fmi2Instantiate: this FMU supports only fmi2CoSimulation");
        return NULL;
    }
    if (core_token_ok(fmuGUID, logger, env, name, "fmi2Instantiate", "GUID", "guid"))
        return NULL;
    return core_new(name, logger, env, loggingOn != fmi2False, "fmi2Instantiate");
}

FMI2_Export void fmi2FreeInstance(fmi2Component c)
{
    if (!c) return;
    Instance *m = core_instance(c, "fmi2FreeInstance");
    if (m) core_free(m);
}

FMI2_Export fmi2Status fmi2SetDebugLogging(fmi2Component c, fmi2Boolean loggingOn, size_t n,
                                           const fmi2String categories[])
{
    ENTER(c, "fmi2SetDebugLogging");
    (void)n;
    (void)categories;
    m->logging_on = loggingOn != fmi2False;
    return fmi2OK;
}

FMI2_Export fmi2Status fmi2SetupExperiment(fmi2Component c, fmi2Boolean toleranceDefined,
                                           fmi2Real tolerance, fmi2Real startTime,
                                           fmi2Boolean stopTimeDefined, fmi2Real stopTime)
{
    ENTER(c, "fmi2SetupExperiment");
    (void)toleranceDefined;
    (void)tolerance;
    if (core_require(m, "fmi2SetupExperiment", INSTANTIATED, INSTANTIATED)) return fmi2Error;
    return (fmi2Status)core_setup(m, startTime, stopTimeDefined != fmi2False, stopTime);
}

FMI2_Export fmi2Status fmi2EnterInitializationMode(fmi2Component c)
{
    ENTER(c, "fmi2EnterInitializationMode");
    return (fmi2Status)core_enter_initialization(m, "fmi2EnterInitializationMode");
}

/* fmi2Terminate also from initialization mode, as FMI 2.0 allows */
CORE_LIFECYCLE_ENTRY_POINTS(FMI2_Export, fmi2, fmi2Component, INITIALIZATION)

/* -- getting and setting values ------------------------------------------------------- */

/* fmi2Get<Type> and fmi2Set<Type> of the Real, Integer and Boolean variables */
#define VALUE_FUNCTIONS(Type, letter)                                                      \
    FMI2_Export fmi2Status fmi2Get##Type(fmi2Component c, const fmi2ValueReference vr[],   \
                                         size_t nvr, fmi2##Type value[])                   \
    {                                                                                      \
        ENTER(c, "fmi2Get" #Type);                                                         \
        return (fmi2Status)core_get(m, vr, nvr, letter, value, "fmi2Get" #Type);          \
    }                                                                                      \
    FMI2_Export fmi2Status fmi2Set##Type(fmi2Component c, const fmi2ValueReference vr[],   \
                                         size_t nvr, const fmi2##Type value[])             \
    {                                                                                      \
        ENTER(c, "fmi2Set" #Type);                                                         \
        return (fmi2Status)core_set(m, vr, nvr, letter, value, "fmi2Set" #Type);          \
    }

VALUE_FUNCTIONS(Real, 'R')
VALUE_FUNCTIONS(Integer, 'I')
VALUE_FUNCTIONS(Boolean, 'B')

/* no String variables: only the arguments and the references are checked */
FMI2_Export fmi2Status fmi2GetString(fmi2Component c, const fmi2ValueReference vr[],
                                     size_t nvr, fmi2String value[])
{
    ENTER(c, "fmi2GetString");
    return (fmi2Status)core_no_variables(m, vr, nvr, value, "str", "fmi2GetString");
}

FMI2_Export fmi2Status fmi2SetString(fmi2Component c, const fmi2ValueReference vr[],
                                     size_t nvr, const fmi2String value[])
{
    ENTER(c, "fmi2SetString");
    if (core_settable(m, nvr, "fmi2SetString")) return fmi2Error;
    return (fmi2Status)core_no_variables(m, vr, nvr, value, "str", "fmi2SetString");
}

/* -- FMU state functions ----------------------------------------------------------------- */

CORE_STATE_ENTRY_POINTS(FMI2_Export, fmi2, fmi2Component, fmi2FMUstate, fmi2Byte, FMUstate,
                        DeSerialize)

/* -- unsupported ---------------------------------------------------------------------- */

#define UNSUPPORTED(call)                                            \
    ENTER(c, call);                                                  \
    return (fmi2Status)core_refuse(m, call " is not supported by this FMU")

FMI2_Export fmi2Status fmi2GetDirectionalDerivative(fmi2Component c,
                                                    const fmi2ValueReference vUnknown_ref[],
                                                    size_t nUnknown,
                                                    const fmi2ValueReference vKnown_ref[],
                                                    size_t nKnown, const fmi2Real dvKnown[],
                                                    fmi2Real dvUnknown[])
{
    (void)vUnknown_ref, (void)nUnknown, (void)vKnown_ref, (void)nKnown, (void)dvKnown,
        (void)dvUnknown;
    UNSUPPORTED("fmi2GetDirectionalDerivative");
}

FMI2_Export fmi2Status fmi2SetRealInputDerivatives(fmi2Component c, const fmi2ValueReference vr[],
                                                   size_t nvr, const fmi2Integer order[],
                                                   const fmi2Real value[])
{
    (void)vr, (void)nvr, (void)order, (void)value;
    UNSUPPORTED("fmi2SetRealInputDerivatives");
}

FMI2_Export fmi2Status fmi2GetRealOutputDerivatives(fmi2Component c, const fmi2ValueReference vr[],
                                                    size_t nvr, const fmi2Integer order[],
                                                    fmi2Real value[])
{
    (void)vr, (void)nvr, (void)order, (void)value;
    UNSUPPORTED("fmi2GetRealOutputDerivatives");
}

FMI2_Export fmi2Status fmi2CancelStep(fmi2Component c) { UNSUPPORTED("fmi2CancelStep"); }

/* -- stepping and status --------------------------------------------------------------- */

FMI2_Export fmi2Status fmi2DoStep(fmi2Component c, fmi2Real currentCommunicationPoint,
                                  fmi2Real communicationStepSize,
                                  fmi2Boolean noSetFMUStatePriorToCurrentPoint)
{
    ENTER(c, "fmi2DoStep");
    (void)noSetFMUStatePriorToCurrentPoint;
    return (fmi2Status)core_do_step(m, "fmi2DoStep", currentCommunicationPoint,
                                    communicationStepSize);
}

FMI2_Export fmi2Status fmi2GetStatus(fmi2Component c, const fmi2StatusKind s, fmi2Status *value)
{
    ENTER(c, "fmi2GetStatus");
    (void)value;
    char text[200];
    snprintf(text, sizeof text, "fmi2GetStatus: status kind %d is not available (fmi2DoStep "
             "never returns fmi2Pending)", (int)s);
    core_say(m, ST_DISCARD, text);
    return fmi2Discard;
}

/* fmi2Get<Type>Status: the one kind it knows (`known`, then *value = `answer`), and
 * fmi2Discard naming the call for every other kind. */
#define STATUS_GETTER(Type, known, answer)                                                    \
    FMI2_Export fmi2Status fmi2Get##Type##Status(fmi2Component c, const fmi2StatusKind s,      \
                                                 fmi2##Type *value)                           \
    {                                                                                         \
        ENTER(c, "fmi2Get" #Type "Status");                                                   \
        if ((known) && value) {                                                               \
            *value = (answer);                                                                \
            return fmi2OK;                                                                    \
        }                                                                                     \
        char text[200];                                                                       \
        snprintf(text, sizeof text, "fmi2Get" #Type "Status: status kind %d is not available", \
                 (int)s);                                                                     \
        core_say(m, ST_DISCARD, text);                                                        \
        return fmi2Discard;                                                                   \
    }

STATUS_GETTER(Real, s == fmi2LastSuccessfulTime, m->time)
STATUS_GETTER(Integer, 0, 0)
STATUS_GETTER(Boolean, s == fmi2Terminated, fmi2False) /* a step is never discarded */
STATUS_GETTER(String, 0, NULL)
