/* SPDX-License-Identifier: LGPL-2.1-or-later */
/* Sliver removal: topological flips and quality-driven vertex smoothing of a tet mesh.
 *
 * Quality q = scaled minimum dihedral sine (fm_tetgeom.h).  Each pass visits the
 * tetrahedra whose q is under a threshold, worst first, and tries in turn
 *
 *   edge removal (3-2, 4-4, 5-6, 6-8, 7-10) on the best of its six edges:
 *
 *          a                     the m tetrahedra around the edge ab (ring r0..r_{m-1})
 *         /|\                    are replaced by 2(m-2) tetrahedra: a and b joined to
 *      r2-+-|-+r1       ==>      each triangle of the best triangulation of the ring,
 *        \ | /                   found by dynamic programming over the polygon
 *          b                     (Klincsek), so that the worst new element is best;
 *
 *   the 2-3 flip on each of its four faces:
 *
 *        d                       tetrahedra abcd and abce sharing face abc become the
 *       /|\                      three tetrahedra abde, bcde, cade around the new edge de;
 *      a-+-c        ==>
 *       \|/
 *        e
 *
 * accepting a change only when the worst element of the cavity gets better; then it moves
 * each free vertex of the still-bad elements (Laplacian position first, then steps along
 * the quality gradient of its worst element), accepting a move only when the worst
 * element around the vertex gets better.  Faces listed as constrained (the boundary) are
 * never flipped and their vertices never move, so the boundary triangulation survives
 * unchanged; fixed vertices never move; no element is ever inverted.
 *
 * Memory: the caller owns the node and tet arrays (tets has room for `cap` elements);
 * work arrays come from fm_alloc under the caller's byte cap.  No global state.
 */
#include "fm_common.h"
#include "fm_tetgeom.h"
#include <string.h>
#include <time.h>

#define MAXRING 7
#define MAXBALL 512
#define EPS_IMPROVE 1e-9

/* ------------------------------------------------------------------ face hash set */
typedef struct { int32_t a, b, c; } Tri;
typedef struct { Tri *slot; int64_t mask; } FaceSet;

static void sort3(int32_t *a, int32_t *b, int32_t *c) {
    int32_t t;
    if (*a > *b) { t = *a; *a = *b; *b = t; }
    if (*b > *c) { t = *b; *b = *c; *c = t; }
    if (*a > *b) { t = *a; *a = *b; *b = t; }
}

static uint64_t hash3(int32_t a, int32_t b, int32_t c) {
    uint64_t h = (uint64_t)(uint32_t)a * 0x9E3779B97F4A7C15ULL;
    h ^= (uint64_t)(uint32_t)b * 0xC2B2AE3D27D4EB4FULL + (h << 6) + (h >> 2);
    h ^= (uint64_t)(uint32_t)c * 0x165667B19E3779F9ULL + (h << 6) + (h >> 2);
    return h ^ (h >> 29);
}

static int faceset_init(FaceSet *s, const int32_t *tris, int64_t nf, size_t cap) {
    int64_t n = 16;
    while (n < 2 * nf + 16) n <<= 1;
    s->slot = fm_alloc((size_t)n, sizeof(Tri), cap);
    if (!s->slot) return FM_ERR_NOMEM;
    s->mask = n - 1;
    for (int64_t i = 0; i < n; i++) s->slot[i].a = -1;
    for (int64_t f = 0; f < nf; f++) {
        int32_t a = tris[3 * f], b = tris[3 * f + 1], c = tris[3 * f + 2];
        sort3(&a, &b, &c);
        int64_t h = (int64_t)(hash3(a, b, c) & (uint64_t)s->mask);
        while (s->slot[h].a >= 0 && !(s->slot[h].a == a && s->slot[h].b == b && s->slot[h].c == c))
            h = (h + 1) & s->mask;
        s->slot[h].a = a; s->slot[h].b = b; s->slot[h].c = c;
    }
    return FM_OK;
}

static int faceset_has(const FaceSet *s, int32_t a, int32_t b, int32_t c) {
    sort3(&a, &b, &c);
    int64_t h = (int64_t)(hash3(a, b, c) & (uint64_t)s->mask);
    while (s->slot[h].a >= 0) {
        if (s->slot[h].a == a && s->slot[h].b == b && s->slot[h].c == c) return 1;
        h = (h + 1) & s->mask;
    }
    return 0;
}

/* ------------------------------------------------------------------ mesh state */
typedef struct {
    double *xyz;
    int64_t nn;
    int32_t *tet;      /* 4 * cap */
    int32_t *nei;      /* 4 * cap: neighbour across the face opposite vertex i, -1: none */
    int32_t *label;    /* cap, or NULL */
    double *q;         /* cap */
    int8_t *dead;      /* cap */
    int32_t *freel;    /* cap */
    int64_t nfree, nt, cap;
    int32_t *vtet;     /* nn: one live tet holding the vertex */
    int8_t *frozen;    /* nn: fixed or on a constrained face */
    int32_t *vseen;    /* nn: pass in which the vertex was last smoothed */
    int32_t *vchg;     /* nn: last pass in which the vertex moved or got a new element */
    int32_t *vfail;    /* nn: last pass in which smoothing the vertex failed (0: never) */
    int32_t *ttry;     /* cap: last pass in which every flip of the tet failed (0: never) */
    int32_t *stamp;    /* cap: visit marks */
    int32_t gen, gen_pass;
    FaceSet cons;
    int64_t n_edge, n_23, n_move;
} M;

