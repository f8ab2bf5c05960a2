/* SPDX-License-Identifier: LGPL-2.1-or-later */
/* Exact geometric predicates: orientation and in-circle / in-sphere tests.
 *
 * Method: J. R. Shewchuk, "Adaptive Precision Floating-Point Arithmetic and Fast Robust
 * Geometric Predicates", Discrete & Computational Geometry 18 (1997) 305-363.
 *
 *   1. Each determinant is first evaluated in double precision together with its
 *      "permanent" (the same expression with every term replaced by its absolute value).
 *      A forward error analysis bounds the rounding error by K * u * permanent, where
 *      u = 2^-53 and K counts the roundings on the longest path from the input
 *      coordinates to the result (the coordinate differences included).  When |det|
 *      exceeds that bound its sign is certain: this is a semi-static filter.
 *   2. Otherwise the determinant is recomputed exactly with floating-point expansions
 *      (sums of non-overlapping doubles): Two-Sum (Knuth), Two-Product (Dekker's
 *      splitting), expansion sum and scaling (Shewchuk, sections 2.4-2.7).  The sign of an
 *      expansion is the sign of its largest component.
 *
 * A cheaper bound from the largest coordinate differences (the permanent is at most a
 * fixed multiple of their product) is tried before the permanent itself.
 * The constants K used below are at least the rounding counts of the evaluation orders
 * used here (orient2d 4, orient3d 8, incircle 11, insphere 16) plus one for the rounding of
 * the permanent itself, so the filter never certifies a wrong sign.  Assumptions:
 * IEEE-754 binary64 with round-to-nearest-even, no fused multiply-add contraction (the
 * kernels are built with -ffp-contract=off), no overflow or underflow; coordinates whose
 * magnitudes lie within about 1e-50 .. 1e50 of each other satisfy the last one.
 *
 * Conventions (used by every kernel):
 *   fm_orient2d(a,b,c)      > 0  iff  a, b, c turn counter-clockwise      det[b-a, c-a]
 *   fm_orient3d(a,b,c,d)    > 0  iff  det[b-a, c-a, d-a] > 0
 *   fm_incircle(a,b,c,d)    > 0  iff  d inside the circle of a counter-clockwise a,b,c
 *   fm_insphere(a,b,c,d,e)  > 0  iff  e inside the sphere of a positively oriented a,b,c,d
 * The exact in-sphere path needs a caller-owned workspace of FM_INSPHERE_WS doubles, so
 * that no predicate uses global or large stack storage.
 */
#ifndef FM_PREDICATES_H
#define FM_PREDICATES_H
#include <math.h>
#include <string.h>

#define FM_U 1.1102230246251565e-16 /* 2^-53, unit roundoff */
#define FM_SPLITTER 134217729.0     /* 2^27 + 1 */
#define FM_K_O2D (5.0 * FM_U)
#define FM_K_O3D (9.0 * FM_U)
#define FM_K_ICC (12.0 * FM_U)
#define FM_K_ISP (17.0 * FM_U)
/* worst-case expansion lengths of the exact in-sphere evaluation */
#define FM_INSPHERE_WS (2 * 36864 + 512)
#define FM_MAX(a, b) ((a) > (b) ? (a) : (b))

/* ---- error-free transformations ------------------------------------------------------ */

static inline void fm_two_sum(double a, double b, double *x, double *y) {
    double s = a + b, bv = s - a, av = s - bv;
    *x = s;
    *y = (a - av) + (b - bv);
}

/* requires |a| >= |b| (or a == 0) */
static inline void fm_fast_two_sum(double a, double b, double *x, double *y) {
    double s = a + b;
    *x = s;
    *y = b - (s - a);
}

static inline void fm_split(double a, double *hi, double *lo) {
    double c = FM_SPLITTER * a, big = c - a;
    *hi = c - big;
    *lo = a - *hi;
}

static inline void fm_two_prod(double a, double b, double *x, double *y) {
    double p = a * b, ah, al, bh, bl;
    fm_split(a, &ah, &al);
    fm_split(b, &bh, &bl);
    *x = p;
    *y = al * bl - (((p - ah * bh) - al * bh) - ah * bl);
}

/* ---- expansions: components in increasing magnitude, zeros eliminated ---------------- */

