/*
 * fmi2_bridge.c -- FMI 2.0 co-simulation bridge to pythonfmu slaves.
 *
 * Drop-in replacement for pythonfmu's libpythonfmu-export.so.  It imports
 * the module named in resources/slavemodule.txt, instantiates the class named
 * in resources/slaveclass.txt (a pythonfmu.Fmi2Slave subclass) and forwards
 * every FMI call to the corresponding Python method.  The FMU's binary
 * (binaries/linux64/<modelIdentifier>.so) is the loader (fmi2_loader.c),
 * which dlopens this library with RTLD_NODELETE and forwards to it; this
 * library also works on its own as an FMU binary in a Python host.
 *
 * Differences from pythonfmu's own binary:
 *   - a Python exception never becomes fmi2Fatal and never destroys the
 *     instance: the call returns the exception's integer attribute
 *     `fmi2_status` if it has one (2 = fmi2Discard, 3 = fmi2Error, ...),
 *     otherwise fmi2Error, and str(exception) is sent to the FMI logger;
 *   - a KeyboardInterrupt / SystemExit (a BaseException that is not an
 *     Exception) raised by the slave makes the call return fmi2Error with a
 *     log line saying it was interrupted, and in a Python host the same
 *     exception is raised again in the host's main thread
 *     (Py_AddPendingCall), right after the FMI call returns;
 *   - the instance stays usable after an error, fmi2FreeInstance is always
 *     safe; a NULL, unknown or freed component gets fmi2Error and a log
 *     message: a freed one through the logger it was created with (a
 *     bounded record of the last FREED_RECORDS freed handles, copies only,
 *     no freed memory is read), an unknown one through the logger of the
 *     latest live instance;
 *   - fmi2Instantiate refuses a GUID other than resources/guid.txt (written
 *     by components/fmu/native.py from modelDescription.xml).
 *
 * The instance registry is in this library's static memory; the loader
 * keeps the library mapped (RTLD_NODELETE) so instances survive a
 * dlclose/dlopen of the FMU binary between them (ecos does that).
 *
 * Python runtime
 * --------------
 * The library is NOT linked against libpython: the Python C-API symbols are
 * resolved from the process, where a Python host has them or the loader has
 * put the recorded libpython (RTLD_GLOBAL).  If Python already runs, its
 * Py_GetVersion() must be the version this file was compiled for.  If it
 * does not run yet, fmi2Instantiate starts it with Py_InitializeFromConfig
 * from the runtime config (the file named by $IDOBFUZZY_PYTHON, else
 * resources/python.cfg): an isolated config (no PYTHON* variables, no
 * signal handlers, no site), the recorded home and module search path.
 * Then it releases the GIL; Python is never finalised.  numpy and
 * pythonfmu must import, else fmi2Instantiate returns NULL with a log
 * message saying what is missing and how to set $IDOBFUZZY_PYTHON.
 * Every entry point takes the GIL with PyGILState_Ensure/Release, so the
 * FMU may be called from any thread (one thread per instance at a time, as
 * FMI requires).
 *
 * Build (see components/fmu/native.py):
 *     cc -shared -fPIC -O2 -fvisibility=hidden -pthread -I<python include>
 *        -I<fmpy>/c-code -Wl,-soname,idobfuzzy_bridge_<hash>.so fmi2_bridge.c
 *        -o idobfuzzy_bridge_<hash>.so
 * Only the fmi2* functions are exported (FMI2_Export = default visibility,
 * everything else is static / hidden).
 */

#define PY_SSIZE_T_CLEAN
#include <Python.h>

#include <limits.h>
#include <pthread.h>
#include <signal.h>
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

/* the Python this file is compiled for, "major.minor" */
#undef IDOBFUZZY_PY_VERSION
#define IDOBFUZZY_STR2(x) #x
#define IDOBFUZZY_STR(x) IDOBFUZZY_STR2(x)
#define IDOBFUZZY_PY_VERSION IDOBFUZZY_STR(PY_MAJOR_VERSION) "." IDOBFUZZY_STR(PY_MINOR_VERSION)

#include "fmi2_common.h"
#include "fmi2Functions.h"

/* ------------------------------------------------------------------------ */
/* Global state                                                             */
/* ------------------------------------------------------------------------ */

static pthread_mutex_t g_init_lock = PTHREAD_MUTEX_INITIALIZER;
static int g_py_initialized = 0; /* Python is initialised */
static int g_py_ready = 0;       /* ... and the names below are interned */
static int g_embedded = 0;       /* ... by a bridge: the host is not Python */
static char *g_init_error = NULL; /* why starting Python failed (final) */

/* Interned names (created once, under the GIL, never released). */
static struct {
    PyObject *setup_experiment, *enter_initialization_mode,
        *exit_initialization_mode, *terminate, *do_step, *get_real,
        *get_integer, *get_boolean, *get_string, *set_real, *set_integer,
        *set_boolean, *set_string, *get_fmu_state, *set_fmu_state,
        *fmu_state_to_bytes, *fmu_state_from_bytes, *log_queue, *status,
        *category, *msg, *fmi2_status, *instance_name, *resources, *visible,
        *logging_on, *current_time, *empty_tuple;
} S;

typedef struct Bridge Bridge;

/* An fmi2FMUstate: a Python object from _get_fmu_state plus a cache of its
 * serialisation (filled by SerializedFMUstateSize, consumed by
 * SerializeFMUstate).  All live states are kept in a registry so invalid or
 * already freed pointers are detected instead of dereferenced. */
typedef struct State {
    struct State *prev, *next;
    Bridge *owner;
    PyObject *obj;
    PyObject *ser; /* bytes or NULL */
} State;

/* The value-reference tuples of the last calls: a master asks for the same
 * references every step, so their tuple is built once and reused. */
#define VR_CACHE 8
typedef struct {
    size_t n;
    fmi2ValueReference *vr; /* copy of the array, NULL if the slot is free */
    PyObject *tuple;
} VrEntry;

struct Bridge {
    Bridge *next;         /* registry of live instances */
    PyObject *cls;        /* slave class */
    PyObject *kwargs;     /* constructor kwargs (reused by fmi2Reset) */
    PyObject *inst;       /* slave instance */
    PyObject *queue;      /* the instance's log_queue list (or NULL) */
    PyObject *interrupt;  /* KeyboardInterrupt/SystemExit to raise again */
    VrEntry vrs[VR_CACHE];
    int vr_next;          /* slot replaced next */
    PyObject *strings;    /* tuple keeping fmi2GetString results alive */
    PyObject *categories; /* set of enabled categories, NULL = all */
    fmi2CallbackLogger logger;
    fmi2ComponentEnvironment env;
    char *name;
    int logging_on;
    int last_step_discarded;
    double last_time;
};

/* A freed handle, remembered (by value) to log calls that still use it. */
#define FREED_RECORDS 64
typedef struct {
    void *handle;
    fmi2CallbackLogger logger;
    fmi2ComponentEnvironment env;
    char name[64];
} Freed;

/* All registries are protected by the GIL. */
static Bridge *g_instances = NULL;
static State *g_states = NULL;
static Freed g_freed[FREED_RECORDS];
static int g_freed_next = 0;
static PyObject *g_pending_interrupt = NULL; /* scheduled with Py_AddPendingCall */

/* ------------------------------------------------------------------------ */
/* Small helpers                                                            */
/* ------------------------------------------------------------------------ */

#define str_dup cm_strdup
#define fmt_alloc cm_fmt
#define category_for cm_category
#define emit_raw cm_log

static void emit(Bridge *b, fmi2Status status, const char *category, const char *msg)
{
    emit_raw(b->logger, b->env, b->name, status, category, msg);
}

static void emitf(Bridge *b, fmi2Status status, const char *fmt, ...)
    __attribute__((format(printf, 3, 4)));
static void emitf(Bridge *b, fmi2Status status, const char *fmt, ...)
{
    va_list ap;
    char small[512];
    va_start(ap, fmt);
    vsnprintf(small, sizeof small, fmt, ap);
    va_end(ap);
    emit(b, status, NULL, small);
}

/* ------------------------------------------------------------------------ */
/* Python initialisation                                                    */
/* ------------------------------------------------------------------------ */

static int intern_names(void)
{
#define I(field, text)                                                          \
    if (!(S.field = PyUnicode_InternFromString(text))) return -1;
    I(setup_experiment, "setup_experiment")
    I(enter_initialization_mode, "enter_initialization_mode")
    I(exit_initialization_mode, "exit_initialization_mode")
    I(terminate, "terminate")
    I(do_step, "do_step")
    I(get_real, "get_real")
    I(get_integer, "get_integer")
    I(get_boolean, "get_boolean")
    I(get_string, "get_string")
    I(set_real, "set_real")
    I(set_integer, "set_integer")
    I(set_boolean, "set_boolean")
    I(set_string, "set_string")
    I(get_fmu_state, "_get_fmu_state")
    I(set_fmu_state, "_set_fmu_state")
    I(fmu_state_to_bytes, "_fmu_state_to_bytes")
    I(fmu_state_from_bytes, "_fmu_state_from_bytes")
    I(log_queue, "log_queue")
    I(status, "status")
    I(category, "category")
    I(msg, "msg")
    I(fmi2_status, "fmi2_status")
    I(instance_name, "instance_name")
    I(resources, "resources")
    I(visible, "visible")
    I(logging_on, "logging_on")
    I(current_time, "current_time")
#undef I
    if (!(S.empty_tuple = PyTuple_New(0))) return -1;
    return 0;
}

