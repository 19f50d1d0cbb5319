/*
 * fmi_core.c -- the one FMI co-simulation core of every native FMU (fmi_core.h),
 * the C twin of components/runtime/slaves/base.py and saved_state.py: same state
 * machine, same checks, same messages.  The entry points of FMI 2.0
 * (fmi2_layer.c) and FMI 3.0 (fmi3_layer.c) are thin calls of these functions.
 *
 * An instance holds no pointer into this library (only heap data and the
 * host's callbacks), so it survives a dlclose/dlopen of the binary between
 * instances.  Handles are checked against registries (see "handles" below):
 * a NULL, freed or unknown instance or FMU state is refused with an error
 * status and a log message, without reading the memory a freed handle pointed
 * to.  The instance registry is locked, so instances may run on different
 * threads (one thread per instance at a time, as FMI requires).
 */
#ifdef _WIN32
#define WIN32_LEAN_AND_MEAN
#define NOMINMAX
#include <windows.h>
#else
#include <pthread.h>
#endif
#include <math.h>
#include <stdarg.h>
#include <stdbool.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "fmi_core.h"

/* the model's table (model_table.c), in the words of model_interface.h */
#define N_INPUTS MODEL_TABLE.n_inputs
#define N_OUTPUTS MODEL_TABLE.n_outputs
#define N_PARAMETERS MODEL_TABLE.n_parameters
#define INPUT_NAMES MODEL_TABLE.input_names
#define FEEDTHROUGH MODEL_TABLE.feedthrough
#define OUTPUT_NAMES MODEL_TABLE.output_names
#define PARAMS MODEL_TABLE.params
#define MODEL_GUID MODEL_TABLE.guid

#define N_VARIABLES (N_INPUTS + N_OUTPUTS + N_PARAMETERS)
#define VR_TIME ((unsigned)N_VARIABLES) /* the independent variable, where the layer declares it */
#define MAGIC 0x1D0BF0221D0BF022ULL
#define IS_INPUT(vr) is_input(vr)
#define IS_OUTPUT(vr) is_output(vr)

/* through variables: N_INPUTS may be 0, and `vr < 0` would warn (-Wtype-limits) */
static int is_input(unsigned vr)
{
    const unsigned long long n = N_INPUTS;
    return vr < n;
}

static int is_output(unsigned vr)
{
    const unsigned long long n = N_INPUTS + N_OUTPUTS;
    return !is_input(vr) && vr < n;
}

/* The name of variable type R, I or B in the layer's words. */
static const char *type_of(char type)
{
    return LAYER.type_names[type == 'R' ? 0 : type == 'I' ? 1 : 2];
}

/* -- logging ------------------------------------------------------------------ */

void core_say(const Instance *m, int status, const char *text)
{
    layer_log(m->logger, m->env, m->name, status, text);
}

int core_refuse(const Instance *m, const char *fmt, ...)
{
    Err e;
    va_list ap;
    va_start(ap, fmt);
    vsnprintf(e.text, sizeof e.text, fmt, ap);
    va_end(ap);
    core_say(m, ST_ERROR, e.text);
    return ST_ERROR;
}

#define refuse core_refuse

static int refused(const Instance *m, const Err *e)
{
    core_say(m, ST_ERROR, e->text);
    return ST_ERROR;
}

/* -- handles ------------------------------------------------------------------------
 *
 * Which instances are live: a registry in this library's static memory (the
 * handles of the live instances, and a record of every handle this copy of the
 * binary freed, with the logger and name it had), under one lock.  A call with
 * a live handle goes on; with a freed one it is refused through the freed
 * instance's own logger; with NULL or an unknown handle through the latest live
 * instance's logger (if any).  None of these reads the handle's memory.
 *
 * The registry cannot survive the host unloading the binary (dlclose,
 * FreeLibrary): its static memory is unmapped (on GNU toolchains a destructor
 * frees its arrays then), while the host's instances live on in the heap and
 * are called through the reloaded copy (ecos does this between instances;
 * DESIGN 11).  So a handle that this copy never made nor freed can only be an
 * instance of an earlier copy, and that one case is checked by reading the
 * instance's seal (MAGIC, its own address, and a hash of both), as the layer
 * before the registry did; a sealed instance is adopted into this copy's
 * registry.  The seal is cleared before an instance's memory is freed.  The
 * limits, all after a reload: a handle freed by an earlier copy, or a garbage
 * pointer, is read (a freed one is refused unless its memory was reused with
 * a copy of a seal; AddressSanitizer reports that read; a pointer to unmapped
 * memory crashes the host, as it would without the registry).  Without a
 * reload no freed memory is ever read.  A new instance that the allocator puts
 * at a freed instance's address is that instance: the stale handle equals its
 * handle (as for any pointer handle).
 *
 * FMU states need no global: each instance owns the list of its live states,
 * and the handle the host holds is a token (state_key + serial), not an
 * address, so it never repeats within an instance whatever the allocator
 * does; state_key is a 64-bit hash of the instance's address and a count, so
 * another instance's state (or one of a freed instance) is refused unless two
 * keys fall within a few states of each other (a chance of the order of 2^-50).
 */
