/*
 * native_host.c -- a minimal portable FMI 2.0 co-simulation host (tests).
 *
 * The same file builds for Linux (cc, dlopen) and for Windows
 * (zig cc -target x86_64-windows-gnu, LoadLibrary; run under wine64), so the
 * win64 binary of a native FMU can be compared with the linux64 one.
 *
 * usage: native_host LIBRARY GUID [-m single|reload] [-n STEPS] [-H STEP]
 *                    [-s T:VR=VALUE]... [-o VR[,VR...]]
 *   -m single  one instance A: set up, STEPS steps, free (default)
 *      reload  A instantiated and initialised, the library unloaded and
 *              loaded again, B instantiated; both stepped through the
 *              reloaded library's functions
 *   -s T:VR=VALUE  set a variable before fmi2ExitInitializationMode (T = R, I, B)
 *   -o VR,...      Real outputs printed after every step
 * Output: "LOG <instance> <status> <category>: <message>",
 * "OUT <instance> <k> <t> <values...>" (%.17g), "unloaded: yes|no", "done".
 * Exit code: 0 done, 2 fmi2Instantiate returned NULL, 3 a call failed,
 * 1 usage or load error.
 */
#ifdef _WIN32
#include <windows.h>
typedef HMODULE Library;
#define OPEN(path) LoadLibraryA(path)
#define SYMBOL(lib, name) ((void *)GetProcAddress(lib, name))
#define CLOSE(lib) FreeLibrary(lib)
#else
#include <dlfcn.h>
typedef void *Library;
#define OPEN(path) dlopen(path, RTLD_NOW | RTLD_LOCAL)
#define SYMBOL(lib, name) dlsym(lib, name)
#define CLOSE(lib) dlclose(lib)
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

static char g_type[MAX_VARS];
static fmi2ValueReference g_vr[MAX_VARS];
static double g_value[MAX_VARS];
static int g_nset = 0;
static fmi2ValueReference g_out[MAX_VARS];
static size_t g_nout = 0;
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
        printf("cannot load %s\n", path);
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

static int failed(const char *what, fmi2Status status)
{
    if (status <= fmi2Warning) return 0;
    printf("status %s = %d\n", what, (int)status);
    return 1;
}

static fmi2Component start(const Api *api, const char *name)
{
    fmi2Component c = api->Instantiate(name, fmi2CoSimulation, g_guid, NULL, &g_callbacks,
                                       fmi2False, fmi2False);
    if (!c) {
        printf("fmi2Instantiate = NULL\n");
        return NULL;
    }
    if (failed("fmi2SetupExperiment", api->SetupExperiment(c, fmi2False, 0.0, 0.0, fmi2False, 0.0)) ||
        failed("fmi2EnterInitializationMode", api->EnterInitializationMode(c)))
        return NULL;
    for (int i = 0; i < g_nset; i++) {
        fmi2Status st;
        if (g_type[i] == 'R') {
            fmi2Real v = g_value[i];
            st = api->SetReal(c, &g_vr[i], 1, &v);
        } else if (g_type[i] == 'I') {
            fmi2Integer v = (fmi2Integer)g_value[i];
            st = api->SetInteger(c, &g_vr[i], 1, &v);
        } else {
            fmi2Boolean v = g_value[i] != 0.0;
            st = api->SetBoolean(c, &g_vr[i], 1, &v);
        }
        if (failed("fmi2Set*", st)) return NULL;
    }
    if (failed("fmi2ExitInitializationMode", api->ExitInitializationMode(c))) return NULL;
    return c;
}

static int step(const Api *api, fmi2Component c, const char *name, int k, double h)
{
    fmi2Real values[MAX_VARS];
    if (failed("fmi2DoStep", api->DoStep(c, (double)k * h, h, fmi2True))) return -1;
    if (g_nout && failed("fmi2GetReal", api->GetReal(c, g_out, g_nout, values))) return -1;
    printf("OUT %s %d %.17g", name, k + 1, (double)(k + 1) * h);
    for (size_t i = 0; i < g_nout; i++) printf(" %.17g", values[i]);
    printf("\n");
    return 0;
}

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

static int parse_setting(const char *arg)
{
    char type;
    unsigned vr;
    double value;
    if (g_nset >= MAX_VARS || sscanf(arg, "%c:%u=%lf", &type, &vr, &value) != 3) return -1;
    g_type[g_nset] = type;
    g_vr[g_nset] = vr;
    g_value[g_nset++] = value;
    return 0;
}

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

int main(int argc, char **argv)
{
    const char *mode = "single";
    int steps = 30;
    double h = 1.0;
    if (argc < 3) {
        fprintf(stderr, "usage: native_host LIBRARY GUID [-m single|reload] [-n STEPS] "
                        "[-H STEP] [-s T:VR=VALUE]... [-o VR,...]\n");
        return 1;
    }
    const char *library = argv[1];
    g_guid = argv[2];
    for (int i = 3; i + 1 < argc; i += 2) {
        const char *opt = argv[i], *arg = argv[i + 1];
        if (strcmp(opt, "-m") == 0) mode = arg;
        else if (strcmp(opt, "-n") == 0) steps = atoi(arg);
        else if (strcmp(opt, "-H") == 0) h = atof(arg);
        else if ((strcmp(opt, "-s") == 0 && parse_setting(arg)) ||
                 (strcmp(opt, "-o") == 0 && parse_outputs(arg))) {
            fprintf(stderr, "bad %s %s\n", opt, arg);
            return 1;
        }
    }
    Api api;
    if (load(&api, library)) return 1;
    fmi2Component a = start(&api, "A"), b = NULL;
    if (!a) return 2;
    if (strcmp(mode, "reload") == 0) {
        if (reload(&api, library)) return 1;
        if (!(b = start(&api, "B"))) return 2;
    }
    for (int k = 0; k < steps; k++)
        if (step(&api, a, "A", k, h) || (b && step(&api, b, "B", k, h))) return 3;
    api.FreeInstance(a);
    if (b) api.FreeInstance(b);
    CLOSE(api.lib);
    printf("done\n");
    fflush(stdout);
    return 0;
}
