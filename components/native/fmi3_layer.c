/*
 * fmi3_layer.c -- the FMI 3.0 co-simulation entry points of every native FMU: thin
 * calls of the shared core (fmi_core.h), which owns the state machine, the checks,
 * the handles and the FMU states, as it does for FMI 2.0 (fmi2_layer.c).
 *
 * What is FMI 3's alone is here: the logger's type (a message, no format), the
 * experiment set-up given to fmi3EnterInitializationMode, the `nValues` of the
 * getters and setters (every variable is a scalar, so it must equal the count of
 * value references), the flags fmi3DoStep returns (it never needs event
 * handling, never terminates the simulation, never returns early, and its
 * lastSuccessfulTime is the FMU's time after the call), and the refusal of
 * everything this FMU does not have: Model Exchange and Scheduled Execution, event
 * mode (hasEventMode="false"), intermediate update, clocks, structural
 * parameters, derivatives, and the types other than Float64, Int32 and Boolean.
 * fmi3Terminate is allowed in Step Mode only, as the standard says.
 */
#include <stdio.h>
#include <string.h>

#include "fmi3Functions.h"
#include "fmi_core.h"

const Layer LAYER = {
    {"Instantiated", "InitializationMode", "StepMode", "Terminated"},
    {"Float64", "Int32", "Boolean"},
    1,
    "fmi3EnterInitializationMode",
    "fmi3EnterInitializationMode",
    "fmi3ExitInitializationMode",
    "fmi3FreeInstance",
};

void layer_log(HostLogger logger, void *env, const char *name, int status, const char *text)
{
    (void)name; /* an FMI 3 host knows its instance by the environment */
    if (!logger) return;
    ((fmi3LogMessageCallback)logger)(env, (fmi3Status)status,
                                     status == ST_ERROR ? "logStatusError" : "logStatusDiscard",
                                     text);
}

#define ENTER(c, call)                    \
    Instance *m = core_instance(c, call); \
    if (!m) return fmi3Error

/* A call of something this FMU does not have, refused with the reason. */
static fmi3Status unsupported(fmi3Instance c, const char *call, const char *why)
{
    ENTER(c, call);
    return (fmi3Status)core_refuse(m, "%s is not supported by this FMU: %s", call, why);
}

#define NO_EVENT_MODE "it has no Event Mode (hasEventMode=\"false\")"
#define NO_CLOCKS "it has no clocks"
#define CS_ONLY "it is a Co-Simulation FMU only"

/* Not FMI: the work units the instance's bounded loops spent since instantiation
 * or fmi3Reset (components/runtime/work.py), for tests; 0 for an unknown handle. */
FMI3_Export unsigned long long idobfuzzy_work(fmi3Instance c) { return core_work(c); }

FMI3_Export const char *fmi3GetVersion(void) { return fmi3Version; }

FMI3_Export fmi3Status fmi3SetDebugLogging(fmi3Instance c, fmi3Boolean loggingOn,
                                           size_t nCategories, const fmi3String categories[])
{
    ENTER(c, "fmi3SetDebugLogging");
    (void)nCategories;
    (void)categories;
    m->logging_on = loggingOn;
    return fmi3OK;
}

/* -- creation and destruction ------------------------------------------------------ */

static void refuse_interface(const char *call, fmi3String instanceName, void *env,
                             fmi3LogMessageCallback logMessage)
{
    char text[200];
    snprintf(text, sizeof text, "%s: this FMU implements only Co-Simulation "
             "(fmi3InstantiateCoSimulation)", call);
    layer_log((HostLogger)logMessage, env, instanceName ? instanceName : "", ST_ERROR, text);
}

FMI3_Export fmi3Instance fmi3InstantiateModelExchange(
    fmi3String instanceName, fmi3String instantiationToken, fmi3String resourcePath,
    fmi3Boolean visible, fmi3Boolean loggingOn, fmi3InstanceEnvironment instanceEnvironment,
    fmi3LogMessageCallback logMessage)
{
    (void)instantiationToken, (void)resourcePath, (void)visible, (void)loggingOn;
    refuse_interface("fmi3InstantiateModelExchange", instanceName, instanceEnvironment,
                     logMessage);
    return NULL;
}

