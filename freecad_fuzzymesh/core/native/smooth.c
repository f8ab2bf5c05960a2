/* Guarded node moves for Laplacian smoothing (paper, section 3.5).
 *
 * The caller proposes a target position for each of a list of nodes (the mean of its
 * neighbours, projected back on its CAD face for boundary nodes).  The nodes are visited
 * in order, each with the positions already accepted for the earlier ones, and a move is
 * kept only when no element around the node becomes inverted and the worst element
 * around it is no worse than before; otherwise the half-way point is tried (when allowed)
 * and then the node stays.
 *
 * Tetrahedra are scored with the scaled minimum dihedral sine of fm_tetgeom.h.  Surface
 * elements are scored against a reference normal per element (the one they had before
 * the iteration), so a fold shows as a negative score:
 *   triangle  2 sqrt(3) (a x b).n / (|ab|^2 + |bc|^2 + |ca|^2)      (its SICN)
 *   quad      min over corners of 2 (a x b).n / (|a|^2 + |b|^2)
 */
#include "fm_common.h"
#include "fm_tetgeom.h"
#include <string.h>

static double surf_quality(const double *xyz, const int32_t *e, int k, const double *n) {
    if (k == 3) {
        const double *a = xyz + 3 * (int64_t)e[0], *b = xyz + 3 * (int64_t)e[1], *c = xyz + 3 * (int64_t)e[2];
        double u[3] = {b[0] - a[0], b[1] - a[1], b[2] - a[2]};
        double v[3] = {c[0] - a[0], c[1] - a[1], c[2] - a[2]};
        double w[3] = {c[0] - b[0], c[1] - b[1], c[2] - b[2]};
        double cr = (u[1] * v[2] - u[2] * v[1]) * n[0] + (u[2] * v[0] - u[0] * v[2]) * n[1]
                  + (u[0] * v[1] - u[1] * v[0]) * n[2];
        double l2 = u[0] * u[0] + u[1] * u[1] + u[2] * u[2] + v[0] * v[0] + v[1] * v[1] + v[2] * v[2]
                  + w[0] * w[0] + w[1] * w[1] + w[2] * w[2];
        return l2 > 0 ? 2.0 * 1.7320508075688772 * cr / l2 : 0.0;
    }
    double q = 2.0;
    for (int c = 0; c < 4; c++) {
        const double *p = xyz + 3 * (int64_t)e[c];
        const double *pn = xyz + 3 * (int64_t)e[(c + 1) % 4], *pp = xyz + 3 * (int64_t)e[(c + 3) % 4];
        double a[3] = {pn[0] - p[0], pn[1] - p[1], pn[2] - p[2]};
        double b[3] = {pp[0] - p[0], pp[1] - p[1], pp[2] - p[2]};
        double cr = (a[1] * b[2] - a[2] * b[1]) * n[0] + (a[2] * b[0] - a[0] * b[2]) * n[1]
                  + (a[0] * b[1] - a[1] * b[0]) * n[2];
        double d = a[0] * a[0] + a[1] * a[1] + a[2] * a[2] + b[0] * b[0] + b[1] * b[1] + b[2] * b[2];
        double s = d > 0 ? 2.0 * cr / d : 0.0;
        if (s < q) q = s;
    }
    return q;
}

static double around(const double *xyz, const int32_t *el, int k, const double *normals,
                     const int64_t *start, const int32_t *items, int32_t v) {
    double q = 2.0;
    for (int64_t s = start[v]; s < start[v + 1]; s++) {
        int32_t e = items[s];
        double qq = k == 4 && !normals ? fm_tet_quality_idx(xyz, el + 4 * (int64_t)e)
                                       : surf_quality(xyz, el + (int64_t)k * e, k, normals + 3 * (int64_t)e);
        if (qq < q) q = qq;
    }
    return q;
}

/* elements el (ne x k): k = 4 and normals == NULL for tetrahedra; k = 3 or 4 with
 * normals (ne x 3) for surface elements.  start/items: node -> element CSR.
 * ids[nids], targets[nids x 3]: proposed moves.  halfway: also try the mid-point.
 * accepted[nids] receives 1 (moved to target), 2 (moved half-way) or 0. */
int fm_guarded_moves(double *xyz, int64_t nn, const int32_t *el, int64_t ne, int32_t k,
                     const double *normals, const int64_t *start, const int32_t *items,
                     const int32_t *ids, int64_t nids, const double *targets, int32_t halfway,
                     int8_t *accepted) {
    if (!xyz || !el || !start || !items || (!ids && nids) || (!targets && nids) || !accepted)
        return FM_ERR_ARG;
    if (nn < 0 || ne < 0 || nids < 0 || !(k == 3 || k == 4) || (k == 3 && !normals)) return FM_ERR_ARG;
    if (start[0] != 0 || start[nn] > (int64_t)k * ne) return FM_ERR_ARG;
    for (int64_t s = 0; s < start[nn]; s++) if (items[s] < 0 || items[s] >= ne) return FM_ERR_ARG;
    for (int64_t i = 0; i < (int64_t)k * ne; i++) if (el[i] < 0 || el[i] >= nn) return FM_ERR_ARG;
    for (int64_t i = 0; i < nids; i++) {
        int32_t v = ids[i];
        accepted[i] = 0;
        if (v < 0 || v >= nn) return FM_ERR_ARG;
        const double *t = targets + 3 * i;
        if (!isfinite(t[0]) || !isfinite(t[1]) || !isfinite(t[2])) continue;
        double *p = xyz + 3 * (int64_t)v;
        double keep[3] = {p[0], p[1], p[2]};
        double q0 = around(xyz, el, k, normals, start, items, v);
        for (int tries = 0; tries < (halfway ? 2 : 1); tries++) {
            double w = tries == 0 ? 1.0 : 0.5;
            for (int d = 0; d < 3; d++) p[d] = keep[d] + w * (t[d] - keep[d]);
            double q1 = around(xyz, el, k, normals, start, items, v);
            if (q1 > 0 && q1 >= q0) { accepted[i] = (int8_t)(tries + 1); break; }
            memcpy(p, keep, sizeof keep);
        }
    }
    return FM_OK;
}