/* exact a - b as an expansion of at most 2 components; returns the length */
static inline int fm_ex_diff(double a, double b, double *h) {
    double x, y;
    fm_two_sum(a, -b, &x, &y);
    int n = 0;
    if (y != 0) h[n++] = y;
    if (x != 0) h[n++] = x;
    return n;
}

/* h = e + f (h must not alias e or f); returns the length (<= ne + nf) */
static int fm_ex_sum(int ne, const double *e, int nf, const double *f, double *h) {
    int i = 0, j = 0, n = 0;
    double Q, q, g0, g1;
    if (ne == 0) { memcpy(h, f, (size_t)nf * sizeof(double)); return nf; }
    if (nf == 0) { memcpy(h, e, (size_t)ne * sizeof(double)); return ne; }
#define FM_NEXT(g) do { if (j >= nf || (i < ne && fabs(e[i]) < fabs(f[j]))) (g) = e[i++]; \
                        else (g) = f[j++]; } while (0)
    FM_NEXT(g0);
    FM_NEXT(g1);
    fm_fast_two_sum(g1, g0, &Q, &q);
    if (q != 0) h[n++] = q;
    while (i < ne || j < nf) {
        FM_NEXT(g0);
        fm_two_sum(Q, g0, &Q, &q);
        if (q != 0) h[n++] = q;
    }
#undef FM_NEXT
    if (Q != 0) h[n++] = Q;
    return n;
}

/* h = b * e (h must not alias e); returns the length (<= 2 ne) */
static int fm_ex_scale(int ne, const double *e, double b, double *h) {
    int n = 0;
    double Q, hh, T, t, s;
    if (ne == 0 || b == 0) return 0;
    fm_two_prod(e[0], b, &Q, &hh);
    if (hh != 0) h[n++] = hh;
    for (int i = 1; i < ne; i++) {
        fm_two_prod(e[i], b, &T, &t);
        fm_two_sum(Q, t, &s, &hh);
        if (hh != 0) h[n++] = hh;
        fm_fast_two_sum(T, s, &Q, &hh);
        if (hh != 0) h[n++] = hh;
    }
    if (Q != 0) h[n++] = Q;
    return n;
}

static inline void fm_ex_negate(int n, double *e) {
    for (int i = 0; i < n; i++) e[i] = -e[i];
}

static inline int fm_ex_sign(int n, const double *e) {
    return n == 0 ? 0 : (e[n - 1] > 0 ? 1 : -1);
}

/* acc (length *n, capacity enough) += a * b, through scratch sc (2 na) and tmp (same
 * capacity as acc); the result is left in acc. */
static int fm_ex_addmul(int n, double *acc, int na, const double *a, int nb, const double *b,
                        double *sc, double *tmp) {
    for (int j = 0; j < nb; j++) {
        int m = fm_ex_scale(na, a, b[j], sc);
        int k = fm_ex_sum(n, acc, m, sc, tmp);
        memcpy(acc, tmp, (size_t)k * sizeof(double));
        n = k;
    }
    return n;
}

/* h = a * b for short expansions (h: 2 na nb, sc: 2 na, tmp: 2 na nb) */
static int fm_ex_mul(int na, const double *a, int nb, const double *b, double *h, double *sc,
                     double *tmp) {
    return fm_ex_addmul(0, h, na, a, nb, b, sc, tmp);
}

/* h = a*d - b*c for expansions of at most 2 components each; h holds 16 */
static int fm_ex_det2(int na, const double *a, int nd, const double *d, int nb, const double *b,
                      int nc, const double *c, double *h) {
    double p[8], q[8], sc[4], tmp[8];
    int np_ = fm_ex_mul(na, a, nd, d, p, sc, tmp);
    int nq = fm_ex_mul(nb, b, nc, c, q, sc, tmp);
    fm_ex_negate(nq, q);
    return fm_ex_sum(np_, p, nq, q, h);
}

/* determinant of the 3x3 matrix of rows r0, r1, r2; r[k][i] is an expansion of at most 2
 * components with length n[k][i]; h holds 192 */
