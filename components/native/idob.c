/*
 * idob.c -- the improved disturbance observer (DESIGN sections 5 and 13;
 * components/runtime/idob.py): at each sample d_hat = F_y[ZOH(y - g_n[u])]
 * with F_y = q/g_n of Eq. (1) (eq1.c) for the nominal model g_n, given in the
 * section 5 form K (zero s + 1)/((T1 s + 1)(T2 s + 1)) or the coefficient form
 * nominal_num/nominal_den, and g_n driven by the u actually sent out;
 * u = clip(u0 - d_hat, u_min, u_max) when enabled, else u = u0.
 */
#include <math.h>
#include <stdlib.h>

#include "eq1.h"
#include "lti.h"
#include "model.h"
#include "model_interface.h"

struct ModelBlock {
    Lti f_y, model;
    SampleClock clock;
    double time, held[2];
    int enabled;
    double u_min, u_max;
};

/* The nominal model's N and D from the parameters' section 5 form or coefficient form
 * (components/runtime/coefficients.py; *coefficients says which), with design_idob's
 * checks of the first. */
static int nominal_model(const double *p, double *N, int *nN, double *D, int *nD,
                         int *coefficients, Err *err)
{
    static const int section5[4] = {P_K, P_zero, P_T1, P_T2};
    static const char *const names[4] = {"K", "zero", "T1", "T2"};
    static const double defaults[4] = {DEFAULT_K, DEFAULT_zero, DEFAULT_T1, DEFAULT_T2};
    int form = coefficient_form(p, P_nominal_num_1, P_nominal_den_1, "nominal", section5,
                                names, defaults, 4, N, nN, D, nD, err);
    *coefficients = form > 0;
    if (form) return form < 0 ? -1 : 0;
    double K = p[P_K], zero = p[P_zero], T1 = p[P_T1], T2 = p[P_T2];
    if (K == 0.0) return err_set(err, "K must be nonzero: F_y = q/g_n divides by the nominal gain K");
    for (int k = 2; k < 4; k++)
        if (p[section5[k]] < 0.0)
            return err_set(err, "%s must be >= 0 (a time constant or delay of the nominal "
                                "model), got %s", names[k], R(p[section5[k]]));
    if (T1 == 0.0 && T2 == 0.0 && zero != 0.0)
        return err_set(err, "zero=%s with T1 = T2 = 0 makes the nominal model improper", R(zero));
    double numerator[2] = {K * zero, K}, l1[2] = {T1, 1.0}, l2[2] = {T2, 1.0};
    *nN = poly_strip(numerator, 2, N);
    *nD = poly_mul(l1, 2, l2, 2, D);
    return 0;
}

ModelBlock *model_new(const double *p, double t_start, Err *err)
{
    double N[EQ1_COEFFS], D[EQ1_COEFFS], num[LTI_MAX_COEFFS], den[LTI_MAX_COEFFS];
    int nN, nD, nnum, nden, coefficients;
    if (nominal_model(p, N, &nN, D, &nD, &coefficients, err) ||
        eq1_design(N, nN, D, nD, p[P_delay], p[P_alpha], (int)p[P_order],
                   coefficients ? "the nominal model (nominal_num, nominal_den)" : "g_n", num,
                   &nnum, den, &nden, err))
        return NULL;
    ModelBlock *b = (ModelBlock *)calloc(1, sizeof *b);
    if (!b) {
        err_set(err, "out of memory");
        return NULL;
    }
    if (clock_init(&b->clock, p[P_sample_time], t_start, err) ||
        checked_limits(p[P_u_min], p[P_u_max], err))
        goto fail;
    if (lti_init(&b->f_y, num, nnum, den, nden, 0.0, err)) {
        if (coefficients)
            err_prefix(err, "F_y = q/g_n from alpha = %s and nominal_num, nominal_den: ",
                       R(p[P_alpha]));
        else
            err_prefix(err, "F_y = q/g_n from alpha = %s, K = %s, zero = %s, T1 = %s, T2 = %s: ",
                       R(p[P_alpha]), R(p[P_K]), R(p[P_zero]), R(p[P_T1]), R(p[P_T2]));
        goto fail;
    }
    if (lti_init(&b->model, N, nN, D, nD, p[P_delay], err)) {
        if (coefficients)
            err_prefix(err, "the nominal model g_n from nominal_num, nominal_den and delay = %s: ",
                       R(p[P_delay]));
        else
            err_prefix(err, "the nominal model g_n from K = %s, zero = %s, T1 = %s, T2 = %s, "
                            "delay = %s: ", R(p[P_K]), R(p[P_zero]), R(p[P_T1]), R(p[P_T2]),
                       R(p[P_delay]));
        goto fail;
    }
    b->enabled = p[P_enabled] != 0.0;
    b->u_min = p[P_u_min];
    b->u_max = p[P_u_max];
    b->time = t_start;
    return b;
fail:
    model_free(b);
    return NULL;
}

