/*
 * fmi2_loader.c -- the FMU's binary (binaries/linux64/<modelIdentifier>.so).
 *
 * A small loader without any Python symbol: it exports every FMI 2.0
 * co-simulation function and forwards each call to the bridge
 * (fmi2_bridge.c, shipped beside it as binaries/linux64/IDOBFUZZY_BRIDGE_FILE),
 * which runs the pythonfmu slave.
 *
 * Why two libraries
 * -----------------
 * Hosts may dlclose the FMU binary between instances and dlopen it again
 * (ecos does, after the first instance) while earlier instances live on.
 * The bridge keeps its instance registry (and Python's objects) in static
 * memory, so it must never be unmapped: the loader dlopens it with
 * RTLD_NODELETE at the first fmi2Instantiate.  The loader itself holds no
 * state that matters: after a reload its function table is empty and is
 * filled again from the bridge that is still loaded (dlopen RTLD_NOLOAD),
 * so a handle created through the first copy works through the second.
 * The bridge's SONAME is its file name, which contains a hash of its build,
 * so the FMUs of one build share one bridge in a process (one registry, one
 * Python start-up lock) while different builds never mix.
 *
 * Python
 * ------
 * At fmi2Instantiate, if the process already has Python
 * (dlsym(RTLD_DEFAULT, "Py_IsInitialized"), e.g. FMPy, libcosimpy, ecospy),
 * its version must be IDOBFUZZY_PY_VERSION and no other libpython is
 * loaded.  Otherwise the loader reads the recorded runtime (the file named
 * by $IDOBFUZZY_PYTHON, else resources/python.cfg) and dlopens its
 * libpython with RTLD_GLOBAL | RTLD_NODELETE (Python can never be unloaded
 * safely), then the bridge, which starts Python from the same config.  Any
 * problem makes fmi2Instantiate return NULL with a log message saying what
 * is missing and how to set $IDOBFUZZY_PYTHON; nothing aborts.
 *
 * Calls with a component before any fmi2Instantiate in this process (the
 * bridge is not loaded, so the component cannot be valid) return fmi2Error;
 * no logger is known then.
 *
 * Build (components/fmu/native.py):
 *     cc -shared -fPIC -O2 -fvisibility=hidden -pthread -I<fmpy>/c-code
 *        -DIDOBFUZZY_BRIDGE_FILE='"idobfuzzy_bridge_<hash>.so"'
 *        -DIDOBFUZZY_PY_VERSION='"3.11"' fmi2_loader.c -o <modelIdentifier>.so
 */

#define _GNU_SOURCE
#include <dlfcn.h>
#include <limits.h>
#include <pthread.h>

#ifndef IDOBFUZZY_BRIDGE_FILE
#error "define IDOBFUZZY_BRIDGE_FILE (file name of the bridge library)"
#endif
#ifndef IDOBFUZZY_PY_VERSION
#error "define IDOBFUZZY_PY_VERSION (\"major.minor\" of the bridge's Python)"
#endif

#include "fmi2_common.h"

