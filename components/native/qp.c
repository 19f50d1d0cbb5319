/*
 * qp.c -- the dual active-set QP solver of qp.h (Goldfarb and Idnani 1983).
 *
 * Each two-sided bound is two inequalities n'x >= b: the lower side
 * (n = e_i or the row a_i, b = lower) and the upper side (n = -e_i or -a_i,
 * b = -upper).  The factors: H = L L' (Cholesky), J = L^-T Q orthogonally
 * transformed so that J'N = [R; 0] for the normals N of the q active
 * constraints (R upper triangular, q x q).  A step toward a violated
 * constraint p moves x along z = J2 J2' n_p (the part of n_p the active set
 * leaves free) and the multipliers along r = R^-1 J1' n_p; the step length is
 * the smaller of the full step (p becomes active) and the partial step that
 * drives an active multiplier to zero (that constraint leaves).  C99, libm.
 */
#include "qp.h"

#include <math.h>
#include <stdlib.h>
#include <string.h>

long qp_work_size(int n, int m)
{
    (void)m;
    return 2L * n * n + 6L * n + 8;
}

/* the normal of inequality c (c < 2n: box, else rows) times v; sign +1 lower side, -1 upper */
static double normal_dot(int n, const double *A, int c, const double *v)
{
    int side = c % 2 ? -1 : 1, i = c / 2;
    if (i < n) return side * v[i];
    const double *a = A + (long)(i - n) * n;
    double s = 0.0;
    for (int k = 0; k < n; k++) s += a[k] * v[k];
    return side * s;
}

/* y = J' n_c (J column-major n x n: column j at J + j*n) */
static void normal_times_J(int n, const double *A, int c, const double *J, double *y)
{
    int side = c % 2 ? -1 : 1, i = c / 2;
    for (int j = 0; j < n; j++) {
        const double *col = J + (long)j * n;
        if (i < n) {
            y[j] = side * col[i];
        } else {
            const double *a = A + (long)(i - n) * n;
            double s = 0.0;
            for (int k = 0; k < n; k++) s += a[k] * col[k];
            y[j] = side * s;
        }
    }
}

static double bound_of(int n, const double *lower, const double *upper, const double *rlo,
                       const double *rhi, int c)
{
    int i = c / 2;
    double lo = i < n ? lower[i] : rlo[i - n], hi = i < n ? upper[i] : rhi[i - n];
    return c % 2 ? -hi : lo;
}

static int present(int n, const double *lower, const double *upper, const double *rlo,
                   const double *rhi, int c)
{
    double b = bound_of(n, lower, upper, rlo, rhi, c);
    return fabs(b) < QP_INFINITY;
}

/* rotate columns a, b of J (length n) by (c, s): a <- c a + s b, b <- -s a + c b */
static void rotate_columns(double *J, int n, int a, int b, double c, double s)
{
    double *x = J + (long)a * n, *y = J + (long)b * n;
    for (int k = 0; k < n; k++) {
        double u = x[k], v = y[k];
        x[k] = c * u + s * v;
        y[k] = -s * u + c * v;
    }
}

