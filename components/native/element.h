/*
 * element.h -- one element K (zero s + 1) exp(-delay s) / ((T1 s + 1)(T2 s + 1)) of the
 * grinding circuit or of the MpcPrefilter's model (ElementParameters and its exact
 * block in components/runtime/plant.py): the parameter checks and the delayed LTI
 * block, with the messages of the Python block.  `field` holds the parameter
 * indices of K, zero, T1, T2, delay; `name` is g11 ... g22.
 */
#ifndef IDOBFUZZY_ELEMENT_H
#define IDOBFUZZY_ELEMENT_H

#include "lti.h"

/* the elements' names and (where model_interface.h is included) the parameter index
 * of field f of element e: FIELD[e][f] */
#define ELEMENT_NAMES {"g11", "g12", "g21", "g22"}
#define ELEMENT_FIELDS {{P_g11_K, P_g11_zero, P_g11_T1, P_g11_T2, P_g11_delay},     \
                        {P_g12_K, P_g12_zero, P_g12_T1, P_g12_T2, P_g12_delay},     \
                        {P_g21_K, P_g21_zero, P_g21_T1, P_g21_T2, P_g21_delay},     \
                        {P_g22_K, P_g22_zero, P_g22_T1, P_g22_T2, P_g22_delay}}

/* plant._feedthrough: the refusal of a relative-degree-0 element without delay; -1 */
int element_feedthrough(const char *name, Err *err);
/* ElementParameters.validate */
int element_validate(const double *p, const int field[5], const char *name, Err *err);
/* the exact block of the element; refused with the element's values named */
int element_block(Lti *g, const double *p, const int field[5], const char *name, Err *err);
/* "g11_K = ..., g11_zero = ..., ...: " before the message; returns -1 */
int element_prefix(Err *err, const double *p, const int field[5], const char *name);

#endif
