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

/* Unload, report whether the binary is really unmapped, load it again. */
static int reload(Api *api, const char *path)
{
    close_and_probe(api->lib, path);
    return load(api, path);
}

/* -1 (and a "status" line) for a status above fmi3Warning, else 0. */
static int check(const char *what, fmi3Status st) { return host_check(what, (int)st); }

/* Instantiate, initialise with the settings of -s (start time 0, no stop time). */
static fmi3Instance start(const Api *api, const char *name)
{
    fmi3Instance c = api->InstantiateCoSimulation(name, g_token, NULL, fmi3False, fmi3False,
                                                  fmi3False, fmi3False, NULL, 0, (void *)name,
                                                  logger, NULL);
    if (!c) {
        printf("fmi3InstantiateCoSimulation = NULL\n");
        return NULL;
    }
    if (check("fmi3EnterInitializationMode",
              api->EnterInitializationMode(c, fmi3False, 0.0, 0.0, fmi3False, 0.0)))
        return NULL;
    for (int i = 0; i < g_nset; i++) {
        const Setting *s = &g_set[i];
        fmi3Status st;
        if (s->type == 'R') {
            fmi3Float64 v = s->value;
            st = api->SetFloat64(c, &s->vr, 1, &v, 1);
        } else if (s->type == 'I') {
            fmi3Int32 v = (fmi3Int32)s->value;
            st = api->SetInt32(c, &s->vr, 1, &v, 1);
        } else {
            fmi3Boolean v = s->value != 0.0;
            st = api->SetBoolean(c, &s->vr, 1, &v, 1);
        }
        if (check("fmi3Set*", st)) return NULL;
    }
    return check("fmi3ExitInitializationMode", api->ExitInitializationMode(c)) ? NULL : c;
}

/* Step k (t = k h, from the integer count), check its flags, print the outputs of -o. */
static int step_and_print(const Api *api, fmi3Instance c, const char *name, int k, double h)
{
    fmi3Float64 values[MAX_VARS], last = -1.0;
    fmi3Boolean event = fmi3True, terminate = fmi3True, early = fmi3True;
    if (check("fmi3DoStep", api->DoStep(c, (double)k * h, h, fmi3True, &event, &terminate,
                                         &early, &last)))
        return -1;
    if (event || terminate || early || last != (double)k * h + h) {
        printf("flags %d %d %d %.17g at step %d\n", event, terminate, early, last, k);
        return -1;
    }
    if (g_nout && check("fmi3GetFloat64", api->GetFloat64(c, g_out, g_nout, values, g_nout)))
        return -1;
    printf("OUT %s %d %.17g", name, k + 1, (double)(k + 1) * h);
    for (size_t i = 0; i < g_nout; i++) printf(" %.17g", values[i]);
    printf("\n");
    return 0;
}

static int steps_and_print(const Api *api, fmi3Instance c, const char *name, int from, int to,
                           double h)
{
    for (int k = from; k < to; k++)
        if (step_and_print(api, c, name, k, h)) return 3;
    return 0;
}

static int run_state(Api *api, const char *path, int steps, double h)
{
    int half = steps / 2;
    fmi3Instance a = start(api, "A"), b;
    fmi3FMUState s = NULL, restored = NULL;
    size_t size = 0;
    if (!a) return 2;
    if (steps_and_print(api, a, "A", 0, half, h)) return 3;
    if (check("fmi3GetFMUState", api->GetFMUState(a, &s)) ||
        check("fmi3SerializedFMUStateSize", api->SerializedFMUStateSize(a, s, &size)))
        return 3;
    fmi3Byte *bytes = (fmi3Byte *)malloc(size ? size : 1);
    if (!bytes || check("fmi3SerializeFMUState", api->SerializeFMUState(a, s, bytes, size)))
        return 3;
    if (steps_and_print(api, a, "A", half, steps, h) || reload(api, path)) return 3;
    if (check("fmi3SetFMUState", api->SetFMUState(a, s)) ||
        steps_and_print(api, a, "R", half, steps, h))
        return 3;
    if (!(b = start(api, "B"))) return 2;
    if (check("fmi3DeserializeFMUState", api->DeserializeFMUState(b, bytes, size, &restored)) ||
        check("fmi3SetFMUState", api->SetFMUState(b, restored)) ||
        steps_and_print(api, b, "B", half, steps, h) ||
        check("fmi3FreeFMUState", api->FreeFMUState(b, &restored)))
        return 3;
    free(bytes);
    api->FreeInstance(a); /* with its state s */
    api->FreeInstance(b);
    CLOSE(api->lib);
    return 0;
}

static int run_mode(const char *path, const char *mode, int steps, double h)
{
    Api api;
    if (load(&api, path)) return 1;
    if (strcmp(mode, "state") == 0) return run_state(&api, path, steps, h);
    int two = strcmp(mode, "reload") == 0;
    if (!two && strcmp(mode, "single") != 0) return -1;
    fmi3Instance a = start(&api, "A"), b = NULL;
    if (!a) return 2;
    if (two) {
        if (reload(&api, path)) return 1;
        if (!(b = start(&api, "B"))) return 2;
    }
    for (int k = 0; k < steps; k++)
        if (step_and_print(&api, a, "A", k, h) || (b && step_and_print(&api, b, "B", k, h)))
            return 3;
    api.FreeInstance(a);
    if (b) api.FreeInstance(b);
    CLOSE(api.lib);
    return 0;
}

int main(int argc, char **argv)
{
    return host_main(argc, argv, "fmi3_host LIBRARY TOKEN [-m single|reload|state] [-n STEPS] "
                     "[-H STEP] [-s T:VR=VALUE]... [-o VR,...]", run_mode);
}