/* Does <dir>/<rel> exist? */
static int exists_in(const char *dir, const char *rel)
{
    struct stat st;
    char *p = cm_fmt("%s/%s", dir, rel);
    int r = p && stat(p, &st) == 0;
    free(p);
    return r;
}

/* Start Python from the runtime config (Python is not running yet; init
 * lock held).  Returns NULL on success, else a malloc'ed message.  A failure
 * of Py_InitializeFromConfig itself is final (g_init_error): a half-started
 * interpreter cannot be started again. */
static char *start_python(const char *resdir)
{
    char why[1024];
    CmRuntime cfg;
    if (cm_runtime_load(resdir, &cfg, why, sizeof why) != 0)
        return cm_fmt("%s. " CM_HINT, why);
    struct stat st;
    if (stat(cfg.home, &st) != 0 || !S_ISDIR(st.st_mode)) {
        char *m = cm_fmt("the Python home %s (recorded in %s) is missing. " CM_HINT, cfg.home,
                         cfg.source);
        cm_runtime_free(&cfg);
        return m;
    }
    int stdlib = 0; /* without the standard library the start fails half-way */
    for (int i = 0; i < cfg.npaths && !stdlib; i++) {
        size_t n = strlen(cfg.paths[i]);
        stdlib = exists_in(cfg.paths[i], "encodings/__init__.py") ||
                 exists_in(cfg.paths[i], "encodings/__init__.pyc") ||
                 (n > 4 && strcmp(cfg.paths[i] + n - 4, ".zip") == 0 &&
                  stat(cfg.paths[i], &st) == 0);
    }
    if (!stdlib) {
        char *m = cm_fmt("no 'path=' entry of %s holds the Python standard library "
                         "(encodings/__init__.py). " CM_HINT, cfg.source);
        cm_runtime_free(&cfg);
        return m;
    }

    PyConfig config;
    PyConfig_InitIsolatedConfig(&config); /* ignores PYTHON* variables, no user site */
    config.install_signal_handlers = 0;   /* the host owns SIGINT & co. */
    config.site_import = 0;               /* the recorded path is the whole path */
    config.parse_argv = 0;
    PyStatus status = PyConfig_SetBytesString(&config, &config.home, cfg.home);
    if (!PyStatus_Exception(status) && cfg.executable && *cfg.executable)
        status = PyConfig_SetBytesString(&config, &config.executable, cfg.executable);
    config.module_search_paths_set = 1;
    for (int i = 0; i < cfg.npaths && !PyStatus_Exception(status); i++) {
        wchar_t *w = Py_DecodeLocale(cfg.paths[i], NULL); /* preinitialised by SetBytesString */
        if (!w) {
            status = PyStatus_NoMemory();
            break;
        }
        status = PyWideStringList_Append(&config.module_search_paths, w);
        PyMem_RawFree(w);
    }
    int attempted = !PyStatus_Exception(status);
    if (attempted) status = Py_InitializeFromConfig(&config);
    PyConfig_Clear(&config);
    if (PyStatus_Exception(status) || !Py_IsInitialized()) {
        char *m;
        if (PyStatus_IsExit(status))
            m = cm_fmt("starting Python from %s exited with code %d. " CM_HINT, cfg.source,
                       status.exitcode);
        else
            m = cm_fmt("starting Python from %s failed: %s%s%s. " CM_HINT, cfg.source,
                       status.func ? status.func : "", status.func ? ": " : "",
                       status.err_msg ? status.err_msg : "unknown error");
        if (attempted) g_init_error = cm_strdup(m);
        cm_runtime_free(&cfg);
        return m;
    }
    /* Importing the signal module installs Python's SIGINT handler even with
     * install_signal_handlers = 0: import it now and give the host its
     * handlers back, so Ctrl-C stays the host's. */
    static const int host_signals[] = {SIGINT, SIGPIPE, SIGXFSZ};
    struct sigaction saved[sizeof host_signals / sizeof host_signals[0]];
    for (size_t i = 0; i < sizeof host_signals / sizeof host_signals[0]; i++)
        sigaction(host_signals[i], NULL, &saved[i]);
    PyObject *signal_module = PyImport_ImportModule("_signal");
    if (!signal_module) PyErr_Clear();
    Py_XDECREF(signal_module);
    for (size_t i = 0; i < sizeof host_signals / sizeof host_signals[0]; i++)
        sigaction(host_signals[i], &saved[i], NULL);
    /* Mark the process for bridges of other builds: its host is not Python. */
    PyObject *source = PyUnicode_DecodeFSDefault(cfg.source);
    if (!source || PySys_SetObject("_idobfuzzy_runtime", source) < 0) PyErr_Clear();
    Py_XDECREF(source);
    g_embedded = 1;
    cm_runtime_free(&cfg);
    /* Release the GIL held by this thread; every entry point takes it with
     * PyGILState_Ensure. */
    (void)PyEval_SaveThread();
    return NULL;
}

/* Make sure Python runs (never finalised).  Returns 0, or -1 with a
 * malloc'ed message in *msg.  Does not hold the GIL on entry. */
static int ensure_python(const char *resdir, char **msg)
{
    if (__atomic_load_n(&g_py_initialized, __ATOMIC_ACQUIRE)) return 0;
    pthread_mutex_lock(&g_init_lock);
    if (!g_py_initialized) {
        if (g_init_error) {
            *msg = cm_strdup(g_init_error);
        } else if (Py_IsInitialized()) {
            const char *v = Py_GetVersion(); /* safe without the GIL */
            if (!cm_version_matches(v, IDOBFUZZY_PY_VERSION)) {
                g_init_error = cm_fmt("this process runs Python %.*s, but this FMU's bridge "
                                      "is compiled for Python " IDOBFUZZY_PY_VERSION,
                                      cm_version_len(v), v ? v : "");
                *msg = cm_strdup(g_init_error);
            } else {
                PyGILState_STATE gil = PyGILState_Ensure();
                g_embedded = PySys_GetObject("_idobfuzzy_runtime") != NULL;
                PyGILState_Release(gil);
            }
        } else {
            *msg = start_python(resdir);
        }
        if (!*msg) __atomic_store_n(&g_py_initialized, 1, __ATOMIC_RELEASE);
    }
    pthread_mutex_unlock(&g_init_lock);
    return *msg ? -1 : 0;
}

/* Intern the method names once; GIL held (the GIL serialises this). */
static int ensure_names(void)
{
    if (__atomic_load_n(&g_py_ready, __ATOMIC_ACQUIRE)) return 0;
    if (intern_names() != 0) return -1;
    __atomic_store_n(&g_py_ready, 1, __ATOMIC_RELEASE);
    return 0;
}

/* ------------------------------------------------------------------------ */
/* Registries (GIL held)                                                    */
/* ------------------------------------------------------------------------ */

static Bridge *lookup_instance(void *c)
{
    for (Bridge *b = g_instances; b; b = b->next)
        if ((void *)b == c) return b;
    return NULL;
}

/* Remember a handle being freed (copies only). */
static void remember_freed(Bridge *b)
{
    Freed *f = &g_freed[g_freed_next];
    g_freed_next = (g_freed_next + 1) % FREED_RECORDS;
    f->handle = (void *)b;
    f->logger = b->logger;
    f->env = b->env;
    snprintf(f->name, sizeof f->name, "%s", b->name ? b->name : "");
}

static const Freed *lookup_freed(void *c)
{
    for (int i = 0; i < FREED_RECORDS; i++)
        if (c && g_freed[i].handle == c) return &g_freed[i];
    return NULL;
}

/* A new instance may get the address of a freed one. */
static void forget_freed(void *c)
{
    for (int i = 0; i < FREED_RECORDS; i++)
        if (g_freed[i].handle == c) memset(&g_freed[i], 0, sizeof g_freed[i]);
}

/* Log a call with a NULL, freed or unknown component: through the logger
 * the freed instance had, else through the latest live instance's logger
 * (no logger is known if there is none). */
static void refuse_handle(void *c, const char *func)
{
    const Freed *f = lookup_freed(c);
    if (f) {
        cm_logf(f->logger, f->env, f->name, fmi2Error,
                "%s: instance '%s' (%p) was already freed by fmi2FreeInstance; the call is refused",
                func, f->name, c);
        return;
    }
    Bridge *latest = g_instances;
    if (!latest) return;
    if (!c)
        cm_logf(latest->logger, latest->env, latest->name, fmi2Error,
                "%s: NULL component; the call is refused", func);
    else
        cm_logf(latest->logger, latest->env, latest->name, fmi2Error,
                "%s: unknown component %p (not an instance of this FMU, or freed long ago); "
                "the call is refused", func, c);
}

static State *lookup_state(void *p)
{
    if (!p) return NULL;
    for (State *s = g_states; s; s = s->next)
        if ((void *)s == p) return s;
    return NULL;
}

static State *new_state(Bridge *owner, PyObject *obj /* stolen */)
{
    State *s = (State *)calloc(1, sizeof(State));
    if (!s) {
        Py_DECREF(obj);
        PyErr_NoMemory();
        return NULL;
    }
    s->owner = owner;
    s->obj = obj;
    s->next = g_states;
    if (g_states) g_states->prev = s;
    g_states = s;
    return s;
}

