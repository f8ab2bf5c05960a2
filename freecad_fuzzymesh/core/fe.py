# SPDX-License-Identifier: LGPL-2.1-or-later
"""Isoparametric tetrahedra for linear elasticity: shape functions, strains, stresses.

What the error estimate (:mod:`.estimate`) needs from finite-element theory, in numpy:

* the shape functions of tetra4 and tetra10 in FreeCAD's (SMESH) node order (``core.mesh``:
  corners 0-3, then the mid-side nodes of the edges 01 12 02 03 13 23), as functions of the
  natural coordinates xi = (L1, L2, L3), L0 = 1 - L1 - L2 - L3::

      corner a       N_a = L_a (2 L_a - 1)          (tetra4: N_a = L_a)
      edge (i, j)    N   = 4 L_i L_j

* their physical gradients grad N = J^-T dN/dxi with J = dx/dxi (the elements may be curved:
  mid-side nodes on the CAD geometry);
* small strains in Voigt order (xx, yy, zz, xy, yz, zx) with engineering shears, and the
  isotropic elasticity matrix D(E, nu) and its inverse, the compliance C;
* the reference mass matrices int N_a N_b dV / V of both elements, computed exactly from
  int L0^a L1^b L2^c L3^d dV = 6 V a! b! c! d! / (a + b + c + d + 3)!.

Stresses are in the units of E (MPa with lengths in mm); CalculiX writes its S in the same
order.  Only numpy is imported.
"""
import math
from fractions import Fraction

import numpy as np

from ..errors import InputError

SOLID_TYPES = ("tetra4", "tetra10")
CORNERS = 4
# the corner slots of each mid-side node of a tetra10 (slots 4..9)
TET10_EDGES = ((0, 1), (1, 2), (0, 2), (0, 3), (1, 3), (2, 3))
# natural coordinates of the ten nodes
NODE_XI = np.array([[0, 0, 0], [1, 0, 0], [0, 1, 0], [0, 0, 1],
                    [.5, 0, 0], [.5, .5, 0], [0, .5, 0], [0, 0, .5], [.5, 0, .5], [0, .5, .5]])


def nodes_per_element(etype):
    if etype == "tetra4":
        return 4
    if etype == "tetra10":
        return 10
    raise InputError("the error estimate works on tetra4 and tetra10 solids; this mesh has %s "
                     "elements: mesh the part as a solid (kind='solid')" % etype)


def _barycentric(xi):
    xi = np.atleast_2d(np.asarray(xi, dtype=np.float64))
    return np.column_stack([1.0 - xi.sum(axis=1), xi])


def shape_values(etype, xi):
    """(nq, n) shape function values at the natural coordinates *xi* (nq, 3)."""
    L = _barycentric(xi)
    if nodes_per_element(etype) == 4:
        return L
    out = np.empty((len(L), 10))
    out[:, :4] = L * (2.0 * L - 1.0)
    for m, (i, j) in enumerate(TET10_EDGES):
        out[:, 4 + m] = 4.0 * L[:, i] * L[:, j]
    return out


def shape_derivatives(etype, xi):
    """(nq, n, 3) derivatives dN/dxi at the natural coordinates *xi* (nq, 3)."""
    L = _barycentric(xi)
    dL = np.array([[-1.0, -1.0, -1.0], [1, 0, 0], [0, 1, 0], [0, 0, 1]])   # dL_a/dxi
    nq = len(L)
    if nodes_per_element(etype) == 4:
        return np.broadcast_to(dL, (nq, 4, 3)).copy()
    out = np.empty((nq, 10, 3))
    for a in range(4):
        out[:, a, :] = (4.0 * L[:, a] - 1.0)[:, None] * dL[a]
    for m, (i, j) in enumerate(TET10_EDGES):
        out[:, 4 + m, :] = 4.0 * (L[:, j][:, None] * dL[i] + L[:, i][:, None] * dL[j])
    return out


def inv3(J):
    """Inverses and determinants of (..., 3, 3) matrices by cofactors (numpy's batched inv
    is slow on many small matrices)."""
    a, b, c = J[..., 0, 0], J[..., 0, 1], J[..., 0, 2]
    d, e, f = J[..., 1, 0], J[..., 1, 1], J[..., 1, 2]
    g, h, i = J[..., 2, 0], J[..., 2, 1], J[..., 2, 2]
    A, B, C = e * i - f * h, f * g - d * i, d * h - e * g
    det = a * A + b * B + c * C
    if not np.all(np.isfinite(det)) or np.any(det == 0):
        bad = int(np.count_nonzero(~(np.abs(det) > 0)))
        raise InputError("%d element sample point(s) have a singular Jacobian (a flat or "
                         "folded element): re-mesh the part" % bad)
    out = np.empty(J.shape)
    r = 1.0 / det
    out[..., 0, 0], out[..., 1, 0], out[..., 2, 0] = A * r, B * r, C * r
    out[..., 0, 1] = (c * h - b * i) * r
    out[..., 1, 1] = (a * i - c * g) * r
    out[..., 2, 1] = (b * g - a * h) * r
    out[..., 0, 2] = (b * f - c * e) * r
    out[..., 1, 2] = (c * d - a * f) * r
    out[..., 2, 2] = (a * e - b * d) * r
    return out, det


