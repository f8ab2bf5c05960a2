/* SPDX-License-Identifier: LGPL-2.1-or-later */
/* Tetrahedron geometry shared by the smoothing and optimisation kernels.
 *
 * Tetrahedra are in SMESH orientation: (p1-p0) x (p2-p0) . (p3-p0) < 0 for a valid one;
 * fm_vol6 returns six times the volume with the sign flipped, so positive means valid.
 *
 * The quality that drives smoothing and flips is the smallest sine of the six dihedral
 * angles, scaled so that the regular tetrahedron scores 1:
 *     sin(theta_e) = 3 V l_e / (2 A_f A_g)      (f, g: the two faces at edge e)
 * It penalises small and large dihedral angles alike (slivers, caps, needles with flat
 * angles) and is negative for inverted elements.  Only static inline functions: no state.
 */
#ifndef FM_TETGEOM_H
#define FM_TETGEOM_H
#include <math.h>
#include <stdint.h>

#define FM_SIN_REG 0.94280904158206336587 /* sin(acos(1/3)) = 2 sqrt(2) / 3 */

static inline double fm_vol6(const double *p0, const double *p1, const double *p2, const double *p3) {
    double ax = p1[0] - p0[0], ay = p1[1] - p0[1], az = p1[2] - p0[2];
    double bx = p2[0] - p0[0], by = p2[1] - p0[1], bz = p2[2] - p0[2];
    double cx = p3[0] - p0[0], cy = p3[1] - p0[1], cz = p3[2] - p0[2];
    return -((ay * bz - az * by) * cx + (az * bx - ax * bz) * cy + (ax * by - ay * bx) * cz);
}

/* twice the area of triangle (a, b, c) */
static inline double fm_area2(const double *a, const double *b, const double *c) {
    double ux = b[0] - a[0], uy = b[1] - a[1], uz = b[2] - a[2];
    double vx = c[0] - a[0], vy = c[1] - a[1], vz = c[2] - a[2];
    double nx = uy * vz - uz * vy, ny = uz * vx - ux * vz, nz = ux * vy - uy * vx;
    return sqrt(nx * nx + ny * ny + nz * nz);
}

static inline double fm_dist(const double *a, const double *b) {
    double x = b[0] - a[0], y = b[1] - a[1], z = b[2] - a[2];
    return sqrt(x * x + y * y + z * z);
}

/* squared length of the cross product (b-a) x (c-a): four times the squared area */
static inline double fm_area2sq(const double *a, const double *b, const double *c) {
    double ux = b[0] - a[0], uy = b[1] - a[1], uz = b[2] - a[2];
    double vx = c[0] - a[0], vy = c[1] - a[1], vz = c[2] - a[2];
    double nx = uy * vz - uz * vy, ny = uz * vx - ux * vz, nz = ux * vy - uy * vx;
    return nx * nx + ny * ny + nz * nz;
}

static inline double fm_dist2(const double *a, const double *b) {
    double x = b[0] - a[0], y = b[1] - a[1], z = b[2] - a[2];
    return x * x + y * y + z * z;
}

/* scaled minimum dihedral sine; <= 0 for flat or inverted tetrahedra.  Edge (i,j) lies on
 * the faces opposite the two other vertices; with doubled areas a = 2A and v6 = 6V,
 *     sin = 3 (v6/6) l / (2 (a_f/2)(a_g/2)) = v6 l / (a_f a_g),
 * evaluated squared so that one square root serves the six edges. */
static inline double fm_tet_quality(const double *p0, const double *p1, const double *p2, const double *p3) {
    double v6 = fm_vol6(p0, p1, p2, p3);
    if (!(v6 > 0)) return v6 < 0 ? -1.0 : 0.0;
    double A0 = fm_area2sq(p1, p2, p3), A1 = fm_area2sq(p0, p2, p3);
    double A2 = fm_area2sq(p0, p1, p3), A3 = fm_area2sq(p0, p1, p2);
    if (!(A0 > 0 && A1 > 0 && A2 > 0 && A3 > 0)) return 0.0;
    /* compare l^2 / (a_f^2 a_g^2) across edges: multiply through by A0 A1 A2 A3 */
    double m, s;
    m = fm_dist2(p0, p1) * A0 * A1;            /* edge 01: faces 2, 3 */
    s = fm_dist2(p1, p2) * A1 * A2; if (s < m) m = s;  /* 12: faces 0, 3 */
    s = fm_dist2(p0, p2) * A0 * A2; if (s < m) m = s;  /* 02: faces 1, 3 */
    s = fm_dist2(p0, p3) * A0 * A3; if (s < m) m = s;  /* 03: faces 1, 2 */
    s = fm_dist2(p1, p3) * A1 * A3; if (s < m) m = s;  /* 13: faces 0, 2 */
    s = fm_dist2(p2, p3) * A2 * A3; if (s < m) m = s;  /* 23: faces 0, 1 */
    double sin2 = v6 * v6 * m / (A0 * A1 * A2 * A3);
    return sqrt(sin2) / FM_SIN_REG;
}

static inline double fm_tet_quality_idx(const double *xyz, const int32_t *t) {
    return fm_tet_quality(xyz + 3 * (int64_t)t[0], xyz + 3 * (int64_t)t[1],
                          xyz + 3 * (int64_t)t[2], xyz + 3 * (int64_t)t[3]);
}
#endif
