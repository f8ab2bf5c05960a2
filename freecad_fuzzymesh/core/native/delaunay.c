/* SPDX-License-Identifier: LGPL-2.1-or-later */
/* Incremental Delaunay triangulation in 2-D and 3-D (Bowyer-Watson).
 *
 * Method
 *   A. Bowyer, "Computing Dirichlet tessellations", Computer J. 24 (1981);
 *   D. F. Watson, "Computing the n-dimensional Delaunay tessellation with application to
 *   Voronoi polytopes", Computer J. 24 (1981) -- the paper's ref. 3.
 *   Each point is located, the cavity of the elements whose circumsphere contains it is
 *   grown by in-sphere tests from the located element, and the cavity is re-starred: every
 *   boundary face of the cavity is joined to the new point.
 *
 *            cavity (3 triangles in conflict with p)        re-starred
 *                   a-------b                               a-------b
 *                  / \  1  / \                             / \     / \
 *                 /   \   /   \                           /   \   /   \
 *                / 0   \ /  2  \            ==>          /     \ /     \
 *               e-------c-------d                       e-------p-------d
 *                                                        (p joined to a-b, b-d, d-c,
 *                                                         c-e, e-a: the cavity boundary)
 *
 * Insertion order: biased randomised insertion order (BRIO) of N. Amenta, S. Choi,
 *   G. Rote, "Incremental constructions con BRIO", SoCG 2003: rounds of geometrically
 *   growing size, the points of each round sorted along a Hilbert curve (key computed with
 *   J. Skilling's transpose algorithm, "Programming the Hilbert curve", AIP Conf. Proc. 707,
 *   2004, tabulated level by level: see hil_build).  Consecutive points are then close,
 *   and each is located by a walk from the element created for the previous one.
 * Point location: the visibility walk (O. Devillers, S. Pion, M. Teillaud, "Walking in a
 *   triangulation", IJFCS 13, 2002), entering a neighbour across a face the point is
 *   strictly beyond.  A first phase uses plain floating-point orientations, crosses the
 *   face the point is farthest beyond (in a Delaunay triangulation every visibility walk
 *   ends, H. Edelsbrunner, "An acyclicity theorem for cell complexes in d dimensions",
 *   Combinatorica 10, 1990) and is cut off after a bounded number of steps; a second
 *   phase, with exact orientations and faces tried in a random rotation, finishes.
 * Cavity search and re-starring: breadth-first from the located element, without
 *   data-dependent branches (whether a neighbour is in conflict is a coin toss for the
 *   branch predictor); the new faces through the point are paired by local numbers of the
 *   cavity boundary's vertices (3-D) or around the boundary cycle (2-D).
 * Convex hull: an infinite vertex (index -1, always stored last in its element) closes the
 *   triangulation of the whole space, as in CGAL and geogram; the hull is then exact, and
 *   no bounding super-simplex is needed.
 * Degeneracies: exact predicates (fm_predicates.h) and symbolic perturbation of the lifted
 *   coordinate (H. Edelsbrunner, E. P. Muecke, "Simulation of Simplicity", ACM TOG 9, 1990;
 *   O. Devillers, M. Teillaud, "Perturbations for Delaunay and weighted Delaunay 3D
 *   triangulations", CGTA 44, 2011): the lifted coordinate |p|^2 of the i-th point inserted
 *   is raised by eps^(1/(i+1)).  When an in-sphere determinant is exactly zero, the
 *   dominant perturbation term is the one of the latest inserted of the five points, which
 *   is always the point being inserted; its coefficient is the
 *   orientation of the (positive) element, so the perturbed answer is "outside".  Hence an
 *   element is in conflict exactly when the in-sphere test is strictly positive, and for an
 *   infinite element when the point is strictly beyond its hull face, or in the plane
 *   of the face and strictly inside its circumcircle (strictly inside the hull edge in 2-D).
 *   Co-spherical lattice points are no special case.
 *
 * Storage (3-D): a cell is 8 int32 -- 4 vertices, then 4 neighbour references 4*cell+face
 *   (face i is opposite vertex i), whose free sign bits hold the marks of the cavity
 *   search: 32 bytes a cell, ~6.7 cells a point.  Freed cells go on a free list threaded
 *   through their neighbour slot; a new cell takes a cavity cell's slot first.  The
 *   coordinates of each batch of points are copied in Hilbert order (so that points close
 *   in space are close in memory; 32 bytes a vertex, with a scratch word), orig[] maps a
 *   vertex back to the caller's index, and the points waiting for insertion are kept in
 *   BRIO order in pend[].
 * Duplicates (exactly equal coordinates) are detected at location and recorded in dup[]
 *   (the vertex kept), never inserted.
 * Memory: every allocation is counted against the caller's byte cap; exceeding it returns
 *   FM_ERR_LIMIT (FM_ERR_NOMEM when the system refuses).  A failed insertion changes
 *   nothing: the triangulation stays valid, and the points not yet inserted stay pending
 *   (the next insert call inserts them first).
 * No global state: everything lives in the handle, so triangulations are independent.
 */
#include "fm_common.h"
#include "fm_predicates.h"
#include <math.h>
#include <string.h>

#define FM_INF (-1)
#define FM_FREE (-2)
#define WALK_FAST_STEPS 4096
#if defined(__GNUC__) || defined(__clang__)
#define FM_PREFETCH(p) __builtin_prefetch(p)
#else
#define FM_PREFETCH(p) ((void)0)
#endif

/* ====================================================================================== */
/* memory accounting                                                                      */
/* ====================================================================================== */

typedef struct { size_t cap, used, peak; } fm_budget;

/* grow or shrink *p from old_n to new_n elements of size sz; zero-fill growth if zero */
static int bud_resize(fm_budget *b, void **p, size_t old_n, size_t new_n, size_t sz, int zero) {
    if (new_n && sz && new_n > SIZE_MAX / sz) return FM_ERR_LIMIT;
    size_t ob = old_n * sz, nb = new_n * sz;
    if (nb > ob && b->cap && b->used - ob + nb > b->cap) return FM_ERR_LIMIT;
    if (nb == 0) { free(*p); *p = NULL; b->used -= ob; return FM_OK; }
    void *q = realloc(*p, nb);
    if (!q) return FM_ERR_NOMEM;
    if (zero && nb > ob) memset((char *)q + ob, 0, nb - ob);
    *p = q;
    b->used = b->used - ob + nb;
    if (b->used > b->peak) b->peak = b->used;
    return FM_OK;
}

static void bud_free(fm_budget *b, void **p, size_t n, size_t sz) {
    free(*p);
    *p = NULL;
    b->used -= n * sz;
}

static inline uint64_t rng_next(uint64_t *s) {
    uint64_t x = *s;
    x ^= x << 13;
    x ^= x >> 7;
    x ^= x << 17;
    *s = x;
    return x;
}

static inline uint64_t mix64(uint64_t z) {
    z += 0x9E3779B97F4A7C15ull;
    z = (z ^ (z >> 30)) * 0xBF58476D1CE4E5B9ull;
    z = (z ^ (z >> 27)) * 0x94D049BB133111EBull;
    return z ^ (z >> 31);
}

/* ====================================================================================== */
/* BRIO rounds over a Hilbert order                                                       */
/* ====================================================================================== */

/* Hilbert index of a point with nd coordinates of `bits` bits: J. Skilling's transpose
 * algorithm, run one bit level at a time as a finite-state machine.  At each level,
 * from the top, Skilling's steps read bit Q of every coordinate and then transform the
 * bits below Q -- invert those of X[0], or exchange them with those of X[i] -- so what
 * reaches the lower levels is the input under a signed permutation of the axes (at most
 * 2^nd nd! of them: 48 in 3-D, 8 in 2-D).  His closing Gray code is a prefix XOR over
 * the axes within a level, then an inversion by the parity of the last axis' bits of the
 * levels above.  hil_build runs his steps once for every (transform, octant) pair and
 * tabulates the level's digit, that last bit and the next transform; a key is then one
 * table look-up a level, and equals his (fm_hilbert_selftest compares them).  The table lives on the
 * caller's stack: no global state. */
#define HS_MAX 48
typedef struct { uint16_t e[HS_MAX][8]; } fm_hil; /* next state << 4 | last bit << 3 | digit */

static void hil_build(fm_hil *T, int nd) {
    int8_t pi[HS_MAX][3];
    uint8_t mk[HS_MAX];
    int ns = 1;
    for (int i = 0; i < 3; i++) pi[0][i] = (int8_t)i;
    mk[0] = 0;
    for (int s = 0; s < ns; s++)
        for (int oct = 0; oct < (1 << nd); oct++) {
            /* transform s: coordinate i reads input axis p[i], inverted where bit i of m */
            int r[3], x[3], p[3], m = mk[s];
            for (int j = 0; j < nd; j++) r[j] = (oct >> (nd - 1 - j)) & 1;
            for (int i = 0; i < nd; i++) { p[i] = pi[s][i]; x[i] = r[p[i]] ^ ((m >> i) & 1); }
            for (int i = 0; i < nd; i++) {
                if (x[i]) m ^= 1;            /* invert the lower bits of X[0] */
                else if (i) {                /* exchange them with those of X[i] */
                    int tp = p[0], b0 = m & 1, bi = (m >> i) & 1;
                    p[0] = p[i];
                    p[i] = tp;
                    m = (m & ~(1 | (1 << i))) | bi | (b0 << i);
                }
            }
            int g = 0, dig = 0;
            for (int i = 0; i < nd; i++) { g ^= x[i]; dig = (dig << 1) | g; }
            int nx = -1;
            for (int q = 0; q < ns && nx < 0; q++) {
                int same = mk[q] == m;
                for (int i = 0; i < nd && same; i++) same = pi[q][i] == p[i];
                if (same) nx = q;
            }
            if (nx < 0) { /* (ns < HS_MAX: there are no more signed permutations) */
                nx = ns++;
                for (int i = 0; i < 3; i++) pi[nx][i] = (int8_t)(i < nd ? p[i] : i);
                mk[nx] = (uint8_t)m;
            }
            T->e[s][oct] = (uint16_t)((nx << 4) | (g << 3) | dig);
        }
}

static inline uint64_t hilbert_key(const fm_hil *T, const uint32_t *X, int nd, int bits) {
    uint64_t key = 0;
    uint32_t s = 0, par = 0, full = (1u << nd) - 1;
    for (int b = bits - 1; b >= 0; b--) {
        uint32_t oct = 0;
        for (int i = 0; i < nd; i++) oct = (oct << 1) | ((X[i] >> b) & 1u);
        uint32_t e = T->e[s][oct];
        key = (key << nd) | ((e & 7u) ^ (full & (0u - par)));
        par ^= (e >> 3) & 1u;
        s = e >> 4;
    }
    return key;
}

/* Skilling's algorithm word by word, as he wrote it: the reference for the self-test */
static uint64_t hilbert_key_ref(uint32_t *X, int nd, int bits) {
    uint32_t M = 1u << (bits - 1), P, Q, t;
    for (Q = M; Q > 1; Q >>= 1) {
        P = Q - 1;
        for (int i = 0; i < nd; i++) {
            if (X[i] & Q) X[0] ^= P;
            else { t = (X[0] ^ X[i]) & P; X[0] ^= t; X[i] ^= t; }
        }
    }
    for (int i = 1; i < nd; i++) X[i] ^= X[i - 1];
    t = 0;
    for (Q = M; Q > 1; Q >>= 1)
        if (X[nd - 1] & Q) t ^= Q - 1;
    for (int i = 0; i < nd; i++) X[i] ^= t;
    uint64_t key = 0;
    for (int b = bits - 1; b >= 0; b--)
        for (int i = 0; i < nd; i++) key = (key << 1) | ((X[i] >> b) & 1u);
    return key;
}

