# SPDX-License-Identifier: LGPL-2.1-or-later
"""Element quality measures, defined the way Gmsh and Netgen users read them.

Every function takes ``nodes`` (N, 3) and an element array in the SMESH node order of
``core.mesh`` and returns one value (or one row) per element.  Only the corner nodes are
used, except by the ``*_jacobian_ratios`` functions of second-order elements.

Tetrahedra (V signed volume, positive for SMESH-oriented elements; l_e the six edge
lengths; S the sum of the four face areas; r = 3|V|/S the inradius; R the circumradius):

  dihedral angles   the six interior angles between the two faces at each edge
  SICN              signed inverse condition number, as Gmsh's minSICN: with S = A W^-1 the
                    Jacobian of the map from the regular tetrahedron (A, W: the edge
                    matrices of the element and of the regular one),
                        SICN = 3 / (|S|_F |S^-1|_F).
                    Since |S|_F^2 = sum_e l_e^2 / 2 and |S^-1|_F^2 = sum_f A_f^2 / (18 V^2)
                    (A_f the face areas), for a straight tetrahedron
                        SICN = 18 V / sqrt(sum_e l_e^2 * sum_f A_f^2),
                    1 for the regular tetrahedron, -> 0 for slivers, needles and caps,
                    negative when inverted.  (Checked against gmsh 4.15's
                    getElementQualities(..., "minSICN").)
  gamma             Gmsh's gamma = 3 r / R (signed by V), 1 for the regular tetrahedron;
                    R = sqrt((aA+bB+cC)(aA+bB-cC)(aA-bB+cC)(-aA+bB+cC)) / (24 |V|) with
                    aA, bB, cC the products of the lengths of opposite edges.
  radius ratio      R / (3 r), the Verdict convention: 1 for the regular tetrahedron and
                    growing without bound as the element degenerates (1 / |gamma|).

Triangles and quadrilaterals (a, b the two edges leaving a corner, n the unit normal of
the element):

  angles            corner angles in degrees
  aspect ratio      triangle: l_max (l_1 + l_2 + l_3) / (4 sqrt(3) A), 1 when equilateral;
                    quad: longest edge / shortest edge, 1 for a square (or rhombus)
  scaled Jacobian   min over the corners of (a x b).n / (|a||b|), times 2/sqrt(3) for
                    triangles, so that the equilateral triangle and the square give 1
  SICN              triangle: sign * 4 sqrt(3) A / sum l^2 (Gmsh's 2 det(J)/|J|_F^2 from the
                    equilateral triangle); quad: min over the corners of
                    2 (a x b).n / (|a|^2 + |b|^2), Gmsh's formula at the corners.

Second-order elements (tetra10, tria6, quad8): the determinant of the Jacobian of the
curved map at sample points (corners, mid-side nodes, centre), divided by that of the
straight element: 1 for straight-sided elements, <= 0 where the curving folds the element.
"""
import math

import numpy as np

from .topology import LINEAR, TET_EDGES

_SQRT3 = math.sqrt(3.0)


def _dot(a, b):
    return np.einsum("ij,ij->i", a, b)


def _norm(a):
    return np.sqrt(_dot(a, a))


def tet_volumes(nodes, tets):
    """Signed volumes, positive for SMESH-oriented tetrahedra (see core.mesh)."""
    p = nodes[tets[:, :4]]
    a, b, c = p[:, 1] - p[:, 0], p[:, 2] - p[:, 0], p[:, 3] - p[:, 0]
    # a x b by components (np.cross's own arithmetic, without its copies)
    n = np.empty_like(a)
    np.subtract(a[:, 1] * b[:, 2], a[:, 2] * b[:, 1], out=n[:, 0])
    np.subtract(a[:, 2] * b[:, 0], a[:, 0] * b[:, 2], out=n[:, 1])
    np.subtract(a[:, 0] * b[:, 1], a[:, 1] * b[:, 0], out=n[:, 2])
    return -np.einsum("ij,ij->i", n, c) / 6.0


def surface_areas(nodes, elems):
    p = nodes[elems]
    if elems.shape[1] == 3:
        return 0.5 * np.linalg.norm(np.cross(p[:, 1] - p[:, 0], p[:, 2] - p[:, 0]), axis=1)
    return 0.5 * np.linalg.norm(np.cross(p[:, 2] - p[:, 0], p[:, 3] - p[:, 1]), axis=1)