static int slot_of(const int32_t *t, int32_t v) {
    for (int i = 0; i < 4; i++) if (t[i] == v) return i;
    return -1;
}

static int new_gen(M *m) {
    if (++m->gen == INT32_MAX) {
        memset(m->stamp, 0, (size_t)m->cap * sizeof(int32_t));
        m->gen = 1;
    }
    return m->gen;
}

/* vtet: a tet holding each vertex (-1: none) */
static void vertex_tets(M *m) {
    for (int64_t v = 0; v < m->nn; v++) m->vtet[v] = -1;
    for (int64_t t = 0; t < 4 * m->nt; t++) m->vtet[m->tet[t]] = (int32_t)(t >> 2);
}

/* Neighbours by sorting the faces on a 63-bit key (three 21-bit sorted vertex ids) with an
 * LSD radix sort; equal neighbours in the sorted order are the two sides of one face. */
static int build_adjacency_sorted(M *m, size_t cap) {
    int64_t nf = 4 * m->nt;
    uint64_t *key = fm_alloc((size_t)nf, sizeof(uint64_t), cap);
    uint64_t *key2 = fm_alloc((size_t)nf, sizeof(uint64_t), cap);
    int32_t *id = fm_alloc((size_t)nf, sizeof(int32_t), cap);
    int32_t *id2 = fm_alloc((size_t)nf, sizeof(int32_t), cap);
    int64_t *cnt = fm_alloc(65536, sizeof(int64_t), cap);
    int status = FM_OK;
    if (!key || !key2 || !id || !id2 || !cnt) { status = FM_ERR_NOMEM; goto out; }
    for (int64_t t = 0; t < m->nt; t++)
        for (int i = 0; i < 4; i++) {
            int32_t f[3], n = 0;
            for (int k = 0; k < 4; k++) if (k != i) f[n++] = m->tet[4 * t + k];
            sort3(&f[0], &f[1], &f[2]);
            key[4 * t + i] = ((uint64_t)f[0] << 42) | ((uint64_t)f[1] << 21) | (uint64_t)f[2];
            id[4 * t + i] = (int32_t)(4 * t + i);
        }
    for (int pass = 0; pass < 4; pass++) {
        int sh = 16 * pass;
        memset(cnt, 0, 65536 * sizeof(int64_t));
        for (int64_t k = 0; k < nf; k++) cnt[(key[k] >> sh) & 0xFFFF]++;
        int64_t acc = 0;
        for (int d = 0; d < 65536; d++) { int64_t c = cnt[d]; cnt[d] = acc; acc += c; }
        for (int64_t k = 0; k < nf; k++) {
            int64_t dst = cnt[(key[k] >> sh) & 0xFFFF]++;
            key2[dst] = key[k]; id2[dst] = id[k];
        }
        uint64_t *tk = key; key = key2; key2 = tk;
        int32_t *ti = id; id = id2; id2 = ti;
    }
    for (int64_t k = 0; k < nf; k++) m->nei[k] = -1;
    for (int64_t k = 0; k < nf; ) {
        int64_t e = k + 1;
        while (e < nf && key[e] == key[k]) e++;
        if (e - k == 2) {
            m->nei[id[k]] = id[k + 1] >> 2;
            m->nei[id[k + 1]] = id[k] >> 2;
        } else if (e - k > 2) { status = FM_ERR_ARG; goto out; } /* non-manifold */
        k = e;
    }
    vertex_tets(m);
out:
    free(key); free(key2); free(id); free(id2); free(cnt);
    return status;
}

/* vertex -> tets CSR, then neighbours by looking up each face among the tets of its
 * smallest vertex (for meshes with 2^21 nodes or more) */
