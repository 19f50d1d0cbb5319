/*
 * host_common.h -- what the two FMI 2.0 C test hosts share (fmi_host.c, native_host.c),
 * beside what every host shares (host_args.h: the library, the command line).
 *
 * An FMU binary's fmi2 functions, a printf logger, FMI 2.0's words for what every
 * host runs (host_modes.h: initialisation with the settings of -s, a step with the
 * outputs of -o printed, the unload/reload), and the modes both hosts run (run_mode):
 *   single   one instance A: set up, STEPS steps, free
 *   reload   A instantiated and initialised, the library unloaded and loaded
 *            again, B instantiated; both stepped through the reloaded
 *            library's functions
 *   state    A steps STEPS/2 steps, takes an FMU state and its serialization,
 *            steps the rest; the library is reloaded; A is set back to the
 *            state and replays the rest ("OUT R"), B deserializes the bytes and
 *            steps the rest ("OUT B"); A then takes three more states and is
 *            freed with them, C takes three, terminates and is freed, D takes
 *            one, is reset, takes one more and is freed (fmi2FreeInstance
 *            frees every state of its instance: LeakSanitizer)
 *   handles  stale handles: a freed FMU state followed by a new one, another
 *            instance's state, a freed instance whose memory the host reuses
 *            with a copy of the instance's first bytes ("reused: yes|no"),
 *            NULL; each call's status as "status <what> = <int>"
 * Everything is static: each host includes it once.
 *
 * Output lines: "LOG <instance> <status> <category>: <message>",
 * "OUT <instance> <k> <t> <values...>" (%.17g), "unloaded: yes|no",
 * "status <call> = <int>", "fmi2Instantiate = NULL".
 */
#ifndef HOST_COMMON_H
#define HOST_COMMON_H

#include <stdarg.h>

#include "fmi2Functions.h"
#include "host_args.h"

typedef struct {
    Library lib;
    fmi2InstantiateTYPE *Instantiate;
    fmi2FreeInstanceTYPE *FreeInstance;
    fmi2SetupExperimentTYPE *SetupExperiment;
    fmi2EnterInitializationModeTYPE *EnterInitializationMode;
    fmi2ExitInitializationModeTYPE *ExitInitializationMode;
    fmi2SetRealTYPE *SetReal;
    fmi2SetIntegerTYPE *SetInteger;
    fmi2SetBooleanTYPE *SetBoolean;
    fmi2GetRealTYPE *GetReal;
    fmi2DoStepTYPE *DoStep;
    fmi2GetFMUstateTYPE *GetFMUstate;
    fmi2SetFMUstateTYPE *SetFMUstate;
    fmi2FreeFMUstateTYPE *FreeFMUstate;
    fmi2SerializedFMUstateSizeTYPE *SerializedFMUstateSize;
    fmi2SerializeFMUstateTYPE *SerializeFMUstate;
    fmi2DeSerializeFMUstateTYPE *DeSerializeFMUstate;
    fmi2TerminateTYPE *Terminate;
    fmi2ResetTYPE *Reset;
} Api;

/* FMI 2.0's words for host_modes.h */
typedef fmi2Component HostInstance;
typedef fmi2FMUstate HostState;
typedef fmi2Byte HostByte;
typedef fmi2Real HostReal;
typedef fmi2Integer HostInt;
typedef fmi2Boolean HostBool;
#define HOST_PREFIX "fmi2"
#define HOST_N(n)
#define SET_REAL SetReal
#define SET_INT SetInteger
#define SET_BOOL SetBoolean
#define GET_REAL GetReal
#define GET_STATE GetFMUstate
#define SET_STATE SetFMUstate
#define FREE_STATE FreeFMUstate
#define STATE_SIZE SerializedFMUstateSize
#define SERIALIZE SerializeFMUstate
#define DESERIALIZE DeSerializeFMUstate

static const char *g_resources_uri = NULL;

static void logger(fmi2ComponentEnvironment env, fmi2String name, fmi2Status status,
                   fmi2String category, fmi2String message, ...)
{
    char text[4096];
    va_list ap;
    (void)env;
    va_start(ap, message);
    vsnprintf(text, sizeof text, message ? message : "", ap);
    va_end(ap);
    printf("LOG %s %d %s: %s\n", name ? name : "", (int)status, category ? category : "", text);
    fflush(stdout);
}

static const fmi2CallbackFunctions g_callbacks = {logger, calloc, free, NULL, NULL};

static int load(Api *api, const char *path)
{
    memset(api, 0, sizeof *api);
    if (open_library(&api->lib, path)) return -1;
#define SYM(name) LOAD_SYMBOL(api, "fmi2", name)
    SYM(Instantiate) SYM(FreeInstance) SYM(SetupExperiment) SYM(EnterInitializationMode)
    SYM(ExitInitializationMode) SYM(SetReal) SYM(SetInteger) SYM(SetBoolean) SYM(GetReal)
    SYM(DoStep) SYM(GetFMUstate) SYM(SetFMUstate) SYM(FreeFMUstate) SYM(SerializedFMUstateSize)
    SYM(SerializeFMUstate) SYM(DeSerializeFMUstate) SYM(Terminate) SYM(Reset)
#undef SYM
    return 0;
}

