/*
 * fmi2_layer.c -- the one FMI 2.0 co-simulation layer of every native FMU
 * (fmi2_layer.h), the C twin of components/runtime/slaves/base.py and
 * saved_state.py: same state machine, same checks, same messages.
 *
 * An instance holds no pointer into this library (only heap data and the
 * host's callbacks), so it survives a dlclose/dlopen of the binary between
 * instances; nothing is global, so instances may run on different threads.
 */
#include <math.h>
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "fmi2Functions.h"
#include "fmi2_layer.h"
#include "model.h"
#include "model_interface.h"

#define N_VARIABLES (N_INPUTS + N_OUTPUTS + N_PARAMETERS)
#define ROOM(n) ((n) > 0 ? (n) : 1)
#define MAGIC 0x1D0BF022u
#define STATE_MAGIC 0x5A7EF022u
#define IS_INPUT(vr) is_input(vr)
#define IS_OUTPUT(vr) is_output(vr)

typedef struct {
    const char *name;
    char type, tunable;
    double start, min, max;
} Param;

#define INPUT_NAME(name, ft) name,
#define INPUT_FT(name, ft) ft,
#define OUTPUT_NAME(name) name,
#define PARAM_ROW(name, type, tunable, start, min, max) {name, type, tunable, start, min, max},
static const char *const INPUT_NAMES[] = {MODEL_INPUTS(INPUT_NAME) NULL};
static const int FEEDTHROUGH[] = {MODEL_INPUTS(INPUT_FT) 0};
static const char *const OUTPUT_NAMES[] = {MODEL_OUTPUTS(OUTPUT_NAME) NULL};
static const Param PARAMS[] = {MODEL_PARAMETERS(PARAM_ROW){NULL, 0, 0, 0.0, 0.0, 0.0}};

enum { INSTANTIATED, INITIALIZATION, STEP_COMPLETE, TERMINATED };
static const char *const STATE_NAMES[] = {"instantiated", "initializationMode", "stepComplete",
                                          "terminated"};

typedef struct {
    unsigned magic;
    char *name;
    fmi2CallbackLogger logger;
    fmi2ComponentEnvironment env;
    int logging_on, state, has_stop, outputs_valid;
    double start_time, stop_time, time;
    double inputs[ROOM(N_INPUTS)], params[ROOM(N_PARAMETERS)], outputs[ROOM(N_OUTPUTS)];
    ModelBlock *block;
    unsigned long long work; /* since fmi2Instantiate or fmi2Reset: idobfuzzy_work */
} Instance;

typedef struct {
    unsigned magic;
    size_t size;
    unsigned char *data;
} SavedState;

/* through variables: N_INPUTS may be 0, and `vr < 0` would warn (-Wtype-limits) */
static int is_input(fmi2ValueReference vr)
{
    const unsigned long long n = N_INPUTS;
    return vr < n;
}

static int is_output(fmi2ValueReference vr)
{
    const unsigned long long n = N_INPUTS + N_OUTPUTS;
    return !is_input(vr) && vr < n;
}

/* -- logging ------------------------------------------------------------------ */

static void say(fmi2CallbackLogger logger, fmi2ComponentEnvironment env, const char *name,
                fmi2Status status, const char *text)
{
    if (!logger) return;
    char escaped[2 * ERR_SIZE + 64]; /* the logger's message is a printf format */
    size_t o = 0;
    for (const char *p = text; *p && o + 2 < sizeof escaped; p++) {
        if (*p == '%') escaped[o++] = '%';
        escaped[o++] = *p;
    }
    escaped[o] = '\0';
    logger(env, name, status, status == fmi2Error ? "logStatusError" : "logStatusDiscard",
           escaped);
}

static fmi2Status refuse(const Instance *m, const char *fmt, ...)
{
    Err e;
    va_list ap;
    va_start(ap, fmt);
    vsnprintf(e.text, sizeof e.text, fmt, ap);
    va_end(ap);
    say(m->logger, m->env, m->name, fmi2Error, e.text);
    return fmi2Error;
}

