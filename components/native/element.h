/*
 * element.h -- one element K (zero s + 1) exp(-delay s) / ((T1 s + 1)(T2 s + 1)) of the
 * grinding circuit or of the MpcPrefilter's model (ElementParameters and its exact
 * block in components/runtime/plant.py): the parameter checks and the delayed LTI
 * block, with the messages of the Python block.  `field` holds the parameter
 * indices of K, zero, T1, T2, delay; `name` is g11 ... g22.  An element in either form
 * (section 5's or DESIGN 13's coefficients): ElementSlots, element_read, element_init.
 */
#ifndef IDOBFUZZY_ELEMENT_H
#define IDOBFUZZY_ELEMENT_H

#include "eq1.h"
#include "lti.h"

/* The parameter slots of the four elements in a model with both forms (DESIGN 13): the
 * section 5 fields, the first of g_num[1..9] and g_den[1..9], the section 5 names and
 * their defaults (where model_interface.h is included). */
typedef struct {
    const char *name;
    int field[5];
    int coeffs[2];
    const char *section5[4];
    double defaults[4];
} ElementSlots;

#define ELEMENT_SLOT(g)                                                                   \
    {#g,                                                                                  \
     {P_##g##_K, P_##g##_zero, P_##g##_T1, P_##g##_T2, P_##g##_delay},                    \
     {P_##g##_num_1, P_##g##_den_1},                                                      \
     {#g "_K", #g "_zero", #g "_T1", #g "_T2"},                                           \
     {DEFAULT_##g##_K, DEFAULT_##g##_zero, DEFAULT_##g##_T1, DEFAULT_##g##_T2}}
#define ELEMENT_SLOTS {ELEMENT_SLOT(g11), ELEMENT_SLOT(g12), ELEMENT_SLOT(g21), ELEMENT_SLOT(g22)}

/* An element in the form the parameters pick: `chosen` 1 for the coefficient form,
 * num/den stripped, highest power first (plant.elements_from_values). */
typedef struct {
    int chosen, nnum, nden;
    double num[EQ1_COEFFS], den[EQ1_COEFFS], delay;
} AnyElement;

/* The element of slots `s` in p in the form the rule picks; -1 naming both parameters of
 * a contradiction.  Then element_check: ElementParameters or RationalElement.validate,
 * -1 naming the parameter and the rule (Python reads all four, then checks each). */
int element_read(const double *p, const ElementSlots *s, AnyElement *g, Err *err);
int element_check(const double *p, const ElementSlots *s, const AnyElement *g, Err *err);
/* The exact block of an element read by element_read; refused with its values named. */
int element_init(Lti *b, const double *p, const ElementSlots *s, const AnyElement *g,
                 Err *err);
/* Its parameters before the message of a refusal (plant.describe_element); returns -1 */
int element_describe(Err *err, const double *p, const ElementSlots *s, const AnyElement *g);

/* plant._feedthrough: the refusal of a relative-degree-0 element without delay; -1 */
int element_feedthrough(const char *name, Err *err);
/* ElementParameters.validate */
int element_validate(const double *p, const int field[5], const char *name, Err *err);
/* the exact block of the element; refused with the element's values named */
int element_block(Lti *g, const double *p, const int field[5], const char *name, Err *err);
/* "g11_K = ..., g11_zero = ..., ...: " before the message; returns -1 */
int element_prefix(Err *err, const double *p, const int field[5], const char *name);

#endif
