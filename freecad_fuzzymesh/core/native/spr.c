/* SPDX-License-Identifier: LGPL-2.1-or-later */
/* The normal equations of superconvergent patch recovery (core/estimate.py).
 *
 * Every corner node v of a tetrahedral mesh has a patch: the elements that share it.  The
 * stresses sampled in those elements (nq points each) are fitted by a polynomial of degree
 * 1 (4 terms) or 2 (10 terms) in the local coordinates z = (y - x_v) / s_v, s_v the largest
 * distance from x_v to a sample of its patch.  This kernel sums, for every patch,
 *
 *     A_v = sum p(z) p(z)^T  (T x T),    B_v = sum p(z) s^T  (T x 6),
 *
 * over its samples, in two passes over the elements (the scales, then the sums).  The
 * systems are solved by the caller.
 */
#include "fm_common.h"
#include <math.h>
#include <string.h>

static inline int basis(const double *z, int order, double *p) {
    p[0] = 1.0; p[1] = z[0]; p[2] = z[1]; p[3] = z[2];
    if (order == 1) return 4;
    p[4] = z[0] * z[0]; p[5] = z[1] * z[1]; p[6] = z[2] * z[2];
    p[7] = z[0] * z[1]; p[8] = z[1] * z[2]; p[9] = z[2] * z[0];
    return 10;
}

/* vid (m, 4): the patch index (0 .. nv - 1) of each element corner; xv (nv, 3) the patch
 * centres; y (m * nq, 3) and s (m * nq, 6) the samples.  Out: scale (nv), count (nv),
 * A (nv, T, T), B (nv, T, 6), all zeroed here. */
int fm_spr_sums(int64_t m, int64_t nq, const int32_t *vid, int64_t nv, const double *xv,
                const double *y, const double *s, int32_t order, double *scale,
                int64_t *count, double *A, double *B) {
    if (m < 0 || nq < 1 || nv < 0 || (order != 1 && order != 2) || !vid || !xv || !y || !s
        || !scale || !count || !A || !B)
        return FM_ERR_ARG;
    int T = order == 1 ? 4 : 10;
    for (int64_t k = 0; k < 4 * m; k++)
        if (vid[k] < 0 || vid[k] >= nv) return FM_ERR_ARG;
    memset(scale, 0, (size_t)nv * sizeof(double));
    memset(count, 0, (size_t)nv * sizeof(int64_t));
    memset(A, 0, (size_t)nv * T * T * sizeof(double));
    memset(B, 0, (size_t)nv * T * 6 * sizeof(double));
    for (int64_t e = 0; e < m; e++)
        for (int c = 0; c < 4; c++) {
            int64_t v = vid[4 * e + c];
            const double *x = xv + 3 * v;
            for (int64_t q = 0; q < nq; q++) {
                const double *p = y + 3 * (e * nq + q);
                double dx = p[0] - x[0], dy = p[1] - x[1], dz = p[2] - x[2];
                double d = sqrt(dx * dx + dy * dy + dz * dz);
                if (d > scale[v]) scale[v] = d;
            }
            count[v] += nq;
        }
    for (int64_t v = 0; v < nv; v++)
        if (!(scale[v] > 0)) scale[v] = 1.0;
    for (int64_t e = 0; e < m; e++)
        for (int c = 0; c < 4; c++) {
            int64_t v = vid[4 * e + c];
            const double *x = xv + 3 * v;
            double r = 1.0 / scale[v];
            double *Av = A + (size_t)v * T * T, *Bv = B + (size_t)v * T * 6;
            for (int64_t q = 0; q < nq; q++) {
                const double *p = y + 3 * (e * nq + q);
                const double *sv = s + 6 * (e * nq + q);
                double z[3] = {(p[0] - x[0]) * r, (p[1] - x[1]) * r, (p[2] - x[2]) * r};
                double b[10];
                basis(z, order, b);
                for (int i = 0; i < T; i++) {
                    for (int j = i; j < T; j++) Av[i * T + j] += b[i] * b[j];
                    for (int k = 0; k < 6; k++) Bv[i * 6 + k] += b[i] * sv[k];
                }
            }
        }
    for (int64_t v = 0; v < nv; v++) {
        double *Av = A + (size_t)v * T * T;
        for (int i = 0; i < T; i++)
            for (int j = 0; j < i; j++) Av[i * T + j] = Av[j * T + i];
    }
    return FM_OK;
}

/* Solve every patch's normal equations A_v c = B_v by Cholesky (T x T, 6 right-hand sides);
 * ok[v] = 0 where count[v] < min_count or a pivot falls below rcond times the largest
 * diagonal entry (an ill-conditioned patch), and its coefficients are left zero. */
