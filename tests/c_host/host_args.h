/*
 * host_args.h -- what every C test host shares, whatever its FMI version
 * (host_common.h for the FMI 2.0 hosts fmi_host.c and native_host.c, and
 * fmi3_host.c): loading a library (dlopen, or LoadLibrary on Windows) and the
 * unload probe, the "-s T:VR=VALUE" settings and "-o VR,..." outputs of the
 * command line, and the command line of the portable hosts (host_main).
 * Value references are kept as unsigned int, which is fmi2ValueReference and
 * fmi3ValueReference (uint32_t) on every platform the hosts build for.
 * Everything is static: each host includes it once.
 */
#ifndef HOST_ARGS_H
#define HOST_ARGS_H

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

#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#define MAX_VARS 64

/* Bind api->name to the library's "<prefix><name>", or print "missing ..." and return -1
 * from the calling load function. */
#define LOAD_SYMBOL(api, prefix, name)                                   \
    if (!(*(void **)&(api)->name = SYMBOL((api)->lib, prefix #name))) {  \
        printf("missing " prefix #name "\n");                            \
        return -1;                                                       \
    }

typedef struct {
    char type; /* 'R', 'I' or 'B' */
    unsigned int vr;
    double value;
} Setting;

static Setting g_set[MAX_VARS];
static int g_nset = 0;
static unsigned int g_out[MAX_VARS];
static size_t g_nout = 0;
/* the GUID (FMI 2.0) or instantiationToken (FMI 3.0) of the command line */
static const char *g_token = NULL;

/* Open the library `path` into *lib; -1 with a "cannot load" line if it fails. */
static int open_library(Library *lib, const char *path)
{
    *lib = OPEN(path);
    if (*lib) return 0;
    printf("cannot load %s: %s\n", path, LOAD_ERROR());
    return -1;
}

/* Close `lib` and print whether the binary `path` is really unmapped. */
static void close_and_probe(Library lib, const char *path)
{
    CLOSE(lib);
#ifdef _WIN32
    printf("unloaded: %s\n", GetModuleHandleA(path) ? "no" : "yes");
#else
    void *probe = dlopen(path, RTLD_NOW | RTLD_NOLOAD);
    printf("unloaded: %s\n", probe ? "no" : "yes");
    if (probe) dlclose(probe);
#endif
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
    g_set[g_nset].vr = vr;
    g_set[g_nset++].value = value;
    return 0;
}

/* "-o VR,VR,...": the Real (Float64) outputs printed after every step. */
static int parse_outputs(const char *arg)
{
    const char *p = arg;
    while (*p) {
        char *end;
        unsigned long vr = strtoul(p, &end, 10);
        if (end == p || g_nout >= MAX_VARS || (*end && *end != ',')) return -1;
        g_out[g_nout++] = (unsigned int)vr;
        p = *end ? end + 1 : end;
    }
    return 0;
}

/* -1 (and a "status <what> = <status>" line) for a status above Warning (1 in FMI 2.0 and
 * 3.0 alike), else 0. */
static int host_check(const char *what, int status)
{
    if (status <= 1) return 0;
    printf("status %s = %d\n", what, status);
    fflush(stdout);
    return -1;
}

#define HOST_STR_(x) #x
#define HOST_STR(x) HOST_STR_(x)
/* api->F(...) checked by host_check under its FMI name, HOST_PREFIX F (the includer's
 * HOST_PREFIX is "fmi2" or "fmi3") */
#define HOST_CALL(F, ...) host_check(HOST_PREFIX HOST_STR(F), (int)api->F(__VA_ARGS__))

/* The exit code of a run that returned rc: "done" after 0, 1 with "unknown mode" for a
 * negative rc (no such mode), else rc. */
static int host_exit(int rc, const char *mode)
{
    if (rc < 0) {
        fprintf(stderr, "unknown mode %s\n", mode);
        return 1;
    }
    if (rc == 0) printf("done\n");
    fflush(stdout);
    return rc;
}

typedef int RunMode(const char *library, const char *mode, int steps, double h);

/* "HOST LIBRARY TOKEN [-m MODE] [-n STEPS] [-H STEP] [-s T:VR=VALUE]... [-o VR,...]":
 * run(library, mode, steps, h); prints "done" when it returns 0.  Exit code: run's,
 * or 1 for a usage error or an unknown mode (run returns a negative number).  Inline: a
 * host with a command line of its own (fmi_host.c) leaves it unused. */
static inline int host_main(int argc, char **argv, const char *usage, RunMode *run)
{
    const char *mode = "single";
    int steps = 30;
    double h = 1.0;
    if (argc < 3) {
        fprintf(stderr, "usage: %s\n", usage);
        return 1;
    }
    g_token = argv[2];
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
    return host_exit(run(argv[1], mode, steps, h), mode);
}

#endif