static fmi2Status refused(const Instance *m, const Err *e)
{
    say(m->logger, m->env, m->name, fmi2Error, e->text);
    return fmi2Error;
}

static Instance *instance(fmi2Component c)
{
    Instance *m = (Instance *)c;
    return m && m->magic == MAGIC ? m : NULL;
}

/* `rc` of a model call that worked on `e`: its work units go to the instance's total. */
static int counted(Instance *m, const Err *e, int rc)
{
    m->work += e->work;
    return rc;
}

#define ENTER(c)                              \
    Instance *m = instance(c);                \
    if (!m) return fmi2Error

static fmi2Status require(const Instance *m, const char *call, int a, int b)
{
    if (m->state == a || m->state == b) return fmi2OK;
    if (a == b)
        return refuse(m, "%s is not allowed in state %s (allowed in: %s)", call,
                      STATE_NAMES[m->state], STATE_NAMES[a]);
    return refuse(m, "%s is not allowed in state %s (allowed in: %s, %s)", call,
                  STATE_NAMES[m->state], STATE_NAMES[a], STATE_NAMES[b]);
}

/* -- values ----------------------------------------------------------------------- */

static char kind_of(fmi2ValueReference vr)
{
    return IS_INPUT(vr) || IS_OUTPUT(vr) ? 'R' : PARAMS[vr - N_INPUTS - N_OUTPUTS].type;
}

static const char *name_of(fmi2ValueReference vr)
{
    if (IS_INPUT(vr)) return INPUT_NAMES[vr];
    if (IS_OUTPUT(vr)) return OUTPUT_NAMES[vr - N_INPUTS];
    return PARAMS[vr - N_INPUTS - N_OUTPUTS].name;
}

static const char *python_kind(char type)
{
    return type == 'R' ? "float" : type == 'I' ? "int" : type == 'B' ? "bool" : "str";
}

static fmi2Status check_references(const Instance *m, const fmi2ValueReference *vr, size_t n,
                                   char type)
{
    for (size_t i = 0; i < n; i++)
        if (vr[i] >= N_VARIABLES) return refuse(m, "unknown value reference %u", vr[i]);
    for (size_t i = 0; i < n; i++)
        if (kind_of(vr[i]) != type)
            return refuse(m, "value reference %u (%s) is a %s, not a %s", vr[i], name_of(vr[i]),
                          python_kind(kind_of(vr[i])), python_kind(type));
    return fmi2OK;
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
                            "fmi2EnterInitializationMode first)");
    ModelBlock *b = checked_block(m, err);
    if (!b || evaluate(b, m->inputs, m->outputs, err)) return -1;
    m->outputs_valid = 1;
    return 0;
}

static fmi2Status get_values(Instance *m, const fmi2ValueReference *vr, size_t n, char type,
                             void *values, const char *call)
{
    if (n > 0 && (!vr || !values)) return refuse(m, "%s: NULL array argument", call);
    if (n == 0) return fmi2OK;
    if (check_references(m, vr, n, type) != fmi2OK) return fmi2Error;
    for (size_t i = 0; i < n; i++)
        if (IS_OUTPUT(vr[i])) {
            Err err;
            ERR_INIT(err);
            if (counted(m, &err, current_outputs(m, &err))) return refused(m, &err);
            break;
        }
    for (size_t i = 0; i < n; i++) {
        fmi2ValueReference r = vr[i];
        double v = IS_INPUT(r) ? m->inputs[r]
                   : IS_OUTPUT(r) ? m->outputs[r - N_INPUTS]
                                              : m->params[r - N_INPUTS - N_OUTPUTS];
        if (type == 'R') ((fmi2Real *)values)[i] = v;
        else if (type == 'I') ((fmi2Integer *)values)[i] = (fmi2Integer)v;
        else ((fmi2Boolean *)values)[i] = v != 0.0 ? fmi2True : fmi2False;
    }
    return fmi2OK;
}

