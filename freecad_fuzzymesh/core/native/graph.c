/* SPDX-License-Identifier: LGPL-2.1-or-later */
/* Connected components of a mesh's elements joined across their faces.
 *
 * fm_components(nb, blocked, m, k, cap, label, ncomp): elements 0..m-1 with k faces each;
 * nb[k*e + f] is the element across face f of e (-1 on the boundary), blocked[k*e + f]
 * nonzero where the face may not be crossed (a face of the surface that separates two
 * regions).  label[e] receives the component of e, numbered 0, 1, ... in the order of each
 * component's smallest element; *ncomp their count.  A depth-first fill with an explicit
 * stack (one int32 an element, counted against cap bytes): linear in m, no recursion.
 * An out-of-range neighbour index is an argument error, not a crash.
 */
#include "fm_common.h"

int fm_components(const int64_t *nb, const uint8_t *blocked, int64_t m, int k, int64_t cap,
                  int32_t *label, int64_t *ncomp) {
    if (!nb || !blocked || !label || !ncomp || m < 0 || k < 1 || k > 8 || m > INT32_MAX)
        return FM_ERR_ARG;
    *ncomp = 0;
    if (m == 0) return FM_OK;
    int32_t *stack = fm_alloc((size_t)m, sizeof(int32_t), cap > 0 ? (size_t)cap : 0);
    if (!stack) return FM_ERR_LIMIT;
    for (int64_t e = 0; e < m; e++) label[e] = -1;
    int32_t comp = 0;
    int st = FM_OK;
    for (int64_t seed = 0; seed < m && st == FM_OK; seed++) {
        if (label[seed] >= 0) continue;
        int64_t top = 0;
        stack[top++] = (int32_t)seed;
        label[seed] = comp;
        while (top > 0) {
            int64_t e = stack[--top];
            for (int f = 0; f < k; f++) {
                int64_t j = nb[(int64_t)k * e + f];
                if (j < 0 || blocked[(int64_t)k * e + f]) continue;
                if (j >= m) { st = FM_ERR_ARG; top = 0; break; }
                if (label[j] >= 0) continue;
                label[j] = comp;
                stack[top++] = (int32_t)j;   /* each element is pushed once: top <= m */
            }
        }
        comp++;
    }
    free(stack);
    if (st == FM_OK) *ncomp = comp;
    return st;
}

typedef struct { int64_t key, face; } face_key;

/* the three node indices of a face in increasing order */
static inline void sort3(int32_t *x, int32_t *y, int32_t *z) {
    int32_t s;
    if (*x > *y) { s = *x; *x = *y; *y = s; }
    if (*y > *z) { s = *y; *y = *z; *z = s; }
    if (*x > *y) { s = *x; *x = *y; *y = s; }
}

static int face_key_cmp(const void *pa, const void *pb) {
    const face_key *a = pa, *b = pb;
    if (a->key != b->key) return a->key < b->key ? -1 : 1;
    return (a->face > b->face) - (a->face < b->face);
}

/* fm_tet_adjacency(tets, m, npts, faces, cap, nb): for tetrahedra 0..m-1 (4 node indices
 * each, in 0..npts-1), nb[4*t + f] = the tetrahedron sharing face f of t, whose nodes are
 * tets[4*t + faces[3*f + 0..2]] (-1 when none).  The faces are bucketed by their smallest
 * node (a counting sort, linear in m), and each bucket -- some 27 faces, thousands at a
 * node of high valence -- is sorted by its two other nodes (and the face index); equal
 * neighbours in that order are joined, as a stable sort of all the face keys would join
 * them (of three equal faces, in an invalid mesh, the middle one is joined to the one
 * before it).  Memory: 16 bytes a face and 8 a node, counted against cap bytes. */
int fm_tet_adjacency(const int32_t *tets, int64_t m, int64_t npts, const int32_t *faces,
                     int64_t cap, int64_t *nb) {
    if (!tets || !faces || !nb || m < 0 || npts < 0 || m > (INT64_MAX / 8)) return FM_ERR_ARG;
    for (int f = 0; f < 12; f++)
        if (faces[f] < 0 || faces[f] > 3) return FM_ERR_ARG;
    const int64_t nf = 4 * m;
    for (int64_t i = 0; i < nf; i++) nb[i] = -1;
    if (m == 0) return FM_OK;
    for (int64_t i = 0; i < nf; i++)
        if (tets[i] < 0 || tets[i] >= npts) return FM_ERR_ARG;
    size_t ucap = cap > 0 ? (size_t)cap : 0;
    int64_t *start = fm_alloc((size_t)npts + 1, sizeof(int64_t), ucap);
    face_key *fk = start ? fm_alloc((size_t)nf, sizeof(face_key), ucap) : NULL;
    if (!fk) { free(start); return FM_ERR_LIMIT; }
    /* nodes of face i = 4 t + f, sorted: a < b < c */
#define FACE_NODES(i, a, b, c)                                                             \
    do {                                                                                   \
        const int32_t *t_ = tets + 4 * ((i) >> 2);                                         \
        const int32_t *f_ = faces + 3 * ((i) & 3);                                         \
        (a) = t_[f_[0]]; (b) = t_[f_[1]]; (c) = t_[f_[2]];                                 \
        sort3(&(a), &(b), &(c));                                                           \
    } while (0)
    for (int64_t i = 0; i < nf; i++) {
        int32_t a, b, c;
        FACE_NODES(i, a, b, c);
        (void)b; (void)c;
        start[a + 1]++;
    }
    for (int64_t v = 0; v < npts; v++) start[v + 1] += start[v];
    for (int64_t i = 0; i < nf; i++) {          /* faces in index order per bucket */
        int32_t a, b, c;
        FACE_NODES(i, a, b, c);
        int64_t pos = start[a]++;
        fk[pos].face = i;
        fk[pos].key = (int64_t)b * npts + c;    /* the face's two other nodes */
    }
    /* start[v] is now the end of bucket v, the start of bucket v + 1 */
    int64_t lo = 0;
    for (int64_t v = 0; v < npts; v++) {
        int64_t hi = start[v];
        /* sorted by (key, face): the order a stable sort by key gives.  A bucket holds a
         * node's faces; one node of high valence (a vertex of a cone of many faces, a
         * point of the hull) holds thousands, which an insertion sort would pay for
         * quadratically */
        if (hi - lo > 32) {
            qsort(fk + lo, (size_t)(hi - lo), sizeof(face_key), face_key_cmp);
        } else {
            for (int64_t p = lo + 1; p < hi; p++) {
                face_key x = fk[p];
                int64_t q = p - 1;
                while (q >= lo && fk[q].key > x.key) { fk[q + 1] = fk[q]; q--; }
                fk[q + 1] = x;
            }
        }
        /* each face to the next equal one, then each to the one before it (which wins) */
        for (int64_t p = lo + 1; p < hi; p++)
            if (fk[p].key == fk[p - 1].key) nb[fk[p - 1].face] = fk[p].face >> 2;
        for (int64_t p = lo + 1; p < hi; p++)
            if (fk[p].key == fk[p - 1].key) nb[fk[p].face] = fk[p - 1].face >> 2;
        lo = hi;
    }
#undef FACE_NODES
    free(start);
    free(fk);
    return FM_OK;
}