static int fm_ex_det3(double r[3][3][2], int n[3][3], double *h) {
    double m[3][16], t[3][64], s[128], sc[32];
    int nm[3], nt[3];
    /* minors of rows 1, 2 */
    nm[0] = fm_ex_det2(n[1][1], r[1][1], n[2][2], r[2][2], n[1][2], r[1][2], n[2][1], r[2][1], m[0]);
    nm[1] = fm_ex_det2(n[1][0], r[1][0], n[2][2], r[2][2], n[1][2], r[1][2], n[2][0], r[2][0], m[1]);
    nm[2] = fm_ex_det2(n[1][0], r[1][0], n[2][1], r[2][1], n[1][1], r[1][1], n[2][0], r[2][0], m[2]);
    for (int k = 0; k < 3; k++) {
        double tmp[64];
        nt[k] = fm_ex_mul(nm[k], m[k], n[0][k], r[0][k], t[k], sc, tmp);
    }
    fm_ex_negate(nt[1], t[1]);
    int ns = fm_ex_sum(nt[0], t[0], nt[1], t[1], s);
    return fm_ex_sum(ns, s, nt[2], t[2], h);
}

/* ---- orient2d ------------------------------------------------------------------------ */

static int fm_orient2d_exact(const double *a, const double *b, const double *c) {
    double u[2][2], v[2][2], h[16];
    int nu[2], nv[2];
    for (int k = 0; k < 2; k++) {
        nu[k] = fm_ex_diff(b[k], a[k], u[k]);
        nv[k] = fm_ex_diff(c[k], a[k], v[k]);
    }
    int n = fm_ex_det2(nu[0], u[0], nv[1], v[1], nu[1], u[1], nv[0], v[0], h);
    return fm_ex_sign(n, h);
}

static inline int fm_orient2d(const double *a, const double *b, const double *c) {
    double l = (b[0] - a[0]) * (c[1] - a[1]), r = (b[1] - a[1]) * (c[0] - a[0]);
    double det = l - r, bound = FM_K_O2D * (fabs(l) + fabs(r));
    if (det > bound) return 1;
    if (-det > bound) return -1;
    return fm_orient2d_exact(a, b, c);
}

/* ---- orient3d ------------------------------------------------------------------------ */

static int fm_orient3d_exact(const double *a, const double *b, const double *c, const double *d) {
    double r[3][3][2], h[192];
    int n[3][3];
    for (int k = 0; k < 3; k++) {
        n[0][k] = fm_ex_diff(b[k], a[k], r[0][k]);
        n[1][k] = fm_ex_diff(c[k], a[k], r[1][k]);
        n[2][k] = fm_ex_diff(d[k], a[k], r[2][k]);
    }
    return fm_ex_sign(fm_ex_det3(r, n, h), h);
}

/* the axis along which the four points have exactly the same coordinate (they lie in one
 * axis-aligned plane, so their orientation is exactly 0), or -1: the common case of the
 * exact path (nodes on the planar faces of a part), answered without expansions */
static inline int fm_common_axis(const double *a, const double *b, const double *c,
                                 const double *d) {
    for (int k = 0; k < 3; k++)
        if (a[k] == b[k] && a[k] == c[k] && a[k] == d[k]) return k;
    return -1;
}

static inline int fm_orient3d(const double *a, const double *b, const double *c, const double *d) {
    double ux = b[0] - a[0], uy = b[1] - a[1], uz = b[2] - a[2];
    double vx = c[0] - a[0], vy = c[1] - a[1], vz = c[2] - a[2];
    double wx = d[0] - a[0], wy = d[1] - a[1], wz = d[2] - a[2];
    double p1 = vy * wz, p2 = vz * wy, p3 = vx * wz, p4 = vz * wx, p5 = vx * wy, p6 = vy * wx;
    double det = ux * (p1 - p2) - uy * (p3 - p4) + uz * (p5 - p6);
    double perm = fabs(ux) * (fabs(p1) + fabs(p2)) + fabs(uy) * (fabs(p3) + fabs(p4)) +
                  fabs(uz) * (fabs(p5) + fabs(p6));
    double bound = FM_K_O3D * perm;
    if (det > bound) return 1;
    if (-det > bound) return -1;
    if (fm_common_axis(a, b, c, d) >= 0) return 0;
    return fm_orient3d_exact(a, b, c, d);
}

/* ---- incircle ------------------------------------------------------------------------ */