static void delete_state(State *s)
{
    if (s->prev) s->prev->next = s->next;
    else g_states = s->next;
    if (s->next) s->next->prev = s->prev;
    Py_XDECREF(s->obj);
    Py_XDECREF(s->ser);
    free(s);
}

/* ------------------------------------------------------------------------ */
/* Logging: drain the slave's log_queue                                     */
/* ------------------------------------------------------------------------ */

static int category_enabled(Bridge *b, PyObject *cat)
{
    if (!b->categories || !cat) return 1;
    int r = PySet_Contains(b->categories, cat);
    if (r < 0) {
        PyErr_Clear();
        return 1;
    }
    return r;
}

static void forward_log_msg(Bridge *b, PyObject *item)
{
    long status = fmi2OK;
    PyObject *st = PyObject_GetAttr(item, S.status);
    if (st) {
        status = PyLong_AsLong(st);
        Py_DECREF(st);
        if (status == -1 && PyErr_Occurred()) {
            PyErr_Clear();
            status = fmi2OK;
        }
    } else {
        PyErr_Clear();
    }
    if (status < fmi2OK) status = fmi2OK;
    if (status > fmi2Fatal) status = fmi2Fatal;

    PyObject *cat = PyObject_GetAttr(item, S.category);
    if (!cat) PyErr_Clear();
    if (status == fmi2OK && !(b->logging_on && category_enabled(b, cat))) {
        Py_XDECREF(cat);
        return;
    }
    const char *cat_s = NULL;
    if (cat && PyUnicode_Check(cat)) {
        cat_s = PyUnicode_AsUTF8(cat);
        if (!cat_s) PyErr_Clear();
    }
    PyObject *m = PyObject_GetAttr(item, S.msg);
    PyObject *ms = NULL;
    if (m) {
        ms = PyObject_Str(m);
        Py_DECREF(m);
    }
    const char *msg_s = ms ? PyUnicode_AsUTF8(ms) : NULL;
    if (!msg_s) {
        PyErr_Clear();
        msg_s = "(unprintable log message)";
    }
    emit(b, (fmi2Status)status, cat_s ? cat_s : category_for((int)status), msg_s);
    Py_XDECREF(ms);
    Py_XDECREF(cat);
}

/* (Re)read the instance's log_queue; pythonfmu's Fmi2Slave creates it once
 * in its constructor and appends to it, so it is fetched per instance. */
static void bind_queue(Bridge *b)
{
    Py_CLEAR(b->queue);
    if (!b->inst) return;
    b->queue = PyObject_GetAttr(b->inst, S.log_queue);
    if (!b->queue) PyErr_Clear();
}

static void drain_log(Bridge *b)
{
    PyObject *q = b->queue;
    if (!q) return;
    Py_INCREF(q);
    if (PyList_Check(q)) {
        Py_ssize_t n = PyList_GET_SIZE(q);
        if (n > 0) { /* fast path: empty queue does nothing */
            PyObject *items = PyList_GetSlice(q, 0, n);
            if (items && PyList_SetSlice(q, 0, n, NULL) == 0) {
                for (Py_ssize_t i = 0; i < n; i++)
                    forward_log_msg(b, PyList_GET_ITEM(items, i));
            }
            Py_XDECREF(items);
            if (PyErr_Occurred()) PyErr_Clear();
        }
    }
    Py_DECREF(q);
}

/* ------------------------------------------------------------------------ */
/* Exceptions                                                               */
/* ------------------------------------------------------------------------ */

/* Returns a new str "Type: message" (or NULL) for an exception value. */
static PyObject *exception_text(PyObject *exc, int with_type)
{
    PyObject *s = PyObject_Str(exc);
    if (!s) PyErr_Clear();
    const char *tname = Py_TYPE(exc)->tp_name;
    const char *dot = strrchr(tname, '.');
    if (dot) tname = dot + 1;
    PyObject *r;
    if (!s || PyUnicode_GetLength(s) == 0)
        r = PyUnicode_FromString(tname);
    else if (with_type)
        r = PyUnicode_FromFormat("%s: %U", tname, s);
    else {
        r = s;
        Py_INCREF(r);
    }
    Py_XDECREF(s);
    if (!r) PyErr_Clear();
    return r;
}

static PyObject *fetch_exception(void)
{
#if PY_VERSION_HEX >= 0x030C0000
    return PyErr_GetRaisedException();
#else
    PyObject *t, *v, *tb;
    PyErr_Fetch(&t, &v, &tb);
    if (!t) return NULL;
    PyErr_NormalizeException(&t, &v, &tb);
    if (v && tb) PyException_SetTraceback(v, tb);
    Py_XDECREF(t);
    Py_XDECREF(tb);
    if (!v) {
        PyErr_Clear();
        return NULL;
    }
    return v;
#endif
}

/* With debug logging on, also send the formatted traceback (status OK). */
static void log_traceback(fmi2CallbackLogger logger, fmi2ComponentEnvironment env,
                          const char *name, PyObject *exc)
{
    PyObject *tbmod = PyImport_ImportModule("traceback");
    PyObject *lines = NULL, *joined = NULL, *empty = NULL;
    if (!tbmod) goto done;
    lines = PyObject_CallMethod(tbmod, "format_exception", "O", exc);
    if (!lines) goto done;
    empty = PyUnicode_FromString("");
    if (!empty) goto done;
    joined = PyUnicode_Join(empty, lines);
    if (!joined) goto done;
    {
        const char *s = PyUnicode_AsUTF8(joined);
        if (s) emit_raw(logger, env, name, fmi2OK, "logAll", s);
    }
done:
    Py_XDECREF(tbmod);
    Py_XDECREF(lines);
    Py_XDECREF(empty);
    Py_XDECREF(joined);
    PyErr_Clear();
}

/* A KeyboardInterrupt / SystemExit / GeneratorExit: not an Exception. */
static int is_interrupt(PyObject *exc)
{
    return !PyErr_GivenExceptionMatches(exc, PyExc_Exception);
}

/* Log that `where` was interrupted by `exc`. */
static void log_interrupt(fmi2CallbackLogger logger, fmi2ComponentEnvironment env,
                          const char *name, const char *where, PyObject *exc)
{
    PyObject *text = exception_text(exc, 1);
    const char *s = text ? PyUnicode_AsUTF8(text) : NULL;
    if (!s) {
        PyErr_Clear();
        s = Py_TYPE(exc)->tp_name;
    }
    cm_logf(logger, env, name, fmi2Error, "%s was interrupted (%s); %s", where, s,
            g_embedded ? "the call is refused"
                       : "the call is refused and the exception is raised again in the "
                         "host's main thread");
    Py_XDECREF(text);
}

/* Pending call, run by the interpreter in the main thread: raise the
 * interrupt there.  Returning -1 with the exception set makes it appear in
 * the host's Python code. */
static int raise_pending_interrupt(void *unused)
{
    (void)unused;
    PyObject *exc = g_pending_interrupt;
    g_pending_interrupt = NULL;
    if (!exc) return 0;
#if PY_VERSION_HEX >= 0x030C0000
    PyErr_SetRaisedException(exc);
#else
    PyObject *tb = PyException_GetTraceback(exc);
    PyErr_Restore(Py_NewRef((PyObject *)Py_TYPE(exc)), exc, tb);
#endif
    return -1;
}

/* Schedule the interrupt in *slot (stolen, slot cleared) to be raised in the
 * host's main thread.  Called last, right before the GIL is released, so no
 * Python code of this call (e.g. a logger callback) can catch it.  Not in an
 * embedded Python: its main thread is the host's engine, where the
 * exception would only hit the next FMI call.  One at a time. GIL held. */
static void raise_later(PyObject **slot)
{
    PyObject *exc = *slot;
    *slot = NULL;
    if (!exc) return;
    if (g_embedded || g_pending_interrupt) {
        Py_DECREF(exc);
        return;
    }
    g_pending_interrupt = exc;
    if (Py_AddPendingCall(raise_pending_interrupt, NULL) != 0) Py_CLEAR(g_pending_interrupt);
}

/* Handle the pending Python exception raised while serving `where`:
 * returns the FMI status to report, logs the message, keeps the instance. */
static fmi2Status fail(Bridge *b, const char *where)
{
    PyObject *exc = fetch_exception();
    /* forward what the slave logged before failing (keeps the order) */
    drain_log(b);
    if (!exc) {
        emitf(b, fmi2Error, "%s failed (unknown error)", where);
        return fmi2Error;
    }
    if (is_interrupt(exc)) {
        log_interrupt(b->logger, b->env, b->name, where, exc);
        if (b->logging_on) log_traceback(b->logger, b->env, b->name, exc);
        Py_XSETREF(b->interrupt, exc); /* raised again by RETURN */
        PyErr_Clear();
        return fmi2Error;
    }
    fmi2Status status = fmi2Error;
    PyObject *st = PyObject_GetAttr(exc, S.fmi2_status);
    if (st) {
        if (PyLong_Check(st)) {
            long v = PyLong_AsLong(st);
            if (v >= fmi2OK && v <= fmi2Fatal) status = (fmi2Status)v;
        }
        Py_DECREF(st);
    }
    PyErr_Clear();
    PyObject *text = exception_text(exc, 0);
    const char *s = text ? PyUnicode_AsUTF8(text) : NULL;
    if (!s) {
        PyErr_Clear();
        s = Py_TYPE(exc)->tp_name;
    }
    emit(b, status, category_for(status), s);
    Py_XDECREF(text);
    if (b->logging_on) log_traceback(b->logger, b->env, b->name, exc);
    Py_DECREF(exc);
    PyErr_Clear();
    return status;
}