#ifdef _WIN32
static SRWLOCK g_lock = SRWLOCK_INIT;
static void lock(void) { AcquireSRWLockExclusive(&g_lock); }
static void unlock(void) { ReleaseSRWLockExclusive(&g_lock); }
#else
static pthread_mutex_t g_lock = PTHREAD_MUTEX_INITIALIZER;
static void lock(void) { pthread_mutex_lock(&g_lock); }
static void unlock(void) { pthread_mutex_unlock(&g_lock); }
#endif

typedef struct {
    const void *handle;
    HostLogger logger;
    void *env;
    char name[64];
} Freed;

static struct {
    Instance **live; /* in the order made (or adopted): the last is the latest */
    size_t nlive, cap_live;
    Freed *freed;
    size_t nfreed, cap_freed;
    unsigned long long made;
} g_reg;

#if defined(__GNUC__) && !defined(_WIN32)
__attribute__((destructor)) static void unloaded(void)
{
    free(g_reg.live);
    free(g_reg.freed);
    memset(&g_reg, 0, sizeof g_reg);
}
#endif

static unsigned long long mix64(unsigned long long v) /* SplitMix64's finaliser */
{
    v += 0x9E3779B97F4A7C15ULL;
    v = (v ^ (v >> 30)) * 0xBF58476D1CE4E5B9ULL;
    v = (v ^ (v >> 27)) * 0x94D049BB133111EBULL;
    return v ^ (v >> 31);
}

static unsigned long long seal_of(const Instance *m)
{
    return mix64(MAGIC ^ (unsigned long long)(uintptr_t)m);
}

/* Room for `need` items of `size` bytes in *array (capacity *cap); 0 or -1. */
static int grow(void **array, size_t *cap, size_t need, size_t size)
{
    if (need <= *cap) return 0;
    size_t n = *cap ? 2 * *cap : 8;
    while (n < need) n *= 2;
    void *grown = realloc(*array, n * size);
    if (!grown) return -1;
    *array = grown;
    *cap = n;
    return 0;
}

static size_t find_live(const void *c)
{
    size_t k = 0;
    while (k < g_reg.nlive && g_reg.live[k] != c) k++;
    return k;
}

static size_t find_freed(const void *c)
{
    size_t k = 0;
    while (k < g_reg.nfreed && g_reg.freed[k].handle != c) k++;
    return k;
}

/* Put m into the registry (under the lock): 0, or -1 out of memory. */
static int enlist(Instance *m)
{
    size_t k = find_freed(m);
    if (k < g_reg.nfreed) g_reg.freed[k] = g_reg.freed[--g_reg.nfreed]; /* reused address */
    if (grow((void **)&g_reg.live, &g_reg.cap_live, g_reg.nlive + 1, sizeof *g_reg.live))
        return -1;
    g_reg.live[g_reg.nlive++] = m;
    return 0;
}

/* The registry forgets m and records it as freed (under the lock). */
static void delist(Instance *m)
{
    size_t k = find_live(m);
    if (k == g_reg.nlive) return;
    memmove(g_reg.live + k, g_reg.live + k + 1, (g_reg.nlive - k - 1) * sizeof *g_reg.live);
    g_reg.nlive--;
    if (grow((void **)&g_reg.freed, &g_reg.cap_freed, g_reg.nfreed + 1, sizeof *g_reg.freed))
        return; /* out of memory: the handle is unknown from now on, never live */
    Freed *f = &g_reg.freed[g_reg.nfreed++];
    f->handle = m;
    f->logger = m->logger;
    f->env = m->env;
    snprintf(f->name, sizeof f->name, "%s", m->name);
}

/* The live instance of handle c, or NULL; `call` names the refused call in the log. */
Instance *core_instance(const void *c, const char *call)
{
    Freed who = {NULL, NULL, NULL, ""};
    Instance *m = NULL;
    int freed = 0;
    lock();
    if (c && find_live(c) < g_reg.nlive) {
        m = (Instance *)c;
    } else if (c && find_freed(c) < g_reg.nfreed) {
        who = g_reg.freed[find_freed(c)];
        freed = 1;
    } else if (c) { /* an instance of an earlier copy of this binary, or garbage */
        const Instance *seen = (const Instance *)c;
        if (seen->magic == MAGIC && seen->self == c && seen->seal == seal_of(seen) &&
            enlist((Instance *)c) == 0)
            m = (Instance *)c;
    }
    if (!m && !freed && g_reg.nlive) {
        const Instance *latest = g_reg.live[g_reg.nlive - 1];
        who.logger = latest->logger;
        who.env = latest->env;
        snprintf(who.name, sizeof who.name, "%s", latest->name);
    }
    unlock();
    if (m || !call) return m;
    char text[ERR_SIZE];
    if (freed)
        snprintf(text, sizeof text, "%s: instance '%s' (%p) was already freed by "
                 "%s; the call is refused", call, who.name, c, LAYER.free_call);
    else if (!c)
        snprintf(text, sizeof text, "%s: NULL component; the call is refused", call);
    else
        snprintf(text, sizeof text, "%s: unknown component %p (not an instance of this FMU, or "
                 "freed before the binary was reloaded); the call is refused", call, c);
    layer_log(who.logger, who.env, who.name, ST_ERROR, text);
    return NULL;
}