static int fm_incircle_exact(const double *a, const double *b, const double *c, const double *d) {
    /* rows (x, y, x^2 + y^2) of a - d, b - d, c - d; det = aw*|b c| - bw*|a c| + cw*|a b| */
    double x[3][2][2], w[3][16], m[3][16], acc[1536], tmp[1536], sc[64];
    int nx[3][2], nw[3], nm[3], n = 0;
    const double *p[3] = { a, b, c };
    for (int k = 0; k < 3; k++) {
        double s0[8], s1[8], scr[4], t8[8];
        for (int i = 0; i < 2; i++) nx[k][i] = fm_ex_diff(p[k][i], d[i], x[k][i]);
        int n0 = fm_ex_mul(nx[k][0], x[k][0], nx[k][0], x[k][0], s0, scr, t8);
        int n1 = fm_ex_mul(nx[k][1], x[k][1], nx[k][1], x[k][1], s1, scr, t8);
        nw[k] = fm_ex_sum(n0, s0, n1, s1, w[k]);
    }
    /* |b c|, |a c|, |a b| */
    int pr[3][2] = { { 1, 2 }, { 0, 2 }, { 0, 1 } };
    for (int k = 0; k < 3; k++) {
        int i = pr[k][0], j = pr[k][1];
        nm[k] = fm_ex_det2(nx[i][0], x[i][0], nx[j][1], x[j][1], nx[i][1], x[i][1], nx[j][0], x[j][0], m[k]);
        if (k == 1) fm_ex_negate(nm[k], m[k]);
    }
    for (int k = 0; k < 3; k++) n = fm_ex_addmul(n, acc, nm[k], m[k], nw[k], w[k], sc, tmp);
    return fm_ex_sign(n, acc);
}

/* the double-precision in-circle determinant alone, with the expression tree of
 * fm_incircle_sb (so its static bound holds), for callers that apply that bound themselves */
static inline double fm_incircle_fast(const double *a, const double *b, const double *c, const double *d) {
    double ax = a[0] - d[0], ay = a[1] - d[1], bx = b[0] - d[0], by = b[1] - d[1];
    double cx = c[0] - d[0], cy = c[1] - d[1];
    double aw = ax * ax + ay * ay, bw = bx * bx + by * by, cw = cx * cx + cy * cy;
    double p1 = bx * cy, p2 = by * cx, p3 = ax * cy, p4 = ay * cx, p5 = ax * by, p6 = ay * bx;
    return aw * (p1 - p2) - bw * (p3 - p4) + cw * (p5 - p6);
}

static inline int fm_incircle_sb(const double *a, const double *b, const double *c, const double *d,
                                 double sb) {
    double ax = a[0] - d[0], ay = a[1] - d[1], bx = b[0] - d[0], by = b[1] - d[1];
    double cx = c[0] - d[0], cy = c[1] - d[1];
    double aw = ax * ax + ay * ay, bw = bx * bx + by * by, cw = cx * cx + cy * cy;
    double p1 = bx * cy, p2 = by * cx, p3 = ax * cy, p4 = ay * cx, p5 = ax * by, p6 = ay * bx;
    double det = aw * (p1 - p2) - bw * (p3 - p4) + cw * (p5 - p6);
    if (det > sb) return 1;
    if (-det > sb) return -1;
    {
        /* cheap first bound: the permanent is at most 6 X Y (X^2 + Y^2) */
        double X = FM_MAX(FM_MAX(fabs(ax), fabs(bx)), fabs(cx)), Y = FM_MAX(FM_MAX(fabs(ay), fabs(by)), fabs(cy));
        double cheap = (6.0 * FM_K_ICC * (1.0 + 16.0 * FM_U)) * (X * Y) * (X * X + Y * Y);
        if (det > cheap) return 1;
        if (-det > cheap) return -1;
    }
    double perm = aw * (fabs(p1) + fabs(p2)) + bw * (fabs(p3) + fabs(p4)) + cw * (fabs(p5) + fabs(p6));
    double bound = FM_K_ICC * perm;
    if (det > bound) return 1;
    if (-det > bound) return -1;
    return fm_incircle_exact(a, b, c, d);
}

static inline int fm_incircle(const double *a, const double *b, const double *c, const double *d) {
    return fm_incircle_sb(a, b, c, d, INFINITY);
}

/* ---- insphere ------------------------------------------------------------------------ */