def tet_dihedral_angles(nodes, tets):
    """(M, 6) interior dihedral angles in degrees, one per edge of TET_EDGES."""
    p = nodes[tets[:, :4]]
    out = np.empty((len(tets), 6))
    for k, (i, j) in enumerate(TET_EDGES):
        o = [m for m in range(4) if m not in (i, j)]
        e = p[:, j] - p[:, i]
        e /= np.linalg.norm(e, axis=1, keepdims=True) + 1e-300
        u = p[:, o[0]] - p[:, i]
        v = p[:, o[1]] - p[:, i]
        u -= np.einsum("ij,ij->i", u, e)[:, None] * e
        v -= np.einsum("ij,ij->i", v, e)[:, None] * e
        cosang = np.einsum("ij,ij->i", u, v) / (np.linalg.norm(u, axis=1) * np.linalg.norm(v, axis=1) + 1e-300)
        out[:, k] = np.degrees(np.arccos(np.clip(cosang, -1, 1)))
    return out


def _tet_parts(nodes, tets, face_sq=False):
    """Signed volume, squared edge lengths (TET_EDGES order), face-area sum (and the sum
    of squared face areas with *face_sq*)."""
    p = nodes[tets[:, :4]]
    vol = tet_volumes(nodes, tets)
    l2 = np.stack([_dot(p[:, j] - p[:, i], p[:, j] - p[:, i]) for i, j in TET_EDGES], axis=1)
    s = np.zeros(len(tets))
    s2 = np.zeros(len(tets))
    for f in ((0, 1, 2), (0, 1, 3), (0, 2, 3), (1, 2, 3)):
        c = np.cross(p[:, f[1]] - p[:, f[0]], p[:, f[2]] - p[:, f[0]])
        c2 = 0.25 * _dot(c, c)
        s += np.sqrt(c2)
        s2 += c2
    return (vol, l2, s, s2) if face_sq else (vol, l2, s)


def tet_sicn(nodes, tets):
    """Gmsh's SICN of straight tetrahedra: 18 V / sqrt(sum l^2 * sum A_f^2)."""
    vol, l2, _, a2 = _tet_parts(nodes, tets, face_sq=True)
    den = np.sqrt(l2.sum(axis=1) * a2)
    with np.errstate(divide="ignore", invalid="ignore"):
        return np.where(den > 0, 18.0 * vol / den, 0.0)


def tet_circumradius(nodes, tets):
    vol, l2, _ = _tet_parts(nodes, tets)
    return _circumradius(vol, l2)


def _circumradius(vol, l2):
    # opposite edge pairs in TET_EDGES order (01 12 02 03 13 23): 01-23, 02-13, 03-12
    aA = np.sqrt(l2[:, 0] * l2[:, 5])
    bB = np.sqrt(l2[:, 2] * l2[:, 4])
    cC = np.sqrt(l2[:, 3] * l2[:, 1])
    w = (aA + bB + cC) * (aA + bB - cC) * (aA - bB + cC) * (-aA + bB + cC)
    with np.errstate(divide="ignore", invalid="ignore"):
        r = np.sqrt(np.maximum(w, 0.0)) / (24.0 * np.abs(vol))
    # w <= 0: four (nearly) co-planar points, R undetermined (Gmsh scores gamma 0)
    return np.where((np.abs(vol) > 0) & (w > 0), r, np.inf)


def tet_inradius(nodes, tets):
    vol, _, s = _tet_parts(nodes, tets)
    with np.errstate(divide="ignore", invalid="ignore"):
        return np.where(s > 0, 3.0 * np.abs(vol) / s, 0.0)


def tet_gamma(nodes, tets):
    """Gmsh's gamma = 3 r / R, signed by the volume (1 for the regular tetrahedron)."""
    vol, l2, s = _tet_parts(nodes, tets)
    R = _circumradius(vol, l2)
    with np.errstate(divide="ignore", invalid="ignore"):
        g = np.sign(vol) * 9.0 * np.abs(vol) / s / R
    return np.where(np.isfinite(R) & (s > 0), g, 0.0)


