/*
 * host_modes.h -- what the FMI 2.0 and the FMI 3.0 C test hosts run, written once for
 * both standards: initialisation with the settings of -s, a step with the outputs of -o
 * printed, the modes single and reload, and the part of mode state that both run.
 *
 * The includer defines its standard's words first (host_common.h for FMI 2.0,
 * fmi3_host.c for FMI 3.0), and this header writes the rest with them:
 *   types      HostInstance, HostState, HostByte, HostReal, HostInt, HostBool
 *   HOST_PREFIX           "fmi2" or "fmi3", the start of every call's name
 *   HOST_N(n)             the nValues argument of a getter or setter (FMI 3.0: ", n")
 *   Api fields            SET_REAL, SET_INT, SET_BOOL, GET_REAL, GET_STATE, SET_STATE,
 *                         FREE_STATE, STATE_SIZE, SERIALIZE, DESERIALIZE (the field
 *                         names of its Api struct), and lib, FreeInstance,
 *                         ExitInitializationMode
 *   functions  load(api, path); instantiate(api, name), NULL with a line if it fails;
 *              enter_initialization(api, c); do_step(api, c, k, h), -1 if it fails
 * Everything is static: each host includes it once.
 */
#ifndef HOST_MODES_H
#define HOST_MODES_H

#include "host_args.h"

/* Unload, report whether the binary is really unmapped, load it again. */
static int reload(Api *api, const char *path)
{
    close_and_probe(api->lib, path);
    return load(api, path);
}

/* Initialization mode (the includer's enter_initialization), the settings of -s, exit. */
static int initialise(const Api *api, HostInstance c)
{
    if (enter_initialization(api, c)) return -1;
    for (int i = 0; i < g_nset; i++) {
        const Setting *s = &g_set[i];
        HostReal real = s->value;
        HostInt integer = (HostInt)s->value;
        HostBool boolean = s->value != 0.0;
        int failed = s->type == 'R'   ? HOST_CALL(SET_REAL, c, &s->vr, 1, &real HOST_N(1))
                     : s->type == 'I' ? HOST_CALL(SET_INT, c, &s->vr, 1, &integer HOST_N(1))
                                      : HOST_CALL(SET_BOOL, c, &s->vr, 1, &boolean HOST_N(1));
        if (failed) return -1;
    }
    return HOST_CALL(ExitInitializationMode, c);
}

/* Instantiate and initialise; NULL (with the failing call printed) on failure. */
static HostInstance start(const Api *api, const char *name)
{
    HostInstance c = instantiate(api, name);
    return c && initialise(api, c) == 0 ? c : NULL;
}

/* Step k (t = k h, from the integer count) and print the outputs of -o. */
static int step_and_print(const Api *api, HostInstance c, const char *name, int k, double h)
{
    HostReal values[MAX_VARS];
    if (do_step(api, c, k, h)) return -1;
    if (g_nout && HOST_CALL(GET_REAL, c, g_out, g_nout, values HOST_N(g_nout))) return -1;
    printf("OUT %s %d %.17g", name, k + 1, (double)(k + 1) * h);
    for (size_t i = 0; i < g_nout; i++) printf(" %.17g", values[i]);
    printf("\n");
    return 0;
}

/* Steps `from` to `to` of instance c, printed as instance `name`; 0 or 3. */
static int steps_and_print(const Api *api, HostInstance c, const char *name, int from, int to,
                           double h)
{
    for (int k = from; k < to; k++)
        if (step_and_print(api, c, name, k, h)) return 3;
    return 0;
}

/* What mode state runs in both standards: A steps STEPS/2 steps, takes a state and its
 * serialization, steps the rest; the library is reloaded; A is set back to the state and
 * replays the rest ("OUT R"); B deserializes the bytes, steps the rest ("OUT B") and
 * frees that state.  A (with its first state) and B are left to the caller in *a, *b;
 * the exit code, 0 if all went well. */
static int run_state_pair(Api *api, const char *path, int steps, double h, HostInstance *a,
                          HostInstance *b)
{
    int half = steps / 2;
    HostState s = NULL, restored = NULL;
    size_t size = 0;
    if (!(*a = start(api, "A"))) return 2;
    if (steps_and_print(api, *a, "A", 0, half, h)) return 3;
    if (HOST_CALL(GET_STATE, *a, &s) || HOST_CALL(STATE_SIZE, *a, s, &size)) return 3;
    HostByte *bytes = (HostByte *)malloc(size ? size : 1);
    if (!bytes || HOST_CALL(SERIALIZE, *a, s, bytes, size)) return 3;
    if (steps_and_print(api, *a, "A", half, steps, h) || reload(api, path)) return 3;
    if (HOST_CALL(SET_STATE, *a, s) || steps_and_print(api, *a, "R", half, steps, h)) return 3;
    if (!(*b = start(api, "B"))) return 2;
    if (HOST_CALL(DESERIALIZE, *b, bytes, size, &restored) ||
        HOST_CALL(SET_STATE, *b, restored) || steps_and_print(api, *b, "B", half, steps, h) ||
        HOST_CALL(FREE_STATE, *b, &restored))
        return 3;
    free(bytes);
    return 0;
}

/* Mode single (one instance A: set up, STEPS steps, free) or reload (A initialised, the
 * library unloaded and loaded again, B instantiated; both stepped through the reloaded
 * library's functions); -1 for another mode, else the exit code. */
static int run_single_or_reload(Api *api, const char *path, const char *mode, int steps,
                                double h)
{
    int two = strcmp(mode, "reload") == 0;
    if (!two && strcmp(mode, "single") != 0) return -1;
    HostInstance a = start(api, "A"), b = NULL;
    if (!a) return 2;
    if (two) {
        if (reload(api, path)) return 1;
        if (!(b = start(api, "B"))) return 2;
    }
    for (int k = 0; k < steps; k++)
        if (step_and_print(api, a, "A", k, h) || (b && step_and_print(api, b, "B", k, h)))
            return 3;
    api->FreeInstance(a);
    if (b) api->FreeInstance(b);
    CLOSE(api->lib);
    return 0;
}

#endif