static int fm_insphere_exact(const double *a, const double *b, const double *c, const double *d,
                             const double *e, double *ws) {
    /* rows (x, y, z, x^2+y^2+z^2) of a-e .. d-e; the result is minus the 4x4 determinant:
     * -det = aw*|b c d| - bw*|a c d| + cw*|a b d| - dw*|a b c| */
    double x[4][3][2], w[4][24], m[4][192], sc[64];
    int nx[4][3], nw[4], nm[4], n = 0;
    const double *p[4] = { a, b, c, d };
    double *acc = ws, *tmp = ws + 36864, *sc2 = ws + 2 * 36864;
    for (int k = 0; k < 4; k++) {
        double s[3][8], t16[16], scr[4], t8[8];
        for (int i = 0; i < 3; i++) nx[k][i] = fm_ex_diff(p[k][i], e[i], x[k][i]);
        int ns[3];
        for (int i = 0; i < 3; i++)
            ns[i] = fm_ex_mul(nx[k][i], x[k][i], nx[k][i], x[k][i], s[i], scr, t8);
        int n01 = fm_ex_sum(ns[0], s[0], ns[1], s[1], t16);
        nw[k] = fm_ex_sum(n01, t16, ns[2], s[2], w[k]);
    }
    int rows[4][3] = { { 1, 2, 3 }, { 0, 2, 3 }, { 0, 1, 3 }, { 0, 1, 2 } };
    for (int k = 0; k < 4; k++) {
        double r[3][3][2];
        int nr[3][3];
        for (int i = 0; i < 3; i++)
            for (int j = 0; j < 3; j++) {
                nr[i][j] = nx[rows[k][i]][j];
                memcpy(r[i][j], x[rows[k][i]][j], sizeof(double) * 2);
            }
        nm[k] = fm_ex_det3(r, nr, m[k]);
        if (k & 1) fm_ex_negate(nm[k], m[k]);
    }
    (void)sc;
    for (int k = 0; k < 4; k++) n = fm_ex_addmul(n, acc, nm[k], m[k], nw[k], w[k], sc2, tmp);
    return fm_ex_sign(n, acc);
}

/* a bound valid for every in-sphere evaluation whose coordinate differences are at most
 * X, Y, Z in absolute value (e.g. the extents of the bounding box of all the points): a
 * static filter, one comparison per test */
static inline double fm_insphere_static_bound(double X, double Y, double Z) {
    return (24.0 * FM_K_ISP * (1.0 + 32.0 * FM_U)) * (X * Y * Z) * (X * X + Y * Y + Z * Z);
}

static inline double fm_incircle_static_bound(double X, double Y) {
    return (6.0 * FM_K_ICC * (1.0 + 32.0 * FM_U)) * (X * Y) * (X * X + Y * Y);
}

#if defined(__SSE2__)
#include <emmintrin.h>
/* The double-precision in-sphere determinant, evaluated two lanes at a time (SSE2, part of
 * every x86-64).  The expression tree -- hence every rounding -- is the one of the scalar
 * code in fm_insphere_sb below, so the same error bounds hold.  Returns the determinant. */
