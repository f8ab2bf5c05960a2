/* SPDX-License-Identifier: LGPL-2.1-or-later */
/* Constrained Delaunay triangulation of a plane domain, and the edge flips of a surface
 * mesh over it: the per-face steps of cad/facemesh.py after the Delaunay triangulation.
 *
 * fm_cdt2(...) takes n points xy, a Delaunay triangulation of them (triangles, counter-
 * clockwise, and the neighbour across the edge opposite each corner, -1 on the hull: what
 * delaunay.c gives), s segments (point pairs) with a wall flag each, and optionally the 3-D
 * positions xyz of the points.  It runs, in place on a copy of the triangulation:
 *
 *  1. Segment recovery by flips (S. W. Sloan, "A fast algorithm for generating constrained
 *     Delaunay triangulations", Computers & Structures 47, 1993).  A walk from a to b with
 *     exact orientations lists the edges crossing the open segment a-b; each is taken from
 *     a queue and flipped when its quadrilateral is strictly convex, and the new diagonal
 *     goes back to the queue while it still crosses a-b.  Once a-b is an edge (and
 *     marked), the edges whose triangles those flips changed are flipped towards the
 *     Delaunay property (Lawson's flips, exact in-circle test, strict: co-circular
 *     quadrilaterals are left as they are); every other edge was locally Delaunay or
 *     constrained before and still is, so the result is a constrained Delaunay
 *     triangulation.  Constrained edges are never flipped.
 *
 *              c                                      c
 *             /|\                                    / \
 *            / | \          flip c-d                /   \
 *           a  |  b        -------->               a-----b
 *            \ | /                                  \   /
 *             \|/                                    \ /
 *              d                                      d
 *
 *     Termination: a flip never adds a crossing edge, and there is always a crossing edge
 *     whose quadrilateral is convex, but a flip that keeps the count (its new diagonal still
 *     crosses) can in principle be undone later.  The queue is therefore given a budget of
 *     k^2 + 16 k + 64 flips for k crossing edges; past it, or when a whole round of the
 *     queue flips nothing, the triangles crossed by a-b are removed and the two polygons on
 *     either side are retriangulated directly by their constrained Delaunay triangulations
 *     (the vertex of the chain whose circle with a-b holds no other chain vertex, then both
 *     sub-chains; M. V. Anglada, "An improved incremental algorithm for constructing
 *     restricted Delaunay triangulations", Computers & Graphics 21, 1997).  Either way the
 *     segment is an edge afterwards, with no new point.
 *     A segment whose walk meets a point lying exactly on it (orientation exactly zero,
 *     strictly between its ends) is either reported (status FM_CDT_GEOM, kind THROUGH) or,
 *     in split mode, recovered as the two pieces a-p and p-b (the split is reported).  A
 *     walk that meets an edge that is already constrained reports the two segments (kind
 *     CROSS): two segments that cross have no triangulation.
 *     A segment given twice is recovered once and marked again: the edge is a wall only if
 *     every segment on it is one.
 *  2. Classification: every point must end an even number of wall edges (the walls close;
 *     else an OPEN error).  A flood fill from the hull, outside the hull counting as outside,
 *     that changes side each time it crosses a wall edge and not when it crosses an
 *     internal (non-wall) segment.  A neighbour reached with the other label than its own
 *     is counted in info[CONFLICTS] (never, when every point has an even number of walls).
 *  3. Slivers: an inside triangle of (nearly) zero area in xy -- twice its area at most
 *     rel times its longest edge squared -- with two constrained sides has its third side
 *     flipped when the neighbour there is inside and the quadrilateral strictly convex (up
 *     to 3 rounds).
 *  4. Quality (with xyz): edges whose flip raises the smallest 3-D angle of their two
 *     triangles by more than a threshold are flipped, in rounds: each round scores the
 *     candidate edges, sorts them by gain, and flips them in that order, skipping an edge
 *     whose triangle was changed earlier in the round and every flip that would not leave
 *     both triangles counter-clockwise in xy (exact test).  Only edges with both triangles
 *     inside and not constrained, never joining two points with equal xyz nor two of the
 *     first nb points (boundary points: such an edge is a chord across the face).  After the first
 *     round only the edges of triangles changed in the round before are scored again
 *     (the others' gains have not changed).
 *
 * Output: the inside triangles, counter-clockwise in xy, into the caller's array (at most
 * as many as the input triangles: flips keep the count).  Statistics go to info[], errors
 * on the input to err[] (kind, segment, other segment, point, edge ends).
 * The input triangulation is checked (indices, neighbours that point back and share the
 * edge, positive orientation, exactly): a bad one is reported (kind TRIANGLE), not a crash.
 * Memory: every allocation is counted against the caller's byte cap (FM_ERR_LIMIT past it,
 * FM_ERR_NOMEM when the system refuses); no global state; no exit(), no abort().
 */
#include "fm_common.h"
#include "fm_predicates.h"
#include <math.h>
#include <string.h>

/* status codes of this kernel beyond fm_common.h */
#define FM_CDT_GEOM 16 /* the input's geometry has no constrained triangulation: see err[] */
#define FM_CDT_MORE 17 /* the split buffer is too small: info[CDT_SPLITS] splits were made */

/* err[0]: kind */
#define CDT_E_CROSS 1    /* segment err[1] crosses segment err[2] (edge err[4]-err[5]) */
#define CDT_E_THROUGH 2  /* segment err[1] passes through point err[3] */
#define CDT_E_SEGMENT 3  /* segment err[1] is invalid: index out of range, a == b, or its
                          * end err[3] in no triangle */
#define CDT_E_TRIANGLE 4 /* the input triangulation is invalid at triangle err[1] */
#define CDT_E_OPEN 5     /* err[4] points end an odd number of wall edges, err[3] the first */

/* info[] */
enum {
    CDT_PRESENT,   /* segments that were edges of the Delaunay triangulation already */
    CDT_FLIPPED,   /* segments recovered by flips */
    CDT_RFLIPS,    /* flips of the recovery */
    CDT_DFLIPS,    /* Delaunay-restoring flips after recoveries */
    CDT_CAVITIES,  /* recoveries finished by retriangulating the crossed triangles */
    CDT_SPLITS,    /* segments split at a point lying on them */
    CDT_CONFLICTS, /* parity conflicts of the flood fill */
    CDT_SFLIPS,    /* sliver flips */
    CDT_QFLIPS,    /* quality flips */
    CDT_QPASSES,   /* quality rounds that flipped something */
    CDT_INSIDE,    /* inside triangles (returned) */
    CDT_PEAK,      /* peak bytes allocated */
    CDT_NINFO = 16
};

