/*
 * fmi2_layer.h -- the contract between the shared FMI 2.0 co-simulation layer
 * (fmi2_layer.c) and one block.
 *
 * Every native FMU is fmi2_layer.c + support.c + its model file(s) + the
 * header model_interface.h that components/native/build.py generates from
 * the block's interface table (components.system.COMPONENTS), the same
 * table the Python FMU is registered from.  That header defines
 *
 *   MODEL_IDENTIFIER, MODEL_GUID          strings of the modelDescription
 *   N_INPUTS, N_OUTPUTS, N_PARAMETERS     counts; value references are
 *                                         inputs, outputs, parameters, in
 *                                         table order, from 0
 *   IN_<name>, OUT_<name>, P_<name>       indices for the model code
 *   MODEL_INPUTS(X)      X(name, feedthrough)   feedthrough: some output
 *                                               depends on it at once
 *   MODEL_OUTPUTS(X)     X(name)
 *   MODEL_PARAMETERS(X)  X(name, type, tunable, start, min, max)
 *                        type 'R' | 'I' | 'B'; min, max bound Integers
 *
 * and the model file implements model.h.  The layer owns everything FMI:
 * the state machine (instantiated, initializationMode, stepComplete,
 * terminated), the checks of every argument and value (refused calls
 * return fmi2Error with a log message and change nothing, DESIGN 11), the
 * GUID, the stop time, the communication-point tolerance
 * 1e-9*max(1, |t|), Integer bounds, the handles (a registry of live and freed
 * instances; each instance owns its FMU states), and the FMU states: an
 * fmi2FMUstate is a token naming serialized bytes of its instance, checked
 * item by item (every invariant the block's stepping relies on) whenever it
 * is restored.
 *
 * Serialized state, little-endian:
 *   "IDOBFUZZ" | u64 format 2 | u64 guid length | guid | u64 payload length |
 *   payload | u64 FNV-1a 64 of everything before it
 *   payload: tagged items (support.h): I fmi_state, R start_time, R time,
 *   R inputs..., each parameter as its type, B has_block, then the block's own
 *   items (model_save).  The stop time given to fmi2SetupExperiment is the
 *   instance's, not the state's (DESIGN 14): a restored state keeps the
 *   instance's own.  Format 1, which had B has_stop and R stop_time after
 *   start_time, is still read (those two items are checked and ignored).
 */
#ifndef IDOBFUZZY_FMI2_LAYER_H
#define IDOBFUZZY_FMI2_LAYER_H

#define STATE_MAGIC_TEXT "IDOBFUZZ"
#define STATE_FORMAT 2
#define STATE_FORMAT_WITH_STOP 1 /* the earlier format, read */

#endif
