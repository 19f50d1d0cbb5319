/*
 * element.c -- the elements of element.h (components/runtime/plant.py:
 * ElementParameters.validate, RationalElement.validate, elements_from_values,
 * element_transfer_function, _element_block).
 */
#include "element.h"

static const char *const FIELDS[5] = {"K", "zero", "T1", "T2", "delay"};

int element_validate(const double *p, const int field[5], const char *name, Err *err)
{
    for (int f = 0; f < 5; f++)
        if (!isfin(p[field[f]]))
            return err_set(err, "%s_%s must be finite, got %s", name, FIELDS[f], R(p[field[f]]));
    for (int f = 2; f < 5; f++)
        if (p[field[f]] < 0.0)
            return err_set(err, "%s_%s must be >= 0 (a time constant or delay), got %s", name,
                           FIELDS[f], R(p[field[f]]));
    double zero = p[field[1]], T1 = p[field[2]], T2 = p[field[3]];
    if (T1 == 0.0 && T2 == 0.0 && zero != 0.0)
        return err_set(err, "%s: zero=%s with T1 = T2 = 0 makes the element improper", name,
                       R(zero));
    int lags = (T1 != 0.0) + (T2 != 0.0);
    if (lags == (zero != 0.0) && p[field[4]] == 0.0) return element_feedthrough(name, err);
    return 0;
}

int element_feedthrough(const char *name, Err *err)
{
    return err_set(err, "%s: without a delay an element of relative degree 0 passes u "
                        "straight to y, but the plant's outputs declare no same-instant "
                        "dependence on u; give %s_delay > 0 or a lag", name, name);
}

int element_prefix(Err *err, const double *p, const int field[5], const char *name)
{
    return err_prefix(err, "%s_K = %s, %s_zero = %s, %s_T1 = %s, %s_T2 = %s, %s_delay = %s: ",
                      name, R(p[field[0]]), name, R(p[field[1]]), name, R(p[field[2]]), name,
                      R(p[field[3]]), name, R(p[field[4]]));
}

int element_block(Lti *g, const double *p, const int field[5], const char *name, Err *err)
{
    double K = p[field[0]], zero = p[field[1]], T1 = p[field[2]], T2 = p[field[3]];
    double num[2] = {K * zero, K}, den[LTI_MAX_COEFFS];
    double l1[2] = {T1, 1.0}, l2[2] = {T2, 1.0};
    int nden = poly_mul(l1, 2, l2, 2, den);
    if (lti_init(g, num, 2, den, nden, p[field[4]], err) == 0) return 0;
    return element_prefix(err, p, field, name);
}

/* RationalElement.validate (the coefficients are finite: the FMI layer checks them) */
static int rational_validate(const AnyElement *g, const char *name, Err *err)
{
    if (g->nnum > g->nden)
        return err_set(err, "%s: deg N = %d > deg D = %d makes the element improper", name,
                       g->nnum - 1, g->nden - 1);
    if (g->delay < 0.0)
        return err_set(err, "%s_delay must be >= 0 (a time constant or delay), got %s", name,
                       R(g->delay));
    if (eq1_check_poles(g->den, g->nden, name, err)) return -1;
    if (g->nnum == g->nden && g->num[0] != 0.0 && g->delay == 0.0)
        return element_feedthrough(name, err);
    return 0;
}

int element_read(const double *p, const ElementSlots *s, AnyElement *g, Err *err)
{
    g->chosen = coefficient_form(p, s->coeffs[0], s->coeffs[1], s->name, s->field,
                                 s->section5, s->defaults, 4, g->num, &g->nnum, g->den,
                                 &g->nden, err);
    if (g->chosen < 0) return -1;
    g->delay = p[s->field[4]];
    return 0;
}

int element_check(const double *p, const ElementSlots *s, const AnyElement *g, Err *err)
{
    return g->chosen ? rational_validate(g, s->name, err)
                     : element_validate(p, s->field, s->name, err);
}

int element_init(Lti *b, const double *p, const ElementSlots *s, const AnyElement *g,
                 Err *err)
{
    if (!g->chosen) return element_block(b, p, s->field, s->name, err);
    if (lti_init(b, g->num, g->nnum, g->den, g->nden, g->delay, err) == 0) return 0;
    return element_describe(err, p, s, g);
}

int element_describe(Err *err, const double *p, const ElementSlots *s, const AnyElement *g)
{
    if (!g->chosen) return element_prefix(err, p, s->field, s->name);
    return err_prefix(err, "%s in coefficient form with %s_delay = %s: ", s->name, s->name,
                      R(g->delay));
}
