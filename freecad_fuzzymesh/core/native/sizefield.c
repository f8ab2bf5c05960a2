/* SPDX-License-Identifier: LGPL-2.1-or-later */
/* A graded spacing field of ball sources, evaluated through a bounding-volume tree.
 *
 *     h(x) = min_i  s * h_i + g * max(0, |x - c_i| - r_i)
 *
 * Source i is a ball (centre c_i, radius r_i) that wants the spacing h_i; s scales every
 * h_i (node-count control) and g = ratio - 1 is the growth slope.  The function is
 * g-Lipschitz, equals s * h_i on ball i and grows at slope g away from it: the lower
 * envelope of cones, as a gradation limit would make it.
 *
 * The tree (fm_sf_build) is a balanced median split of the sources along the widest of
 * four axes of each node, the centre's coordinates and the spacing over the slope h_i / g
 * (so that a node's smallest h_i is close to all of its sources'), LEAF sources a leaf, kept in caller-owned arrays (node boxes bound the
 * balls, each node knows its smallest h_i).  A query (fm_sf_eval) starts from the best
 * value it already has (the caller's cap, and the source that won the previous query:
 * neighbouring queries usually share their winner), then visits the nodes nearest first and
 * skips every node whose lower bound  s * hmin + g * dist(x, box)  is not below the best.
 * A ball lies in its node's box, so dist(x, box) <= max(0, |x - c| - r) and the bound
 * holds: the answer is exact (as the brute-force minimum), in any query order.  A node
 * also has a second bound,  s * amin + g * dist(x, centres)  with amin the smallest
 * h_i - gb r_i of its sources and "centres" the box of their centres (each source is at
 * least s h_i - g r_i + g |x - c_i|, and s h_i - g r_i >= s (h_i - gb r_i) while the query's
 * slope g is at most s gb, gb the slope of the build): where large balls of coarse sources
 * share a node with fine points (a thick wall's sources beside a fillet's) the ball box
 * reaches far and the first bound says little; the second one does not see the radii.
 * Over the corpus it halves the nodes a query visits on parts with tens of thousands of
 * sources (86 to 36 a point on elmer_shaft).
 *
 * fm_sf_box_min gives the smallest value over an axis-aligned box of queries, the same
 * way with box-to-box distances (a lower bound of the field in a region, exact up to the
 * box geometry).
 *
 * Status codes of fm_common.h; no allocation but a fixed traversal stack.
 */
#include "fm_common.h"
#include <math.h>

#define LEAF 8
#define STACK 192

/* node layout: box[6*n] = lo xyz, hi xyz of the balls; hmin[n]; cbox[6*n] the box of the
 * centres; amin[n] = min h_i - g r_i (g: the build's slope); span[2*n] = first, end (into
 * perm); kid[2*n] = children (-1 for a leaf) */

/* the split key of source i: a coordinate, or (axis 3) its spacing in length units of the
 * slope, h_i / g, so that a node holds sources alike in place and in spacing */
static inline double key(const double *c, const double *h, double ig, int axis, int64_t i) {
    return axis < 3 ? c[3 * i + axis] : h[i] * ig;
}

