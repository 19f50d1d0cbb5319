/*
 * wrapper.c -- WrappedPlant (components/native/wrapper.py): a plant FMU from another
 * tool inside an FMU with the GrindingCircuit's ports (DESIGN section 4), so that the
 * loop's disturbances and noise enter as they do in our plant:
 *
 *   v = u + d_in   (set on the plant FMU's inputs before each of its steps)
 *   y = yp + d_out (yp: the plant FMU's outputs at the current communication point)
 *   y_meas = y + n
 *
 * The plant FMU lies under resources/ (wrapped.h: its folder, identifier, GUID and the
 * value references of u1 u2 y1 y2); each block loads its binary (dlopen), instantiates
 * and initialises it at the block's start time, and frees it with the block. Its
 * outputs must not depend on its inputs at the same instant (checked when the wrapper
 * is built), so y needs no call into it. A step saves the plant FMU's state first and
 * puts it back if the plant FMU refuses the step, so a refused step changes nothing;
 * the FMU state of the wrapper holds the plant FMU's serialized state. Linux only (the
 * wrapper is built on the machine that runs it).
 */
#define _GNU_SOURCE /* dladdr */
#include <dlfcn.h>
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "fmi2FunctionTypes.h"
#include "model.h"
#include "model_interface.h"

#if OUT_y1 != 0 || OUT_y2 != 1 || OUT_y1_meas != 2 || OUT_y2_meas != 3
#error "plant_outputs (support.c) writes y1, y2, y1_meas, y2_meas in this order"
#endif
#include "wrapped.h"

#define PATH_SIZE 4096

/* the plant FMU's entry points the wrapper calls, in this order */
#define ENTRY_POINTS(X)                                                                    \
    X(Instantiate) X(FreeInstance) X(SetupExperiment) X(EnterInitializationMode)          \
        X(ExitInitializationMode) X(Terminate) X(GetReal) X(SetReal) X(DoStep)            \
            X(GetFMUstate) X(SetFMUstate) X(FreeFMUstate) X(SerializedFMUstateSize)       \
                X(SerializeFMUstate) X(DeSerializeFMUstate)

struct ModelBlock {
    void *library;
#define FIELD(name) fmi2##name##TYPE *name;
    ENTRY_POINTS(FIELD)
#undef FIELD
    fmi2Component plant;
    fmi2CallbackFunctions callbacks;
    double yp[2];
    char said[512];   /* the plant FMU's last warning or error during the current call */
    char broken[ERR_SIZE]; /* why the plant FMU takes no further call (fatal, a lost state) */
};

static const fmi2ValueReference U[2] = WRAPPED_U, Y[2] = WRAPPED_Y;

static void heard(fmi2ComponentEnvironment env, fmi2String instance, fmi2Status status,
                  fmi2String category, fmi2String message, ...)
{
    (void)instance, (void)category;
    ModelBlock *b = (ModelBlock *)env;
    if (status < fmi2Warning) return; /* what a refusal is blamed on: warnings and worse */
    va_list args;
    va_start(args, message);
    vsnprintf(b->said, sizeof b->said, message ? message : "", args);
    va_end(args);
}

/* -1 naming the plant FMU's call and status, with what it said */
static int plant_refused(ModelBlock *b, const char *call, fmi2Status status, Err *err)
{
    err_set(err, "the plant FMU %s: fmi2%s returned status %d%s%s", WRAPPED_IDENTIFIER, call,
            (int)status, b->said[0] ? ": " : "", b->said);
    if (status == fmi2Fatal) /* FMI 2.0: after fatal the instance takes no further call */
        snprintf(b->broken, sizeof b->broken, "%.900s", err->text);
    return -1;
}