/* ---- memory, counted against a cap ------------------------------------------------- */

typedef struct { size_t cap, used, peak; } cdt_mem;

#define CDT_HDR 16

static int mem_get(cdt_mem *m, void **p, size_t n, size_t sz) {
    *p = NULL;
    if (sz && n > (SIZE_MAX - CDT_HDR) / sz) return FM_ERR_LIMIT;
    size_t nb = n * sz + CDT_HDR;
    if (m->cap && m->used + nb > m->cap) return FM_ERR_LIMIT;
    unsigned char *q = malloc(nb);
    if (!q) return FM_ERR_NOMEM;
    memcpy(q, &nb, sizeof nb);
    m->used += nb;
    if (m->used > m->peak) m->peak = m->used;
    *p = q + CDT_HDR;
    return FM_OK;
}

static void mem_put(cdt_mem *m, void *p) {
    if (!p) return;
    unsigned char *q = (unsigned char *)p - CDT_HDR;
    size_t nb;
    memcpy(&nb, q, sizeof nb);
    m->used -= nb;
    free(q);
}

/* resize *p to n elements of sz bytes (contents kept) */
static int mem_resize(cdt_mem *m, void **p, size_t n, size_t sz) {
    if (!*p) return mem_get(m, p, n, sz);
    if (sz && n > (SIZE_MAX - CDT_HDR) / sz) return FM_ERR_LIMIT;
    unsigned char *q = (unsigned char *)*p - CDT_HDR;
    size_t ob, nb = n * sz + CDT_HDR;
    memcpy(&ob, q, sizeof ob);
    if (nb > ob && m->cap && m->used - ob + nb > m->cap) return FM_ERR_LIMIT;
    unsigned char *r = realloc(q, nb);
    if (!r) return FM_ERR_NOMEM;
    memcpy(r, &nb, sizeof nb);
    m->used = m->used - ob + nb;
    if (m->used > m->peak) m->peak = m->used;
    *p = r + CDT_HDR;
    return FM_OK;
}

/* a growable array of int32 */
typedef struct { int32_t *a; int64_t n, cap; } ivec;

static int iv_reserve(cdt_mem *m, ivec *v, int64_t need) {
    if (need <= v->cap) return FM_OK;
    int64_t nc = v->cap < 64 ? 64 : v->cap * 2;
    if (nc < need) nc = need;
    int st = mem_resize(m, (void **)&v->a, (size_t)nc, sizeof(int32_t));
    if (st) return st;
    v->cap = nc;
    return FM_OK;
}

static inline int iv_push2(cdt_mem *m, ivec *v, int32_t x, int32_t y) {
    if (v->n + 2 > v->cap) {
        int st = iv_reserve(m, v, v->n + 2);
        if (st) return st;
    }
    v->a[v->n++] = x;
    v->a[v->n++] = y;
    return FM_OK;
}

static inline int iv_push(cdt_mem *m, ivec *v, int32_t x) {
    if (v->n + 1 > v->cap) {
        int st = iv_reserve(m, v, v->n + 1);
        if (st) return st;
    }
    v->a[v->n++] = x;
    return FM_OK;
}

/* ---- the triangulation --------------------------------------------------------------- */

/* Triangle t: vertices T[3t..3t+2] counter-clockwise; edge e is the one opposite corner e,
 * from T[3t+e+1] to T[3t+e+2]; N[3t+e] = 4*u + j, the same edge as edge j of triangle u
 * (-1 on the hull); S[3t+e] = -1, or 2*segment + wall for a constrained edge (both
 * half-edges carry it).  V[v]: a triangle with corner v (-1 for a point in none). */
typedef struct {
    cdt_mem mem;
    const double *xy, *xyz;
    int64_t n, nt, ns;
    int32_t *T, *N, *S, *V;
    int8_t *in;
    ivec cr, tl, st, lo, up;
    int64_t flip_cap;
    int64_t nb; /* points 0 .. nb - 1 are boundary points: no quality flip joins two of them */
    int64_t info[CDT_NINFO];
    int64_t err[8];
} cdt;

#define XY(c, v) ((c)->xy + 2 * (int64_t)(v))
#define NX(e) ((e) == 2 ? 0 : (e) + 1)
#define PV(e) ((e) == 0 ? 2 : (e) - 1)

static inline int32_t tv(const cdt *c, int32_t t, int k) { return c->T[3 * (int64_t)t + k]; }

/* Flip edge e of triangle t = (a, b, c) with its neighbour u = (d, c, b): t becomes
 * (a, b, d), u becomes (d, c, a), their common edge is edge 1 of both.
 *
 *        a                 a
 *       / \               /|\
 *      b---c     ==>     b | c
 *       \ /               \|/
 *        d                 d
 */
static void flip(cdt *c, int32_t t, int e) {
    int32_t *T = c->T, *N = c->N, *S = c->S;
    int64_t t3 = 3 * (int64_t)t;
    int32_t r = N[t3 + e], u = r >> 2;
    int j = r & 3, e1 = NX(e), e2 = PV(e), j1 = NX(j), j2 = PV(j);
    int64_t u3 = 3 * (int64_t)u;
    int32_t a = T[t3 + e], b = T[t3 + e1], cc = T[t3 + e2], d = T[u3 + j];
    int32_t n_bd = N[u3 + j1], n_ab = N[t3 + e2], n_ca = N[t3 + e1], n_dc = N[u3 + j2];
    int32_t s_bd = S[u3 + j1], s_ab = S[t3 + e2], s_ca = S[t3 + e1], s_dc = S[u3 + j2];
    T[t3] = a; T[t3 + 1] = b; T[t3 + 2] = d;
    N[t3] = n_bd; N[t3 + 1] = 4 * u + 1; N[t3 + 2] = n_ab;
    S[t3] = s_bd; S[t3 + 1] = -1; S[t3 + 2] = s_ab;
    T[u3] = d; T[u3 + 1] = cc; T[u3 + 2] = a;
    N[u3] = n_ca; N[u3 + 1] = 4 * t + 1; N[u3 + 2] = n_dc;
    S[u3] = s_ca; S[u3 + 1] = -1; S[u3 + 2] = s_dc;
    if (n_bd >= 0) N[3 * (int64_t)(n_bd >> 2) + (n_bd & 3)] = 4 * t;
    if (n_ab >= 0) N[3 * (int64_t)(n_ab >> 2) + (n_ab & 3)] = 4 * t + 2;
    if (n_ca >= 0) N[3 * (int64_t)(n_ca >> 2) + (n_ca & 3)] = 4 * u;
    if (n_dc >= 0) N[3 * (int64_t)(n_dc >> 2) + (n_dc & 3)] = 4 * u + 2;
    c->V[a] = t; c->V[b] = t; c->V[d] = t; c->V[cc] = u;
}