static fmi2Component instantiate(const Api *api, const char *name)
{
    fmi2Component c = api->Instantiate(name, fmi2CoSimulation, g_token, g_resources_uri,
                                       &g_callbacks, fmi2False, fmi2False);
    if (!c) printf("fmi2Instantiate = NULL\n");
    fflush(stdout);
    return c;
}

/* setupExperiment(t0 = 0), then initialization mode. */
static int enter_initialization(const Api *api, fmi2Component c)
{
    return HOST_CALL(SetupExperiment, c, fmi2False, 0.0, 0.0, fmi2False, 0.0) ||
           HOST_CALL(EnterInitializationMode, c);
}

/* Step k (t = k h, from the integer count). */
static int do_step(const Api *api, fmi2Component c, int k, double h)
{
    return HOST_CALL(DoStep, c, (double)k * h, h, fmi2True);
}

#include "host_modes.h"

static int run_state(Api *api, const char *path, int steps, double h)
{
    fmi2Component a = NULL, b = NULL;
    fmi2FMUstate more[3] = {NULL, NULL, NULL};
    int rc = run_state_pair(api, path, steps, h, &a, &b);
    if (rc) return rc;
    for (int k = 0; k < 3; k++)
        if (HOST_CALL(GetFMUstate, a, &more[k])) return 3;
    api->FreeInstance(a); /* with its states s and more[]: nothing may leak */
    api->FreeInstance(b);
    fmi2Component c = start(api, "C"), d = start(api, "D");
    if (!c || !d) return 2;
    more[0] = more[1] = more[2] = NULL; /* freed with A: new states are asked for with NULL */
    for (int k = 0; k < 3; k++) /* three states, fmi2Terminate, fmi2FreeInstance */
        if (HOST_CALL(GetFMUstate, c, &more[k])) return 3;
    if (HOST_CALL(Terminate, c)) return 3;
    api->FreeInstance(c);
    more[0] = more[1] = NULL;
    if (HOST_CALL(GetFMUstate, d, &more[0]) || /* and across fmi2Reset */
        HOST_CALL(Reset, d) ||
        HOST_CALL(GetFMUstate, d, &more[1]))
        return 3;
    api->FreeInstance(d);
    CLOSE(api->lib);
    return 0;
}

/* The status of a call, printed as "status <what> = <int>". */
static void show(const char *what, fmi2Status st)
{
    printf("status %s = %d\n", what, (int)st);
    fflush(stdout);
}

/* The host's own allocations, none smaller than the n bytes it copies, until one lands
 * on `where` (then it holds `bytes`); every other one is freed.  1 if one did. */
static int reuse(const void *where, const unsigned char *bytes, size_t n)
{
    void *held[512];
    int count = 0, hit = 0;
    for (size_t size = (n + 15) / 16 * 16; size <= 8192 && count < 512 && !hit; size += 16) {
        unsigned char *p = (unsigned char *)malloc(size);
        if (!p) break;
        if ((void *)p == where) {
            memcpy(p, bytes, n); /* the freed instance's first bytes, as they were */
            hit = 1;
        } else {
            held[count++] = p;
        }
    }
    while (count > 0) free(held[--count]);
    return hit;
}

static int run_handles(Api *api)
{
    fmi2Component a = start(api, "A"), b = start(api, "B");
    fmi2FMUstate s1 = NULL, s2 = NULL, t = NULL, copy;
    unsigned char head[64];
    if (!a || !b) return 2;
    if (HOST_CALL(GetFMUstate, a, &s1)) return 3;
    copy = s1;
    if (HOST_CALL(FreeFMUstate, a, &s1) ||
        HOST_CALL(GetFMUstate, a, &s2))
        return 3;
    show("new state is the freed handle", copy == s2 ? fmi2Error : fmi2OK);
    show("fmi2SetFMUstate(freed state)", api->SetFMUstate(a, copy));
    show("fmi2FreeFMUstate(freed state)", api->FreeFMUstate(a, &copy));
    show("fmi2SetFMUstate(new state)", api->SetFMUstate(a, s2));
    show("fmi2SetFMUstate(B, A's state)", api->SetFMUstate(b, s2));
    show("fmi2SetFMUstate(NULL state)", api->SetFMUstate(a, NULL));
    if (HOST_CALL(GetFMUstate, b, &t)) return 3;
    memcpy(head, a, sizeof head); /* the first bytes of a live instance */
    api->FreeInstance(a);         /* with s2 */
    int reused = reuse(a, head, sizeof head);
    printf("reused: %s\n", reused ? "yes" : "no");
    show("fmi2DoStep(freed A)", api->DoStep(a, 0.0, 1.0, fmi2True));
    show("fmi2SetFMUstate(B, freed A's state)", api->SetFMUstate(b, s2));
    show("fmi2DoStep(NULL)", api->DoStep(NULL, 0.0, 1.0, fmi2True));
    show("fmi2SetFMUstate(B, own state)", api->SetFMUstate(b, t));
    api->FreeInstance(b); /* with t */
    CLOSE(api->lib);
    return 0;
}

/* Run `mode` (single, reload, state, handles); the exit code, -1 for an unknown mode. */
static int run_mode(const char *path, const char *mode, int steps, double h)
{
    Api api;
    if (load(&api, path)) return 1;
    if (strcmp(mode, "state") == 0) return run_state(&api, path, steps, h);
    if (strcmp(mode, "handles") == 0) return run_handles(&api);
    return run_single_or_reload(&api, path, mode, steps, h);
}

#endif
