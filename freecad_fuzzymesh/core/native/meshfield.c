/* SPDX-License-Identifier: LGPL-2.1-or-later */
/* Fields sampled on a tetrahedral mesh: point location and the Lipschitz envelope.
 *
 * Point location (fm_loc_new / fm_loc_query / fm_loc_free).  Each tetrahedron is filed in a
 * hierarchy of uniform grids: level l has cells of size c0 * 2^l, and a tetrahedron goes to
 * the lowest level whose cells are at least half as large as its bounding box, so it
 * touches at most 3 x 3 x 3 cells there whatever the grading of the mesh (and a cell holds
 * about a dozen tetrahedra).  The (level, cell) keys of all
 * filings are sorted and put in one open-addressing hash table.  A query visits, on every
 * level that holds tetrahedra, the one cell that contains the point and tests its
 * tetrahedra by barycentric coordinates (each tetrahedron's inverse edge matrix is stored).
 * A point in no tetrahedron (outside the mesh, e.g. on a curved CAD face beyond the chords
 * of the old mesh) gets the tetrahedron among the visited cells and their neighbours whose
 * clamped barycentric point lies nearest; far outside, the one a coarse grid of nearest
 * tetrahedra gives.  Its barycentric coordinates are then clamped to [0, 1] and
 * renormalised, so an interpolated value never leaves the range of the nodal values.
 *
 * The handle owns copies of everything; queries only read it, so several threads may query
 * one handle at once.
 *
 * Lipschitz envelope (fm_lipschitz).  On a graph with edge lengths l_ij and node values
 * h_i, out_i = min_j (h_j + g * dist(i, j)), dist the shortest-path length: Dijkstra's
 * algorithm started from every node at once with its own value as the initial key.
 */
#include "fm_common.h"
#include <math.h>
#include <string.h>

#define LEVELS 40
#define AXIS_BITS 19
#define AXIS_MAX ((int64_t)1 << AXIS_BITS)
#define EMPTY_KEY UINT64_MAX
#define COARSE 32

typedef struct {
    int64_t nn, nt;
    double *xyz;
    int32_t *tet;
    double *inv;          /* 9 per tetrahedron: the inverse of [b-a, c-a, d-a] */
    int8_t *ok;           /* 0 for a flat tetrahedron (never located) */
    int32_t *nbr;         /* 4 per tetrahedron: the one across the face opposite corner k */
    double lo[3], c0;
    int present[LEVELS];
    int nlev;
    int64_t hcap;
    uint64_t *hkey;
    int64_t *hstart, *hcount;
    int32_t *items;
    int64_t g[3];
    double gcell;
    int32_t *gnear;       /* per coarse cell: a tetrahedron near it */
} fm_loc;

typedef struct { uint64_t key; int32_t tet; } filing;
typedef struct { int32_t v[3]; int32_t tet; int32_t k; } facerec;

static int cmp_face(const void *a, const void *b) {
    const facerec *x = a, *y = b;
    for (int i = 0; i < 3; i++)
        if (x->v[i] != y->v[i]) return x->v[i] < y->v[i] ? -1 : 1;
    return 0;
}

static inline void sort3(int32_t *v) {
    int32_t t;
    if (v[0] > v[1]) { t = v[0]; v[0] = v[1]; v[1] = t; }
    if (v[1] > v[2]) { t = v[1]; v[1] = v[2]; v[2] = t; }
    if (v[0] > v[1]) { t = v[0]; v[0] = v[1]; v[1] = t; }
}

/* face neighbours: nbr[4 t + k] is the tetrahedron across the face opposite corner k */
static int neighbours(fm_loc *h, size_t cap) {
    int64_t nt = h->nt;
    h->nbr = fm_alloc((size_t)(4 * nt), sizeof(int32_t), cap);
    facerec *f = fm_alloc((size_t)(4 * nt), sizeof(facerec), cap);
    if (!h->nbr || !f) { free(f); return FM_ERR_NOMEM; }
    for (int64_t t = 0; t < nt; t++)
        for (int k = 0; k < 4; k++) {
            facerec *r = f + 4 * t + k;
            int m = 0;
            for (int c = 0; c < 4; c++)
                if (c != k) r->v[m++] = h->tet[4 * t + c];
            sort3(r->v);
            r->tet = (int32_t)t;
            r->k = k;
            h->nbr[4 * t + k] = -1;
        }
    qsort(f, (size_t)(4 * nt), sizeof(facerec), cmp_face);
    for (int64_t i = 0; i + 1 < 4 * nt; i++)
        if (cmp_face(f + i, f + i + 1) == 0 && (i + 2 >= 4 * nt || cmp_face(f + i, f + i + 2) != 0)
            && (i == 0 || cmp_face(f + i - 1, f + i) != 0)) {
            h->nbr[4 * (int64_t)f[i].tet + f[i].k] = f[i + 1].tet;
            h->nbr[4 * (int64_t)f[i + 1].tet + f[i + 1].k] = f[i].tet;
        }
    free(f);
    return FM_OK;
}

