/*
 * fmi_core.h -- the one FMI co-simulation core of every native FMU, and what its
 * two thin editions of entry points (fmi2_layer.c for FMI 2.0, fmi3_layer.c for
 * FMI 3.0) give it and take from it.
 *
 * Every native FMU is fmi_core.c + one of the two layers + support.c + its
 * model file(s) + model_table.c, which turns the header model_interface.h that
 * components/native/build.py generates from the block's interface table
 * (components.system.COMPONENTS, the same table the Python FMU is registered from)
 * and model_guid.h (MODEL_GUID, the modelDescription's guid or FMI 3's
 * instantiationToken) into the data MODEL_TABLE.  Nothing else of the core includes
 * them, so the core and the layers compile once for every model.
 * model_interface.h defines
 *
 *   MODEL_IDENTIFIER                      the modelIdentifier
 *   N_INPUTS, N_OUTPUTS, N_PARAMETERS     counts; value references are
 *                                         inputs, outputs, parameters, in
 *                                         table order, from 0
 *   IN_<name>, OUT_<name>, P_<name>       indices for the model code
 *   MODEL_INPUTS(X)      X(name, feedthrough)   feedthrough: some output
 *                                               depends on it at once
 *   MODEL_OUTPUTS(X)     X(name)
 *   MODEL_PARAMETERS(X)  X(name, type, tunable, start, min, max)
 *                        type 'R' | 'I' | 'B'; min, max bound Integers
 *
 * and the model file implements model.h.  The core owns everything the two
 * standards agree on: the state machine (instantiated, initializationMode,
 * stepComplete -- FMI 3's Step Mode --, terminated), the checks of every
 * argument and value (refused calls return an error status with a log message
 * and change nothing, DESIGN 11), the GUID, the stop time, the
 * communication-point tolerance 1e-9*max(1, |t|), Integer bounds, the handles
 * (a registry of live and freed instances; each instance owns its FMU
 * states), and the FMU states: an FMU state handle is a token naming
 * serialized bytes of its instance, checked item by item (every invariant the
 * block's stepping relies on) whenever it is restored.  A layer owns only what
 * differs: the function names and signatures, the logger's type, the words of
 * its messages (LAYER) and the calls one standard has and the other has not.
 *
 * Serialized state (the same bytes for FMI 2 and FMI 3), little-endian:
 *   "IDOBFUZZ" | u64 format 2 | u64 guid length | guid | u64 payload length |
 *   payload | u64 FNV-1a 64 of everything before it
 *   payload: tagged items (support.h): I fmi_state, R start_time, R time,
 *   R inputs..., each parameter as its type, B has_block, then the block's own
 *   items (model_save).  The stop time given at set-up is the instance's, not
 *   the state's (DESIGN 14): a restored state keeps the instance's own.
 *   Format 1, which had B has_stop and R stop_time after start_time, is still
 *   read (those two items are checked and ignored).
 */
#ifndef IDOBFUZZY_FMI_CORE_H
#define IDOBFUZZY_FMI_CORE_H

#include <stddef.h>

#include "model.h"

#define STATE_MAGIC_TEXT "IDOBFUZZ"
#define STATE_FORMAT 2
#define STATE_FORMAT_WITH_STOP 1 /* the earlier format, read */

/* the room for a model's variables (model_table.c refuses to compile a model with more) */
#define CORE_MAX_INPUTS 32
#define CORE_MAX_OUTPUTS 32
#define CORE_MAX_PARAMETERS 256

/* A parameter of the interface table: type 'R' | 'I' | 'B'; min, max bound Integers. */
typedef struct {
    const char *name;
    char type, tunable;
    double start, min, max;
} Param;

/* The model's variables and GUID (model_table.c, from model_interface.h and model_guid.h):
 * value references are inputs, outputs, parameters, in table order, from 0. */
typedef struct {
    const char *guid;
    int n_inputs, n_outputs, n_parameters;
    const char *const *input_names;
    const int *feedthrough; /* per input: some output depends on it at once */
    const char *const *output_names;
    const Param *params;
} ModelTable;

extern const ModelTable MODEL_TABLE;

/* the statuses, numbered as fmi2Status and fmi3Status both are */
enum { ST_OK = 0, ST_WARNING = 1, ST_DISCARD = 2, ST_ERROR = 3 };