/* The live state of m with handle s, or NULL. */
static SavedState *saved(const Instance *m, const void *s)
{
    unsigned long long token = (unsigned long long)(uintptr_t)s;
    for (size_t k = 0; s && k < m->nstates; k++)
        if (m->states[k].token == token) return &m->states[k];
    return NULL;
}

static void free_states(Instance *m)
{
    for (size_t k = 0; k < m->nstates; k++) free(m->states[k].data);
    free(m->states);
    m->states = NULL;
    m->nstates = m->cap_states = 0;
}

/* `rc` of a model call that worked on `e`: its work units go to the instance's total. */
static int counted(Instance *m, const Err *e, int rc)
{
    m->work += e->work;
    return rc;
}

int core_require(const Instance *m, const char *call, int a, int b)
{
    if (m->state == a || m->state == b) return ST_OK;
    if (a == b)
        return refuse(m, "%s is not allowed in state %s (allowed in: %s)", call,
                      LAYER.state_names[m->state], LAYER.state_names[a]);
    return refuse(m, "%s is not allowed in state %s (allowed in: %s, %s)", call,
                  LAYER.state_names[m->state], LAYER.state_names[a], LAYER.state_names[b]);
}

/* -- values ----------------------------------------------------------------------- */

static char kind_of(unsigned vr)
{
    return IS_INPUT(vr) || IS_OUTPUT(vr) || vr == VR_TIME ? 'R'
                                                          : PARAMS[vr - N_INPUTS - N_OUTPUTS].type;
}

static const char *name_of(unsigned vr)
{
    if (IS_INPUT(vr)) return INPUT_NAMES[vr];
    if (IS_OUTPUT(vr)) return OUTPUT_NAMES[vr - N_INPUTS];
    if (vr == VR_TIME) return "time";
    return PARAMS[vr - N_INPUTS - N_OUTPUTS].name;
}

/* The references checked: known, and of type `type` (named `type_name` to the host). */
static int check_references(const Instance *m, const unsigned *vr, size_t n, char type,
                            const char *type_name)
{
    for (size_t i = 0; i < n; i++)
        if (vr[i] >= N_VARIABLES + (LAYER.has_time ? 1u : 0u))
            return refuse(m, "unknown value reference %u", vr[i]);
    for (size_t i = 0; i < n; i++)
        if (kind_of(vr[i]) != type)
            return refuse(m, "value reference %u (%s) is a %s, not a %s", vr[i], name_of(vr[i]),
                          type_of(kind_of(vr[i])), type_name);
    return ST_OK;
}

/* The block for the current parameters (built if needed). */
static ModelBlock *checked_block(Instance *m, Err *err)
{
    if (!m->block) {
        m->block = model_new(m->params, m->start_time, err);
        if (!m->block) err_prefix(err, "invalid parameters: ");
    }
    return m->block;
}

static ModelBlock *buildable_block(Instance *m)
{
    Err ignored;
    ERR_INIT(ignored);
    if (m->state != INITIALIZATION && m->state != STEP_COMPLETE) return NULL;
    ModelBlock *b = checked_block(m, &ignored);
    m->work += ignored.work;
    return b;
}

/* The outputs for `in`, all finite, or -1 naming the inputs. */
static int evaluate(const ModelBlock *b, const double *in, double *out, Err *err)
{
    if (model_evaluate(b, in, out, err)) return -1;
    for (int k = 0; k < N_OUTPUTS; k++)
        if (!isfin(out[k])) {
            char text[ERR_SIZE] = "";
            size_t o = 0;
            for (int i = 0; i < N_INPUTS && o < sizeof text; i++)
                o += (size_t)snprintf(text + o, sizeof text - o, "%s%s = %s", i ? ", " : "",
                                      INPUT_NAMES[i], R(in[i]));
            err_set(err, "the inputs %s make an output non-finite (%s = %s)",
                    N_INPUTS ? text : "(none)", OUTPUT_NAMES[k], R(out[k]));
            return -1;
        }
    return 0;
}