static int cmp_filing(const void *a, const void *b) {
    uint64_t x = ((const filing *)a)->key, y = ((const filing *)b)->key;
    if (x != y) return x < y ? -1 : 1;
    int32_t s = ((const filing *)a)->tet, t = ((const filing *)b)->tet;
    return (s > t) - (s < t);
}

static inline uint64_t mkkey(int l, int64_t i, int64_t j, int64_t k) {
    return ((uint64_t)l << (3 * AXIS_BITS)) | ((uint64_t)i << (2 * AXIS_BITS))
           | ((uint64_t)j << AXIS_BITS) | (uint64_t)k;
}

static inline uint64_t hash64(uint64_t x) {
    x ^= x >> 33; x *= 0xff51afd7ed558ccdULL; x ^= x >> 33;
    x *= 0xc4ceb9fe1a85ec53ULL; x ^= x >> 33;
    return x;
}

static int64_t lookup(const fm_loc *h, uint64_t key) {
    uint64_t m = (uint64_t)h->hcap - 1, s = hash64(key) & m;
    for (;;) {
        if (h->hkey[s] == key) return (int64_t)s;
        if (h->hkey[s] == EMPTY_KEY) return -1;
        s = (s + 1) & m;
    }
}

void fm_loc_free(void *hp) {
    fm_loc *h = hp;
    if (!h) return;
    free(h->xyz); free(h->tet); free(h->inv); free(h->ok); free(h->nbr);
    free(h->hkey); free(h->hstart); free(h->hcount); free(h->items); free(h->gnear);
    free(h);
}

static void bary(const fm_loc *h, int32_t t, const double *p, double *lam) {
    const double *a = h->xyz + 3 * (int64_t)h->tet[4 * (int64_t)t];
    const double *M = h->inv + 9 * (int64_t)t;
    double d0 = p[0] - a[0], d1 = p[1] - a[1], d2 = p[2] - a[2];
    lam[1] = M[0] * d0 + M[1] * d1 + M[2] * d2;
    lam[2] = M[3] * d0 + M[4] * d1 + M[5] * d2;
    lam[3] = M[6] * d0 + M[7] * d1 + M[8] * d2;
    lam[0] = 1.0 - lam[1] - lam[2] - lam[3];
}

/* clamp and renormalise lam; return the squared distance from p to the point it gives */
static double clamp_dist(const fm_loc *h, int32_t t, const double *p, double *lam) {
    double s = 0.0;
    for (int k = 0; k < 4; k++) { if (lam[k] < 0.0) lam[k] = 0.0; s += lam[k]; }
    if (!(s > 0.0)) { for (int k = 0; k < 4; k++) lam[k] = 0.25; s = 1.0; }
    double q[3] = {0.0, 0.0, 0.0};
    for (int k = 0; k < 4; k++) {
        lam[k] /= s;
        const double *v = h->xyz + 3 * (int64_t)h->tet[4 * (int64_t)t + k];
        q[0] += lam[k] * v[0]; q[1] += lam[k] * v[1]; q[2] += lam[k] * v[2];
    }
    double dx = p[0] - q[0], dy = p[1] - q[1], dz = p[2] - q[2];
    return dx * dx + dy * dy + dz * dz;
}

/* the bounding box [lo, hi] of the tetrahedron with vertices v[0..3] */
static inline void tet_box(const double *xyz, const int32_t *v, double *lo, double *hi) {
    for (int k = 0; k < 3; k++) lo[k] = hi[k] = xyz[3 * (int64_t)v[0] + k];
    for (int c = 1; c < 4; c++)
        for (int k = 0; k < 3; k++) {
            double x = xyz[3 * (int64_t)v[c] + k];
            if (x < lo[k]) lo[k] = x;
            if (x > hi[k]) hi[k] = x;
        }
}