/* the quadrilateral of edge e of t is strictly convex: both triangles after the flip are
 * counter-clockwise (exactly) */
static int flippable(const cdt *c, int32_t t, int e) {
    int32_t r = c->N[3 * (int64_t)t + e];
    if (r < 0) return 0;
    int32_t a = tv(c, t, e), b = tv(c, t, NX(e)), cc = tv(c, t, PV(e)), d = tv(c, r >> 2, r & 3);
    return fm_orient2d(XY(c, a), XY(c, b), XY(c, d)) > 0 &&
           fm_orient2d(XY(c, a), XY(c, d), XY(c, cc)) > 0;
}

/* ---- the triangles around a vertex ------------------------------------------------- */

/* fan iterator: counter-clockwise from V[v] to the hull (or round to the start), then
 * clockwise from the start to the hull */
typedef struct { int32_t v, t0, t; int m0, m, dir; int64_t steps; } fan;

static int local_index(const cdt *c, int32_t t, int32_t v) {
    const int32_t *p = c->T + 3 * (int64_t)t;
    return p[0] == v ? 0 : p[1] == v ? 1 : p[2] == v ? 2 : -1;
}

static int fan_start(const cdt *c, int32_t v, fan *f) {
    f->v = v;
    f->t0 = f->t = c->V[v];
    if (f->t < 0) return 0;
    f->m0 = f->m = local_index(c, f->t, v);
    f->dir = 1;
    f->steps = 0;
    return f->m >= 0;
}

/* next triangle round v; 0 when the fan is done */
static int fan_next(const cdt *c, fan *f) {
    if (++f->steps > c->nt) return 0; /* (a valid triangulation never gets here) */
    if (f->dir > 0) {
        int32_t r = c->N[3 * (int64_t)f->t + NX(f->m)]; /* across edge v - T[m+2] */
        if (r >= 0) {
            if ((r >> 2) == f->t0) return 0; /* closed fan */
            f->t = r >> 2;
            f->m = NX(r & 3);
            return 1;
        }
        f->dir = -1;
        f->t = f->t0;
        f->m = f->m0;
    }
    int32_t r = c->N[3 * (int64_t)f->t + PV(f->m)]; /* across edge v - T[m+1] */
    if (r < 0) return 0;
    f->t = r >> 2;
    f->m = PV(r & 3);
    return 1;
}

/* the edge x - y as edge *e of triangle *t (either direction); 0 if it is no edge */
static int find_edge(const cdt *c, int32_t x, int32_t y, int32_t *t, int *e) {
    fan f;
    if (!fan_start(c, x, &f)) return 0;
    do {
        const int32_t *p = c->T + 3 * (int64_t)f.t;
        if (p[NX(f.m)] == y) { *t = f.t; *e = PV(f.m); return 1; }
        if (p[PV(f.m)] == y) { *t = f.t; *e = NX(f.m); return 1; }
    } while (fan_next(c, &f));
    return 0;
}

/* mark edge e of t (and its twin) constrained by segment s; an edge already constrained
 * keeps its first segment, and is a wall only if every segment on it is */
static void mark(cdt *c, int32_t t, int e, int64_t s, int wall) {
    int64_t k = 3 * (int64_t)t + e;
    int32_t old = c->S[k], code = (int32_t)(2 * s + (wall ? 1 : 0));
    if (old >= 0) code = (old & ~1) | (old & code & 1);
    c->S[k] = code;
    int32_t r = c->N[k];
    if (r >= 0) c->S[3 * (int64_t)(r >> 2) + (r & 3)] = code;
}

/* p (exactly on the line a-b, p != a) lies on the ray from a through b */
static inline int on_ray(const double *a, const double *b, const double *p) {
    for (int k = 0; k < 2; k++) {
        double u = b[k] - a[k], w = p[k] - a[k];
        if ((u > 0) != (w > 0) || (u < 0) != (w < 0)) return 0;
    }
    return 1;
}

/* ---- segment recovery -------------------------------------------------------------- */

/* Walk from a towards b.  *end = b, or the first point met lying exactly on a-b.  The
 * edges crossed on the way go to c->cr as pairs (right end, left end), the triangles
 * entered to c->tl (the first one has corner a, the last one corner *end).  An edge
 * crossed that is constrained already is a CROSS error of segment s. */
static int walk(cdt *c, int32_t a, int32_t b, int64_t s, int32_t *end) {
    const double *pa = XY(c, a), *pb = XY(c, b);
    c->cr.n = c->tl.n = 0;
    fan f;
    int32_t t = -1, R = -1, L = -1;
    int e = -1;
    if (!fan_start(c, a, &f)) return FM_ERR_INTERNAL;
    do {
        const int32_t *p = c->T + 3 * (int64_t)f.t;
        int32_t P = p[NX(f.m)], Q = p[PV(f.m)];
        if (P == b || Q == b) { *end = b; return FM_OK; }
        int op = fm_orient2d(pa, pb, XY(c, P)), oq = fm_orient2d(pa, pb, XY(c, Q));
        if (op == 0 && on_ray(pa, pb, XY(c, P))) { *end = P; return FM_OK; }
        if (oq == 0 && on_ray(pa, pb, XY(c, Q))) { *end = Q; return FM_OK; }
        if (op < 0 && oq > 0) { t = f.t; e = f.m; R = P; L = Q; break; }
    } while (fan_next(c, &f));
    if (t < 0) return FM_ERR_INTERNAL; /* b is in the hull: some wedge at a holds it */
    int st = iv_push(&c->mem, &c->tl, t);
    if (st) return st;
    /* invariant: edge e of t runs R -> L, R strictly right of a->b, L strictly left */
    for (int64_t step = 0; step <= c->nt; step++) {
        int64_t k = 3 * (int64_t)t + e;
        if (c->S[k] >= 0) {
            c->err[0] = CDT_E_CROSS;
            c->err[1] = s;
            c->err[2] = c->S[k] >> 1;
            c->err[4] = R;
            c->err[5] = L;
            return FM_CDT_GEOM;
        }
        if ((st = iv_push2(&c->mem, &c->cr, R, L))) return st;
        int32_t r = c->N[k];
        if (r < 0) return FM_ERR_INTERNAL;
        int32_t u = r >> 2;
        int j = r & 3;
        int32_t w = tv(c, u, j);
        if ((st = iv_push(&c->mem, &c->tl, u))) return st;
        if (w == b) { *end = b; return FM_OK; }
        int o = fm_orient2d(pa, pb, XY(c, w));
        if (o == 0) { *end = w; return FM_OK; } /* strictly between a and b */
        /* edge j of u runs L -> R */
        t = u;
        if (o < 0) { e = PV(j); R = w; } /* next: w -> L, opposite R */
        else { e = NX(j); L = w; }        /* next: R -> w, opposite L */
    }
    return FM_ERR_INTERNAL;
}

