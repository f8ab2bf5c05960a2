/* SPDX-License-Identifier: LGPL-2.1-or-later */
/* First hits of rays on a triangulated surface, through a bounding-volume tree.
 *
 * fm_rays_build: a balanced median split of the triangle centroids along the widest axis
 * of each node, LEAF triangles a leaf, in caller-owned arrays (the node boxes bound the
 * triangles).  fm_rays_first_hit: for ray j from o_j along the unit vector d_j, the
 * smallest t in (tmin, tmax_j] at which it meets a triangle other than skip_j (the one it
 * starts on), and that triangle; t = +inf and -1 where it meets none.  Nodes are visited
 * nearest first and skipped once their box lies beyond the best hit so far (slab test).
 * The crossing is the Moller-Trumbore test on both sides of the triangle.  It measures
 * distances (wall thickness, gap widths), so it is a floating-point test: a ray through
 * an edge of two triangles may meet either of them, which changes nothing here.
 *
 * Status codes of fm_common.h; no allocation but a fixed traversal stack.
 */
#include "fm_common.h"
#include <math.h>

#define LEAF 4
#define STACK 192

int64_t fm_rays_node_capacity(int64_t nt) {
    if (nt <= 0) return 1;
    int64_t leaves = 1;
    while (leaves * LEAF < nt) leaves *= 2;
    return 2 * leaves + 1;
}

static void select_nth(int64_t *perm, const double *c, int axis, int64_t lo, int64_t hi,
                       int64_t nth) {
    while (hi - lo > 1) {
        int64_t mid = lo + (hi - lo) / 2;
        double a = c[3 * perm[lo] + axis], b = c[3 * perm[mid] + axis],
               d = c[3 * perm[hi - 1] + axis];
        double piv = (a < b) ? ((b < d) ? b : ((a < d) ? d : a))
                             : ((a < d) ? a : ((b < d) ? d : b));
        int64_t i = lo, j = hi - 1;
        while (i <= j) {
            while (c[3 * perm[i] + axis] < piv) i++;
            while (c[3 * perm[j] + axis] > piv) j--;
            if (i <= j) {
                int64_t t = perm[i]; perm[i] = perm[j]; perm[j] = t;
                i++; j--;
            }
        }
        if (nth <= j) hi = j + 1;
        else if (nth >= i) lo = i;
        else return;
    }
}

/* centroids (nt, 3) are scratch space the caller provides */
int fm_rays_build(const double *V, int64_t nv, const int32_t *T, int64_t nt, double *cen,
                  int64_t *perm, double *box, int64_t *span, int64_t *kid, int64_t cap_nodes,
                  int64_t *n_nodes) {
    if (!V || !T || !cen || !perm || !box || !span || !kid || !n_nodes || nv < 0 || nt < 0)
        return FM_ERR_ARG;
    if (cap_nodes < fm_rays_node_capacity(nt)) return FM_ERR_ARG;
    for (int64_t i = 0; i < 3 * nv; i++)
        if (!isfinite(V[i])) return FM_ERR_ARG;
    for (int64_t t = 0; t < nt; t++) {
        for (int a = 0; a < 3; a++) {
            int32_t v = T[3 * t + a];
            if (v < 0 || v >= nv) return FM_ERR_ARG;
        }
        for (int a = 0; a < 3; a++)
            cen[3 * t + a] = (V[3 * T[3 * t] + a] + V[3 * T[3 * t + 1] + a] +
                              V[3 * T[3 * t + 2] + a]) / 3.0;
        perm[t] = t;
    }
    *n_nodes = 0;
    if (nt == 0) return FM_OK;
    int64_t n = 1;
    span[0] = 0; span[1] = nt;
    for (int64_t node = 0; node < n; node++) {
        int64_t lo = span[2 * node], hi = span[2 * node + 1];
        double b[6] = { INFINITY, INFINITY, INFINITY, -INFINITY, -INFINITY, -INFINITY };
        double cl[3] = { INFINITY, INFINITY, INFINITY }, ch[3] = { -INFINITY, -INFINITY, -INFINITY };
        for (int64_t q = lo; q < hi; q++) {
            int64_t t = perm[q];
            for (int k = 0; k < 3; k++) {
                const double *p = V + 3 * (int64_t)T[3 * t + k];
                for (int a = 0; a < 3; a++) {
                    if (p[a] < b[a]) b[a] = p[a];
                    if (p[a] > b[3 + a]) b[3 + a] = p[a];
                }
            }
            for (int a = 0; a < 3; a++) {
                if (cen[3 * t + a] < cl[a]) cl[a] = cen[3 * t + a];
                if (cen[3 * t + a] > ch[a]) ch[a] = cen[3 * t + a];
            }
        }
        for (int a = 0; a < 6; a++) box[6 * node + a] = b[a];
        kid[2 * node] = kid[2 * node + 1] = -1;
        if (hi - lo <= LEAF) continue;
        if (n + 2 > cap_nodes) return FM_ERR_INTERNAL;
        int axis = 0;
        for (int a = 1; a < 3; a++)
            if (ch[a] - cl[a] > ch[axis] - cl[axis]) axis = a;
        int64_t mid = lo + (hi - lo) / 2;
        select_nth(perm, cen, axis, lo, hi, mid);
        kid[2 * node] = n;
        kid[2 * node + 1] = n + 1;
        span[2 * n] = lo; span[2 * n + 1] = mid;
        span[2 * n + 2] = mid; span[2 * n + 3] = hi;
        n += 2;
    }
    *n_nodes = n;
    return FM_OK;
}

