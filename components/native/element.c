/*
 * element.c -- the elements of element.h (components/runtime/plant.py:
 * ElementParameters.validate, element_transfer_function, _element_block).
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