def gradients(X, etype, xi):
    """Physical shape-function gradients of elements with node coordinates *X* (M, n, 3) at
    the natural coordinates *xi* (nq, 3): (grad N (M, nq, n, 3), det J (M, nq)).

    det J is negative for SMESH-oriented elements; volumes use its absolute value."""
    dN = shape_derivatives(etype, xi)                         # (nq, n, 3)
    J = np.einsum("mai,qaj->mqij", X, dN)                     # dx_i / dxi_j
    Jinv, det = inv3(J)                                       # dxi_j / dx_i
    G = np.einsum("qaj,mqji->mqai", dN, Jinv)                 # dN_a / dx_i
    return G, det


def displacement_gradients(X, U, etype, xi):
    """du_i/dx_j (M, nq, 3, 3) of elements with nodes *X* and displacements *U* (M, n, 3) at
    the natural coordinates *xi*: the Jacobian once per element where the element is
    straight (its mid-side nodes at the edge mid-points), at every point where it is
    curved."""
    dN = shape_derivatives(etype, xi)                         # (nq, n, 3)
    M, n = X.shape[:2]
    Xt = np.ascontiguousarray(np.swapaxes(X, 1, 2))           # (M, 3, n)
    Ut = np.ascontiguousarray(np.swapaxes(U, 1, 2))
    c = X[:, :4]
    J0 = np.stack([c[:, 1] - c[:, 0], c[:, 2] - c[:, 0], c[:, 3] - c[:, 0]], axis=2)
    Jinv0, _ = inv3(J0)
    curved = np.zeros(M, bool)
    if n == 10:
        mid = 0.5 * (X[:, [a for a, _ in TET10_EDGES]] + X[:, [b for _, b in TET10_EDGES]])
        dev = np.abs(X[:, 4:] - mid).max(axis=(1, 2))
        scale = np.abs(J0).max(axis=(1, 2))
        curved = dev > 1e-9 * scale
    idx = np.flatnonzero(curved)
    nq = len(dN)
    dNc = np.ascontiguousarray(np.moveaxis(dN, 0, 1).reshape(n, nq * 3))   # (n, nq * 3)
    Hxi = np.moveaxis((Ut @ dNc).reshape(M, 3, nq, 3), 2, 1)   # du_i / dxi_k (M, nq, 3, 3)
    out = Hxi @ Jinv0[:, None]
    if len(idx):
        Jq = np.moveaxis((Xt[idx] @ dNc).reshape(len(idx), 3, nq, 3), 2, 1)
        Jinv_q, _ = inv3(Jq)
        out[idx] = Hxi[idx] @ Jinv_q
    return out


def strains(U, G):
    """Voigt strains (M, nq, 6) from element displacements *U* (M, n, 3) and gradients *G*
    (M, nq, n, 3): (exx, eyy, ezz, gxy, gyz, gzx), engineering shears."""
    return voigt(np.einsum("mai,mqaj->mqij", U, G))


def voigt(H):
    """Voigt strains (..., 6) of displacement gradients H (..., 3, 3)."""
    e = np.empty(H.shape[:-2] + (6,))
    e[..., 0] = H[..., 0, 0]
    e[..., 1] = H[..., 1, 1]
    e[..., 2] = H[..., 2, 2]
    e[..., 3] = H[..., 0, 1] + H[..., 1, 0]
    e[..., 4] = H[..., 1, 2] + H[..., 2, 1]
    e[..., 5] = H[..., 2, 0] + H[..., 0, 2]
    return e


def elasticity(E, nu):
    """The isotropic elasticity matrix D (6, 6): sigma = D eps in Voigt order."""
    E, nu = check_material(E, nu)
    lam = E * nu / ((1.0 + nu) * (1.0 - 2.0 * nu))
    mu = E / (2.0 * (1.0 + nu))
    D = np.zeros((6, 6))
    D[:3, :3] = lam
    D[[0, 1, 2], [0, 1, 2]] += 2.0 * mu
    D[[3, 4, 5], [3, 4, 5]] = mu
    return D


def compliance(E, nu):
    """C = D^-1 (6, 6): eps = C sigma; sigma^T C sigma is twice the strain energy density."""
    E, nu = check_material(E, nu)
    C = np.zeros((6, 6))
    C[:3, :3] = -nu / E
    C[[0, 1, 2], [0, 1, 2]] = 1.0 / E
    C[[3, 4, 5], [3, 4, 5]] = 2.0 * (1.0 + nu) / E
    return C