int qp_solve(int n, const double *H, const double *f, const double *lower, const double *upper,
             int m, const double *A, const double *row_lower, const double *row_upper,
             double *x, double *work, QpInfo *info)
{
    double *J = work, *R = J + (long)n * n, *d = R + (long)n * n, *z = d + n, *r = z + n,
           *u = r + n, *L = NULL;
    int *act = (int *)malloc(sizeof(int) * (size_t)(n + 1));
    int total = 2 * (n + m), q = 0, status = QP_OK;
    info->iterations = 0;
    L = (double *)malloc(sizeof(double) * (size_t)n * (size_t)n);
    if (!act || !L) {
        free(act);
        free(L);
        return QP_NO_MEMORY;
    }
    /* Cholesky H = L L' (L row-major lower) */
    double largest = 0.0;
    for (int i = 0; i < n; i++) largest = fmax(largest, H[(long)i * n + i]);
    for (int i = 0; i < n && status == QP_OK; i++)
        for (int j = 0; j <= i; j++) {
            double s = H[(long)i * n + j];
            for (int k = 0; k < j; k++) s -= L[(long)i * n + k] * L[(long)j * n + k];
            if (i == j) {
                if (!(s > 1e-14 * largest)) {
                    status = QP_NOT_CONVEX;
                    break;
                }
                L[(long)i * n + i] = sqrt(s);
            } else {
                L[(long)i * n + j] = s / L[(long)j * n + j];
            }
        }
    if (status != QP_OK) goto done;
    /* J = L^-T: solve L' J = I column by column (J column-major: J_j = column j) */
    for (int j = 0; j < n; j++) {
        double *col = J + (long)j * n;
        for (int i = n - 1; i >= 0; i--) {
            double s = i == j ? 1.0 : 0.0;
            for (int k = i + 1; k < n; k++) s -= L[(long)k * n + i] * col[k];
            col[i] = s / L[(long)i * n + i];
        }
    }
    /* unconstrained minimum x = -H^-1 f = -J J' f */
    for (int j = 0; j < n; j++) {
        const double *col = J + (long)j * n;
        double s = 0.0;
        for (int k = 0; k < n; k++) s += col[k] * f[k];
        d[j] = s;
    }
    for (int k = 0; k < n; k++) {
        double s = 0.0;
        for (int j = 0; j < n; j++) s += J[(long)j * n + k] * d[j];
        x[k] = -s;
    }
    for (;;) {
        /* the most violated inactive constraint */
        int p = -1;
        double worst = 0.0;
        for (int c = 0; c < total; c++) {
            if (!present(n, lower, upper, row_lower, row_upper, c)) continue;
            int active = 0;
            for (int j = 0; j < q && !active; j++) active = act[j] == c;
            if (active) continue;
            double b = bound_of(n, lower, upper, row_lower, row_upper, c);
            double slack = normal_dot(n, A, c, x) - b;
            double tol = 1e-12 * fmax(1.0, fabs(b));
            if (slack < -tol && slack < worst) {
                worst = slack;
                p = c;
            }
        }
        if (p < 0) break;                                    /* optimal */
        double b_p = bound_of(n, lower, upper, row_lower, row_upper, p);
        double u_p = 0.0;
        for (;;) {                                           /* until p is active */
            if (info->iterations >= info->max_iterations) {
                status = QP_ITERATIONS;
                goto done;
            }
            normal_times_J(n, A, p, J, d);
            /* z = J2 d2, r = R^-1 d1 */
            for (int k = 0; k < n; k++) {
                double s = 0.0;
                for (int j = q; j < n; j++) s += J[(long)j * n + k] * d[j];
                z[k] = s;
            }
            for (int i = q - 1; i >= 0; i--) {
                double s = d[i];
                for (int j = i + 1; j < q; j++) s -= R[(long)j * n + i] * r[j];
                r[i] = s / R[(long)i * n + i];
            }
            double zz = 0.0, scale = 0.0;
            for (int k = 0; k < n; k++) zz += z[k] * z[k];
            for (int k = 0; k < n; k++) scale += d[k] * d[k];
            /* partial step: the first active multiplier that reaches zero */
            double t1 = INFINITY;
            int leave = -1;
            for (int j = 0; j < q; j++)
                if (r[j] > 0.0 && u[j] / r[j] < t1) {
                    t1 = u[j] / r[j];
                    leave = j;
                }
            double slack = normal_dot(n, A, p, x) - b_p;
            double zn = normal_dot(n, A, p, z);
            double t2 = zz > 1e-24 * scale && zn > 0.0 ? -slack / zn : INFINITY;
            double t = fmin(t1, t2);
            if (t == INFINITY) {
                status = QP_INFEASIBLE;
                goto done;
            }
            info->iterations++;
            if (t2 < INFINITY)
                for (int k = 0; k < n; k++) x[k] += t * z[k];
            for (int j = 0; j < q; j++) u[j] -= t * r[j];
            u_p += t;
            if (t == t2) {                                   /* p becomes active */
                for (int j = n - 1; j > q; j--) {
                    double a = d[j - 1], bb = d[j], h = hypot(a, bb);
                    if (bb == 0.0) continue;
                    double c = a / h, s = bb / h;
                    rotate_columns(J, n, j - 1, j, c, s);
                    d[j - 1] = h;
                    d[j] = 0.0;
                }
                for (int i = 0; i <= q; i++) R[(long)q * n + i] = d[i];
                act[q] = p;
                u[q] = u_p;
                q++;
                break;
            }
            /* constraint `leave` becomes inactive: remove its column of R */
            for (int j = leave; j < q - 1; j++) {
                act[j] = act[j + 1];
                u[j] = u[j + 1];
                memcpy(R + (long)j * n, R + (long)(j + 1) * n, sizeof(double) * (size_t)n);
            }
            q--;
            for (int j = leave; j < q; j++) {                /* restore the triangle */
                double a = R[(long)j * n + j], bb = R[(long)j * n + j + 1], h = hypot(a, bb);
                if (bb == 0.0) continue;
                double c = a / h, s = bb / h;
                for (int col = j; col < q; col++) {
                    double v1 = R[(long)col * n + j], v2 = R[(long)col * n + j + 1];
                    R[(long)col * n + j] = c * v1 + s * v2;
                    R[(long)col * n + j + 1] = -s * v1 + c * v2;
                }
                rotate_columns(J, n, j, j + 1, c, s);
            }
        }
    }
done:
    free(act);
    free(L);
    return status;
}