static void select_nth(int64_t *perm, const double *c, const double *h, double ig, int axis,
                       int64_t lo, int64_t hi, int64_t nth) {
    /* quickselect of perm[lo..hi) on the key, leaves perm[nth] in place */
    while (hi - lo > 1) {
        int64_t mid = lo + (hi - lo) / 2;
        /* median of three as the pivot */
        double a = key(c, h, ig, axis, perm[lo]), b = key(c, h, ig, axis, perm[mid]),
               d = key(c, h, ig, axis, perm[hi - 1]);
        double piv = (a < b) ? ((b < d) ? b : ((a < d) ? d : a))
                             : ((a < d) ? a : ((b < d) ? d : b));
        int64_t i = lo, j = hi - 1;
        while (i <= j) {
            while (key(c, h, ig, axis, perm[i]) < piv) i++;
            while (key(c, h, ig, axis, perm[j]) > piv) j--;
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

/* nodes needed for k sources: a bound the caller sizes its arrays with */
int64_t fm_sf_node_capacity(int64_t k) {
    if (k <= 0) return 1;
    int64_t leaves = 1;
    while (leaves * LEAF < k) leaves *= 2;
    return 2 * leaves + 1;
}

int fm_sf_build(const double *c, const double *r, const double *h, int64_t k, double g,
                int64_t *perm, double *box, double *hmin, double *cbox, double *amin,
                int64_t *span, int64_t *kid, int64_t cap_nodes, int64_t *n_nodes) {
    if (!c || !r || !h || !perm || !box || !hmin || !cbox || !amin || !span || !kid ||
        !n_nodes || k < 0)
        return FM_ERR_ARG;
    if (cap_nodes < fm_sf_node_capacity(k) || !(g > 0) || !isfinite(g)) return FM_ERR_ARG;
    double ig = 1.0 / g;
    for (int64_t i = 0; i < k; i++) {
        if (!isfinite(c[3 * i]) || !isfinite(c[3 * i + 1]) || !isfinite(c[3 * i + 2]) ||
            !isfinite(r[i]) || r[i] < 0 || !(h[i] > 0) || !isfinite(h[i]))
            return FM_ERR_ARG;
        perm[i] = i;
    }
    *n_nodes = 0;
    if (k == 0) return FM_OK;
    int64_t n = 1;
    span[0] = 0; span[1] = k;
    /* nodes are processed in creation order: a parent always before its children */
    for (int64_t node = 0; node < n; node++) {
        int64_t lo = span[2 * node], hi = span[2 * node + 1];
        double b[6] = { INFINITY, INFINITY, INFINITY, -INFINITY, -INFINITY, -INFINITY };
        double cl[3] = { INFINITY, INFINITY, INFINITY }, ch[3] = { -INFINITY, -INFINITY, -INFINITY };
        double hm = INFINITY, hx = -INFINITY, am = INFINITY;
        for (int64_t q = lo; q < hi; q++) {
            int64_t i = perm[q];
            if (h[i] - g * r[i] < am) am = h[i] - g * r[i];
            for (int a = 0; a < 3; a++) {
                double x = c[3 * i + a];
                if (x - r[i] < b[a]) b[a] = x - r[i];
                if (x + r[i] > b[3 + a]) b[3 + a] = x + r[i];
                if (x < cl[a]) cl[a] = x;
                if (x > ch[a]) ch[a] = x;
            }
            if (h[i] < hm) hm = h[i];
            if (h[i] > hx) hx = h[i];
        }
        for (int a = 0; a < 6; a++) box[6 * node + a] = b[a];
        for (int a = 0; a < 3; a++) { cbox[6 * node + a] = cl[a]; cbox[6 * node + 3 + a] = ch[a]; }
        hmin[node] = hm;
        amin[node] = am;
        kid[2 * node] = kid[2 * node + 1] = -1;
        if (hi - lo <= LEAF) continue;
        if (n + 2 > cap_nodes) return FM_ERR_INTERNAL;
        int axis = 0;
        double wide = ch[0] - cl[0];
        for (int a = 1; a < 3; a++)
            if (ch[a] - cl[a] > wide) { axis = a; wide = ch[a] - cl[a]; }
        if ((hx - hm) * ig > wide) axis = 3;
        int64_t mid = lo + (hi - lo) / 2;
        select_nth(perm, c, h, ig, axis, lo, hi, mid);
        kid[2 * node] = n;
        kid[2 * node + 1] = n + 1;
        span[2 * n] = lo; span[2 * n + 1] = mid;
        span[2 * n + 2] = mid; span[2 * n + 3] = hi;
        n += 2;
    }
    *n_nodes = n;
    /* what a query relies on: spans within the sources, children after their parent */
    for (int64_t q = 0; q < n; q++) {
        if (span[2 * q] < 0 || span[2 * q + 1] > k || span[2 * q] > span[2 * q + 1])
            return FM_ERR_INTERNAL;
        if (kid[2 * q] >= n || kid[2 * q + 1] >= n ||
            (kid[2 * q] >= 0 && (kid[2 * q] <= q || kid[2 * q + 1] <= q)))
            return FM_ERR_INTERNAL;
    }
    return FM_OK;
}

/* squared distance between the query box [ql, qh] and the box b (lo xyz, hi xyz) */
static inline double box_dist2(const double *ql, const double *qh, const double *b) {
    double s = 0.0;
    for (int a = 0; a < 3; a++) {
        double d = 0.0;
        if (qh[a] < b[a]) d = b[a] - qh[a];
        else if (ql[a] > b[3 + a]) d = ql[a] - b[3 + a];
        s += d * d;
    }
    return s;
}

/* squared distance from the centre of source i to the query box [ql, qh] */
static inline double source_dist2(const double *c, int64_t i, const double *ql,
                                  const double *qh) {
    double d2 = 0.0;
    for (int a = 0; a < 3; a++) {
        double x = c[3 * i + a], d = 0.0;
        if (x < ql[a]) d = ql[a] - x;
        else if (x > qh[a]) d = x - qh[a];
        d2 += d * d;
    }
    return d2;
}

/* value of source i at the query box [ql, qh] (its smallest over the box) */
static inline double source_value(const double *c, const double *r, const double *h,
                                  int64_t i, const double *ql, const double *qh, double s,
                                  double g) {
    double d = sqrt(source_dist2(c, i, ql, qh)) - r[i];
    return s * h[i] + (d > 0.0 ? g * d : 0.0);
}

/* the lower bound of node k at the query box [ql, qh], or +inf where it is not below lim:
 * the ball box's (s hmin + g dist), then, with cone, the centres' box's (s amin + g dist);
 * squared distances are compared with the reach lim leaves first */
static inline double child_bound(const double *box, const double *hmin, const double *cbox,
                                 const double *amin, int cone, int64_t k, const double *ql,
                                 const double *qh, double s, double g, double ig, double lim) {
    double t = (lim - s * hmin[k]) * ig;
    if (!(t > 0.0)) return INFINITY;
    double d2 = box_dist2(ql, qh, box + 6 * k);
    if (d2 >= t * t) return INFINITY;
    double b = s * hmin[k] + g * sqrt(d2);
    if (cone) {
        double u = (lim - s * amin[k]) * ig;
        if (!(u > 0.0)) return INFINITY;
        double e2 = box_dist2(ql, qh, cbox + 6 * k);
        if (e2 >= u * u) return INFINITY;
        double c = s * amin[k] + g * sqrt(e2);
        if (c > b) b = c;
    }
    return b;
}

/* best value at the query box, starting from *best (and index *who); 0 or FM_ERR_INTERNAL.
 * A node is skipped once its lower bound reaches keep * best (keep = 1 - eps): the answer
 * is then at most best / keep, i.e. within a relative eps / (1 - eps) of the minimum.
 * Distances are compared squared against the reach a bound leaves, so a square root is
 * taken only for what is kept. */
static int query(const double *c, const double *r, const double *h, const int64_t *perm,
                 const double *box, const double *hmin, const double *cbox,
                 const double *amin, double gb, const int64_t *span,
                 const int64_t *kid, const double *ql, const double *qh, double s, double g,
                 double keep, double *best, int64_t *who) {
    int64_t stack[STACK];
    double bound[STACK];
    int top = 0;
    double ig = g > 0.0 ? 1.0 / g : INFINITY;
    /* the second bound of a node, from the box of its centres: each source is at least
     * s h_i - g r_i + g dist(x, centres), and s h_i - g r_i >= s (h_i - gb r_i) >= s amin
     * while g <= s gb (gb: the slope the tree was built with) */
    int cone = g > 0.0 && g <= s * gb;
    stack[top] = 0;
    bound[top] = s * hmin[0] + g * sqrt(box_dist2(ql, qh, box));
    top++;
    while (top > 0) {
        top--;
        int64_t node = stack[top];
        if (bound[top] >= keep * *best) continue;
        int64_t k0 = kid[2 * node];
        if (k0 < 0) {
            for (int64_t q = span[2 * node]; q < span[2 * node + 1]; q++) {
                int64_t i = perm[q];
                double sh = s * h[i];
                if (sh >= *best) continue;
                double reach = r[i] + (*best - sh) * ig;     /* beyond it, no better */
                double d2 = source_dist2(c, i, ql, qh);
                if (d2 >= reach * reach) continue;
                double d = sqrt(d2) - r[i];
                double v = sh + (d > 0.0 ? g * d : 0.0);
                if (v < *best) { *best = v; *who = i; }
            }
            continue;
        }
        int64_t k1 = kid[2 * node + 1];
        if (top + 2 > STACK) return FM_ERR_INTERNAL;
        double lim = keep * *best;
        double b0 = child_bound(box, hmin, cbox, amin, cone, k0, ql, qh, s, g, ig, lim);
        double b1 = child_bound(box, hmin, cbox, amin, cone, k1, ql, qh, s, g, ig, lim);
        /* the nearer child goes on top, so it is visited first */
        if (b0 <= b1) {
            if (b1 < lim) { stack[top] = k1; bound[top] = b1; top++; }
            if (b0 < lim) { stack[top] = k0; bound[top] = b0; top++; }
        } else {
            if (b0 < lim) { stack[top] = k0; bound[top] = b0; top++; }
            if (b1 < lim) { stack[top] = k1; bound[top] = b1; top++; }
        }
    }
    return FM_OK;
}

/* the arguments of a query: the tree arrays as fm_sf_build made them (their consistency is
 * its work, done once: a field is queried thousands of times, a few hundred points at a
 * time), a positive scale and a non-negative finite slope */
static int check_tree(const double *c, const double *r, const double *h, const int64_t *perm,
                      const double *box, const double *hmin, const double *cbox,
                 const double *amin, double gb, const int64_t *span,
                      const int64_t *kid, int64_t k, int64_t n_nodes, double s, double g) {
    if (!c || !r || !h || !perm || !box || !hmin || !span || !kid || k < 0 || n_nodes < 0)
        return FM_ERR_ARG;
    if ((k == 0) != (n_nodes == 0) || n_nodes > fm_sf_node_capacity(k)) return FM_ERR_ARG;
    if (!(s > 0) || !isfinite(s) || !(g >= 0) || !isfinite(g)) return FM_ERR_ARG;
    return FM_OK;
}

/* out[j] = min(cap[j], h(P_j)) for np points (cap may be NULL: +inf); who[j] (may be NULL)
 * the winning source, -1 where the cap stayed.  eps in [0, 0.5): the relative tolerance of
 * the search (0: exact; out[j] <= min / (1 - eps) otherwise, and never above cap[j]).
 *
 * Points go in blocks of BLOCK consecutive ones (the callers' points come in spatial
 * order: lattices, bucket samples): one box query bounds the field from below over the
 * block's bounding box, and every point whose cap is at most that bound is answered with
 * its cap at once (far from the sources the field cannot go below the user's spacing, and
 * proving that point by point is the expensive case).  The others are searched one by
 * one, each starting from the previous point's winner. */
#define BLOCK 32
int fm_sf_eval(const double *c, const double *r, const double *h, const int64_t *perm,
               const double *box, const double *hmin, const double *cbox,
                 const double *amin, double gb, const int64_t *span,
               const int64_t *kid, int64_t k, int64_t n_nodes, double s, double g,
               const double *P, int64_t np, const double *cap, double eps, double *out,
               int64_t *who) {
    int st = check_tree(c, r, h, perm, box, hmin, cbox, amin, gb, span, kid, k, n_nodes, s, g);
    if (st != FM_OK) return st;
    if ((!P && np) || !out || np < 0 || !(eps >= 0.0 && eps < 0.5)) return FM_ERR_ARG;
    double keep = 1.0 - eps;
    int64_t last = -1;
    for (int64_t b0 = 0; b0 < np; b0 += BLOCK) {
        int64_t b1 = b0 + BLOCK < np ? b0 + BLOCK : np;
        unsigned char done[BLOCK];
        double lo[3] = { INFINITY, INFINITY, INFINITY }, hi[3] = { -INFINITY, -INFINITY, -INFINITY };
        double capmax = -INFINITY;
        for (int64_t j = b0; j < b1; j++) {
            const double *x = P + 3 * j;
            double cj = cap ? cap[j] : INFINITY;
            if (isnan(cj)) cj = INFINITY;
            out[j] = cj;
            if (who) who[j] = -1;
            done[j - b0] = !(k > 0 && isfinite(x[0]) && isfinite(x[1]) && isfinite(x[2]));
            if (done[j - b0]) continue;
            for (int a = 0; a < 3; a++) {
                if (x[a] < lo[a]) lo[a] = x[a];
                if (x[a] > hi[a]) hi[a] = x[a];
            }
            if (cj > capmax) capmax = cj;
        }
        if (cap && b1 - b0 > 1 && capmax > -INFINITY && isfinite(capmax)) {
            double L = capmax;
            int64_t w = -1;
            st = query(c, r, h, perm, box, hmin, cbox, amin, gb, span, kid, lo, hi, s, g, 1.0, &L, &w);
            if (st != FM_OK) return st;
            for (int64_t j = b0; j < b1; j++)
                if (!done[j - b0] && out[j] <= L) done[j - b0] = 1;
        }
        for (int64_t j = b0; j < b1; j++) {
            if (done[j - b0]) continue;
            const double *x = P + 3 * j;
            double best = out[j];
            int64_t w = -1;
            if (last >= 0) {
                double v = source_value(c, r, h, last, x, x, s, g);
                if (v < best) { best = v; w = last; }
            }
            st = query(c, r, h, perm, box, hmin, cbox, amin, gb, span, kid, x, x, s, g, keep, &best, &w);
            if (st != FM_OK) return st;
            if (w >= 0) last = w;
            out[j] = best;
            if (who) who[j] = w;
        }
    }
    return FM_OK;
}

/* out[j] = the smallest value of h over the box [lo_j, hi_j] (boxes as (nb, 6) rows of
 * lo xyz, hi xyz); +inf without sources */
int fm_sf_box_min(const double *c, const double *r, const double *h, const int64_t *perm,
                  const double *box, const double *hmin, const double *cbox,
                 const double *amin, double gb, const int64_t *span,
                  const int64_t *kid, int64_t k, int64_t n_nodes, double s, double g,
                  const double *boxes, int64_t nb, double *out) {
    int st = check_tree(c, r, h, perm, box, hmin, cbox, amin, gb, span, kid, k, n_nodes, s, g);
    if (st != FM_OK) return st;
    if ((!boxes && nb) || !out || nb < 0) return FM_ERR_ARG;
    for (int64_t j = 0; j < nb; j++) {
        const double *q = boxes + 6 * j;
        double best = INFINITY;
        int64_t w = -1;
        if (k > 0) {
            st = query(c, r, h, perm, box, hmin, cbox, amin, gb, span, kid, q, q + 3, s, g, 1.0, &best, &w);
            if (st != FM_OK) return st;
        }
        out[j] = best;
    }
    return FM_OK;
}
