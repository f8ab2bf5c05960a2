/* SPDX-License-Identifier: LGPL-2.1-or-later */
/* The perturbed 2-D orientation and the ray-triangle crossing behind the ray-parity IN/OUT
 * tests (inout.c, nodes.c).
 *
 * orient(a, b, p) with the query p symbolically perturbed by (eps, eps^2).  An edge is always
 * evaluated with its endpoints in lexicographic order, so the two triangles sharing it see
 * exactly opposite signs and a ray through an edge or vertex is counted once.  Returns 0
 * only when a == b. */
#ifndef FM_RAY_H
#define FM_RAY_H

typedef struct { double u, v; } P2;

static inline int fm_lexless2(P2 a, P2 b) { return a.u < b.u || (a.u == b.u && a.v < b.v); }

static inline int fm_orient_pert2(P2 a, P2 b, P2 p) {
    int flip = 0;
    if (fm_lexless2(b, a)) { P2 t = a; a = b; b = t; flip = 1; }
    double d = (b.u - a.u) * (p.v - a.v) - (b.v - a.v) * (p.u - a.u);
    int s;
    if (d > 0) s = 1;
    else if (d < 0) s = -1;
    else {
        double c1 = -(b.v - a.v);  /* coefficient of eps */
        double c2 = (b.u - a.u);   /* coefficient of eps^2 */
        s = c1 > 0 ? 1 : c1 < 0 ? -1 : (c2 > 0 ? 1 : c2 < 0 ? -1 : 0);
    }
    return flip ? -s : s;
}

/* 1 when the ray from p (in the projection plane) along +axis crosses the triangle a, b, c
 * (projected to a2, b2, c2; ha, hb, hc their heights along the axis) above height hp:
 * inside by the perturbed orientations, the crossing height by barycentric weights (the
 * sub-areas opposite each vertex) */
static inline int fm_ray_crosses(P2 a2, P2 b2, P2 c2, P2 p, double ha, double hb, double hc,
                                 double hp) {
    int s0 = fm_orient_pert2(a2, b2, p), s1 = fm_orient_pert2(b2, c2, p), s2 = fm_orient_pert2(c2, a2, p);
    if (s0 == 0 || s0 != s1 || s1 != s2) return 0;
    double wa = (b2.u - p.u) * (c2.v - p.v) - (b2.v - p.v) * (c2.u - p.u);
    double wb = (c2.u - p.u) * (a2.v - p.v) - (c2.v - p.v) * (a2.u - p.u);
    double wc = (a2.u - p.u) * (b2.v - p.v) - (a2.v - p.v) * (b2.u - p.u);
    double w = wa + wb + wc;
    if (w == 0) return 0;
    return (wa * ha + wb * hb + wc * hc) / w > hp;
}
#endif