/* ------------------------------------------------------------------------ */
/* Calling methods                                                          */
/* ------------------------------------------------------------------------ */

static PyObject *call0(Bridge *b, PyObject *name)
{
    PyObject *stack[2] = {NULL, b->inst};
    return PyObject_VectorcallMethod(name, stack + 1, 1 | PY_VECTORCALL_ARGUMENTS_OFFSET, NULL);
}

static PyObject *call1(Bridge *b, PyObject *name, PyObject *a)
{
    PyObject *stack[3] = {NULL, b->inst, a};
    return PyObject_VectorcallMethod(name, stack + 1, 2 | PY_VECTORCALL_ARGUMENTS_OFFSET, NULL);
}

static PyObject *call2(Bridge *b, PyObject *name, PyObject *a, PyObject *a2)
{
    PyObject *stack[4] = {NULL, b->inst, a, a2};
    return PyObject_VectorcallMethod(name, stack + 1, 3 | PY_VECTORCALL_ARGUMENTS_OFFSET, NULL);
}

static PyObject *call3(Bridge *b, PyObject *name, PyObject *a, PyObject *a2, PyObject *a3)
{
    PyObject *stack[5] = {NULL, b->inst, a, a2, a3};
    return PyObject_VectorcallMethod(name, stack + 1, 4 | PY_VECTORCALL_ARGUMENTS_OFFSET, NULL);
}

/* Finish an entry point: forward queued log messages, make sure no Python
 * exception is left set. */
static fmi2Status finish(Bridge *b, fmi2Status status)
{
    drain_log(b);
    if (PyErr_Occurred()) PyErr_Clear();
    return status;
}

/* The instance behind component `c`, with the GIL taken, or NULL (GIL not
 * held) after logging why `func` refuses it.  Before the first successful
 * fmi2Instantiate no logger is known and nothing is logged. */
static Bridge *enter(void *c, const char *func, PyGILState_STATE *gil)
{
    if (!__atomic_load_n(&g_py_ready, __ATOMIC_ACQUIRE)) return NULL;
    *gil = PyGILState_Ensure();
    Bridge *b = c ? lookup_instance(c) : NULL;
    if (b) return b;
    refuse_handle(c, func);
    PyGILState_Release(*gil);
    return NULL;
}

/* Entry/exit of every component function.  A NULL, freed or unknown
 * component returns fmi2Error without touching it. */
#define ENTER(c)                                                                \
    PyGILState_STATE gil_;                                                      \
    Bridge *b = enter((c), __func__, &gil_);                                    \
    if (!b) return fmi2Error;                                                   \
    fmi2Status st_ = fmi2OK

#define RETURN(status)                                                          \
    do {                                                                        \
        st_ = finish(b, (status));                                              \
        raise_later(&b->interrupt);                                             \
        PyGILState_Release(gil_);                                               \
        return st_;                                                             \
    } while (0)

#define FAIL(where) RETURN(fail(b, (where)))

/* Call a method whose result is ignored. */
static fmi2Status simple_call(Bridge *b, PyObject *name, const char *where)
{
    PyObject *r = call0(b, name);
    if (!r) return fail(b, where);
    Py_DECREF(r);
    return fmi2OK;
}

/* The value references as a tuple: a sequence like pythonfmu's list, and
 * hashable, so a slave can key per-call plans on it without copying. */
static PyObject *vr_tuple(const fmi2ValueReference vr[], size_t n)
{
    PyObject *l = PyTuple_New((Py_ssize_t)n);
    if (!l) return NULL;
    for (size_t i = 0; i < n; i++) {
        PyObject *v = PyLong_FromUnsignedLong(vr[i]);
        if (!v) {
            Py_DECREF(l);
            return NULL;
        }
        PyTuple_SET_ITEM(l, (Py_ssize_t)i, v);
    }
    return l;
}

/* A new reference to the tuple of these value references (cached). */
static PyObject *vr_list(Bridge *b, const fmi2ValueReference vr[], size_t n)
{
    for (int k = 0; k < VR_CACHE; k++) {
        VrEntry *e = &b->vrs[k];
        if (e->vr && e->n == n && memcmp(e->vr, vr, n * sizeof(*vr)) == 0) {
            Py_INCREF(e->tuple);
            return e->tuple;
        }
    }
    PyObject *t = vr_tuple(vr, n);
    if (!t) return NULL;
    fmi2ValueReference *copy = (fmi2ValueReference *)malloc(n * sizeof(*vr) + 1);
    if (copy) {                       /* no memory: just do not cache */
        VrEntry *e = &b->vrs[b->vr_next];
        b->vr_next = (b->vr_next + 1) % VR_CACHE;
        free(e->vr);
        Py_XDECREF(e->tuple);
        memcpy(copy, vr, n * sizeof(*vr));
        e->vr = copy;
        e->n = n;
        Py_INCREF(t);
        e->tuple = t;
    }
    return t;
}

static void clear_vr_cache(Bridge *b)
{
    for (int k = 0; k < VR_CACHE; k++) {
        free(b->vrs[k].vr);
        b->vrs[k].vr = NULL;
        b->vrs[k].n = 0;
        Py_CLEAR(b->vrs[k].tuple);
    }
}

/* Call get_xxx(vrs) and return a "fast sequence" of exactly n items. */
static PyObject *get_values(Bridge *b, PyObject *method, const char *pyname,
                            const fmi2ValueReference vr[], size_t n)
{
    PyObject *vrs = vr_list(b, vr, n);
    if (!vrs) return NULL;
    PyObject *r = call1(b, method, vrs);
    Py_DECREF(vrs);
    if (!r) return NULL;
    PyObject *seq;
    if (PyList_CheckExact(r) || PyTuple_CheckExact(r)) {
        seq = r;
    } else {
        seq = PySequence_Fast(r, "get_* must return a sequence");
        Py_DECREF(r);
        if (!seq) return NULL;
    }
    if ((size_t)PySequence_Fast_GET_SIZE(seq) != n) {
        PyErr_Format(PyExc_ValueError, "%s returned %zd values for %zu value references",
                     pyname, PySequence_Fast_GET_SIZE(seq), n);
        Py_DECREF(seq);
        return NULL;
    }
    return seq;
}

#define CHECK_ARRAYS(where, vr, nvr, value)                                     \
    if ((nvr) > 0 && (!(vr) || !(value))) {                                     \
        emitf(b, fmi2Error, "%s: NULL array argument", where);                  \
        RETURN(fmi2Error);                                                      \
    }                                                                           \
    if ((nvr) == 0) RETURN(fmi2OK)

/* ------------------------------------------------------------------------ */
/* Instantiation                                                            */
/* ------------------------------------------------------------------------ */

/* Does cls(...) accept **kwargs?  (inspect.signature; 0 on any doubt) */
static int accepts_var_kwargs(PyObject *cls)
{
    int result = 0;
    PyObject *inspect = NULL, *sig = NULL, *params = NULL, *values = NULL, *it = NULL,
             *param_cls = NULL, *var_kw = NULL, *p;
    inspect = PyImport_ImportModule("inspect");
    if (!inspect) goto done;
    sig = PyObject_CallMethod(inspect, "signature", "O", cls);
    if (!sig) goto done;
    params = PyObject_GetAttrString(sig, "parameters");
    if (!params) goto done;
    values = PyObject_CallMethod(params, "values", NULL);
    if (!values) goto done;
    param_cls = PyObject_GetAttrString(inspect, "Parameter");
    if (!param_cls) goto done;
    var_kw = PyObject_GetAttrString(param_cls, "VAR_KEYWORD");
    if (!var_kw) goto done;
    it = PyObject_GetIter(values);
    if (!it) goto done;
    while ((p = PyIter_Next(it))) {
        PyObject *kind = PyObject_GetAttrString(p, "kind");
        Py_DECREF(p);
        if (!kind) break;
        int eq = PyObject_RichCompareBool(kind, var_kw, Py_EQ);
        Py_DECREF(kind);
        if (eq == 1) {
            result = 1;
            break;
        }
    }
done:
    Py_XDECREF(inspect);
    Py_XDECREF(sig);
    Py_XDECREF(params);
    Py_XDECREF(values);
    Py_XDECREF(param_cls);
    Py_XDECREF(var_kw);
    Py_XDECREF(it);
    PyErr_Clear();
    return result;
}

/* The single Fmi2Slave subclass defined in `module` (new ref) or NULL with a
 * Python exception set. */
