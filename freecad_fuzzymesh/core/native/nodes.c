/* SPDX-License-Identifier: LGPL-2.1-or-later */
/* Bucketing node generation (paper, section 3.3).
 *
 * Entry points:
 *
 *   fm_accept       criterion (b) alone: greedy acceptance of caller-given candidates in the
 *                   given order on a uniform bucket grid (used for face nodes).
 *   fm_tile_inside  the face candidates: the points of lattice tiles inside the face's
 *                   boundary loops (each lattice row a scanline, the even-odd rule).
 *   fm_tile_interp  the spacing at face candidates from its samples on every stride-th point
 *                   of their lattice tiles.
 *   fm_fill_volume  the whole volume fill: buckets classified inside / outside / boundary
 *                   once, lattice candidates generated bucket by bucket, criterion (a) node by
 *                   node only in boundary buckets, criterion (b) against the nodes of the
 *                   bucket and its neighbours.
 *
 * Spacing rule: a candidate c is accepted when no accepted node n (fixed nodes count as
 * accepted) lies closer than  ratio * min(h_c, h_n)  (fm_accept) or  ratio * (h_c + h_n) / 2
 * (fm_fill_volume: the spacing at the midpoint, to first order, so that a graded field is
 * followed on its coarse side as well as on its fine side).
 */
#include "fm_common.h"
#include "fm_ray.h"
#include <math.h>
#include <string.h>

/* ------------------------------------------------------------------------------------- */
/* fm_accept: uniform bucket grid                                                          */
/* ------------------------------------------------------------------------------------- */

typedef struct {
    double lo[3], cell;
    int64_t n[3];
    int64_t *head;   /* per bucket: first node, -1 none */
    int64_t *next;   /* per node: next node in the same bucket */
} Grid;

static int64_t cell_of(const Grid *g, const double *p, int64_t *ijk) {
    for (int d = 0; d < 3; d++) {
        int64_t i = (int64_t)floor((p[d] - g->lo[d]) / g->cell);
        if (i < 0) i = 0;
        if (i >= g->n[d]) i = g->n[d] - 1;
        ijk[d] = i;
    }
    return (ijk[0] * g->n[1] + ijk[1]) * g->n[2] + ijk[2];
}

/* fixed: nf x 3 with spacing hf; cand: nc x 3 with spacing hc; out accept[nc] (0/1).
 * Returns FM_OK or an error code. */
int fm_accept(const double *fixed, const double *hf, int64_t nf,
              const double *cand, const double *hc, int64_t nc,
              double ratio, int8_t *accept, int64_t cap_bytes) {
    if ((nf && (!fixed || !hf)) || (nc && (!cand || !hc || !accept)) || nf < 0 || nc < 0 ||
        !(ratio > 0) || !isfinite(ratio))
        return FM_ERR_ARG;
    size_t cap = cap_bytes > 0 ? (size_t)cap_bytes : 0;
    if (nc == 0) return FM_OK;
    Grid g;
    double hi[3], hmax = 0;
    for (int d = 0; d < 3; d++) { g.lo[d] = INFINITY; hi[d] = -INFINITY; }
    for (int pass = 0; pass < 2; pass++) {
        const double *P = pass ? cand : fixed, *H = pass ? hc : hf;
        int64_t n = pass ? nc : nf;
        for (int64_t i = 0; i < n; i++) {
            if (!(H[i] > 0) || !isfinite(H[i])) return FM_ERR_ARG;
            if (H[i] > hmax) hmax = H[i];
            for (int d = 0; d < 3; d++) {
                double x = P[3 * i + d];
                if (!isfinite(x)) return FM_ERR_ARG;
                if (x < g.lo[d]) g.lo[d] = x;
                if (x > hi[d]) hi[d] = x;
            }
        }
    }
    g.cell = hmax * ratio;
    int64_t total = 1;
    for (int d = 0; d < 3; d++) {
        double ext = hi[d] - g.lo[d];
        int64_t k = (int64_t)(ext / g.cell) + 1;
        if (k < 1) k = 1;
        g.n[d] = k;
    }
    /* keep the bucket count near the node count: enlarge cells if the box is sparse */
    for (;;) {
        total = g.n[0] * g.n[1] * g.n[2];
        if (total <= 4 * (nf + nc) + 64) break;
        g.cell *= 1.26;
        for (int d = 0; d < 3; d++) g.n[d] = (int64_t)((hi[d] - g.lo[d]) / g.cell) + 1;
    }
    g.head = fm_alloc((size_t)total, sizeof(int64_t), cap);
    g.next = fm_alloc((size_t)(nf + nc), sizeof(int64_t), cap);
    double *pts = fm_alloc((size_t)(nf + nc) * 4, sizeof(double), cap);
    if (!g.head || !g.next || !pts) { free(g.head); free(g.next); free(pts); return FM_ERR_NOMEM; }
    memset(g.head, 0xff, (size_t)total * sizeof(int64_t));
    int64_t count = 0;
    int64_t ijk[3];
    for (int64_t i = 0; i < nf; i++) {
        double *q = pts + 4 * count;
        q[0] = fixed[3 * i]; q[1] = fixed[3 * i + 1]; q[2] = fixed[3 * i + 2]; q[3] = hf[i];
        int64_t c = cell_of(&g, q, ijk);
        g.next[count] = g.head[c]; g.head[c] = count; count++;
    }
    /* reach: how many cells around must be searched (distance < ratio*hmax <= cell) */
    int64_t reach = (int64_t)ceil(ratio * hmax / g.cell);
    if (reach < 1) reach = 1;
    for (int64_t i = 0; i < nc; i++) {
        const double *p = cand + 3 * i;
        double h = hc[i];
        int64_t c = cell_of(&g, p, ijk);
        (void)c;
        int ok = 1;
        for (int64_t a = ijk[0] - reach; ok && a <= ijk[0] + reach; a++) {
            if (a < 0 || a >= g.n[0]) continue;
            for (int64_t b = ijk[1] - reach; ok && b <= ijk[1] + reach; b++) {
                if (b < 0 || b >= g.n[1]) continue;
                for (int64_t e = ijk[2] - reach; ok && e <= ijk[2] + reach; e++) {
                    if (e < 0 || e >= g.n[2]) continue;
                    for (int64_t k = g.head[(a * g.n[1] + b) * g.n[2] + e]; k >= 0; k = g.next[k]) {
                        const double *q = pts + 4 * k;
                        double hm = h < q[3] ? h : q[3];
                        double r = ratio * hm;
                        double dx = p[0] - q[0], dy = p[1] - q[1], dz = p[2] - q[2];
                        if (dx * dx + dy * dy + dz * dz < r * r) { ok = 0; break; }
                    }
                }
            }
        }
        accept[i] = (int8_t)ok;
        if (ok) {
            double *q = pts + 4 * count;
            q[0] = p[0]; q[1] = p[1]; q[2] = p[2]; q[3] = h;
            int64_t cc = cell_of(&g, q, ijk);
            g.next[count] = g.head[cc]; g.head[cc] = count; count++;
        }
    }
    free(g.head); free(g.next); free(pts);
    return FM_OK;
}

/* ------------------------------------------------------------------------------------- */
/* fm_tile_interp: a field sampled on every stride-th lattice point of tiles, in between    */
/* ------------------------------------------------------------------------------------- */
/*
 * Face candidates lie on tiles of (u, v) lattices, tile k with mu[k] x mv[k] points.  The
 * field is known on each tile's coarse nodes: lattice indices 0, stride, 2 stride, ... and
 * the last one along each direction, cu[k] x cv[k] of them, row-major from hc[off[k]].
 * out[p] is the bilinear interpolation at lattice point (i[p], j[p]) of tile t[p] in its
 * coarse cell (the arithmetic of cad.domain's former numpy version, step for step).
 */