def tet_radius_ratio(nodes, tets):
    """R / (3 r) (Verdict's radius ratio): 1 for the regular tetrahedron, inf if flat."""
    g = np.abs(tet_gamma(nodes, tets))
    with np.errstate(divide="ignore"):
        return np.where(g > 0, 1.0 / g, np.inf)


def triangle_angles(nodes, tris):
    p = nodes[tris[:, :3]]
    out = np.empty((len(tris), 3))
    for k in range(3):
        a = p[:, (k + 1) % 3] - p[:, k]
        b = p[:, (k + 2) % 3] - p[:, k]
        c = np.einsum("ij,ij->i", a, b) / (np.linalg.norm(a, axis=1) * np.linalg.norm(b, axis=1) + 1e-300)
        out[:, k] = np.degrees(np.arccos(np.clip(c, -1, 1)))
    return out


def quad_angles(nodes, quads):
    """(M, 4) corner angles in degrees (0 at n0, 1 at n1, ...)."""
    p = nodes[quads[:, :4]]
    out = np.empty((len(quads), 4))
    for k in range(4):
        a = p[:, (k + 1) % 4] - p[:, k]
        b = p[:, (k + 3) % 4] - p[:, k]
        c = _dot(a, b) / (_norm(a) * _norm(b) + 1e-300)
        out[:, k] = np.degrees(np.arccos(np.clip(c, -1, 1)))
    return out


def surface_normals(nodes, elems):
    """Unit normal of each triangle or quad (the quad's from its diagonals)."""
    k = {3: 3, 4: 4, 6: 3, 8: 4}[elems.shape[1]]
    p = nodes[elems[:, :k]]
    if k == 3:
        n = np.cross(p[:, 1] - p[:, 0], p[:, 2] - p[:, 0])
    else:
        n = np.cross(p[:, 2] - p[:, 0], p[:, 3] - p[:, 1])
    return n / (_norm(n)[:, None] + 1e-300)


def _corner_terms(nodes, elems, k, normals=None):
    """Per corner: (a x b).n, |a|, |b| with a to the next corner and b to the previous."""
    p = nodes[elems[:, :k]]
    n = surface_normals(nodes, elems[:, :k]) if normals is None else normals
    cross, la, lb = [], [], []
    for c in range(k):
        a = p[:, (c + 1) % k] - p[:, c]
        b = p[:, (c + k - 1) % k] - p[:, c]
        cross.append(_dot(np.cross(a, b), n))
        la.append(_norm(a))
        lb.append(_norm(b))
    return np.stack(cross, 1), np.stack(la, 1), np.stack(lb, 1)


def scaled_jacobian(nodes, elems, normals=None):
    """Minimum corner scaled Jacobian of triangles (x 2/sqrt3) or quads (see module doc).

    *normals* (M, 3): reference normals (e.g. the CAD surface's); by default each
    element's own normal, which makes the value of a folded quad negative but never
    that of a triangle."""
    k = elems.shape[1] if elems.shape[1] in (3, 4) else (3 if elems.shape[1] == 6 else 4)
    cr, la, lb = _corner_terms(nodes, elems, k, normals)
    with np.errstate(divide="ignore", invalid="ignore"):
        sj = np.where(la * lb > 0, cr / (la * lb), 0.0).min(axis=1)
    return sj * (2.0 / _SQRT3) if k == 3 else sj


def surface_sicn(nodes, elems, normals=None):
    """Gmsh's SICN of straight triangles / quads (see the module doc)."""
    k = elems.shape[1] if elems.shape[1] in (3, 4) else (3 if elems.shape[1] == 6 else 4)
    cr, la, lb = _corner_terms(nodes, elems, k, normals)
    if k == 3:
        p = nodes[elems[:, :3]]
        l2 = sum(_dot(p[:, (i + 1) % 3] - p[:, i], p[:, (i + 1) % 3] - p[:, i]) for i in range(3))
        area2 = cr[:, 0]  # (a x b).n at corner 0 = twice the signed area
        with np.errstate(divide="ignore", invalid="ignore"):
            return np.where(l2 > 0, 2.0 * _SQRT3 * area2 / l2, 0.0)
    with np.errstate(divide="ignore", invalid="ignore"):
        return np.where(la * lb > 0, 2.0 * cr / (la ** 2 + lb ** 2), 0.0).min(axis=1)