static PyObject *find_slave_class(PyObject *module, PyObject *modname)
{
    PyObject *pfmu = PyImport_ImportModule("pythonfmu");
    if (!pfmu) return NULL;
    PyObject *base = PyObject_GetAttrString(pfmu, "Fmi2Slave");
    Py_DECREF(pfmu);
    if (!base) return NULL;
    PyObject *dict = PyModule_GetDict(module); /* borrowed */
    PyObject *found = NULL, *names = PyList_New(0);
    if (!dict || !names) goto fail;
    PyObject *key, *val;
    Py_ssize_t pos = 0;
    while (PyDict_Next(dict, &pos, &key, &val)) {
        if (!PyType_Check(val) || val == base) continue;
        int sub = PyObject_IsSubclass(val, base);
        if (sub < 0) {
            PyErr_Clear();
            continue;
        }
        if (!sub) continue;
        PyObject *m = PyObject_GetAttrString(val, "__module__");
        if (!m) {
            PyErr_Clear();
            continue;
        }
        int same = PyObject_RichCompareBool(m, modname, Py_EQ);
        Py_DECREF(m);
        if (same != 1) {
            PyErr_Clear();
            continue;
        }
        if (PyList_Append(names, key) < 0) goto fail;
        if (!found) {
            found = val;
            Py_INCREF(found);
        }
    }
    if (PyList_GET_SIZE(names) != 1) {
        if (PyList_GET_SIZE(names) == 0)
            PyErr_Format(PyExc_LookupError,
                         "no pythonfmu.Fmi2Slave subclass defined in module %R", modname);
        else
            PyErr_Format(PyExc_LookupError,
                         "several pythonfmu.Fmi2Slave subclasses in module %R: %R "
                         "(write the class name to resources/slaveclass.txt)",
                         modname, names);
        Py_CLEAR(found);
    }
    Py_DECREF(names);
    Py_DECREF(base);
    return found;
fail:
    Py_XDECREF(found);
    Py_XDECREF(names);
    Py_DECREF(base);
    return NULL;
}

/* Log the pending Python exception as an instantiation failure; `hint` (may
 * be NULL) is appended.  An interrupt is logged as such and returned (new
 * reference, to be raised again), else NULL. */
static PyObject *instantiate_error(fmi2CallbackLogger logger, fmi2ComponentEnvironment env,
                                   const char *name, int logging_on, const char *what,
                                   const char *hint)
{
    PyObject *exc = fetch_exception();
    if (exc && is_interrupt(exc)) {
        char *where = cm_fmt("fmi2Instantiate: %s", what);
        log_interrupt(logger, env, name, where ? where : "fmi2Instantiate", exc);
        free(where);
        if (logging_on) log_traceback(logger, env, name, exc);
        PyErr_Clear();
        return exc;
    }
    PyObject *text = exc ? exception_text(exc, 1) : NULL;
    const char *s = text ? PyUnicode_AsUTF8(text) : NULL;
    if (!s) {
        PyErr_Clear();
        s = "unknown error";
    }
    char *m = fmt_alloc("fmi2Instantiate: %s: %s%s%s", what, s, hint ? ". " : "",
                        hint ? hint : "");
    emit_raw(logger, env, name, fmi2Error, "logStatusError", m ? m : s);
    free(m);
    Py_XDECREF(text);
    if (exc && logging_on) log_traceback(logger, env, name, exc);
    Py_XDECREF(exc);
    PyErr_Clear();
    return NULL;
}

/* numpy and pythonfmu must import; NULL if they do, else the name of the
 * first one that does not (its ImportError pending).  GIL held. */
static const char *missing_package(void)
{
    static const char *const names[] = {"numpy", "pythonfmu"};
    for (size_t i = 0; i < sizeof names / sizeof names[0]; i++) {
        PyObject *m = PyImport_ImportModule(names[i]);
        if (!m) return names[i];
        Py_DECREF(m);
    }
    return NULL;
}

/* The GUID recorded in resources/guid.txt must be the host's.  0 if it is
 * (or none is recorded), else -1 after logging both. */
static int check_guid(const char *resdir, const char *guid, fmi2CallbackLogger logger,
                      fmi2ComponentEnvironment env, const char *name)
{
    char *own = cm_read_stripped(resdir, "guid.txt");
    int ok = !own || (guid && strcmp(own, guid) == 0);
    if (!ok)
        cm_logf(logger, env, name, fmi2Error,
                "fmi2Instantiate: wrong GUID: the host passed %s%s%s, but this FMU's "
                "modelDescription.xml has guid \"%s\" (resources/guid.txt)",
                guid ? "\"" : "", guid ? guid : "NULL", guid ? "\"" : "", own);
    free(own);
    return ok ? 0 : -1;
}

FMI2_Export fmi2Component fmi2Instantiate(fmi2String instanceName, fmi2Type fmuType,
                                          fmi2String fmuGUID, fmi2String fmuResourceLocation,
                                          const fmi2CallbackFunctions *functions,
                                          fmi2Boolean visible, fmi2Boolean loggingOn)
{
    fmi2CallbackLogger logger = functions ? functions->logger : NULL;
    fmi2ComponentEnvironment env = functions ? functions->componentEnvironment : NULL;
    const char *name = instanceName ? instanceName : "";

    if (fmuType != fmi2CoSimulation) {
        emit_raw(logger, env, name, fmi2Error, "logStatusError",
                 "fmi2Instantiate: this FMU supports only fmi2CoSimulation");
        return NULL;
    }
    if (!fmuResourceLocation || !*fmuResourceLocation) {
        emit_raw(logger, env, name, fmi2Error, "logStatusError",
                 "fmi2Instantiate: no resource location given");
        return NULL;
    }
    char *resdir = cm_uri_to_path(fmuResourceLocation);
    if (!resdir) return NULL;
    if (check_guid(resdir, fmuGUID, logger, env, name) != 0) {
        free(resdir);
        return NULL;
    }

    char *modname = cm_read_stripped(resdir, "slavemodule.txt");
    if (!modname) {
        cm_logf(logger, env, name, fmi2Error, "fmi2Instantiate: cannot read %s/slavemodule.txt",
                resdir);
        free(resdir);
        return NULL;
    }
    char *clsname = cm_read_stripped(resdir, "slaveclass.txt"); /* optional */

    char *why = NULL;
    if (ensure_python(resdir, &why) != 0) {
        cm_logf(logger, env, name, fmi2Error, "fmi2Instantiate: %s", why ? why : "no Python");
        free(why);
        free(resdir);
        free(modname);
        free(clsname);
        return NULL;
    }

    PyGILState_STATE gil = PyGILState_Ensure();
    Bridge *b = NULL;
    PyObject *pydir = NULL, *pymod = NULL, *module = NULL, *cls = NULL, *kwargs = NULL,
             *inst = NULL, *interrupt = NULL;
    char *what = NULL, *hint = NULL;

    if (ensure_names() != 0) {
        what = str_dup("cannot create the Python method names");
        goto py_fail;
    }
    /* sys.path[0] = resources dir (once per directory) */
    pydir = PyUnicode_DecodeFSDefault(resdir);
    if (!pydir) {
        what = fmt_alloc("bad resource path '%s'", resdir);
        goto py_fail;
    }
    {
        PyObject *path = PySys_GetObject("path"); /* borrowed */
        if (path && PyList_Check(path)) {
            int has = PySequence_Contains(path, pydir);
            if (has == 0) has = PyList_Insert(path, 0, pydir);
            if (has < 0) {
                what = str_dup("cannot update sys.path");
                goto py_fail;
            }
        }
    }

    /* after sys.path[0]: pythonfmu's builder ships a copy in resources/ */
    const char *missing = missing_package();
    if (missing) {
        PyObject *pending_t, *pending_v, *pending_tb; /* the ImportError, kept for the log */
        PyErr_Fetch(&pending_t, &pending_v, &pending_tb);
        PyObject *sys_path = PySys_GetObject("path"); /* borrowed */
        PyObject *repr = sys_path ? PyObject_Repr(sys_path) : NULL;
        const char *path_s = repr ? PyUnicode_AsUTF8(repr) : NULL;
        what = fmt_alloc("%s is not importable in %s (sys.path = %s)", missing,
                         g_embedded ? "the Python this FMU started" : "the host's Python",
                         path_s ? path_s : "?");
        Py_XDECREF(repr);
        hint = str_dup(g_embedded ? CM_HINT
                                  : "Install numpy and pythonfmu into the host's Python");
        PyErr_Clear();
        PyErr_Restore(pending_t, pending_v, pending_tb);
        goto py_fail;
    }

    module = PyImport_ImportModule(modname);
    if (!module) {
        what = fmt_alloc("cannot import module '%s' (resources '%s')", modname, resdir);
        goto py_fail;
    }
    pymod = PyUnicode_FromString(modname);
    if (!pymod) goto py_fail;
    if (clsname) {
        cls = PyObject_GetAttrString(module, clsname);
        if (!cls) {
            PyErr_Clear();
            cls = find_slave_class(module, pymod);
            if (!cls) {
                what = fmt_alloc("class '%s' not found in module '%s'", clsname, modname);
                goto py_fail;
            }
            cm_logf(logger, env, name, fmi2Warning,
                    "fmi2Instantiate: class '%s' (slaveclass.txt) not found in module '%s'; "
                    "using its only Fmi2Slave subclass", clsname, modname);
        }
    } else {
        cls = find_slave_class(module, pymod);
        if (!cls) {
            what = fmt_alloc("cannot find the slave class in module '%s'", modname);
            goto py_fail;
        }
    }

    kwargs = PyDict_New();
    if (!kwargs) goto py_fail;
    {
        PyObject *n = PyUnicode_DecodeUTF8(name, (Py_ssize_t)strlen(name), "replace");
        if (!n || PyDict_SetItem(kwargs, S.instance_name, n) < 0) {
            Py_XDECREF(n);
            goto py_fail;
        }
        Py_DECREF(n);
    }
    if (PyDict_SetItem(kwargs, S.resources, pydir) < 0 ||
        PyDict_SetItem(kwargs, S.visible, visible ? Py_True : Py_False) < 0)
        goto py_fail;
    if (accepts_var_kwargs(cls) &&
        PyDict_SetItem(kwargs, S.logging_on, loggingOn ? Py_True : Py_False) < 0)
        goto py_fail;

    inst = PyObject_Call(cls, S.empty_tuple, kwargs);
    if (!inst) {
        PyObject *pending_t, *pending_v, *pending_tb;
        PyErr_Fetch(&pending_t, &pending_v, &pending_tb);
        PyObject *cn = PyObject_GetAttrString(cls, "__qualname__");
        const char *cs = cn && PyUnicode_Check(cn) ? PyUnicode_AsUTF8(cn) : NULL;
        what = fmt_alloc("constructing %s.%s failed", modname, cs ? cs : "?");
        Py_XDECREF(cn);
        PyErr_Clear();
        PyErr_Restore(pending_t, pending_v, pending_tb);
        goto py_fail;
    }

    b = (Bridge *)calloc(1, sizeof(Bridge));
    char *name_copy = str_dup(name);
    if (!b || !name_copy) {
        free(b);
        free(name_copy);
        b = NULL;
        PyErr_NoMemory();
        what = str_dup("out of memory");
        goto py_fail;
    }
    b->cls = cls;
    b->kwargs = kwargs;
    b->inst = inst;
    b->logger = logger;
    b->env = env;
    b->name = name_copy;
    b->logging_on = loggingOn ? 1 : 0;
    b->next = g_instances;
    g_instances = b;
    forget_freed(b);
    bind_queue(b);
    drain_log(b);
    if (PyErr_Occurred()) PyErr_Clear();
    Py_XDECREF(pydir);
    Py_XDECREF(pymod);
    Py_XDECREF(module);
    raise_later(&b->interrupt);
    PyGILState_Release(gil);
    free(resdir);
    free(modname);
    free(clsname);
    return (fmi2Component)b;

py_fail:
    interrupt = instantiate_error(logger, env, name, loggingOn, what ? what : "Python error",
                                  hint);
    free(what);
    free(hint);
    Py_XDECREF(pydir);
    Py_XDECREF(pymod);
    Py_XDECREF(module);
    Py_XDECREF(cls);
    Py_XDECREF(kwargs);
    Py_XDECREF(inst);
    raise_later(&interrupt);
    PyGILState_Release(gil);
    free(resdir);
    free(modname);
    free(clsname);
    return NULL;
}