int fm_tile_interp(const int64_t *t, const int64_t *i, const int64_t *j, int64_t n,
                   const int64_t *mu, const int64_t *mv, const int64_t *cu, const int64_t *cv,
                   const int64_t *off, int64_t ntiles, int64_t stride, const double *hc,
                   int64_t nc, double *out) {
    if ((n && (!t || !i || !j || !out)) || n < 0 || ntiles < 0 || nc < 0 || stride < 1 ||
        (ntiles && (!mu || !mv || !cu || !cv || !off)) || (nc && !hc))
        return FM_ERR_ARG;
    for (int64_t k = 0; k < ntiles; k++)
        if (mu[k] < 1 || mv[k] < 1 || cu[k] < 1 || cv[k] < 1 || off[k] < 0 ||
            off[k] > nc - cu[k] * cv[k])
            return FM_ERR_ARG;
    for (int64_t p = 0; p < n; p++) {
        int64_t k = t[p], ii = i[p], jj = j[p];
        if (k < 0 || k >= ntiles || ii < 0 || ii >= mu[k] || jj < 0 || jj >= mv[k]) return FM_ERR_ARG;
        int64_t a0 = ii / stride, b0 = jj / stride;
        int64_t amax = cu[k] - 2 > 0 ? cu[k] - 2 : 0, bmax = cv[k] - 2 > 0 ? cv[k] - 2 : 0;
        if (a0 > amax) a0 = amax;
        if (b0 > bmax) b0 = bmax;
        int64_t a1 = a0 + 1 < cu[k] - 1 ? a0 + 1 : cu[k] - 1;
        int64_t b1 = b0 + 1 < cv[k] - 1 ? b0 + 1 : cv[k] - 1;
        int64_t i0 = a0 * stride, j0 = b0 * stride;
        int64_t i1 = a1 * stride < mu[k] - 1 ? a1 * stride : mu[k] - 1;
        int64_t j1 = b1 * stride < mv[k] - 1 ? b1 * stride : mv[k] - 1;
        double fu = i1 > i0 ? (double)(ii - i0) / (double)(i1 - i0) : 0.0;
        double fv = j1 > j0 ? (double)(jj - j0) / (double)(j1 - j0) : 0.0;
        const double *h = hc + off[k];
        double h00 = h[a0 * cv[k] + b0], h01 = h[a0 * cv[k] + b1];
        double h10 = h[a1 * cv[k] + b0], h11 = h[a1 * cv[k] + b1];
        out[p] = (1 - fu) * ((1 - fv) * h00 + fv * h01) + fu * ((1 - fv) * h10 + fv * h11);
    }
    return FM_OK;
}

/* ------------------------------------------------------------------------------------- */
/* fm_tile_inside: the lattice points of tiles that lie inside a face's boundary loops     */
/* ------------------------------------------------------------------------------------- */
/*
 * tiles (ntiles x 6): u_a, u_b, v_a, v_b, mu, mv: the mu x mv cell centres of the (u, v)
 * rectangle, u = u_a + (i + 0.5) du, v = v_a + (j + 0.5) dv with du = (u_b - u_a) / mu and
 * dv likewise.  Each lattice row (a tile's j) is a scanline: the wall segments (nw x 4:
 * a_u, a_v, b_u, b_v) with v_lo <= v < v_hi cross it, the crossings sorted along u pair up
 * (the even-odd rule) and the cell centres between a pair are inside.  The inside points are
 * written tile after tile, each tile in (i, j) order with j fastest: uv (2 each), pt (tile),
 * pi, pj; at most cap of them, *n_out the count (call again with room for all when it is
 * larger than cap).
 */
typedef struct { double v; int64_t row; } RowKey;

static int rowkey_cmp(const void *pa, const void *pb) {
    const RowKey *a = pa, *b = pb;
    if (a->v < b->v) return -1;
    if (a->v > b->v) return 1;
    return (a->row > b->row) - (a->row < b->row);
}

static int dbl_cmp(const void *pa, const void *pb) {
    double a = *(const double *)pa, b = *(const double *)pb;
    return (a > b) - (a < b);
}

/* first index of the sorted keys whose v is >= x */
static int64_t first_at_least(const RowKey *k, int64_t n, double x) {
    int64_t lo = 0, hi = n;
    while (lo < hi) {
        int64_t m = (lo + hi) >> 1;
        if (k[m].v < x) lo = m + 1; else hi = m;
    }
    return lo;
}

int fm_tile_inside(const double *tiles, int64_t ntiles, const double *walls, int64_t nw,
                   int64_t cap, double *uv, int64_t *pt, int64_t *pi, int64_t *pj,
                   int64_t *n_out, int64_t cap_bytes) {
    if (!n_out || ntiles < 0 || nw < 0 || cap < 0 || (ntiles && !tiles) || (nw && !walls) ||
        (cap && (!uv || !pt || !pi || !pj)))
        return FM_ERR_ARG;
    *n_out = 0;
    int64_t nrow = 0, big = 0;
    for (int64_t k = 0; k < ntiles; k++) {
        double m = tiles[6 * k + 4], n = tiles[6 * k + 5];
        if (!(m >= 1 && n >= 1 && m <= 1e9 && n <= 1e9)) return FM_ERR_ARG;
        for (int d = 0; d < 4; d++) if (!isfinite(tiles[6 * k + d])) return FM_ERR_ARG;
        int64_t mu = (int64_t)m, mv = (int64_t)n;
        nrow += mv;
        if ((mu + 1) * mv > big) big = (mu + 1) * mv;
    }
    for (int64_t w = 0; w < 4 * nw; w++) if (!isfinite(walls[w])) return FM_ERR_ARG;
    size_t capb = cap_bytes > 0 ? (size_t)cap_bytes : 0;
    int st = FM_OK;
    RowKey *keys = fm_alloc((size_t)nrow, sizeof(RowKey), capb);
    int64_t *cstart = fm_alloc((size_t)nrow + 1, sizeof(int64_t), capb);
    int32_t *run = fm_alloc((size_t)big, sizeof(int32_t), capb);   /* per tile: (mu + 1) x mv */
    double *cu = NULL;
    int64_t *fill = NULL;
    if (!keys || !cstart || !run) { st = FM_ERR_NOMEM; goto done; }
    /* the rows' v, sorted (ties by row) */
    {
        int64_t row = 0;
        for (int64_t k = 0; k < ntiles; k++) {
            const double *tk = tiles + 6 * k;
            int64_t mv = (int64_t)tk[5];
            double dv = (tk[3] - tk[2]) / (double)mv;
            for (int64_t j = 0; j < mv; j++, row++) {
                keys[row].v = tk[2] + ((double)j + 0.5) * dv;
                keys[row].row = row;
            }
        }
        qsort(keys, (size_t)nrow, sizeof(RowKey), rowkey_cmp);
    }
    /* the crossings of each row (CSR by row): count, then fill */
    for (int pass = 0; pass < 2; pass++) {
        for (int64_t w = 0; w < nw; w++) {
            const double *sw = walls + 4 * w;
            double vlo = sw[1] < sw[3] ? sw[1] : sw[3], vhi = sw[1] < sw[3] ? sw[3] : sw[1];
            int64_t j0 = first_at_least(keys, nrow, vlo), j1 = first_at_least(keys, nrow, vhi);
            for (int64_t q = j0; q < j1; q++) {
                int64_t r = keys[q].row;
                if (pass == 0) { cstart[r + 1]++; continue; }
                double t = (keys[q].v - sw[1]) / (sw[3] - sw[1]);
                cu[cstart[r] + fill[r]++] = sw[0] + t * (sw[2] - sw[0]);
            }
        }
        if (pass == 0) {
            for (int64_t r = 0; r < nrow; r++) cstart[r + 1] += cstart[r];
            cu = fm_alloc((size_t)(cstart[nrow] > 0 ? cstart[nrow] : 1), sizeof(double), capb);
            fill = fm_alloc((size_t)nrow, sizeof(int64_t), capb);
            if (!cu || !fill) { st = FM_ERR_NOMEM; goto done; }
        }
    }
    int64_t row = 0, n = 0;
    for (int64_t k = 0; k < ntiles; k++) {
        const double *tk = tiles + 6 * k;
        int64_t mu = (int64_t)tk[4], mv = (int64_t)tk[5];
        double du = (tk[1] - tk[0]) / (double)mu, dv = (tk[3] - tk[2]) / (double)mv;
        memset(run, 0, (size_t)((mu + 1) * mv) * sizeof(int32_t));
        /* per row j: +1 at the first cell centre past a pair's start, -1 past its end */
        for (int64_t j = 0; j < mv; j++, row++) {
            int32_t *rj = run + j * (mu + 1);
            double *c = cu + cstart[row];
            int64_t nc = cstart[row + 1] - cstart[row];
            if (nc > 1) qsort(c, (size_t)nc, sizeof(double), dbl_cmp);
            for (int64_t q = 0; q + 1 < nc; q += 2)
                for (int e = 0; e < 2; e++) {
                    double x = ceil((c[q + e] - tk[0]) / du - 0.5);
                    if (!(x >= 0)) x = 0;
                    if (x > (double)mu) x = (double)mu;
                    rj[(int64_t)x] += e ? -1 : 1;
                }
            for (int64_t i = 1; i < mu; i++) rj[i] += rj[i - 1];
        }
        for (int64_t i = 0; i < mu; i++)
            for (int64_t j = 0; j < mv; j++) {
                if (run[j * (mu + 1) + i] <= 0) continue;
                if (n < cap) {
                    uv[2 * n] = tk[0] + ((double)i + 0.5) * du;
                    uv[2 * n + 1] = tk[2] + ((double)j + 0.5) * dv;
                    pt[n] = k; pi[n] = i; pj[n] = j;
                }
                n++;
            }
    }
    *n_out = n;
done:
    free(keys); free(cstart); free(run); free(cu); free(fill);
    return st;
}