static int by_name(const void *p, const void *q)
{
    return strcmp(PARAMS[*(const int *)p].name, PARAMS[*(const int *)q].name);
}

/* New inputs; a feedthrough input changes the outputs now, so they are
 * evaluated (and checked) before anything is applied. */
static fmi2Status apply_inputs(Instance *m, const int *index, const double *value, size_t n)
{
    int changed = 0, feedthrough = 0;
    double trial[ROOM(N_INPUTS)];
    memcpy(trial, m->inputs, sizeof trial);
    for (size_t i = 0; i < n; i++)
        if (value[i] != m->inputs[index[i]]) { /* against the inputs before the call */
            trial[index[i]] = value[i];
            changed = 1;
            feedthrough |= FEEDTHROUGH[index[i]];
        }
    if (!changed) return fmi2OK;
    ModelBlock *b = m->block ? m->block : buildable_block(m);
    if (b && feedthrough) {
        Err err;
        ERR_INIT(err);
        double out[ROOM(N_OUTPUTS)];
        if (counted(m, &err, evaluate(b, trial, out, &err))) return refused(m, &err);
        memcpy(m->outputs, out, sizeof out);
        m->outputs_valid = 1;
    } else if (!b || feedthrough) {
        m->outputs_valid = 0;
    }
    memcpy(m->inputs, trial, sizeof trial);
    return fmi2OK;
}