def aspect_ratio(nodes, elems):
    """Triangle: l_max * perimeter / (4 sqrt3 A); quad: longest / shortest edge."""
    k = elems.shape[1] if elems.shape[1] in (3, 4) else (3 if elems.shape[1] == 6 else 4)
    p = nodes[elems[:, :k]]
    lens = np.stack([_norm(p[:, (i + 1) % k] - p[:, i]) for i in range(k)], 1)
    with np.errstate(divide="ignore", invalid="ignore"):
        if k == 3:
            area = surface_areas(nodes, elems[:, :3])
            return np.where(area > 0, lens.max(1) * lens.sum(1) / (4.0 * _SQRT3 * area), np.inf)
        return np.where(lens.min(1) > 0, lens.max(1) / lens.min(1), np.inf)


# --- second-order elements --------------------------------------------------------------

def _tet10_dshape(L):
    """(10, 4) derivatives dN/dL of the tetra10 shape functions at barycentric L."""
    d = np.zeros((10, 4))
    for i in range(4):
        d[i, i] = 4.0 * L[i] - 1.0
    for m, (i, j) in enumerate(TET_EDGES):
        d[4 + m, i] = 4.0 * L[j]
        d[4 + m, j] = 4.0 * L[i]
    # natural coordinates xi_k = L_k (k = 1..3), L_0 = 1 - sum
    return d[:, 1:] - d[:, :1]


def _tet10_samples():
    pts = [np.eye(4)[i] for i in range(4)]
    pts += [0.5 * (np.eye(4)[i] + np.eye(4)[j]) for i, j in TET_EDGES]
    pts.append(np.full(4, 0.25))
    return pts


def tet10_jacobian_ratios(nodes, elems):
    """(M, 11) det J of the curved tetra10 at corners, mid-edges and centroid, divided by
    det J of the straight tetrahedron through its corners."""
    p = nodes[elems[:, :10]]
    p0 = nodes[elems[:, :4]]
    straight = np.linalg.det(np.stack([p0[:, 1] - p0[:, 0], p0[:, 2] - p0[:, 0],
                                       p0[:, 3] - p0[:, 0]], axis=2))
    out = np.empty((len(elems), 11))
    for s, L in enumerate(_tet10_samples()):
        dN = _tet10_dshape(L)  # (10, 3)
        J = np.einsum("mnc,nk->mck", p, dN)  # (M, 3 coords, 3 xi)
        with np.errstate(divide="ignore", invalid="ignore"):
            out[:, s] = np.linalg.det(J) / straight
    return out


def _tria6_dshape(L):
    d = np.zeros((6, 3))
    for i in range(3):
        d[i, i] = 4.0 * L[i] - 1.0
    for m, (i, j) in enumerate(((0, 1), (1, 2), (2, 0))):
        d[3 + m, i] = 4.0 * L[j]
        d[3 + m, j] = 4.0 * L[i]
    return d[:, 1:] - d[:, :1]


def _quad8_dshape(xi, eta):
    cx = np.array([-1, 1, 1, -1, 0, 1, 0, -1], float)
    cy = np.array([-1, -1, 1, 1, -1, 0, 1, 0], float)
    d = np.zeros((8, 2))
    for i in range(4):
        a, b = cx[i], cy[i]
        d[i, 0] = 0.25 * a * (1 + b * eta) * (2 * a * xi + b * eta)
        d[i, 1] = 0.25 * b * (1 + a * xi) * (a * xi + 2 * b * eta)
    for i in range(4, 8):
        a, b = cx[i], cy[i]
        if a == 0:
            d[i, 0] = -xi * (1 + b * eta)
            d[i, 1] = 0.5 * b * (1 - xi * xi)
        else:
            d[i, 0] = 0.5 * a * (1 - eta * eta)
            d[i, 1] = -eta * (1 + a * xi)
    return d


def _quad4_dshape(xi, eta):
    cx = np.array([-1, 1, 1, -1], float)
    cy = np.array([-1, -1, 1, 1], float)
    return np.stack([0.25 * cx * (1 + cy * eta), 0.25 * cy * (1 + cx * xi)], axis=1)