static int build_adjacency(M *m, size_t cap) {
    if (m->nn < (1 << 21)) return build_adjacency_sorted(m, cap);
    int64_t nn = m->nn, nt = m->nt;
    int64_t *start = fm_alloc((size_t)nn + 1, sizeof(int64_t), cap);
    if (!start) return FM_ERR_NOMEM;
    for (int64_t t = 0; t < 4 * nt; t++) start[m->tet[t] + 1]++;
    for (int64_t v = 0; v < nn; v++) start[v + 1] += start[v];
    int32_t *items = fm_alloc((size_t)(4 * nt), sizeof(int32_t), cap);
    int64_t *fill = fm_alloc((size_t)nn, sizeof(int64_t), cap);
    if (!items || !fill) { free(start); free(items); free(fill); return FM_ERR_NOMEM; }
    for (int64_t t = 0; t < nt; t++)
        for (int k = 0; k < 4; k++) {
            int32_t v = m->tet[4 * t + k];
            items[start[v] + fill[v]++] = (int32_t)t;
        }
    int status = FM_OK;
    for (int64_t t = 0; t < nt && status == FM_OK; t++) {
        for (int i = 0; i < 4; i++) {
            int32_t f[3], n = 0;
            for (int k = 0; k < 4; k++) if (k != i) f[n++] = m->tet[4 * t + k];
            sort3(&f[0], &f[1], &f[2]);
            int32_t found = -1;
            for (int64_t s = start[f[0]]; s < start[f[0] + 1]; s++) {
                int32_t u = items[s];
                if (u == t) continue;
                const int32_t *tu = m->tet + 4 * (int64_t)u;
                if (slot_of(tu, f[1]) >= 0 && slot_of(tu, f[2]) >= 0) {
                    if (found >= 0) { status = FM_ERR_ARG; break; } /* non-manifold */
                    found = u;
                }
            }
            m->nei[4 * t + i] = found;
        }
    }
    for (int64_t v = 0; v < nn; v++) m->vtet[v] = start[v] < start[v + 1] ? items[start[v]] : -1;
    free(start); free(items); free(fill);
    return status;
}

/* The caller's neighbours (the face opposite vertex i of t is shared with nei[4t + i], -1:
 * none), checked: each neighbour holds the face and names t back across it, and no two
 * faces of t have the same one.  FM_ERR_ARG when they are not those of the tets. */
static int take_adjacency(M *m, const int32_t *nei) {
    for (int64_t t = 0; t < m->nt; t++) {
        const int32_t *tv = m->tet + 4 * t;
        for (int i = 0; i < 4; i++) {
            int32_t o = nei[4 * t + i];
            m->nei[4 * t + i] = o;
            if (o < 0) { if (o != -1) return FM_ERR_ARG; continue; }
            if (o >= m->nt || o == t) return FM_ERR_ARG;
            const int32_t *ov = m->tet + 4 * (int64_t)o;
            int shared = 0, back = -1;
            for (int k = 0; k < 4; k++) {
                if (slot_of(tv, ov[k]) >= 0 && ov[k] != tv[i]) shared++;
                else back = k;
            }
            if (shared != 3 || back < 0 || nei[4 * (int64_t)o + back] != t) return FM_ERR_ARG;
            for (int k = 0; k < i; k++)      /* one neighbour a face (no duplicated element) */
                if (nei[4 * t + k] == o) return FM_ERR_ARG;
        }
    }
    vertex_tets(m);
    return FM_OK;
}

/* Replace the tets old[0..nold) by nw[0..nnew) (each 4 vertices, SMESH-oriented).
 * Returns 0 when there is no room (nothing changed), 1 on success, -1 on inconsistency. */
static int replace(M *m, const int32_t *old, int nold, int32_t (*nw)[4], int nnew, int32_t label) {
    struct { int32_t v[3]; int32_t out; } outer[4 * 2 * MAXRING];
    int nouter = 0;
    int32_t ids[2 * MAXRING];
    if (nnew > nold && (m->nfree + (m->cap - m->nt)) < nnew - nold) return 0;
    for (int o = 0; o < nold; o++) {
        const int32_t *t = m->tet + 4 * (int64_t)old[o];
        for (int i = 0; i < 4; i++) {
            int32_t n = m->nei[4 * (int64_t)old[o] + i];
            int inside = 0;
            for (int p = 0; p < nold; p++) if (old[p] == n) inside = 1;
            if (inside) continue;
            int k = 0;
            for (int j = 0; j < 4; j++) if (j != i) outer[nouter].v[k++] = t[j];
            sort3(&outer[nouter].v[0], &outer[nouter].v[1], &outer[nouter].v[2]);
            outer[nouter].out = n;
            nouter++;
        }
    }
    /* slots */
    for (int k = 0; k < nnew; k++) {
        if (k < nold) ids[k] = old[k];
        else if (m->nfree > 0) ids[k] = m->freel[--m->nfree];
        else ids[k] = (int32_t)m->nt++;
    }
    for (int k = nnew; k < nold; k++) {
        m->dead[old[k]] = 1;
        m->freel[m->nfree++] = old[k];
    }
    for (int k = 0; k < nnew; k++) {
        int32_t id = ids[k];
        memcpy(m->tet + 4 * (int64_t)id, nw[k], 4 * sizeof(int32_t));
        m->dead[id] = 0;
        if (m->label) m->label[id] = label;
        m->q[id] = fm_tet_quality_idx(m->xyz, nw[k]);
        m->ttry[id] = 0;
        for (int j = 0; j < 4; j++) { m->vtet[nw[k][j]] = id; m->vchg[nw[k][j]] = m->gen_pass; }
    }
    /* link faces */
    for (int k = 0; k < nnew; k++) {
        int32_t id = ids[k];
        for (int i = 0; i < 4; i++) {
            int32_t f[3], c = 0;
            for (int j = 0; j < 4; j++) if (j != i) f[c++] = nw[k][j];
            sort3(&f[0], &f[1], &f[2]);
            int32_t link = -2;
            for (int o = 0; o < nouter; o++)
                if (outer[o].v[0] == f[0] && outer[o].v[1] == f[1] && outer[o].v[2] == f[2]) {
                    link = outer[o].out;
                    if (link >= 0) {
                        /* point the outside tet back at us */
                        const int32_t *tn = m->tet + 4 * (int64_t)link;
                        for (int j = 0; j < 4; j++) {
                            int32_t w = tn[j];
                            if (w != f[0] && w != f[1] && w != f[2]) { m->nei[4 * (int64_t)link + j] = id; break; }
                        }
                    }
                    break;
                }
            if (link == -2) {
                for (int k2 = 0; k2 < nnew && link == -2; k2++) {
                    if (k2 == k) continue;
                    int hits = 0;
                    for (int j = 0; j < 4; j++) {
                        int32_t w = nw[k2][j];
                        if (w == f[0] || w == f[1] || w == f[2]) hits++;
                    }
                    if (hits == 3) link = ids[k2];
                }
            }
            if (link == -2) return -1;
            m->nei[4 * (int64_t)id + i] = link;
        }
    }
    return 1;
}