FMI2_Export void fmi2FreeInstance(fmi2Component c)
{
    if (!c || !__atomic_load_n(&g_py_ready, __ATOMIC_ACQUIRE)) return;
    PyGILState_STATE gil = PyGILState_Ensure();
    Bridge *b = lookup_instance(c);
    if (!b) {
        refuse_handle(c, "fmi2FreeInstance");
        PyGILState_Release(gil);
        return;
    }
    drain_log(b);
    /* unregister */
    Bridge **pp = &g_instances;
    while (*pp && *pp != b) pp = &(*pp)->next;
    if (*pp) *pp = b->next;
    remember_freed(b);
    /* free the states this instance created and the host forgot */
    State *s = g_states;
    while (s) {
        State *nx = s->next;
        if (s->owner == b) delete_state(s);
        s = nx;
    }
    Py_CLEAR(b->inst);
    Py_CLEAR(b->queue);
    Py_CLEAR(b->interrupt);
    clear_vr_cache(b);
    Py_CLEAR(b->cls);
    Py_CLEAR(b->kwargs);
    Py_CLEAR(b->strings);
    Py_CLEAR(b->categories);
    if (PyErr_Occurred()) PyErr_Clear();
    free(b->name);
    free(b);
    PyGILState_Release(gil);
}

/* The work units the instance's bounded loops have spent since fmi2Instantiate
 * or fmi2Reset (components/runtime/work.py, issue 22): its slave's
 * work.units; 0 for an unknown handle.  Not FMI: tests read it to check that
 * every call stays within its work bound. */
FMI2_Export unsigned long long idobfuzzy_work(fmi2Component c)
{
    if (!c || !__atomic_load_n(&g_py_ready, __ATOMIC_ACQUIRE)) return 0;
    PyGILState_STATE gil = PyGILState_Ensure();
    unsigned long long units = 0;
    Bridge *b = lookup_instance(c);
    PyObject *work = b && b->inst ? PyObject_GetAttrString(b->inst, "work") : NULL;
    PyObject *count = work ? PyObject_GetAttrString(work, "units") : NULL;
    if (count) units = PyLong_AsUnsignedLongLong(count);
    if (PyErr_Occurred()) {
        PyErr_Clear();
        units = 0;
    }
    Py_XDECREF(count);
    Py_XDECREF(work);
    PyGILState_Release(gil);
    return units;
}

/* ------------------------------------------------------------------------ */
/* Common functions                                                         */
/* ------------------------------------------------------------------------ */

FMI2_Export const char *fmi2GetTypesPlatform(void) { return fmi2TypesPlatform; }

FMI2_Export const char *fmi2GetVersion(void) { return fmi2Version; }

FMI2_Export fmi2Status fmi2SetDebugLogging(fmi2Component c, fmi2Boolean loggingOn,
                                           size_t nCategories, const fmi2String categories[])
{
    ENTER(c);
    b->logging_on = loggingOn ? 1 : 0;
    Py_CLEAR(b->categories);
    if (loggingOn && nCategories > 0 && categories) {
        PyObject *set = PySet_New(NULL);
        int all = 0;
        if (!set) FAIL("fmi2SetDebugLogging");
        for (size_t i = 0; i < nCategories; i++) {
            if (!categories[i]) continue;
            if (strcmp(categories[i], "logAll") == 0) all = 1;
            PyObject *s = PyUnicode_FromString(categories[i]);
            if (!s || PySet_Add(set, s) < 0) {
                Py_XDECREF(s);
                Py_DECREF(set);
                FAIL("fmi2SetDebugLogging");
            }
            Py_DECREF(s);
        }
        if (all) Py_DECREF(set);
        else b->categories = set;
    }
    RETURN(fmi2OK);
}

FMI2_Export fmi2Status fmi2SetupExperiment(fmi2Component c, fmi2Boolean toleranceDefined,
                                           fmi2Real tolerance, fmi2Real startTime,
                                           fmi2Boolean stopTimeDefined, fmi2Real stopTime)
{
    ENTER(c);
    PyObject *t0 = PyFloat_FromDouble(startTime);
    PyObject *t1 = stopTimeDefined ? PyFloat_FromDouble(stopTime) : Py_NewRef(Py_None);
    PyObject *tol = toleranceDefined ? PyFloat_FromDouble(tolerance) : Py_NewRef(Py_None);
    PyObject *r = NULL;
    if (t0 && t1 && tol) r = call3(b, S.setup_experiment, t0, t1, tol);
    Py_XDECREF(t0);
    Py_XDECREF(t1);
    Py_XDECREF(tol);
    if (!r) FAIL("setup_experiment");
    Py_DECREF(r);
    b->last_time = startTime;
    b->last_step_discarded = 0;
    RETURN(fmi2OK);
}

FMI2_Export fmi2Status fmi2EnterInitializationMode(fmi2Component c)
{
    ENTER(c);
    RETURN(simple_call(b, S.enter_initialization_mode, "enter_initialization_mode"));
}

FMI2_Export fmi2Status fmi2ExitInitializationMode(fmi2Component c)
{
    ENTER(c);
    RETURN(simple_call(b, S.exit_initialization_mode, "exit_initialization_mode"));
}

FMI2_Export fmi2Status fmi2Terminate(fmi2Component c)
{
    ENTER(c);
    RETURN(simple_call(b, S.terminate, "terminate"));
}

/* After a restored state or a reset the slave's own clock, if it exposes
 * one as `current_time`, is what fmi2LastSuccessfulTime reports. */
static void sync_time(Bridge *b)
{
    PyObject *t = PyObject_GetAttr(b->inst, S.current_time);
    if (!t) {
        PyErr_Clear();
        return;
    }
    double value = PyFloat_AsDouble(t);
    Py_DECREF(t);
    if (value == -1.0 && PyErr_Occurred()) {
        PyErr_Clear();
        return;
    }
    b->last_time = value;
}

FMI2_Export fmi2Status fmi2Reset(fmi2Component c)
{
    ENTER(c);
    PyObject *fresh = PyObject_Call(b->cls, S.empty_tuple, b->kwargs);
    if (!fresh) FAIL("reset"); /* the old instance stays in place */
    drain_log(b);              /* messages of the old instance */
    PyObject *old = b->inst;
    b->inst = fresh;
    Py_DECREF(old);
    bind_queue(b);
    Py_CLEAR(b->strings);
    b->last_time = 0.0;
    b->last_step_discarded = 0;
    sync_time(b);
    RETURN(fmi2OK);
}