int fm_loc_new(const double *xyz, int64_t nn, const int32_t *tet, int64_t nt, int64_t cap_bytes,
               void **out) {
    if (!out) return FM_ERR_ARG;
    *out = NULL;
    if (!xyz || !tet || nn < 4 || nt < 1 || nt > INT32_MAX) return FM_ERR_ARG;
    size_t cap = cap_bytes > 0 ? (size_t)cap_bytes : 0;
    for (int64_t i = 0; i < 4 * nt; i++)
        if (tet[i] < 0 || tet[i] >= nn) return FM_ERR_ARG;
    for (int64_t i = 0; i < 3 * nn; i++)
        if (!isfinite(xyz[i])) return FM_ERR_ARG;
    fm_loc *h = calloc(1, sizeof(fm_loc));
    if (!h) return FM_ERR_NOMEM;
    h->nn = nn; h->nt = nt;
    h->xyz = fm_alloc((size_t)(3 * nn), sizeof(double), cap);
    h->tet = fm_alloc((size_t)(4 * nt), sizeof(int32_t), cap);
    h->inv = fm_alloc((size_t)(9 * nt), sizeof(double), cap);
    h->ok = fm_alloc((size_t)nt, 1, cap);
    if (!h->xyz || !h->tet || !h->inv || !h->ok) { fm_loc_free(h); return FM_ERR_NOMEM; }
    memcpy(h->xyz, xyz, (size_t)(3 * nn) * sizeof(double));
    memcpy(h->tet, tet, (size_t)(4 * nt) * sizeof(int32_t));
    double lo[3] = {INFINITY, INFINITY, INFINITY}, hi[3] = {-INFINITY, -INFINITY, -INFINITY};
    for (int64_t i = 0; i < nn; i++)
        for (int k = 0; k < 3; k++) {
            if (xyz[3 * i + k] < lo[k]) lo[k] = xyz[3 * i + k];
            if (xyz[3 * i + k] > hi[k]) hi[k] = xyz[3 * i + k];
        }
    double span = fmax(hi[0] - lo[0], fmax(hi[1] - lo[1], hi[2] - lo[2]));
    if (!(span > 0)) { fm_loc_free(h); return FM_ERR_ARG; }
    /* inverse edge matrices and the smallest extent */
    double emin = INFINITY;
    for (int64_t t = 0; t < nt; t++) {
        const int32_t *v = h->tet + 4 * t;
        const double *a = xyz + 3 * (int64_t)v[0];
        double e[3][3];
        double blo[3], bhi[3];
        for (int k = 0; k < 3; k++) { blo[k] = bhi[k] = a[k]; }
        for (int c = 0; c < 3; c++) {
            const double *b = xyz + 3 * (int64_t)v[c + 1];
            for (int k = 0; k < 3; k++) {
                e[k][c] = b[k] - a[k];
                if (b[k] < blo[k]) blo[k] = b[k];
                if (b[k] > bhi[k]) bhi[k] = b[k];
            }
        }
        double ext = fmax(bhi[0] - blo[0], fmax(bhi[1] - blo[1], bhi[2] - blo[2]));
        double det = e[0][0] * (e[1][1] * e[2][2] - e[1][2] * e[2][1])
                   - e[0][1] * (e[1][0] * e[2][2] - e[1][2] * e[2][0])
                   + e[0][2] * (e[1][0] * e[2][1] - e[1][1] * e[2][0]);
        double *M = h->inv + 9 * t;
        if (!(fabs(det) > 1e-300) || !(ext > 0)) { h->ok[t] = 0; continue; }
        h->ok[t] = 1;
        double r = 1.0 / det;
        M[0] = (e[1][1] * e[2][2] - e[1][2] * e[2][1]) * r;
        M[1] = (e[0][2] * e[2][1] - e[0][1] * e[2][2]) * r;
        M[2] = (e[0][1] * e[1][2] - e[0][2] * e[1][1]) * r;
        M[3] = (e[1][2] * e[2][0] - e[1][0] * e[2][2]) * r;
        M[4] = (e[0][0] * e[2][2] - e[0][2] * e[2][0]) * r;
        M[5] = (e[0][2] * e[1][0] - e[0][0] * e[1][2]) * r;
        M[6] = (e[1][0] * e[2][1] - e[1][1] * e[2][0]) * r;
        M[7] = (e[0][1] * e[2][0] - e[0][0] * e[2][1]) * r;
        M[8] = (e[0][0] * e[1][1] - e[0][1] * e[1][0]) * r;
        if (ext < emin) emin = ext;
    }
    if (!isfinite(emin)) { fm_loc_free(h); return FM_ERR_ARG; }
    /* the finest level must index the whole box in AXIS_BITS bits */
    double c0 = fmax(0.5 * emin, 1.01 * span / (double)(AXIS_MAX - 2));
    for (int k = 0; k < 3; k++) h->lo[k] = lo[k] - 0.5 * c0;
    h->c0 = c0;
    /* file every tetrahedron on its level */
    int64_t nfile = 0;
    int32_t *lev = fm_alloc((size_t)nt, sizeof(int32_t), cap);
    if (!lev) { fm_loc_free(h); return FM_ERR_NOMEM; }
    for (int64_t t = 0; t < nt; t++) {
        if (!h->ok[t]) { lev[t] = -1; continue; }
        double blo[3], bhi[3];
        tet_box(xyz, h->tet + 4 * t, blo, bhi);
        double ext = fmax(bhi[0] - blo[0], fmax(bhi[1] - blo[1], bhi[2] - blo[2]));
        int l = 0;
        while (l < LEVELS - 1 && 2.0 * c0 * ldexp(1.0, l) < ext) l++;
        lev[t] = l;
        double cl = c0 * ldexp(1.0, l);
        int64_t n = 1;
        for (int k = 0; k < 3; k++)
            n *= (int64_t)floor((bhi[k] - h->lo[k]) / cl) - (int64_t)floor((blo[k] - h->lo[k]) / cl) + 1;
        nfile += n;
        h->present[l] = 1;
    }
    filing *fl = fm_alloc((size_t)nfile, sizeof(filing), cap);
    if (!fl) { free(lev); fm_loc_free(h); return FM_ERR_NOMEM; }
    int64_t f = 0;
    for (int64_t t = 0; t < nt; t++) {
        if (lev[t] < 0) continue;
        double blo[3], bhi[3];
        tet_box(xyz, h->tet + 4 * t, blo, bhi);
        double cl = c0 * ldexp(1.0, lev[t]);
        int64_t a0[3], a1[3];
        for (int k = 0; k < 3; k++) {
            a0[k] = (int64_t)floor((blo[k] - h->lo[k]) / cl);
            a1[k] = (int64_t)floor((bhi[k] - h->lo[k]) / cl);
        }
        for (int64_t i = a0[0]; i <= a1[0]; i++)
            for (int64_t j = a0[1]; j <= a1[1]; j++)
                for (int64_t k = a0[2]; k <= a1[2]; k++) {
                    fl[f].key = mkkey(lev[t], i, j, k);
                    fl[f].tet = (int32_t)t;
                    f++;
                }
    }
    free(lev);
    if (neighbours(h, cap) != FM_OK) { free(fl); fm_loc_free(h); return FM_ERR_NOMEM; }
    qsort(fl, (size_t)nfile, sizeof(filing), cmp_filing);
    int64_t nkeys = 0;
    for (int64_t i = 0; i < nfile; i++)
        if (i == 0 || fl[i].key != fl[i - 1].key) nkeys++;
    int64_t hcap = 16;
    while (hcap < 2 * nkeys) hcap <<= 1;
    h->hcap = hcap;
    h->hkey = fm_alloc((size_t)hcap, sizeof(uint64_t), cap);
    h->hstart = fm_alloc((size_t)hcap, sizeof(int64_t), cap);
    h->hcount = fm_alloc((size_t)hcap, sizeof(int64_t), cap);
    h->items = fm_alloc((size_t)nfile, sizeof(int32_t), cap);
    if (!h->hkey || !h->hstart || !h->hcount || !h->items) {
        free(fl); fm_loc_free(h); return FM_ERR_NOMEM;
    }
    for (int64_t s = 0; s < hcap; s++) h->hkey[s] = EMPTY_KEY;
    for (int64_t i = 0; i < nfile;) {
        int64_t j = i;
        while (j < nfile && fl[j].key == fl[i].key) { h->items[j] = fl[j].tet; j++; }
        uint64_t m = (uint64_t)hcap - 1, s = hash64(fl[i].key) & m;
        while (h->hkey[s] != EMPTY_KEY) s = (s + 1) & m;
        h->hkey[s] = fl[i].key;
        h->hstart[s] = i;
        h->hcount[s] = j - i;
        i = j;
    }
    free(fl);
    for (int l = 0; l < LEVELS; l++) h->nlev += h->present[l];
    /* the coarse grid of nearest tetrahedra: seeded by the tetrahedra's centroids, filled
     * outward breadth first */
    h->gcell = span / (COARSE - 2);
    int64_t ncell = 1;
    for (int k = 0; k < 3; k++) {
        h->g[k] = (int64_t)floor((hi[k] - lo[k]) / h->gcell) + 3;
        ncell *= h->g[k];
    }
    h->gnear = fm_alloc((size_t)ncell, sizeof(int32_t), cap);
    int64_t *queue = fm_alloc((size_t)ncell, sizeof(int64_t), cap);
    if (!h->gnear || !queue) { free(queue); fm_loc_free(h); return FM_ERR_NOMEM; }
    for (int64_t c = 0; c < ncell; c++) h->gnear[c] = -1;
    int64_t qh = 0, qt = 0;
    for (int64_t t = 0; t < nt; t++) {
        if (!h->ok[t]) continue;
        double cen[3] = {0, 0, 0};
        for (int c = 0; c < 4; c++)
            for (int k = 0; k < 3; k++) cen[k] += 0.25 * xyz[3 * (int64_t)h->tet[4 * t + c] + k];
        int64_t idx[3];
        for (int k = 0; k < 3; k++) {
            idx[k] = (int64_t)floor((cen[k] - (lo[k] - h->gcell)) / h->gcell);
            if (idx[k] < 0) idx[k] = 0;
            if (idx[k] >= h->g[k]) idx[k] = h->g[k] - 1;
        }
        int64_t c = (idx[0] * h->g[1] + idx[1]) * h->g[2] + idx[2];
        if (h->gnear[c] < 0) { h->gnear[c] = (int32_t)t; queue[qt++] = c; }
    }
    while (qh < qt) {
        int64_t c = queue[qh++];
        int64_t k = c % h->g[2], j = (c / h->g[2]) % h->g[1], i = c / (h->g[1] * h->g[2]);
        const int64_t nb[6][3] = {{i - 1, j, k}, {i + 1, j, k}, {i, j - 1, k}, {i, j + 1, k},
                                  {i, j, k - 1}, {i, j, k + 1}};
        for (int s = 0; s < 6; s++) {
            if (nb[s][0] < 0 || nb[s][1] < 0 || nb[s][2] < 0 || nb[s][0] >= h->g[0]
                || nb[s][1] >= h->g[1] || nb[s][2] >= h->g[2]) continue;
            int64_t d = (nb[s][0] * h->g[1] + nb[s][1]) * h->g[2] + nb[s][2];
            if (h->gnear[d] < 0) { h->gnear[d] = h->gnear[c]; queue[qt++] = d; }
        }
    }
    free(queue);
    *out = h;
    return FM_OK;
}