FMI3_Export fmi3Instance fmi3InstantiateScheduledExecution(
    fmi3String instanceName, fmi3String instantiationToken, fmi3String resourcePath,
    fmi3Boolean visible, fmi3Boolean loggingOn, fmi3InstanceEnvironment instanceEnvironment,
    fmi3LogMessageCallback logMessage, fmi3ClockUpdateCallback clockUpdate,
    fmi3LockPreemptionCallback lockPreemption, fmi3UnlockPreemptionCallback unlockPreemption)
{
    (void)instantiationToken, (void)resourcePath, (void)visible, (void)loggingOn;
    (void)clockUpdate, (void)lockPreemption, (void)unlockPreemption;
    refuse_interface("fmi3InstantiateScheduledExecution", instanceName, instanceEnvironment,
                     logMessage);
    return NULL;
}

FMI3_Export fmi3Instance fmi3InstantiateCoSimulation(
    fmi3String instanceName, fmi3String instantiationToken, fmi3String resourcePath,
    fmi3Boolean visible, fmi3Boolean loggingOn, fmi3Boolean eventModeUsed,
    fmi3Boolean earlyReturnAllowed, const fmi3ValueReference requiredIntermediateVariables[],
    size_t nRequiredIntermediateVariables, fmi3InstanceEnvironment instanceEnvironment,
    fmi3LogMessageCallback logMessage, fmi3IntermediateUpdateCallback intermediateUpdate)
{
    /* no intermediate update (providesIntermediateUpdate="false"): the callback and the
     * variables it would offer are never used; no step returns early, allowed or not */
    (void)resourcePath, (void)visible, (void)earlyReturnAllowed, (void)intermediateUpdate;
    (void)requiredIntermediateVariables, (void)nRequiredIntermediateVariables;
    HostLogger logger = (HostLogger)logMessage;
    const char *name = instanceName ? instanceName : "";
    const char *call = "fmi3InstantiateCoSimulation";
    if (eventModeUsed) {
        layer_log(logger, instanceEnvironment, name, ST_ERROR,
                  "fmi3InstantiateCoSimulation: eventModeUsed must be fmi3False: this FMU "
                  "has no Event Mode (hasEventMode=\"false\")");
        return NULL;
    }
    if (core_token_ok(instantiationToken, logger, instanceEnvironment, name, call,
                      "instantiationToken", "instantiationToken"))
        return NULL;
    return core_new(name, logger, instanceEnvironment, loggingOn, call);
}

FMI3_Export void fmi3FreeInstance(fmi3Instance c)
{
    if (!c) return;
    Instance *m = core_instance(c, "fmi3FreeInstance");
    if (m) core_free(m);
}

/* -- the life cycle ------------------------------------------------------------------ */

FMI3_Export fmi3Status fmi3EnterInitializationMode(fmi3Instance c, fmi3Boolean toleranceDefined,
                                                   fmi3Float64 tolerance, fmi3Float64 startTime,
                                                   fmi3Boolean stopTimeDefined,
                                                   fmi3Float64 stopTime)
{
    const char *call = "fmi3EnterInitializationMode";
    ENTER(c, call);
    (void)toleranceDefined;
    (void)tolerance;
    if (core_require(m, call, INSTANTIATED, INSTANTIATED) ||
        core_setup(m, startTime, stopTimeDefined, stopTime))
        return fmi3Error;
    return (fmi3Status)core_enter_initialization(m, call);
}

/* fmi3Terminate in Step Mode only, as the standard says */
CORE_LIFECYCLE_ENTRY_POINTS(FMI3_Export, fmi3, fmi3Instance, STEP_COMPLETE)

FMI3_Export fmi3Status fmi3EnterEventMode(fmi3Instance c)
{
    return unsupported(c, "fmi3EnterEventMode", NO_EVENT_MODE);
}

/* -- getting and setting values ------------------------------------------------------- */

/* Every variable is a scalar: nValues must be the number of value references. */
static int scalars(const Instance *m, size_t nvr, size_t nValues, const char *call)
{
    if (nValues == nvr) return ST_OK;
    return core_refuse(m, "%s: nValues = %lu, but %lu value references are given (every "
                       "variable of this FMU is a scalar)", call, (unsigned long)nValues,
                       (unsigned long)nvr);
}