/* ------------------------------------------------------------------------------------- */
/* fm_fill_volume                                                                          */
/* ------------------------------------------------------------------------------------- */
/*
 * Buckets.  The super-hexahedron is a grid of root cubes of side S0; the caller splits cubes
 * into 8 children where the spacing is small (an octree per root cube, buckets = leaves, side
 * one and a half to three local spacings).  Tree node t has its first child at child[t]
 * (children are child[t] .. child[t]+7, child index 4*cx + 2*cy + cz, always after their
 * parent), or -1 for a bucket.  A bucket carries 27 samples of h on the 3x3x3 points of its
 * half-cells (the background grid, trilinear inside each half-cell), or the field is the
 * constant h_const.
 *
 *      root cube           buckets (leaves)         samples of one bucket
 *   +-------+-------+    +---+---+-------+          o---o---o
 *   |       |       |    +---+---+       |          |   |   |   half-cell <= local h
 *   |       |       |    +---+---+       |          o---o---o
 *   +-------+-------+    |       |       |          |   |   |
 *                        +-------+-------+          o---o---o
 *
 * Classes.  Each bucket gets, once, the list of surface triangles that come within
 * margin * h_max(bucket) of it (conservative: bounding box and plane distance).  A bucket with
 * a non-empty list is a boundary bucket.  The other buckets are joined across their faces into
 * connected regions (union-find = flood fill); no triangle crosses a region, so a region is
 * wholly inside or wholly outside: the region touching the super-box border is outside, any
 * other region (an interior void, or the inside) is decided by one ray-parity test.
 *
 * Candidates.  Buckets are visited in octree order; in each, candidates lie on a lattice of
 * n^3 points (cell centred) with n = ceil(side * lattice / h_min(bucket)), optionally moved by
 * a deterministic jitter, and are visited lexicographically from the low corner.  Outside
 * buckets are skipped whole; inside buckets need only criterion (b); boundary buckets also test
 * the margin (point-triangle distance to the bucket's list) and IN/OUT (ray parity).
 */

typedef struct {
    /* tree */
    int64_t nt;              /* tree nodes */
    const int64_t *child;
    double *lo;              /* 3 per tree node */
    double *side;            /* per tree node */
    double *hhi;             /* per tree node: max spacing of its samples and fixed nodes */
    int64_t *head;           /* per tree node (leaves): first accepted node, -1 none */
    int64_t *parent;         /* per tree node: parent, -1 for a root */
    int8_t *filled;          /* per tree node: some node lies in its subtree */
    double rlo[3], S0;
    double hroot;            /* max of hhi over the roots */
    int64_t rn[3];
    /* accepted nodes */
    double *P;               /* 4 per node: x y z h */
    int64_t *nxt;
    int64_t np, npcap;
    /* budget */
    size_t used, cap;
} Ctx;

static void *budget_alloc(Ctx *c, size_t n, size_t size) {
    if (size && n > SIZE_MAX / size) return NULL;
    size_t b = n * size;
    if (c->cap && (b > c->cap || c->used > c->cap - b)) return NULL;
    void *p = calloc(n ? n : 1, size);
    if (p) c->used += b;
    return p;
}

/* room for at least `want` nodes (1.5 x growth, less near the memory cap) */
static int grow_nodes(Ctx *c, int64_t want) {
    int64_t ncap = c->npcap < 1024 ? 1024 : c->npcap + c->npcap / 2;
    if (ncap < want) ncap = want;
    const size_t per = 4 * sizeof(double) + sizeof(int64_t);
    size_t add = (size_t)(ncap - c->npcap) * per;
    if (c->cap && (add > c->cap || c->used > c->cap - add)) {
        ncap = c->npcap + 1024 > want ? c->npcap + 1024 : want;
        add = (size_t)(ncap - c->npcap) * per;
        if (c->cap && (add > c->cap || c->used > c->cap - add)) return FM_ERR_LIMIT;
    }
    double *P = realloc(c->P, (size_t)ncap * 4 * sizeof(double));
    if (!P) return FM_ERR_NOMEM;
    c->P = P;
    int64_t *nx = realloc(c->nxt, (size_t)ncap * sizeof(int64_t));
    if (!nx) return FM_ERR_NOMEM;
    c->nxt = nx;
    c->used += add;
    c->npcap = ncap;
    return FM_OK;
}

/* room for twice the entries of *buf (at least 1024), within the budget */
static int grow_i64(Ctx *c, int64_t **buf, int64_t *cap) {
    int64_t ncap = *cap < 1024 ? 1024 : 2 * *cap;
    size_t add = (size_t)(ncap - *cap) * sizeof(int64_t);
    if (c->cap && (add > c->cap || c->used > c->cap - add)) return FM_ERR_LIMIT;
    int64_t *nb = realloc(*buf, (size_t)ncap * sizeof(int64_t));
    if (!nb) return FM_ERR_NOMEM;
    *buf = nb;
    c->used += add;
    *cap = ncap;
    return FM_OK;
}

static int64_t root_of(const Ctx *c, const double *p) {
    int64_t ijk[3];
    for (int d = 0; d < 3; d++) {
        double f = floor((p[d] - c->rlo[d]) / c->S0);
        int64_t i = f < 0 ? 0 : f >= (double)c->rn[d] ? c->rn[d] - 1 : (int64_t)f;
        ijk[d] = i;
    }
    return (ijk[0] * c->rn[1] + ijk[1]) * c->rn[2] + ijk[2];
}

/* the bucket that holds p (p outside the super box goes to the nearest border bucket) */
static int64_t locate(const Ctx *c, const double *p) {
    int64_t t = root_of(c, p);
    while (c->child[t] >= 0) {
        double hs = 0.5 * c->side[t];
        const double *lo = c->lo + 3 * t;
        int k = ((p[0] >= lo[0] + hs) << 2) | ((p[1] >= lo[1] + hs) << 1) | (p[2] >= lo[2] + hs);
        t = c->child[t] + k;
    }
    return t;
}

static int add_node(Ctx *c, int64_t leaf, const double *p, double h) {
    if (c->np == c->npcap) {
        int st = grow_nodes(c, c->np + 1);
        if (st != FM_OK) return st;
    }
    double *q = c->P + 4 * c->np;
    q[0] = p[0]; q[1] = p[1]; q[2] = p[2]; q[3] = h;
    c->nxt[c->np] = c->head[leaf];
    c->head[leaf] = c->np;
    c->np++;
    for (int64_t t = leaf; t >= 0 && !c->filled[t]; t = c->parent[t]) c->filled[t] = 1;
    return FM_OK;
}

static double box_dist2(const double *lo, double s, const double *p) {
    double d2 = 0;
    for (int d = 0; d < 3; d++) {
        double v = 0;
        if (p[d] < lo[d]) v = lo[d] - p[d];
        else if (p[d] > lo[d] + s) v = p[d] - lo[d] - s;
        d2 += v * v;
    }
    return d2;
}

/* first node of one bucket's list that violates the spacing rule against (p, h), or -1 */
static int64_t scan_leaf(const Ctx *c, int64_t leaf, const double *p, double h, double ratio) {
    for (int64_t k = c->head[leaf]; k >= 0; k = c->nxt[k]) {
        const double *q = c->P + 4 * k;
        double r = ratio * 0.5 * (h + q[3]);
        double dx = p[0] - q[0], dy = p[1] - q[1], dz = p[2] - q[2];
        if (dx * dx + dy * dy + dz * dz < r * r) return k;
    }
    return -1;
}

/* the root cells i0[d] .. i1[d] (clamped to the grid) that the box lo .. hi, widened by R
 * on every side, overlaps */
static void root_range(const Ctx *c, const double *lo, const double *hi, double R,
                       int64_t *i0, int64_t *i1) {
    for (int d = 0; d < 3; d++) {
        double a = floor((lo[d] - R - c->rlo[d]) / c->S0), b = floor((hi[d] + R - c->rlo[d]) / c->S0);
        i0[d] = a < 0 ? 0 : a >= (double)c->rn[d] ? c->rn[d] - 1 : (int64_t)a;
        i1[d] = b < 0 ? 0 : b >= (double)c->rn[d] ? c->rn[d] - 1 : (int64_t)b;
    }
}