static void visit(const fm_loc *h, uint64_t key, const double *p, int32_t *best, double *bestd,
                  double *bestlam, int *found) {
    int64_t s = lookup(h, key);
    if (s < 0) return;
    const int32_t *it = h->items + h->hstart[s];
    for (int64_t m = 0; m < h->hcount[s]; m++) {
        int32_t t = it[m];
        double lam[4];
        bary(h, t, p, lam);
        double mn = fmin(fmin(lam[0], lam[1]), fmin(lam[2], lam[3]));
        if (mn >= -1e-12) {
            *best = t; *bestd = 0.0; *found = 1;
            memcpy(bestlam, lam, sizeof(lam));
            return;
        }
        double d = clamp_dist(h, t, p, lam);
        if (d < *bestd) { *bestd = d; *best = t; memcpy(bestlam, lam, sizeof(lam)); }
    }
}

/* walk from tetrahedron t towards p across the face of the most negative barycentric
 * coordinate.  Returns 1 with *t the tetrahedron that holds p, 0 with *t the tetrahedron
 * whose boundary face the walk left the mesh by, -1 when it takes too long */
static int walk(const fm_loc *h, int32_t *t, const double *p, double *lam) {
    int32_t c = *t;
    for (int step = 0; step < 256; step++) {
        if (!h->ok[c]) return -1;
        bary(h, c, p, lam);
        int k = 0;
        for (int m = 1; m < 4; m++)
            if (lam[m] < lam[k]) k = m;
        if (lam[k] >= -1e-12) { *t = c; return 1; }
        int32_t n = h->nbr[4 * (int64_t)c + k];
        if (n < 0) { *t = c; return 0; }
        c = n;
    }
    return -1;
}