static int current_outputs(Instance *m, Err *err)
{
    if (m->outputs_valid) return 0;
    if (m->state == INSTANTIATED)
        return err_set(err, "outputs can be read from initialization mode on (call "
                            "%s first)", LAYER.enter_call);
    ModelBlock *b = checked_block(m, err);
    if (!b || evaluate(b, m->inputs, m->outputs, err)) return -1;
    m->outputs_valid = 1;
    return 0;
}

/* Value i of a host array (core_get: 'R', 'I', 'B' or 'b'), as a double; and the other way. */
static double value_in(char array, const void *values, size_t i)
{
    if (array == 'R') return ((const double *)values)[i];
    if (array == 'I') return (double)((const int32_t *)values)[i];
    if (array == 'b') return ((const bool *)values)[i] ? 1.0 : 0.0;
    return ((const int *)values)[i] != 0 ? 1.0 : 0.0;
}

static void value_out(char array, void *values, size_t i, double v)
{
    if (array == 'R') ((double *)values)[i] = v;
    else if (array == 'I') ((int32_t *)values)[i] = (int32_t)v;
    else if (array == 'b') ((bool *)values)[i] = v != 0.0;
    else ((int *)values)[i] = v != 0.0;
}

/* The variables' type of a host array type. */
static char type_of_array(char array) { return array == 'b' ? 'B' : array; }

int core_get(Instance *m, const unsigned *vr, size_t n, char array, void *values,
             const char *call)
{
    const char type = type_of_array(array);
    if (n > 0 && (!vr || !values)) return refuse(m, "%s: NULL array argument", call);
    if (n == 0) return ST_OK;
    if (type == 'R' && m->outputs_valid) { /* the master's every step: outputs only */
        size_t i = 0;
        while (i < n && IS_OUTPUT(vr[i])) i++;
        if (i == n) {
            for (i = 0; i < n; i++) ((double *)values)[i] = m->outputs[vr[i] - N_INPUTS];
            return ST_OK;
        }
    }
    if (check_references(m, vr, n, type, type_of(type)) != ST_OK) return ST_ERROR;
    for (size_t i = 0; i < n; i++)
        if (IS_OUTPUT(vr[i])) {
            Err err;
            ERR_INIT(err);
            if (counted(m, &err, current_outputs(m, &err))) return refused(m, &err);
            break;
        }
    for (size_t i = 0; i < n; i++) {
        unsigned r = vr[i];
        value_out(array, values, i, IS_INPUT(r) ? m->inputs[r]
                                   : IS_OUTPUT(r) ? m->outputs[r - N_INPUTS]
                                   : r == VR_TIME ? m->time
                                                  : m->params[r - N_INPUTS - N_OUTPUTS]);
    }
    return ST_OK;
}

static int by_name(const void *p, const void *q)
{
    return strcmp(PARAMS[*(const int *)p].name, PARAMS[*(const int *)q].name);
}

/* New inputs; a feedthrough input changes the outputs now, so they are
 * evaluated (and checked) before anything is applied. */
static int apply_inputs(Instance *m, const int *index, const double *value, size_t n)
{
    int changed = 0, feedthrough = 0;
    double trial[CORE_MAX_INPUTS];
    memcpy(trial, m->inputs, sizeof trial);
    for (size_t i = 0; i < n; i++)
        if (value[i] != m->inputs[index[i]]) { /* against the inputs before the call */
            trial[index[i]] = value[i];
            changed = 1;
            feedthrough |= FEEDTHROUGH[index[i]];
        }
    if (!changed) return ST_OK;
    ModelBlock *b = m->block ? m->block : buildable_block(m);
    if (b && feedthrough) {
        Err err;
        ERR_INIT(err);
        double out[CORE_MAX_OUTPUTS] = {0.0}; /* the room past N_OUTPUTS too: copied whole */
        if (counted(m, &err, evaluate(b, trial, out, &err))) return refused(m, &err);
        memcpy(m->outputs, out, sizeof out);
        m->outputs_valid = 1;
    } else if (!b || feedthrough) {
        m->outputs_valid = 0;
    }
    memcpy(m->inputs, trial, sizeof trial);
    return ST_OK;
}