/* ------------------------------------------------------------------ edge removal */
/* try removing edge (a, b) of tet t0; returns 1 if done, 0 if not, -1 on error.  With
 * dry != NULL nothing changes: *dry receives the worst quality the removal would leave
 * when that is above floor and above the cavity's worst element (an improvement); the
 * search skips every partial triangulation already at or under floor, which cannot win. */
static int try_edge_removal(M *m, int32_t t0, int32_t a, int32_t b, double qlimit, double *dry,
                            double floor) {
    int32_t T[MAXRING + 1], r[MAXRING + 2];
    const int32_t *t = m->tet + 4 * (int64_t)t0;
    int32_t lab = m->label ? m->label[t0] : 0;
    int c = 0;
    for (int k = 0; k < 4; k++) if (t[k] != a && t[k] != b) r[c++] = t[k];
    /* orientation: parity of the stored order against (a, b, r0, r1) */
    int pos[4] = {slot_of(t, a), slot_of(t, b), slot_of(t, r[0]), slot_of(t, r[1])};
    int inv = 0;
    for (int i = 0; i < 4; i++) for (int j = i + 1; j < 4; j++) if (pos[i] > pos[j]) inv++;
    int W = (inv % 2 == 0) ? -1 : 1; /* sign of orient3d(a, r0, r1, b) */
    T[0] = t0;
    int n = 1;
    int32_t cur = t0;
    double qold = m->q[t0];
    for (;;) {
        const int32_t *tc = m->tet + 4 * (int64_t)cur;
        int sl = slot_of(tc, r[n - 1]);
        if (sl < 0) return -1;
        int32_t nxt = m->nei[4 * (int64_t)cur + sl];
        if (nxt < 0) return 0;
        if (m->frozen[a] && m->frozen[b] && m->frozen[r[n]] &&
            faceset_has(&m->cons, a, b, r[n])) return 0;
        if (m->label && m->label[nxt] != lab) return 0;
        if (nxt == t0) break;
        if (n >= MAXRING) return 0;
        const int32_t *tn = m->tet + 4 * (int64_t)nxt;
        int32_t w = -1;
        for (int k = 0; k < 4; k++) if (tn[k] != a && tn[k] != b && tn[k] != r[n]) w = tn[k];
        if (w < 0 || slot_of(tn, a) < 0 || slot_of(tn, b) < 0) return -1;
        T[n] = nxt;
        r[n + 1] = w;
        if (m->q[nxt] < qold) qold = m->q[nxt];
        n++;
        cur = nxt;
    }
    int mr = n; /* ring size: vertices r[0..mr) and tets T[0..mr) */
    if (mr < 3) return 0;
    if (qold >= qlimit) return 0;
    if (floor < qold + EPS_IMPROVE) floor = qold + EPS_IMPROVE;
    /* DP over the polygon */
    double best[MAXRING][MAXRING];
    int arg[MAXRING][MAXRING];
    const double *pa = m->xyz + 3 * (int64_t)a, *pb = m->xyz + 3 * (int64_t)b;
    for (int i = 0; i < mr; i++) for (int j = 0; j < mr; j++) { best[i][j] = 2.0; arg[i][j] = -1; }
    for (int len = 2; len < mr; len++) {
        for (int i = 0; i + len < mr; i++) {
            int j = i + len;
            double bq = -2.0; int bk = -1;
            for (int k = i + 1; k < j; k++) {
                double s = best[i][k] < best[k][j] ? best[i][k] : best[k][j];
                if (s <= bq || s <= floor) continue;
                const double *pi = m->xyz + 3 * (int64_t)r[i], *pk = m->xyz + 3 * (int64_t)r[k],
                             *pj = m->xyz + 3 * (int64_t)r[j];
                double qa = W > 0 ? fm_tet_quality(pi, pk, pj, pa) : fm_tet_quality(pi, pj, pk, pa);
                if (qa < s) s = qa;
                if (s <= bq || s <= floor) continue;
                double qb = W > 0 ? fm_tet_quality(pi, pj, pk, pb) : fm_tet_quality(pi, pk, pj, pb);
                if (qb < s) s = qb;
                if (s > bq) { bq = s; bk = k; }
            }
            best[i][j] = bq; arg[i][j] = bk;
        }
    }
    if (!(best[0][mr - 1] > floor)) return 0;
    if (dry) { *dry = best[0][mr - 1]; return 0; }
    /* rebuild the triangulation */
    int32_t nw[2 * MAXRING][4];
    int nn = 0, stack[2 * MAXRING][2], sp = 0;
    stack[sp][0] = 0; stack[sp][1] = mr - 1; sp++;
    while (sp > 0) {
        sp--;
        int i = stack[sp][0], j = stack[sp][1];
        if (j - i < 2) continue;
        int k = arg[i][j];
        int32_t ri = r[i], rk = r[k], rj = r[j];
        if (W > 0) {
            nw[nn][0] = ri; nw[nn][1] = rk; nw[nn][2] = rj; nw[nn][3] = a; nn++;
            nw[nn][0] = ri; nw[nn][1] = rj; nw[nn][2] = rk; nw[nn][3] = b; nn++;
        } else {
            nw[nn][0] = ri; nw[nn][1] = rj; nw[nn][2] = rk; nw[nn][3] = a; nn++;
            nw[nn][0] = ri; nw[nn][1] = rk; nw[nn][2] = rj; nw[nn][3] = b; nn++;
        }
        stack[sp][0] = i; stack[sp][1] = k; sp++;
        stack[sp][0] = k; stack[sp][1] = j; sp++;
    }
    int res = replace(m, T, mr, nw, nn, lab);
    if (res == 1) m->n_edge++;
    return res;
}

