/*
 * qp.h -- a dense strictly convex QP solver for the MpcPrefilter's moves:
 *
 *     minimise 0.5 x' H x + f' x   subject to   lower <= x <= upper,
 *                                               row_lower <= A x <= row_upper,
 *
 * H symmetric positive definite (n x n), A (m x n) row-major; a bound of
 * magnitude >= QP_INFINITY is none.  The dual active-set method of
 * Goldfarb and Idnani (Math. Programming 27, 1983): it starts from the
 * unconstrained minimum and adds the most violated constraint until none
 * is violated, keeping the factors J = L^-T Q and R of the active set, so
 * every iterate is the exact minimum on its active set.
 */
#ifndef IDOBFUZZY_QP_H
#define IDOBFUZZY_QP_H

#define QP_INFINITY 1e30

typedef struct {
    int iterations;      /* constraints added or dropped */
    int max_iterations;  /* the work bound: more fails with QP_ITERATIONS */
} QpInfo;

enum { QP_OK = 0, QP_NOT_CONVEX = 1, QP_INFEASIBLE = 2, QP_ITERATIONS = 3, QP_NO_MEMORY = 4 };

/* x (n) := the solution; work (qp_work_size(n, m) doubles) is scratch. */
int qp_solve(int n, const double *H, const double *f, const double *lower, const double *upper,
             int m, const double *A, const double *row_lower, const double *row_upper,
             double *x, double *work, QpInfo *info);
long qp_work_size(int n, int m);

#endif