/* name, return type, parameter list, argument list */
#define FMI2_FUNCTIONS(X)                                                                     \
    X(SetDebugLogging, fmi2Status,                                                            \
      (fmi2Component c, fmi2Boolean on, size_t n, const fmi2String cat[]), (c, on, n, cat))   \
    X(SetupExperiment, fmi2Status,                                                            \
      (fmi2Component c, fmi2Boolean td, fmi2Real tol, fmi2Real t0, fmi2Boolean sd,            \
       fmi2Real t1), (c, td, tol, t0, sd, t1))                                                \
    X(EnterInitializationMode, fmi2Status, (fmi2Component c), (c))                            \
    X(ExitInitializationMode, fmi2Status, (fmi2Component c), (c))                             \
    X(Terminate, fmi2Status, (fmi2Component c), (c))                                          \
    X(Reset, fmi2Status, (fmi2Component c), (c))                                              \
    X(GetReal, fmi2Status,                                                                    \
      (fmi2Component c, const fmi2ValueReference vr[], size_t n, fmi2Real v[]), (c, vr, n, v)) \
    X(GetInteger, fmi2Status,                                                                 \
      (fmi2Component c, const fmi2ValueReference vr[], size_t n, fmi2Integer v[]),            \
      (c, vr, n, v))                                                                          \
    X(GetBoolean, fmi2Status,                                                                 \
      (fmi2Component c, const fmi2ValueReference vr[], size_t n, fmi2Boolean v[]),            \
      (c, vr, n, v))                                                                          \
    X(GetString, fmi2Status,                                                                  \
      (fmi2Component c, const fmi2ValueReference vr[], size_t n, fmi2String v[]),             \
      (c, vr, n, v))                                                                          \
    X(SetReal, fmi2Status,                                                                    \
      (fmi2Component c, const fmi2ValueReference vr[], size_t n, const fmi2Real v[]),         \
      (c, vr, n, v))                                                                          \
    X(SetInteger, fmi2Status,                                                                 \
      (fmi2Component c, const fmi2ValueReference vr[], size_t n, const fmi2Integer v[]),      \
      (c, vr, n, v))                                                                          \
    X(SetBoolean, fmi2Status,                                                                 \
      (fmi2Component c, const fmi2ValueReference vr[], size_t n, const fmi2Boolean v[]),      \
      (c, vr, n, v))                                                                          \
    X(SetString, fmi2Status,                                                                  \
      (fmi2Component c, const fmi2ValueReference vr[], size_t n, const fmi2String v[]),       \
      (c, vr, n, v))                                                                          \
    X(GetFMUstate, fmi2Status, (fmi2Component c, fmi2FMUstate *s), (c, s))                    \
    X(SetFMUstate, fmi2Status, (fmi2Component c, fmi2FMUstate s), (c, s))                     \
    X(FreeFMUstate, fmi2Status, (fmi2Component c, fmi2FMUstate *s), (c, s))                   \
    X(SerializedFMUstateSize, fmi2Status, (fmi2Component c, fmi2FMUstate s, size_t *n),       \
      (c, s, n))                                                                              \
    X(SerializeFMUstate, fmi2Status,                                                          \
      (fmi2Component c, fmi2FMUstate s, fmi2Byte b[], size_t n), (c, s, b, n))                \
    X(DeSerializeFMUstate, fmi2Status,                                                        \
      (fmi2Component c, const fmi2Byte b[], size_t n, fmi2FMUstate *s), (c, b, n, s))         \
    X(GetDirectionalDerivative, fmi2Status,                                                   \
      (fmi2Component c, const fmi2ValueReference u[], size_t nu,                              \
       const fmi2ValueReference k[], size_t nk, const fmi2Real dk[], fmi2Real du[]),          \
      (c, u, nu, k, nk, dk, du))                                                              \
    X(SetRealInputDerivatives, fmi2Status,                                                    \
      (fmi2Component c, const fmi2ValueReference vr[], size_t n, const fmi2Integer o[],       \
       const fmi2Real v[]), (c, vr, n, o, v))                                                 \
    X(GetRealOutputDerivatives, fmi2Status,                                                   \
      (fmi2Component c, const fmi2ValueReference vr[], size_t n, const fmi2Integer o[],       \
       fmi2Real v[]), (c, vr, n, o, v))                                                       \
    X(DoStep, fmi2Status, (fmi2Component c, fmi2Real t, fmi2Real h, fmi2Boolean no),          \
      (c, t, h, no))                                                                          \
    X(CancelStep, fmi2Status, (fmi2Component c), (c))                                         \
    X(GetStatus, fmi2Status, (fmi2Component c, const fmi2StatusKind k, fmi2Status *v),        \
      (c, k, v))                                                                              \
    X(GetRealStatus, fmi2Status, (fmi2Component c, const fmi2StatusKind k, fmi2Real *v),      \
      (c, k, v))                                                                              \
    X(GetIntegerStatus, fmi2Status, (fmi2Component c, const fmi2StatusKind k, fmi2Integer *v), \
      (c, k, v))                                                                              \
    X(GetBooleanStatus, fmi2Status, (fmi2Component c, const fmi2StatusKind k, fmi2Boolean *v), \
      (c, k, v))                                                                              \
    X(GetStringStatus, fmi2Status, (fmi2Component c, const fmi2StatusKind k, fmi2String *v),  \
      (c, k, v))

typedef unsigned long long WorkTYPE(fmi2Component c);

typedef struct {
    fmi2InstantiateTYPE *Instantiate;
    fmi2FreeInstanceTYPE *FreeInstance;
    WorkTYPE *Work;
#define MEMBER(name, ret, params, args) fmi2##name##TYPE *name;
    FMI2_FUNCTIONS(MEMBER)
#undef MEMBER
} Table;

/* Filled once per load of this library; the bridge it points to is never
 * unloaded (RTLD_NODELETE), so the table never dangles. */