int core_set(Instance *m, const unsigned *vr, size_t n, char array, const void *values,
             const char *call)
{
    const char type = type_of_array(array);
    if (n > 0 && (!vr || !values)) return refuse(m, "%s: NULL array argument", call);
    if (n == 0) /* no values, but still a setter: not allowed once terminated (as base.py) */
        return m->state == TERMINATED ? refuse(m, "cannot set values: the FMU is terminated")
                                      : ST_OK;
    if (check_references(m, vr, n, type, type_of(type)) != ST_OK) return ST_ERROR;
    if (m->state == TERMINATED) return refuse(m, "cannot set values: the FMU is terminated");
    double params[CORE_MAX_PARAMETERS];
    int touched[CORE_MAX_PARAMETERS] = {0}, any = 0;
    memcpy(params, m->params, sizeof params);
    int *index = (int *)malloc(n * sizeof *index);
    double *value = (double *)malloc(n * sizeof *value);
    size_t ninputs = 0;
    int status = ST_OK;
    if (!index || !value) status = refuse(m, "%s: out of memory", call);
    for (size_t i = 0; i < n && status == ST_OK; i++) {
        unsigned r = vr[i];
        double v = value_in(array, values, i);
        if (IS_INPUT(r)) {
            if (!isfin(v)) status = refuse(m, "input %s must be finite, got %s", name_of(r), R(v));
            index[ninputs] = (int)r;
            value[ninputs++] = v;
            continue;
        }
        if (IS_OUTPUT(r) || r == VR_TIME) {
            status = refuse(m, r == VR_TIME ? "%s is the independent variable and cannot be set"
                                            : "%s is an output and cannot be set", name_of(r));
            continue;
        }
        int k = (int)(r - N_INPUTS - N_OUTPUTS);
        const Param *p = &PARAMS[k];
        if (m->state == STEP_COMPLETE && !p->tunable)
            status = refuse(m, "parameter %s is fixed and cannot change after "
                               "%s", p->name, LAYER.exit_call);
        else if (p->type == 'R' && !isfin(v))
            status = refuse(m, "parameter %s must be finite, got %s", p->name, R(v));
        else if (p->type == 'I' && (v < p->min || v > p->max))
            status = refuse(m, "parameter %s must be in [%.0f, %.0f], got %.0f", p->name, p->min,
                            p->max, v);
        params[k] = v;
        touched[k] = 1;
        any = 1;
    }
    if (status == ST_OK && any) {
        Err err;
        ERR_INIT(err);
        if (m->state == STEP_COMPLETE &&
            counted(m, &err, !checked_block(m, &err) || model_tune(m->block, params, &err))) {
            int names[CORE_MAX_PARAMETERS], count = 0;
            for (int k = 0; k < N_PARAMETERS; k++)
                if (touched[k]) names[count++] = k;
            qsort(names, (size_t)count, sizeof *names, by_name);
            char list[ERR_SIZE] = "";
            size_t o = 0;
            for (int k = 0; k < count && o < sizeof list; k++)
                o += (size_t)snprintf(list + o, sizeof list - o, "%s'%s'", k ? ", " : "",
                                      PARAMS[names[k]].name);
            status = refuse(m, "parameters [%s]: %s", list, err.text);
        } else {
            if (m->state != STEP_COMPLETE) {
                model_free(m->block);
                m->block = NULL;
            }
            memcpy(m->params, params, sizeof params);
            m->outputs_valid = 0;
        }
    }
    if (status == ST_OK) status = apply_inputs(m, index, value, ninputs);
    free(index);
    free(value);
    return status;
}

/* -- FMU states ---------------------------------------------------------------------- */

static unsigned long long fnv1a(const unsigned char *p, size_t n)
{
    unsigned long long h = 0xcbf29ce484222325ULL;
    for (size_t i = 0; i < n; i++) h = (h ^ p[i]) * 0x100000001b3ULL;
    return h;
}

static int serialize(const Instance *m, Writer *w)
{
    Writer payload = {NULL, 0, 0, 0};
    w_int(&payload, m->state);
    w_real(&payload, m->start_time); /* not the stop time: it is the instance's (DESIGN 14) */
    w_real(&payload, m->time);
    for (int k = 0; k < N_INPUTS; k++) w_real(&payload, m->inputs[k]);
    for (int k = 0; k < N_PARAMETERS; k++) {
        if (PARAMS[k].type == 'R') w_real(&payload, m->params[k]);
        else if (PARAMS[k].type == 'I') w_int(&payload, (long long)m->params[k]);
        else w_bool(&payload, m->params[k] != 0.0);
    }
    w_bool(&payload, m->block != NULL);
    if (m->block) model_save(m->block, &payload);
    w_bytes(w, STATE_MAGIC_TEXT, 8);
    w_u64(w, STATE_FORMAT);
    w_u64(w, strlen(MODEL_GUID));
    w_bytes(w, MODEL_GUID, strlen(MODEL_GUID));
    w_u64(w, payload.size);
    w_bytes(w, payload.data, payload.size);
    int failed = payload.failed || w->failed;
    free(payload.data);
    if (!failed) w_u64(w, fnv1a(w->data, w->size));
    return failed || w->failed ? -1 : 0;
}

/* Check serialized bytes item by item and, if `into`, restore them into it (then
 * also the outputs of the restored inputs must be finite, as base.py checks). */