def surface2_jacobian_ratios(nodes, elems, normals=None):
    """tria6 / quad8: (a x b).n of the curved map at corners, mid-sides and centre divided
    by the same for the straight element (n: the straight element's normal by default)."""
    k = elems.shape[1]
    n = surface_normals(nodes, elems[:, :3 if k == 6 else 4]) if normals is None else normals
    p = nodes[elems]
    if k == 6:
        samples = [np.eye(3)[i] for i in range(3)]
        samples += [0.5 * (np.eye(3)[i] + np.eye(3)[j]) for i, j in ((0, 1), (1, 2), (2, 0))]
        samples.append(np.full(3, 1.0 / 3.0))
        p0 = p[:, :3]
        a, b = p0[:, 1] - p0[:, 0], p0[:, 2] - p0[:, 0]
        straight = [_dot(np.cross(a, b), n)] * len(samples)
        derivs = [_tria6_dshape(L) for L in samples]
    else:
        uv = [(-1, -1), (1, -1), (1, 1), (-1, 1), (0, -1), (1, 0), (0, 1), (-1, 0), (0, 0)]
        derivs = [_quad8_dshape(x, y) for x, y in uv]
        straight = []
        for x, y in uv:
            J4 = np.einsum("mnc,nk->mck", p[:, :4], _quad4_dshape(x, y))
            straight.append(_dot(np.cross(J4[:, :, 0], J4[:, :, 1]), n))
    out = np.empty((len(elems), len(derivs)))
    for s, dN in enumerate(derivs):
        J = np.einsum("mnc,nk->mck", p, dN)
        det = _dot(np.cross(J[:, :, 0], J[:, :, 1]), n)
        with np.errstate(divide="ignore", invalid="ignore"):
            out[:, s] = det / straight[s]
    return out


def signed_jacobian_ratios(nodes, elems, element_type):
    """Sampled Jacobian ratios signed so that a valid element is positive everywhere.

    ``jacobian_ratios`` divides by the straight element's own determinant at each sample,
    so an element whose corners are already inverted (or a quad8 whose quad4 has a reflex
    corner) scores 1 where it is curved no further.  Here the divisor is the size of that
    determinant, and the sign is the one of a valid element: SMESH tetrahedra have
    det[b-a, c-a, d-a] < 0; a surface element is measured along its straight normal (the
    quad's from its diagonals).  Equal to ``jacobian_ratios`` for valid straight elements;
    <= 0 where the element folds or is inverted."""
    elems = np.asarray(elems)
    if element_type == "tetra10":
        p0 = nodes[elems[:, :4]]
        straight = np.linalg.det(np.stack([p0[:, 1] - p0[:, 0], p0[:, 2] - p0[:, 0],
                                           p0[:, 3] - p0[:, 0]], axis=2))
        return tet10_jacobian_ratios(nodes, elems) * -np.sign(straight)[:, None]
    if element_type == "tria6":
        # the straight triangle's determinant along its own normal is its (positive) area
        return surface2_jacobian_ratios(nodes, elems)
    if element_type == "quad8":
        p0 = nodes[elems[:, :4]]
        n = surface_normals(nodes, elems[:, :4])
        r = surface2_jacobian_ratios(nodes, elems, n)
        uv = [(-1, -1), (1, -1), (1, 1), (-1, 1), (0, -1), (1, 0), (0, 1), (-1, 0), (0, 0)]
        sign = np.empty_like(r)
        for s, (x, y) in enumerate(uv):
            J4 = np.einsum("mnc,nk->mck", p0, _quad4_dshape(x, y))
            sign[:, s] = np.sign(_dot(np.cross(J4[:, :, 0], J4[:, :, 1]), n))
        return r * sign
    return np.ones((len(elems), 1))


def jacobian_ratios(nodes, elems, element_type):
    """Sampled Jacobian ratios of second-order elements (ones for linear elements)."""
    if element_type == "tetra10":
        return tet10_jacobian_ratios(nodes, elems)
    if element_type in ("tria6", "quad8"):
        return surface2_jacobian_ratios(nodes, elems)
    return np.ones((len(elems), 1))


# --- summary -----------------------------------------------------------------------------

def _stats(prefix, values, pct=True, mean=True):
    out = {"min_" + prefix: float(values.min()), "max_" + prefix: float(values.max())}
    if pct:
        out["p1_" + prefix] = float(np.percentile(values, 1))
    if mean:
        out["mean_" + prefix] = float(values.mean())
    return out