/* number of random points (2-D and 3-D, 1 to 20 bits per axis) whose table-driven key
 * differs from the reference one */
int64_t fm_hilbert_selftest(int64_t trials, uint64_t seed) {
    fm_hil T[2];
    hil_build(&T[0], 2);
    hil_build(&T[1], 3);
    uint64_t s = seed | 1;
    int64_t bad = 0;
    for (int64_t k = 0; k < trials; k++) {
        int nd = 2 + (int)(k & 1), bits = 1 + (int)((k >> 1) % 20);
        uint32_t X[3], Y[3];
        for (int i = 0; i < nd; i++) {
            s ^= s << 13; s ^= s >> 7; s ^= s << 17;
            X[i] = Y[i] = (uint32_t)(s & ((1u << bits) - 1));
        }
        if (hilbert_key(&T[nd - 2], X, nd, bits) != hilbert_key_ref(Y, nd, bits)) bad++;
    }
    return bad;
}

/* order[k] = index of the point stored at position k: a Hilbert order, so that points close
 * in space are close in memory.  seq[j] = position of the j-th point to insert: BRIO
 * rounds (round r holds about half of the points of round r+1), each round in Hilbert
 * order, running along the curve in alternate directions. */
static int brio_order(fm_budget *bud, const double *pts, int nd, int64_t n, uint64_t seed,
                      int32_t *order, int32_t *seq, uint64_t *scratch) {
    if (n == 0) return FM_OK;
    double lo[3] = { INFINITY, INFINITY, INFINITY }, hi[3] = { -INFINITY, -INFINITY, -INFINITY };
    for (int64_t i = 0; i < n; i++)
        for (int k = 0; k < nd; k++) {
            double v = pts[nd * i + k];
            if (v < lo[k]) lo[k] = v;
            if (v > hi[k]) hi[k] = v;
        }
    /* one bit per axis finer than the mean spacing is enough for locality (points sharing
     * a grid cell are closer than the spacing); the key and the point's index (ib bits)
     * are sorted together in one 64-bit word */
    int ib = 1;
    while (ib < 40 && ((int64_t)1 << ib) < n) ib++;
    int bits = 1;
    while (bits < (nd == 3 ? 20 : 30) && ((int64_t)1 << (nd * (bits - 1))) < n) bits++;
    while (nd * bits + ib > 64) bits--;
    double scale[3];
    for (int k = 0; k < nd; k++) {
        double ext = hi[k] - lo[k];
        scale[k] = ext > 0 ? ((double)(1u << bits) - 1.0) / ext : 0.0;
        if (!isfinite(scale[k])) scale[k] = 0.0;
    }
    /* each round holds 1/2 (3-D) or 7/8 (2-D) of the points not in the rounds before it:
     * in 2-D, where a cavity is a few triangles, the larger last round keeps more of
     * them in memory touched just before (12 % faster at 1e6 points; no change in 3-D) */
    const int rb = nd == 2 ? 3 : 1;
    int rounds = 1;
    while (rounds < 15 && ((int64_t)512 << (rb * rounds)) <= n) rounds++;
    /* two arrays of n words: the caller's scratch (memory it is about to use anyway, so
     * that it is touched once), else our own */
    uint64_t *key = scratch, *key2 = scratch ? scratch + n : NULL;
    int st = FM_OK;
    if (!scratch) {
        st = bud_resize(bud, (void **)&key, 0, (size_t)n, sizeof(uint64_t), 0);
        if (!st) st = bud_resize(bud, (void **)&key2, 0, (size_t)n, sizeof(uint64_t), 0);
        if (st) {
            if (key) bud_free(bud, (void **)&key, (size_t)n, sizeof(uint64_t));
            return st;
        }
    }
    fm_hil hil;
    hil_build(&hil, nd);
    for (int64_t i = 0; i < n; i++) {
        uint32_t X[3];
        for (int k = 0; k < nd; k++) {
            double q = (pts[nd * i + k] - lo[k]) * scale[k];
            if (!(q >= 0)) q = 0;
            if (q > (double)((1u << bits) - 1)) q = (double)((1u << bits) - 1);
            X[k] = (uint32_t)q;
        }
        key[i] = (hilbert_key(&hil, X, nd, bits) << ib) | (uint64_t)i;
    }
    /* LSD radix sort of the nd * bits key bits above the index, in digits of at most 12
     * bits (2 passes for 1e6 points), constant digits skipped; ties keep the input order */
    const int ndig = (nd * bits + 11) / 12, RD = (nd * bits + ndig - 1) / ndig, RB = 1 << RD;
    int64_t *cnt = NULL;
    st = bud_resize(bud, (void **)&cnt, 0, (size_t)ndig * RB, sizeof(int64_t), 1);
    if (!st) {
        for (int64_t i = 0; i < n; i++)
            for (int d = 0; d < ndig; d++) cnt[d * RB + ((key[i] >> (ib + RD * d)) & (RB - 1))]++;
        uint64_t *ka = key, *kb = key2;
        for (int d = 0; d < ndig; d++) {
            int64_t *c = cnt + d * RB, sum = 0;
            int trivial = 0;
            for (int v = 0; v < RB; v++)
                if (c[v] == n) trivial = 1;
            if (trivial) continue;
            for (int v = 0; v < RB; v++) { int64_t t = c[v]; c[v] = sum; sum += t; }
            const int sh = ib + RD * d;
            for (int64_t i = 0; i < n; i++) kb[c[(ka[i] >> sh) & (RB - 1)]++] = ka[i];
            uint64_t *tk = ka; ka = kb; kb = tk;
        }
        const uint64_t imask = ((uint64_t)1 << ib) - 1;
        for (int64_t i = 0; i < n; i++) order[i] = (int32_t)(ka[i] & imask);
        bud_free(bud, (void **)&cnt, (size_t)ndig * RB, sizeof(int64_t));
        /* rounds: a point joins round rounds-1-t with probability (1 - 2^-rb) 2^(-rb t) */
        int64_t rc[16] = { 0 }, rs[16];
        uint8_t *rd = (uint8_t *)(ka == key ? key2 : key); /* free again: a byte a point */
        for (int64_t k = 0; k < n; k++) {
            /* trailing zeros of a random word, in groups of rb, at most rounds - 1 */
            uint64_t r = mix64(seed ^ (uint64_t)order[k]) | ((uint64_t)1 << (rb * (rounds - 1)));
#if defined(__GNUC__) || defined(__clang__)
            int tz = __builtin_ctzll(r) / rb;
#else
            int tz = 0;
            while (!(r & 1)) { r >>= 1; tz++; }
            tz /= rb;
#endif
            rd[k] = (uint8_t)(rounds - 1 - tz);
            rc[rd[k]]++;
        }
        int64_t sum = 0, re[16];
        for (int r = 0; r < rounds; r++) { rs[r] = sum; sum += rc[r]; re[r] = sum; }
        for (int64_t k = 0; k < n; k++) {
            /* odd rounds run backwards along the curve (no branch: the rounds are random) */
            int r = rd[k], odd = r & 1;
            int64_t pos = odd ? re[r] - 1 : rs[r];
            re[r] -= odd;
            rs[r] += !odd;
            seq[pos] = (int32_t)k;
        }
    }
    if (!scratch) {
        bud_free(bud, (void **)&key, (size_t)n, sizeof(uint64_t));
        bud_free(bud, (void **)&key2, (size_t)n, sizeof(uint64_t));
    }
    return st;
}

/* ====================================================================================== */
/* 3-D                                                                                    */
/* ====================================================================================== */

/* entry of the small per-insertion hash table that pairs the new faces around an edge;
 * gen stamps mark live entries, so the table is never cleared */
typedef struct { uint64_t key; int32_t val; uint32_t gen; } fm_hent3;

#define LOC_MAX 64

/* a vertex: its coordinates and, while a cavity is re-starred, its local number on the
 * cavity boundary (-1 otherwise), kept beside the coordinates the in-sphere tests have
 * just read; 32 bytes */
typedef struct { double x[3]; int32_t lid, pad_; } fm_vert3;

typedef struct {
    fm_budget bud;
    /* vertices: coordinates of each batch in Hilbert order; vx[-1] is the infinite
     * vertex (no coordinates, a local number only) */
    fm_vert3 *vx;
    int32_t *orig, *dup;
    int64_t nv, vcap;   /* vertices stored */
    int64_t norig;      /* points received (caller indices 0..norig-1) */
    int64_t nins;       /* points inserted or recorded as duplicates */
    int32_t *pend;      /* points received but not inserted yet, in insertion order */
    int64_t npend, pendcap;
    int64_t ndup;
    int started;
    /* cells */
    int32_t *c;
    int64_t nc, ccap, nfinite, nlive;
    int32_t freelist, last;
    uint64_t rng;
    /* per-insertion buffers */
    int32_t *cav, *rej, *newc;
    int64_t cavcap, rejcap, newcap;
    int32_t *nv4;       /* 6 ints a boundary face: the 4 vertices of its new cell, the
                         * outside neighbour, the index of the new point */
    int64_t nv4cap;
    fm_hent3 *ht;
    uint32_t gen;
    int hbits;
    int64_t hcap;
    double *ws;
    double lo[3], hi[3], isb; /* bounding box of the points, static in-sphere bound */
    int consumed;
    /* pairing of the new faces by the local numbers of the boundary vertices: lv[] lists
     * the numbered vertices, etab[LOC_MAX * a + b] is the new face through the directed
     * boundary edge a->b */
    int32_t *etab;
    uint32_t *rk;
    int64_t rkcap;
    int8_t *cavf;       /* face through which each cavity cell was reached (4: the first) */
    int64_t cavfcap;
    int32_t lv[LOC_MAX + 3];
    int nloc;
} fm_del3;


#define P3(h, v) ((h)->vx[(int64_t)(v)].x)

static inline int cell_alloc3(fm_del3 *h, int32_t *out) {
    if (h->freelist >= 0) {
        int32_t t = h->freelist;
        h->freelist = h->c[8 * (int64_t)t + 4];
        *out = t;
        return FM_OK;
    }
    if (h->nc >= ((int64_t)1 << 29)) return FM_ERR_LIMIT;
    if (h->nc >= h->ccap) {
        int64_t ncap = h->ccap < 64 ? 64 : h->ccap + h->ccap / 4;
        int st = bud_resize(&h->bud, (void **)&h->c, (size_t)(8 * h->ccap), (size_t)(8 * ncap), sizeof(int32_t), 0);
        if (st) return st;
        h->ccap = ncap;
    }
    *out = (int32_t)h->nc++;
    return FM_OK;
}