/* the tetrahedron the coarse grid keeps for the cell of p (the box clamped) */
static int32_t coarse_tet(const fm_loc *h, const double *p) {
    int64_t idx[3];
    for (int k = 0; k < 3; k++) {
        idx[k] = (int64_t)floor((p[k] - (h->lo[k] + 0.5 * h->c0 - h->gcell)) / h->gcell);
        if (idx[k] < 0) idx[k] = 0;
        if (idx[k] >= h->g[k]) idx[k] = h->g[k] - 1;
    }
    return h->gnear[(idx[0] * h->g[1] + idx[1]) * h->g[2] + idx[2]];
}

/* a tetrahedron filed in the cell of p on the finest level that has one there, or -1 */
static int32_t start_of(const fm_loc *h, const double *p) {
    for (int l = 0; l < LEVELS; l++) {
        if (!h->present[l]) continue;
        double cl = h->c0 * ldexp(1.0, l);
        int64_t c[3];
        int in = 1;
        for (int k = 0; k < 3; k++) {
            c[k] = (int64_t)floor((p[k] - h->lo[k]) / cl);
            if (c[k] < 0 || c[k] >= AXIS_MAX) in = 0;
        }
        if (!in) continue;
        int64_t s = lookup(h, mkkey(l, c[0], c[1], c[2]));
        if (s >= 0) return h->items[h->hstart[s]];
    }
    return -1;
}