/* criterion (b): a node closer than ratio*(h + h_n)/2 to p, or -1.  own: p's bucket, searched
 * first.  stack: scratch of at least 8 * depth + 27 entries. */
static int64_t conflict(const Ctx *c, int64_t own, const double *p, double h, double ratio,
                        int64_t *stack, int64_t stack_cap) {
    int64_t k = scan_leaf(c, own, p, h, ratio);
    if (k >= 0) return k;
    double R = ratio * 0.5 * (h + c->hroot);
    int64_t i0[3], i1[3];
    root_range(c, p, p, R, i0, i1);
    for (int64_t a = i0[0]; a <= i1[0]; a++)
        for (int64_t b = i0[1]; b <= i1[1]; b++)
            for (int64_t e = i0[2]; e <= i1[2]; e++) {
                int64_t sp = 0;
                stack[sp++] = (a * c->rn[1] + b) * c->rn[2] + e;
                while (sp > 0) {
                    int64_t t = stack[--sp];
                    double r = ratio * 0.5 * (h + c->hhi[t]);
                    if (box_dist2(c->lo + 3 * t, c->side[t], p) >= r * r) continue;
                    if (c->child[t] < 0) {
                        if (t == own) continue;
                        k = scan_leaf(c, t, p, h, ratio);
                        if (k >= 0) return k;
                    } else {
                        if (sp + 8 > stack_cap) return -2;
                        for (int j = 7; j >= 0; j--) stack[sp++] = c->child[t] + j;
                    }
                }
            }
    return -1;
}

/* squared distance between two cubes */
static double box_box_dist2(const double *alo, double as, const double *blo, double bs) {
    double d2 = 0;
    for (int d = 0; d < 3; d++) {
        double v = 0;
        if (blo[d] > alo[d] + as) v = blo[d] - alo[d] - as;
        else if (alo[d] > blo[d] + bs) v = alo[d] - blo[d] - bs;
        d2 += v * v;
    }
    return d2;
}

/* The buckets any candidate of bucket `leaf` may conflict with (itself first, then by
 * distance): those closer than ratio * (hhi(leaf) + hhi(other)) / 2.  Written to *list
 * (grown within the budget); returns the count or a negative status. */
static int64_t neighbour_list(Ctx *c, int64_t leaf, double ratio, int64_t **list, int64_t *cap,
                              double **dist, int64_t *stack, int64_t stack_cap) {
    const double *llo = c->lo + 3 * leaf;
    double ls = c->side[leaf], hl = c->hhi[leaf];
    double R = ratio * 0.5 * (hl + c->hroot);
    int64_t i0[3], i1[3], n = 0;
    if (*cap < 64) {
        size_t add = (size_t)(64 - *cap) * (sizeof(int64_t) + sizeof(double));
        if (c->cap && (add > c->cap || c->used > c->cap - add)) return -FM_ERR_LIMIT;
        int64_t *nl = realloc(*list, 64 * sizeof(int64_t));
        if (!nl) return -FM_ERR_NOMEM;
        *list = nl;
        double *nd = realloc(*dist, 64 * sizeof(double));
        if (!nd) return -FM_ERR_NOMEM;
        *dist = nd;
        c->used += add;
        *cap = 64;
    }
    (*list)[n] = leaf;     /* the bucket itself first */
    (*dist)[n++] = -1.0;
    const double lhi[3] = { llo[0] + ls, llo[1] + ls, llo[2] + ls };
    root_range(c, llo, lhi, R, i0, i1);
    for (int64_t a = i0[0]; a <= i1[0]; a++)
        for (int64_t b = i0[1]; b <= i1[1]; b++)
            for (int64_t e = i0[2]; e <= i1[2]; e++) {
                int64_t sp = 0;
                stack[sp++] = (a * c->rn[1] + b) * c->rn[2] + e;
                while (sp > 0) {
                    int64_t t = stack[--sp];
                    if (!c->filled[t] || t == leaf) continue;   /* no node there yet; itself */
                    double r = ratio * 0.5 * (hl + c->hhi[t]);
                    double d2 = box_box_dist2(llo, ls, c->lo + 3 * t, c->side[t]);
                    if (d2 >= r * r) continue;
                    if (c->child[t] >= 0) {
                        if (sp + 8 > stack_cap) return -FM_ERR_INTERNAL;
                        for (int j = 7; j >= 0; j--) stack[sp++] = c->child[t] + j;
                        continue;
                    }
                    if (n == *cap) {
                        int64_t nc = *cap < 64 ? 64 : 2 * *cap;
                        size_t add = (size_t)(nc - *cap) * (sizeof(int64_t) + sizeof(double));
                        if (c->cap && (add > c->cap || c->used > c->cap - add)) return -FM_ERR_LIMIT;
                        int64_t *nl = realloc(*list, (size_t)nc * sizeof(int64_t));
                        if (!nl) return -FM_ERR_NOMEM;
                        *list = nl;
                        double *nd = realloc(*dist, (size_t)nc * sizeof(double));
                        if (!nd) return -FM_ERR_NOMEM;
                        *dist = nd;
                        c->used += add;
                        *cap = nc;
                    }
                    /* insertion by distance, after the bucket itself (distance -1) */
                    double key = d2;
                    int64_t j = n++;
                    while (j > 0 && (*dist)[j - 1] > key) {
                        (*list)[j] = (*list)[j - 1];
                        (*dist)[j] = (*dist)[j - 1];
                        j--;
                    }
                    (*list)[j] = t;
                    (*dist)[j] = key;
                }
            }
    return n;
}

/* criterion (b) through a neighbour list; the list's own bucket gets the nodes accepted
 * since the list was made, the others are complete (buckets are filled one at a time) */
static int64_t conflict_list(const Ctx *c, const int64_t *list, int64_t n, const double *p,
                             double h, double ratio) {
    for (int64_t i = 0; i < n; i++) {
        int64_t t = list[i];
        double r = ratio * 0.5 * (h + c->hhi[t]);
        if (box_dist2(c->lo + 3 * t, c->side[t], p) >= r * r) continue;
        int64_t k = scan_leaf(c, t, p, h, ratio);
        if (k >= 0) return k;
    }
    return -1;
}

/* ---- geometry: triangles ---- */

static void tri_pts(const double *V, const int32_t *T, int64_t t, const double **A,
                    const double **B, const double **C) {
    *A = V + 3 * (int64_t)T[3 * t];
    *B = V + 3 * (int64_t)T[3 * t + 1];
    *C = V + 3 * (int64_t)T[3 * t + 2];
}

static double dot3(const double *a, const double *b) { return a[0] * b[0] + a[1] * b[1] + a[2] * b[2]; }

/* squared distance from p to triangle abc (closest point by Voronoi regions of the triangle) */
static double tri_dist2(const double *p, const double *a, const double *b, const double *c) {
    double ab[3], ac[3], ap[3], q[3];
    for (int d = 0; d < 3; d++) { ab[d] = b[d] - a[d]; ac[d] = c[d] - a[d]; ap[d] = p[d] - a[d]; }
    double d1 = dot3(ab, ap), d2 = dot3(ac, ap);
    if (d1 <= 0 && d2 <= 0) { for (int d = 0; d < 3; d++) q[d] = a[d]; goto done; }
    double bp[3];
    for (int d = 0; d < 3; d++) bp[d] = p[d] - b[d];
    double d3 = dot3(ab, bp), d4 = dot3(ac, bp);
    if (d3 >= 0 && d4 <= d3) { for (int d = 0; d < 3; d++) q[d] = b[d]; goto done; }
    double vc = d1 * d4 - d3 * d2;
    if (vc <= 0 && d1 >= 0 && d3 <= 0) {
        double v = d1 / (d1 - d3);
        for (int d = 0; d < 3; d++) q[d] = a[d] + v * ab[d];
        goto done;
    }
    double cp[3];
    for (int d = 0; d < 3; d++) cp[d] = p[d] - c[d];
    double d5 = dot3(ab, cp), d6 = dot3(ac, cp);
    if (d6 >= 0 && d5 <= d6) { for (int d = 0; d < 3; d++) q[d] = c[d]; goto done; }
    double vb = d5 * d2 - d1 * d6;
    if (vb <= 0 && d2 >= 0 && d6 <= 0) {
        double w = d2 / (d2 - d6);
        for (int d = 0; d < 3; d++) q[d] = a[d] + w * ac[d];
        goto done;
    }
    double va = d3 * d6 - d5 * d4;
    if (va <= 0 && (d4 - d3) >= 0 && (d5 - d6) >= 0) {
        double w = (d4 - d3) / ((d4 - d3) + (d5 - d6));
        for (int d = 0; d < 3; d++) q[d] = b[d] + w * (c[d] - b[d]);
        goto done;
    }
    {
        double den = va + vb + vc;
        if (!(den != 0)) { for (int d = 0; d < 3; d++) q[d] = a[d]; goto done; }
        double v = vb / den, w = vc / den;
        for (int d = 0; d < 3; d++) q[d] = a[d] + ab[d] * v + ac[d] * w;
    }
done:
    {
        double dx = p[0] - q[0], dy = p[1] - q[1], dz = p[2] - q[2];
        return dx * dx + dy * dy + dz * dz;
    }
}

