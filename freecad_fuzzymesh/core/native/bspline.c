/* SPDX-License-Identifier: LGPL-2.1-or-later */
/* B-spline curves and surfaces (rational or not) evaluated for arrays of parameters.
 *
 * fm_bspline_curve(U, nU, p, H, npol, c, rational, t, n, order, out)
 *   flat knots U[nU] (nU == npol + p + 1, non-decreasing), degree p (0..FM_BS_MAXDEG),
 *   poles H[npol][c]: c coordinates each, the last one the weight when rational (the
 *   others then already multiplied by it).  For each t[i]: out[i][k][d], k = 0..order
 *   (point, first, second derivative), d = 0..dim-1 with dim = c - rational.
 *
 * fm_bspline_surface(U, nU, p, V, nV, q, H, nup, nvp, c, rational, u, v, n, order, out)
 *   tensor product, poles H[nup][nvp][c]; out[i][k][d] with k over the derivative pairs
 *   (0,0) (1,0) (0,1) (2,0) (1,1) (0,2), the first 1, 3 or 6 of them for order 0, 1, 2.
 *
 * The knot interval of a parameter is the last [U[s], U[s+1]) with U[s] <= t, s kept between
 * the first and the last non-empty interval of the valid range [U[p], U[npol]] (so a
 * parameter outside it extrapolates the first or last piece).
 * Basis functions by the Cox-de Boor triangle, their derivatives by the difference formula
 * (Piegl and Tiller, The NURBS Book, eq. 2.10) with 0/0 taken as 0, rational derivatives
 * by the quotient rule.  Status codes of fm_common.h; nothing allocated, nothing global.
 */
#include <math.h>
#include "fm_common.h"

#define FM_BS_MAXDEG 25
#define FM_BS_MAXORD 2

static inline double sdiv(double a, double b) { return b != 0.0 ? a / b : 0.0; }

/* the last i in [lo, hi] with U[i] <= t (lo for t below U[lo] or NaN) */
static int64_t find_span(const double *U, int64_t lo, int64_t hi, double t) {
    if (!(t >= U[lo])) return lo;          /* also NaN: any span, the result is NaN */
    if (t >= U[hi]) return hi;
    while (hi - lo > 1) {                  /* U[lo] <= t < U[hi] */
        int64_t mid = lo + (hi - lo) / 2;
        if (U[mid] <= t) lo = mid; else hi = mid;
    }
    return lo;
}

/* the first and last non-empty knot intervals of the valid range [U[p], U[npol]]: an
 * unperiodised B-spline may repeat the knots at either end of it */
static void span_limits(const double *U, int64_t npol, int p, int64_t *lo, int64_t *hi) {
    int64_t a = p, b = npol - 1;
    while (a < npol - 1 && U[a + 1] <= U[p]) a++;
    while (b > a && U[b] >= U[npol]) b--;
    *lo = a;
    *hi = b;
}

/* ders[k][r]: k-th derivative of N_{s-p+r,p}(t), k = 0..order, r = 0..p */
static void basis_ders(const double *U, int64_t s, int p, double t, int order,
                       double ders[FM_BS_MAXORD + 1][FM_BS_MAXDEG + 1]) {
    double left[FM_BS_MAXDEG + 1], right[FM_BS_MAXDEG + 1];
    double lev[FM_BS_MAXDEG + 1][FM_BS_MAXDEG + 1];    /* lev[j][r] = N_{s-j+r, j} */
    lev[0][0] = 1.0;
    for (int j = 1; j <= p; j++) {
        left[j] = t - U[s + 1 - j];
        right[j] = U[s + j] - t;
        double saved = 0.0;
        for (int r = 0; r < j; r++) {
            double temp = sdiv(lev[j - 1][r], right[r + 1] + left[j - r]);
            lev[j][r] = saved + right[r + 1] * temp;
            saved = left[j - r] * temp;
        }
        lev[j][j] = saved;
    }
    for (int r = 0; r <= p; r++) ders[0][r] = lev[p][r];
    for (int k = 1; k <= order; k++) {
        if (k > p) {
            for (int r = 0; r <= p; r++) ders[k][r] = 0.0;
            continue;
        }
        double factor = 1.0;
        for (int m = p - k + 1; m <= p; m++) factor *= m;
        for (int r = 0; r <= p; r++) {
            int64_t i = s - p + r;
            double a[FM_BS_MAXORD + 1], b[FM_BS_MAXORD + 1];
            a[0] = 1.0;
            for (int kk = 1; kk <= k; kk++) {
                b[0] = sdiv(a[0], U[i + p - kk + 1] - U[i]);
                for (int j = 1; j < kk; j++)
                    b[j] = sdiv(a[j] - a[j - 1], U[i + j + p - kk + 1] - U[i + j]);
                b[kk] = sdiv(-a[kk - 1], U[i + p + 1] - U[i + kk]);
                for (int j = 0; j <= kk; j++) a[j] = b[j];
            }
            double acc = 0.0;
            for (int j = 0; j <= k; j++) {
                int col = r + j - k;
                if (col >= 0 && col <= p - k) acc += a[j] * lev[p - k][col];
            }
            ders[k][r] = factor * acc;
        }
    }
}

static int check_knots(const double *U, int64_t nU, int p, int64_t npol) {
    if (!U || p < 0 || p > FM_BS_MAXDEG || npol < p + 1 || nU != npol + p + 1) return 0;
    for (int64_t i = 1; i < nU; i++)
        if (!(U[i] >= U[i - 1])) return 0;
    return 1;
}

/* the quotient rule: homogeneous derivatives A[k][0..dim] (weight last) -> S[k][0..dim-1]
 * for the derivative pairs listed in kinds (0: (0,0) 1: (1,0) 2: (0,1) 3: (2,0) 4: (1,1)
 * 5: (0,2)); curves use 0, 1, 3 for t, t' and t''. */