static int restore(Instance *into, const unsigned char *data, size_t size, Err *err)
{
    size_t guid_len = strlen(MODEL_GUID), head = 8 + 8 + 8 + guid_len + 8;
    if (size < 24 || memcmp(data, STATE_MAGIC_TEXT, 8) != 0)
        return err_set(err, "the %lu bytes are not a serialized state of this FMU",
                       (unsigned long)size);
    unsigned long long format = le_u64(data + 8);
    if (format != STATE_FORMAT && format != STATE_FORMAT_WITH_STOP)
        return err_set(err, "the state has format %llu, not %d", format, STATE_FORMAT);
    unsigned long long stored = le_u64(data + 16);
    if (size < 24 + 16 || stored > size - 24 - 16) /* the guid, two u64 after it */
        return err_set(err, "the state has %lu bytes, its header announces more",
                       (unsigned long)size);
    if (stored != guid_len || memcmp(data + 24, MODEL_GUID, guid_len) != 0)
        return err_set(err, "the state was saved by another FMU or build (guid %.*s; this FMU "
                            "has guid %s)", (int)(stored < 64 ? stored : 64),
                       (const char *)data + 24, MODEL_GUID);
    unsigned long long payload = le_u64(data + 24 + guid_len);
    if (payload != size - head - 8)
        return err_set(err, "the state has %lu bytes, its header announces %llu",
                       (unsigned long)size, (unsigned long long)(head + 8 + payload));
    if (le_u64(data + size - 8) != fnv1a(data, size - 8))
        return err_set(err, "the state is corrupted (its checksum does not match)");
    Reader r = {data + head, (size_t)payload, 0, err};
    long long state, v;
    int has_stop = 0, has_block;
    double start, stop = 0.0, now, inputs[CORE_MAX_INPUTS], params[CORE_MAX_PARAMETERS];
    double outputs[CORE_MAX_OUTPUTS];
    memset(inputs, 0, sizeof inputs); /* the room past the model's counts too: copied whole */
    memset(params, 0, sizeof params);
    memset(outputs, 0, sizeof outputs);
    if (r_int(&r, INSTANTIATED, TERMINATED, &state, "fmi_state") ||
        r_real(&r, &start, "start_time"))
        return -1;
    if (format == STATE_FORMAT_WITH_STOP &&      /* read, and left: the instance keeps its own */
        (r_bool(&r, &has_stop, "has_stop") || r_real(&r, &stop, "stop_time")))
        return -1;
    if (r_real(&r, &now, "time")) return -1;
    for (int k = 0; k < N_INPUTS; k++)
        if (r_real(&r, &inputs[k], "inputs[%d]", k)) return -1;
    for (int k = 0; k < N_PARAMETERS; k++) {
        const Param *p = &PARAMS[k];
        int b;
        if (p->type == 'R' && r_real(&r, &params[k], "parameters.%s", p->name)) return -1;
        if (p->type == 'B') {
            if (r_bool(&r, &b, "parameters.%s", p->name)) return -1;
            params[k] = b;
        }
        if (p->type == 'I') {
            if (r_int(&r, -2147483648LL, 2147483647LL, &v, "parameters.%s", p->name)) return -1;
            if (v < p->min || v > p->max)
                return err_set(err, "parameter %s must be in [%.0f, %.0f], got %lld", p->name,
                               p->min, p->max, v);
            params[k] = (double)v;
        }
    }
    if (r_bool(&r, &has_block, "has_block")) return -1;
    if (!has_block && state == STEP_COMPLETE)
        return err_set(err, "a state in %s needs the block's state", LAYER.state_names[state]);
    ModelBlock *block = has_block ? model_new(params, start, err) : NULL;
    if (has_block &&
        (!block || model_load(block, &r, now) ||
         (into && evaluate(block, inputs, outputs, err)))) {
        model_free(block);
        return -1;
    }
    if (r.pos != r.size) {
        model_free(block);
        return err_set(err, "the state has %lu bytes after its last item",
                       (unsigned long)(r.size - r.pos));
    }
    if (!into) {
        model_free(block);
        return 0;
    }
    model_free(into->block);
    into->block = block;
    into->state = (int)state;
    into->start_time = start;
    into->time = now;
    memcpy(into->inputs, inputs, sizeof inputs);
    memcpy(into->params, params, sizeof params);
    memcpy(into->outputs, outputs, sizeof outputs);
    into->outputs_valid = block != NULL;
    return 0;
}

/* The state of handle *handle (a live state of m, overwritten) or a new one; `data`
 * (malloc'd) is its content, and is freed if the call is refused. */
static int store(Instance *m, void **handle, unsigned char *data, size_t size)
{
    SavedState *s = saved(m, *handle);
    if (!s) {
        if (grow((void **)&m->states, &m->cap_states, m->nstates + 1, sizeof *m->states)) {
            free(data);
            return refuse(m, "out of memory for an FMU state");
        }
        s = &m->states[m->nstates++];
        do s->token = m->state_key + ++m->state_serial;
        while (s->token == 0);
        s->data = NULL;
        *handle = (void *)(uintptr_t)s->token;
    }
    free(s->data);
    s->data = data;
    s->size = size;
    return ST_OK;
}

