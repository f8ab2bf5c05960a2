/* SPDX-License-Identifier: LGPL-2.1-or-later */
/* IN/OUT classification of points against a closed triangulated surface.
 *
 * The paper (section 3.3, criterion (a); section 3.4, mis-match removal) needs a fast
 * inside test.  We cast a ray from each query point along +axis and count crossings with
 * the boundary triangles: odd means inside.  Triangles are binned into a uniform grid over
 * the two other coordinates, so one query visits only the triangles of its grid cell
 * (fm_ray.h, the index the volume node generation uses too).
 *
 * Robustness: the point-in-projected-triangle test uses 2-D orientations of the query
 * against each edge, with the query symbolically perturbed by (eps, eps^2).  An edge's
 * orientation is always computed with its endpoints in lexicographic order, so the two
 * triangles sharing an edge see exactly opposite signs and a ray through an edge or vertex
 * is counted exactly once.  Triangles seen edge-on are never counted.
 *
 * fm_inout_open builds the index, fm_inout_query asks it as often as needed (the caller
 * keeps the vertices and triangles alive), fm_inout_close frees it.
 */
#include "fm_common.h"
#include "fm_ray.h"
#include <math.h>
#include <string.h>

static int check_surface(const double *verts, int64_t nv, const int32_t *tris, int64_t nt) {
    for (int64_t t = 0; t < 3 * nt; t++)
        if (tris[t] < 0 || tris[t] >= nv) return FM_ERR_ARG;
    for (int64_t i = 0; i < 3 * nv; i++)
        if (!isfinite(verts[i])) return FM_ERR_ARG;
    return FM_OK;
}

/* a new index of the surface (nt >= 1) for rays along +axis, or NULL with *status set */
void *fm_inout_open(const double *verts, int64_t nv, const int32_t *tris, int64_t nt,
                    int32_t axis, int64_t cap_bytes, int32_t *status) {
    int32_t dummy;
    if (!status) status = &dummy;
    if (!verts || !tris || nv < 1 || nt < 1 || axis < 0 || axis > 2) { *status = FM_ERR_ARG; return NULL; }
    if ((*status = check_surface(verts, nv, tris, nt)) != FM_OK) return NULL;
    FmRayIndex *ri = calloc(1, sizeof *ri);
    if (!ri) { *status = FM_ERR_NOMEM; return NULL; }
    *status = fm_ray_index_build(ri, verts, nv, tris, nt, axis, cap_bytes > 0 ? (size_t)cap_bytes : 0);
    if (*status != FM_OK) { free(ri); return NULL; }
    return ri;
}

/* out[i] = 1 where pts[i] lies inside, 0 outside (or not finite) */
int fm_inout_query(const void *index, const double *pts, int64_t np, int8_t *out) {
    const FmRayIndex *ri = index;
    if (!ri || (!pts && np) || !out || np < 0) return FM_ERR_ARG;
    for (int64_t i = 0; i < np; i++) out[i] = (int8_t)fm_ray_index_inside(ri, pts + 3 * i);
    return FM_OK;
}

void fm_inout_close(void *index) {
    FmRayIndex *ri = index;
    if (!ri) return;
    fm_ray_index_free(ri);
    free(ri);
}