static void rational(const double A[6][4], int dim, int npairs, int curve, double S[6][3]) {
    const double w = A[0][dim];
    for (int d = 0; d < dim; d++) S[0][d] = A[0][d] / w;
    if (curve) {
        if (npairs > 1)
            for (int d = 0; d < dim; d++) S[1][d] = (A[1][d] - A[1][dim] * S[0][d]) / w;
        if (npairs > 2)
            for (int d = 0; d < dim; d++)
                S[2][d] = (A[2][d] - 2.0 * A[1][dim] * S[1][d] - A[2][dim] * S[0][d]) / w;
        return;
    }
    if (npairs > 1)
        for (int d = 0; d < dim; d++) {
            S[1][d] = (A[1][d] - A[1][dim] * S[0][d]) / w;
            S[2][d] = (A[2][d] - A[2][dim] * S[0][d]) / w;
        }
    if (npairs > 3)
        for (int d = 0; d < dim; d++) {
            S[3][d] = (A[3][d] - 2.0 * A[1][dim] * S[1][d] - A[3][dim] * S[0][d]) / w;
            S[4][d] = (A[4][d] - A[1][dim] * S[2][d] - A[2][dim] * S[1][d] - A[4][dim] * S[0][d]) / w;
            S[5][d] = (A[5][d] - 2.0 * A[2][dim] * S[2][d] - A[5][dim] * S[0][d]) / w;
        }
}

int fm_bspline_curve(const double *U, int64_t nU, int p, const double *H, int64_t npol, int c,
                     int rat, const double *t, int64_t n, int order, double *out) {
    if (!H || !t || !out || n < 0 || c < 1 || c > 4 || order < 0 || order > FM_BS_MAXORD ||
        (rat && c < 2) || !check_knots(U, nU, p, npol))
        return FM_ERR_ARG;
    const int dim = c - (rat ? 1 : 0);
    const int nk = order + 1;
    double ders[FM_BS_MAXORD + 1][FM_BS_MAXDEG + 1];
    int64_t lo, hi;
    span_limits(U, npol, p, &lo, &hi);
    for (int64_t i = 0; i < n; i++) {
        const double x = t[i];
        const int64_t s = find_span(U, lo, hi, x);
        basis_ders(U, s, p, x, order, ders);
        double A[6][4] = {{0}};
        for (int r = 0; r <= p; r++) {
            const double *h = H + (s - p + r) * c;
            for (int k = 0; k < nk; k++)
                for (int d = 0; d < c; d++) A[k][d] += ders[k][r] * h[d];
        }
        double *o = out + i * nk * dim;
        if (rat) {
            double S[6][3];
            rational(A, dim, nk, 1, S);
            for (int k = 0; k < nk; k++)
                for (int d = 0; d < dim; d++) o[k * dim + d] = S[k][d];
        } else {
            for (int k = 0; k < nk; k++)
                for (int d = 0; d < dim; d++) o[k * dim + d] = A[k][d];
        }
    }
    return FM_OK;
}

int fm_bspline_surface(const double *U, int64_t nU, int p, const double *V, int64_t nV, int q,
                       const double *H, int64_t nup, int64_t nvp, int c, int rat,
                       const double *u, const double *v, int64_t n, int order, double *out) {
    if (!H || !u || !v || !out || n < 0 || c < 1 || c > 4 || order < 0 ||
        order > FM_BS_MAXORD || (rat && c < 2) || !check_knots(U, nU, p, nup) ||
        !check_knots(V, nV, q, nvp))
        return FM_ERR_ARG;
    static const int pair_u[6] = {0, 1, 0, 2, 1, 0};
    static const int pair_v[6] = {0, 0, 1, 0, 1, 2};
    const int npairs = order == 0 ? 1 : (order == 1 ? 3 : 6);
    const int dim = c - (rat ? 1 : 0);
    double du[FM_BS_MAXORD + 1][FM_BS_MAXDEG + 1], dv[FM_BS_MAXORD + 1][FM_BS_MAXDEG + 1];
    int64_t ulo, uhi, vlo, vhi;
    span_limits(U, nup, p, &ulo, &uhi);
    span_limits(V, nvp, q, &vlo, &vhi);
    for (int64_t i = 0; i < n; i++) {
        const int64_t su = find_span(U, ulo, uhi, u[i]);
        const int64_t sv = find_span(V, vlo, vhi, v[i]);
        basis_ders(U, su, p, u[i], order, du);
        basis_ders(V, sv, q, v[i], order, dv);
        double A[6][4] = {{0}};
        for (int a = 0; a <= p; a++) {
            const double *row = H + ((su - p + a) * nvp + (sv - q)) * c;
            double T[FM_BS_MAXORD + 1][4] = {{0}};       /* sum over b of dv[k][b] H[a][b] */
            for (int b = 0; b <= q; b++)
                for (int k = 0; k <= order; k++)
                    for (int d = 0; d < c; d++) T[k][d] += dv[k][b] * row[b * c + d];
            for (int m = 0; m < npairs; m++)
                for (int d = 0; d < c; d++) A[m][d] += du[pair_u[m]][a] * T[pair_v[m]][d];
        }
        double *o = out + i * npairs * dim;
        if (rat) {
            double S[6][3];
            rational(A, dim, npairs, 0, S);
            for (int m = 0; m < npairs; m++)
                for (int d = 0; d < dim; d++) o[m * dim + d] = S[m][d];
        } else {
            for (int m = 0; m < npairs; m++)
                for (int d = 0; d < dim; d++) o[m * dim + d] = A[m][d];
        }
    }
    return FM_OK;
}