/* may triangle (bbox tlo..thi, plane n.x = nd with |n| = nn) come within D of the cube? */
static int tri_near_box(const double *tlo, const double *thi, const double *n, double nd,
                        double nn, const double *lo, double s, double D) {
    for (int d = 0; d < 3; d++)
        if (thi[d] < lo[d] - D || tlo[d] > lo[d] + s + D) return 0;
    if (nn > 0) {
        double cen[3] = { lo[0] + 0.5 * s, lo[1] + 0.5 * s, lo[2] + 0.5 * s };
        double dist = fabs(dot3(n, cen) - nd) / nn;
        /* support radius of the cube along the unit normal */
        double rad = 0.5 * s * (fabs(n[0]) + fabs(n[1]) + fabs(n[2])) / nn;
        if (dist > rad + D) return 0;
    }
    return 1;
}

/* ---- union-find ---- */

static int64_t uf_find(int64_t *par, int64_t x) {
    while (par[x] != x) { par[x] = par[par[x]]; x = par[x]; }
    return x;
}

static void uf_union(int64_t *par, int64_t a, int64_t b) {
    a = uf_find(par, a); b = uf_find(par, b);
    if (a == b) return;
    if (a < b) par[b] = a; else par[a] = b;
}

/* ---- deterministic jitter: a 64-bit mix of the bucket and lattice indices ---- */

static uint64_t mix64(uint64_t x) {
    x ^= x >> 30; x *= 0xbf58476d1ce4e5b9ULL;
    x ^= x >> 27; x *= 0x94d049bb133111ebULL;
    x ^= x >> 31;
    return x;
}

static double unit_from(uint64_t x) { return (double)(x >> 11) * (1.0 / 9007199254740992.0) * 2.0 - 1.0; }

/* trilinear interpolation of the 27 samples s[(i*3+j)*3+k] at local coordinates t in [0,1]^3 */
static double interp27(const double *s, const double *t) {
    int i0[3];
    double u[3];
    for (int d = 0; d < 3; d++) {
        double x = t[d] * 2.0;
        if (x < 0) x = 0;
        if (x > 2) x = 2;
        int i = x < 1.0 ? 0 : 1;
        i0[d] = i;
        u[d] = x - i;
    }
    double r = 0;
    for (int a = 0; a < 2; a++)
        for (int b = 0; b < 2; b++)
            for (int e = 0; e < 2; e++) {
                double w = (a ? u[0] : 1 - u[0]) * (b ? u[1] : 1 - u[1]) * (e ? u[2] : 1 - u[2]);
                r += w * s[((i0[0] + a) * 3 + (i0[1] + b)) * 3 + (i0[2] + e)];
            }
    return r;
}

#define CLS_OUT 0
#define CLS_IN 1
#define CLS_BND 2

/*
 * verts (nv x 3), tris (ntri x 3): closed boundary triangulation.
 * root_lo[3], root_size, root_n[3]: the root grid; tree nodes 0 .. nroot-1 are the roots in
 *   order (i * n1 + j) * n2 + k.  child[ntree]: see above.
 * samples: 27 * ntree spacing samples (only those of leaves are read), or NULL and h_const > 0.
 * known_out: ntree flags (may be NULL): leaves the caller found wholly outside the surface
 *   (no triangle's bounding box reaches them, centre outside); they get no triangle list,
 *   no candidates, and are outside (their samples are not read).
 * ray: an index of these verts and tris for rays along +x (inout.c's fm_inout_open), or
 *   NULL: one is built here.
 * fixed (nf x 3), hfixed (nf): earlier nodes.
 * ratio: spacing rule; margin: no node closer than margin * h to the surface; lattice:
 *   candidates per local spacing along each axis; jitter: candidate displacement, as a fraction
 *   of the lattice step (0 .. 0.45).
 * out (out_cap x 3): accepted volume nodes; *n_out: how many were accepted (if more than
 *   out_cap, only out_cap are written and the caller should call again with room for all).
 * stats[4]: buckets inside, outside, boundary; candidates tested.
 */