static inline double fm_insphere_det_sse2(const double *a, const double *b, const double *c,
                                          const double *d, const double *e) {
    __m128d E = _mm_loadu_pd(e), ez = _mm_set1_pd(e[2]);
    __m128d A = _mm_sub_pd(_mm_loadu_pd(a), E), B = _mm_sub_pd(_mm_loadu_pd(b), E);
    __m128d C = _mm_sub_pd(_mm_loadu_pd(c), E), D = _mm_sub_pd(_mm_loadu_pd(d), E);
    __m128d Zab = _mm_sub_pd(_mm_set_pd(b[2], a[2]), ez), Zcd = _mm_sub_pd(_mm_set_pd(d[2], c[2]), ez);
    /* [ab, ac] = [ax, ax] * [by, cy] - [bx, cx] * [ay, ay] */
    __m128d ab_ac = _mm_sub_pd(_mm_mul_pd(_mm_unpacklo_pd(A, A), _mm_unpackhi_pd(B, C)),
                               _mm_mul_pd(_mm_unpacklo_pd(B, C), _mm_unpackhi_pd(A, A)));
    /* [ad, bc] = [ax, bx] * [dy, cy] - [dx, cx] * [ay, by] */
    __m128d ad_bc = _mm_sub_pd(_mm_mul_pd(_mm_unpacklo_pd(A, B), _mm_unpackhi_pd(D, C)),
                               _mm_mul_pd(_mm_unpacklo_pd(D, C), _mm_unpackhi_pd(A, B)));
    /* [bd, cd] = [bx, cx] * [dy, dy] - [dx, dx] * [by, cy] */
    __m128d bd_cd = _mm_sub_pd(_mm_mul_pd(_mm_unpacklo_pd(B, C), _mm_unpackhi_pd(D, D)),
                               _mm_mul_pd(_mm_unpacklo_pd(D, D), _mm_unpackhi_pd(B, C)));
    __m128d az2 = _mm_unpacklo_pd(Zab, Zab), bz2 = _mm_unpackhi_pd(Zab, Zab);
    __m128d cz2 = _mm_unpacklo_pd(Zcd, Zcd), dz2 = _mm_unpackhi_pd(Zcd, Zcd);
    __m128d cd2 = _mm_unpackhi_pd(bd_cd, bd_cd);
    /* [bcd, acd] = [bz, az] * [cd, cd] - [cz, cz] * [bd, ad] + [dz, dz] * [bc, ac] */
    __m128d bz_az = _mm_shuffle_pd(Zab, Zab, 1);
    __m128d bd_ad = _mm_unpacklo_pd(bd_cd, ad_bc), bc_ac = _mm_unpackhi_pd(ad_bc, ab_ac);
    __m128d m1 = _mm_add_pd(_mm_sub_pd(_mm_mul_pd(bz_az, cd2), _mm_mul_pd(cz2, bd_ad)),
                            _mm_mul_pd(dz2, bc_ac));
    /* [abd, abc] = [az, az] * [bd, bc] - [bz, bz] * [ad, ac] + [dz, cz] * [ab, ab] */
    __m128d bd_bc = _mm_unpacklo_pd(bd_cd, _mm_unpackhi_pd(ad_bc, ad_bc));
    __m128d ad_ac = _mm_unpacklo_pd(ad_bc, _mm_unpackhi_pd(ab_ac, ab_ac));
    __m128d dz_cz = _mm_shuffle_pd(Zcd, Zcd, 1), ab2 = _mm_unpacklo_pd(ab_ac, ab_ac);
    __m128d m2 = _mm_add_pd(_mm_sub_pd(_mm_mul_pd(az2, bd_bc), _mm_mul_pd(bz2, ad_ac)),
                            _mm_mul_pd(dz_cz, ab2));
    /* lifts [aw, bw], [cw, dw] = x^2 + y^2 + z^2 */
    __m128d xab = _mm_unpacklo_pd(A, B), yab = _mm_unpackhi_pd(A, B);
    __m128d xcd = _mm_unpacklo_pd(C, D), ycd = _mm_unpackhi_pd(C, D);
    __m128d wab = _mm_add_pd(_mm_add_pd(_mm_mul_pd(xab, xab), _mm_mul_pd(yab, yab)), _mm_mul_pd(Zab, Zab));
    __m128d wcd = _mm_add_pd(_mm_add_pd(_mm_mul_pd(xcd, xcd), _mm_mul_pd(ycd, ycd)), _mm_mul_pd(Zcd, Zcd));
    /* det = (aw*bcd - bw*acd) + (cw*abd - dw*abc) */
    __m128d p1 = _mm_mul_pd(wab, m1), p2 = _mm_mul_pd(wcd, m2);
    __m128d q1 = _mm_sub_sd(p1, _mm_unpackhi_pd(p1, p1)), q2 = _mm_sub_sd(p2, _mm_unpackhi_pd(p2, p2));
    return _mm_cvtsd_f64(_mm_add_sd(q1, q2));
}

#else
/* the same determinant in scalar code, same expression tree */
static inline double fm_insphere_det_sse2(const double *a, const double *b, const double *c,
                                          const double *d, const double *e) {
    double ax = a[0] - e[0], ay = a[1] - e[1], az = a[2] - e[2];
    double bx = b[0] - e[0], by = b[1] - e[1], bz = b[2] - e[2];
    double cx = c[0] - e[0], cy = c[1] - e[1], cz = c[2] - e[2];
    double dx = d[0] - e[0], dy = d[1] - e[1], dz = d[2] - e[2];
    double ab = ax * by - bx * ay, ac = ax * cy - cx * ay, ad = ax * dy - dx * ay;
    double bc = bx * cy - cx * by, bd = bx * dy - dx * by, cd = cx * dy - dx * cy;
    double bcd = bz * cd - cz * bd + dz * bc, acd3 = az * cd - cz * ad + dz * ac;
    double abd3 = az * bd - bz * ad + dz * ab, abc = az * bc - bz * ac + cz * ab;
    double aw = ax * ax + ay * ay + az * az, bw = bx * bx + by * by + bz * bz;
    double cw = cx * cx + cy * cy + cz * cz, dw = dx * dx + dy * dy + dz * dz;
    return (aw * bcd - bw * acd3) + (cw * abd3 - dw * abc);
}
#endif
/* fm_insphere_fast(...): the double-precision determinant alone, for callers that apply
 * their own static bound and call fm_insphere_sb only when it is inconclusive */
