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