int fm_fill_volume(const double *verts, int64_t nv, const int32_t *tris, int64_t ntri,
                   const double *root_lo, double root_size, const int64_t *root_n,
                   int64_t ntree, const int64_t *child, const double *samples, double h_const,
                   const int8_t *known_out, const void *ray,
                   const double *fixed, const double *hfixed, int64_t nf,
                   double ratio, double margin, double lattice, double jitter,
                   double *out, int64_t out_cap, int64_t *n_out, int64_t *stats,
                   int64_t cap_bytes) {
    /* ---- arguments ---- */
    if (!verts || !tris || !root_lo || !root_n || !child || !n_out || nv < 3 || ntri < 4 ||
        ntree < 1 || nf < 0 || out_cap < 0 || (out_cap && !out) || (nf && (!fixed || !hfixed)))
        return FM_ERR_ARG;
    if (!(ratio > 0) || !isfinite(ratio) || !(margin >= 0) || !isfinite(margin) ||
        !(lattice >= 1) || !(lattice <= 16) || !(jitter >= 0) || !(jitter <= 0.45) ||
        !(root_size > 0) || !isfinite(root_size))
        return FM_ERR_ARG;
    if (!samples && !(h_const > 0 && isfinite(h_const))) return FM_ERR_ARG;
    if (ray) {
        const FmRayIndex *r = ray;
        if (r->V != verts || r->T != tris || r->nt != ntri || r->axis != 0) return FM_ERR_ARG;
    }
    *n_out = 0;
    for (int d = 0; d < 3; d++) if (root_n[d] < 1 || !isfinite(root_lo[d])) return FM_ERR_ARG;
    int64_t nroot = root_n[0];
    if (root_n[1] > INT64_MAX / nroot) return FM_ERR_ARG;
    nroot *= root_n[1];
    if (root_n[2] > INT64_MAX / nroot) return FM_ERR_ARG;
    nroot *= root_n[2];
    if (nroot > ntree) return FM_ERR_ARG;
    for (int64_t i = 0; i < 3 * nv; i++) if (!isfinite(verts[i])) return FM_ERR_ARG;
    for (int64_t i = 0; i < 3 * ntri; i++) if (tris[i] < 0 || tris[i] >= nv) return FM_ERR_ARG;
    for (int64_t i = 0; i < nf; i++) {
        if (!(hfixed[i] > 0) || !isfinite(hfixed[i])) return FM_ERR_ARG;
        for (int d = 0; d < 3; d++) if (!isfinite(fixed[3 * i + d])) return FM_ERR_ARG;
    }
    /* tree shape: children after their parent, in range, every non-root node has one parent */
    for (int64_t t = 0; t < ntree; t++) {
        int64_t k = child[t];
        if (k == -1) continue;
        if (k <= t || k > ntree - 8 || k < nroot) return FM_ERR_ARG;
    }

    Ctx c;
    memset(&c, 0, sizeof c);
    c.cap = cap_bytes > 0 ? (size_t)cap_bytes : 0;
    c.nt = ntree;
    c.child = child;
    c.S0 = root_size;
    for (int d = 0; d < 3; d++) { c.rlo[d] = root_lo[d]; c.rn[d] = root_n[d]; }
    int st = FM_OK;
    int64_t *parent_seen = NULL, *ustack = NULL, *par = NULL, *nstart = NULL, *nitems = NULL,
            *nfill = NULL, *order = NULL, *hits = NULL;
    int32_t *tcount = NULL;
    int8_t *cls = NULL, *comp_cls = NULL;
    int64_t *nbl = NULL, nbcap = 0;   /* neighbour list of the bucket being filled */
    double *nbd = NULL;
    FmRayIndex own_ri;            /* the caller's index (ray), or one built here */
    memset(&own_ri, 0, sizeof own_ri);
    const FmRayIndex *ri = ray;
    double *tmeta = NULL;

    c.lo = budget_alloc(&c, (size_t)ntree * 3, sizeof(double));
    c.side = budget_alloc(&c, (size_t)ntree, sizeof(double));
    c.hhi = budget_alloc(&c, (size_t)ntree, sizeof(double));
    c.head = budget_alloc(&c, (size_t)ntree, sizeof(int64_t));
    c.parent = budget_alloc(&c, (size_t)ntree, sizeof(int64_t));
    c.filled = budget_alloc(&c, (size_t)ntree, sizeof(int8_t));
    if (!c.parent || !c.filled) { st = FM_ERR_NOMEM; goto cleanup; }
    for (int64_t t = 0; t < ntree; t++) c.parent[t] = -1;
    parent_seen = budget_alloc(&c, (size_t)ntree, sizeof(int64_t));
    if (!c.lo || !c.side || !c.hhi || !c.head || !parent_seen) { st = FM_ERR_NOMEM; goto cleanup; }
    memset(c.head, 0xff, (size_t)ntree * sizeof(int64_t));

    /* ---- boxes of the tree nodes; depth ---- */
    int depth = 0;
    for (int64_t i = 0; i < root_n[0]; i++)
        for (int64_t j = 0; j < root_n[1]; j++)
            for (int64_t k = 0; k < root_n[2]; k++) {
                int64_t t = (i * root_n[1] + j) * root_n[2] + k;
                c.lo[3 * t] = root_lo[0] + i * root_size;
                c.lo[3 * t + 1] = root_lo[1] + j * root_size;
                c.lo[3 * t + 2] = root_lo[2] + k * root_size;
                c.side[t] = root_size;
                parent_seen[t] = 1;
            }
    for (int64_t t = 0; t < ntree; t++) {
        if (!parent_seen[t]) { st = FM_ERR_ARG; goto cleanup; }   /* orphan node */
        int64_t k = child[t];
        if (k < 0) continue;
        double hs = 0.5 * c.side[t];
        if (!(hs > 0)) { st = FM_ERR_ARG; goto cleanup; }
        for (int j = 0; j < 8; j++) {
            if (parent_seen[k + j]) { st = FM_ERR_ARG; goto cleanup; }  /* two parents */
            parent_seen[k + j] = parent_seen[t] + 1;
            c.parent[k + j] = t;
            if (parent_seen[t] + 1 > depth) depth = (int)(parent_seen[t] + 1);
            c.side[k + j] = hs;
            c.lo[3 * (k + j)] = c.lo[3 * t] + ((j >> 2) & 1) * hs;
            c.lo[3 * (k + j) + 1] = c.lo[3 * t + 1] + ((j >> 1) & 1) * hs;
            c.lo[3 * (k + j) + 2] = c.lo[3 * t + 2] + (j & 1) * hs;
        }
    }
    if (depth > 60) { st = FM_ERR_ARG; goto cleanup; }
    free(parent_seen); parent_seen = NULL;
    c.used -= (size_t)ntree * sizeof(int64_t);

    /* ---- spacing bounds per node (bottom-up: children come after parents) ---- */
    for (int64_t t = ntree - 1; t >= 0; t--) {
        if (child[t] < 0) {
            double m = 0;
            if (samples) {
                for (int j = 0; j < 27; j++) {
                    double v = samples[27 * t + j];
                    if (!(v > 0) || !isfinite(v)) { st = FM_ERR_ARG; goto cleanup; }
                    if (v > m) m = v;
                }
            } else m = h_const;
            c.hhi[t] = m;
        } else {
            double m = 0;
            for (int j = 0; j < 8; j++) if (c.hhi[child[t] + j] > m) m = c.hhi[child[t] + j];
            c.hhi[t] = m;
        }
    }

    /* ---- boundary buckets: triangles within margin*h of each bucket (CSR) ---- */
    int64_t stack_cap = 8 * (int64_t)depth + 64;
    ustack = budget_alloc(&c, (size_t)stack_cap, sizeof(int64_t));
    nstart = budget_alloc(&c, (size_t)ntree + 1, sizeof(int64_t));
    tmeta = budget_alloc(&c, (size_t)ntri * 11, sizeof(double));
    if (!ustack || !nstart || !tmeta) { st = FM_ERR_NOMEM; goto cleanup; }
    for (int64_t t = 0; t < ntri; t++) {
        const double *A, *B, *C;
        tri_pts(verts, tris, t, &A, &B, &C);
        double *m = tmeta + 11 * t;
        for (int d = 0; d < 3; d++) {
            m[d] = fmin(A[d], fmin(B[d], C[d]));
            m[3 + d] = fmax(A[d], fmax(B[d], C[d]));
        }
        double u[3] = { B[0] - A[0], B[1] - A[1], B[2] - A[2] }, v[3] = { C[0] - A[0], C[1] - A[1], C[2] - A[2] };
        m[6] = u[1] * v[2] - u[2] * v[1];
        m[7] = u[2] * v[0] - u[0] * v[2];
        m[8] = u[0] * v[1] - u[1] * v[0];
        m[9] = m[6] * A[0] + m[7] * A[1] + m[8] * A[2];
        m[10] = sqrt(m[6] * m[6] + m[7] * m[7] + m[8] * m[8]);
    }
    double Dg = 0;
    for (int64_t t = 0; t < nroot; t++) if (margin * c.hhi[t] > Dg) Dg = margin * c.hhi[t];
    /* one descent per triangle: the leaves it reaches, in triangle order (hits, with the
     * count per triangle), then bucketed by leaf, each leaf's list in triangle order */
    int64_t nhits = 0, hits_cap = 0;
    tcount = budget_alloc(&c, (size_t)ntri, sizeof(int32_t));
    if (!tcount) { st = FM_ERR_NOMEM; goto cleanup; }
    for (int64_t tr = 0; tr < ntri; tr++) {
        const double *m = tmeta + 11 * tr;
        int64_t i0[3], i1[3], n0 = nhits;
        for (int d = 0; d < 3; d++) {
            /* roots overlapping the triangle's bounding box grown by the largest margin */
            double a = floor((m[d] - Dg - c.rlo[d]) / c.S0), b = floor((m[3 + d] + Dg - c.rlo[d]) / c.S0);
            i0[d] = a < 0 ? 0 : a >= (double)c.rn[d] ? c.rn[d] - 1 : (int64_t)a;
            i1[d] = b < 0 ? 0 : b >= (double)c.rn[d] ? c.rn[d] - 1 : (int64_t)b;
        }
        for (int64_t a = i0[0]; a <= i1[0]; a++)
            for (int64_t b = i0[1]; b <= i1[1]; b++)
                for (int64_t e = i0[2]; e <= i1[2]; e++) {
                    int64_t sp = 0;
                    ustack[sp++] = (a * c.rn[1] + b) * c.rn[2] + e;
                    while (sp > 0) {
                        int64_t t = ustack[--sp];
                        if (!tri_near_box(m, m + 3, m + 6, m[9], m[10], c.lo + 3 * t, c.side[t],
                                          margin * c.hhi[t]))
                            continue;
                        if (child[t] < 0) {
                            if (known_out && known_out[t]) continue;
                            if (nhits == hits_cap && (st = grow_i64(&c, &hits, &hits_cap)) != FM_OK)
                                goto cleanup;
                            hits[nhits++] = t;
                            nstart[t]++;
                        } else {
                            if (sp + 8 > stack_cap) { st = FM_ERR_INTERNAL; goto cleanup; }
                            for (int j = 7; j >= 0; j--) ustack[sp++] = child[t] + j;
                        }
                    }
                }
        if (nhits - n0 > INT32_MAX) { st = FM_ERR_LIMIT; goto cleanup; }
        tcount[tr] = (int32_t)(nhits - n0);
    }
    {
        int64_t total = 0;
        for (int64_t t = 0; t < ntree; t++) { int64_t n = nstart[t]; nstart[t] = total; total += n; }
        nstart[ntree] = total;
        nitems = budget_alloc(&c, (size_t)total, sizeof(int64_t));
        nfill = budget_alloc(&c, (size_t)ntree, sizeof(int64_t));
        if (!nitems || !nfill) { st = FM_ERR_NOMEM; goto cleanup; }
        int64_t k = 0;
        for (int64_t tr = 0; tr < ntri; tr++)
            for (int32_t j = 0; j < tcount[tr]; j++) {
                int64_t t = hits[k++];
                nitems[nstart[t] + nfill[t]++] = tr;
            }
    }
    free(nfill); nfill = NULL;
    free(hits); hits = NULL;
    free(tcount); tcount = NULL;
    c.used -= (size_t)ntree * sizeof(int64_t) + (size_t)hits_cap * sizeof(int64_t) +
              (size_t)ntri * sizeof(int32_t);

    /* ---- classes: boundary, then regions of the others (union-find over face neighbours) ---- */
    cls = budget_alloc(&c, (size_t)ntree, sizeof(int8_t));
    par = budget_alloc(&c, (size_t)ntree, sizeof(int64_t));
    comp_cls = budget_alloc(&c, (size_t)ntree, sizeof(int8_t));
    if (!cls || !par || !comp_cls) { st = FM_ERR_NOMEM; goto cleanup; }
    if (!ri) {
        size_t room = c.cap ? (c.used < c.cap ? c.cap - c.used : 1) : 0;
        st = fm_ray_index_build(&own_ri, verts, nv, tris, ntri, 0, room);
        if (st != FM_OK) goto cleanup;
        c.used += own_ri.bytes;
        ri = &own_ri;
    }
    double slo[3], shi[3];
    for (int d = 0; d < 3; d++) { slo[d] = c.rlo[d]; shi[d] = c.rlo[d] + c.rn[d] * c.S0; }
    double vlo[3] = { INFINITY, INFINITY, INFINITY }, vhi[3] = { -INFINITY, -INFINITY, -INFINITY };
    for (int64_t i = 0; i < nv; i++)
        for (int d = 0; d < 3; d++) {
            if (verts[3 * i + d] < vlo[d]) vlo[d] = verts[3 * i + d];
            if (verts[3 * i + d] > vhi[d]) vhi[d] = verts[3 * i + d];
        }
    for (int64_t t = 0; t < ntree; t++) { par[t] = t; comp_cls[t] = -1; }
    /* a leaf's neighbours are found by probes just beyond the centre of each of its faces,
     * a quarter of the smallest leaf's side out: farther, a big leaf's probe could land
     * beyond a layer of small leaves (the boundary ones between an inside and an outside
     * region) and join the two */
    double sleaf = INFINITY;
    for (int64_t t = 0; t < ntree; t++) if (child[t] < 0 && c.side[t] < sleaf) sleaf = c.side[t];
    for (int64_t t = 0; t < ntree; t++) {
        if (child[t] >= 0) continue;
        int apart = 0;   /* a bucket beyond the surface's bounding box holds no inside point */
        for (int d = 0; d < 3; d++)
            if (c.lo[3 * t + d] >= vhi[d] || c.lo[3 * t + d] + c.side[t] <= vlo[d]) apart = 1;
        if (nstart[t + 1] > nstart[t]) { cls[t] = apart ? CLS_OUT : CLS_BND; continue; }
        cls[t] = -1;
        if (known_out && known_out[t]) comp_cls[t] = CLS_OUT;
        const double *lo = c.lo + 3 * t;
        double s = c.side[t];
        for (int dir = 0; dir < 6; dir++) {
            int d = dir >> 1, up = dir & 1;
            double q[3] = { lo[0] + 0.5 * s, lo[1] + 0.5 * s, lo[2] + 0.5 * s };
            q[d] = up ? lo[d] + s + 0.25 * sleaf : lo[d] - 0.25 * sleaf;
            if (q[d] <= slo[d] || q[d] >= shi[d]) { comp_cls[t] = CLS_OUT; continue; }
            int64_t u = locate(&c, q);
            if (child[u] < 0 && nstart[u + 1] == nstart[u]) uf_union(par, t, u);
        }
    }
    /* border flags to the region roots, then one ray test per remaining region */
    for (int64_t t = 0; t < ntree; t++) {
        if (child[t] >= 0 || cls[t] == CLS_BND) continue;
        if (comp_cls[t] == CLS_OUT) comp_cls[uf_find(par, t)] = CLS_OUT;
    }
    for (int64_t t = 0; t < ntree; t++) {
        if (child[t] >= 0 || cls[t] == CLS_BND) continue;
        int64_t r = uf_find(par, t);
        if (comp_cls[r] < 0) {
            double q[3] = { c.lo[3 * r] + 0.5 * c.side[r], c.lo[3 * r + 1] + 0.5 * c.side[r],
                            c.lo[3 * r + 2] + 0.5 * c.side[r] };
            comp_cls[r] = fm_ray_index_inside(ri, q) ? CLS_IN : CLS_OUT;
        }
        cls[t] = comp_cls[r];
    }
    free(par); par = NULL;
    free(comp_cls); comp_cls = NULL;
    c.used -= (size_t)ntree * (sizeof(int64_t) + sizeof(int8_t));

    /* ---- fixed nodes ---- */
    /* reserve the expected count (the caller's output capacity), or grow as needed */
    if (grow_nodes(&c, nf + out_cap) != FM_OK && (st = grow_nodes(&c, nf + 1)) != FM_OK) goto cleanup;
    for (int64_t i = 0; i < nf; i++) {
        int64_t leaf = locate(&c, fixed + 3 * i);
        st = add_node(&c, leaf, fixed + 3 * i, hfixed[i]);
        if (st != FM_OK) goto cleanup;
        /* keep hhi an upper bound of every node's spacing along the path from the root */
        int64_t t = root_of(&c, fixed + 3 * i);
        for (;;) {
            if (hfixed[i] > c.hhi[t]) c.hhi[t] = hfixed[i];
            if (child[t] < 0) break;
            double hs = 0.5 * c.side[t];
            const double *lo = c.lo + 3 * t, *p = fixed + 3 * i;
            int k = ((p[0] >= lo[0] + hs) << 2) | ((p[1] >= lo[1] + hs) << 1) | (p[2] >= lo[2] + hs);
            t = child[t] + k;
        }
    }
    int64_t nfixed = c.np;
    c.hroot = 0;
    for (int64_t t = 0; t < nroot; t++) if (c.hhi[t] > c.hroot) c.hroot = c.hhi[t];

    /* ---- candidates, bucket by bucket in octree order ---- */
    int64_t ntested = 0, nin = 0, nout = 0, nbnd = 0;
    order = budget_alloc(&c, (size_t)stack_cap, sizeof(int64_t));
    if (!order) { st = FM_ERR_NOMEM; goto cleanup; }
    int64_t *qstack = ustack;   /* the triangle pass is over: reuse its stack for queries */
    for (int64_t rt = 0; rt < nroot; rt++) {
        int64_t sp = 0;
        order[sp++] = rt;
        while (sp > 0) {
            int64_t t = order[--sp];
            if (child[t] >= 0) {
                if (sp + 8 > stack_cap) { st = FM_ERR_INTERNAL; goto cleanup; }
                for (int j = 7; j >= 0; j--) order[sp++] = child[t] + j;
                continue;
            }
            if (cls[t] == CLS_OUT) { nout++; continue; }
            if (cls[t] == CLS_IN) nin++; else nbnd++;
            const double *smp = samples ? samples + 27 * t : NULL;
            double hmin = h_const;
            if (smp) { hmin = smp[0]; for (int j = 1; j < 27; j++) if (smp[j] < hmin) hmin = smp[j]; }
            double s = c.side[t];
            double nd = ceil(s * lattice / hmin * (1.0 - 1e-9));
            if (!(nd >= 1) || nd > 4096) { st = FM_ERR_ARG; goto cleanup; }
            int64_t n = (int64_t)nd;
            const double *lo = c.lo + 3 * t;
            int near = cls[t] == CLS_BND;
            int64_t last = -1;   /* the node that rejected the previous candidate */
            int64_t nnb = 0;
            if (depth > 0) {
                nnb = neighbour_list(&c, t, ratio, &nbl, &nbcap, &nbd, qstack, stack_cap);
                if (nnb < 0) { st = (int)-nnb; goto cleanup; }
            }
            for (int64_t a = 0; a < n; a++)
                for (int64_t b = 0; b < n; b++)
                    for (int64_t e = 0; e < n; e++) {
                        double tl[3] = { (a + 0.5) / n, (b + 0.5) / n, (e + 0.5) / n };
                        if (jitter > 0) {
                            uint64_t key = mix64((uint64_t)t * 0x9e3779b97f4a7c15ULL ^
                                                 (uint64_t)((a * n + b) * n + e));
                            for (int d = 0; d < 3; d++) {
                                key = mix64(key + (uint64_t)d + 1);
                                tl[d] += jitter * unit_from(key) / n;
                            }
                        }
                        double p[3] = { lo[0] + tl[0] * s, lo[1] + tl[1] * s, lo[2] + tl[2] * s };
                        double h = smp ? interp27(smp, tl) : h_const;
                        ntested++;
                        if (last >= 0) {
                            const double *q = c.P + 4 * last;
                            double r = ratio * 0.5 * (h + q[3]);
                            double dx = p[0] - q[0], dy = p[1] - q[1], dz = p[2] - q[2];
                            if (dx * dx + dy * dy + dz * dz < r * r) continue;
                        }
                        int64_t k = depth > 0 ? conflict_list(&c, nbl, nnb, p, h, ratio)
                                              : conflict(&c, t, p, h, ratio, qstack, stack_cap);
                        if (k == -2) { st = FM_ERR_INTERNAL; goto cleanup; }
                        if (k >= 0) { last = k; continue; }
                        if (near) {
                            double mg = margin * h, mg2 = mg * mg;
                            int bad = 0;
                            for (int64_t j = nstart[t]; j < nstart[t + 1] && !bad; j++) {
                                /* the triangle's box and plane bound its distance from
                                 * below: most of a bucket's list is farther than the margin
                                 * from a given candidate */
                                const double *tm = tmeta + 11 * nitems[j];
                                double b2 = 0;
                                for (int d = 0; d < 3; d++) {
                                    double v = p[d] < tm[d] ? tm[d] - p[d]
                                             : p[d] > tm[3 + d] ? p[d] - tm[3 + d] : 0.0;
                                    b2 += v * v;
                                }
                                if (b2 >= mg2 && b2 > 0) continue;
                                if (tm[10] > 0) {
                                    double pd = fabs(dot3(tm + 6, p) - tm[9]);
                                    if (pd >= mg * tm[10] && pd > 0) continue;
                                }
                                const double *A, *B, *C;
                                tri_pts(verts, tris, nitems[j], &A, &B, &C);
                                double d2 = tri_dist2(p, A, B, C);
                                if (d2 < mg2 || d2 == 0) bad = 1;
                            }
                            if (bad) continue;
                            if (!fm_ray_index_inside(ri, p)) continue;
                        }
                        st = add_node(&c, t, p, h);
                        if (st != FM_OK) goto cleanup;
                        last = c.np - 1;
                    }
        }
    }
    int64_t nacc = c.np - nfixed;
    *n_out = nacc;
    int64_t ncopy = nacc < out_cap ? nacc : out_cap;
    for (int64_t i = 0; i < ncopy; i++)
        for (int d = 0; d < 3; d++) out[3 * i + d] = c.P[4 * (nfixed + i) + d];
    if (stats) { stats[0] = nin; stats[1] = nout; stats[2] = nbnd; stats[3] = ntested; }

cleanup:
    free(c.lo); free(c.side); free(c.hhi); free(c.head); free(c.P); free(c.nxt);
    free(c.parent); free(c.filled);
    free(parent_seen); free(ustack); free(par); free(nstart); free(nitems); free(nfill);
    free(hits); free(tcount);
    free(order); free(cls); free(comp_cls); free(nbl); free(nbd); free(tmeta); fm_ray_index_free(&own_ri);
    return st;
}