def tet_summary(nodes, tets):
    """The figures of ``Mesh.quality()`` for straight tetrahedra (corner nodes)."""
    tets = np.asarray(tets)[:, :4]
    if len(tets) == 0:
        return {"elements": 0, "inverted": 0}
    vol = tet_volumes(nodes, tets)
    dih = tet_dihedral_angles(nodes, tets)
    dmin = dih.min(axis=1)
    sicn = tet_sicn(nodes, tets)
    gamma = tet_gamma(nodes, tets)
    rr = tet_radius_ratio(nodes, tets)
    return {"elements": len(tets),
            "min_dihedral_deg": float(dih.min()),
            "p1_dihedral_deg": float(np.percentile(dmin, 1)),
            "max_dihedral_deg": float(dih.max()),
            "min_sicn": float(sicn.min()), "mean_sicn": float(sicn.mean()),
            "p1_sicn": float(np.percentile(sicn, 1)),
            "min_gamma": float(gamma.min()), "mean_gamma": float(gamma.mean()),
            "max_radius_ratio": float(rr.max()),
            "inverted": int((vol <= 0).sum())}


def surface_summary(nodes, elems):
    """The figures of ``Mesh.quality()`` for triangles and quads (corner nodes); *elems* is
    one element array or a list of them (a mixed quad/triangle mesh), judged together."""
    blocks = [np.asarray(e) for e in (elems if isinstance(elems, (list, tuple)) else [elems])]
    blocks = [e[:, :3 if e.shape[1] in (3, 6) else 4] for e in blocks if len(e)]
    if not blocks:
        return {"elements": 0}
    amin, amax, ar, sj, sicn = [], [], [], [], []
    for el in blocks:
        ang = triangle_angles(nodes, el) if el.shape[1] == 3 else quad_angles(nodes, el)
        amin.append(ang.min(axis=1))
        amax.append(ang.max(axis=1))
        ar.append(aspect_ratio(nodes, el))
        sj.append(scaled_jacobian(nodes, el))
        sicn.append(surface_sicn(nodes, el))
    amin, amax, ar, sj, sicn = (np.concatenate(v) for v in (amin, amax, ar, sj, sicn))
    return {"elements": len(amin),
            "min_angle_deg": float(amin.min()), "max_angle_deg": float(amax.max()),
            "p1_angle_deg": float(np.percentile(amin, 1)),
            "max_aspect_ratio": float(ar.max()), "mean_aspect_ratio": float(ar.mean()),
            "min_scaled_jacobian": float(sj.min()), "mean_scaled_jacobian": float(sj.mean()),
            "min_sicn": float(sicn.min()), "mean_sicn": float(sicn.mean()),
            "inverted": int((sj <= 0).sum())}


def summary(mesh):
    """Quality figures of a Mesh: straight-element measures on its corner nodes, plus, for
    second-order meshes, the minimum sampled Jacobian ratio (``signed_jacobian_ratios``),
    the count of elements where it is not positive, and the count of mid-side nodes left on
    their straight chord (``straightened_midnodes``)."""
    out = (tet_summary(mesh.nodes, mesh.corner_elements()) if mesh.is_solid
           else surface_summary(mesh.nodes, mesh.corner_blocks()))
    if mesh.element_type in LINEAR and len(mesh.elements):
        jr = signed_jacobian_ratios(mesh.nodes, mesh.elements, mesh.element_type).min(axis=1)
        out["min_jacobian_ratio"] = float(np.nanmin(jr))
        out["negative_jacobian"] = int((~(jr > 0)).sum())
        # mid-side nodes that the geometry would have folded an element with, left on the
        # straight chord instead (core.order2): off the CAD surface by their sagitta
        out["straightened_midnodes"] = int(mesh.stats.get("order2_straightened", 0))
    return out


__all__ = ["tet_volumes", "surface_areas", "tet_dihedral_angles", "tet_sicn", "tet_gamma",
           "tet_radius_ratio", "tet_inradius", "tet_circumradius", "triangle_angles",
           "quad_angles", "aspect_ratio", "scaled_jacobian", "surface_sicn",
           "tet10_jacobian_ratios", "surface2_jacobian_ratios", "jacobian_ratios",
           "signed_jacobian_ratios",
           "tet_summary", "surface_summary", "summary", "NODES_PER_ELEMENT"]