static fmi2Status set_values(Instance *m, const fmi2ValueReference *vr, size_t n, char type,
                             const void *values, const char *call)
{
    if (n > 0 && (!vr || !values)) return refuse(m, "%s: NULL array argument", call);
    if (n == 0) return fmi2OK;
    if (check_references(m, vr, n, type) != fmi2OK) return fmi2Error;
    if (m->state == TERMINATED) return refuse(m, "cannot set values: the FMU is terminated");
    double params[ROOM(N_PARAMETERS)];
    int touched[ROOM(N_PARAMETERS)] = {0}, any = 0;
    memcpy(params, m->params, sizeof params);
    int *index = (int *)malloc(n * sizeof *index);
    double *value = (double *)malloc(n * sizeof *value);
    size_t ninputs = 0;
    fmi2Status status = fmi2OK;
    if (!index || !value) status = refuse(m, "%s: out of memory", call);
    for (size_t i = 0; i < n && status == fmi2OK; i++) {
        fmi2ValueReference r = vr[i];
        double v = type == 'R' ? ((const fmi2Real *)values)[i]
                   : type == 'I' ? (double)((const fmi2Integer *)values)[i]
                                 : (((const fmi2Boolean *)values)[i] != fmi2False ? 1.0 : 0.0);
        if (IS_INPUT(r)) {
            if (!isfin(v)) status = refuse(m, "input %s must be finite, got %s", name_of(r), R(v));
            index[ninputs] = (int)r;
            value[ninputs++] = v;
            continue;
        }
        if (IS_OUTPUT(r)) {
            status = refuse(m, "%s is an output and cannot be set", name_of(r));
            continue;
        }
        int k = (int)(r - N_INPUTS - N_OUTPUTS);
        const Param *p = &PARAMS[k];
        if (m->state == STEP_COMPLETE && !p->tunable)
            status = refuse(m, "parameter %s is fixed and cannot change after "
                               "fmi2ExitInitializationMode", p->name);
        else if (p->type == 'R' && !isfin(v))
            status = refuse(m, "parameter %s must be finite, got %s", p->name, R(v));
        else if (p->type == 'I' && (v < p->min || v > p->max))
            status = refuse(m, "parameter %s must be in [%.0f, %.0f], got %.0f", p->name, p->min,
                            p->max, v);
        params[k] = v;
        touched[k] = 1;
        any = 1;
    }
    if (status == fmi2OK && any) {
        Err err;
        ERR_INIT(err);
        if (m->state == STEP_COMPLETE &&
            counted(m, &err, !checked_block(m, &err) || model_tune(m->block, params, &err))) {
            int names[ROOM(N_PARAMETERS)], count = 0;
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
    if (status == fmi2OK) status = apply_inputs(m, index, value, ninputs);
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
    w_real(&payload, m->start_time);
    w_bool(&payload, m->has_stop);
    w_real(&payload, m->has_stop ? m->stop_time : 0.0);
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
    if (le_u64(data + 8) != STATE_FORMAT)
        return err_set(err, "the state has format %llu, not %d", le_u64(data + 8), STATE_FORMAT);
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
    int has_stop, has_block;
    double start, stop, now, inputs[ROOM(N_INPUTS)], params[ROOM(N_PARAMETERS)];
    if (r_int(&r, INSTANTIATED, TERMINATED, &state, "fmi_state") ||
        r_real(&r, &start, "start_time") || r_bool(&r, &has_stop, "has_stop") ||
        r_real(&r, &stop, "stop_time") || r_real(&r, &now, "time"))
        return -1;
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
        return err_set(err, "a state in %s needs the block's state", STATE_NAMES[state]);
    ModelBlock *block = has_block ? model_new(params, start, err) : NULL;
    double outputs[ROOM(N_OUTPUTS)];
    if (has_block && (!block || model_load(block, &r) ||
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
    into->has_stop = has_stop;
    into->stop_time = stop;
    into->time = now;
    memcpy(into->inputs, inputs, sizeof inputs);
    memcpy(into->params, params, sizeof params);
    memcpy(into->outputs, outputs, sizeof outputs);
    into->outputs_valid = block != NULL;
    return 0;
}

static SavedState *saved(fmi2FMUstate s)
{
    SavedState *p = (SavedState *)s;
    return p && p->magic == STATE_MAGIC ? p : NULL;
}

/* Put `data` into *handle (reused if it is a state, else a new one). */
static fmi2Status store(const Instance *m, fmi2FMUstate *handle, unsigned char *data, size_t size)
{
    SavedState *s = saved(*handle);
    if (!s) {
        s = (SavedState *)calloc(1, sizeof *s);
        if (!s) {
            free(data);
            return refuse(m, "out of memory for an FMU state");
        }
        s->magic = STATE_MAGIC;
        *handle = s;
    }
    free(s->data);
    s->data = data;
    s->size = size;
    return fmi2OK;
}

/* -- common functions ------------------------------------------------------------ */

/* Not FMI: the work units the instance's bounded loops spent since fmi2Instantiate
 * or fmi2Reset (components/runtime/work.py), for tests; 0 for an unknown handle. */
FMI2_Export unsigned long long idobfuzzy_work(fmi2Component c)
{
    const Instance *m = instance(c);
    return m ? m->work : 0;
}

FMI2_Export const char *fmi2GetTypesPlatform(void) { return fmi2TypesPlatform; }

FMI2_Export const char *fmi2GetVersion(void) { return fmi2Version; }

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

FMI2_Export fmi2Component fmi2Instantiate(fmi2String instanceName, fmi2Type fmuType,
                                          fmi2String fmuGUID, fmi2String fmuResourceLocation,
                                          const fmi2CallbackFunctions *functions,
                                          fmi2Boolean visible, fmi2Boolean loggingOn)
{
    (void)fmuResourceLocation;
    (void)visible;
    fmi2CallbackLogger logger = functions ? functions->logger : NULL;
    fmi2ComponentEnvironment env = functions ? functions->componentEnvironment : NULL;
    const char *name = instanceName ? instanceName : "";
    char text[ERR_SIZE];
    if (fmuType != fmi2CoSimulation) {
        say(logger, env, name, fmi2Error, "fmi2Instantiate: this FMU supports only fmi2CoSimulation");
        return NULL;
    }
    if (!fmuGUID || strcmp(fmuGUID, MODEL_GUID) != 0) {
        snprintf(text, sizeof text, "fmi2Instantiate: wrong GUID: the host passed %s%.200s%s, but "
                 "this FMU's modelDescription.xml has guid \"%s\"", fmuGUID ? "\"" : "",
                 fmuGUID ? fmuGUID : "NULL", fmuGUID ? "\"" : "", MODEL_GUID);
        say(logger, env, name, fmi2Error, text);
        return NULL;
    }
    Instance *m = (Instance *)calloc(1, sizeof *m);
    size_t len = strlen(name);
    char *copy = (char *)malloc(len + 1);
    if (!m || !copy) {
        free(m);
        free(copy);
        say(logger, env, name, fmi2Error, "fmi2Instantiate: out of memory");
        return NULL;
    }
    memcpy(copy, name, len + 1);
    m->magic = MAGIC;
    m->name = copy;
    m->logger = logger;
    m->env = env;
    m->logging_on = loggingOn != fmi2False;
    defaults(m);
    return m;
}

FMI2_Export void fmi2FreeInstance(fmi2Component c)
{
    Instance *m = instance(c);
    if (!m) return;
    model_free(m->block);
    free(m->name);
    m->magic = 0;
    free(m);
}

FMI2_Export fmi2Status fmi2SetDebugLogging(fmi2Component c, fmi2Boolean loggingOn, size_t n,
                                           const fmi2String categories[])
{
    ENTER(c);
    (void)n;
    (void)categories;
    m->logging_on = loggingOn != fmi2False;
    return fmi2OK;
}

FMI2_Export fmi2Status fmi2SetupExperiment(fmi2Component c, fmi2Boolean toleranceDefined,
                                           fmi2Real tolerance, fmi2Real startTime,
                                           fmi2Boolean stopTimeDefined, fmi2Real stopTime)
{
    ENTER(c);
    (void)toleranceDefined;
    (void)tolerance;
    if (require(m, "fmi2SetupExperiment", INSTANTIATED, INSTANTIATED)) return fmi2Error;
    if (!isfin(startTime)) return refuse(m, "start time must be finite, got %s", R(startTime));
    if (stopTimeDefined && !(isfin(stopTime) && stopTime >= startTime))
        return refuse(m, "stop time %s must be finite and not before the start time %s",
                      R(stopTime), R(startTime));
    m->start_time = m->time = startTime;
    m->has_stop = stopTimeDefined != fmi2False;
    m->stop_time = m->has_stop ? stopTime : 0.0;
    model_free(m->block);
    m->block = NULL;
    m->outputs_valid = 0;
    return fmi2OK;
}

FMI2_Export fmi2Status fmi2EnterInitializationMode(fmi2Component c)
{
    ENTER(c);
    if (require(m, "fmi2EnterInitializationMode", INSTANTIATED, INSTANTIATED)) return fmi2Error;
    m->state = INITIALIZATION;
    return fmi2OK;
}

FMI2_Export fmi2Status fmi2ExitInitializationMode(fmi2Component c)
{
    ENTER(c);
    Err err;
    ERR_INIT(err);
    if (require(m, "fmi2ExitInitializationMode", INITIALIZATION, INITIALIZATION)) return fmi2Error;
    if (counted(m, &err, current_outputs(m, &err))) /* a valid block, finite outputs */
        return refused(m, &err);
    m->state = STEP_COMPLETE;
    return fmi2OK;
}

FMI2_Export fmi2Status fmi2Terminate(fmi2Component c)
{
    ENTER(c);
    if (require(m, "fmi2Terminate", STEP_COMPLETE, INITIALIZATION)) return fmi2Error;
    m->state = TERMINATED;
    return fmi2OK;
}

FMI2_Export fmi2Status fmi2Reset(fmi2Component c)
{
    ENTER(c);
    defaults(m);
    return fmi2OK;
}

/* -- getting and setting values ------------------------------------------------------- */

FMI2_Export fmi2Status fmi2GetReal(fmi2Component c, const fmi2ValueReference vr[], size_t nvr,
                                   fmi2Real value[])
{
    ENTER(c);
    if (nvr && vr && value && m->outputs_valid) { /* the master's every step: outputs only */
        size_t i = 0;
        while (i < nvr && IS_OUTPUT(vr[i])) i++;
        if (i == nvr) {
            for (i = 0; i < nvr; i++) value[i] = m->outputs[vr[i] - N_INPUTS];
            return fmi2OK;
        }
    }
    return get_values(m, vr, nvr, 'R', value, "fmi2GetReal");
}

FMI2_Export fmi2Status fmi2GetInteger(fmi2Component c, const fmi2ValueReference vr[],
                                      size_t nvr, fmi2Integer value[])
{
    ENTER(c);
    return get_values(m, vr, nvr, 'I', value, "fmi2GetInteger");
}

FMI2_Export fmi2Status fmi2GetBoolean(fmi2Component c, const fmi2ValueReference vr[],
                                      size_t nvr, fmi2Boolean value[])
{
    ENTER(c);
    return get_values(m, vr, nvr, 'B', value, "fmi2GetBoolean");
}

FMI2_Export fmi2Status fmi2GetString(fmi2Component c, const fmi2ValueReference vr[],
                                     size_t nvr, fmi2String value[])
{
    ENTER(c);
    if (nvr > 0 && (!vr || !value)) return refuse(m, "fmi2GetString: NULL array argument");
    return nvr ? check_references(m, vr, nvr, 'S') : fmi2OK; /* no String variables */
}

FMI2_Export fmi2Status fmi2SetReal(fmi2Component c, const fmi2ValueReference vr[], size_t nvr,
                                   const fmi2Real value[])
{
    ENTER(c);
    return set_values(m, vr, nvr, 'R', value, "fmi2SetReal");
}

FMI2_Export fmi2Status fmi2SetInteger(fmi2Component c, const fmi2ValueReference vr[],
                                      size_t nvr, const fmi2Integer value[])
{
    ENTER(c);
    return set_values(m, vr, nvr, 'I', value, "fmi2SetInteger");
}

FMI2_Export fmi2Status fmi2SetBoolean(fmi2Component c, const fmi2ValueReference vr[],
                                      size_t nvr, const fmi2Boolean value[])
{
    ENTER(c);
    return set_values(m, vr, nvr, 'B', value, "fmi2SetBoolean");
}

FMI2_Export fmi2Status fmi2SetString(fmi2Component c, const fmi2ValueReference vr[],
                                     size_t nvr, const fmi2String value[])
{
    ENTER(c);
    if (nvr > 0 && (!vr || !value)) return refuse(m, "fmi2SetString: NULL array argument");
    return nvr ? check_references(m, vr, nvr, 'S') : fmi2OK;
}

/* -- FMU state functions ----------------------------------------------------------------- */

FMI2_Export fmi2Status fmi2GetFMUstate(fmi2Component c, fmi2FMUstate *FMUstate)
{
    ENTER(c);
    if (!FMUstate) return refuse(m, "fmi2GetFMUstate: NULL FMUstate pointer");
    Writer w = {NULL, 0, 0, 0};
    if (serialize(m, &w)) {
        free(w.data);
        return refuse(m, "fmi2GetFMUstate: out of memory");
    }
    return store(m, FMUstate, w.data, w.size);
}

FMI2_Export fmi2Status fmi2SetFMUstate(fmi2Component c, fmi2FMUstate FMUstate)
{
    ENTER(c);
    SavedState *s = saved(FMUstate);
    Err err;
    ERR_INIT(err);
    if (!s) return refuse(m, "fmi2SetFMUstate: invalid or freed FMU state");
    if (counted(m, &err, restore(m, s->data, s->size, &err)))
        return refuse(m, "invalid FMU state: %s", err.text);
    return fmi2OK;
}

FMI2_Export fmi2Status fmi2FreeFMUstate(fmi2Component c, fmi2FMUstate *FMUstate)
{
    ENTER(c);
    if (!FMUstate || !*FMUstate) return fmi2OK;
    SavedState *s = saved(*FMUstate);
    if (!s) return refuse(m, "fmi2FreeFMUstate: invalid or already freed FMU state");
    s->magic = 0;
    free(s->data);
    free(s);
    *FMUstate = NULL;
    return fmi2OK;
}

FMI2_Export fmi2Status fmi2SerializedFMUstateSize(fmi2Component c, fmi2FMUstate FMUstate,
                                                  size_t *size)
{
    ENTER(c);
    SavedState *s = saved(FMUstate);
    if (!s || !size)
        return refuse(m, "fmi2SerializedFMUstateSize: invalid FMU state or size pointer");
    *size = s->size;
    return fmi2OK;
}

FMI2_Export fmi2Status fmi2SerializeFMUstate(fmi2Component c, fmi2FMUstate FMUstate,
                                             fmi2Byte serializedState[], size_t size)
{
    ENTER(c);
    SavedState *s = saved(FMUstate);
    if (!s || (!serializedState && size > 0))
        return refuse(m, "fmi2SerializeFMUstate: invalid FMU state or buffer");
    if (size < s->size)
        return refuse(m, "fmi2SerializeFMUstate: buffer of %lu bytes too small (%lu needed)",
                      (unsigned long)size, (unsigned long)s->size);
    memcpy(serializedState, s->data, s->size);
    return fmi2OK;
}

FMI2_Export fmi2Status fmi2DeSerializeFMUstate(fmi2Component c, const fmi2Byte serializedState[],
                                               size_t size, fmi2FMUstate *FMUstate)
{
    ENTER(c);
    Err err;
    ERR_INIT(err);
    if (!FMUstate || (!serializedState && size > 0))
        return refuse(m, "fmi2DeSerializeFMUstate: NULL argument");
    if (counted(m, &err, restore(NULL, (const unsigned char *)serializedState, size, &err)))
        return refuse(m, "cannot deserialise the FMU state: %s", err.text);
    unsigned char *copy = (unsigned char *)malloc(size);
    if (!copy) return refuse(m, "fmi2DeSerializeFMUstate: out of memory");
    memcpy(copy, serializedState, size);
    return store(m, FMUstate, copy, size);
}

/* -- unsupported ---------------------------------------------------------------------- */

#define UNSUPPORTED(call)                                            \
    ENTER(c);                                                        \
    return refuse(m, call " is not supported by this FMU")

FMI2_Export fmi2Status fmi2GetDirectionalDerivative(fmi2Component c,
                                                    const fmi2ValueReference vUnknown_ref[],
                                                    size_t nUnknown,
                                                    const fmi2ValueReference vKnown_ref[],
                                                    size_t nKnown, const fmi2Real dvKnown[],
                                                    fmi2Real dvUnknown[])
{
    (void)vUnknown_ref, (void)nUnknown, (void)vKnown_ref, (void)nKnown, (void)dvKnown,
        (void)dvUnknown;
    UNSUPPORTED("fmi2GetDirectionalDerivative");
}

FMI2_Export fmi2Status fmi2SetRealInputDerivatives(fmi2Component c, const fmi2ValueReference vr[],
                                                   size_t nvr, const fmi2Integer order[],
                                                   const fmi2Real value[])
{
    (void)vr, (void)nvr, (void)order, (void)value;
    UNSUPPORTED("fmi2SetRealInputDerivatives");
}

FMI2_Export fmi2Status fmi2GetRealOutputDerivatives(fmi2Component c, const fmi2ValueReference vr[],
                                                    size_t nvr, const fmi2Integer order[],
                                                    fmi2Real value[])
{
    (void)vr, (void)nvr, (void)order, (void)value;
    UNSUPPORTED("fmi2GetRealOutputDerivatives");
}

FMI2_Export fmi2Status fmi2CancelStep(fmi2Component c) { UNSUPPORTED("fmi2CancelStep"); }

/* -- stepping and status --------------------------------------------------------------- */

FMI2_Export fmi2Status fmi2DoStep(fmi2Component c, fmi2Real currentCommunicationPoint,
                                  fmi2Real communicationStepSize,
                                  fmi2Boolean noSetFMUStatePriorToCurrentPoint)
{
    ENTER(c);
    (void)noSetFMUStatePriorToCurrentPoint;
    double t = currentCommunicationPoint, h = communicationStepSize;
    if (m->state != STEP_COMPLETE &&
        require(m, "fmi2DoStep", STEP_COMPLETE, STEP_COMPLETE) != fmi2OK)
        return fmi2Error;
    if (!(isfin(h) && h > 0.0))
        return refuse(m, "communication step size must be finite and > 0, got %s", R(h));
    if (!is_close(t, m->time))
        return refuse(m, "currentCommunicationPoint %s is not the FMU's current time %s", R(t),
                      R(m->time));
    double t_next = t + h;
    if (m->has_stop && t_next > m->stop_time + time_tolerance(m->stop_time))
        return refuse(m, "the step from %s by %s ends at %s, after the stop time %s given to "
                         "fmi2SetupExperiment", R(t), R(h), R(t_next), R(m->stop_time));
    if (!isfin(t_next))
        return refuse(m, "the step from %s by %s ends at a non-finite time", R(t), R(h));
    Err err;
    ERR_INIT(err);
    if (counted(m, &err, !checked_block(m, &err) || model_step(m->block, t, h, m->inputs, &err)))
        return refused(m, &err);
    m->time = t_next;
    m->outputs_valid = 0;
    return fmi2OK;
}

FMI2_Export fmi2Status fmi2GetStatus(fmi2Component c, const fmi2StatusKind s, fmi2Status *value)
{
    ENTER(c);
    (void)value;
    char text[200];
    snprintf(text, sizeof text, "fmi2GetStatus: status kind %d is not available (fmi2DoStep "
             "never returns fmi2Pending)", (int)s);
    say(m->logger, m->env, m->name, fmi2Discard, text);
    return fmi2Discard;
}

static fmi2Status unavailable(const Instance *m, const char *call, int kind)
{
    char text[200];
    snprintf(text, sizeof text, "%s: status kind %d is not available", call, kind);
    say(m->logger, m->env, m->name, fmi2Discard, text);
    return fmi2Discard;
}

FMI2_Export fmi2Status fmi2GetRealStatus(fmi2Component c, const fmi2StatusKind s, fmi2Real *value)
{
    ENTER(c);
    if (s == fmi2LastSuccessfulTime && value) {
        *value = m->time;
        return fmi2OK;
    }
    return unavailable(m, "fmi2GetRealStatus", (int)s);
}

FMI2_Export fmi2Status fmi2GetIntegerStatus(fmi2Component c, const fmi2StatusKind s,
                                            fmi2Integer *value)
{
    ENTER(c);
    (void)value;
    return unavailable(m, "fmi2GetIntegerStatus", (int)s);
}

FMI2_Export fmi2Status fmi2GetBooleanStatus(fmi2Component c, const fmi2StatusKind s,
                                            fmi2Boolean *value)
{
    ENTER(c);
    if (s == fmi2Terminated && value) { /* a step is never discarded */
        *value = fmi2False;
        return fmi2OK;
    }
    return unavailable(m, "fmi2GetBooleanStatus", (int)s);
}

FMI2_Export fmi2Status fmi2GetStringStatus(fmi2Component c, const fmi2StatusKind s,
                                           fmi2String *value)
{
    ENTER(c);
    (void)value;
    return unavailable(m, "fmi2GetStringStatus", (int)s);
}