int fm_del3_new(int64_t cap_bytes, void **out) {
    if (!out) return FM_ERR_ARG;
    *out = NULL;
    size_t cap = cap_bytes > 0 ? (size_t)cap_bytes : 0;
    if (cap && cap < sizeof(fm_del3) + FM_INSPHERE_WS * sizeof(double)) return FM_ERR_LIMIT;
    fm_del3 *h = calloc(1, sizeof(fm_del3));
    if (!h) return FM_ERR_NOMEM;
    h->bud.cap = cap;
    h->bud.used = sizeof(fm_del3);
    h->freelist = -1;
    h->last = -1;
    h->rng = 0x2545F4914F6CDD1Dull;
    for (int k = 0; k < 3; k++) { h->lo[k] = INFINITY; h->hi[k] = -INFINITY; }
    h->isb = INFINITY;
    if (bud_resize(&h->bud, (void **)&h->ws, 0, FM_INSPHERE_WS, sizeof(double), 0)) {
        free(h);
        return FM_ERR_NOMEM;
    }
    *out = h;
    return FM_OK;
}

void fm_del3_free(void *hp) {
    fm_del3 *h = hp;
    if (!h) return;
    if (h->vx) free(h->vx - 1);
    free(h->orig); free(h->dup); free(h->c); free(h->pend);
    free(h->cav); free(h->rej); free(h->newc); free(h->nv4); free(h->ht); free(h->ws);
    free(h->etab); free(h->rk); free(h->cavf);
    free(h);
}

void fm_free(void *p) { free(p); }

/* link the cells of a list by matching faces (used for the few initial cells only) */
static void link_brute3(fm_del3 *h, const int32_t *cells, int n) {
    for (int a = 0; a < n; a++)
        for (int i = 0; i < 4; i++) {
            int32_t *ca = h->c + 8 * (int64_t)cells[a];
            for (int b = 0; b < n; b++) {
                if (b == a) continue;
                int32_t *cb = h->c + 8 * (int64_t)cells[b];
                for (int j = 0; j < 4; j++) {
                    int same = 1;
                    for (int k = 0; k < 4 && same; k++) {
                        if (k == i) continue;
                        int found = 0;
                        for (int l = 0; l < 4; l++)
                            if (l != j && cb[l] == ca[k]) found = 1;
                        same = found;
                    }
                    if (same) ca[4 + i] = 4 * cells[b] + j;
                }
            }
        }
}

static inline int is_collinear3(const double *a, const double *b, const double *c) {
    double pa[2], pb[2], pc[2];
    for (int k = 0; k < 3; k++) {
        int i = k, j = (k + 1) % 3;
        pa[0] = a[i]; pa[1] = a[j]; pb[0] = b[i]; pb[1] = b[j]; pc[0] = c[i]; pc[1] = c[j];
        if (fm_orient2d(pa, pb, pc) != 0) return 0;
    }
    return 1;
}

/* find 4 affinely independent points among the pending ones, move them to the front of
 * the pending list, and build the first tetrahedron and its 4 infinite neighbours */
static int try_start3(fm_del3 *h) {
    int64_t n = h->npend, i1 = -1, i2 = -1, i3 = -1;
    int32_t *q = h->pend, t;
    if (n < 4) return FM_OK;
    const double *p0 = P3(h, q[0]);
    for (int64_t i = 1; i < n; i++) {
        const double *r = P3(h, q[i]);
        if (r[0] != p0[0] || r[1] != p0[1] || r[2] != p0[2]) { i1 = i; break; }
    }
    if (i1 < 0) return FM_OK;
    for (int64_t i = i1 + 1; i < n; i++)
        if (!is_collinear3(p0, P3(h, q[i1]), P3(h, q[i]))) { i2 = i; break; }
    if (i2 < 0) return FM_OK;
    for (int64_t i = i2 + 1; i < n; i++)
        if (fm_orient3d(p0, P3(h, q[i1]), P3(h, q[i2]), P3(h, q[i])) != 0) { i3 = i; break; }
    if (i3 < 0) return FM_OK;
    t = q[1]; q[1] = q[i1]; q[i1] = t;
    t = q[2]; q[2] = q[i2]; q[i2] = t;
    t = q[3]; q[3] = q[i3]; q[i3] = t;
    int32_t v[4] = { q[0], q[1], q[2], q[3] };
    if (fm_orient3d(P3(h, v[0]), P3(h, v[1]), P3(h, v[2]), P3(h, v[3])) < 0) {
        int32_t t = v[2]; v[2] = v[3]; v[3] = t;
    }
    int32_t cells[5];
    for (int k = 0; k < 5; k++) {
        int st = cell_alloc3(h, &cells[k]);
        if (st) return st;
    }
    int32_t *c0 = h->c + 8 * (int64_t)cells[0];
    for (int k = 0; k < 4; k++) c0[k] = v[k];
    for (int i = 0; i < 4; i++) {
        int32_t *ci = h->c + 8 * (int64_t)cells[1 + i];
        int32_t f[3], m = 0;
        for (int k = 0; k < 4; k++)
            if (k != i) f[m++] = v[k];
        /* orient the hull face so that the outside (away from v[i]) is positive */
        if (fm_orient3d(P3(h, f[0]), P3(h, f[1]), P3(h, f[2]), P3(h, v[i])) > 0) {
            int32_t t = f[0]; f[0] = f[1]; f[1] = t;
        }
        ci[0] = f[0]; ci[1] = f[1]; ci[2] = f[2]; ci[3] = FM_INF;
    }
    link_brute3(h, cells, 5);
    h->nfinite = 1;
    h->nlive = 5;
    h->last = cells[0];
    h->started = 1;
    h->nins += 4;
    return FM_OK;
}

static inline int cell_infinite3(const fm_del3 *h, int32_t t) { return h->c[8 * (int64_t)t + 3] < 0; }

/* in-circle test of p against triangle a, b, c when p lies in their plane */
static int incircle3d(fm_del3 *h, const double *a, const double *b, const double *c, const double *p) {
    int k0 = fm_common_axis(a, b, c, p);
    if (k0 >= 0) {
        /* the plane is x_k0 = const: the 2-D test in the other two coordinates, for the
         * triangle's orientation there */
        int i = (k0 + 1) % 3, j = (k0 + 2) % 3;
        double a2[2] = { a[i], a[j] }, b2[2] = { b[i], b[j] }, c2[2] = { c[i], c[j] };
        double p2[2] = { p[i], p[j] };
        int o = fm_orient2d(a2, b2, c2);
        return o * fm_incircle(a2, b2, c2, p2);
    }
    double u[3], v[3], nrm[3], L = 0;
    for (int k = 0; k < 3; k++) { u[k] = b[k] - a[k]; v[k] = c[k] - a[k]; }
    nrm[0] = fabs(u[1] * v[2] - u[2] * v[1]);
    nrm[1] = fabs(u[2] * v[0] - u[0] * v[2]);
    nrm[2] = fabs(u[0] * v[1] - u[1] * v[0]);
    for (int k = 0; k < 3; k++) {
        if (fabs(u[k]) > L) L = fabs(u[k]);
        if (fabs(v[k]) > L) L = fabs(v[k]);
    }
    int ax[3] = { 0, 1, 2 };
    for (int i = 0; i < 3; i++)   /* axes by decreasing normal component */
        for (int j = i + 1; j < 3; j++)
            if (nrm[ax[j]] > nrm[ax[i]]) { int t = ax[i]; ax[i] = ax[j]; ax[j] = t; }
    /* any sphere through a, b, c meets their plane in the circumcircle of a, b, c, so p (in
     * that plane) is inside the circle iff it is inside the sphere through a, b, c, q for
     * any q off the plane */
    for (int i = 0; i < 3; i++) {
        int k = ax[i];
        double q[3] = { a[0], a[1], a[2] };
        q[k] = a[k] + (L > 0 ? L : 1.0);
        if (q[k] == a[k]) q[k] = a[k] != 0 ? 2 * a[k] : 1.0;
        int o = fm_orient3d(a, b, c, q);
        if (o == 0) continue;
        int s = o > 0 ? fm_insphere(a, b, c, q, p, h->ws) : fm_insphere(a, c, b, q, p, h->ws);
        return s;
    }
    return 0;
}

/* is cell t in conflict with point p (inserted after all of its vertices)? */
static inline int conflict3(fm_del3 *h, int32_t t, const double *p) {
    const int32_t *cv = h->c + 8 * (int64_t)t;
    if (cv[3] >= 0)
        return fm_insphere_sb(P3(h, cv[0]), P3(h, cv[1]), P3(h, cv[2]), P3(h, cv[3]), p, h->isb, h->ws) > 0;
    const double *a = P3(h, cv[0]), *b = P3(h, cv[1]), *c = P3(h, cv[2]);
    int o = fm_orient3d(a, b, c, p);
    if (o != 0) return o > 0;
    return incircle3d(h, a, b, c, p) > 0;
}

/* orientation of cell t with its vertex i replaced by p */
static inline const double *vptr3(const fm_del3 *h, const int32_t *cv, int k, int i, const double *p) {
    return k == i ? p : P3(h, cv[k]);
}

/* The face of the finite cell (a, b, c, d) across which p lies farthest beyond, in
 * floating point: the one with the most negative orientation of the cell with that vertex
 * replaced by p; -1 when there is none.  The four orientations share the 2x2 minors of
 * the vertices' (x, y) relative to p, and choosing among them needs no branch. */
static inline int walk_face3(const double *a, const double *b, const double *c, const double *d,
                             const double *p) {
    double ax = a[0] - p[0], ay = a[1] - p[1], az = a[2] - p[2];
    double bx = b[0] - p[0], by = b[1] - p[1], bz = b[2] - p[2];
    double cx = c[0] - p[0], cy = c[1] - p[1], cz = c[2] - p[2];
    double dx = d[0] - p[0], dy = d[1] - p[1], dz = d[2] - p[2];
    double ab = ax * by - bx * ay, ac = ax * cy - cx * ay, ad = ax * dy - dx * ay;
    double bc = bx * cy - cx * by, bd = bx * dy - dx * by, cd = cx * dy - dx * cy;
    /* orient(p,b,c,d) = |B C D|, orient(a,p,c,d) = -|A C D|, orient(a,b,p,d) = |A B D|,
     * orient(a,b,c,p) = -|A B C| with A = a - p, ... */
    double o0 = bz * cd - cz * bd + dz * bc;
    double o1 = -(az * cd - cz * ad + dz * ac);
    double o2 = az * bd - bz * ad + dz * ab;
    double o3 = -(az * bc - bz * ac + cz * ab);
    int i01 = o1 < o0, i23 = o3 < o2;
    double m01 = i01 ? o1 : o0, m23 = i23 ? o3 : o2;
    int i = m23 < m01 ? 2 + i23 : i01;
    double m = m23 < m01 ? m23 : m01;
    return m < 0 ? i : -1;
}