/* fm_faces_present(tets, m, npts, faces, tris, nt, cap, found, tet_found): found[i] = 1
 * where triangle i (3 node indices in 0..npts-1, any order) is a face of one of the
 * tetrahedra 0..m-1 (faces as in fm_tet_adjacency), else 0; tet_found (may be NULL) the
 * other way round: tet_found[4*t + f] = 1 where face f of tetrahedron t is one of the
 * triangles.  The triangles are bucketed by their smallest node (a counting sort), and each
 * tetrahedron face looks in the bucket of its own smallest node: linear in m + nt, every
 * copy of a repeated triangle found; a face with a node past the triangles' largest is
 * skipped without a look.  Memory: 16 bytes a triangle and 8 a node, counted
 * against cap bytes. */
int fm_faces_present(const int32_t *tets, int64_t m, int64_t npts, const int32_t *faces,
                     const int32_t *tris, int64_t nt, int64_t cap, uint8_t *found,
                     uint8_t *tet_found) {
    if ((m && !tets) || (nt && (!tris || !found)) || !faces || m < 0 || nt < 0 || npts < 0 ||
        m > (INT64_MAX / 8))
        return FM_ERR_ARG;
    for (int f = 0; f < 12; f++)
        if (faces[f] < 0 || faces[f] > 3) return FM_ERR_ARG;
    for (int64_t i = 0; i < nt; i++) found[i] = 0;
    if (tet_found)
        for (int64_t i = 0; i < 4 * m; i++) tet_found[i] = 0;
    if (nt == 0 || m == 0) return FM_OK;
    for (int64_t i = 0; i < 4 * m; i++)
        if (tets[i] < 0 || tets[i] >= npts) return FM_ERR_ARG;
    int32_t tmax = 0;     /* the largest node of a triangle: a face with a larger one is none */
    for (int64_t i = 0; i < 3 * nt; i++) {
        if (tris[i] < 0 || tris[i] >= npts) return FM_ERR_ARG;
        if (tris[i] > tmax) tmax = tris[i];
    }
    size_t ucap = cap > 0 ? (size_t)cap : 0;
    int64_t *start = fm_alloc((size_t)npts + 1, sizeof(int64_t), ucap);
    face_key *tk = start ? fm_alloc((size_t)nt, sizeof(face_key), ucap) : NULL;
    if (!tk) { free(start); return FM_ERR_LIMIT; }
    for (int64_t i = 0; i < nt; i++) {
        int32_t a = tris[3 * i], b = tris[3 * i + 1], c = tris[3 * i + 2];
        sort3(&a, &b, &c);
        (void)b; (void)c;
        start[a + 1]++;
    }
    for (int64_t v = 0; v < npts; v++) start[v + 1] += start[v];
    for (int64_t i = 0; i < nt; i++) {
        int32_t a = tris[3 * i], b = tris[3 * i + 1], c = tris[3 * i + 2];
        sort3(&a, &b, &c);
        int64_t pos = start[a]++;
        tk[pos].face = i;
        tk[pos].key = (int64_t)b * npts + c;
    }
    /* start[v] is now the end of bucket v: bucket v is start[v-1] .. start[v] */
    for (int64_t t = 0; t < m; t++) {
        const int32_t *q = tets + 4 * t;
        /* a tetrahedron with two nodes past every triangle's has no face among them (the
         * mesher's volume nodes come after its surface nodes: most tetrahedra) */
        if ((q[0] > tmax) + (q[1] > tmax) + (q[2] > tmax) + (q[3] > tmax) >= 2) continue;
        for (int f = 0; f < 4; f++) {
            int32_t a = q[faces[3 * f]], b = q[faces[3 * f + 1]], c = q[faces[3 * f + 2]];
            sort3(&a, &b, &c);
            if (c > tmax) continue;
            int64_t lo = a > 0 ? start[a - 1] : 0, hi = start[a];
            if (lo == hi) continue;
            int64_t key = (int64_t)b * npts + c;
            for (int64_t p = lo; p < hi; p++)
                if (tk[p].key == key) {
                    found[tk[p].face] = 1;
                    if (tet_found) tet_found[4 * t + f] = 1;
                }
        }
    }
    free(start);
    free(tk);
    return FM_OK;
}