/* ST_OK if *handle is NULL (a new state) or a live state of m (overwritten). */
static int reusable(const Instance *m, void *const *handle, const char *call)
{
    if (!handle) return refuse(m, "%s: NULL FMUstate pointer", call);
    if (*handle && !saved(m, *handle))
        return refuse(m, "%s: *FMUstate %p is not a live FMU state of this instance (NULL asks "
                         "for a new one)", call, *handle);
    return ST_OK;
}

/* The live state s of m, else a refusal of `call` that says why. */
#define LIVE_STATE(s, handle, call)                                                          \
    SavedState *s = saved(m, handle);                                                        \
    if (!s)                                                                                  \
        return handle ? refuse(m, "%s: FMU state %p is not a live state of this instance "  \
                                  "(freed, or never given by it)", call, handle)             \
                      : refuse(m, "%s: NULL FMU state", call)

/* -- instances ---------------------------------------------------------------------- */

unsigned long long core_work(const void *c)
{
    const Instance *m = core_instance(c, NULL);
    return m ? m->work : 0;
}

static void defaults(Instance *m)
{
    model_free(m->block);
    m->block = NULL;
    m->state = INSTANTIATED;
    m->start_time = m->time = m->stop_time = 0.0;
    m->has_stop = m->outputs_valid = 0;
    m->work = 0;
    for (int k = 0; k < N_INPUTS; k++) m->inputs[k] = 0.0;
    for (int k = 0; k < N_PARAMETERS; k++) m->params[k] = PARAMS[k].start;
}

int core_token_ok(const char *token, HostLogger logger, void *env, const char *name,
                  const char *call, const char *what, const char *attribute)
{
    if (token && strcmp(token, MODEL_GUID) == 0) return 0;
    char text[ERR_SIZE];
    snprintf(text, sizeof text, "%s: wrong %s: the host passed %s%.200s%s, but this FMU's "
             "modelDescription.xml has %s \"%s\"", call, what, token ? "\"" : "",
             token ? token : "NULL", token ? "\"" : "", attribute, MODEL_GUID);
    layer_log(logger, env, name, ST_ERROR, text);
    return -1;
}

Instance *core_new(const char *name, HostLogger logger, void *env, int logging_on,
                   const char *call)
{
    Instance *m = (Instance *)calloc(1, sizeof *m);
    size_t len = strlen(name);
    char *copy = (char *)malloc(len + 1);
    int listed = 0;
    if (m && copy) {
        memcpy(copy, name, len + 1);
        m->name = copy;
        m->logger = logger;
        m->env = env;
        m->logging_on = logging_on;
        m->magic = MAGIC;
        m->self = m;
        m->seal = seal_of(m);
        defaults(m);
        lock();
        m->state_key = mix64((unsigned long long)(uintptr_t)m ^
                             mix64(++g_reg.made ^ (unsigned long long)(uintptr_t)&g_reg));
        listed = enlist(m) == 0;
        unlock();
    }
    if (!listed) {
        free(m);
        free(copy);
        char text[200];
        snprintf(text, sizeof text, "%s: out of memory", call);
        layer_log(logger, env, name, ST_ERROR, text);
        return NULL;
    }
    return m;
}

void core_free(Instance *m)
{
    lock();
    delist(m);
    unlock();
    free_states(m);
    model_free(m->block);
    free(m->name);
    m->magic = m->seal = 0; /* no later copy of the binary adopts it */
    m->self = NULL;
    free(m);
}

/* -- the life cycle ------------------------------------------------------------------ */

int core_setup(Instance *m, double start_time, int has_stop, double stop_time)
{
    if (!isfin(start_time)) return refuse(m, "start time must be finite, got %s", R(start_time));
    if (has_stop && !(isfin(stop_time) && stop_time >= start_time))
        return refuse(m, "stop time %s must be finite and not before the start time %s",
                      R(stop_time), R(start_time));
    m->start_time = m->time = start_time;
    m->has_stop = has_stop != 0;
    m->stop_time = m->has_stop ? stop_time : 0.0;
    model_free(m->block);
    m->block = NULL;
    m->outputs_valid = 0;
    return ST_OK;
}

int core_enter_initialization(Instance *m, const char *call)
{
    if (core_require(m, call, INSTANTIATED, INSTANTIATED)) return ST_ERROR;
    m->state = INITIALIZATION;
    return ST_OK;
}