static pthread_mutex_t g_lock = PTHREAD_MUTEX_INITIALIZER;
static Table g_storage;
static const Table *g_table = NULL;

/* Directory of this library ("" if unknown). */
static void own_dir(char *out, size_t len)
{
    Dl_info info;
    out[0] = '\0';
    /* the address of a static object: never interposed by another FMU */
    if (!dladdr((const void *)&g_lock, &info) || !info.dli_fname) return;
    char real[PATH_MAX];
    const char *name = realpath(info.dli_fname, real) ? real : info.dli_fname;
    const char *slash = strrchr(name, '/');
    if (!slash) return;
    size_t n = (size_t)(slash - name);
    if (n + 1 > len) return;
    memcpy(out, name, n);
    out[n] = '\0';
}

/* Fill g_storage from a loaded bridge; 0 on success. */
static int resolve(void *handle, char *err, size_t errlen)
{
    Table t;
    memset(&t, 0, sizeof t);
#define GET(name)                                                                  \
    if (!(*(void **)&t.name = dlsym(handle, "fmi2" #name))) {                      \
        snprintf(err, errlen, "the bridge " IDOBFUZZY_BRIDGE_FILE " lacks fmi2" #name); \
        return -1;                                                                 \
    }
    GET(Instantiate)
    GET(FreeInstance)
    *(void **)&t.Work = dlsym(handle, "idobfuzzy_work");
    if (!t.Work) {
        snprintf(err, errlen, "the bridge " IDOBFUZZY_BRIDGE_FILE " lacks idobfuzzy_work");
        return -1;
    }
#define GET_X(name, ret, params, args) GET(name)
    FMI2_FUNCTIONS(GET_X)
#undef GET_X
#undef GET
    g_storage = t;
    __atomic_store_n(&g_table, &g_storage, __ATOMIC_RELEASE);
    return 0;
}

/* Find the bridge if it is already loaded (by another FMU of this build or
 * by this file before a reload), or, if `load`, load it (from this
 * library's directory, else from <resdir>/../binaries/linux64).  Lock held.
 * 0 on success. */
static int attach(int load, const char *resdir, char *err, size_t errlen)
{
    if (g_table) return 0;
    const int keep = RTLD_NOW | RTLD_NODELETE;
    void *h = dlopen(IDOBFUZZY_BRIDGE_FILE, keep | RTLD_NOLOAD); /* by SONAME */
    char dir[PATH_MAX], path[PATH_MAX + 64];
    own_dir(dir, sizeof dir);
    if (!h && dir[0]) {
        snprintf(path, sizeof path, "%s/%s", dir, IDOBFUZZY_BRIDGE_FILE);
        h = dlopen(path, keep | RTLD_NOLOAD);
        if (!h && load) h = dlopen(path, keep | RTLD_LOCAL);
    }
    if (!h && load && resdir) { /* not beside this library: the FMU's layout */
        snprintf(path, sizeof path, "%s/../binaries/linux64/%s", resdir, IDOBFUZZY_BRIDGE_FILE);
        h = dlopen(path, keep | RTLD_LOCAL);
    }
    if (!h) {
        const char *why = dlerror();
        snprintf(err, errlen, "cannot load the bridge %s%s%s: %s", dir[0] ? dir : "",
                 dir[0] ? "/" : "", IDOBFUZZY_BRIDGE_FILE, why ? why : "not found");
        return -1;
    }
    return resolve(h, err, errlen);
}

static const Table *table(void)
{
    const Table *t = __atomic_load_n(&g_table, __ATOMIC_ACQUIRE);
    if (t) return t;
    char err[512];
    pthread_mutex_lock(&g_lock);
    (void)attach(0, NULL, err, sizeof err); /* only finds an already loaded bridge */
    pthread_mutex_unlock(&g_lock);
    return __atomic_load_n(&g_table, __ATOMIC_ACQUIRE);
}

typedef const char *(*VersionFn)(void);

/* Make Python available: the host's, or the recorded libpython.  Lock held.
 * 0 on success, else -1 with the message in err. */
static int ensure_libpython(const char *resdir, char *err, size_t errlen)
{
    if (dlsym(RTLD_DEFAULT, "Py_IsInitialized")) { /* a Python host */
        VersionFn version = (VersionFn)dlsym(RTLD_DEFAULT, "Py_GetVersion");
        const char *v = version ? version() : NULL;
        if (!cm_version_matches(v, IDOBFUZZY_PY_VERSION)) {
            snprintf(err, errlen, "this process already runs Python %.*s, but this FMU was "
                     "built for Python " IDOBFUZZY_PY_VERSION " (a second Python cannot be "
                     "loaded into it); run it from a Python " IDOBFUZZY_PY_VERSION " host",
                     v ? cm_version_len(v) : 9, v ? v : "(unknown)");
            return -1;
        }
        return 0;
    }
    char why[1024];
    CmRuntime cfg;
    if (cm_runtime_load(resdir, &cfg, why, sizeof why) != 0) {
        snprintf(err, errlen, "%s. " CM_HINT, why);
        return -1;
    }
    struct stat st;
    int missing = stat(cfg.libpython, &st) != 0;
    if (missing || !S_ISREG(st.st_mode)) {
        snprintf(err, errlen, "libpython %s (recorded in %s%s) is missing: %s. " CM_HINT,
                 cfg.libpython, cfg.source, cfg.from_env ? ", named by " CM_ENV_VAR : "",
                 missing ? strerror(errno) : "not a regular file");
        cm_runtime_free(&cfg);
        return -1;
    }
    void *py = dlopen(cfg.libpython, RTLD_NOW | RTLD_GLOBAL | RTLD_NODELETE);
    if (!py) {
        const char *e = dlerror();
        snprintf(err, errlen, "cannot load libpython %s (recorded in %s): %s. " CM_HINT,
                 cfg.libpython, cfg.source, e ? e : "unknown error");
        cm_runtime_free(&cfg);
        return -1;
    }
    VersionFn version = (VersionFn)dlsym(py, "Py_GetVersion");
    const char *v = version ? version() : NULL;
    if (!cm_version_matches(v, IDOBFUZZY_PY_VERSION)) {
        snprintf(err, errlen, "libpython %s (recorded in %s) is Python %.*s, not "
                 IDOBFUZZY_PY_VERSION ". " CM_HINT, cfg.libpython, cfg.source,
                 v ? cm_version_len(v) : 9, v ? v : "(unknown)");
        cm_runtime_free(&cfg);
        return -1;
    }
    cm_runtime_free(&cfg);
    return 0;
}

FMI2_Export fmi2Component fmi2Instantiate(fmi2String instanceName, fmi2Type fmuType,
                                          fmi2String fmuGUID, fmi2String fmuResourceLocation,
                                          const fmi2CallbackFunctions *functions,
                                          fmi2Boolean visible, fmi2Boolean loggingOn)
{
    const Table *t = __atomic_load_n(&g_table, __ATOMIC_ACQUIRE);
    if (!t) {
        char err[2048];
        char *resdir = fmuResourceLocation && *fmuResourceLocation
                           ? cm_uri_to_path(fmuResourceLocation) : NULL;
        pthread_mutex_lock(&g_lock);
        int rc = ensure_libpython(resdir, err, sizeof err);
        if (rc == 0) rc = attach(1, resdir, err, sizeof err);
        pthread_mutex_unlock(&g_lock);
        free(resdir);
        if (rc != 0) {
            if (functions)
                cm_logf(functions->logger, functions->componentEnvironment,
                        instanceName ? instanceName : "", fmi2Error,
                        "fmi2Instantiate: %s", err);
            return NULL;
        }
        t = __atomic_load_n(&g_table, __ATOMIC_ACQUIRE);
    }
    return t->Instantiate(instanceName, fmuType, fmuGUID, fmuResourceLocation, functions,
                          visible, loggingOn);
}

FMI2_Export void fmi2FreeInstance(fmi2Component c)
{
    const Table *t = table();
    if (t) t->FreeInstance(c);
}

/* Not FMI: the work units of the instance (the bridge's idobfuzzy_work), for tests. */
FMI2_Export unsigned long long idobfuzzy_work(fmi2Component c)
{
    const Table *t = table();
    return t ? t->Work(c) : 0;
}

FMI2_Export const char *fmi2GetTypesPlatform(void) { return fmi2TypesPlatform; }

FMI2_Export const char *fmi2GetVersion(void) { return fmi2Version; }

#define FORWARD(name, ret, params, args)                                        \
    FMI2_Export ret fmi2##name params                                          \
    {                                                                           \
        const Table *tab_ = table();                                            \
        return tab_ ? tab_->name args : fmi2Error;                              \
    }
FMI2_FUNCTIONS(FORWARD)
#undef FORWARD