/* 2-3 flip across the face of t1 opposite its vertex slot i */
static int try_flip23(M *m, int32_t t1, int i, double qlimit) {
    int32_t t2 = m->nei[4 * (int64_t)t1 + i];
    if (t2 < 0) return 0;
    const int32_t *a1 = m->tet + 4 * (int64_t)t1, *a2 = m->tet + 4 * (int64_t)t2;
    int32_t f[3], c = 0;
    for (int k = 0; k < 4; k++) if (k != i) f[c++] = a1[k];
    if (m->frozen[f[0]] && m->frozen[f[1]] && m->frozen[f[2]] &&
        faceset_has(&m->cons, f[0], f[1], f[2])) return 0;
    if (m->label && m->label[t1] != m->label[t2]) return 0;
    double qold = m->q[t1] < m->q[t2] ? m->q[t1] : m->q[t2];
    if (qold >= qlimit) return 0;
    int32_t e = -1;
    for (int k = 0; k < 4; k++) if (a2[k] != f[0] && a2[k] != f[1] && a2[k] != f[2]) e = a2[k];
    if (e < 0) return -1;
    int32_t nw[3][4];
    int n = 0;
    double qnew = 2.0;
    for (int k = 0; k < 4; k++) {
        if (k == i) continue;
        memcpy(nw[n], a1, 4 * sizeof(int32_t));
        nw[n][k] = e;
        double qq = fm_tet_quality_idx(m->xyz, nw[n]);
        if (qq < qnew) qnew = qq;
        if (!(qnew > qold + EPS_IMPROVE)) return 0;
        n++;
    }
    int32_t old[2] = {t1, t2};
    int res = replace(m, old, 2, nw, 3, m->label ? m->label[t1] : 0);
    if (res == 1) m->n_23++;
    return res;
}

/* ------------------------------------------------------------------ smart smoothing */
static int ball(M *m, int32_t v, int32_t *out) {
    int32_t t0 = m->vtet[v];
    if (t0 < 0 || m->dead[t0]) return -1;
    int g = new_gen(m);
    int n = 0, head = 0;
    out[n++] = t0; m->stamp[t0] = g;
    while (head < n) {
        int32_t t = out[head++];
        const int32_t *tv = m->tet + 4 * (int64_t)t;
        int sv = slot_of(tv, v);
        for (int i = 0; i < 4; i++) {
            if (i == sv) continue;  /* the face opposite v does not hold v */
            int32_t u = m->nei[4 * (int64_t)t + i];
            if (u < 0 || m->stamp[u] == g) continue;
            if (n >= MAXBALL) return -1;
            m->stamp[u] = g;
            out[n++] = u;
        }
    }
    return n;
}

/* worst quality of the ball, or any value <= floor as soon as one element is that bad
 * (the caller accepts a position only above floor) */
static double ball_quality(M *m, const int32_t *B, int nb, int32_t *worst, double floor) {
    double q = 2.0;
    for (int k = 0; k < nb; k++) {
        double qq = fm_tet_quality_idx(m->xyz, m->tet + 4 * (int64_t)B[k]);
        if (qq < q) { q = qq; if (worst) *worst = B[k]; }
        if (q <= floor) return q;
    }
    return q;
}