static int locate3(fm_del3 *h, const double *p, int32_t *out) {
    int32_t t = h->last;
    int from = -1;
    const fm_vert3 *X = h->vx;
    /* phase 1: floating point, bounded: a visibility walk that crosses the face p is
     * farthest beyond (in a Delaunay triangulation every such walk ends) */
    for (int step = 0; step < WALK_FAST_STEPS; step++) {
        const int32_t *cv = h->c + 8 * (int64_t)t;
        for (int k = 0; k < 4; k++) FM_PREFETCH(h->c + 8 * (int64_t)(cv[4 + k] >> 2));
        int i = walk_face3(X[cv[0]].x, X[cv[1]].x, X[cv[2]].x, X[cv[3]].x, p);
        if (i < 0) break;
        int32_t nt = cv[4 + i] >> 2;
        if (cell_infinite3(h, nt)) break;
        t = nt;
    }
    /* phase 2: exact */
    int64_t limit = 4 * h->nlive + 1000;
    for (int64_t step = 0; step < limit; step++) {
        const int32_t *cv = h->c + 8 * (int64_t)t;
        if (cv[3] < 0) { *out = t; return FM_OK; }
        int r = (int)(rng_next(&h->rng) & 3), moved = 0;
        for (int k = 0; k < 4; k++) {
            int i = (r + k) & 3;
            if (i == from) continue;
            int o = fm_orient3d(vptr3(h, cv, 0, i, p), vptr3(h, cv, 1, i, p),
                                vptr3(h, cv, 2, i, p), vptr3(h, cv, 3, i, p));
            if (o < 0) {
                int32_t e = cv[4 + i];
                t = e >> 2;
                from = e & 3;
                moved = 1;
                break;
            }
        }
        if (!moved) { *out = t; return FM_OK; }
    }
    return FM_ERR_INTERNAL;
}

/* FACE_ORDER[f]: the faces of a cell but f (all four for f = 4) */
static const int8_t FACE_ORDER[5][4] = {
    { 1, 2, 3, 0 }, { 0, 2, 3, 1 }, { 0, 1, 3, 2 }, { 0, 1, 2, 3 }, { 0, 1, 2, 3 } };

/* EDGE_OTHER[i][j]: the two indices of 0..3 other than i and j (i != j) */
static const int8_t EDGE_OTHER[4][4][2] = {
    { { 0, 0 }, { 2, 3 }, { 1, 3 }, { 1, 2 } }, { { 2, 3 }, { 0, 0 }, { 0, 3 }, { 0, 2 } },
    { { 1, 3 }, { 0, 3 }, { 0, 0 }, { 0, 1 } }, { { 1, 2 }, { 0, 2 }, { 0, 1 }, { 0, 0 } } };

static inline uint64_t edge_key(int32_t a, int32_t b) {
    uint32_t x = (uint32_t)a, y = (uint32_t)b;
    if (x > y) { uint32_t t = x; x = y; y = t; }
    return ((uint64_t)x << 32) | y;
}

static int hash_prepare3(fm_del3 *h, int64_t entries) {
    int64_t need = 64;
    int bits = 6;
    while (need < 4 * entries) { need <<= 1; bits++; }
    if (need > h->hcap) {
        int st = bud_resize(&h->bud, (void **)&h->ht, (size_t)h->hcap, (size_t)need, sizeof(fm_hent3), 0);
        if (st) return st;
        memset(h->ht, 0, (size_t)need * sizeof(fm_hent3));
        h->hcap = need;
        h->gen = 0;
    }
    h->hbits = bits;
    if (++h->gen == 0) {
        memset(h->ht, 0, (size_t)h->hcap * sizeof(fm_hent3));
        h->gen = 1;
    }
    return FM_OK;
}

/* FACE_EDGE[j][m] = { i, k, l }: the m-th face i != j of a new cell whose vertex j is the
 * new point, and the directed boundary edge (k, l) = EDGE_DIR[i][j] of that face */
static const int8_t FACE_EDGE[4][3][3] = {
    { { 1, 2, 3 }, { 2, 3, 1 }, { 3, 1, 2 } }, { { 0, 3, 2 }, { 2, 0, 3 }, { 3, 2, 0 } },
    { { 0, 1, 3 }, { 1, 3, 0 }, { 3, 0, 1 } }, { { 0, 2, 1 }, { 1, 0, 2 }, { 2, 1, 0 } } };

/* First half of the pairing of the new faces through the new point, before the structure
 * is touched.  The vertices of the cavity boundary get local numbers 0, 1, ... (nw: 6
 * ints a boundary face b, the 4 vertices of its new cell, the outside neighbour, the index
 * j of the new point; newc[b]: the slot of that new cell), and each face i of the new
 * cell is written, as 4 newc[b] + i, under its directed edge.  The cell across that face
 * holds the same edge the other way round: rk[3 b + m] keeps where to look it up (the
 * reversed edge) and which face it is (low 2 bits).  Returns 0, with nothing numbered,
 * when the boundary has more than LOC_MAX vertices (never below 2 LOC_MAX - 4 faces: a
 * closed triangulated sphere with F faces has F / 2 + 2 vertices).  No data-dependent
 * branch: the cavity boundary of a random point is different every time. */
static int number_local3(fm_del3 *h, const int32_t *nw, const int32_t *newc, int64_t nbnd,
                         uint32_t *rk) {
    fm_vert3 *V = h->vx;
    int32_t *T = h->etab, *lv = h->lv;
    int nl = 0;
    if (nbnd > 2 * LOC_MAX - 4) return 0;
    for (int64_t b = 0; b < nbnd; b++) {
        const int32_t *w = nw + 6 * b;
        /* (j, x0, x1, x2) is an even permutation: face x0 holds the edge x1 -> x2, face x1
         * the edge x2 -> x0, face x2 the edge x0 -> x1 */
        const int8_t *x = FACE_EDGE[w[5]][0];
        const int x0 = x[0], x1 = x[1], x2 = x[2];
        const int32_t s4 = 4 * newc[b];
        uint32_t L[3];
        for (int m = 0; m < 3; m++) {
            int32_t u = w[m == 0 ? x0 : m == 1 ? x1 : x2], cur = V[u].lid;
            int fresh = cur < 0;
            int32_t sel = -(int32_t)fresh; /* all ones for a fresh vertex (no branch) */
            int32_t id = (nl & sel) | (cur & ~sel);
            V[u].lid = id;
            L[m] = (uint32_t)id;
            lv[nl] = u;
            nl += fresh;
        }
        if (nl > LOC_MAX) { /* (not for a sphere: see above) */
            for (int q = 0; q < nl && q < LOC_MAX + 3; q++) V[lv[q]].lid = -1;
            return 0;
        }
        T[LOC_MAX * L[1] + L[2]] = s4 + x0;
        T[LOC_MAX * L[2] + L[0]] = s4 + x1;
        T[LOC_MAX * L[0] + L[1]] = s4 + x2;
        uint32_t *r = rk + 3 * b;
        r[0] = ((LOC_MAX * L[2] + L[1]) << 2) | (uint32_t)x0;
        r[1] = ((LOC_MAX * L[0] + L[2]) << 2) | (uint32_t)x1;
        r[2] = ((LOC_MAX * L[1] + L[0]) << 2) | (uint32_t)x2;
    }
    h->nloc = nl;
    return 1;
}

/* Second half: each face of a new cell reads its neighbour under the reversed edge (every
 * entry read was written by the same insertion, the cavity boundary being closed, so the
 * table is never cleared), then the local numbers are reset. */
static void link_local3(fm_del3 *h, int32_t *C, const int32_t *newc, int64_t nbnd, const uint32_t *rk) {
    fm_vert3 *V = h->vx;
    const int32_t *T = h->etab;
    for (int64_t b = 0; b < nbnd; b++) {
        int32_t *cs = C + 8 * (int64_t)newc[b] + 4;
        const uint32_t *r = rk + 3 * b;
        cs[r[0] & 3] = T[r[0] >> 2];
        cs[r[1] & 3] = T[r[1] >> 2];
        cs[r[2] & 3] = T[r[2] >> 2];
    }
    for (int q = 0; q < h->nloc; q++) V[h->lv[q]].lid = -1;
}

/* make room for `need` entries in a per-insertion buffer; on failure jump to fail */
#define ROOM(arr, capv, need, loc)                                                         \
    do {                                                                                   \
        if ((int64_t)(need) > h->capv) {                                                   \
            int64_t nc_ = h->capv < 64 ? 64 : 2 * h->capv;                                 \
            while (nc_ < (int64_t)(need)) nc_ *= 2;                                        \
            st = bud_resize(&h->bud, (void **)&h->arr, (size_t)h->capv, (size_t)nc_, sizeof(*h->arr), 0); \
            if (st) goto fail;                                                             \
            h->capv = nc_;                                                                 \
            loc = h->arr;                                                                  \
        }                                                                                  \
    } while (0)

/* marks of the cells met by the cavity search, in the sign bits of two neighbour
 * references (free: a reference 4 * cell + face is below 2^31): in the cavity, rejected */
#define MARK_IN(C, t) ((C)[8 * (int64_t)(t) + 4])
#define MARK_OUT(C, t) ((C)[8 * (int64_t)(t) + 5])
#define REF_BITS INT32_MAX