int fm_spr_solve(int64_t nv, int32_t order, const double *A, const double *B,
                 const int64_t *count, int64_t min_count, double rcond, double *coef,
                 int8_t *ok) {
    if (nv < 0 || (order != 1 && order != 2) || !A || !B || !count || !coef || !ok)
        return FM_ERR_ARG;
    int T = order == 1 ? 4 : 10;
    for (int64_t v = 0; v < nv; v++) {
        const double *Av = A + (size_t)v * T * T, *Bv = B + (size_t)v * T * 6;
        double *cv = coef + (size_t)v * T * 6;
        double L[10][10], y[10][6];
        memset(cv, 0, (size_t)T * 6 * sizeof(double));
        ok[v] = 0;
        if (count[v] < min_count) continue;
        double top = 0.0;
        for (int i = 0; i < T; i++) if (Av[i * T + i] > top) top = Av[i * T + i];
        int good = top > 0;
        for (int j = 0; j < T && good; j++) {
            double d = Av[j * T + j];
            for (int k = 0; k < j; k++) d -= L[j][k] * L[j][k];
            if (!(d > rcond * top)) { good = 0; break; }
            L[j][j] = sqrt(d);
            for (int i = j + 1; i < T; i++) {
                double s = Av[i * T + j];
                for (int k = 0; k < j; k++) s -= L[i][k] * L[j][k];
                L[i][j] = s / L[j][j];
            }
        }
        if (!good) continue;
        for (int c = 0; c < 6; c++) {
            for (int i = 0; i < T; i++) {
                double s = Bv[i * 6 + c];
                for (int k = 0; k < i; k++) s -= L[i][k] * y[k][c];
                y[i][c] = s / L[i][i];
            }
            for (int i = T - 1; i >= 0; i--) {
                double s = y[i][c];
                for (int k = i + 1; k < T; k++) s -= L[k][i] * cv[k * 6 + c];
                cv[i * 6 + c] = s / L[i][i];
            }
        }
        ok[v] = 1;
    }
    return FM_OK;
}

/* Stresses of tetrahedra at nq points given by their shape-function derivatives dN (nq, n,
 * 3) in natural coordinates: S (m, nq, 6) = D eps(u) with eps from du/dx = (U^T dN) J^-1.
 * The Jacobian J = X^T dN is taken once from the corners where the element is straight
 * (tetra4, or tetra10 with its mid-side nodes at the edge mid-points within 1e-9 of its
 * size) and at every point where it is curved.  Y (m, ns, 3) = sum_a Ns[q, a] x_a: the
 * positions of the first ns points (shape values Ns (ns, n)).  Returns FM_ERR_ARG for a
 * singular Jacobian. */
static int inv3(const double J[3][3], double R[3][3]) {
    double A = J[1][1] * J[2][2] - J[1][2] * J[2][1];
    double B = J[1][2] * J[2][0] - J[1][0] * J[2][2];
    double C = J[1][0] * J[2][1] - J[1][1] * J[2][0];
    double det = J[0][0] * A + J[0][1] * B + J[0][2] * C;
    if (!(fabs(det) > 0) || !isfinite(det)) return 0;
    double r = 1.0 / det;
    R[0][0] = A * r; R[1][0] = B * r; R[2][0] = C * r;
    R[0][1] = (J[0][2] * J[2][1] - J[0][1] * J[2][2]) * r;
    R[1][1] = (J[0][0] * J[2][2] - J[0][2] * J[2][0]) * r;
    R[2][1] = (J[0][1] * J[2][0] - J[0][0] * J[2][1]) * r;
    R[0][2] = (J[0][1] * J[1][2] - J[0][2] * J[1][1]) * r;
    R[1][2] = (J[0][2] * J[1][0] - J[0][0] * J[1][2]) * r;
    R[2][2] = (J[0][0] * J[1][1] - J[0][1] * J[1][0]) * r;
    return 1;
}