/* fmi3Get<Type> and fmi3Set<Type> of the Float64, Int32 and Boolean variables */
#define VALUE_FUNCTIONS(Type, array)                                                          \
    FMI3_Export fmi3Status fmi3Get##Type(fmi3Instance c, const fmi3ValueReference vr[],       \
                                         size_t nvr, fmi3##Type values[], size_t nValues)     \
    {                                                                                         \
        ENTER(c, "fmi3Get" #Type);                                                            \
        if (scalars(m, nvr, nValues, "fmi3Get" #Type)) return fmi3Error;                     \
        return (fmi3Status)core_get(m, vr, nvr, array, values, "fmi3Get" #Type);             \
    }                                                                                         \
    FMI3_Export fmi3Status fmi3Set##Type(fmi3Instance c, const fmi3ValueReference vr[],       \
                                         size_t nvr, const fmi3##Type values[],               \
                                         size_t nValues)                                      \
    {                                                                                         \
        ENTER(c, "fmi3Set" #Type);                                                            \
        if (scalars(m, nvr, nValues, "fmi3Set" #Type)) return fmi3Error;                     \
        return (fmi3Status)core_set(m, vr, nvr, array, values, "fmi3Set" #Type);             \
    }

VALUE_FUNCTIONS(Float64, 'R')
VALUE_FUNCTIONS(Int32, 'I')
VALUE_FUNCTIONS(Boolean, 'b')

/* the types without variables: the arguments and the references are checked, and
 * every reference is refused (it is unknown or of another type) */
#define NO_VARIABLES(Type)                                                                    \
    FMI3_Export fmi3Status fmi3Get##Type(fmi3Instance c, const fmi3ValueReference vr[],       \
                                         size_t nvr, fmi3##Type values[], size_t nValues)     \
    {                                                                                         \
        ENTER(c, "fmi3Get" #Type);                                                            \
        if (scalars(m, nvr, nValues, "fmi3Get" #Type)) return fmi3Error;                     \
        return (fmi3Status)core_no_variables(m, vr, nvr, values, #Type, "fmi3Get" #Type);    \
    }                                                                                         \
    FMI3_Export fmi3Status fmi3Set##Type(fmi3Instance c, const fmi3ValueReference vr[],       \
                                         size_t nvr, const fmi3##Type values[],               \
                                         size_t nValues)                                      \
    {                                                                                         \
        ENTER(c, "fmi3Set" #Type);                                                            \
        if (scalars(m, nvr, nValues, "fmi3Set" #Type) ||                                     \
            core_settable(m, nvr, "fmi3Set" #Type))                                           \
            return fmi3Error;                                                                 \
        return (fmi3Status)core_no_variables(m, vr, nvr, values, #Type, "fmi3Set" #Type);    \
    }

NO_VARIABLES(Float32)
NO_VARIABLES(Int8)
NO_VARIABLES(UInt8)
NO_VARIABLES(Int16)
NO_VARIABLES(UInt16)
NO_VARIABLES(UInt32)
NO_VARIABLES(Int64)
NO_VARIABLES(UInt64)
NO_VARIABLES(String)

FMI3_Export fmi3Status fmi3GetBinary(fmi3Instance c, const fmi3ValueReference vr[], size_t nvr,
                                     size_t valueSizes[], fmi3Binary values[], size_t nValues)
{
    ENTER(c, "fmi3GetBinary");
    if (nvr > 0 && !valueSizes) return (fmi3Status)core_refuse(m, "fmi3GetBinary: NULL valueSizes");
    if (scalars(m, nvr, nValues, "fmi3GetBinary")) return fmi3Error;
    return (fmi3Status)core_no_variables(m, vr, nvr, values, "Binary", "fmi3GetBinary");
}

FMI3_Export fmi3Status fmi3SetBinary(fmi3Instance c, const fmi3ValueReference vr[], size_t nvr,
                                     const size_t valueSizes[], const fmi3Binary values[],
                                     size_t nValues)
{
    ENTER(c, "fmi3SetBinary");
    if (nvr > 0 && !valueSizes) return (fmi3Status)core_refuse(m, "fmi3SetBinary: NULL valueSizes");
    if (scalars(m, nvr, nValues, "fmi3SetBinary") || core_settable(m, nvr, "fmi3SetBinary"))
        return fmi3Error;
    return (fmi3Status)core_no_variables(m, vr, nvr, values, "Binary", "fmi3SetBinary");
}

/* Clocks are got and set in Event Mode (or Clock Activation Mode) only, which this FMU
 * never enters: refused whatever the arguments, an empty list of references included. */
FMI3_Export fmi3Status fmi3GetClock(fmi3Instance c, const fmi3ValueReference vr[], size_t nvr,
                                    fmi3Clock values[])
{
    (void)vr, (void)nvr, (void)values;
    return unsupported(c, "fmi3GetClock", NO_CLOCKS);
}

FMI3_Export fmi3Status fmi3SetClock(fmi3Instance c, const fmi3ValueReference vr[], size_t nvr,
                                    const fmi3Clock values[])
{
    (void)vr, (void)nvr, (void)values;
    return unsupported(c, "fmi3SetClock", NO_CLOCKS);
}

/* -- variable dependencies ---------------------------------------------------------- */

#define NO_PER_ELEMENT "it does not provide them (providesPerElementDependencies=\"false\"); " \
                       "the modelDescription lists every dependency"

FMI3_Export fmi3Status fmi3GetNumberOfVariableDependencies(fmi3Instance c,
                                                           fmi3ValueReference valueReference,
                                                           size_t *nDependencies)
{
    (void)valueReference, (void)nDependencies;
    return unsupported(c, "fmi3GetNumberOfVariableDependencies", NO_PER_ELEMENT);
}

FMI3_Export fmi3Status fmi3GetVariableDependencies(fmi3Instance c, fmi3ValueReference dependent,
                                                   size_t elementIndicesOfDependent[],
                                                   fmi3ValueReference independents[],
                                                   size_t elementIndicesOfIndependents[],
                                                   fmi3DependencyKind dependencyKinds[],
                                                   size_t nDependencies)
{
    (void)dependent, (void)elementIndicesOfDependent, (void)independents;
    (void)elementIndicesOfIndependents, (void)dependencyKinds, (void)nDependencies;
    return unsupported(c, "fmi3GetVariableDependencies", NO_PER_ELEMENT);
}

/* -- FMU states ------------------------------------------------------------------------- */

CORE_STATE_ENTRY_POINTS(FMI3_Export, fmi3, fmi3Instance, fmi3FMUState, fmi3Byte, FMUState,
                        Deserialize)

/* -- what this FMU does not have -------------------------------------------------------- */

#define NO_DERIVATIVES "it provides no derivatives (providesDirectionalDerivatives=\"false\", " \
                       "providesAdjointDerivatives=\"false\")"

FMI3_Export fmi3Status fmi3GetDirectionalDerivative(
    fmi3Instance c, const fmi3ValueReference unknowns[], size_t nUnknowns,
    const fmi3ValueReference knowns[], size_t nKnowns, const fmi3Float64 seed[], size_t nSeed,
    fmi3Float64 sensitivity[], size_t nSensitivity)
{
    (void)unknowns, (void)nUnknowns, (void)knowns, (void)nKnowns, (void)seed, (void)nSeed;
    (void)sensitivity, (void)nSensitivity;
    return unsupported(c, "fmi3GetDirectionalDerivative", NO_DERIVATIVES);
}

FMI3_Export fmi3Status fmi3GetAdjointDerivative(
    fmi3Instance c, const fmi3ValueReference unknowns[], size_t nUnknowns,
    const fmi3ValueReference knowns[], size_t nKnowns, const fmi3Float64 seed[], size_t nSeed,
    fmi3Float64 sensitivity[], size_t nSensitivity)
{
    (void)unknowns, (void)nUnknowns, (void)knowns, (void)nKnowns, (void)seed, (void)nSeed;
    (void)sensitivity, (void)nSensitivity;
    return unsupported(c, "fmi3GetAdjointDerivative", NO_DERIVATIVES);
}

FMI3_Export fmi3Status fmi3EnterConfigurationMode(fmi3Instance c)
{
    return unsupported(c, "fmi3EnterConfigurationMode", "it has no structural parameters");
}

FMI3_Export fmi3Status fmi3ExitConfigurationMode(fmi3Instance c)
{
    return unsupported(c, "fmi3ExitConfigurationMode", "it has no structural parameters");
}

FMI3_Export fmi3Status fmi3GetIntervalDecimal(fmi3Instance c, const fmi3ValueReference vr[],
                                              size_t nvr, fmi3Float64 intervals[],
                                              fmi3IntervalQualifier qualifiers[])
{
    (void)vr, (void)nvr, (void)intervals, (void)qualifiers;
    return unsupported(c, "fmi3GetIntervalDecimal", NO_CLOCKS);
}

FMI3_Export fmi3Status fmi3GetIntervalFraction(fmi3Instance c, const fmi3ValueReference vr[],
                                               size_t nvr, fmi3UInt64 counters[],
                                               fmi3UInt64 resolutions[],
                                               fmi3IntervalQualifier qualifiers[])
{
    (void)vr, (void)nvr, (void)counters, (void)resolutions, (void)qualifiers;
    return unsupported(c, "fmi3GetIntervalFraction", NO_CLOCKS);
}

FMI3_Export fmi3Status fmi3GetShiftDecimal(fmi3Instance c, const fmi3ValueReference vr[],
                                           size_t nvr, fmi3Float64 shifts[])
{
    (void)vr, (void)nvr, (void)shifts;
    return unsupported(c, "fmi3GetShiftDecimal", NO_CLOCKS);
}

FMI3_Export fmi3Status fmi3GetShiftFraction(fmi3Instance c, const fmi3ValueReference vr[],
                                            size_t nvr, fmi3UInt64 counters[],
                                            fmi3UInt64 resolutions[])
{
    (void)vr, (void)nvr, (void)counters, (void)resolutions;
    return unsupported(c, "fmi3GetShiftFraction", NO_CLOCKS);
}

FMI3_Export fmi3Status fmi3SetIntervalDecimal(fmi3Instance c, const fmi3ValueReference vr[],
                                              size_t nvr, const fmi3Float64 intervals[])
{
    (void)vr, (void)nvr, (void)intervals;
    return unsupported(c, "fmi3SetIntervalDecimal", NO_CLOCKS);
}

FMI3_Export fmi3Status fmi3SetIntervalFraction(fmi3Instance c, const fmi3ValueReference vr[],
                                               size_t nvr, const fmi3UInt64 counters[],
                                               const fmi3UInt64 resolutions[])
{
    (void)vr, (void)nvr, (void)counters, (void)resolutions;
    return unsupported(c, "fmi3SetIntervalFraction", NO_CLOCKS);
}

FMI3_Export fmi3Status fmi3SetShiftDecimal(fmi3Instance c, const fmi3ValueReference vr[],
                                           size_t nvr, const fmi3Float64 shifts[])
{
    (void)vr, (void)nvr, (void)shifts;
    return unsupported(c, "fmi3SetShiftDecimal", NO_CLOCKS);
}

FMI3_Export fmi3Status fmi3SetShiftFraction(fmi3Instance c, const fmi3ValueReference vr[],
                                            size_t nvr, const fmi3UInt64 counters[],
                                            const fmi3UInt64 resolutions[])
{
    (void)vr, (void)nvr, (void)counters, (void)resolutions;
    return unsupported(c, "fmi3SetShiftFraction", NO_CLOCKS);
}

FMI3_Export fmi3Status fmi3EvaluateDiscreteStates(fmi3Instance c)
{
    return unsupported(c, "fmi3EvaluateDiscreteStates", NO_EVENT_MODE);
}

FMI3_Export fmi3Status fmi3UpdateDiscreteStates(fmi3Instance c,
                                                fmi3Boolean *discreteStatesNeedUpdate,
                                                fmi3Boolean *terminateSimulation,
                                                fmi3Boolean *nominalsOfContinuousStatesChanged,
                                                fmi3Boolean *valuesOfContinuousStatesChanged,
                                                fmi3Boolean *nextEventTimeDefined,
                                                fmi3Float64 *nextEventTime)
{
    (void)discreteStatesNeedUpdate, (void)terminateSimulation;
    (void)nominalsOfContinuousStatesChanged, (void)valuesOfContinuousStatesChanged;
    (void)nextEventTimeDefined, (void)nextEventTime;
    return unsupported(c, "fmi3UpdateDiscreteStates", NO_EVENT_MODE);
}

/* Model Exchange */

FMI3_Export fmi3Status fmi3EnterContinuousTimeMode(fmi3Instance c)
{
    return unsupported(c, "fmi3EnterContinuousTimeMode", CS_ONLY);
}

FMI3_Export fmi3Status fmi3CompletedIntegratorStep(fmi3Instance c,
                                                   fmi3Boolean noSetFMUStatePriorToCurrentPoint,
                                                   fmi3Boolean *enterEventMode,
                                                   fmi3Boolean *terminateSimulation)
{
    (void)noSetFMUStatePriorToCurrentPoint, (void)enterEventMode, (void)terminateSimulation;
    return unsupported(c, "fmi3CompletedIntegratorStep", CS_ONLY);
}

FMI3_Export fmi3Status fmi3SetTime(fmi3Instance c, fmi3Float64 time)
{
    (void)time;
    return unsupported(c, "fmi3SetTime", CS_ONLY);
}

FMI3_Export fmi3Status fmi3SetContinuousStates(fmi3Instance c, const fmi3Float64 continuousStates[],
                                               size_t nContinuousStates)
{
    (void)continuousStates, (void)nContinuousStates;
    return unsupported(c, "fmi3SetContinuousStates", CS_ONLY);
}

/* fmi3Get<what>(instance, values[], n) of Model Exchange */
#define ME_ARRAY(what)                                                                       \
    FMI3_Export fmi3Status fmi3Get##what(fmi3Instance c, fmi3Float64 values[], size_t n)     \
    {                                                                                        \
        (void)values, (void)n;                                                               \
        return unsupported(c, "fmi3Get" #what, CS_ONLY);                                     \
    }

ME_ARRAY(ContinuousStateDerivatives)
ME_ARRAY(EventIndicators)
ME_ARRAY(ContinuousStates)
ME_ARRAY(NominalsOfContinuousStates)

FMI3_Export fmi3Status fmi3GetNumberOfEventIndicators(fmi3Instance c, size_t *nEventIndicators)
{
    (void)nEventIndicators;
    return unsupported(c, "fmi3GetNumberOfEventIndicators", CS_ONLY);
}

FMI3_Export fmi3Status fmi3GetNumberOfContinuousStates(fmi3Instance c, size_t *nContinuousStates)
{
    (void)nContinuousStates;
    return unsupported(c, "fmi3GetNumberOfContinuousStates", CS_ONLY);
}

/* -- Co-Simulation -------------------------------------------------------------------- */

FMI3_Export fmi3Status fmi3EnterStepMode(fmi3Instance c)
{
    /* Step Mode follows fmi3ExitInitializationMode directly: there is no Event Mode */
    return unsupported(c, "fmi3EnterStepMode", NO_EVENT_MODE);
}

FMI3_Export fmi3Status fmi3GetOutputDerivatives(fmi3Instance c, const fmi3ValueReference vr[],
                                                size_t nvr, const fmi3Int32 orders[],
                                                fmi3Float64 values[], size_t nValues)
{
    (void)vr, (void)nvr, (void)orders, (void)values, (void)nValues;
    return unsupported(c, "fmi3GetOutputDerivatives",
                       "it provides no output derivatives (maxOutputDerivativeOrder=\"0\")");
}

/* The step; the flags say what happened: no event handling is ever needed (no Event
 * Mode), the FMU never asks to terminate and never returns early, and
 * lastSuccessfulTime is the FMU's time after the call (t + h if it was accepted,
 * t if it was refused). */
FMI3_Export fmi3Status fmi3DoStep(fmi3Instance c, fmi3Float64 currentCommunicationPoint,
                                  fmi3Float64 communicationStepSize,
                                  fmi3Boolean noSetFMUStatePriorToCurrentPoint,
                                  fmi3Boolean *eventHandlingNeeded,
                                  fmi3Boolean *terminateSimulation, fmi3Boolean *earlyReturn,
                                  fmi3Float64 *lastSuccessfulTime)
{
    ENTER(c, "fmi3DoStep");
    (void)noSetFMUStatePriorToCurrentPoint;
    const char *missing = !eventHandlingNeeded ? "eventHandlingNeeded"
                          : !terminateSimulation ? "terminateSimulation"
                          : !earlyReturn ? "earlyReturn"
                          : !lastSuccessfulTime ? "lastSuccessfulTime" : NULL;
    if (missing) return (fmi3Status)core_refuse(m, "fmi3DoStep: NULL %s pointer", missing);
    int status = core_do_step(m, "fmi3DoStep", currentCommunicationPoint, communicationStepSize);
    *eventHandlingNeeded = fmi3False;
    *terminateSimulation = fmi3False;
    *earlyReturn = fmi3False;
    *lastSuccessfulTime = m->time;
    return (fmi3Status)status;
}

FMI3_Export fmi3Status fmi3ActivateModelPartition(fmi3Instance c,
                                                  fmi3ValueReference clockReference,
                                                  fmi3Float64 activationTime)
{
    (void)clockReference, (void)activationTime;
    return unsupported(c, "fmi3ActivateModelPartition", CS_ONLY);
}
