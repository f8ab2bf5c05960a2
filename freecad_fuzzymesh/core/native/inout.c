/* SPDX-License-Identifier: LGPL-2.1-or-later */
/* IN/OUT classification of points against a closed triangulated surface.
 *
 * The paper (section 3.3, criterion (a); section 3.4, mis-match removal) needs a fast
 * inside test.  We cast a ray from each query point along +axis and count crossings with
 * the boundary triangles: odd means inside.  Triangles are binned into a uniform grid over
 * the two other coordinates, so one query visits only the triangles of its grid cell.
 *
 * Robustness: the point-in-projected-triangle test uses 2-D orientations of the query
 * against each edge, with the query symbolically perturbed by (eps, eps^2).  An edge's
 * orientation is always computed with its endpoints in lexicographic order, so the two
 * triangles sharing an edge see exactly opposite signs and a ray through an edge or vertex
 * is counted exactly once.  Triangles seen edge-on are never counted.
 */
#include "fm_common.h"
#include "fm_ray.h"
#include <math.h>
#include <string.h>

/* classify np points; out[i] = 1 inside, 0 outside.  axis = 0, 1, 2: ray direction. */
int fm_inout(const double *verts, int64_t nv, const int32_t *tris, int64_t nt,
             const double *pts, int64_t np, int32_t axis, int8_t *out, int64_t cap_bytes) {
    if (!verts || !tris || (!pts && np) || !out || nv < 0 || nt < 0 || np < 0 || axis < 0 || axis > 2)
        return FM_ERR_ARG;
    size_t cap = cap_bytes > 0 ? (size_t)cap_bytes : 0;
    int iu = (axis + 1) % 3, iv = (axis + 2) % 3;
    for (int64_t t = 0; t < 3 * nt; t++)
        if (tris[t] < 0 || tris[t] >= nv) return FM_ERR_ARG;
    if (nt == 0) { memset(out, 0, (size_t)np); return FM_OK; }

    double ulo = INFINITY, uhi = -INFINITY, vlo = INFINITY, vhi = -INFINITY;
    for (int64_t i = 0; i < nv; i++) {
        double u = verts[3 * i + iu], v = verts[3 * i + iv];
        if (!isfinite(u) || !isfinite(v) || !isfinite(verts[3 * i + axis])) return FM_ERR_ARG;
        if (u < ulo) ulo = u; if (u > uhi) uhi = u;
        if (v < vlo) vlo = v; if (v > vhi) vhi = v;
    }
    int64_t g = (int64_t)ceil(sqrt((double)nt));
    if (g < 1) g = 1;
    if (g > 4096) g = 4096;
    double du = (uhi - ulo) / g, dv = (vhi - vlo) / g;
    if (!(du > 0)) du = 1.0;
    if (!(dv > 0)) dv = 1.0;
    int64_t ncell = g * g;
    int64_t *start = fm_alloc((size_t)ncell + 1, sizeof(int64_t), cap);
    if (!start) return FM_ERR_NOMEM;
    /* pass 1: count, pass 2: fill (CSR) */
    int64_t total = 0;
    for (int pass = 0; pass < 2; pass++) {
        int64_t *items = NULL;
        int64_t *fill = NULL;
        if (pass == 1) {
            for (int64_t c = 0; c < ncell; c++) { int64_t k = start[c]; start[c] = total; total += k; }
            start[ncell] = total;
            items = fm_alloc((size_t)total, sizeof(int64_t), cap);
            fill = fm_alloc((size_t)ncell, sizeof(int64_t), cap);
            if (!items || !fill) { free(items); free(fill); free(start); return FM_ERR_NOMEM; }
        }
        for (int64_t t = 0; t < nt; t++) {
            double u0 = INFINITY, u1 = -INFINITY, v0 = INFINITY, v1 = -INFINITY;
            for (int k = 0; k < 3; k++) {
                const double *p = verts + 3 * (int64_t)tris[3 * t + k];
                if (p[iu] < u0) u0 = p[iu]; if (p[iu] > u1) u1 = p[iu];
                if (p[iv] < v0) v0 = p[iv]; if (p[iv] > v1) v1 = p[iv];
            }
            int64_t a0 = (int64_t)floor((u0 - ulo) / du), a1 = (int64_t)floor((u1 - ulo) / du);
            int64_t b0 = (int64_t)floor((v0 - vlo) / dv), b1 = (int64_t)floor((v1 - vlo) / dv);
            if (a0 < 0) a0 = 0; if (b0 < 0) b0 = 0;
            if (a1 >= g) a1 = g - 1; if (b1 >= g) b1 = g - 1;
            for (int64_t a = a0; a <= a1; a++)
                for (int64_t b = b0; b <= b1; b++) {
                    int64_t c = a * g + b;
                    if (pass == 0) start[c]++;
                    else items[start[c] + fill[c]++] = t;
                }
        }
        if (pass == 1) {
            free(fill);
            for (int64_t i = 0; i < np; i++) {
                const double *q = pts + 3 * i;
                P2 p = { q[iu], q[iv] };
                double px = q[axis];
                out[i] = 0;
                if (!isfinite(p.u) || !isfinite(p.v) || !isfinite(px)) continue;
                if (p.u < ulo || p.u > uhi || p.v < vlo || p.v > vhi) continue;
                int64_t a = (int64_t)floor((p.u - ulo) / du), b = (int64_t)floor((p.v - vlo) / dv);
                if (a >= g) a = g - 1; if (b >= g) b = g - 1;
                if (a < 0) a = 0; if (b < 0) b = 0;
                int64_t c = a * g + b;
                int crossings = 0;
                for (int64_t k = start[c]; k < start[c + 1]; k++) {
                    const int32_t *tr = tris + 3 * items[k];
                    const double *A = verts + 3 * (int64_t)tr[0], *B = verts + 3 * (int64_t)tr[1],
                                 *C = verts + 3 * (int64_t)tr[2];
                    P2 a2 = { A[iu], A[iv] }, b2 = { B[iu], B[iv] }, c2 = { C[iu], C[iv] };
                    crossings += fm_ray_crosses(a2, b2, c2, p, A[axis], B[axis], C[axis], px);
                }
                out[i] = (int8_t)(crossings & 1);
            }
            free(items);
        }
    }
    free(start);
    return FM_OK;
}