/* Lawson's flips of the edges on c->st (pairs) until all are locally Delaunay or
 * constrained */
static int lawson(cdt *c) {
    int64_t budget = 64 * c->nt + 1024;
    while (c->st.n > 0) {
        int32_t y = c->st.a[--c->st.n], x = c->st.a[--c->st.n], t;
        int e;
        if (!find_edge(c, x, y, &t, &e)) continue;
        int64_t k = 3 * (int64_t)t + e;
        int32_t r = c->N[k];
        if (r < 0 || c->S[k] >= 0) continue;
        int32_t a = tv(c, t, e), b = tv(c, t, NX(e)), cc = tv(c, t, PV(e));
        int32_t d = tv(c, r >> 2, r & 3);
        if (fm_incircle(XY(c, a), XY(c, b), XY(c, cc), XY(c, d)) <= 0) continue;
        if (!flippable(c, t, e)) continue; /* (not locally Delaunay implies convex) */
        if (--budget < 0) return FM_ERR_INTERNAL;
        flip(c, t, e);
        c->info[CDT_DFLIPS]++;
        int st;
        if ((st = iv_push2(&c->mem, &c->st, a, b)) || (st = iv_push2(&c->mem, &c->st, b, d)) ||
            (st = iv_push2(&c->mem, &c->st, d, cc)) || (st = iv_push2(&c->mem, &c->st, cc, a)))
            return st;
    }
    return FM_OK;
}

/* half-edge record of the retriangulation: key (from << 32 | to), reference, segment */
typedef struct { uint64_t key; int32_t ref, seg; } hedge;

static int hedge_cmp(const void *x, const void *y) {
    uint64_t a = ((const hedge *)x)->key, b = ((const hedge *)y)->key;
    return (a > b) - (a < b);
}

static const hedge *hedge_find(const hedge *h, int64_t n, uint64_t key) {
    int64_t lo = 0, hi = n;
    while (lo < hi) {
        int64_t mid = lo + (hi - lo) / 2;
        if (h[mid].key < key) lo = mid + 1;
        else hi = mid;
    }
    return lo < n && h[lo].key == key ? h + lo : NULL;
}

static inline uint64_t hkey(int32_t x, int32_t y) {
    return ((uint64_t)(uint32_t)x << 32) | (uint32_t)y;
}

/* Constrained Delaunay triangulation of the pseudo-polygon x, ch[0..m-1], y (counter-
 * clockwise, every chain vertex on the same side of x-y): triangles (x, c, y) appended to
 * out, c the chain vertex whose circle with x, y holds no other, then the two sub-chains.
 * An explicit stack of (x, y, lo, hi) ranges. */
static int cavity_side(cdt *c, int32_t x, int32_t y, const int32_t *ch, int64_t m, ivec *out) {
    ivec stk = { NULL, 0, 0 };
    int st = FM_OK;
    if (m == 0) return FM_OK;
    if ((st = iv_push2(&c->mem, &stk, x, y)) || (st = iv_push2(&c->mem, &stk, 0, (int32_t)m)))
        goto done;
    while (stk.n > 0) {
        int32_t hi = stk.a[--stk.n], lo = stk.a[--stk.n], q = stk.a[--stk.n], p = stk.a[--stk.n];
        if (hi <= lo) continue;
        int32_t best = lo;
        for (int32_t i = lo + 1; i < hi; i++)
            if (fm_incircle(XY(c, p), XY(c, ch[best]), XY(c, q), XY(c, ch[i])) > 0) best = i;
        int32_t v = ch[best];
        if (fm_orient2d(XY(c, p), XY(c, v), XY(c, q)) <= 0) { st = FM_ERR_INTERNAL; goto done; }
        if ((st = iv_push(&c->mem, out, p)) || (st = iv_push(&c->mem, out, v)) ||
            (st = iv_push(&c->mem, out, q)))
            goto done;
        if ((st = iv_push2(&c->mem, &stk, p, v)) || (st = iv_push2(&c->mem, &stk, lo, best)) ||
            (st = iv_push2(&c->mem, &stk, v, q)) || (st = iv_push2(&c->mem, &stk, best + 1, hi)))
            goto done;
    }
done:
    mem_put(&c->mem, stk.a);
    return st;
}

/* Recovery of a - b (no point on it) by retriangulating the triangles it crosses: the
 * fallback of sloan() below, which always succeeds. */