/* ------------------------------------------------------------------------ */
/* Getting and setting variables                                            */
/* ------------------------------------------------------------------------ */

FMI2_Export fmi2Status fmi2GetReal(fmi2Component c, const fmi2ValueReference vr[], size_t nvr,
                                   fmi2Real value[])
{
    ENTER(c);
    CHECK_ARRAYS("fmi2GetReal", vr, nvr, value);
    PyObject *seq = get_values(b, S.get_real, "get_real", vr, nvr);
    if (!seq) FAIL("get_real");
    PyObject **items = PySequence_Fast_ITEMS(seq);
    for (size_t i = 0; i < nvr; i++) {
        PyObject *o = items[i];
        double d = PyFloat_CheckExact(o) ? PyFloat_AS_DOUBLE(o) : PyFloat_AsDouble(o);
        if (d == -1.0 && PyErr_Occurred()) {
            Py_DECREF(seq);
            FAIL("get_real");
        }
        value[i] = d;
    }
    Py_DECREF(seq);
    RETURN(fmi2OK);
}

FMI2_Export fmi2Status fmi2GetInteger(fmi2Component c, const fmi2ValueReference vr[],
                                      size_t nvr, fmi2Integer value[])
{
    ENTER(c);
    CHECK_ARRAYS("fmi2GetInteger", vr, nvr, value);
    PyObject *seq = get_values(b, S.get_integer, "get_integer", vr, nvr);
    if (!seq) FAIL("get_integer");
    PyObject **items = PySequence_Fast_ITEMS(seq);
    for (size_t i = 0; i < nvr; i++) {
        long v = PyLong_AsLong(items[i]);
        if (v == -1 && PyErr_Occurred()) {
            Py_DECREF(seq);
            FAIL("get_integer");
        }
        if (v < INT_MIN || v > INT_MAX) {
            PyErr_Format(PyExc_OverflowError,
                         "get_integer: value %ld (value reference %u) does not fit fmi2Integer",
                         v, vr[i]);
            Py_DECREF(seq);
            FAIL("get_integer");
        }
        value[i] = (fmi2Integer)v;
    }
    Py_DECREF(seq);
    RETURN(fmi2OK);
}

FMI2_Export fmi2Status fmi2GetBoolean(fmi2Component c, const fmi2ValueReference vr[],
                                      size_t nvr, fmi2Boolean value[])
{
    ENTER(c);
    CHECK_ARRAYS("fmi2GetBoolean", vr, nvr, value);
    PyObject *seq = get_values(b, S.get_boolean, "get_boolean", vr, nvr);
    if (!seq) FAIL("get_boolean");
    PyObject **items = PySequence_Fast_ITEMS(seq);
    for (size_t i = 0; i < nvr; i++) {
        int t = PyObject_IsTrue(items[i]);
        if (t < 0) {
            Py_DECREF(seq);
            FAIL("get_boolean");
        }
        value[i] = t ? fmi2True : fmi2False;
    }
    Py_DECREF(seq);
    RETURN(fmi2OK);
}

FMI2_Export fmi2Status fmi2GetString(fmi2Component c, const fmi2ValueReference vr[],
                                     size_t nvr, fmi2String value[])
{
    ENTER(c);
    CHECK_ARRAYS("fmi2GetString", vr, nvr, value);
    PyObject *seq = get_values(b, S.get_string, "get_string", vr, nvr);
    if (!seq) FAIL("get_string");
    PyObject *keep = PyTuple_New((Py_ssize_t)nvr);
    if (!keep) {
        Py_DECREF(seq);
        FAIL("get_string");
    }
    PyObject **items = PySequence_Fast_ITEMS(seq);
    for (size_t i = 0; i < nvr; i++) {
        PyObject *s = PyUnicode_Check(items[i]) ? Py_NewRef(items[i]) : PyObject_Str(items[i]);
        if (!s) {
            Py_DECREF(keep);
            Py_DECREF(seq);
            FAIL("get_string");
        }
        PyTuple_SET_ITEM(keep, (Py_ssize_t)i, s);
        const char *u = PyUnicode_AsUTF8(s); /* cached in s: valid while s lives */
        if (!u) {
            Py_DECREF(keep);
            Py_DECREF(seq);
            FAIL("get_string");
        }
        value[i] = u;
    }
    Py_DECREF(seq);
    /* keep the strings alive until the next fmi2GetString / reset / free */
    Py_XSETREF(b->strings, keep);
    RETURN(fmi2OK);
}

/* Build the values list for set_xxx; returns new list or NULL. */
typedef PyObject *(*conv_fn)(const void *arr, size_t i);

static PyObject *conv_real(const void *a, size_t i) { return PyFloat_FromDouble(((const fmi2Real *)a)[i]); }
static PyObject *conv_int(const void *a, size_t i) { return PyLong_FromLong(((const fmi2Integer *)a)[i]); }
static PyObject *conv_bool(const void *a, size_t i) { return PyBool_FromLong(((const fmi2Boolean *)a)[i] != fmi2False); }
static PyObject *conv_str(const void *a, size_t i)
{
    const char *s = ((const fmi2String *)a)[i];
    if (!s) s = "";
    return PyUnicode_DecodeUTF8(s, (Py_ssize_t)strlen(s), "replace");
}

static fmi2Status set_values(Bridge *b, PyObject *method, const char *pyname,
                             const fmi2ValueReference vr[], size_t n, const void *arr,
                             conv_fn conv)
{
    PyObject *vrs = vr_list(b, vr, n);
    if (!vrs) return fail(b, pyname);
    PyObject *vals = PyList_New((Py_ssize_t)n);
    if (!vals) {
        Py_DECREF(vrs);
        return fail(b, pyname);
    }
    for (size_t i = 0; i < n; i++) {
        PyObject *v = conv(arr, i);
        if (!v) {
            Py_DECREF(vrs);
            Py_DECREF(vals);
            return fail(b, pyname);
        }
        PyList_SET_ITEM(vals, (Py_ssize_t)i, v);
    }
    PyObject *r = call2(b, method, vrs, vals);
    Py_DECREF(vrs);
    Py_DECREF(vals);
    if (!r) return fail(b, pyname);
    Py_DECREF(r);
    return fmi2OK;
}

FMI2_Export fmi2Status fmi2SetReal(fmi2Component c, const fmi2ValueReference vr[], size_t nvr,
                                   const fmi2Real value[])
{
    ENTER(c);
    CHECK_ARRAYS("fmi2SetReal", vr, nvr, value);
    RETURN(set_values(b, S.set_real, "set_real", vr, nvr, value, conv_real));
}

FMI2_Export fmi2Status fmi2SetInteger(fmi2Component c, const fmi2ValueReference vr[],
                                      size_t nvr, const fmi2Integer value[])
{
    ENTER(c);
    CHECK_ARRAYS("fmi2SetInteger", vr, nvr, value);
    RETURN(set_values(b, S.set_integer, "set_integer", vr, nvr, value, conv_int));
}

FMI2_Export fmi2Status fmi2SetBoolean(fmi2Component c, const fmi2ValueReference vr[],
                                      size_t nvr, const fmi2Boolean value[])
{
    ENTER(c);
    CHECK_ARRAYS("fmi2SetBoolean", vr, nvr, value);
    RETURN(set_values(b, S.set_boolean, "set_boolean", vr, nvr, value, conv_bool));
}

FMI2_Export fmi2Status fmi2SetString(fmi2Component c, const fmi2ValueReference vr[],
                                     size_t nvr, const fmi2String value[])
{
    ENTER(c);
    CHECK_ARRAYS("fmi2SetString", vr, nvr, value);
    RETURN(set_values(b, S.set_string, "set_string", vr, nvr, value, conv_str));
}

/* ------------------------------------------------------------------------ */
/* FMU state                                                                */
/* ------------------------------------------------------------------------ */

FMI2_Export fmi2Status fmi2GetFMUstate(fmi2Component c, fmi2FMUstate *FMUstate)
{
    ENTER(c);
    if (!FMUstate) {
        emit(b, fmi2Error, NULL, "fmi2GetFMUstate: NULL FMUstate pointer");
        RETURN(fmi2Error);
    }
    PyObject *obj = call0(b, S.get_fmu_state);
    if (!obj) FAIL("_get_fmu_state");
    State *s = lookup_state(*FMUstate);
    if (s) { /* overwrite the given state in place */
        Py_XSETREF(s->obj, obj);
        Py_CLEAR(s->ser);
    } else {
        s = new_state(b, obj);
        if (!s) FAIL("fmi2GetFMUstate");
        *FMUstate = (fmi2FMUstate)s;
    }
    RETURN(fmi2OK);
}

FMI2_Export fmi2Status fmi2SetFMUstate(fmi2Component c, fmi2FMUstate FMUstate)
{
    ENTER(c);
    State *s = lookup_state(FMUstate);
    if (!s) {
        emit(b, fmi2Error, NULL, "fmi2SetFMUstate: invalid or freed FMU state");
        RETURN(fmi2Error);
    }
    PyObject *r = call1(b, S.set_fmu_state, s->obj);
    if (!r) FAIL("_set_fmu_state");
    Py_DECREF(r);
    sync_time(b);
    RETURN(fmi2OK);
}