/* entry distance of the ray into box b (+inf when it misses within [0, tmax]) */
static inline double slab(const double *o, const double *inv, const double *b, double tmax) {
    double t0 = 0.0, t1 = tmax;
    for (int a = 0; a < 3; a++) {
        double lo = (b[a] - o[a]) * inv[a], hi = (b[3 + a] - o[a]) * inv[a];
        if (isnan(lo) || isnan(hi)) {          /* the ray is parallel and on a slab face */
            if (o[a] < b[a] || o[a] > b[3 + a]) return INFINITY;
            continue;
        }
        if (lo > hi) { double t = lo; lo = hi; hi = t; }
        if (lo > t0) t0 = lo;
        if (hi < t1) t1 = hi;
        if (t0 > t1) return INFINITY;
    }
    return t0;
}

/* Moller-Trumbore, both sides; the hit distance or +inf */
static inline double hit_triangle(const double *o, const double *d, const double *A,
                                  const double *B, const double *C) {
    double e1[3] = { B[0] - A[0], B[1] - A[1], B[2] - A[2] };
    double e2[3] = { C[0] - A[0], C[1] - A[1], C[2] - A[2] };
    double p[3] = { d[1] * e2[2] - d[2] * e2[1], d[2] * e2[0] - d[0] * e2[2],
                    d[0] * e2[1] - d[1] * e2[0] };
    double det = e1[0] * p[0] + e1[1] * p[1] + e1[2] * p[2];
    double scale = fabs(e1[0]) + fabs(e1[1]) + fabs(e1[2]) + fabs(e2[0]) + fabs(e2[1]) +
                   fabs(e2[2]);
    if (fabs(det) <= 1e-14 * scale * scale) return INFINITY;
    double inv = 1.0 / det;
    double s[3] = { o[0] - A[0], o[1] - A[1], o[2] - A[2] };
    double u = (s[0] * p[0] + s[1] * p[1] + s[2] * p[2]) * inv;
    if (u < 0.0 || u > 1.0) return INFINITY;
    double q[3] = { s[1] * e1[2] - s[2] * e1[1], s[2] * e1[0] - s[0] * e1[2],
                    s[0] * e1[1] - s[1] * e1[0] };
    double v = (d[0] * q[0] + d[1] * q[1] + d[2] * q[2]) * inv;
    if (v < 0.0 || u + v > 1.0) return INFINITY;
    return (e2[0] * q[0] + e2[1] * q[1] + e2[2] * q[2]) * inv;
}

