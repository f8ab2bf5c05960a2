/* SPDX-License-Identifier: LGPL-2.1-or-later */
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

/* node -> element CSR by counting sort: start (nn + 1), items (k * ne) */
int fm_node_csr(const int32_t *el, int64_t ne, int32_t k, int64_t nn, int64_t *start, int32_t *items) {
    if (!el || !start || !items || ne < 0 || nn < 0 || k < 1 || ne >= INT32_MAX) return FM_ERR_ARG;
    for (int64_t i = 0; i < (int64_t)k * ne; i++) if (el[i] < 0 || el[i] >= nn) return FM_ERR_ARG;
    memset(start, 0, (size_t)(nn + 1) * sizeof(int64_t));
    for (int64_t i = 0; i < (int64_t)k * ne; i++) start[el[i] + 1]++;
    for (int64_t v = 0; v < nn; v++) start[v + 1] += start[v];
    for (int64_t e = 0; e < ne; e++)
        for (int j = 0; j < k; j++) {
            int32_t v = el[(int64_t)k * e + j];
            items[start[v]++] = (int32_t)e;
        }
    for (int64_t v = nn; v > 0; v--) start[v] = start[v - 1];
    start[0] = 0;
    return FM_OK;
}

/* Guarded Laplacian sweeps over the tetrahedra: each node of ids[] in turn goes to the
 * mean of the other nodes of its tetrahedra (each neighbour weighted by the number of
 * tetrahedra it shares with the node), or half-way, when that neither inverts an element
 * nor lowers the worst one around it (Gauss-Seidel order).  Element qualities are cached,
 * a trial stops at the first element that would get worse than the worst one before, and
 * a node whose target is within 1e-3 of its mean edge length stays.  moves[it] receives
 * the number of nodes moved in sweep it. */
int fm_laplace_tets(double *xyz, int64_t nn, const int32_t *tets, int64_t nt,
                    const int64_t *start, const int32_t *items, const int32_t *ids, int64_t nids,
                    int32_t iterations, int64_t *moves, int64_t cap_bytes) {
    if (!xyz || !tets || !start || !items || (!ids && nids) || !moves || nn < 0 || nt < 0 ||
        nids < 0 || iterations < 0)
        return FM_ERR_ARG;
    if (start[0] != 0 || start[nn] != 4 * nt) return FM_ERR_ARG;
    for (int64_t s = 0; s < start[nn]; s++) if (items[s] < 0 || items[s] >= nt) return FM_ERR_ARG;
    for (int64_t i = 0; i < 4 * nt; i++) if (tets[i] < 0 || tets[i] >= nn) return FM_ERR_ARG;
    for (int64_t i = 0; i < nids; i++) if (ids[i] < 0 || ids[i] >= nn) return FM_ERR_ARG;
    double *q = fm_alloc((size_t)nt, sizeof(double), cap_bytes > 0 ? (size_t)cap_bytes : 0);
    double *qn = fm_alloc(4096, sizeof(double), 0);
    if (!q || !qn) { free(q); free(qn); return FM_ERR_NOMEM; }
    for (int64_t t = 0; t < nt; t++) q[t] = fm_tet_quality_idx(xyz, tets + 4 * t);
    for (int32_t it = 0; it < iterations; it++) {
        int64_t moved = 0;
        for (int64_t i = 0; i < nids; i++) {
            int32_t v = ids[i];
            int64_t deg = start[v + 1] - start[v];
            if (deg == 0 || deg > 4096) continue;
            double c[3] = {0, 0, 0}, len = 0;
            int64_t cnt = 0;
            double *p = xyz + 3 * (int64_t)v;
            double q0 = 2.0;
            for (int64_t s = start[v]; s < start[v + 1]; s++) {
                const int32_t *t = tets + 4 * (int64_t)items[s];
                if (q[items[s]] < q0) q0 = q[items[s]];
                for (int j = 0; j < 4; j++) if (t[j] != v) {
                    const double *u = xyz + 3 * (int64_t)t[j];
                    c[0] += u[0]; c[1] += u[1]; c[2] += u[2];
                    len += fm_dist(u, p);
                    cnt++;
                }
            }
            c[0] /= cnt; c[1] /= cnt; c[2] /= cnt; len /= cnt;
            if (fm_dist(c, p) < 1e-3 * len) continue;
            double keep[3] = {p[0], p[1], p[2]};
            for (int tries = 0; tries < 2; tries++) {
                double w = tries == 0 ? 1.0 : 0.5;
                for (int d = 0; d < 3; d++) p[d] = keep[d] + w * (c[d] - keep[d]);
                int ok = 1;
                for (int64_t s = start[v]; s < start[v + 1] && ok; s++) {
                    double qq = fm_tet_quality_idx(xyz, tets + 4 * (int64_t)items[s]);
                    if (!(qq > 0) || qq < q0) ok = 0;
                    qn[s - start[v]] = qq;
                }
                if (ok) {
                    for (int64_t s = start[v]; s < start[v + 1]; s++) q[items[s]] = qn[s - start[v]];
                    moved++;
                    break;
                }
                memcpy(p, keep, sizeof keep);
            }
        }
        moves[it] = moved;
    }
    free(q); free(qn);
    return FM_OK;
}