FMI2_Export fmi2Status fmi2FreeFMUstate(fmi2Component c, fmi2FMUstate *FMUstate)
{
    ENTER(c);
    if (!FMUstate || !*FMUstate) RETURN(fmi2OK);
    State *s = lookup_state(*FMUstate);
    if (!s) {
        emit(b, fmi2Error, NULL, "fmi2FreeFMUstate: invalid or already freed FMU state");
        RETURN(fmi2Error);
    }
    delete_state(s);
    *FMUstate = NULL;
    RETURN(fmi2OK);
}

/* bytes for a state (cached); new reference or NULL with exception set */
static PyObject *state_bytes(Bridge *b, State *s)
{
    if (s->ser) return Py_NewRef(s->ser);
    PyObject *r = call1(b, S.fmu_state_to_bytes, s->obj);
    if (!r) return NULL;
    if (!PyBytes_Check(r)) {
        PyObject *by = PyBytes_FromObject(r);
        Py_DECREF(r);
        if (!by) return NULL;
        r = by;
    }
    s->ser = Py_NewRef(r);
    return r;
}

FMI2_Export fmi2Status fmi2SerializedFMUstateSize(fmi2Component c, fmi2FMUstate FMUstate,
                                                  size_t *size)
{
    ENTER(c);
    State *s = lookup_state(FMUstate);
    if (!s || !size) {
        emit(b, fmi2Error, NULL, "fmi2SerializedFMUstateSize: invalid FMU state or size pointer");
        RETURN(fmi2Error);
    }
    PyObject *by = state_bytes(b, s);
    if (!by) FAIL("_fmu_state_to_bytes");
    *size = (size_t)PyBytes_GET_SIZE(by);
    Py_DECREF(by);
    RETURN(fmi2OK);
}

FMI2_Export fmi2Status fmi2SerializeFMUstate(fmi2Component c, fmi2FMUstate FMUstate,
                                             fmi2Byte serializedState[], size_t size)
{
    ENTER(c);
    State *s = lookup_state(FMUstate);
    if (!s || (!serializedState && size > 0)) {
        emit(b, fmi2Error, NULL, "fmi2SerializeFMUstate: invalid FMU state or buffer");
        RETURN(fmi2Error);
    }
    PyObject *by = state_bytes(b, s);
    if (!by) FAIL("_fmu_state_to_bytes");
    size_t n = (size_t)PyBytes_GET_SIZE(by);
    if (size < n) {
        Py_DECREF(by);
        emitf(b, fmi2Error, "fmi2SerializeFMUstate: buffer of %zu bytes too small (%zu needed)",
              size, n);
        RETURN(fmi2Error);
    }
    memcpy(serializedState, PyBytes_AS_STRING(by), n);
    Py_DECREF(by);
    Py_CLEAR(s->ser); /* computed once per Size+Serialize pair */
    RETURN(fmi2OK);
}

FMI2_Export fmi2Status fmi2DeSerializeFMUstate(fmi2Component c, const fmi2Byte serializedState[],
                                               size_t size, fmi2FMUstate *FMUstate)
{
    ENTER(c);
    if (!FMUstate || (!serializedState && size > 0)) {
        emit(b, fmi2Error, NULL, "fmi2DeSerializeFMUstate: NULL argument");
        RETURN(fmi2Error);
    }
    PyObject *by = PyBytes_FromStringAndSize((const char *)serializedState, (Py_ssize_t)size);
    if (!by) FAIL("fmi2DeSerializeFMUstate");
    PyObject *obj = call1(b, S.fmu_state_from_bytes, by);
    Py_DECREF(by);
    if (!obj) FAIL("_fmu_state_from_bytes");
    State *s = lookup_state(*FMUstate);
    if (s) {
        Py_XSETREF(s->obj, obj);
        Py_CLEAR(s->ser);
    } else {
        s = new_state(b, obj);
        if (!s) FAIL("fmi2DeSerializeFMUstate");
        *FMUstate = (fmi2FMUstate)s;
    }
    RETURN(fmi2OK);
}

/* ------------------------------------------------------------------------ */
/* Unsupported functions                                                    */
/* ------------------------------------------------------------------------ */

#define UNSUPPORTED(fname)                                                      \
    ENTER(c);                                                                   \
    emit(b, fmi2Error, "logStatusError", fname " is not supported by this FMU"); \
    RETURN(fmi2Error)

FMI2_Export fmi2Status fmi2GetDirectionalDerivative(fmi2Component c,
                                                    const fmi2ValueReference vUnknown_ref[],
                                                    size_t nUnknown,
                                                    const fmi2ValueReference vKnown_ref[],
                                                    size_t nKnown, const fmi2Real dvKnown[],
                                                    fmi2Real dvUnknown[])
{
    (void)vUnknown_ref; (void)nUnknown; (void)vKnown_ref; (void)nKnown; (void)dvKnown;
    (void)dvUnknown;
    UNSUPPORTED("fmi2GetDirectionalDerivative");
}

FMI2_Export fmi2Status fmi2SetRealInputDerivatives(fmi2Component c, const fmi2ValueReference vr[],
                                                   size_t nvr, const fmi2Integer order[],
                                                   const fmi2Real value[])
{
    (void)vr; (void)nvr; (void)order; (void)value;
    UNSUPPORTED("fmi2SetRealInputDerivatives");
}

FMI2_Export fmi2Status fmi2GetRealOutputDerivatives(fmi2Component c, const fmi2ValueReference vr[],
                                                    size_t nvr, const fmi2Integer order[],
                                                    fmi2Real value[])
{
    (void)vr; (void)nvr; (void)order; (void)value;
    UNSUPPORTED("fmi2GetRealOutputDerivatives");
}

FMI2_Export fmi2Status fmi2CancelStep(fmi2Component c)
{
    UNSUPPORTED("fmi2CancelStep");
}

/* ------------------------------------------------------------------------ */
/* Stepping and status                                                      */
/* ------------------------------------------------------------------------ */

FMI2_Export fmi2Status fmi2DoStep(fmi2Component c, fmi2Real currentCommunicationPoint,
                                  fmi2Real communicationStepSize,
                                  fmi2Boolean noSetFMUStatePriorToCurrentPoint)
{
    (void)noSetFMUStatePriorToCurrentPoint;
    ENTER(c);
    PyObject *t = PyFloat_FromDouble(currentCommunicationPoint);
    PyObject *h = PyFloat_FromDouble(communicationStepSize);
    PyObject *r = (t && h) ? call2(b, S.do_step, t, h) : NULL;
    Py_XDECREF(t);
    Py_XDECREF(h);
    if (!r) {
        fmi2Status st = fail(b, "do_step");
        b->last_step_discarded = (st == fmi2Discard);
        RETURN(st);
    }
    int ok = PyObject_IsTrue(r);
    Py_DECREF(r);
    if (ok < 0) {
        b->last_step_discarded = 0;
        FAIL("do_step");
    }
    if (!ok) {
        b->last_step_discarded = 1;
        emitf(b, fmi2Discard, "do_step(%g, %g) returned False", currentCommunicationPoint,
              communicationStepSize);
        RETURN(fmi2Discard);
    }
    b->last_step_discarded = 0;
    b->last_time = currentCommunicationPoint + communicationStepSize;
    RETURN(fmi2OK);
}

FMI2_Export fmi2Status fmi2GetStatus(fmi2Component c, const fmi2StatusKind s, fmi2Status *value)
{
    (void)value;
    ENTER(c);
    emitf(b, fmi2Discard, "fmi2GetStatus: status kind %d is not available "
                          "(fmi2DoStep never returns fmi2Pending)", (int)s);
    RETURN(fmi2Discard);
}

FMI2_Export fmi2Status fmi2GetRealStatus(fmi2Component c, const fmi2StatusKind s, fmi2Real *value)
{
    ENTER(c);
    if (s == fmi2LastSuccessfulTime && value) {
        *value = b->last_time;
        RETURN(fmi2OK);
    }
    emitf(b, fmi2Discard, "fmi2GetRealStatus: status kind %d is not available", (int)s);
    RETURN(fmi2Discard);
}

FMI2_Export fmi2Status fmi2GetIntegerStatus(fmi2Component c, const fmi2StatusKind s,
                                            fmi2Integer *value)
{
    (void)value;
    ENTER(c);
    emitf(b, fmi2Discard, "fmi2GetIntegerStatus: status kind %d is not available", (int)s);
    RETURN(fmi2Discard);
}

FMI2_Export fmi2Status fmi2GetBooleanStatus(fmi2Component c, const fmi2StatusKind s,
                                            fmi2Boolean *value)
{
    ENTER(c);
    if (s == fmi2Terminated && value) {
        /* after a discarded step the slave cannot continue: tell the master
         * to stop (FMPy asks exactly this after fmi2Discard) */
        *value = b->last_step_discarded ? fmi2True : fmi2False;
        RETURN(fmi2OK);
    }
    emitf(b, fmi2Discard, "fmi2GetBooleanStatus: status kind %d is not available", (int)s);
    RETURN(fmi2Discard);
}

FMI2_Export fmi2Status fmi2GetStringStatus(fmi2Component c, const fmi2StatusKind s,
                                           fmi2String *value)
{
    (void)value;
    ENTER(c);
    emitf(b, fmi2Discard, "fmi2GetStringStatus: status kind %d is not available", (int)s);
    RETURN(fmi2Discard);
}