def check_material(E, nu):
    try:
        E, nu = float(E), float(nu)
    except (TypeError, ValueError):
        raise InputError("Young's modulus and Poisson's ratio must be numbers, got %r and %r"
                         % (E, nu)) from None
    if not (np.isfinite(E) and E > 0):
        raise InputError("Young's modulus must be positive, got %r: set it in the analysis's "
                         "material" % E)
    if not (np.isfinite(nu) and -1.0 < nu < 0.5):
        raise InputError("Poisson's ratio must lie between -1 and 0.5 (exclusive), got %r: set "
                         "it in the analysis's material" % nu)
    return E, nu


# ------------------------------------------------------------------------ quadrature

def gauss4():
    """The 4-point rule of degree 2 on the tetrahedron: natural coordinates (4, 3) and
    weights (fractions of the volume).  Its points are where a quadratic tetrahedron's
    stresses are sampled for the recovery."""
    a = (5.0 + 3.0 * math.sqrt(5.0)) / 20.0
    b = (5.0 - math.sqrt(5.0)) / 20.0
    L = np.full((4, 4), b)
    np.fill_diagonal(L, a)
    return L[:, 1:].copy(), np.full(4, 0.25)


def centroid():
    return np.full((1, 3), 0.25), np.ones(1)


def sample_rule(etype):
    """The points where the element stresses are sampled for the recovery: the centroid of a
    tetra4 (constant stress), the 4 Gauss points of a tetra10."""
    return centroid() if nodes_per_element(etype) == 4 else gauss4()


# ------------------------------------------------------------------- mass matrices

def _poly(etype, a):
    """Shape function a as {exponents of (L0, L1, L2, L3): coefficient}."""
    def mono(*idx):
        e = [0, 0, 0, 0]
        for i in idx:
            e[i] += 1
        return tuple(e)
    if etype == "tetra4":
        return {mono(a): Fraction(1)}
    if a < 4:
        return {mono(a, a): Fraction(2), mono(a): Fraction(-1)}
    i, j = TET10_EDGES[a - 4]
    return {mono(i, j): Fraction(4)}


def _integral(exp):
    """int prod L_k^e_k dV / V over a tetrahedron."""
    num = 6 * math.prod(math.factorial(e) for e in exp)
    return Fraction(num, math.factorial(sum(exp) + 3))


_MASS = {}


def mass_matrix(etype):
    """(n, n) int N_a N_b dV / V of a straight element, exact (cached)."""
    n = nodes_per_element(etype)
    if etype not in _MASS:
        polys = [_poly(etype, a) for a in range(n)]
        M = np.empty((n, n))
        for a in range(n):
            for b in range(n):
                s = Fraction(0)
                for ea, ca in polys[a].items():
                    for eb, cb in polys[b].items():
                        s += ca * cb * _integral(tuple(x + y for x, y in zip(ea, eb)))
                M[a, b] = float(s)
        _MASS[etype] = M
    return _MASS[etype]


# ----------------------------------------------------------------------- geometry

def corner_volumes(nodes, elements):
    """(M,) volume of the straight tetrahedron through each element's corners (> 0)."""
    p = nodes[elements[:, :4]]
    a, b, c = p[:, 1] - p[:, 0], p[:, 2] - p[:, 0], p[:, 3] - p[:, 0]
    return np.abs(np.einsum("ij,ij->i", a, np.cross(b, c))) / 6.0


def mean_edge_lengths(nodes, elements):
    """(M,) mean length of the six corner edges of each tetrahedron."""
    p = nodes[elements[:, :4]]
    s = np.zeros(len(elements))
    for i, j in TET10_EDGES:
        s += np.linalg.norm(p[:, j] - p[:, i], axis=1)
    return s / 6.0


def boundary_nodes(elements, n_nodes):
    """(n_nodes,) bool: the corner nodes on the boundary (on a face of one element only)."""
    t = np.asarray(elements)[:, :4].astype(np.int64)
    faces = np.sort(np.concatenate([t[:, [0, 1, 2]], t[:, [0, 1, 3]], t[:, [0, 2, 3]],
                                    t[:, [1, 2, 3]]]), axis=1)
    m = int(n_nodes) + 1
    if m ** 3 < 2 ** 62:
        key = (faces[:, 0] * m + faces[:, 1]) * m + faces[:, 2]
        _, inv, cnt = np.unique(key, return_inverse=True, return_counts=True)
    else:
        _, inv, cnt = np.unique(faces, axis=0, return_inverse=True, return_counts=True)
    out = np.zeros(int(n_nodes), bool)
    out[faces[cnt[inv.ravel()] == 1].ravel()] = True
    return out