/* elem[i]: the tetrahedron of point i, lam[4 i ..]: its barycentric coordinates (clamped
 * when outside), inside[i]: 1 when the point lies in it */
int fm_loc_query(const void *hp, const double *pts, int64_t np, int32_t *elem, double *lam,
                 int8_t *inside) {
    const fm_loc *h = hp;
    if (!h || (!pts && np) || !elem || !lam || !inside || np < 0) return FM_ERR_ARG;
    int32_t last = -1;
    for (int64_t i = 0; i < np; i++) {
        const double *p = pts + 3 * i;
        int32_t best = -1;
        double bestd = INFINITY, bl[4] = {0.25, 0.25, 0.25, 0.25};
        int found = 0;
        if (!isfinite(p[0]) || !isfinite(p[1]) || !isfinite(p[2])) return FM_ERR_ARG;
        /* the last hit (coherent queries), else a walk from the point's grid cell */
        if (last >= 0) {
            bary(h, last, p, bl);
            if (fmin(fmin(bl[0], bl[1]), fmin(bl[2], bl[3])) >= -1e-12) { best = last; found = 1; }
        }
        int how = -1;
        int32_t t = -1;
        if (!found) {
            t = start_of(h, p);
            if (t < 0) t = coarse_tet(h, p);
            how = walk(h, &t, p, bl);
            if (how == 1) { best = t; found = 1; }
        }
        if (!found) {
            /* left the mesh, or lost: the point's own cells, then (lost) their neighbours */
            if (how == 0) {
                double lam0[4];
                bary(h, t, p, lam0);
                bestd = clamp_dist(h, t, p, lam0);
                best = t;
                memcpy(bl, lam0, sizeof(lam0));
            }
            for (int l = 0; l < LEVELS && !found; l++) {
                if (!h->present[l]) continue;
                double cl = h->c0 * ldexp(1.0, l);
                int64_t c[3];
                int in = 1;
                for (int k = 0; k < 3; k++) {
                    c[k] = (int64_t)floor((p[k] - h->lo[k]) / cl);
                    if (c[k] < 0 || c[k] >= AXIS_MAX) in = 0;
                }
                if (in) visit(h, mkkey(l, c[0], c[1], c[2]), p, &best, &bestd, bl, &found);
            }
        }
        if (!found && how < 0) {
            for (int l = 0; l < LEVELS && !found; l++) {
                if (!h->present[l]) continue;
                double cl = h->c0 * ldexp(1.0, l);
                int64_t c[3];
                for (int k = 0; k < 3; k++) c[k] = (int64_t)floor((p[k] - h->lo[k]) / cl);
                for (int a = -1; a <= 1 && !found; a++)
                    for (int b = -1; b <= 1 && !found; b++)
                        for (int d = -1; d <= 1 && !found; d++) {
                            int64_t x = c[0] + a, y = c[1] + b, z = c[2] + d;
                            if ((a | b | d) == 0 || x < 0 || y < 0 || z < 0 || x >= AXIS_MAX
                                || y >= AXIS_MAX || z >= AXIS_MAX) continue;
                            visit(h, mkkey(l, x, y, z), p, &best, &bestd, bl, &found);
                        }
            }
        }
        if (best < 0) {
            best = coarse_tet(h, p);
            if (best < 0) return FM_ERR_INTERNAL;
            bary(h, best, p, bl);
            clamp_dist(h, best, p, bl);
        }
        elem[i] = best;
        memcpy(lam + 4 * i, bl, sizeof(bl));
        inside[i] = (int8_t)found;
        if (found) last = best;
    }
    return FM_OK;
}