/* the FMI states (the numbers are the state bytes' fmi_state item) */
enum { INSTANTIATED, INITIALIZATION, STEP_COMPLETE, TERMINATED };

/* The host's logger, kept untyped: only the layer of its standard calls it. */
typedef void (*HostLogger)(void);

/* What differs between the standards in the core's words (fmi2_layer.c, fmi3_layer.c). */
typedef struct {
    const char *state_names[4]; /* INSTANTIATED .. TERMINATED */
    const char *type_names[3];  /* the variables' types R, I, B */
    int has_time;               /* the independent variable time has value reference
                                 * N_INPUTS + N_OUTPUTS + N_PARAMETERS (FMI 3) */
    const char *setup_call;     /* the call that gives the stop time */
    const char *enter_call, *exit_call, *free_call;
} Layer;

extern const Layer LAYER;

/* The layer's logger call: `text` is the message itself (no format). */
void layer_log(HostLogger logger, void *env, const char *name, int status, const char *text);

/* One FMU state of an instance: its serialized bytes; the host holds `token`. */
typedef struct {
    unsigned long long token;
    size_t size;
    unsigned char *data;
} SavedState;

typedef struct {
    /* the seal: what a reloaded copy of this binary checks before it adopts an
     * instance that an earlier copy made (fmi_core.c, "handles"); cleared when freed */
    unsigned long long magic, seal;
    const void *self;
    char *name;
    HostLogger logger;
    void *env;
    int logging_on, state, has_stop, outputs_valid;
    double start_time, stop_time, time;
    double inputs[CORE_MAX_INPUTS], params[CORE_MAX_PARAMETERS], outputs[CORE_MAX_OUTPUTS];
    ModelBlock *block;
    unsigned long long work; /* since instantiation or reset: idobfuzzy_work */
    /* the instance's live FMU states, owned by it: freed by the FreeFMUstate call or
     * at the latest with the instance; handles are state_key + 1, + 2, ... */
    SavedState *states;
    size_t nstates, cap_states;
    unsigned long long state_key, state_serial;
} Instance;

/* -- instances and logging -------------------------------------------------------- */

/* The live instance of handle c, or NULL (refused in the log, unless `call` is NULL). */
Instance *core_instance(const void *c, const char *call);
/* A new instance in the registry, or NULL (logged through `logger`). */
Instance *core_new(const char *name, HostLogger logger, void *env, int logging_on,
                   const char *call);
/* 0 if `token` is this build's GUID, else -1 with a log line naming both ("wrong <what>",
 * "has <attribute>"). */
int core_token_ok(const char *token, HostLogger logger, void *env, const char *name,
                  const char *call, const char *what, const char *attribute);
void core_free(Instance *m);
/* Log `text` with `status` through m's logger. */
void core_say(const Instance *m, int status, const char *text);
/* Log the printf message as an error; returns ST_ERROR. */
int core_refuse(const Instance *m, const char *fmt, ...)
#if defined(__GNUC__)
    __attribute__((format(printf, 2, 3)))
#endif
    ;
/* ST_OK if m is in state a or b, else a refusal of `call` naming the allowed states. */
int core_require(const Instance *m, const char *call, int a, int b);
/* Work units of the instance with handle c (0 for an unknown one). */
unsigned long long core_work(const void *c);

/* -- the life cycle ----------------------------------------------------------------- */

/* The experiment set-up (start time, stop time if has_stop), in INSTANTIATED. */
int core_setup(Instance *m, double start_time, int has_stop, double stop_time);
int core_enter_initialization(Instance *m, const char *call);
int core_exit_initialization(Instance *m, const char *call);
/* Back to the state after instantiation (the FMU states stay). */
void core_reset(Instance *m);
/* The step [t, t + h]; the FMU's time is t + h if accepted. */
int core_do_step(Instance *m, const char *call, double t, double h);

/* -- values --------------------------------------------------------------------------
 * `array` is the host array's C type: 'R' double, 'I' 32-bit int, 'B' int
 * (fmi2Boolean), 'b' bool (fmi3Boolean); the variables' type is R, I or B. */
int core_get(Instance *m, const unsigned *vr, size_t n, char array, void *values,
             const char *call);
int core_set(Instance *m, const unsigned *vr, size_t n, char array, const void *values,
             const char *call);
/* For a type without variables (`type_name`, e.g. "Float32"): the arguments and the
 * value references checked, every reference refused (none has that type). */
