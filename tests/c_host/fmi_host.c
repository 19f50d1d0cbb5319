/*
 * fmi_host.c -- a minimal FMI 2.0 co-simulation host written in C (tests).
 *
 * No Python in this process: it dlopens an extracted FMU's linux64 binary,
 * logs with printf, and drives it.
 *
 * usage: fmi_host LIBRARY UNZIPDIR GUID [-m MODE] [-n STEPS] [-H STEP]
 *                 [-s T:VR=VALUE]... [-o VR[,VR...]]
 *   -m single  one instance A: set up, STEPS steps, free      (default)
 *      reload  instance A instantiated and initialised, the library
 *              dlclosed and dlopened again, instance B instantiated, both
 *              stepped interleaved through the reloaded library's functions
 *      stale   instances A and B; A freed, the library reloaded, then calls
 *              with A (freed), an unknown handle and NULL; B freed
 *   -s T:VR=VALUE  set a variable in initialization mode, T = R, I or B
 *   -o VR,...      Real outputs printed after every step
 * Output lines: "LOG <instance> <status> <category>: <message>",
 * "OUT <instance> <k> <t> <values...>" (%.17g), "unloaded: yes|no",
 * "status <call> = <int>", "fmi2Instantiate = NULL", "done".
 * Exit code: 0 done, 2 fmi2Instantiate returned NULL, 3 a call failed,
 * 1 usage or dlopen error.
 */

#define _GNU_SOURCE
#include <dlfcn.h>
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <unistd.h>

#include "fmi2Functions.h"

#define MAX_VARS 64

