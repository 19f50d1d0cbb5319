/*
 * model_table.c -- the one file of the core that is the model's own: the variables of
 * model_interface.h and the GUID of model_guid.h as data (MODEL_TABLE, fmi_core.h), so
 * that fmi_core.c, the layers and every other model-independent file compile to the
 * same object for every model (the compiler's object cache, toolchain.py).
 */
#include "fmi_core.h"
#include "model_guid.h"
#include "model_interface.h"

#if N_INPUTS > CORE_MAX_INPUTS || N_OUTPUTS > CORE_MAX_OUTPUTS || \
    N_PARAMETERS > CORE_MAX_PARAMETERS
#error "the model has more variables than the core has room for (fmi_core.h, CORE_MAX_*)"
#endif

#define INPUT_NAME(name, ft) name,
#define INPUT_FT(name, ft) ft,
#define OUTPUT_NAME(name) name,
#define PARAM_ROW(name, type, tunable, start, min, max) {name, type, tunable, start, min, max},
static const char *const INPUT_NAMES[] = {MODEL_INPUTS(INPUT_NAME) NULL};
static const int FEEDTHROUGH[] = {MODEL_INPUTS(INPUT_FT) 0};
static const char *const OUTPUT_NAMES[] = {MODEL_OUTPUTS(OUTPUT_NAME) NULL};
static const Param PARAMS[] = {MODEL_PARAMETERS(PARAM_ROW){NULL, 0, 0, 0.0, 0.0, 0.0}};

const ModelTable MODEL_TABLE = {MODEL_GUID,   N_INPUTS,     N_OUTPUTS, N_PARAMETERS,
                                INPUT_NAMES,  FEEDTHROUGH,  OUTPUT_NAMES, PARAMS};