int core_no_variables(const Instance *m, const unsigned *vr, size_t n, const void *values,
                      const char *type_name, const char *call);
/* A setter of a type without variables given no value references: still a setter, so
 * refused once terminated (as core_set is for the FMU's own types). */
int core_settable(const Instance *m, size_t n, const char *call);

/* -- FMU states ------------------------------------------------------------------------ */
int core_get_state(Instance *m, void **handle, const char *call);
int core_set_state(Instance *m, void *handle, const char *call);
int core_free_state(Instance *m, void **handle, const char *call);
int core_state_size(Instance *m, void *handle, size_t *size, const char *call);
int core_serialize(Instance *m, void *handle, unsigned char *bytes, size_t size,
                   const char *call);
int core_deserialize(Instance *m, const unsigned char *bytes, size_t size, void **handle,
                     const char *call);

/* ExitInitializationMode, Terminate and Reset of a layer, written once for both
 * standards: E the export macro, P the prefix (fmi2, fmi3), I the instance type, and
 * TERMINABLE the state besides STEP_COMPLETE in which Terminate is allowed (FMI 2.0:
 * INITIALIZATION; FMI 3.0 allows Step Mode only).  Reset goes back to the state after
 * instantiation; the FMU states stay until they are freed or the instance is. */
#define CORE_LIFECYCLE_ENTRY_POINTS(E, P, I, TERMINABLE)                                      \
    E P##Status P##ExitInitializationMode(I c)                                               \
    {                                                                                        \
        ENTER(c, #P "ExitInitializationMode");                                               \
        return (P##Status)core_exit_initialization(m, #P "ExitInitializationMode");          \
    }                                                                                        \
    E P##Status P##Terminate(I c)                                                            \
    {                                                                                        \
        ENTER(c, #P "Terminate");                                                            \
        if (core_require(m, #P "Terminate", STEP_COMPLETE, TERMINABLE)) return P##Error;      \
        m->state = TERMINATED;                                                               \
        return P##OK;                                                                        \
    }                                                                                        \
    E P##Status P##Reset(I c)                                                                \
    {                                                                                        \
        ENTER(c, #P "Reset");                                                                \
        core_reset(m);                                                                       \
        return P##OK;                                                                        \
    }

/* The six FMU-state entry points of a layer, written once for both standards: each one
 * the layer's ENTER and its core call, under the standard's names.  E is the export
 * macro, P the prefix (fmi2, fmi3), I, S, B the instance, FMU-state and byte types,
 * State the spelling of "FMUstate" and Deserialize that of "DeSerialize". */
#define CORE_STATE_ENTRY_POINTS(E, P, I, S, B, State, Deserialize)                           \
    E P##Status P##Get##State(I c, S *state)                                                 \
    {                                                                                        \
        ENTER(c, #P "Get" #State);                                                           \
        return (P##Status)core_get_state(m, state, #P "Get" #State);                         \
    }                                                                                        \
    E P##Status P##Set##State(I c, S state)                                                  \
    {                                                                                        \
        ENTER(c, #P "Set" #State);                                                           \
        return (P##Status)core_set_state(m, state, #P "Set" #State);                         \
    }                                                                                        \
    E P##Status P##Free##State(I c, S *state)                                                \
    {                                                                                        \
        ENTER(c, #P "Free" #State);                                                          \
        return (P##Status)core_free_state(m, state, #P "Free" #State);                       \
    }                                                                                        \
    E P##Status P##Serialized##State##Size(I c, S state, size_t *size)                      \
    {                                                                                        \
        ENTER(c, #P "Serialized" #State "Size");                                             \
        return (P##Status)core_state_size(m, state, size, #P "Serialized" #State "Size");    \
    }                                                                                        \
    E P##Status P##Serialize##State(I c, S state, B bytes[], size_t size)                    \
    {                                                                                        \
        ENTER(c, #P "Serialize" #State);                                                     \
        return (P##Status)core_serialize(m, state, (unsigned char *)bytes, size,             \
                                         #P "Serialize" #State);                             \
    }                                                                                        \
    E P##Status P##Deserialize##State(I c, const B bytes[], size_t size, S *state)           \
    {                                                                                        \
        ENTER(c, #P #Deserialize #State);                                                    \
        return (P##Status)core_deserialize(m, (const unsigned char *)bytes, size, state,     \
                                           #P #Deserialize #State);                          \
    }

#endif
