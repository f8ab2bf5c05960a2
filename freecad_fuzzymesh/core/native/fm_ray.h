/* SPDX-License-Identifier: LGPL-2.1-or-later */
/* The perturbed 2-D orientation and the ray-triangle crossing behind the ray-parity IN/OUT
 * tests (inout.c, nodes.c), and the index of triangles both query.
 *
 * orient(a, b, p) with the query p symbolically perturbed by (eps, eps^2).  An edge is always
 * evaluated with its endpoints in lexicographic order, so the two triangles sharing it see
 * exactly opposite signs and a ray through an edge or vertex is counted once.  Returns 0
 * only when a == b. */
#ifndef FM_RAY_H
#define FM_RAY_H
#include "fm_common.h"
#include <math.h>
#include <string.h>

typedef struct { double u, v; } P2;

static inline int fm_lexless2(P2 a, P2 b) { return a.u < b.u || (a.u == b.u && a.v < b.v); }

static inline int fm_orient_pert2(P2 a, P2 b, P2 p) {
    int flip = 0;
    if (fm_lexless2(b, a)) { P2 t = a; a = b; b = t; flip = 1; }
    double d = (b.u - a.u) * (p.v - a.v) - (b.v - a.v) * (p.u - a.u);
    int s;
    if (d > 0) s = 1;
    else if (d < 0) s = -1;
    else {
        double c1 = -(b.v - a.v);  /* coefficient of eps */
        double c2 = (b.u - a.u);   /* coefficient of eps^2 */
        s = c1 > 0 ? 1 : c1 < 0 ? -1 : (c2 > 0 ? 1 : c2 < 0 ? -1 : 0);
    }
    return flip ? -s : s;
}

/* 1 when the ray from p (in the projection plane) along +axis crosses the triangle a, b, c
 * (projected to a2, b2, c2; ha, hb, hc their heights along the axis) above height hp:
 * inside by the perturbed orientations, the crossing height by barycentric weights (the
 * sub-areas opposite each vertex) */
static inline int fm_ray_crosses(P2 a2, P2 b2, P2 c2, P2 p, double ha, double hb, double hc,
                                 double hp) {
    int s0 = fm_orient_pert2(a2, b2, p), s1 = fm_orient_pert2(b2, c2, p), s2 = fm_orient_pert2(c2, a2, p);
    if (s0 == 0 || s0 != s1 || s1 != s2) return 0;
    double wa = (b2.u - p.u) * (c2.v - p.v) - (b2.v - p.v) * (c2.u - p.u);
    double wb = (c2.u - p.u) * (a2.v - p.v) - (c2.v - p.v) * (a2.u - p.u);
    double wc = (a2.u - p.u) * (b2.v - p.v) - (a2.v - p.v) * (b2.u - p.u);
    double w = wa + wb + wc;
    if (w == 0) return 0;
    return (wa * ha + wb * hb + wc * hc) / w > hp;
}
/* ---- the triangle index of a ray-parity test along +axis ----
 * Triangles are binned into a uniform g x g grid over the two other coordinates (u, v), each
 * into every cell its projected bounding box reaches, so a query visits the triangles of its
 * own cell only.  The answers do not depend on g: a triangle whose projection holds the
 * query point has a box that holds it too.  The index keeps pointers to the caller's
 * vertices and triangles, which must outlive it. */
typedef struct {
    const double *V;
    const int32_t *T;
    int64_t nt, g;
    int axis, iu, iv;
    double ulo, vlo, uhi, vhi, du, dv;
    int64_t *start, *items;
    size_t bytes;            /* what start and items hold */
} FmRayIndex;

#define FM_RAY_MAX_GRID 2048

static inline void fm_ray_index_free(FmRayIndex *ri) {
    free(ri->start);
    free(ri->items);
    ri->start = ri->items = NULL;
    ri->bytes = 0;
}

/* the cells of triangle t's projected box, clamped to the grid */
static inline void fm_ray_cells(const FmRayIndex *ri, int64_t t, int64_t *a0, int64_t *a1,
                                int64_t *b0, int64_t *b1) {
    double u0 = INFINITY, u1 = -INFINITY, v0 = INFINITY, v1 = -INFINITY;
    for (int k = 0; k < 3; k++) {
        const double *p = ri->V + 3 * (int64_t)ri->T[3 * t + k];
        if (p[ri->iu] < u0) u0 = p[ri->iu];
        if (p[ri->iu] > u1) u1 = p[ri->iu];
        if (p[ri->iv] < v0) v0 = p[ri->iv];
        if (p[ri->iv] > v1) v1 = p[ri->iv];
    }
    *a0 = (int64_t)floor((u0 - ri->ulo) / ri->du);
    *a1 = (int64_t)floor((u1 - ri->ulo) / ri->du);
    *b0 = (int64_t)floor((v0 - ri->vlo) / ri->dv);
    *b1 = (int64_t)floor((v1 - ri->vlo) / ri->dv);
    if (*a0 < 0) *a0 = 0;
    if (*b0 < 0) *b0 = 0;
    if (*a1 >= ri->g) *a1 = ri->g - 1;
    if (*b1 >= ri->g) *b1 = ri->g - 1;
}