/* one call into the plant FMU: its messages of this call only, a refusal named */
#define CALL(b, name, ...)                                                                 \
    do {                                                                                   \
        (b)->said[0] = '\0';                                                               \
        fmi2Status status_ = (b)->name(__VA_ARGS__);                                       \
        if (status_ > fmi2Warning) return plant_refused((b), #name, status_, err);         \
    } while (0)

/* -1 if the plant FMU can take no further call, saying why */
static int usable(const ModelBlock *b, Err *err)
{
    return b->broken[0] ? err_set(err, "WrappedPlant: the plant FMU takes no further call: %s",
                                  b->broken)
                        : 0;
}

/* the wrapper's root folder (its binary is <root>/binaries/linux64/<id>.so) into `root` */
static int wrapper_root(char *root, Err *err)
{
    Dl_info info;
    if (!dladdr((void *)wrapper_root, &info) || !info.dli_fname)
        return err_set(err, "cannot find the wrapper's own binary (dladdr)");
    /* the plant FMU holds a pointer to `heard` in this library: keep the library mapped
     * while it lives, even if the host unloads and reloads the wrapper (ecos does) */
    if (!dlopen(info.dli_fname, RTLD_LAZY | RTLD_NOLOAD | RTLD_NODELETE))
        return err_set(err, "cannot pin the wrapper's own binary: %s", dlerror());
    if (!realpath(info.dli_fname, root)) return err_set(err, "cannot resolve %s", info.dli_fname);
    for (int up = 0; up < 3; up++) { /* <id>.so, linux64, binaries */
        char *slash = strrchr(root, '/');
        if (!slash) return err_set(err, "the wrapper's binary %s is not inside an FMU", root);
        *slash = '\0';
    }
    return 0;
}

/* a file: URI of `path`, its bytes outside [A-Za-z0-9/._~-] percent-encoded */
static void file_uri(const char *path, char *uri, size_t size)
{
    size_t n = (size_t)snprintf(uri, size, "file://");
    for (const unsigned char *c = (const unsigned char *)path; *c && n + 4 < size; c++) {
        int plain = (*c >= 'A' && *c <= 'Z') || (*c >= 'a' && *c <= 'z') ||
                    (*c >= '0' && *c <= '9') || strchr("/._~-", *c);
        n += (size_t)(plain ? snprintf(uri + n, size - n, "%c", *c)
                            : snprintf(uri + n, size - n, "%%%02X", *c));
    }
}

static int load(ModelBlock *b, double t_start, Err *err)
{
    char root[PATH_SIZE], path[PATH_SIZE + 256], uri[3 * PATH_SIZE];
    if (wrapper_root(root, err)) return -1;
    snprintf(path, sizeof path, "%s/resources/%s/binaries/linux64/%s.so", root, WRAPPED_FOLDER,
             WRAPPED_IDENTIFIER);
#ifdef RTLD_DEEPBIND /* the plant's own fmi2 functions, even if the host loaded ours globally */
    b->library = dlopen(path, RTLD_NOW | RTLD_LOCAL | RTLD_DEEPBIND);
#else
    b->library = dlopen(path, RTLD_NOW | RTLD_LOCAL);
#endif
    if (!b->library) return err_set(err, "cannot load the plant FMU's binary: %s", dlerror());
#define RESOLVE(name)                                                                      \
    b->name = (fmi2##name##TYPE *)dlsym(b->library, "fmi2" #name);                         \
    if (!b->name) return err_set(err, "the plant FMU's binary %s has no fmi2" #name, path);
    ENTRY_POINTS(RESOLVE)
#undef RESOLVE
    snprintf(path, sizeof path, "%s/resources/%s/resources", root, WRAPPED_FOLDER);
    file_uri(path, uri, sizeof uri);
    b->callbacks = (fmi2CallbackFunctions){heard, calloc, free, NULL, b};
    b->plant = b->Instantiate("plant", fmi2CoSimulation, WRAPPED_GUID, uri, &b->callbacks,
                              fmi2False, fmi2False);
    if (!b->plant)
        return err_set(err, "the plant FMU %s: fmi2Instantiate returned no instance%s%s",
                       WRAPPED_IDENTIFIER, b->said[0] ? ": " : "", b->said);
    CALL(b, SetupExperiment, b->plant, fmi2False, 0.0, t_start, fmi2False, 0.0);
    CALL(b, EnterInitializationMode, b->plant);
    CALL(b, ExitInitializationMode, b->plant);
    CALL(b, GetReal, b->plant, Y, 2, b->yp);
    return 0;
}

ModelBlock *model_new(const double *p, double t_start, Err *err)
{
    (void)p;
    ModelBlock *b = (ModelBlock *)calloc(1, sizeof *b);
    if (!b) {
        err_set(err, "out of memory");
        return NULL;
    }
    if (load(b, t_start, err)) {
        err_prefix(err, "WrappedPlant: ");
        model_free(b);
        return NULL;
    }
    return b;
}

void model_free(ModelBlock *b)
{
    if (!b) return;
    if (b->plant) {
        if (!b->broken[0]) b->Terminate(b->plant);
        b->FreeInstance(b->plant);
    }
    if (b->library) dlclose(b->library);
    free(b);
}

int model_evaluate(const ModelBlock *b, const double *in, double *out, Err *err)
{
    if (usable(b, err)) return -1;
    return plant_outputs("WrappedPlant", b->yp, in[IN_d_out1], in[IN_d_out2], in[IN_n1],
                         in[IN_n2], out, err);
}

/* the step itself; the caller puts the saved state back if it fails */
static int plant_step(ModelBlock *b, double t, double h, const double *v, double *yp, Err *err)
{
    CALL(b, SetReal, b->plant, U, 2, v);
    CALL(b, DoStep, b->plant, t, h, fmi2True);
    CALL(b, GetReal, b->plant, Y, 2, yp);
    if (!isfin(yp[0]) || !isfin(yp[1]))
        return err_set(err, "the plant FMU %s gave non-finite outputs", WRAPPED_IDENTIFIER);
    return 0;
}

int model_step(ModelBlock *b, double t, double h, const double *in, const double *evaluated,
               Err *err)
{
    (void)evaluated; /* computed again here: cheap */
    double v[2] = {in[IN_u1] + in[IN_d_in1], in[IN_u2] + in[IN_d_in2]}, yp[2];
    if (usable(b, err)) return -1;
    if (!isfin(v[0]) || !isfin(v[1]))
        return err_set(err, "WrappedPlant: u + d_in = (%s, %s) is not finite", R(v[0]),
                       R(v[1]));
    fmi2FMUstate before = NULL;
    int failed = 0;
    b->said[0] = '\0';
    fmi2Status status = b->GetFMUstate(b->plant, &before);
    if (status > fmi2Warning)
        failed = plant_refused(b, "GetFMUstate", status, err);
    else if ((failed = plant_step(b, t, h, v, yp, err)) != 0 && !b->broken[0]) {
        b->said[0] = '\0';
        status = b->SetFMUstate(b->plant, before); /* the refused step undone */
        if (status > fmi2Warning) {
            char refused[640];
            snprintf(refused, sizeof refused, "%.600s", err->text);
            err_set(err, "%s; and putting its state back failed (status %d%s%.200s)", refused,
                    (int)status, b->said[0] ? ": " : "", b->said);
            snprintf(b->broken, sizeof b->broken, "%.900s", err->text);
        }
    }
    if (failed)
        err_prefix(err, "WrappedPlant: the step to t = %s is refused: ", R(t + h));
    else
        b->yp[0] = yp[0], b->yp[1] = yp[1];
    if (before && !b->broken[0]) b->FreeFMUstate(b->plant, &before);
    return failed ? -1 : 0;
}

MODEL_NOT_TUNABLE

/* the plant FMU's serialized state (its size, then its bytes) and yp; if the plant FMU
 * cannot serialize its state the writer fails, and the core refuses the FMU state */
void model_save(const ModelBlock *b, Writer *w)
{
    fmi2FMUstate state = NULL;
    size_t size = 0;
    unsigned char *bytes = NULL;
    if (!b->broken[0] && b->GetFMUstate(b->plant, &state) <= fmi2Warning &&
        b->SerializedFMUstateSize(b->plant, state, &size) <= fmi2Warning && size > 0 &&
        (bytes = (unsigned char *)malloc(size)) != NULL &&
        b->SerializeFMUstate(b->plant, state, (fmi2Byte *)bytes, size) <= fmi2Warning) {
        w_u64(w, size);
        w_bytes(w, bytes, size);
    } else {
        w->failed = 1; /* the core refuses the state: the plant FMU's could not be saved */
    }
    free(bytes);
    if (state) b->FreeFMUstate(b->plant, &state);
    w_real(w, b->yp[0]);
    w_real(w, b->yp[1]);
}

int model_load(ModelBlock *b, Reader *r, double time)
{
    (void)time;
    Err *err = r->err;
    if (r->size - r->pos < 8) return err_set(err, "wrapped.state: missing");
    unsigned long long size = le_u64(r->data + r->pos);
    if (size == 0 || size > r->size - r->pos - 8)
        return err_set(err, "wrapped.state: %llu bytes announced, %lu left", size,
                       (unsigned long)(r->size - r->pos - 8));
    fmi2FMUstate state = NULL;
    CALL(b, DeSerializeFMUstate, b->plant, (const fmi2Byte *)(r->data + r->pos + 8),
         (size_t)size, &state);
    fmi2Status status = b->SetFMUstate(b->plant, state);
    b->FreeFMUstate(b->plant, &state);
    if (status > fmi2Warning) return plant_refused(b, "SetFMUstate", status, err);
    r->pos += 8 + (size_t)size;
    double saved[2];
    if (r_real(r, &saved[0], "wrapped.yp[0]") || r_real(r, &saved[1], "wrapped.yp[1]"))
        return -1;
    CALL(b, GetReal, b->plant, Y, 2, b->yp); /* the outputs are the restored plant's own */
    if (saved[0] != b->yp[0] || saved[1] != b->yp[1])
        return err_set(err, "wrapped.yp = (%s, %s) are not the restored plant FMU's outputs "
                            "(%s, %s)", R(saved[0]), R(saved[1]), R(b->yp[0]), R(b->yp[1]));
    return 0;
}