static int smooth_vertex(M *m, int32_t v) {
    int32_t B[MAXBALL];
    if (m->frozen[v] || m->vseen[v] == m->gen_pass) return 0;
    m->vseen[v] = m->gen_pass;
    int nb = ball(m, v, B);
    if (nb <= 0) return 0;
    if (m->vfail[v] > 0) {
        /* failed before: retry only when something around it changed since */
        int changed = 0;
        for (int k = 0; k < nb && !changed; k++)
            for (int j = 0; j < 4; j++)
                if (m->vchg[m->tet[4 * (int64_t)B[k] + j]] >= m->vfail[v]) { changed = 1; break; }
        if (!changed) return 0;
    }
    double *p = m->xyz + 3 * (int64_t)v;
    double p0[3] = {p[0], p[1], p[2]};
    int32_t worst = B[0];
    double q0 = 2.0;
    for (int k = 0; k < nb; k++) if (m->q[B[k]] < q0) { q0 = m->q[B[k]]; worst = B[k]; }
    double c[3] = {0, 0, 0}, len = 0;
    int cnt = 0;
    for (int k = 0; k < nb; k++) {
        const int32_t *t = m->tet + 4 * (int64_t)B[k];
        for (int j = 0; j < 4; j++) if (t[j] != v) {
            const double *u = m->xyz + 3 * (int64_t)t[j];
            c[0] += u[0]; c[1] += u[1]; c[2] += u[2];
            len += fm_dist(u, p0);
            cnt++;
        }
    }
    c[0] /= cnt; c[1] /= cnt; c[2] /= cnt; len /= cnt;
    double qbest = q0, pb[3] = {p0[0], p0[1], p0[2]};
    /* Laplacian position, and half-way */
    for (int s = 0; s < 2; s++) {
        double w = s == 0 ? 1.0 : 0.5;
        for (int d = 0; d < 3; d++) p[d] = p0[d] + w * (c[d] - p0[d]);
        int32_t wk = worst;
        double qq = ball_quality(m, B, nb, &wk, qbest + EPS_IMPROVE);
        if (qq > qbest + EPS_IMPROVE) { qbest = qq; memcpy(pb, p, sizeof pb); worst = wk; break; }
    }
    memcpy(p, pb, sizeof pb);
    /* gradient steps on the worst element */
    double h = 1e-4 * len;
    for (int it = 0; it < 4; it++) {
        double gr[3];
        const int32_t *tw = m->tet + 4 * (int64_t)worst;
        for (int d = 0; d < 3; d++) {
            double keep = p[d];
            p[d] = keep + h; double qp = fm_tet_quality_idx(m->xyz, tw);
            p[d] = keep - h; double qm = fm_tet_quality_idx(m->xyz, tw);
            p[d] = keep;
            gr[d] = (qp - qm) / (2 * h);
        }
        double gn = sqrt(gr[0] * gr[0] + gr[1] * gr[1] + gr[2] * gr[2]);
        if (!(gn > 0)) break;
        int moved = 0;
        double base[3] = {p[0], p[1], p[2]};
        for (double step = 0.2 * len; step > 0.004 * len; step *= 0.5) {
            for (int d = 0; d < 3; d++) p[d] = base[d] + step * gr[d] / gn;
            int32_t wk = worst;
            double qq = ball_quality(m, B, nb, &wk, qbest + EPS_IMPROVE);
            if (qq > qbest + EPS_IMPROVE) { qbest = qq; worst = wk; moved = 1; break; }
        }
        if (!moved) { memcpy(p, base, sizeof base); break; }
    }
    if (qbest > q0 + EPS_IMPROVE) {
        for (int k = 0; k < nb; k++) m->q[B[k]] = fm_tet_quality_idx(m->xyz, m->tet + 4 * (int64_t)B[k]);
        m->n_move++;
        m->vchg[v] = m->gen_pass;
        return 1;
    }
    memcpy(p, p0, sizeof p0);
    m->vfail[v] = m->gen_pass;
    return 0;
}

/* ------------------------------------------------------------------ driver */
typedef struct { double q; int32_t t; } QT;

/* whether element t has a vertex in focus (every element without a focus) */
static inline int in_focus(const M *m, const int8_t *focus, int64_t t) {
    if (!focus) return 1;
    const int32_t *v = m->tet + 4 * t;
    return focus[v[0]] || focus[v[1]] || focus[v[2]] || focus[v[3]];
}
static int cmp_qt(const void *x, const void *y) {
    double a = ((const QT *)x)->q, b = ((const QT *)y)->q;
    return a < b ? -1 : a > b ? 1 : 0;
}