/* insert vertex v; 1 = inserted, 0 = duplicate; negative = -status */
static int insert_one3(fm_del3 *h, int32_t v) {
    const fm_vert3 *X = h->vx;
    const double *p = X[v].x;
    int32_t t0;
    int st = locate3(h, p, &t0);
    if (st) return -st;
    int32_t *C = h->c;
    const int32_t *cv = C + 8 * (int64_t)t0;
    if (cv[3] >= 0)
        for (int k = 0; k < 4; k++) {
            const double *q = X[cv[k]].x;
            if (q[0] == p[0] && q[1] == p[1] && q[2] == p[2]) {
                h->dup[v] = cv[k];
                return 0;
            }
        }
    /* grow the cavity: breadth-first over the cells in conflict */
    int32_t *cav = h->cav, *rej = h->rej, *nw = h->nv4;
    int8_t *cavf = h->cavf;
    int64_t ncav = 0, nrej = 0, nbnd = 0;
    const double isb = h->isb;
    ROOM(cav, cavcap, 1, cav);
    ROOM(cavf, cavfcap, 1, cavf);
    cav[ncav] = t0;
    cavf[ncav++] = 4;
    MARK_IN(C, t0) |= INT32_MIN;
    /* Which neighbour joins the cavity is a coin toss for the branch predictor, so the
     * search decides without branches: the in-sphere determinant is evaluated for each
     * neighbour looked at, even one already in the cavity or rejected (whose answer is then
     * unused), and the cavity, rejected and boundary lists are written at their ends and
     * advanced by 0 or 1.  Only the rare inconclusive filter and the infinite cells take
     * a branch. */
    for (int64_t q = 0; q < ncav; q++) {
        int32_t t = cav[q];
        const int32_t *ct = C + 8 * (int64_t)t;
        ROOM(cav, cavcap, ncav + 4, cav);
        ROOM(cavf, cavfcap, ncav + 4, cavf);
        ROOM(rej, rejcap, nrej + 4, rej);
        ROOM(nv4, nv4cap, 6 * (nbnd + 4), nw);
        /* the faces of t but the one it was reached through (its neighbour there is in
         * the cavity: no need to look); all four for the first cell */
        const int8_t *fo = FACE_ORDER[cavf[q]];
        const int nm = q == 0 ? 4 : 3;
        for (int m = 0; m < nm; m++) {
            const int j = fo[m];
            int32_t e = ct[4 + j] & REF_BITS, n = e >> 2;
            int32_t *cn = C + 8 * (int64_t)n;
            const int incav = cn[4] < 0, seen = incav | (cn[5] < 0);
            const double *q0 = X[cn[0]].x, *q1 = X[cn[1]].x;
            const double *q2 = X[cn[2]].x, *q3 = X[cn[3]].x;
            double det = fm_insphere_fast(q0, q1, q2, q3, p);
            int in = det > isb;
            if (!(in | (-det > isb)) | (cn[3] < 0)) { /* rare: exact, or an infinite cell */
                if (seen) in = 0;
                else if (cn[3] >= 0) in = fm_insphere_sb(q0, q1, q2, q3, p, INFINITY, h->ws) > 0;
                else in = conflict3(h, n, p);
            }
            const int add = in & !seen, out = !in & !seen;
            /* joins the cavity */
            cav[ncav] = n;
            cavf[ncav] = (int8_t)(e & 3);
            ncav += add;
            cn[4] |= (int32_t)((uint32_t)add << 31);
            for (int k = 0; k < 4; k++) FM_PREFETCH(C + 8 * (int64_t)((cn[4 + k] & REF_BITS) >> 2));
            /* rejected now */
            rej[nrej] = n;
            nrej += out;
            cn[5] |= (int32_t)((uint32_t)out << 31);
            /* boundary face j of t (the neighbour is not in the cavity): its new cell is t
             * with vertex j replaced by v; 6 ints: the 4 vertices, the outside neighbour, j */
            int32_t *w = nw + 6 * nbnd;
            w[0] = ct[0]; w[1] = ct[1]; w[2] = ct[2]; w[3] = ct[3];
            w[j] = v;
            w[4] = e;
            w[5] = j;
            nbnd += !incav & !add;
        }
    }
    for (int64_t q = 0; q < nrej; q++) MARK_OUT(C, rej[q]) &= REF_BITS;
    nrej = 0;
    int32_t *newc = h->newc;
    ROOM(newc, newcap, nbnd, newc);
    /* reserve the extra cells before touching the structure, so that a failure leaves it
     * unchanged (the cavity cells themselves are recycled) */
    int64_t extra = nbnd - ncav;
    if (extra > 0 && h->nc + extra > ((int64_t)1 << 29)) { /* references 4 cell + face < 2^31 */
        st = FM_ERR_LIMIT;
        goto fail;
    }
    if (extra > 0 && h->nc + extra > h->ccap) {
        int64_t ncap = h->ccap + h->ccap / 4;
        if (ncap < h->nc + extra + 64) ncap = h->nc + extra + 64;
        st = bud_resize(&h->bud, (void **)&h->c, (size_t)(8 * h->ccap), (size_t)(8 * ncap), sizeof(int32_t), 0);
        C = h->c;
        if (st) goto fail;
        h->ccap = ncap;
    }
    /* slots of the new cells: the cavity cells first, then the free list, then new ones */
    int64_t nfin = h->nfinite, nc = h->nc;
    int32_t fl = h->freelist, last = h->last;
    for (int64_t b = 0; b < nbnd; b++) {
        int32_t s;
        if (b < ncav) s = cav[b];
        else if (fl >= 0) { s = fl; fl = C[8 * (int64_t)s + 4]; }
        else s = (int32_t)nc++;
        newc[b] = s;
    }
    /* number the boundary vertices for the face pairing (the hash table serves the rare
     * cavities with more than LOC_MAX of them) */
    uint32_t *rk = h->rk;
    ROOM(rk, rkcap, 3 * nbnd, rk);
    int local = number_local3(h, nw, newc, nbnd, rk);
    if (!local) {
        st = hash_prepare3(h, 3 * nbnd);
        if (st) goto fail;
    }
    /* from here on the structure changes, and nothing can fail */
    for (int64_t q = 0; q < ncav; q++) {
        int32_t t = cav[q];   /* (its marks go: all 4 references are rewritten below) */
        if (C[8 * (int64_t)t + 3] >= 0) nfin--;
    }
    for (int64_t b = 0; b < nbnd; b++) {
        int32_t s = newc[b];
        int32_t *cs = C + 8 * (int64_t)s;
        const int32_t *w = nw + 6 * b;
        cs[0] = w[0]; cs[1] = w[1]; cs[2] = w[2]; cs[3] = w[3];
        if (w[3] >= 0) { nfin++; last = s; }
    }
    for (int64_t q = nbnd; q < ncav; q++) { /* (never: a cavity has more faces than cells) */
        int32_t t = cav[q];
        C[8 * (int64_t)t] = FM_FREE;
        C[8 * (int64_t)t + 4] = fl;
        fl = t;
    }
    h->nfinite = nfin;
    h->nc = nc;
    h->freelist = fl;
    h->last = last;
    h->nlive += nbnd - ncav;
    /* neighbours: the outside one across the old face, the new ones across the faces
     * through v, paired by their edge on the cavity boundary */
    for (int64_t b = 0; b < nbnd; b++) {
        int32_t s = newc[b], e = nw[6 * b + 4], j = nw[6 * b + 5];
        C[8 * (int64_t)s + 4 + j] = e;
        C[8 * (int64_t)(e >> 2) + 4 + (e & 3)] = 4 * s + j;
    }
    if (local) {
        link_local3(h, C, newc, nbnd, rk);
        return 1;
    }
    const int shift = 64 - h->hbits;
    const uint64_t mask = ((uint64_t)1 << h->hbits) - 1;
    fm_hent3 *ht = h->ht;
    const uint32_t gen = h->gen;
    for (int64_t b = 0; b < nbnd; b++) {
        int32_t s = newc[b], j = nw[6 * b + 5];
        int32_t *cs = C + 8 * (int64_t)s;
        for (int i = 0; i < 4; i++) {
            if (i == j) continue;
            /* face i holds v and the edge of the two vertices other than i and j */
            uint64_t key = edge_key(cs[EDGE_OTHER[i][j][0]], cs[EDGE_OTHER[i][j][1]]);
            uint64_t slot = (key * 0x9E3779B97F4A7C15ull) >> shift;
            for (;;) {
                fm_hent3 *en = ht + slot;
                if (en->gen != gen) {
                    en->gen = gen;
                    en->key = key;
                    en->val = 4 * s + i;
                    break;
                }
                if (en->key == key) {
                    int32_t o = en->val;
                    cs[4 + i] = o;
                    C[8 * (int64_t)(o >> 2) + 4 + (o & 3)] = 4 * s + i;
                    en->key = ~0ull; /* consumed; keeps the probe chain intact */
                    break;
                }
                slot = (slot + 1) & mask;
            }
        }
    }
    return 1;
fail:
    /* nothing was changed yet but the marks */
    for (int64_t q = 0; q < ncav; q++) MARK_IN(h->c, h->cav[q]) &= REF_BITS;
    for (int64_t q = 0; q < nrej; q++) MARK_OUT(h->c, h->rej[q]) &= REF_BITS;
    return -st;
}

/* append n points (caller indices continue from the points received so far) and insert
 * them in BRIO-Hilbert order */
int fm_del3_insert(void *hp, const double *pts, int64_t n) {
    fm_del3 *h = hp;
    if (!h || (n && !pts) || n < 0 || h->consumed) return FM_ERR_ARG;
    for (int64_t i = 0; i < 3 * n; i++)
        if (!isfinite(pts[i])) return FM_ERR_ARG;
    if (h->norig + n > INT32_MAX - 8) return FM_ERR_LIMIT;
    if (n == 0) return FM_OK;
    int64_t nv0 = h->nv;
    if (h->nv + n > h->vcap) {
        int64_t ncap = h->nv + n;
        if (h->vcap && ncap < h->vcap + h->vcap / 2) ncap = h->vcap + h->vcap / 2;
        void *base = h->vx ? (void *)(h->vx - 1) : NULL;
        int st = bud_resize(&h->bud, &base, (size_t)(h->vx ? h->vcap + 1 : 0), (size_t)(ncap + 1), sizeof(fm_vert3), 0);
        if (st) return st;
        if (!h->vx) { /* the infinite vertex: a local number, and coordinates the branch-free
                       * cavity search may read (and then ignores) */
            fm_vert3 *inf = (fm_vert3 *)base;
            inf->x[0] = inf->x[1] = inf->x[2] = 0.0;
            inf->lid = -1;
            inf->pad_ = 0;
        }
        h->vx = (fm_vert3 *)base + 1;
        st = bud_resize(&h->bud, (void **)&h->orig, (size_t)h->vcap, (size_t)ncap, sizeof(int32_t), 0);
        if (!st) st = bud_resize(&h->bud, (void **)&h->dup, (size_t)h->vcap, (size_t)ncap, sizeof(int32_t), 0);
        if (st) return st;
        h->vcap = ncap;
    }
    if (!h->etab) {
        int st = bud_resize(&h->bud, (void **)&h->etab, 0, LOC_MAX * LOC_MAX, sizeof(int32_t), 0);
        if (st) return st;
    }
    int64_t np0 = h->npend;
    if (np0 + n > h->pendcap) {
        int st = bud_resize(&h->bud, (void **)&h->pend, (size_t)h->pendcap, (size_t)(np0 + n), sizeof(int32_t), 0);
        if (st) return st;
        h->pendcap = np0 + n;
    }
    /* cells: reserve about 7 a point up front (untouched memory costs nothing); the BRIO
     * order sorts its keys in the part not used yet (16 bytes a point of 224) */
    if (h->ccap < 7 * (h->nv + n) + 64) {
        int64_t ncap = 7 * (h->nv + n) + 64;
        int st = bud_resize(&h->bud, (void **)&h->c, (size_t)(8 * h->ccap), (size_t)(8 * ncap), sizeof(int32_t), 0);
        if (st) return st;
        h->ccap = ncap;
    }
    uint64_t *scratch = (h->ccap - h->nc) * 32 >= 16 * n ? (uint64_t *)(void *)(h->c + 8 * h->nc) : NULL;
    /* storage in Hilbert order (orig used as scratch), insertion in BRIO order */
    int st = brio_order(&h->bud, pts, 3, n, (uint64_t)h->norig * 0x9E3779B97F4A7C15ull + 12345u,
                        h->orig + nv0, h->pend + np0, scratch);
    if (st) return st;
    for (int64_t k = 0; k < n; k++) {
        int64_t i = h->orig[nv0 + k];
        if (k + 16 < n) FM_PREFETCH(pts + 3 * (int64_t)h->orig[nv0 + k + 16]);
        memcpy(h->vx[nv0 + k].x, pts + 3 * i, 3 * sizeof(double));
        h->vx[nv0 + k].lid = -1;
        h->orig[nv0 + k] = (int32_t)(h->norig + i);
        h->dup[nv0 + k] = -1;
    }
    for (int64_t j = 0; j < n; j++) h->pend[np0 + j] += (int32_t)nv0;
    h->npend = np0 + n;
    for (int64_t i = nv0; i < nv0 + n; i++)
        for (int k = 0; k < 3; k++) {
            double x = h->vx[i].x[k];
            if (x < h->lo[k]) h->lo[k] = x;
            if (x > h->hi[k]) h->hi[k] = x;
        }
    h->isb = fm_insphere_static_bound(h->hi[0] - h->lo[0], h->hi[1] - h->lo[1], h->hi[2] - h->lo[2]);
    if (!isfinite(h->isb)) h->isb = INFINITY;
    h->nv += n;
    h->norig += n;
    int64_t j0 = 0;
    if (!h->started) {
        st = try_start3(h);
        if (st || !h->started) return st;
        j0 = 4;
    }
    for (; j0 < h->npend; j0++) {
        int res = insert_one3(h, h->pend[j0]);
        if (res < 0) { st = -res; goto keep_pending; }
        if (res == 0) h->ndup++;
        h->nins++;
    }
    bud_free(&h->bud, (void **)&h->pend, (size_t)h->pendcap, sizeof(int32_t));
    h->npend = h->pendcap = 0;
    return FM_OK;
keep_pending:
    /* the points not inserted stay pending; the next insert() inserts them first */
    memmove(h->pend, h->pend + j0, (size_t)(h->npend - j0) * sizeof(int32_t));
    h->npend -= j0;
    return st;
}