int core_exit_initialization(Instance *m, const char *call)
{
    Err err;
    ERR_INIT(err);
    if (core_require(m, call, INITIALIZATION, INITIALIZATION)) return ST_ERROR;
    if (counted(m, &err, current_outputs(m, &err))) /* a valid block, finite outputs */
        return refused(m, &err);
    m->state = STEP_COMPLETE;
    return ST_OK;
}

void core_reset(Instance *m) { defaults(m); }

int core_do_step(Instance *m, const char *call, double t, double h)
{
    if (m->state != STEP_COMPLETE &&
        core_require(m, call, STEP_COMPLETE, STEP_COMPLETE) != ST_OK)
        return ST_ERROR;
    if (!(isfin(h) && h > 0.0))
        return refuse(m, "communication step size must be finite and > 0, got %s", R(h));
    if (!is_close(t, m->time))
        return refuse(m, "currentCommunicationPoint %s is not the FMU's current time %s", R(t),
                      R(m->time));
    double t_next = t + h;
    if (m->has_stop && t_next > m->stop_time + time_tolerance(m->stop_time))
        return refuse(m, "the step from %s by %s ends at %s, after the stop time %s given to "
                         "%s", R(t), R(h), R(t_next), R(m->stop_time), LAYER.setup_call);
    if (!isfin(t_next))
        return refuse(m, "the step from %s by %s ends at a non-finite time", R(t), R(h));
    Err err;
    ERR_INIT(err);
    /* the outputs, if evaluated for these inputs at t, are the step's (no second QP) */
    if (counted(m, &err, !checked_block(m, &err) ||
                             model_step(m->block, t, h, m->inputs,
                                        m->outputs_valid ? m->outputs : NULL, &err)))
        return refused(m, &err);
    m->time = t_next;
    m->outputs_valid = 0;
    return ST_OK;
}

/* -- values of a type without variables ------------------------------------------------ */

int core_no_variables(const Instance *m, const unsigned *vr, size_t n, const void *values,
                      const char *type_name, const char *call)
{
    if (n > 0 && (!vr || !values)) return refuse(m, "%s: NULL array argument", call);
    return n ? check_references(m, vr, n, 'S', type_name) : ST_OK;
}

int core_settable(const Instance *m, size_t n, const char *call)
{
    if (n > 0 || m->state != TERMINATED) return ST_OK;
    return refuse(m, "%s: cannot set values: the FMU is terminated", call);
}

/* -- FMU states ------------------------------------------------------------------------- */

int core_get_state(Instance *m, void **handle, const char *call)
{
    if (reusable(m, handle, call)) return ST_ERROR;
    Writer w = {NULL, 0, 0, 0};
    if (serialize(m, &w)) {
        free(w.data);
        return refuse(m, "%s: the FMU state could not be written (out of memory, or a "
                         "wrapped plant FMU could not save its own)", call);
    }
    return store(m, handle, w.data, w.size);
}

int core_set_state(Instance *m, void *handle, const char *call)
{
    LIVE_STATE(s, handle, call);
    Err err;
    ERR_INIT(err);
    if (counted(m, &err, restore(m, s->data, s->size, &err)))
        return refuse(m, "invalid FMU state: %s", err.text);
    return ST_OK;
}

int core_free_state(Instance *m, void **handle, const char *call)
{
    if (!handle || !*handle) return ST_OK;
    LIVE_STATE(s, *handle, call);
    free(s->data);
    *s = m->states[--m->nstates];
    *handle = NULL;
    return ST_OK;
}

int core_state_size(Instance *m, void *handle, size_t *size, const char *call)
{
    LIVE_STATE(s, handle, call);
    if (!size) return refuse(m, "%s: NULL size pointer", call);
    *size = s->size;
    return ST_OK;
}

int core_serialize(Instance *m, void *handle, unsigned char *bytes, size_t size,
                   const char *call)
{
    LIVE_STATE(s, handle, call);
    if (!bytes && size > 0) return refuse(m, "%s: NULL buffer", call);
    if (size < s->size)
        return refuse(m, "%s: buffer of %lu bytes too small (%lu needed)", call,
                      (unsigned long)size, (unsigned long)s->size);
    memcpy(bytes, s->data, s->size);
    return ST_OK;
}

int core_deserialize(Instance *m, const unsigned char *bytes, size_t size, void **handle,
                     const char *call)
{
    Err err;
    ERR_INIT(err);
    if (reusable(m, handle, call)) return ST_ERROR;
    if (!bytes && size > 0) return refuse(m, "%s: NULL argument", call);
    if (counted(m, &err, restore(NULL, bytes, size, &err)))
        return refuse(m, "cannot deserialise the FMU state: %s", err.text);
    unsigned char *copy = (unsigned char *)malloc(size); /* size >= 24: restore checked it */
    if (!copy) return refuse(m, "%s: out of memory", call);
    memcpy(copy, bytes, size);
    return store(m, handle, copy, size);
}