static int cavity(cdt *c, int32_t a, int32_t b, int64_t s) {
    int32_t end;
    int st = walk(c, a, b, s, &end);
    if (st) return st;
    if (end != b) return FM_ERR_INTERNAL;
    int64_t ntri = c->tl.n;
    if (ntri < 2) return FM_ERR_INTERNAL;
    const double *pa = XY(c, a), *pb = XY(c, b);
    /* the chains right (lo) and left (up) of a->b, from a to b, without a and b */
    c->lo.n = c->up.n = 0;
    if ((st = iv_push(&c->mem, &c->lo, c->cr.a[0])) || (st = iv_push(&c->mem, &c->up, c->cr.a[1])))
        return st;
    for (int64_t i = 1; i < c->cr.n / 2; i++) {
        int32_t R = c->cr.a[2 * i], L = c->cr.a[2 * i + 1];
        if (R != c->lo.a[c->lo.n - 1] && (st = iv_push(&c->mem, &c->lo, R))) return st;
        if (L != c->up.a[c->up.n - 1] && (st = iv_push(&c->mem, &c->up, L))) return st;
    }
    if (c->lo.n + c->up.n != ntri) return FM_ERR_INTERNAL;
    /* the boundary of the crossed region: the edges of its triangles that do not cross */
    hedge *H = NULL, *O = NULL;
    ivec out = { NULL, 0, 0 };
    int64_t no = 0, nh = 0;
    if ((st = mem_get(&c->mem, (void **)&O, (size_t)(3 * ntri), sizeof(hedge)))) goto done;
    if ((st = mem_get(&c->mem, (void **)&H, (size_t)(3 * ntri), sizeof(hedge)))) goto done;
    for (int64_t i = 0; i < ntri; i++) {
        int32_t t = c->tl.a[i];
        for (int e = 0; e < 3; e++) {
            int32_t x = tv(c, t, NX(e)), y = tv(c, t, PV(e));
            int ox = x == a || x == b ? 0 : fm_orient2d(pa, pb, XY(c, x));
            int oy = y == a || y == b ? 0 : fm_orient2d(pa, pb, XY(c, y));
            if (ox * oy < 0) continue; /* a crossing edge, inside the region */
            O[no].key = hkey(x, y);
            O[no].ref = c->N[3 * (int64_t)t + e];
            O[no].seg = c->S[3 * (int64_t)t + e];
            no++;
        }
    }
    qsort(O, (size_t)no, sizeof(hedge), hedge_cmp);
    /* the two sides: lower a, lo..., b; upper b, up reversed..., a */
    for (int64_t i = 0, j = c->up.n - 1; i < j; i++, j--) {
        int32_t tmp = c->up.a[i];
        c->up.a[i] = c->up.a[j];
        c->up.a[j] = tmp;
    }
    if ((st = cavity_side(c, a, b, c->lo.a, c->lo.n, &out))) goto done;
    if ((st = cavity_side(c, b, a, c->up.a, c->up.n, &out))) goto done;
    if (out.n != 3 * ntri) { st = FM_ERR_INTERNAL; goto done; }
    for (int64_t i = 0; i < ntri; i++) {
        int32_t t = c->tl.a[i];
        for (int k = 0; k < 3; k++) c->T[3 * (int64_t)t + k] = out.a[3 * i + k];
    }
    for (int64_t i = 0; i < ntri; i++) {
        int32_t t = c->tl.a[i];
        for (int e = 0; e < 3; e++) {
            H[nh].key = hkey(tv(c, t, NX(e)), tv(c, t, PV(e)));
            H[nh].ref = 4 * t + e;
            H[nh].seg = -1;
            nh++;
        }
    }
    qsort(H, (size_t)nh, sizeof(hedge), hedge_cmp);
    for (int64_t i = 0; i < nh; i++) {
        int32_t t = H[i].ref >> 2;
        int32_t x = (int32_t)(H[i].key >> 32), y = (int32_t)(H[i].key & 0xffffffffu);
        int e = H[i].ref & 3;
        int64_t k = 3 * (int64_t)t + e;
        const hedge *o = hedge_find(O, no, H[i].key);
        if (o) {
            c->N[k] = o->ref;
            c->S[k] = o->seg;
            if (o->ref >= 0) c->N[3 * (int64_t)(o->ref >> 2) + (o->ref & 3)] = 4 * t + e;
            continue;
        }
        const hedge *tw = hedge_find(H, nh, hkey(y, x));
        if (!tw) { st = FM_ERR_INTERNAL; goto done; }
        c->N[k] = tw->ref;
        c->S[k] = -1;
    }
    /* every edge of the new triangles to the restoration (sides of the region included) */
    for (int64_t i = 0; i < nh; i++) {
        int32_t x = (int32_t)(H[i].key >> 32), y = (int32_t)(H[i].key & 0xffffffffu);
        if ((st = iv_push2(&c->mem, &c->st, x, y))) goto done;
    }
    for (int64_t i = 0; i < ntri; i++) {
        int32_t t = c->tl.a[i];
        for (int k = 0; k < 3; k++) c->V[tv(c, t, k)] = t;
    }
    c->info[CDT_CAVITIES]++;
done:
    mem_put(&c->mem, H);
    mem_put(&c->mem, O);
    mem_put(&c->mem, out.a);
    return st;
}

/* Sloan's recovery of a - b from the crossing edges in c->cr; the sides of every
 * quadrilateral flipped go to c->st for the Delaunay restoration, which runs once the
 * segment is marked constrained */
static int sloan(cdt *c, int32_t a, int32_t b, int64_t s) {
    const double *pa = XY(c, a), *pb = XY(c, b);
    int64_t k = c->cr.n / 2, head = 0, len = k, cap = k;
    int64_t budget = c->flip_cap >= 0 ? c->flip_cap : k * k + 16 * k + 64;
    int64_t idle = 0;
    int32_t *q = c->cr.a; /* a ring of pairs, in place: the count never grows */
    int st;
    while (len > 0) {
        if (budget <= 0 || idle > len) {
            return cavity(c, a, b, s);
        }
        int32_t x = q[2 * head], y = q[2 * head + 1], t;
        int e;
        head = head + 1 == cap ? 0 : head + 1;
        len--;
        if (!find_edge(c, x, y, &t, &e)) return FM_ERR_INTERNAL;
        if (flippable(c, t, e)) {
            int32_t r = c->N[3 * (int64_t)t + e];
            int32_t u = tv(c, t, e), v1 = tv(c, t, NX(e)), v2 = tv(c, t, PV(e));
            int32_t w = tv(c, r >> 2, r & 3);
            flip(c, t, e);
            budget--;
            idle = 0;
            c->info[CDT_RFLIPS]++;
            /* the four sides of the quadrilateral have new triangles: the restoration
             * looks at them (those still crossing are flipped before it runs) */
            if ((st = iv_push2(&c->mem, &c->st, u, v1)) ||
                (st = iv_push2(&c->mem, &c->st, v1, w)) ||
                (st = iv_push2(&c->mem, &c->st, w, v2)) ||
                (st = iv_push2(&c->mem, &c->st, v2, u)))
                return st;
            int ou = u == a || u == b ? 0 : fm_orient2d(pa, pb, XY(c, u));
            int ow = w == a || w == b ? 0 : fm_orient2d(pa, pb, XY(c, w));
            if (ou * ow < 0) { x = u; y = w; }
            else {
                if ((st = iv_push2(&c->mem, &c->st, u, w))) return st;
                continue;
            }
        } else idle++;
        int64_t tail = head + len;
        if (tail >= cap) tail -= cap;
        q[2 * tail] = x;
        q[2 * tail + 1] = y;
        len++;
    }
    return FM_OK;
}

/* recover segment s = a - b; in split mode through the points lying on it */
static int recover(cdt *c, int64_t s, int32_t a, int32_t b, int wall, int split,
                   int32_t *sp, int64_t spcap) {
    int first = 1;
    while (a != b) {
        int32_t end, t;
        int e;
        int st = walk(c, a, b, s, &end);
        if (st) return st;
        if (end != b && !split) {
            c->err[0] = CDT_E_THROUGH;
            c->err[1] = s;
            c->err[3] = end;
            return FM_CDT_GEOM;
        }
        int flipped = c->cr.n > 0;
        if (flipped) {
            if (first) c->info[CDT_FLIPPED]++;
            c->st.n = 0;
            if ((st = sloan(c, a, end, s))) return st;
        } else if (first && end == b) c->info[CDT_PRESENT]++;
        first = 0;
        if (!find_edge(c, a, end, &t, &e)) return FM_ERR_INTERNAL;
        mark(c, t, e, s, wall);
        if (flipped && (st = lawson(c))) return st;
        if (end != b) {
            int64_t i = c->info[CDT_SPLITS]++;
            if (i < spcap) { sp[2 * i] = (int32_t)s; sp[2 * i + 1] = end; }
        }
        a = end;
    }
    return FM_OK;
}