#define fm_insphere_fast fm_insphere_det_sse2

/* in-sphere test with a static bound sb first (INFINITY for none) */
static inline int fm_insphere_sb(const double *a, const double *b, const double *c, const double *d,
                                 const double *e, double sb, double *ws) {
#if defined(__SSE2__)
    {
        double det0 = fm_insphere_det_sse2(a, b, c, d, e);
        if (det0 > sb) return 1;
        if (-det0 > sb) return -1;
    }
#endif
    double ax = a[0] - e[0], ay = a[1] - e[1], az = a[2] - e[2];
    double bx = b[0] - e[0], by = b[1] - e[1], bz = b[2] - e[2];
    double cx = c[0] - e[0], cy = c[1] - e[1], cz = c[2] - e[2];
    double dx = d[0] - e[0], dy = d[1] - e[1], dz = d[2] - e[2];
    /* 2x2 minors of the (x, y) columns */
    double ab = ax * by - bx * ay, ac = ax * cy - cx * ay, ad = ax * dy - dx * ay;
    double bc = bx * cy - cx * by, bd = bx * dy - dx * by, cd = cx * dy - dx * cy;
    double bcd = bz * cd - cz * bd + dz * bc, acd3 = az * cd - cz * ad + dz * ac;
    double abd3 = az * bd - bz * ad + dz * ab, abc = az * bc - bz * ac + cz * ab;
    double aw = ax * ax + ay * ay + az * az, bw = bx * bx + by * by + bz * bz;
    double cw = cx * cx + cy * cy + cz * cz, dw = dx * dx + dy * dy + dz * dz;
    double det = (aw * bcd - bw * acd3) + (cw * abd3 - dw * abc);
    if (det > sb) return 1;
    if (-det > sb) return -1;
    {
        /* cheap first bound: with |x| <= X, |y| <= Y, |z| <= Z over the four rows the
         * permanent is at most 24 X Y Z (X^2 + Y^2 + Z^2) */
        double X = FM_MAX(FM_MAX(fabs(ax), fabs(bx)), FM_MAX(fabs(cx), fabs(dx)));
        double Y = FM_MAX(FM_MAX(fabs(ay), fabs(by)), FM_MAX(fabs(cy), fabs(dy)));
        double Z = FM_MAX(FM_MAX(fabs(az), fabs(bz)), FM_MAX(fabs(cz), fabs(dz)));
        double cheap = (24.0 * FM_K_ISP * (1.0 + 16.0 * FM_U)) * (X * Y * Z) * (X * X + Y * Y + Z * Z);
        if (det > cheap) return 1;
        if (-det > cheap) return -1;
    }
    double aab = fabs(ax * by) + fabs(bx * ay), aac = fabs(ax * cy) + fabs(cx * ay);
    double aad = fabs(ax * dy) + fabs(dx * ay), abc_ = fabs(bx * cy) + fabs(cx * by);
    double abd = fabs(bx * dy) + fabs(dx * by), acd = fabs(cx * dy) + fabs(dx * cy);
    /* 3x3 minors |p q r| = pz*|q r| - qz*|p r| + rz*|p q| */
    double pbcd = fabs(bz) * acd + fabs(cz) * abd + fabs(dz) * abc_;
    double pacd = fabs(az) * acd + fabs(cz) * aad + fabs(dz) * aac;
    double pabd = fabs(az) * abd + fabs(bz) * aad + fabs(dz) * aab;
    double pabc = fabs(az) * abc_ + fabs(bz) * aac + fabs(cz) * aab;
    double perm = (aw * pbcd + bw * pacd) + (cw * pabd + dw * pabc);
    double bound = FM_K_ISP * perm;
    if (det > bound) return 1;
    if (-det > bound) return -1;
    return fm_insphere_exact(a, b, c, d, e, ws);
}

static inline int fm_insphere(const double *a, const double *b, const double *c, const double *d,
                              const double *e, double *ws) {
    return fm_insphere_sb(a, b, c, d, e, INFINITY, ws);
}

#endif