/* counts: [points received, vertices inserted, duplicates, finite cells, live cells] */
int fm_del3_counts(void *hp, int64_t *out) {
    fm_del3 *h = hp;
    if (!h || !out) return FM_ERR_ARG;
    out[0] = h->norig;
    out[1] = h->started ? h->nins - h->ndup : 0;
    out[2] = h->ndup;
    out[3] = h->consumed ? 0 : h->nfinite;
    out[4] = h->consumed ? 0 : h->nlive;
    return FM_OK;
}

/* finite tetrahedra (caller indices), m rows of 4; nbrs (optional): neighbour row or -1 */
int fm_del3_cells(void *hp, int32_t *out, int32_t *nbrs, int64_t m) {
    fm_del3 *h = hp;
    if (!h || !out || h->consumed || m != h->nfinite) return FM_ERR_ARG;
    int32_t *num = NULL;
    if (nbrs) {
        int st = bud_resize(&h->bud, (void **)&num, 0, (size_t)(h->nc ? h->nc : 1), sizeof(int32_t), 0);
        if (st) return st;
    }
    int64_t k = 0;
    for (int64_t t = 0; t < h->nc; t++) {
        const int32_t *ct = h->c + 8 * t;
        if (ct[0] == FM_FREE || ct[3] < 0) { if (num) num[t] = -1; continue; }
        if (num) num[t] = (int32_t)k;
        for (int i = 0; i < 4; i++) out[4 * k + i] = h->orig[ct[i]];
        k++;
    }
    if (nbrs) {
        k = 0;
        for (int64_t t = 0; t < h->nc; t++) {
            const int32_t *ct = h->c + 8 * t;
            if (ct[0] == FM_FREE || ct[3] < 0) continue;
            for (int i = 0; i < 4; i++) nbrs[4 * k + i] = num[ct[4 + i] >> 2];
            k++;
        }
        bud_free(&h->bud, (void **)&num, (size_t)(h->nc ? h->nc : 1), sizeof(int32_t));
    }
    return FM_OK;
}

/* compact the finite tetrahedra in place (caller indices) and hand the buffer over; the
 * caller frees it with fm_free().  The object cannot be used afterwards except to free. */
int fm_del3_take(void *hp, int32_t **out, int64_t *m) {
    fm_del3 *h = hp;
    if (!h || !out || !m || h->consumed) return FM_ERR_ARG;
    int64_t k = 0;
    for (int64_t t = 0; t < h->nc; t++) {
        const int32_t *ct = h->c + 8 * t;
        if (ct[0] == FM_FREE || ct[3] < 0) continue;
        int32_t a = h->orig[ct[0]], b = h->orig[ct[1]], c = h->orig[ct[2]], d = h->orig[ct[3]];
        int32_t *o = h->c + 4 * k;
        o[0] = a; o[1] = b; o[2] = c; o[3] = d;
        k++;
    }
    h->consumed = 1;
    if (k == 0) {
        free(h->c);
        h->c = NULL;
        *out = NULL;
        *m = 0;
        return FM_OK;
    }
    int32_t *q = realloc(h->c, (size_t)(4 * k) * sizeof(int32_t));
    *out = q ? q : h->c;
    h->c = NULL;
    *m = k;
    return FM_OK;
}

/* dup[i] for caller index i: -1 if kept, else the caller index of the point it equals */
int fm_del3_duplicates(void *hp, int32_t *out, int64_t n) {
    fm_del3 *h = hp;
    if (!h || (!out && n) || n != h->norig) return FM_ERR_ARG;
    for (int64_t r = 0; r < h->nv; r++) {
        int32_t d = h->dup[r];
        out[h->orig[r]] = d < 0 ? -1 : h->orig[d];
    }
    return FM_OK;
}

/* Debug check of combinatorics and geometry, all exact: neighbour symmetry and shared
 * faces, positive orientation, local Delaunay property of every interior face (which
 * implies the global one), convexity of the hull.  out: [bad links, bad orientation,
 * non-Delaunay faces, non-convex hull edges]. */
int fm_del3_check(void *hp, int64_t *out) {
    fm_del3 *h = hp;
    if (!h || !out || h->consumed) return FM_ERR_ARG;
    int64_t bad[4] = { 0, 0, 0, 0 };
    for (int64_t t = 0; t < h->nc; t++) {
        const int32_t *ct = h->c + 8 * t;
        if (ct[0] == FM_FREE) continue;
        for (int k = 0; k < 3; k++)
            if (ct[k] < 0) bad[0]++;
        if (ct[3] >= 0 && fm_orient3d(P3(h, ct[0]), P3(h, ct[1]), P3(h, ct[2]), P3(h, ct[3])) <= 0)
            bad[1]++;
        for (int i = 0; i < 4; i++) {
            int32_t e = ct[4 + i], n = e >> 2, j = e & 3;
            if (n < 0 || n >= h->nc || h->c[8 * (int64_t)n] == FM_FREE) { bad[0]++; continue; }
            const int32_t *cn = h->c + 8 * (int64_t)n;
            if (cn[4 + j] != 4 * t + i) { bad[0]++; continue; }
            int shared = 0;
            for (int k = 0; k < 4; k++)
                for (int l = 0; l < 4; l++)
                    if (k != i && l != j && ct[k] == cn[l]) shared++;
            if (shared != 3) { bad[0]++; continue; }
            int32_t w = cn[j];
            if (ct[3] >= 0 && w >= 0) {
                if (fm_insphere(P3(h, ct[0]), P3(h, ct[1]), P3(h, ct[2]), P3(h, ct[3]), P3(h, w), h->ws) > 0)
                    bad[2]++;
            } else if (ct[3] < 0 && w >= 0 && i == 3) {
                if (fm_orient3d(P3(h, ct[0]), P3(h, ct[1]), P3(h, ct[2]), P3(h, w)) >= 0) bad[3]++;
            } else if (ct[3] < 0 && w >= 0) {
                /* two hull faces sharing an edge: the far vertex may not be beyond */
                int o = fm_orient3d(P3(h, ct[0]), P3(h, ct[1]), P3(h, ct[2]), P3(h, w));
                if (o > 0) bad[3]++;
                else if (o == 0 && incircle3d(h, P3(h, ct[0]), P3(h, ct[1]), P3(h, ct[2]), P3(h, w)) > 0)
                    bad[2]++;
            }
        }
    }
    memcpy(out, bad, sizeof(bad));
    return FM_OK;
}

/* bytes allocated now (which = 0) or at the peak (which = 1), capacities counted */
int64_t fm_del3_bytes(void *hp, int which) {
    fm_del3 *h = hp;
    return h ? (int64_t)(which ? h->bud.peak : h->bud.used) : 0;
}

/* ====================================================================================== */
/* 2-D                                                                                    */
/* ====================================================================================== */

/* A triangle is 6 int32 -- 3 vertices (counter-clockwise), 3 neighbour references
 * 4*triangle+edge (edge i opposite vertex i), whose free sign bits hold the marks of the
 * cavity search; the infinite vertex is always stored last, and has a coordinate slot
 * (xy[-2], xy[-1], zeros) that the branch-free cavity search may read. */
typedef struct {
    fm_budget bud;
    double *xy;
    int32_t *orig, *dup;
    int64_t nv, vcap, norig, nins, ndup;
    int32_t *pend;
    int64_t npend, pendcap;
    int started;
    int32_t *c;
    int64_t nc, ccap, nfinite, nlive;
    int32_t freelist, last;
    uint64_t rng;
    int32_t *cav, *rej, *nw3, *newc;
    int32_t *vs;        /* per vertex (vs[-1]: the infinite one), scratch of the linking */
    int8_t *cavf;
    int64_t cavcap, rejcap, nw3cap, newcap, cavfcap;
    double lo[2], hi[2], icb; /* bounding box of the points, static in-circle bound */
    int consumed;
} fm_del2;

#define P2(h, v) ((h)->xy + 2 * (int64_t)(v))

static inline int cell_alloc2(fm_del2 *h, int32_t *out) {
    if (h->freelist >= 0) {
        int32_t t = h->freelist;
        h->freelist = h->c[6 * (int64_t)t + 3];
        *out = t;
        return FM_OK;
    }
    if (h->nc >= ((int64_t)1 << 29)) return FM_ERR_LIMIT;
    if (h->nc >= h->ccap) {
        int64_t ncap = h->ccap < 64 ? 64 : h->ccap + h->ccap / 4;
        int st = bud_resize(&h->bud, (void **)&h->c, (size_t)(6 * h->ccap), (size_t)(6 * ncap), sizeof(int32_t), 0);
        if (st) return st;
        h->ccap = ncap;
    }
    *out = (int32_t)h->nc++;
    return FM_OK;
}

int fm_del2_new(int64_t cap_bytes, void **out) {
    if (!out) return FM_ERR_ARG;
    *out = NULL;
    fm_del2 *h = calloc(1, sizeof(fm_del2));
    if (!h) return FM_ERR_NOMEM;
    h->bud.cap = cap_bytes > 0 ? (size_t)cap_bytes : 0;
    h->bud.used = sizeof(fm_del2);
    h->freelist = -1;
    h->last = -1;
    h->rng = 0x2545F4914F6CDD1Dull;
    for (int k = 0; k < 2; k++) { h->lo[k] = INFINITY; h->hi[k] = -INFINITY; }
    h->icb = INFINITY;
    *out = h;
    return FM_OK;
}

void fm_del2_free(void *hp) {
    fm_del2 *h = hp;
    if (!h) return;
    if (h->xy) free(h->xy - 2);
    free(h->orig); free(h->dup); free(h->c); free(h->pend);
    free(h->cav); free(h->rej); free(h->nw3); free(h->newc); free(h->cavf);
    if (h->vs) free(h->vs - 1);
    free(h);
}

static int try_start2(fm_del2 *h) {
    int64_t n = h->npend, i1 = -1, i2 = -1;
    int32_t *q = h->pend, t;
    if (n < 3) return FM_OK;
    const double *p0 = P2(h, q[0]);
    for (int64_t i = 1; i < n; i++) {
        const double *r = P2(h, q[i]);
        if (r[0] != p0[0] || r[1] != p0[1]) { i1 = i; break; }
    }
    if (i1 < 0) return FM_OK;
    for (int64_t i = i1 + 1; i < n; i++)
        if (fm_orient2d(p0, P2(h, q[i1]), P2(h, q[i])) != 0) { i2 = i; break; }
    if (i2 < 0) return FM_OK;
    t = q[1]; q[1] = q[i1]; q[i1] = t;
    t = q[2]; q[2] = q[i2]; q[i2] = t;
    int32_t v[3] = { q[0], q[1], q[2] };
    if (fm_orient2d(P2(h, v[0]), P2(h, v[1]), P2(h, v[2])) < 0) { int32_t t = v[1]; v[1] = v[2]; v[2] = t; }
    int32_t cells[4];
    for (int k = 0; k < 4; k++) {
        int st = cell_alloc2(h, &cells[k]);
        if (st) return st;
    }
    int32_t *c0 = h->c + 6 * (int64_t)cells[0];
    for (int k = 0; k < 3; k++) c0[k] = v[k];
    for (int i = 0; i < 3; i++) {
        /* edge i of the first triangle, reversed, with the infinite vertex: (v[i+2], v[i+1], inf) */
        int32_t *ci = h->c + 6 * (int64_t)cells[1 + i];
        ci[0] = v[(i + 2) % 3]; ci[1] = v[(i + 1) % 3]; ci[2] = FM_INF;
        c0[3 + i] = 4 * cells[1 + i] + 2;
        ci[5] = 4 * cells[0] + i;
    }
    /* infinite triangle i = (v[i+2], v[i+1], inf); its edge 0 (v[i+1], inf) is shared with
     * infinite triangle i+2 ... found by matching */
    for (int a = 1; a < 4; a++)
        for (int e = 0; e < 2; e++) {
            int32_t *ca = h->c + 6 * (int64_t)cells[a];
            int32_t keep = ca[1 - e]; /* the finite vertex of edge e (edge e opposite vertex e) */
            for (int b = 1; b < 4; b++) {
                if (b == a) continue;
                int32_t *cb = h->c + 6 * (int64_t)cells[b];
                for (int f = 0; f < 2; f++)
                    if (cb[1 - f] == keep) ca[3 + e] = 4 * cells[b] + f;
            }
        }
    h->nfinite = 1;
    h->nlive = 4;
    h->last = cells[0];
    h->started = 1;
    h->nins += 3;
    return FM_OK;
}