int fm_tet_stresses(int64_t m, int32_t n, const int64_t *el, int64_t nn, const double *X,
                    const double *U, int64_t nq, const double *dN, int64_t ns,
                    const double *Ns, const double *D, double *S, double *Y) {
    static const int edges[6][2] = {{0, 1}, {1, 2}, {0, 2}, {0, 3}, {1, 3}, {2, 3}};
    if (m < 0 || (n != 4 && n != 10) || !el || !X || !U || nq < 1 || !dN || ns < 0 || ns > nq
        || (ns && (!Ns || !Y)) || !D || !S)
        return FM_ERR_ARG;
    for (int64_t k = 0; k < m * n; k++)
        if (el[k] < 0 || el[k] >= nn) return FM_ERR_ARG;
    for (int64_t e = 0; e < m; e++) {
        const int64_t *v = el + e * n;
        double x[10][3], u[10][3];
        for (int a = 0; a < n; a++)
            for (int k = 0; k < 3; k++) { x[a][k] = X[3 * v[a] + k]; u[a][k] = U[3 * v[a] + k]; }
        double J0[3][3], R0[3][3], scale = 0.0;
        for (int i = 0; i < 3; i++)
            for (int j = 0; j < 3; j++) {
                J0[i][j] = x[j + 1][i] - x[0][i];
                if (fabs(J0[i][j]) > scale) scale = fabs(J0[i][j]);
            }
        if (!inv3(J0, R0)) return FM_ERR_ARG;
        int curved = 0;
        if (n == 10)
            for (int k = 0; k < 6 && !curved; k++)
                for (int i = 0; i < 3; i++)
                    if (fabs(x[4 + k][i] - 0.5 * (x[edges[k][0]][i] + x[edges[k][1]][i]))
                        > 1e-9 * scale) { curved = 1; break; }
        for (int64_t q = 0; q < nq; q++) {
            const double *d = dN + q * n * 3;
            double H[3][3] = {{0}}, R[3][3];
            for (int a = 0; a < n; a++)
                for (int i = 0; i < 3; i++)
                    for (int j = 0; j < 3; j++) H[i][j] += u[a][i] * d[3 * a + j];
            if (curved) {
                double J[3][3] = {{0}};
                for (int a = 0; a < n; a++)
                    for (int i = 0; i < 3; i++)
                        for (int j = 0; j < 3; j++) J[i][j] += x[a][i] * d[3 * a + j];
                if (!inv3(J, R)) return FM_ERR_ARG;
            } else {
                memcpy(R, R0, sizeof(R));
            }
            double G[3][3];                    /* du_i / dx_j = H_ik R_kj */
            for (int i = 0; i < 3; i++)
                for (int j = 0; j < 3; j++)
                    G[i][j] = H[i][0] * R[0][j] + H[i][1] * R[1][j] + H[i][2] * R[2][j];
            double eps[6] = {G[0][0], G[1][1], G[2][2], G[0][1] + G[1][0], G[1][2] + G[2][1],
                             G[2][0] + G[0][2]};
            double *s = S + (e * nq + q) * 6;
            for (int i = 0; i < 6; i++) {
                double t = 0.0;
                for (int j = 0; j < 6; j++) t += D[6 * i + j] * eps[j];
                s[i] = t;
            }
        }
        for (int64_t q = 0; q < ns; q++) {
            double *y = Y + (e * ns + q) * 3;
            y[0] = y[1] = y[2] = 0.0;
            for (int a = 0; a < n; a++) {
                double w = Ns[q * n + a];
                y[0] += w * x[a][0]; y[1] += w * x[a][1]; y[2] += w * x[a][2];
            }
        }
    }
    return FM_OK;
}

/* Add the polynomial of patch pv[k] at node pn[k] to out[pn[k]] (6 values) and 1 to
 * weight[pn[k]], for every pair k: the recovered node values before averaging.  coef is
 * (n, T, 6) by node (the patch's centre node), scale (n). */
int fm_spr_eval(int64_t npairs, const int64_t *pn, const int64_t *pv, int64_t n,
                const double *X, const double *scale, const double *coef, int32_t order,
                double *out, double *weight) {
    if (npairs < 0 || (npairs && (!pn || !pv)) || n < 0 || !X || !scale || !coef || !out
        || !weight || (order != 1 && order != 2))
        return FM_ERR_ARG;
    int T = order == 1 ? 4 : 10;
    for (int64_t k = 0; k < npairs; k++)
        if (pn[k] < 0 || pn[k] >= n || pv[k] < 0 || pv[k] >= n) return FM_ERR_ARG;
    for (int64_t k = 0; k < npairs; k++) {
        int64_t a = pn[k], v = pv[k];
        double r = 1.0 / scale[v];
        double z[3] = {(X[3 * a] - X[3 * v]) * r, (X[3 * a + 1] - X[3 * v + 1]) * r,
                       (X[3 * a + 2] - X[3 * v + 2]) * r};
        double b[10];
        basis(z, order, b);
        const double *c = coef + (size_t)v * T * 6;
        double *o = out + 6 * a;
        for (int i = 0; i < T; i++)
            for (int j = 0; j < 6; j++) o[j] += b[i] * c[i * 6 + j];
        weight[a] += 1.0;
    }
    return FM_OK;
}