int fm_rays_first_hit(const double *V, int64_t nv, const int32_t *T, int64_t nt,
                      const int64_t *perm, const double *box, const int64_t *span,
                      const int64_t *kid, int64_t n_nodes, const double *O, const double *D,
                      const double *tmax, const int64_t *skip, int64_t nr, double tmin,
                      double *t_out, int64_t *tri_out) {
    if (!V || !T || !perm || !box || !span || !kid || !t_out || !tri_out || nr < 0 ||
        nv < 0 || nt < 0 || n_nodes < 0 || (nr && (!O || !D)))
        return FM_ERR_ARG;
    if ((nt == 0) != (n_nodes == 0)) return FM_ERR_ARG;
    for (int64_t n = 0; n < n_nodes; n++) {
        if (span[2 * n] < 0 || span[2 * n + 1] > nt || span[2 * n] > span[2 * n + 1])
            return FM_ERR_ARG;
        if (kid[2 * n] >= n_nodes || kid[2 * n + 1] >= n_nodes ||
            (kid[2 * n] >= 0 && (kid[2 * n] <= n || kid[2 * n + 1] <= n)))
            return FM_ERR_ARG;
    }
    for (int64_t q = 0; q < nt; q++)
        if (perm[q] < 0 || perm[q] >= nt) return FM_ERR_ARG;
    for (int64_t t = 0; t < 3 * nt; t++)
        if (T[t] < 0 || T[t] >= nv) return FM_ERR_ARG;
    int64_t stack[STACK];
    double enter[STACK];
    for (int64_t j = 0; j < nr; j++) {
        const double *o = O + 3 * j, *d = D + 3 * j;
        double best = tmax ? tmax[j] : INFINITY;
        int64_t hit = -1;
        int64_t sk = skip ? skip[j] : -1;
        t_out[j] = INFINITY;
        tri_out[j] = -1;
        if (nt == 0 || !(best > tmin)) continue;
        if (!isfinite(o[0]) || !isfinite(o[1]) || !isfinite(o[2]) || !isfinite(d[0]) ||
            !isfinite(d[1]) || !isfinite(d[2]))
            continue;
        double inv[3] = { 1.0 / d[0], 1.0 / d[1], 1.0 / d[2] };
        int top = 0;
        double e = slab(o, inv, box, best);
        if (e == INFINITY) continue;
        stack[top] = 0; enter[top] = e; top++;
        while (top > 0) {
            top--;
            int64_t node = stack[top];
            if (enter[top] > best) continue;
            int64_t k0 = kid[2 * node];
            if (k0 < 0) {
                for (int64_t q = span[2 * node]; q < span[2 * node + 1]; q++) {
                    int64_t t = perm[q];
                    if (t == sk) continue;
                    double th = hit_triangle(o, d, V + 3 * (int64_t)T[3 * t],
                                             V + 3 * (int64_t)T[3 * t + 1],
                                             V + 3 * (int64_t)T[3 * t + 2]);
                    if (th > tmin && th <= best) { best = th; hit = t; }
                }
                continue;
            }
            int64_t k1 = kid[2 * node + 1];
            double e0 = slab(o, inv, box + 6 * k0, best), e1 = slab(o, inv, box + 6 * k1, best);
            if (top + 2 > STACK) return FM_ERR_INTERNAL;
            if (e0 <= e1) {
                if (e1 != INFINITY) { stack[top] = k1; enter[top] = e1; top++; }
                if (e0 != INFINITY) { stack[top] = k0; enter[top] = e0; top++; }
            } else {
                if (e0 != INFINITY) { stack[top] = k0; enter[top] = e0; top++; }
                if (e1 != INFINITY) { stack[top] = k1; enter[top] = e1; top++; }
            }
        }
        if (hit >= 0) { t_out[j] = best; tri_out[j] = hit; }
    }
    return FM_OK;
}
