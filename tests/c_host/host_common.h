/*
 * host_common.h -- what the two C test hosts share (fmi_host.c, native_host.c).
 *
 * Loading an FMU binary and its fmi2 functions (dlopen, or LoadLibrary on
 * Windows), a printf logger, the "-s T:VR=VALUE" settings and "-o VR,..."
 * outputs of the command line, initialisation with those settings, one
 * step with its outputs printed, and the unload/reload probe. Everything is
 * static: each host includes it once.
 *
 * Output lines: "LOG <instance> <status> <category>: <message>",
 * "OUT <instance> <k> <t> <values...>" (%.17g), "unloaded: yes|no",
 * "status <call> = <int>", "fmi2Instantiate = NULL".
 */
#ifndef HOST_COMMON_H
#define HOST_COMMON_H

#ifdef _WIN32
#include <windows.h>
typedef HMODULE Library;
#define OPEN(path) LoadLibraryA(path)
#define SYMBOL(lib, name) ((void *)GetProcAddress(lib, name))
#define CLOSE(lib) FreeLibrary(lib)
#define LOAD_ERROR() "LoadLibrary failed"
#else
#include <dlfcn.h>
typedef void *Library;
#define OPEN(path) dlopen(path, RTLD_NOW | RTLD_LOCAL)
#define SYMBOL(lib, name) dlsym(lib, name)
#define CLOSE(lib) dlclose(lib)
#define LOAD_ERROR() dlerror()
#endif

#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "fmi2Functions.h"

#define MAX_VARS 64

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
} Api;

typedef struct {
    char type; /* 'R', 'I' or 'B' */
    fmi2ValueReference vr;
    double value;
} Setting;

static Setting g_set[MAX_VARS];
static int g_nset = 0;
static fmi2ValueReference g_out[MAX_VARS];
static size_t g_nout = 0;
static const char *g_resources_uri = NULL;
static const char *g_guid = NULL;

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
    api->lib = OPEN(path);
    if (!api->lib) {
        printf("cannot load %s: %s\n", path, LOAD_ERROR());
        return -1;
    }
#define SYM(name)                                                        \
    if (!(*(void **)&api->name = SYMBOL(api->lib, "fmi2" #name))) {      \
        printf("missing fmi2" #name "\n");                               \
        return -1;                                                       \
    }
    SYM(Instantiate) SYM(FreeInstance) SYM(SetupExperiment) SYM(EnterInitializationMode)
    SYM(ExitInitializationMode) SYM(SetReal) SYM(SetInteger) SYM(SetBoolean) SYM(GetReal)
    SYM(DoStep)
#undef SYM
    return 0;
}

/* Unload, report whether the binary is really unmapped, load it again. */
static int reload(Api *api, const char *path)
{
    CLOSE(api->lib);
#ifdef _WIN32
    printf("unloaded: %s\n", GetModuleHandleA(path) ? "no" : "yes");
#else
    void *probe = dlopen(path, RTLD_NOW | RTLD_NOLOAD);
    printf("unloaded: %s\n", probe ? "no" : "yes");
    if (probe) dlclose(probe);
#endif
    return load(api, path);
}

/* -1 (and a "status" line) for a status above fmi2Warning, else 0. */
static int check(const char *what, fmi2Status st)
{
    if (st <= fmi2Warning) return 0;
    printf("status %s = %d\n", what, (int)st);
    fflush(stdout);
    return -1;
}

static fmi2Component instantiate(const Api *api, const char *name)
{
    fmi2Component c = api->Instantiate(name, fmi2CoSimulation, g_guid, g_resources_uri,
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

/* "-s T:VR=VALUE" with T = R, I or B. */
static int parse_setting(const char *arg)
{
    char type;
    unsigned vr;
    double value;
    if (g_nset >= MAX_VARS || sscanf(arg, "%c:%u=%lf", &type, &vr, &value) != 3 ||
        (type != 'R' && type != 'I' && type != 'B'))
        return -1;
    g_set[g_nset].type = type;
    g_set[g_nset].vr = (fmi2ValueReference)vr;
    g_set[g_nset++].value = value;
    return 0;
}

/* "-o VR,VR,...": the Real outputs printed after every step. */
static int parse_outputs(const char *arg)
{
    const char *p = arg;
    while (*p) {
        char *end;
        unsigned long vr = strtoul(p, &end, 10);
        if (end == p || g_nout >= MAX_VARS || (*end && *end != ',')) return -1;
        g_out[g_nout++] = (fmi2ValueReference)vr;
        p = *end ? end + 1 : end;
    }
    return 0;
}

#endif