/* ------------------------------------------------------------------------------------- */
/* fm_cells_touched: which cubes of one octree level a triangle's bounding box reaches     */
/* ------------------------------------------------------------------------------------- */

/* open addressing: the cubes' keys in a table of a power of two slots, at most half full */
typedef struct { int64_t key, idx; } CellKey;

/* the slot of key: where it is, or the empty slot where it goes */
static inline uint64_t cell_slot(const CellKey *ck, uint64_t mask, int64_t key) {
    uint64_t x = (uint64_t)key * 0x9E3779B97F4A7C15ULL;
    uint64_t q = (x ^ (x >> 29)) & mask;
    while (ck[q].key != -1 && ck[q].key != key) q = (q + 1) & mask;
    return q;
}

static inline int64_t cube_key(int64_t x, int64_t y, int64_t z, const int64_t *cmin,
                               const int64_t *dim) {
    return ((x - cmin[0]) * dim[1] + (y - cmin[1])) * dim[2] + (z - cmin[2]);
}

/* cells (n x 3 integer indices of cubes of side s from lo); out[i] = 1 where the bounding box
 * of some triangle (grown by eps) reaches cube i, else 0.  FM_ERR_LIMIT (the caller then does
 * without) past max_work (triangle, cube) pairs visited, or when the cubes span more than
 * 2^20 along an axis (their keys would not fit).  Cube keys go into a hash table once; each
 * triangle looks its box's cubes up. */