typedef struct {
    void *lib;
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
    char type;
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
    (void)env;
    char text[4096];
    va_list ap;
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
    api->lib = dlopen(path, RTLD_NOW | RTLD_LOCAL);
    if (!api->lib) {
        printf("dlopen failed: %s\n", dlerror());
        return -1;
    }
#define SYM(name)                                                               \
    if (!(*(void **)&api->name = dlsym(api->lib, "fmi2" #name))) {              \
        printf("missing fmi2" #name "\n");                                      \
        return -1;                                                              \
    }
    SYM(Instantiate) SYM(FreeInstance) SYM(SetupExperiment) SYM(EnterInitializationMode)
    SYM(ExitInitializationMode) SYM(SetReal) SYM(SetInteger) SYM(SetBoolean) SYM(GetReal)
    SYM(DoStep)
#undef SYM
    return 0;
}

static int check(const char *what, fmi2Status st)
{
    if (st > fmi2Warning) {
        printf("status %s = %d\n", what, (int)st);
        fflush(stdout);
        return -1;
    }
    return 0;
}

static fmi2Component instantiate(const Api *api, const char *name)
{
    fmi2Component c = api->Instantiate(name, fmi2CoSimulation, g_guid, g_resources_uri,
                                       &g_callbacks, fmi2False, fmi2False);
    if (!c) printf("fmi2Instantiate = NULL\n");
    else printf("instantiate %s: ok\n", name);
    fflush(stdout);
    return c;
}

/* setupExperiment(t0 = 0), initialization mode with the settings. */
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

static int step_and_print(const Api *api, fmi2Component c, const char *name, int k, double h)
{
    double t = (double)k * h;
    if (check("fmi2DoStep", api->DoStep(c, t, h, fmi2True))) return -1;
    fmi2Real values[MAX_VARS];
    if (g_nout && check("fmi2GetReal", api->GetReal(c, g_out, g_nout, values))) return -1;
    printf("OUT %s %d %.17g", name, k + 1, (double)(k + 1) * h);
    for (size_t i = 0; i < g_nout; i++) printf(" %.17g", values[i]);
    printf("\n");
    return 0;
}

static int parse_setting(const char *arg)
{
    char type;
    unsigned vr;
    double value;
    if (g_nset >= MAX_VARS || sscanf(arg, "%c:%u=%lf", &type, &vr, &value) != 3 ||
        (type != 'R' && type != 'I' && type != 'B'))
        return -1;
    g_set[g_nset++] = (Setting){type, (fmi2ValueReference)vr, value};
    return 0;
}

static int parse_outputs(const char *arg)
{
    const char *p = arg;
    while (*p) {
        char *end;
        unsigned long vr = strtoul(p, &end, 10);
        if (end == p || g_nout >= MAX_VARS) return -1;
        g_out[g_nout++] = (fmi2ValueReference)vr;
        p = *end == ',' ? end + 1 : end;
        if (*end && *end != ',') return -1;
    }
    return 0;
}

static int run_single(const char *path, int steps, double h)
{
    Api api;
    if (load(&api, path)) return 1;
    fmi2Component a = instantiate(&api, "A");
    if (!a) return 2;
    if (initialise(&api, a)) return 3;
    for (int k = 0; k < steps; k++)
        if (step_and_print(&api, a, "A", k, h)) return 3;
    api.FreeInstance(a);
    dlclose(api.lib);
    return 0;
}

/* dlclose, report whether the library is really unmapped, dlopen again. */
static int reload(Api *api, const char *path)
{
    dlclose(api->lib);
    void *probe = dlopen(path, RTLD_NOW | RTLD_NOLOAD);
    printf("unloaded: %s\n", probe ? "no" : "yes");
    if (probe) dlclose(probe);
    return load(api, path);
}

static int run_reload(const char *path, int steps, double h)
{
    Api api;
    if (load(&api, path)) return 1;
    fmi2Component a = instantiate(&api, "A");
    if (!a) return 2;
    if (initialise(&api, a)) return 3;
    if (reload(&api, path)) return 1;
    fmi2Component b = instantiate(&api, "B");
    if (!b) return 2;
    if (initialise(&api, b)) return 3;
    for (int k = 0; k < steps; k++) {
        if (step_and_print(&api, a, "A", k, h)) return 3;
        if (step_and_print(&api, b, "B", k, h)) return 3;
    }
    api.FreeInstance(a);
    api.FreeInstance(b);
    dlclose(api.lib);
    return 0;
}

static int run_stale(const char *path, double h)
{
    Api api;
    if (load(&api, path)) return 1;
    int dummy;
    /* before any instance: refused, no logger known */
    printf("status fmi2DoStep(unknown, no instance yet) = %d\n",
           (int)api.DoStep((fmi2Component)&dummy, 0.0, h, fmi2True));
    fmi2Component a = instantiate(&api, "A");
    fmi2Component b = instantiate(&api, "B");
    if (!a || !b) return 2;
    if (initialise(&api, a) || initialise(&api, b)) return 3;
    api.FreeInstance(a);
    if (reload(&api, path)) return 1;
    printf("status fmi2DoStep(freed A) = %d\n", (int)api.DoStep(a, 0.0, h, fmi2True));
    printf("status fmi2DoStep(unknown) = %d\n",
           (int)api.DoStep((fmi2Component)&dummy, 0.0, h, fmi2True));
    printf("status fmi2DoStep(NULL) = %d\n", (int)api.DoStep(NULL, 0.0, h, fmi2True));
    api.FreeInstance(a); /* double free: logged, harmless */
    printf("status fmi2DoStep(B) = %d\n", (int)api.DoStep(b, 0.0, h, fmi2True));
    api.FreeInstance(b);
    dlclose(api.lib);
    return 0;
}

int main(int argc, char **argv)
{
    const char *mode = "single";
    int steps = 30;
    double h = 1.0;
    int opt;
    while ((opt = getopt(argc, argv, "m:n:H:s:o:")) != -1) {
        switch (opt) {
        case 'm': mode = optarg; break;
        case 'n': steps = atoi(optarg); break;
        case 'H': h = atof(optarg); break;
        case 's':
            if (parse_setting(optarg)) {
                fprintf(stderr, "bad -s %s\n", optarg);
                return 1;
            }
            break;
        case 'o':
            if (parse_outputs(optarg)) {
                fprintf(stderr, "bad -o %s\n", optarg);
                return 1;
            }
            break;
        default: return 1;
        }
    }
    if (argc - optind != 3 || steps < 0 || steps > 100000 || !(h > 0.0)) {
        fprintf(stderr, "usage: fmi_host LIBRARY UNZIPDIR GUID [-m single|reload|stale] "
                        "[-n STEPS] [-H STEP] [-s T:VR=VALUE]... [-o VR,...]\n");
        return 1;
    }
    const char *library = argv[optind], *unzipdir = argv[optind + 1];
    g_guid = argv[optind + 2];
    static char uri[8192]; /* file:// URI, percent-encoded */
    size_t n = (size_t)snprintf(uri, sizeof uri, "file://");
    for (const char *p = unzipdir; *p && n + 16 < sizeof uri; p++) {
        unsigned char ch = (unsigned char)*p;
        if (strchr("/-._~", ch) || (ch >= '0' && ch <= '9') || ((ch | 32) >= 'a' && (ch | 32) <= 'z'))
            uri[n++] = (char)ch;
        else
            n += (size_t)snprintf(uri + n, sizeof uri - n, "%%%02X", ch);
    }
    snprintf(uri + n, sizeof uri - n, "/resources");
    g_resources_uri = uri;

    int rc;
    if (strcmp(mode, "single") == 0) rc = run_single(library, steps, h);
    else if (strcmp(mode, "reload") == 0) rc = run_reload(library, steps, h);
    else if (strcmp(mode, "stale") == 0) rc = run_stale(library, h);
    else {
        fprintf(stderr, "unknown mode %s\n", mode);
        return 1;
    }
    if (rc == 0) printf("done\n");
    fflush(stdout);
    return rc;
}