void model_free(ModelBlock *b)
{
    if (!b) return;
    lti_free(&b->f_y);
    lti_free(&b->model);
    free(b);
}

/* (u, d_hat, residual) at a sample */
static int compute(const ModelBlock *b, double u0, double y, double *out, Err *err)
{
    double residual = y - lti_output(&b->model);
    double d_hat = lti_peek_output(&b->f_y, residual);
    double u = b->enabled ? clip(u0 - d_hat, b->u_min, b->u_max) : u0;
    if (!isfin(u) || !isfin(d_hat))
        return err_set(err, "Idob: the inputs u0 = %s, y = %s make an output non-finite "
                            "(d_hat = %s, u = %s)", R(u0), R(y), R(d_hat), R(u));
    out[0] = u;
    out[1] = d_hat;
    out[2] = residual;
    return 0;
}

int model_evaluate(const ModelBlock *b, const double *in, double *out, Err *err)
{
    double r[3];
    if (!clock_is_due(&b->clock, b->time)) {
        out[OUT_u] = b->held[0];
        out[OUT_d_hat] = b->held[1];
        return 0;
    }
    if (compute(b, in[IN_u0], in[IN_y], r, err)) return -1;
    out[OUT_u] = r[0];
    out[OUT_d_hat] = r[1];
    return 0;
}

int model_step(ModelBlock *b, double t, double h, const double *in, const double *evaluated,
               Err *err)
{
    (void)evaluated; /* computed again here: cheap */
    double u0 = in[IN_u0], y = in[IN_y], t_next = t + h, held[2] = {b->held[0], b->held[1]};
    long long next_index = b->clock.next_index;
    LtiStep sf, sm;
    int failed;
    if (clock_is_due(&b->clock, t)) {
        double r[3];
        failed = compute(b, u0, y, r, err) || clock_index_after(&b->clock, t, &next_index, err) ||
                 lti_stepped(&b->f_y, r[2], t, t_next, &sf, err) ||
                 lti_stepped(&b->model, r[0], t, t_next, &sm, err);
        held[0] = r[0];
        held[1] = r[1];
    } else {
        failed = lti_stepped(&b->f_y, b->f_y.last_input, t, t_next, &sf, err) ||
                 lti_stepped(&b->model, b->model.last_input, t, t_next, &sm, err);
    }
    if (failed)
        return err_prefix(err, "Idob: the step to t = %s with u0 = %s, y = %s is refused: ",
                          R(t_next), R(u0), R(y));
    lti_commit(&b->f_y, &sf);
    lti_commit(&b->model, &sm);
    b->held[0] = held[0];
    b->held[1] = held[1];
    b->clock.next_index = next_index;
    b->time = t_next;
    return 0;
}

int model_tune(ModelBlock *b, const double *p, Err *err)
{
    if (checked_limits(p[P_u_min], p[P_u_max], err)) return -1;
    b->u_min = p[P_u_min];
    b->u_max = p[P_u_max];
    b->enabled = p[P_enabled] != 0.0;
    return 0;
}

void model_save(const ModelBlock *b, Writer *w)
{
    lti_save(&b->f_y, w);
    lti_save(&b->model, w);
    clock_save(&b->clock, w);
    w_real(w, b->held[0]);
    w_real(w, b->held[1]);
    w_real(w, b->time);
}

int model_load(ModelBlock *b, Reader *r, double time)
{
    return lti_load(&b->f_y, r, "idob.f_y", time) ||
                   lti_load(&b->model, r, "idob.model", time) ||
                   clock_load(&b->clock, r, "idob.clock") ||
                   r_real(r, &b->held[0], "idob.held[0]") ||
                   r_real(r, &b->held[1], "idob.held[1]") || r_real(r, &b->time, "idob.time")
               ? -1
               : 0;
}