static inline int strictly_between(const double *a, const double *b, const double *p) {
    int k = a[0] != b[0] ? 0 : 1;
    return (a[k] < p[k] && p[k] < b[k]) || (b[k] < p[k] && p[k] < a[k]);
}

static inline int conflict2(fm_del2 *h, int32_t t, const double *p) {
    const int32_t *cv = h->c + 6 * (int64_t)t;
    if (cv[2] >= 0) return fm_incircle_sb(P2(h, cv[0]), P2(h, cv[1]), P2(h, cv[2]), p, h->icb) > 0;
    const double *a = P2(h, cv[0]), *b = P2(h, cv[1]);
    int o = fm_orient2d(a, b, p);
    if (o != 0) return o > 0;
    return strictly_between(a, b, p);
}

static inline const double *vptr2(const fm_del2 *h, const int32_t *cv, int k, int i, const double *p) {
    return k == i ? p : P2(h, cv[k]);
}

/* the edge of the finite triangle (a, b, c) across which p lies farthest beyond, in
 * floating point (most negative orientation with that vertex replaced by p); -1 if none */
static inline int walk_edge2(const double *a, const double *b, const double *c, const double *p) {
    double ax = a[0] - p[0], ay = a[1] - p[1], bx = b[0] - p[0], by = b[1] - p[1];
    double cx = c[0] - p[0], cy = c[1] - p[1];
    double o0 = bx * cy - by * cx, o1 = cx * ay - cy * ax, o2 = ax * by - ay * bx;
    int i = o1 < o0;
    double m = i ? o1 : o0;
    i = o2 < m ? 2 : i;
    m = o2 < m ? o2 : m;
    return m < 0 ? i : -1;
}

static int locate2(fm_del2 *h, const double *p, int32_t *out) {
    int32_t t = h->last;
    int from = -1;
    const int32_t *C = h->c;
    for (int step = 0; step < WALK_FAST_STEPS; step++) {
        const int32_t *cv = C + 6 * (int64_t)t;
        for (int k = 0; k < 3; k++) FM_PREFETCH(C + 6 * (int64_t)(cv[3 + k] >> 2));
        int i = walk_edge2(P2(h, cv[0]), P2(h, cv[1]), P2(h, cv[2]), p);
        if (i < 0) break;
        int32_t nt = cv[3 + i] >> 2;
        if (C[6 * (int64_t)nt + 2] < 0) break;
        t = nt;
    }
    from = -1;
    int64_t limit = 4 * h->nlive + 1000;
    for (int64_t step = 0; step < limit; step++) {
        const int32_t *cv = h->c + 6 * (int64_t)t;
        if (cv[2] < 0) { *out = t; return FM_OK; }
        int r = (int)(rng_next(&h->rng) % 3), moved = 0;
        for (int k = 0; k < 3; k++) {
            int i = r + k >= 3 ? r + k - 3 : r + k;
            if (i == from) continue;
            int o = fm_orient2d(vptr2(h, cv, 0, i, p), vptr2(h, cv, 1, i, p), vptr2(h, cv, 2, i, p));
            if (o < 0) {
                int32_t e = cv[3 + i];
                t = e >> 2;
                from = e & 3;
                moved = 1;
                break;
            }
        }
        if (!moved) { *out = t; return FM_OK; }
    }
    return FM_ERR_INTERNAL;
}

/* FACE_ORDER2[f]: the edges of a triangle but f (all three for f = 3) */
static const int8_t FACE_ORDER2[4][3] = { { 1, 2, 0 }, { 0, 2, 1 }, { 0, 1, 2 }, { 0, 1, 2 } };

/* insert vertex v; 1 = inserted, 0 = duplicate; negative = -status.  As in 3-D: the
 * cavity search decides without data-dependent branches, marks live in the sign bits of
 * the neighbour references, and a failure changes nothing but the marks (undone). */
static int insert_one2(fm_del2 *h, int32_t v) {
    const double *X = h->xy, *p = X + 2 * (int64_t)v;
    int32_t t0;
    int st = locate2(h, p, &t0);
    if (st) return -st;
    int32_t *C = h->c;
    const int32_t *cv = C + 6 * (int64_t)t0;
    if (cv[2] >= 0)
        for (int k = 0; k < 3; k++) {
            const double *q = X + 2 * (int64_t)cv[k];
            if (q[0] == p[0] && q[1] == p[1]) { h->dup[v] = cv[k]; return 0; }
        }
    int32_t *cav = h->cav, *rej = h->rej, *nw = h->nw3;
    int8_t *cavf = h->cavf;
    int64_t ncav = 0, nrej = 0, nbnd = 0;
    const double icb = h->icb;
    ROOM(cav, cavcap, 1, cav);
    ROOM(cavf, cavfcap, 1, cavf);
    cav[ncav] = t0;
    cavf[ncav++] = 3;
    C[6 * (int64_t)t0 + 3] |= INT32_MIN;
    for (int64_t q = 0; q < ncav; q++) {
        int32_t t = cav[q];
        const int32_t *ct = C + 6 * (int64_t)t;
        ROOM(cav, cavcap, ncav + 3, cav);
        ROOM(cavf, cavfcap, ncav + 3, cavf);
        ROOM(rej, rejcap, nrej + 3, rej);
        ROOM(nw3, nw3cap, 5 * (nbnd + 3), nw);
        const int8_t *fo = FACE_ORDER2[cavf[q]];
        const int nm = q == 0 ? 3 : 2;
        for (int m = 0; m < nm; m++) {
            const int j = fo[m];
            int32_t e = ct[3 + j] & REF_BITS, n = e >> 2;
            int32_t *cn = C + 6 * (int64_t)n;
            const int incav = cn[3] < 0, seen = incav | (cn[4] < 0);
            const double *q0 = X + 2 * (int64_t)cn[0], *q1 = X + 2 * (int64_t)cn[1];
            const double *q2 = X + 2 * (int64_t)cn[2];
            double det = fm_incircle_fast(q0, q1, q2, p);
            int in = det > icb;
            if (!(in | (-det > icb)) | (cn[2] < 0)) { /* rare: exact, or an infinite cell */
                if (seen) in = 0;
                else if (cn[2] >= 0) in = fm_incircle_sb(q0, q1, q2, p, INFINITY) > 0;
                else in = conflict2(h, n, p);
            }
            const int add = in & !seen, out = !in & !seen;
            cav[ncav] = n;
            cavf[ncav] = (int8_t)(e & 3);
            ncav += add;
            cn[3] |= (int32_t)((uint32_t)add << 31);
            for (int k = 0; k < 3; k++) FM_PREFETCH(C + 6 * (int64_t)((cn[3 + k] & REF_BITS) >> 2));
            rej[nrej] = n;
            nrej += out;
            cn[4] |= (int32_t)((uint32_t)out << 31);
            /* boundary edge j of t: its new triangle is t with vertex j replaced by v;
             * 5 ints: the 3 vertices, the outside neighbour, j */
            int32_t *w = nw + 5 * nbnd;
            w[0] = ct[0]; w[1] = ct[1]; w[2] = ct[2];
            w[j] = v;
            w[3] = e;
            w[4] = j;
            nbnd += !incav & !add;
        }
    }
    for (int64_t q = 0; q < nrej; q++) C[6 * (int64_t)rej[q] + 4] &= REF_BITS;
    nrej = 0;
    int32_t *newc = h->newc;
    ROOM(newc, newcap, nbnd, newc);
    int64_t extra = nbnd - ncav;
    if (extra > 0 && h->nc + extra > ((int64_t)1 << 29)) { /* references 4 cell + face < 2^31 */
        st = FM_ERR_LIMIT;
        goto fail;
    }
    if (extra > 0 && h->nc + extra > h->ccap) {
        int64_t ncap = h->ccap + h->ccap / 4;
        if (ncap < h->nc + extra + 64) ncap = h->nc + extra + 64;
        st = bud_resize(&h->bud, (void **)&h->c, (size_t)(6 * h->ccap), (size_t)(6 * ncap), sizeof(int32_t), 0);
        C = h->c;
        if (st) goto fail;
        h->ccap = ncap;
    }
    /* from here on nothing can fail: slots (cavity cells first, then the free list, then
     * new ones), the new triangles, their outside neighbours */
    int64_t nfin = h->nfinite, nc = h->nc;
    int32_t fl = h->freelist, last = h->last;
    for (int64_t q = 0; q < ncav; q++)
        if (C[6 * (int64_t)cav[q] + 2] >= 0) nfin--;
    for (int64_t b = 0; b < nbnd; b++) {
        int32_t s;
        if (b < ncav) s = cav[b];
        else if (fl >= 0) { s = fl; fl = C[6 * (int64_t)s + 3]; }
        else s = (int32_t)nc++;
        newc[b] = s;
        int32_t *cs = C + 6 * (int64_t)s;
        const int32_t *w = nw + 5 * b;
        const int j = w[4];
        cs[0] = w[0]; cs[1] = w[1]; cs[2] = w[2];
        cs[3 + j] = w[3];
        C[6 * (int64_t)(w[3] >> 2) + 3 + (w[3] & 3)] = 4 * s + j;
        if (w[2] >= 0) { nfin++; last = s; }
    }
    for (int64_t q = nbnd; q < ncav; q++) { /* (never: a cavity has more edges than cells) */
        int32_t t = cav[q];
        C[6 * (int64_t)t] = FM_FREE;
        C[6 * (int64_t)t + 3] = fl;
        fl = t;
    }
    h->nfinite = nfin;
    h->nc = nc;
    h->freelist = fl;
    h->last = last;
    h->nlive += nbnd - ncav;
    /* the boundary is one cycle: the new triangle (v, a, b) of the counter-clockwise edge
     * a -> b (a = w[j+1], b = w[j+2]) meets, across (v, b), the one whose edge starts at b
     * (vs[b] names it: every vertex read there was written just before, so vs is never
     * cleared) */
    int32_t *vs = h->vs;
    for (int64_t b = 0; b < nbnd; b++) {
        const int j = nw[5 * b + 4];
        vs[nw[5 * b + (j == 2 ? 0 : j + 1)]] = (int32_t)b;
    }
    for (int64_t b = 0; b < nbnd; b++) {
        const int j = nw[5 * b + 4];
        const int32_t nx = vs[nw[5 * b + (j == 0 ? 2 : j - 1)]];
        const int jn = nw[5 * nx + 4];
        /* (v, b) is the edge opposite a (index j+1) here, and opposite the end vertex
         * (index jn+2) in the next triangle */
        const int e1 = j == 2 ? 0 : j + 1, e2 = jn == 0 ? 2 : jn - 1;
        C[6 * (int64_t)newc[b] + 3 + e1] = 4 * newc[nx] + e2;
        C[6 * (int64_t)newc[nx] + 3 + e2] = 4 * newc[b] + e1;
    }
    return 1;
fail:
    /* nothing was changed yet but the marks */
    for (int64_t q = 0; q < ncav; q++) h->c[6 * (int64_t)h->cav[q] + 3] &= REF_BITS;
    for (int64_t q = 0; q < nrej; q++) h->c[6 * (int64_t)h->rej[q] + 4] &= REF_BITS;
    return -st;
}

