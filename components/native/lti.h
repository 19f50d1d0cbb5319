/*
 * lti.h -- the one numerical primitive (DESIGN section 3): a SISO delayed
 * LTI block N(s)/D(s) exp(-delay s) under piecewise-constant input, solved
 * exactly with the matrix exponential of [[A, B], [0, 0]] tau, exactly as
 * components/runtime/lti.py does (controllable canonical realisation,
 * Pade-13 scaling and squaring, cache keyed by the interval length rounded
 * to 45 significant bits, delayed switches crossed inside a step).
 */
#ifndef IDOBFUZZY_LTI_H
#define IDOBFUZZY_LTI_H

#include "support.h"
#include "work_bounds.h"

#define LTI_MAX_STATES 16 /* Idob F_y: deg N <= 8 plus the low-pass order <= 8 */
#define LTI_MAX_COEFFS (LTI_MAX_STATES + 1)
#define LTI_CACHE 16
/* work bounds (components/runtime/work.py): queued delayed switches, squarings
 * of one matrix exponential; more is refused */
#define LTI_MAX_PENDING WORK_MAX_PENDING
#define LTI_MAX_SQUARINGS WORK_MAX_SQUARINGS

/* Polynomials, highest power first, as numpy's poly1d: leading zeros dropped
 * (the zero polynomial is [0]); the length is returned. */
int poly_strip(const double *c, int n, double *out);
/* numpy.polymul: both factors stripped, then convolved. */
int poly_mul(const double *a, int na, const double *b, int nb, double *out);

/* exp(a) of an m x m row-major matrix (m <= LTI_MAX_STATES + 1), scaling
 * and squaring with Pade approximants (Higham 2005), as lti.py's expm.
 * 0 on success, -1 if the 1-norm of `a` overflows, else the number of
 * squarings needed beyond LTI_MAX_SQUARINGS (refused; *norm_out holds the
 * norm).  *work_out (if not NULL) gets the work units spent. */
int lti_expm(const double *a, int m, double *out, double *norm_out,
             unsigned long long *work_out);

typedef struct {
    double time, value;
} Switch;

typedef struct {
    int n;
    double A[LTI_MAX_STATES * LTI_MAX_STATES], B[LTI_MAX_STATES], C[LTI_MAX_STATES], D;
    double delay;
    /* cache: rounded interval length -> (Phi, Gamma) */
    int cache_count, cache_next;
    double cache_key[LTI_CACHE];
    double *cache; /* LTI_CACHE blocks of n*n + n */
    /* state */
    double x[LTI_MAX_STATES], v, last_input;
    Switch *pending; /* ring buffer */
    size_t head, count, cap;
} Lti;

/* The block at t_to if its input takes the value u at t_from (nothing changes). */
typedef struct {
    double x[LTI_MAX_STATES], v, last_input, y;
    size_t used;
    int appended;
    Switch append;
} LtiStep;

/* Realise num/den exp(-delay s); on failure the message says why (lti.py's words). */
int lti_init(Lti *b, const double *num, int nnum, const double *den, int nden, double delay,
             Err *err);
void lti_free(Lti *b);
double lti_output(const Lti *b);
/* Output if the undelayed input took the value u now (nothing is committed). */
double lti_peek_output(const Lti *b, double u);
int lti_stepped(Lti *b, double u, double t_from, double t_to, LtiStep *out, Err *err);
void lti_commit(Lti *b, const LtiStep *s);
void lti_save(const Lti *b, Writer *w);
/* Restore into a freshly realised block at the FMU's time `time`; `where` names it
 * in messages.  Besides the items themselves it checks what stepping relies on:
 * at most LTI_MAX_PENDING switches, their times non-decreasing and within
 * (time, time + delay] (a switch is queued delay after an input change and
 * crossed by the step that reaches it), and last_input the value of the last
 * input change (the last pending switch, else v). */
int lti_load(Lti *b, Reader *r, const char *where, double time);

#endif