/* nodes (nn x 3, modified in place), tets (cap x 4, the first *nt used, rewritten and
 * compacted in place), labels (cap or NULL), cons (nf x 3 constrained faces),
 * fixed (nn, 1 = never move).  focus (nn or NULL): only elements with a vertex flagged are
 * worked on (a second run after a few new nodes).  qlimit: elements under it are worked on.
 * flags: bit 0 flips, bit 1 smoothing.
 * stats[0..6]: passes, edge removals, 2-3 flips, vertex moves, elements left under qlimit,
 * CPU microseconds in flips, in smoothing, in building the adjacency.  nei_in (nt x 4 or
 * NULL): the input elements' neighbours across the face opposite each vertex (-1: none),
 * checked, instead of finding them; nei_out (cap x 4 or NULL): the returned elements'
 * neighbours; q_out (cap or NULL): their qualities */
int fm_improve(double *nodes, int64_t nn, int32_t *tets, int64_t *nt_io, int64_t cap_tets,
               int32_t *labels, const int32_t *cons, int64_t nf, const int8_t *fixed,
               const int8_t *focus, double qlimit, int32_t max_passes, int32_t flags,
               int64_t *stats, const int32_t *nei_in, int32_t *nei_out, double *q_out,
               int64_t cap_bytes) {
    if (!nodes || !tets || !nt_io || (!cons && nf) || !stats || nn < 0 || nf < 0) return FM_ERR_ARG;
    int64_t nt = *nt_io;
    if (nt < 0 || cap_tets < nt || cap_tets >= INT32_MAX || nn >= INT32_MAX) return FM_ERR_ARG;
    for (int64_t k = 0; k < 4 * nt; k++) if (tets[k] < 0 || tets[k] >= nn) return FM_ERR_ARG;
    for (int64_t k = 0; k < 3 * nf; k++) if (cons[k] < 0 || cons[k] >= nn) return FM_ERR_ARG;
    for (int64_t k = 0; k < 3 * nn; k++) if (!isfinite(nodes[k])) return FM_ERR_ARG;
    size_t cap = cap_bytes > 0 ? (size_t)cap_bytes : 0;
    memset(stats, 0, 8 * sizeof(int64_t));
    if (nt == 0) return FM_OK;
    M m;
    memset(&m, 0, sizeof m);
    m.xyz = nodes; m.nn = nn; m.tet = tets; m.label = labels; m.nt = nt; m.cap = cap_tets;
    m.nei = fm_alloc((size_t)(4 * cap_tets), sizeof(int32_t), cap);
    m.q = fm_alloc((size_t)cap_tets, sizeof(double), cap);
    m.dead = fm_alloc((size_t)cap_tets, 1, cap);
    m.freel = fm_alloc((size_t)cap_tets, sizeof(int32_t), cap);
    m.stamp = fm_alloc((size_t)cap_tets, sizeof(int32_t), cap);
    m.vtet = fm_alloc((size_t)nn, sizeof(int32_t), cap);
    m.frozen = fm_alloc((size_t)nn, 1, cap);
    m.vseen = fm_alloc((size_t)nn, sizeof(int32_t), cap);
    m.vchg = fm_alloc((size_t)nn, sizeof(int32_t), cap);
    m.vfail = fm_alloc((size_t)nn, sizeof(int32_t), cap);
    m.ttry = fm_alloc((size_t)cap_tets, sizeof(int32_t), cap);
    QT *bad = fm_alloc((size_t)cap_tets, sizeof(QT), cap);
    int status = FM_OK;
    if (!m.nei || !m.q || !m.dead || !m.freel || !m.stamp || !m.vtet || !m.frozen || !m.vseen || !m.vchg || !m.vfail || !m.ttry || !bad) {
        status = FM_ERR_NOMEM; goto done;
    }
    status = faceset_init(&m.cons, cons, nf, cap);
    if (status != FM_OK) goto done;
    for (int64_t v = 0; v < nn; v++) { m.frozen[v] = fixed ? (fixed[v] != 0) : 0; m.vchg[v] = 0; }
    for (int64_t k = 0; k < 3 * nf; k++) m.frozen[cons[k]] = 1;
    /* flat or inverted input elements are allowed: they score <= 0 and any change that
     * lifts the worst element of their cavity is taken */
    for (int64_t t = 0; t < nt; t++) m.q[t] = fm_tet_quality_idx(nodes, tets + 4 * t);
    clock_t ca = clock();
    status = nei_in ? take_adjacency(&m, nei_in) : build_adjacency(&m, cap);
    if (status != FM_OK) goto done;
    stats[7] = (int64_t)((double)(clock() - ca) * 1e6 / CLOCKS_PER_SEC);
    /* vertices on the hull stay where they are even if the caller did not list its faces */
    for (int64_t t = 0; t < nt; t++)
        for (int i = 0; i < 4; i++)
            if (m.nei[4 * t + i] < 0)
                for (int k = 0; k < 4; k++) if (k != i) m.frozen[tets[4 * t + k]] = 1;

    int32_t pass;
    for (pass = 0; pass < max_passes; pass++) {
        int64_t nb = 0;
        m.gen_pass = pass + 1;
        for (int64_t t = 0; t < m.nt; t++)
            if (!m.dead[t] && m.q[t] < qlimit && in_focus(&m, focus, t)) {
                bad[nb].q = m.q[t]; bad[nb].t = (int32_t)t; nb++;
            }
        if (nb == 0) break;
        qsort(bad, (size_t)nb, sizeof(QT), cmp_qt);
        int64_t before = m.n_edge + m.n_23 + m.n_move;
        clock_t c0 = clock();
        /* flips */
        for (int64_t k = 0; k < nb && (flags & 1); k++) {
            int32_t t = bad[k].t;
            if (m.dead[t] || m.q[t] >= qlimit || m.q[t] != bad[k].q) continue;
            if (m.ttry[t] > 0) {
                const int32_t *tv = m.tet + 4 * (int64_t)t;
                if (m.vchg[tv[0]] < m.ttry[t] && m.vchg[tv[1]] < m.ttry[t] &&
                    m.vchg[tv[2]] < m.ttry[t] && m.vchg[tv[3]] < m.ttry[t]) continue;
            }
            int done_flip = 0;
            static const int E[6][2] = {{0, 1}, {1, 2}, {0, 2}, {0, 3}, {1, 3}, {2, 3}};
            {   /* the edge whose removal leaves the best worst element */
                const int32_t *tv = m.tet + 4 * (int64_t)t;
                double bq = -3; int be = -1;
                for (int e = 0; e < 6; e++) {
                    double val = -3;
                    int r = try_edge_removal(&m, t, tv[E[e][0]], tv[E[e][1]], qlimit, &val, bq);
                    if (r < 0) { status = FM_ERR_INTERNAL; goto done; }
                    if (val > bq) { bq = val; be = e; }
                }
                if (be >= 0) {
                    int r = try_edge_removal(&m, t, tv[E[be][0]], tv[E[be][1]], qlimit, NULL, -3.0);
                    if (r < 0) { status = FM_ERR_INTERNAL; goto done; }
                    done_flip = r;
                }
            }
            for (int i = 0; i < 4 && !done_flip; i++) {
                int r = try_flip23(&m, t, i, qlimit);
                if (r < 0) { status = FM_ERR_INTERNAL; goto done; }
                done_flip = r;
            }
            if (!done_flip) m.ttry[t] = m.gen_pass;
        }
        clock_t c1 = clock();
        /* smoothing of the vertices of elements still bad */
        for (int64_t t = 0; t < m.nt && (flags & 2); t++) {
            if (m.dead[t] || m.q[t] >= qlimit || !in_focus(&m, focus, t)) continue;
            for (int j = 0; j < 4; j++) {
                if (m.dead[t]) break;
                smooth_vertex(&m, m.tet[4 * t + j]);
            }
        }
        clock_t c2 = clock();
        stats[5] += (int64_t)((double)(c1 - c0) * 1e6 / CLOCKS_PER_SEC);
        stats[6] += (int64_t)((double)(c2 - c1) * 1e6 / CLOCKS_PER_SEC);
        if (m.n_edge + m.n_23 + m.n_move == before) { pass++; break; }
    }
    stats[0] = pass;
    /* compact; the free list is done with and holds each live tet's new index */
    int64_t w = 0, left = 0;
    int32_t *to = m.freel;
    for (int64_t t = 0; t < m.nt; t++) to[t] = m.dead[t] ? -1 : (int32_t)w++;
    for (int64_t t = 0; t < m.nt; t++) {
        if (m.dead[t]) continue;
        int64_t u = to[t];
        if (m.q[t] < qlimit) left++;
        if (u != t) {
            memcpy(tets + 4 * u, tets + 4 * t, 4 * sizeof(int32_t));
            if (labels) labels[u] = labels[t];
        }
        /* what a caller working on the result next needs (core.steiner): the neighbour
         * across the face opposite each vertex (-1: none), the quality */
        if (nei_out)
            for (int i = 0; i < 4; i++) {
                int32_t o = m.nei[4 * t + i];
                nei_out[4 * u + i] = o < 0 ? -1 : to[o];
            }
        if (q_out) q_out[u] = m.q[t];
    }
    *nt_io = w;
    stats[1] = m.n_edge; stats[2] = m.n_23; stats[3] = m.n_move; stats[4] = left;
done:
    free(m.nei); free(m.q); free(m.dead); free(m.freel); free(m.stamp); free(m.vtet);
    free(m.frozen); free(m.vseen); free(m.vchg); free(m.vfail); free(m.ttry); free(bad); free(m.cons.slot);
    return status;
}

/* fm_tet_qualities(nodes, nn, tets, nt, out): out[t] = the scaled smallest dihedral sine
 * of tetrahedron t (fm_tetgeom.h: 1 for the regular one, 0 flat, -1 inverted) */
int fm_tet_qualities(const double *nodes, int64_t nn, const int32_t *tets, int64_t nt,
                     double *out) {
    if ((nt && (!nodes || !tets || !out)) || nn < 0 || nt < 0) return FM_ERR_ARG;
    for (int64_t k = 0; k < 4 * nt; k++) if (tets[k] < 0 || tets[k] >= nn) return FM_ERR_ARG;
    for (int64_t t = 0; t < nt; t++) out[t] = fm_tet_quality_idx(nodes, tets + 4 * t);
    return FM_OK;
}