/* ---- classification, slivers, quality ---------------------------------------------- */

/* every point ends an even number of wall edges (the walls close), else an OPEN error */
static int walls_closed(cdt *c) {
    uint8_t *odd = NULL;
    int st = mem_get(&c->mem, (void **)&odd, (size_t)(c->n ? c->n : 1), 1);
    if (st) return st;
    memset(odd, 0, (size_t)(c->n ? c->n : 1));
    for (int64_t t = 0; t < c->nt; t++)
        for (int e = 0; e < 3; e++) {
            int64_t k = 3 * t + e;
            int32_t r = c->N[k];
            if (c->S[k] < 0 || !(c->S[k] & 1) || (r >= 0 && (r >> 2) < t)) continue;
            odd[c->T[3 * t + NX(e)]] ^= 1;
            odd[c->T[3 * t + PV(e)]] ^= 1;
        }
    int64_t count = 0;
    for (int64_t v = c->n - 1; v >= 0; v--)
        if (odd[v]) { count++; c->err[3] = v; }
    mem_put(&c->mem, odd);
    if (!count) return FM_OK;
    c->err[0] = CDT_E_OPEN;
    c->err[4] = count;
    return FM_CDT_GEOM;
}

static int classify(cdt *c) {
    int32_t *stack = NULL;
    int st = mem_get(&c->mem, (void **)&stack, (size_t)(c->nt ? c->nt : 1), sizeof(int32_t));
    if (st) return st;
    int8_t *in = c->in;
    int64_t top = 0;
    for (int64_t t = 0; t < c->nt; t++) in[t] = -1;
    for (int64_t t = 0; t < c->nt; t++)
        for (int e = 0; e < 3; e++) {
            int64_t k = 3 * t + e;
            if (c->N[k] >= 0) continue;
            int8_t lab = (int8_t)(c->S[k] >= 0 && (c->S[k] & 1));
            if (in[t] < 0) { in[t] = lab; stack[top++] = (int32_t)t; }
            else if (in[t] != lab) c->info[CDT_CONFLICTS]++;
        }
    while (top > 0) {
        int32_t t = stack[--top];
        for (int e = 0; e < 3; e++) {
            int64_t k = 3 * (int64_t)t + e;
            int32_t r = c->N[k];
            if (r < 0) continue;
            int32_t u = r >> 2;
            int8_t lab = (int8_t)(in[t] ^ (c->S[k] >= 0 && (c->S[k] & 1)));
            if (in[u] < 0) { in[u] = lab; stack[top++] = u; }
            else if (in[u] != lab) c->info[CDT_CONFLICTS]++;
        }
    }
    mem_put(&c->mem, stack);
    return FM_OK;
}

static void slivers(cdt *c, double rel) {
    for (int round = 0; round < 3; round++) {
        int64_t changed = 0;
        for (int32_t t = 0; t < c->nt; t++) {
            if (c->in[t] != 1) continue;
            const int32_t *p = c->T + 3 * (int64_t)t;
            const double *A = XY(c, p[0]), *B = XY(c, p[1]), *C = XY(c, p[2]);
            double area2 = (B[0] - A[0]) * (C[1] - A[1]) - (B[1] - A[1]) * (C[0] - A[0]);
            double l2 = 0;
            const double *Q[3] = { A, B, C };
            for (int k = 0; k < 3; k++) {
                const double *x = Q[k], *y = Q[NX(k)];
                double d2 = (x[0] - y[0]) * (x[0] - y[0]) + (x[1] - y[1]) * (x[1] - y[1]);
                if (d2 > l2) l2 = d2;
            }
            if (area2 > rel * l2) continue;
            int ncons = 0;
            for (int e = 0; e < 3; e++) ncons += c->S[3 * (int64_t)t + e] >= 0;
            if (ncons < 2) continue;
            for (int e = 0; e < 3; e++) {
                int64_t k = 3 * (int64_t)t + e;
                int32_t r = c->N[k];
                if (c->S[k] >= 0 || r < 0 || c->in[r >> 2] != 1) continue;
                if (flippable(c, t, e)) {
                    flip(c, t, e);
                    c->info[CDT_SFLIPS]++;
                    changed++;
                    break;
                }
            }
        }
        if (!changed) break;
    }
}

/* tan^2 of the smallest angle of the 3-D triangle a, b, c (0 when degenerate).  The
 * cotangent of the angle at a vertex is the dot product of its two sides over |cross|, the
 * same for all three, so the smallest angle is at the vertex of the largest dot product,
 * which is positive (the smallest angle is at most 60 degrees): tan = |cross| / max dot,
 * increasing with the angle -- comparisons need neither atan, sqrt nor branches */
static inline double min_tan2(const double *P, int32_t a, int32_t b, int32_t c) {
    const double *A = P + 3 * (int64_t)a, *B = P + 3 * (int64_t)b, *C = P + 3 * (int64_t)c;
    double ab[3], bc[3], ca[3];
    for (int k = 0; k < 3; k++) { ab[k] = B[k] - A[k]; bc[k] = C[k] - B[k]; ca[k] = A[k] - C[k]; }
    double x = ab[1] * ca[2] - ab[2] * ca[1], y = ab[2] * ca[0] - ab[0] * ca[2];
    double z = ab[0] * ca[1] - ab[1] * ca[0];
    double s2 = x * x + y * y + z * z;
    double da = -(ab[0] * ca[0] + ab[1] * ca[1] + ab[2] * ca[2]);  /* at a */
    double db = -(ab[0] * bc[0] + ab[1] * bc[1] + ab[2] * bc[2]);  /* at b */
    double dc = -(bc[0] * ca[0] + bc[1] * ca[1] + bc[2] * ca[2]);  /* at c */
    double m = da > db ? da : db;
    m = m > dc ? m : dc;
    return m > 0 ? s2 / (m * m) : 0.0; /* (m <= 0: all three points equal) */
}

typedef struct { double gain; int32_t t, e; } cand;

static int cand_cmp(const void *x, const void *y) {
    const cand *a = x, *b = y;
    if (a->gain != b->gain) return a->gain < b->gain ? 1 : -1;
    if (a->t != b->t) return a->t < b->t ? -1 : 1;
    return (a->e > b->e) - (a->e < b->e);
}