/* ------------------------------------------------------------------ Lipschitz envelope */

typedef struct { double v; int64_t n; } heapitem;

static void sift_up(heapitem *a, int64_t i) {
    while (i > 0) {
        int64_t p = (i - 1) / 2;
        if (a[p].v <= a[i].v) break;
        heapitem t = a[p]; a[p] = a[i]; a[i] = t;
        i = p;
    }
}

static void sift_down(heapitem *a, int64_t n, int64_t i) {
    for (;;) {
        int64_t l = 2 * i + 1, r = l + 1, m = i;
        if (l < n && a[l].v < a[m].v) m = l;
        if (r < n && a[r].v < a[m].v) m = r;
        if (m == i) break;
        heapitem t = a[m]; a[m] = a[i]; a[i] = t;
        i = m;
    }
}

/* out[i] = min_j (h[j] + slope * dist(i, j)) on the graph in CSR form (indptr n + 1,
 * indices and lengths nnz); out may be h */
int fm_lipschitz(int64_t n, const double *h, const int64_t *indptr, const int32_t *indices,
                 const double *lengths, double slope, double *out, int64_t cap_bytes) {
    if (n < 0 || (!h && n) || !indptr || !out || !(slope >= 0) || !isfinite(slope))
        return FM_ERR_ARG;
    if (n == 0) return FM_OK;
    int64_t nnz = indptr[n];
    if (indptr[0] != 0 || nnz < 0 || (nnz && (!indices || !lengths))) return FM_ERR_ARG;
    for (int64_t i = 0; i < n; i++)
        if (indptr[i + 1] < indptr[i] || !(h[i] >= 0) || !isfinite(h[i])) return FM_ERR_ARG;
    for (int64_t e = 0; e < nnz; e++)
        if (indices[e] < 0 || indices[e] >= n || !(lengths[e] >= 0)) return FM_ERR_ARG;
    size_t cap = cap_bytes > 0 ? (size_t)cap_bytes : 0;
    heapitem *heap = fm_alloc((size_t)(n + nnz), sizeof(heapitem), cap);
    int8_t *done = fm_alloc((size_t)n, 1, cap);
    if (!heap || !done) { free(heap); free(done); return FM_ERR_NOMEM; }
    if (out != h) memcpy(out, h, (size_t)n * sizeof(double));
    int64_t size = n;
    for (int64_t i = 0; i < n; i++) { heap[i].v = out[i]; heap[i].n = i; }
    for (int64_t i = n / 2 - 1; i >= 0; i--) sift_down(heap, size, i);
    while (size > 0) {
        heapitem top = heap[0];
        heap[0] = heap[--size];
        sift_down(heap, size, 0);
        int64_t u = top.n;
        if (done[u] || top.v > out[u]) continue;
        done[u] = 1;
        for (int64_t e = indptr[u]; e < indptr[u + 1]; e++) {
            int64_t v = indices[e];
            double c = out[u] + slope * lengths[e];
            if (c < out[v]) {
                out[v] = c;
                heap[size].v = c; heap[size].n = v;
                sift_up(heap, size);
                size++;
            }
        }
    }
    free(heap);
    free(done);
    return FM_OK;
}