int fm_del2_insert(void *hp, const double *pts, int64_t n) {
    fm_del2 *h = hp;
    if (!h || (n && !pts) || n < 0 || h->consumed) return FM_ERR_ARG;
    for (int64_t i = 0; i < 2 * n; i++)
        if (!isfinite(pts[i])) return FM_ERR_ARG;
    if (h->norig + n > INT32_MAX - 8) return FM_ERR_LIMIT;
    if (n == 0) return FM_OK;
    int64_t nv0 = h->nv;
    if (h->nv + n > h->vcap) {
        int64_t ncap = h->nv + n;
        if (h->vcap && ncap < h->vcap + h->vcap / 2) ncap = h->vcap + h->vcap / 2;
        void *base = h->xy ? (void *)(h->xy - 2) : NULL;
        int st = bud_resize(&h->bud, &base, (size_t)(h->xy ? 2 * h->vcap + 2 : 0), (size_t)(2 * ncap + 2), sizeof(double), 0);
        if (st) return st;
        if (!h->xy) ((double *)base)[0] = ((double *)base)[1] = 0.0; /* the infinite vertex */
        h->xy = (double *)base + 2;
        void *vb = h->vs ? (void *)(h->vs - 1) : NULL;
        st = bud_resize(&h->bud, &vb, (size_t)(h->vs ? h->vcap + 1 : 0), (size_t)(ncap + 1), sizeof(int32_t), 0);
        if (st) return st;
        h->vs = (int32_t *)vb + 1;
        st = bud_resize(&h->bud, (void **)&h->orig, (size_t)h->vcap, (size_t)ncap, sizeof(int32_t), 0);
        if (!st) st = bud_resize(&h->bud, (void **)&h->dup, (size_t)h->vcap, (size_t)ncap, sizeof(int32_t), 0);
        if (st) return st;
        h->vcap = ncap;
    }
    int64_t np0 = h->npend;
    if (np0 + n > h->pendcap) {
        int st = bud_resize(&h->bud, (void **)&h->pend, (size_t)h->pendcap, (size_t)(np0 + n), sizeof(int32_t), 0);
        if (st) return st;
        h->pendcap = np0 + n;
    }
    /* triangles: reserve 2 a point up front; the BRIO order sorts its keys in the part not
     * used yet (16 bytes a point of 48) */
    if (h->ccap < 2 * (h->nv + n) + 64) {
        int64_t ncap = 2 * (h->nv + n) + 64;
        int st = bud_resize(&h->bud, (void **)&h->c, (size_t)(6 * h->ccap), (size_t)(6 * ncap), sizeof(int32_t), 0);
        if (st) return st;
        h->ccap = ncap;
    }
    uint64_t *scratch = (h->ccap - h->nc) * 24 >= 16 * n ? (uint64_t *)(void *)(h->c + 6 * h->nc) : NULL;
    int st = brio_order(&h->bud, pts, 2, n, (uint64_t)h->norig * 0x9E3779B97F4A7C15ull + 12345u,
                        h->orig + nv0, h->pend + np0, scratch);
    if (st) return st;
    for (int64_t k = 0; k < n; k++) {
        int64_t i = h->orig[nv0 + k];
        memcpy(h->xy + 2 * (nv0 + k), pts + 2 * i, 2 * sizeof(double));
        h->orig[nv0 + k] = (int32_t)(h->norig + i);
        h->dup[nv0 + k] = -1;
    }
    for (int64_t j = 0; j < n; j++) h->pend[np0 + j] += (int32_t)nv0;
    h->npend = np0 + n;
    for (int64_t i = nv0; i < nv0 + n; i++)
        for (int k = 0; k < 2; k++) {
            double x = h->xy[2 * i + k];
            if (x < h->lo[k]) h->lo[k] = x;
            if (x > h->hi[k]) h->hi[k] = x;
        }
    h->icb = fm_incircle_static_bound(h->hi[0] - h->lo[0], h->hi[1] - h->lo[1]);
    if (!isfinite(h->icb)) h->icb = INFINITY;
    h->nv += n;
    h->norig += n;
    int64_t j0 = 0;
    if (!h->started) {
        st = try_start2(h);
        if (st || !h->started) return st;
        j0 = 3;
    }
    for (; j0 < h->npend; j0++) {
        int res = insert_one2(h, h->pend[j0]);
        if (res < 0) { st = -res; goto keep_pending; }
        if (res == 0) h->ndup++;
        h->nins++;
    }
    bud_free(&h->bud, (void **)&h->pend, (size_t)h->pendcap, sizeof(int32_t));
    h->npend = h->pendcap = 0;
    return FM_OK;
keep_pending:
    memmove(h->pend, h->pend + j0, (size_t)(h->npend - j0) * sizeof(int32_t));
    h->npend -= j0;
    return st;
}

int fm_del2_counts(void *hp, int64_t *out) {
    fm_del2 *h = hp;
    if (!h || !out) return FM_ERR_ARG;
    out[0] = h->norig;
    out[1] = h->started ? h->nins - h->ndup : 0;
    out[2] = h->ndup;
    out[3] = h->consumed ? 0 : h->nfinite;
    out[4] = h->consumed ? 0 : h->nlive;
    return FM_OK;
}

int fm_del2_cells(void *hp, int32_t *out, int32_t *nbrs, int64_t m) {
    fm_del2 *h = hp;
    if (!h || !out || h->consumed || m != h->nfinite) return FM_ERR_ARG;
    int32_t *num = NULL;
    if (nbrs) {
        int st = bud_resize(&h->bud, (void **)&num, 0, (size_t)(h->nc ? h->nc : 1), sizeof(int32_t), 0);
        if (st) return st;
    }
    int64_t k = 0;
    for (int64_t t = 0; t < h->nc; t++) {
        const int32_t *ct = h->c + 6 * t;
        if (ct[0] == FM_FREE || ct[2] < 0) { if (num) num[t] = -1; continue; }
        if (num) num[t] = (int32_t)k;
        for (int i = 0; i < 3; i++) out[3 * k + i] = h->orig[ct[i]];
        k++;
    }
    if (nbrs) {
        k = 0;
        for (int64_t t = 0; t < h->nc; t++) {
            const int32_t *ct = h->c + 6 * t;
            if (ct[0] == FM_FREE || ct[2] < 0) continue;
            for (int i = 0; i < 3; i++) nbrs[3 * k + i] = num[ct[3 + i] >> 2];
            k++;
        }
        bud_free(&h->bud, (void **)&num, (size_t)(h->nc ? h->nc : 1), sizeof(int32_t));
    }
    return FM_OK;
}

int fm_del2_take(void *hp, int32_t **out, int64_t *m) {
    fm_del2 *h = hp;
    if (!h || !out || !m || h->consumed) return FM_ERR_ARG;
    int64_t k = 0;
    for (int64_t t = 0; t < h->nc; t++) {
        const int32_t *ct = h->c + 6 * t;
        if (ct[0] == FM_FREE || ct[2] < 0) continue;
        int32_t a = h->orig[ct[0]], b = h->orig[ct[1]], c = h->orig[ct[2]];
        int32_t *o = h->c + 3 * k;
        o[0] = a; o[1] = b; o[2] = c;
        k++;
    }
    h->consumed = 1;
    if (k == 0) { free(h->c); h->c = NULL; *out = NULL; *m = 0; return FM_OK; }
    int32_t *q = realloc(h->c, (size_t)(3 * k) * sizeof(int32_t));
    *out = q ? q : h->c;
    h->c = NULL;
    *m = k;
    return FM_OK;
}

int fm_del2_duplicates(void *hp, int32_t *out, int64_t n) {
    fm_del2 *h = hp;
    if (!h || (!out && n) || n != h->norig) return FM_ERR_ARG;
    for (int64_t r = 0; r < h->nv; r++) {
        int32_t d = h->dup[r];
        out[h->orig[r]] = d < 0 ? -1 : h->orig[d];
    }
    return FM_OK;
}

int fm_del2_check(void *hp, int64_t *out) {
    fm_del2 *h = hp;
    if (!h || !out || h->consumed) return FM_ERR_ARG;
    int64_t bad[4] = { 0, 0, 0, 0 };
    for (int64_t t = 0; t < h->nc; t++) {
        const int32_t *ct = h->c + 6 * t;
        if (ct[0] == FM_FREE) continue;
        for (int k = 0; k < 2; k++)
            if (ct[k] < 0) bad[0]++;
        if (ct[2] >= 0 && fm_orient2d(P2(h, ct[0]), P2(h, ct[1]), P2(h, ct[2])) <= 0) bad[1]++;
        for (int i = 0; i < 3; i++) {
            int32_t e = ct[3 + i], n = e >> 2, j = e & 3;
            if (n < 0 || n >= h->nc || j > 2 || h->c[6 * (int64_t)n] == FM_FREE) { bad[0]++; continue; }
            const int32_t *cn = h->c + 6 * (int64_t)n;
            if (cn[3 + j] != 4 * t + i) { bad[0]++; continue; }
            int shared = 0;
            for (int k = 0; k < 3; k++)
                for (int l = 0; l < 3; l++)
                    if (k != i && l != j && ct[k] == cn[l]) shared++;
            if (shared != 2) { bad[0]++; continue; }
            int32_t w = cn[j];
            if (ct[2] >= 0 && w >= 0) {
                if (fm_incircle(P2(h, ct[0]), P2(h, ct[1]), P2(h, ct[2]), P2(h, w)) > 0) bad[2]++;
            } else if (ct[2] < 0 && w >= 0 && i == 2) {
                if (fm_orient2d(P2(h, ct[0]), P2(h, ct[1]), P2(h, w)) >= 0) bad[3]++;
            } else if (ct[2] < 0 && w >= 0) {
                int o = fm_orient2d(P2(h, ct[0]), P2(h, ct[1]), P2(h, w));
                if (o > 0) bad[3]++;
                else if (o == 0 && strictly_between(P2(h, ct[0]), P2(h, ct[1]), P2(h, w))) bad[3]++;
            }
        }
    }
    memcpy(out, bad, sizeof(bad));
    return FM_OK;
}

int64_t fm_del2_bytes(void *hp, int which) {
    fm_del2 *h = hp;
    return h ? (int64_t)(which ? h->bud.peak : h->bud.used) : 0;
}