static inline int same3(const double *P, int32_t a, int32_t b) {
    const double *A = P + 3 * (int64_t)a, *B = P + 3 * (int64_t)b;
    return A[0] == B[0] && A[1] == B[1] && A[2] == B[2];
}

/* score edge e of t as a candidate; 1 when it is one */
static inline int score(const cdt *c, const double *ang, int32_t t, int e, double eps, cand *out) {
    int64_t k = 3 * (int64_t)t + e;
    int32_t r = c->N[k];
    if (r < 0 || c->S[k] >= 0) return 0;
    int32_t u = r >> 2;
    if (c->in[u] != 1) return 0;
    const double *P = c->xyz;
    int32_t a = tv(c, t, e), b = tv(c, t, NX(e)), cc = tv(c, t, PV(e)), d = tv(c, u, r & 3);
    if (same3(P, a, d)) return 0;
    if (a < c->nb && d < c->nb) return 0; /* a chord across the face (see cdt.py) */
    double now = ang[t] < ang[u] ? ang[t] : ang[u];
    double n1 = min_tan2(P, a, b, d), n2 = min_tan2(P, a, d, cc), nw = n1 < n2 ? n1 : n2;
    if (!(nw > now)) return 0;
    double gain = atan(sqrt(nw)) - atan(sqrt(now)); /* radians */
    if (!(gain > eps)) return 0;
    out->gain = gain;
    out->t = t;
    out->e = e;
    return 1;
}

static int improve(cdt *c, int64_t passes, double eps) {
    int64_t nt = c->nt;
    if (passes > ((int64_t)1 << 30)) passes = (int64_t)1 << 30; /* rounds are numbered in 31 bits */
    double *ang = NULL; /* tan^2 of each triangle's smallest 3-D angle */
    cand *cd = NULL;
    uint32_t *mark_ = NULL; /* round in which a triangle was last changed (+1) */
    int32_t *dirty = NULL, *next = NULL;
    int st;
    if ((st = mem_get(&c->mem, (void **)&ang, (size_t)(nt ? nt : 1), sizeof(double)))) goto done;
    if ((st = mem_get(&c->mem, (void **)&mark_, (size_t)(nt ? nt : 1), sizeof(uint32_t))))
        goto done;
    if ((st = mem_get(&c->mem, (void **)&cd, (size_t)(3 * nt + 1), sizeof(cand)))) goto done;
    if ((st = mem_get(&c->mem, (void **)&dirty, (size_t)(nt + 1), sizeof(int32_t)))) goto done;
    if ((st = mem_get(&c->mem, (void **)&next, (size_t)(nt + 1), sizeof(int32_t)))) goto done;
    int64_t ndirty = 0;
    for (int32_t t = 0; t < nt; t++) {
        mark_[t] = 0;
        if (c->in[t] == 1) {
            const int32_t *p = c->T + 3 * (int64_t)t;
            ang[t] = min_tan2(c->xyz, p[0], p[1], p[2]);
            dirty[ndirty++] = t;
        } else ang[t] = 0.0;
    }
    for (int64_t pass = 1; pass <= passes && ndirty > 0; pass++) {
        int64_t nc = 0;
        uint32_t round = (uint32_t)pass;
        /* each edge once: from the dirty triangle, or from the smaller of two dirty ones */
        for (int64_t i = 0; i < ndirty; i++) mark_[dirty[i]] = round | 0x80000000u;
        for (int64_t i = 0; i < ndirty; i++) {
            int32_t t = dirty[i];
            for (int e = 0; e < 3; e++) {
                int32_t r = c->N[3 * (int64_t)t + e];
                if (r < 0) continue;
                int32_t u = r >> 2;
                if (mark_[u] == (round | 0x80000000u) && u < t) continue;
                nc += score(c, ang, t, e, eps, cd + nc);
            }
        }
        for (int64_t i = 0; i < ndirty; i++) mark_[dirty[i]] = 0;
        if (nc == 0) break;
        qsort(cd, (size_t)nc, sizeof(cand), cand_cmp);
        int64_t nnext = 0, flips = 0;
        for (int64_t i = 0; i < nc; i++) {
            int32_t t = cd[i].t;
            int e = cd[i].e;
            int32_t u = c->N[3 * (int64_t)t + e] >> 2;
            if (mark_[t] == round || mark_[u] == round) continue;
            if (!flippable(c, t, e)) continue;
            flip(c, t, e);
            const int32_t *p = c->T + 3 * (int64_t)t, *w = c->T + 3 * (int64_t)u;
            ang[t] = min_tan2(c->xyz, p[0], p[1], p[2]);
            ang[u] = min_tan2(c->xyz, w[0], w[1], w[2]);
            mark_[t] = mark_[u] = round;
            next[nnext++] = t;
            next[nnext++] = u;
            flips++;
        }
        c->info[CDT_QFLIPS] += flips;
        if (!flips) break;
        c->info[CDT_QPASSES]++;
        for (int64_t i = 0; i < nnext; i++) mark_[next[i]] = 0;
        int32_t *tmp = dirty;
        dirty = next;
        next = tmp;
        ndirty = nnext;
    }
    st = FM_OK;
done:
    mem_put(&c->mem, ang);
    mem_put(&c->mem, mark_);
    mem_put(&c->mem, cd);
    mem_put(&c->mem, dirty);
    mem_put(&c->mem, next);
    return st;
}

/* ---- the entry point ----------------------------------------------------------------- */