/* build the index of triangles T (nt x 3, indices checked by the caller) on vertices V (nv x 3,
 * finite); cap: the most bytes it may hold (0: no cap).  FM_OK, FM_ERR_ARG (nt < 1) or
 * FM_ERR_NOMEM (ri then holds nothing). */
static inline int fm_ray_index_build(FmRayIndex *ri, const double *V, int64_t nv, const int32_t *T,
                                     int64_t nt, int axis, size_t cap) {
    memset(ri, 0, sizeof *ri);
    if (nt < 1 || nv < 1 || axis < 0 || axis > 2) return FM_ERR_ARG;
    ri->V = V; ri->T = T; ri->nt = nt; ri->axis = axis;
    ri->iu = (axis + 1) % 3; ri->iv = (axis + 2) % 3;
    ri->ulo = INFINITY; ri->uhi = -INFINITY; ri->vlo = INFINITY; ri->vhi = -INFINITY;
    for (int64_t i = 0; i < nv; i++) {
        double u = V[3 * i + ri->iu], v = V[3 * i + ri->iv];
        if (u < ri->ulo) ri->ulo = u;
        if (u > ri->uhi) ri->uhi = u;
        if (v < ri->vlo) ri->vlo = v;
        if (v > ri->vhi) ri->vhi = v;
    }
    int64_t g = (int64_t)ceil(sqrt((double)nt));
    if (g < 1) g = 1;
    if (g > FM_RAY_MAX_GRID) g = FM_RAY_MAX_GRID;
    ri->g = g;
    ri->du = (ri->uhi - ri->ulo) / g; ri->dv = (ri->vhi - ri->vlo) / g;
    if (!(ri->du > 0)) ri->du = 1.0;
    if (!(ri->dv > 0)) ri->dv = 1.0;
    int64_t ncell = g * g;
    size_t sb = ((size_t)ncell + 1) * sizeof(int64_t);
    if (cap && sb > cap) return FM_ERR_NOMEM;
    ri->start = calloc((size_t)ncell + 1, sizeof(int64_t));
    if (!ri->start) return FM_ERR_NOMEM;
    int64_t a0, a1, b0, b1;
    for (int64_t t = 0; t < nt; t++) {          /* count, then fill (CSR) */
        fm_ray_cells(ri, t, &a0, &a1, &b0, &b1);
        for (int64_t a = a0; a <= a1; a++)
            for (int64_t b = b0; b <= b1; b++) ri->start[a * g + b]++;
    }
    int64_t total = 0;
    for (int64_t k = 0; k < ncell; k++) { int64_t n = ri->start[k]; ri->start[k] = total; total += n; }
    ri->start[ncell] = total;
    size_t ib = (size_t)(total > 0 ? total : 1) * sizeof(int64_t);
    if (cap && (ib > cap || sb > cap - ib)) { fm_ray_index_free(ri); return FM_ERR_NOMEM; }
    ri->items = malloc(ib);
    if (!ri->items) { fm_ray_index_free(ri); return FM_ERR_NOMEM; }
    for (int64_t t = 0; t < nt; t++) {          /* start[k] runs up to the next cell's start */
        fm_ray_cells(ri, t, &a0, &a1, &b0, &b1);
        for (int64_t a = a0; a <= a1; a++)
            for (int64_t b = b0; b <= b1; b++) ri->items[ri->start[a * g + b]++] = t;
    }
    for (int64_t k = ncell; k > 0; k--) ri->start[k] = ri->start[k - 1];
    ri->start[0] = 0;
    ri->bytes = sb + ib;
    return FM_OK;
}

/* 1 when q lies inside (an odd count of crossings along +axis), 0 outside or not finite */
static inline int fm_ray_index_inside(const FmRayIndex *ri, const double *q) {
    P2 p = { q[ri->iu], q[ri->iv] };
    double px = q[ri->axis];
    if (!isfinite(p.u) || !isfinite(p.v) || !isfinite(px)) return 0;
    if (p.u < ri->ulo || p.u > ri->uhi || p.v < ri->vlo || p.v > ri->vhi) return 0;
    int64_t a = (int64_t)floor((p.u - ri->ulo) / ri->du), b = (int64_t)floor((p.v - ri->vlo) / ri->dv);
    if (a >= ri->g) a = ri->g - 1;
    if (b >= ri->g) b = ri->g - 1;
    if (a < 0) a = 0;
    if (b < 0) b = 0;
    int64_t k = a * ri->g + b;
    int crossings = 0;
    for (int64_t j = ri->start[k]; j < ri->start[k + 1]; j++) {
        const int32_t *tr = ri->T + 3 * ri->items[j];
        const double *A = ri->V + 3 * (int64_t)tr[0], *B = ri->V + 3 * (int64_t)tr[1],
                     *C = ri->V + 3 * (int64_t)tr[2];
        P2 a2 = { A[ri->iu], A[ri->iv] }, b2 = { B[ri->iu], B[ri->iv] }, c2 = { C[ri->iu], C[ri->iv] };
        crossings += fm_ray_crosses(a2, b2, c2, p, A[ri->axis], B[ri->axis], C[ri->axis], px);
    }
    return crossings & 1;
}
#endif
