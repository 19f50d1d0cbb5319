/*
 * fmi3_host.c -- a minimal portable FMI 3.0 co-simulation host (tests/test_fmi3_hosts.py).
 *
 * The same file builds for Linux (cc, dlopen) and for Windows (zig cc -target
 * x86_64-windows-gnu, LoadLibrary; run under wine64), so the x86_64-windows binary
 * of an FMI 3.0 FMU can be compared with the x86_64-linux one, and both with the
 * FMI 2.0 twin in tests/c_host/native_host.c.
 *
 * usage: fmi3_host LIBRARY TOKEN [-m single|reload|state] [-n STEPS] [-H STEP]
 *                  [-s T:VR=VALUE]... [-o VR[,VR...]]
 *   single   one instance A: initialise, STEPS steps, free
 *   reload   A initialised, the library unloaded and loaded again, B instantiated;
 *            both stepped through the reloaded library's functions
 *   state    A steps STEPS/2 steps, takes an FMU state and its serialization, steps
 *            the rest; the library is reloaded; A is set back to the state and
 *            replays the rest ("OUT R"), B deserializes the bytes and steps the rest
 *            ("OUT B")
 *   -s T:VR=VALUE  set a variable before fmi3ExitInitializationMode (T = R, I, B)
 *   -o VR,...      Float64 outputs printed after every step
 * Every fmi3DoStep's flags are checked: no event handling, no termination, no early
 * return, lastSuccessfulTime = t + h ("flags <...>" and exit code 3 otherwise).
 * Output: "LOG <instance> <status> <category>: <message>", "OUT <instance> <k> <t>
 * <values...>" (%.17g), "unloaded: yes|no", "done".  Exit code: 0 done, 2
 * fmi3InstantiateCoSimulation returned NULL, 3 a call failed, 1 usage or load error.
 */
#include "fmi3Functions.h"
#include "host_args.h"

typedef struct {
    Library lib;
    fmi3InstantiateCoSimulationTYPE *InstantiateCoSimulation;
    fmi3FreeInstanceTYPE *FreeInstance;
    fmi3EnterInitializationModeTYPE *EnterInitializationMode;
    fmi3ExitInitializationModeTYPE *ExitInitializationMode;
    fmi3SetFloat64TYPE *SetFloat64;
    fmi3SetInt32TYPE *SetInt32;
    fmi3SetBooleanTYPE *SetBoolean;
    fmi3GetFloat64TYPE *GetFloat64;
    fmi3DoStepTYPE *DoStep;
    fmi3GetFMUStateTYPE *GetFMUState;
    fmi3SetFMUStateTYPE *SetFMUState;
    fmi3FreeFMUStateTYPE *FreeFMUState;
    fmi3SerializedFMUStateSizeTYPE *SerializedFMUStateSize;
    fmi3SerializeFMUStateTYPE *SerializeFMUState;
    fmi3DeserializeFMUStateTYPE *DeserializeFMUState;
} Api;


/* the instance's name is its environment */
static void logger(fmi3InstanceEnvironment env, fmi3Status status, fmi3String category,
                   fmi3String message)
{
    printf("LOG %s %d %s: %s\n", env ? (const char *)env : "", (int)status,
           category ? category : "", message ? message : "");
    fflush(stdout);
}

static int load(Api *api, const char *path)
{
    memset(api, 0, sizeof *api);
    if (open_library(&api->lib, path)) return -1;
#define SYM(name) LOAD_SYMBOL(api, "fmi3", name)
    SYM(InstantiateCoSimulation) SYM(FreeInstance) SYM(EnterInitializationMode)
    SYM(ExitInitializationMode) SYM(SetFloat64) SYM(SetInt32) SYM(SetBoolean) SYM(GetFloat64)
    SYM(DoStep) SYM(GetFMUState) SYM(SetFMUState) SYM(FreeFMUState) SYM(SerializedFMUStateSize)
    SYM(SerializeFMUState) SYM(DeserializeFMUState)
#undef SYM
    return 0;
}

/* FMI 3.0's words for host_modes.h */
typedef fmi3Instance HostInstance;
typedef fmi3FMUState HostState;
typedef fmi3Byte HostByte;
typedef fmi3Float64 HostReal;
typedef fmi3Int32 HostInt;
typedef fmi3Boolean HostBool;
#define HOST_PREFIX "fmi3"
#define HOST_N(n) , n
#define SET_REAL SetFloat64
#define SET_INT SetInt32
#define SET_BOOL SetBoolean
#define GET_REAL GetFloat64
#define GET_STATE GetFMUState
#define SET_STATE SetFMUState
#define FREE_STATE FreeFMUState
#define STATE_SIZE SerializedFMUStateSize
#define SERIALIZE SerializeFMUState
#define DESERIALIZE DeserializeFMUState

static fmi3Instance instantiate(const Api *api, const char *name)
{
    fmi3Instance c = api->InstantiateCoSimulation(name, g_token, NULL, fmi3False, fmi3False,
                                                  fmi3False, fmi3False, NULL, 0, (void *)name,
                                                  logger, NULL);
    if (!c) printf("fmi3InstantiateCoSimulation = NULL\n");
    return c;
}

/* Initialization mode with the experiment: start time 0, no stop time. */
static int enter_initialization(const Api *api, fmi3Instance c)
{
    return HOST_CALL(EnterInitializationMode, c, fmi3False, 0.0, 0.0, fmi3False, 0.0);
}

/* Step k (t = k h, from the integer count) and check its flags. */
static int do_step(const Api *api, fmi3Instance c, int k, double h)
{
    fmi3Float64 last = -1.0;
    fmi3Boolean event = fmi3True, terminate = fmi3True, early = fmi3True;
    if (HOST_CALL(DoStep, c, (double)k * h, h, fmi3True, &event, &terminate, &early, &last))
        return -1;
    if (event || terminate || early || last != (double)k * h + h) {
        printf("flags %d %d %d %.17g at step %d\n", event, terminate, early, last, k);
        return -1;
    }
    return 0;
}

#include "host_modes.h"

static int run_mode(const char *path, const char *mode, int steps, double h)
{
    Api api;
    fmi3Instance a = NULL, b = NULL;
    if (load(&api, path)) return 1;
    if (strcmp(mode, "state") != 0) return run_single_or_reload(&api, path, mode, steps, h);
    int rc = run_state_pair(&api, path, steps, h, &a, &b);
    if (rc) return rc;
    api.FreeInstance(a); /* with its state */
    api.FreeInstance(b);
    CLOSE(api.lib);
    return 0;
}

int main(int argc, char **argv)
{
    return host_main(argc, argv, "fmi3_host LIBRARY TOKEN [-m single|reload|state] [-n STEPS] "
                     "[-H STEP] [-s T:VR=VALUE]... [-o VR,...]", run_mode);
}