int fm_cells_touched(const double *verts, int64_t nv, const int32_t *tris, int64_t ntri,
                     const double *lo, double s, double eps, const int64_t *cells, int64_t n,
                     int64_t max_work, uint8_t *out, int64_t cap_bytes) {
    if (!verts || !tris || !lo || !out || (n && !cells) || nv < 0 || ntri < 0 ||
        n < 0 || !(s > 0) || !isfinite(s) || !(eps >= 0))
        return FM_ERR_ARG;
    for (int64_t i = 0; i < 3 * ntri; i++) if (tris[i] < 0 || tris[i] >= nv) return FM_ERR_ARG;
    int64_t work = 0;
    for (int64_t i = 0; i < n; i++) out[i] = 0;
    if (n == 0) return FM_OK;
    int64_t cmin[3], cmax[3];
    for (int d = 0; d < 3; d++) { cmin[d] = INT64_MAX; cmax[d] = INT64_MIN; }
    for (int64_t i = 0; i < n; i++)
        for (int d = 0; d < 3; d++) {
            if (cells[3 * i + d] < cmin[d]) cmin[d] = cells[3 * i + d];
            if (cells[3 * i + d] > cmax[d]) cmax[d] = cells[3 * i + d];
        }
    int64_t dim[3];
    for (int d = 0; d < 3; d++) {
        dim[d] = cmax[d] - cmin[d] + 1;
        if (dim[d] > (1 << 20)) return FM_ERR_LIMIT;
    }
    size_t slots = 16;
    while (slots < 2 * (size_t)n) slots <<= 1;
    CellKey *ck = fm_alloc(slots, sizeof(CellKey), cap_bytes > 0 ? (size_t)cap_bytes : 0);
    if (!ck) return FM_ERR_LIMIT;
    const uint64_t mask = slots - 1;
    for (size_t q = 0; q < slots; q++) ck[q].key = -1;
    for (int64_t i = 0; i < n; i++) {
        int64_t key = cube_key(cells[3 * i], cells[3 * i + 1], cells[3 * i + 2], cmin, dim);
        uint64_t q = cell_slot(ck, mask, key);
        if (ck[q].key == key) { out[i] = 2; continue; }    /* a cube given twice: see below */
        ck[q].key = key;
        ck[q].idx = i;
    }
    int st = FM_OK;
    for (int64_t t = 0; t < ntri && st == FM_OK; t++) {
        int64_t i0[3], i1[3];
        for (int d = 0; d < 3; d++) {
            double a = verts[3 * tris[3 * t] + d], b = verts[3 * tris[3 * t + 1] + d],
                   c = verts[3 * tris[3 * t + 2] + d];
            double mn = fmin(a, fmin(b, c)) - eps, mx = fmax(a, fmax(b, c)) + eps;
            double f0 = floor((mn - lo[d]) / s), f1 = floor((mx - lo[d]) / s);
            /* the box's cubes clipped to the cubes' index range */
            if (f1 < (double)cmin[d] || f0 > (double)cmax[d]) { i0[0] = 1; i1[0] = 0; break; }
            i0[d] = f0 < (double)cmin[d] ? cmin[d] : (int64_t)f0;
            i1[d] = f1 > (double)cmax[d] ? cmax[d] : (int64_t)f1;
        }
        if (i1[0] < i0[0]) continue;
        for (int64_t x = i0[0]; x <= i1[0] && st == FM_OK; x++)
            for (int64_t y = i0[1]; y <= i1[1] && st == FM_OK; y++)
                for (int64_t z = i0[2]; z <= i1[2]; z++) {
                    if (++work > max_work) { st = FM_ERR_LIMIT; break; }
                    int64_t key = cube_key(x, y, z, cmin, dim);
                    uint64_t q = cell_slot(ck, mask, key);
                    if (ck[q].key == key) out[ck[q].idx] = 1;
                }
    }
    /* a cube given twice answers as its first copy */
    for (int64_t i = 0; i < n && st == FM_OK; i++) {
        if (out[i] != 2) continue;
        int64_t key = cube_key(cells[3 * i], cells[3 * i + 1], cells[3 * i + 2], cmin, dim);
        out[i] = out[ck[cell_slot(ck, mask, key)].idx];
    }
    free(ck);
    return st;
}