/* check the input triangulation and copy it into c: neighbour indices become references */
static int load(cdt *c, const int32_t *tri, const int32_t *nbr) {
    int64_t nt = c->nt, n = c->n;
    int st;
    if ((st = mem_get(&c->mem, (void **)&c->T, (size_t)(3 * nt), sizeof(int32_t)))) return st;
    if ((st = mem_get(&c->mem, (void **)&c->N, (size_t)(3 * nt), sizeof(int32_t)))) return st;
    if ((st = mem_get(&c->mem, (void **)&c->S, (size_t)(3 * nt), sizeof(int32_t)))) return st;
    if ((st = mem_get(&c->mem, (void **)&c->V, (size_t)(n ? n : 1), sizeof(int32_t)))) return st;
    if ((st = mem_get(&c->mem, (void **)&c->in, (size_t)(nt ? nt : 1), sizeof(int8_t)))) return st;
    for (int64_t v = 0; v < n; v++) c->V[v] = -1;
    for (int64_t t = 0; t < nt; t++) {
        const int32_t *p = tri + 3 * t;
        for (int k = 0; k < 3; k++)
            if (p[k] < 0 || p[k] >= n) goto bad;
        if (p[0] == p[1] || p[1] == p[2] || p[2] == p[0]) goto bad;
        if (fm_orient2d(XY(c, p[0]), XY(c, p[1]), XY(c, p[2])) <= 0) goto bad;
        for (int k = 0; k < 3; k++) {
            c->T[3 * t + k] = p[k];
            c->S[3 * t + k] = -1;
            c->V[p[k]] = (int32_t)t;
        }
        continue;
    bad:
        c->err[0] = CDT_E_TRIANGLE;
        c->err[1] = t;
        return FM_CDT_GEOM;
    }
    for (int64_t t = 0; t < nt; t++) {
        const int32_t *p = tri + 3 * t;
        for (int e = 0; e < 3; e++) {
            int32_t u = nbr[3 * t + e];
            c->N[3 * t + e] = -1;
            if (u == -1) continue;
            if (u < 0 || u >= nt || u == t) goto badn;
            int32_t x = p[NX(e)], y = p[PV(e)];
            const int32_t *q = tri + 3 * (int64_t)u;
            int j = -1;
            for (int m = 0; m < 3; m++)
                if (q[NX(m)] == y && q[PV(m)] == x) j = m;
            if (j < 0 || nbr[3 * (int64_t)u + j] != t) goto badn;
            c->N[3 * t + e] = 4 * (int32_t)u + j;
        }
        continue;
    badn:
        c->err[0] = CDT_E_TRIANGLE;
        c->err[1] = t;
        return FM_CDT_GEOM;
    }
    return FM_OK;
}

/* fm_cdt2: see the top of this file.
 *   xy[2n], xyz[3n] or NULL; tri[3nt], nbr[3nt] (neighbour across the edge opposite each
 *   corner, -1 on the hull); seg[2ns], wall[ns] (nonzero: a wall);
 *   dpar = { sliver rel, quality gain threshold (radians) };
 *   ipar = { improve (0/1), max quality rounds, split mode (0/1), recovery flip budget
 *            (-1: k^2 + 16 k + 64 for k crossing edges; 0 forces the retriangulation),
 *            classify (0: every triangle counts as inside, the whole hull is returned),
 *            nb (points below it are boundary points: no quality flip joins two) };
 *   out[3nt]: the inside triangles, *nout their count; split[2 spcap]: (segment, point) of
 *   each split, in the order made; info[CDT_NINFO], err[8] (err[0] = 0: no input error).
 * Returns FM_OK, FM_CDT_GEOM (err[] says why), FM_CDT_MORE (split buffer too small; the
 * other outputs are not written), or an fm_common.h status. */
int fm_cdt2(const double *xy, int64_t n, const double *xyz, const int32_t *tri,
            const int32_t *nbr, int64_t nt, const int32_t *seg, const uint8_t *wall, int64_t ns,
            const double *dpar, const int64_t *ipar, int64_t cap_bytes, int32_t *out,
            int64_t *nout, int32_t *split, int64_t spcap, int64_t *info, int64_t *err) {
    if (!xy || !dpar || !ipar || !nout || !info || !err || n < 0 || nt < 0 || ns < 0 ||
        spcap < 0 || n > INT32_MAX - 8 || nt >= ((int64_t)1 << 29) || ns >= ((int64_t)1 << 29) ||
        (nt && (!tri || !nbr || !out)) || (ns && (!seg || !wall)) || (spcap && !split))
        return FM_ERR_ARG;
    cdt C;
    memset(&C, 0, sizeof C);
    cdt *c = &C;
    c->mem.cap = cap_bytes > 0 ? (size_t)cap_bytes : 0;
    c->xy = xy;
    c->xyz = xyz;
    c->n = n;
    c->nt = nt;
    c->ns = ns;
    c->flip_cap = ipar[3];
    c->nb = ipar[5];
    *nout = 0;
    for (int k = 0; k < 8; k++) err[k] = -1;
    err[0] = 0;
    for (int k = 0; k < 8; k++) c->err[k] = -1;
    c->err[0] = 0;
    int st = FM_OK;
    for (int64_t i = 0; i < 2 * n; i++)
        if (!isfinite(xy[i])) { st = FM_ERR_ARG; goto done; }
    if (xyz)
        for (int64_t i = 0; i < 3 * n; i++)
            if (!isfinite(xyz[i])) { st = FM_ERR_ARG; goto done; }
    if ((st = load(c, tri, nbr))) goto done;
    for (int64_t s = 0; s < ns; s++) {
        int32_t a = seg[2 * s], b = seg[2 * s + 1];
        if (a < 0 || a >= n || b < 0 || b >= n || a == b || c->V[a] < 0 || c->V[b] < 0) {
            c->err[0] = CDT_E_SEGMENT;
            c->err[1] = s;
            c->err[3] = a < 0 || a >= n || b < 0 || b >= n || a == b ? -1 : c->V[a] < 0 ? a : b;
            st = FM_CDT_GEOM;
            goto done;
        }
    }
    for (int64_t s = 0; s < ns; s++) {
        st = recover(c, s, seg[2 * s], seg[2 * s + 1], wall[s] != 0, ipar[2] != 0, split, spcap);
        if (st) goto done;
    }
    if (c->info[CDT_SPLITS] > spcap) { st = FM_CDT_MORE; goto done; }
    if ((st = walls_closed(c))) goto done;
    if (ipar[4]) {
        if ((st = classify(c))) goto done;
    } else
        for (int64_t t = 0; t < nt; t++) c->in[t] = 1;
    slivers(c, dpar[0]);
    if (xyz && ipar[0] && ipar[1] > 0 && (st = improve(c, ipar[1], dpar[1]))) goto done;
    int64_t m = 0;
    for (int64_t t = 0; t < nt; t++)
        if (c->in[t] == 1) {
            for (int k = 0; k < 3; k++) out[3 * m + k] = c->T[3 * t + k];
            m++;
        }
    *nout = m;
    c->info[CDT_INSIDE] = m;
done:
    mem_put(&c->mem, c->T);
    mem_put(&c->mem, c->N);
    mem_put(&c->mem, c->S);
    mem_put(&c->mem, c->V);
    mem_put(&c->mem, c->in);
    mem_put(&c->mem, c->cr.a);
    mem_put(&c->mem, c->tl.a);
    mem_put(&c->mem, c->st.a);
    mem_put(&c->mem, c->lo.a);
    mem_put(&c->mem, c->up.a);
    c->info[CDT_PEAK] = (int64_t)c->mem.peak;
    memcpy(info, c->info, sizeof c->info);
    memcpy(err, c->err, sizeof c->err);
    return st;
}
