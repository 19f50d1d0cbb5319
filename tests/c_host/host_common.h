/*
 * host_common.h -- what the two FMI 2.0 C test hosts share (fmi_host.c, native_host.c),
 * beside what every host shares (host_args.h: the library, the command line).
 *
 * An FMU binary's fmi2 functions, a printf logger, initialisation with the
 * settings of -s, one step with the outputs of -o printed, the unload/reload,
 * and the modes both hosts run (run_mode):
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

/* Unload, report whether the binary is really unmapped, load it again. */
static int reload(Api *api, const char *path)
{
    close_and_probe(api->lib, path);
    return load(api, path);
}

/* -1 (and a "status" line) for a status above fmi2Warning, else 0. */
static int check(const char *what, fmi2Status st) { return host_check(what, (int)st); }

static fmi2Component instantiate(const Api *api, const char *name)
{
    fmi2Component c = api->Instantiate(name, fmi2CoSimulation, g_token, g_resources_uri,
                                       &g_callbacks, fmi2False, fmi2False);
    if (!c) printf("fmi2Instantiate = NULL\n");
    fflush(stdout);
    return c;
}

/* setupExperiment(t0 = 0), initialization mode with the settings of -s. */
static int initialise(const Api *api, fmi2Component c)
{
    if (check("fmi2SetupExperiment", api->SetupExperiment(c, fmi2False, 0.0, 0.0, fmi2False, 0.0)))
        return -1;
    if (check("fmi2EnterInitializationMode", api->EnterInitializationMode(c))) return -1;
    for (int i = 0; i < g_nset; i++) {
        const Setting *s = &g_set[i];
        fmi2Status st;
        if (s->type == 'R') {
            fmi2Real v = s->value;
            st = api->SetReal(c, &s->vr, 1, &v);
        } else if (s->type == 'I') {
            fmi2Integer v = (fmi2Integer)s->value;
            st = api->SetInteger(c, &s->vr, 1, &v);
        } else {
            fmi2Boolean v = s->value != 0.0;
            st = api->SetBoolean(c, &s->vr, 1, &v);
        }
        if (check("fmi2Set*", st)) return -1;
    }
    return check("fmi2ExitInitializationMode", api->ExitInitializationMode(c));
}

/* Instantiate and initialise; NULL (with the failing call printed) on failure. */
static fmi2Component start(const Api *api, const char *name)
{
    fmi2Component c = instantiate(api, name);
    return c && initialise(api, c) == 0 ? c : NULL;
}

/* Step k (t = k h, from the integer count) and print the outputs of -o. */
static int step_and_print(const Api *api, fmi2Component c, const char *name, int k, double h)
{
    fmi2Real values[MAX_VARS];
    if (check("fmi2DoStep", api->DoStep(c, (double)k * h, h, fmi2True))) return -1;
    if (g_nout && check("fmi2GetReal", api->GetReal(c, g_out, g_nout, values))) return -1;
    printf("OUT %s %d %.17g", name, k + 1, (double)(k + 1) * h);
    for (size_t i = 0; i < g_nout; i++) printf(" %.17g", values[i]);
    printf("\n");
    return 0;
}

/* Steps `from` to `to` of instance c, printed as instance `name`; 0 or 3. */
static int steps_and_print(const Api *api, fmi2Component c, const char *name, int from, int to,
                           double h)
{
    for (int k = from; k < to; k++)
        if (step_and_print(api, c, name, k, h)) return 3;
    return 0;
}

static int run_state(Api *api, const char *path, int steps, double h)
{
    int half = steps / 2;
    fmi2Component a = start(api, "A"), b;
    fmi2FMUstate s = NULL, more[3] = {NULL, NULL, NULL}, restored = NULL;
    size_t size = 0;
    if (!a) return 2;
    if (steps_and_print(api, a, "A", 0, half, h)) return 3;
    if (check("fmi2GetFMUstate", api->GetFMUstate(a, &s)) ||
        check("fmi2SerializedFMUstateSize", api->SerializedFMUstateSize(a, s, &size)))
        return 3;
    fmi2Byte *bytes = (fmi2Byte *)malloc(size ? size : 1);
    if (!bytes || check("fmi2SerializeFMUstate", api->SerializeFMUstate(a, s, bytes, size)))
        return 3;
    if (steps_and_print(api, a, "A", half, steps, h) || reload(api, path)) return 3;
    if (check("fmi2SetFMUstate", api->SetFMUstate(a, s)) ||
        steps_and_print(api, a, "R", half, steps, h))
        return 3;
    if (!(b = start(api, "B"))) return 2;
    if (check("fmi2DeSerializeFMUstate", api->DeSerializeFMUstate(b, bytes, size, &restored)) ||
        check("fmi2SetFMUstate", api->SetFMUstate(b, restored)) ||
        steps_and_print(api, b, "B", half, steps, h))
        return 3;
    free(bytes);
    for (int k = 0; k < 3; k++)
        if (check("fmi2GetFMUstate", api->GetFMUstate(a, &more[k]))) return 3;
    if (check("fmi2FreeFMUstate", api->FreeFMUstate(b, &restored))) return 3;
    api->FreeInstance(a); /* with its states s and more[]: nothing may leak */
    api->FreeInstance(b);
    fmi2Component c = start(api, "C"), d = start(api, "D");
    if (!c || !d) return 2;
    more[0] = more[1] = more[2] = NULL; /* freed with A: new states are asked for with NULL */
    for (int k = 0; k < 3; k++) /* three states, fmi2Terminate, fmi2FreeInstance */
        if (check("fmi2GetFMUstate", api->GetFMUstate(c, &more[k]))) return 3;
    if (check("fmi2Terminate", api->Terminate(c))) return 3;
    api->FreeInstance(c);
    more[0] = more[1] = NULL;
    if (check("fmi2GetFMUstate", api->GetFMUstate(d, &more[0])) || /* and across fmi2Reset */
        check("fmi2Reset", api->Reset(d)) ||
        check("fmi2GetFMUstate", api->GetFMUstate(d, &more[1])))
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

/* The host's own allocations until one lands on `where` (then it holds `bytes`);
 * every other one is freed.  1 if one did. */
static int reuse(const void *where, const unsigned char *bytes, size_t n)
{
    void *held[512];
    int count = 0, hit = 0;
    for (size_t size = 16; size <= 8192 && count < 512 && !hit; size += 16) {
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
    if (check("fmi2GetFMUstate", api->GetFMUstate(a, &s1))) return 3;
    copy = s1;
    if (check("fmi2FreeFMUstate", api->FreeFMUstate(a, &s1)) ||
        check("fmi2GetFMUstate", api->GetFMUstate(a, &s2)))
        return 3;
    show("new state is the freed handle", copy == s2 ? fmi2Error : fmi2OK);
    show("fmi2SetFMUstate(freed state)", api->SetFMUstate(a, copy));
    show("fmi2FreeFMUstate(freed state)", api->FreeFMUstate(a, &copy));
    show("fmi2SetFMUstate(new state)", api->SetFMUstate(a, s2));
    show("fmi2SetFMUstate(B, A's state)", api->SetFMUstate(b, s2));
    show("fmi2SetFMUstate(NULL state)", api->SetFMUstate(a, NULL));
    if (check("fmi2GetFMUstate", api->GetFMUstate(b, &t))) return 3;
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
    int two = strcmp(mode, "reload") == 0;
    if (!two && strcmp(mode, "single") != 0) return -1;
    fmi2Component a = start(&api, "A"), b = NULL;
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

#endif
