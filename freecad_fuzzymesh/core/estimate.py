# SPDX-License-Identifier: LGPL-2.1-or-later
"""The Zienkiewicz-Zhu error estimate of a linear elastic solution on tetrahedra.

From the nodal displacements u_h of a solved static analysis and the material (E, nu):

1. **Element stresses.**  sigma_h = D eps(u_h) in every element, from the shape-function
   gradients of the (possibly curved) tetra4 / tetra10 (:mod:`.fe`): constant in a tetra4,
   linear in a straight tetra10.

2. **Recovered stresses** sigma* at the nodes by superconvergent patch recovery (SPR;
   Zienkiewicz and Zhu, 1992): round every corner node v, a polynomial of the element's own
   order (linear for tetra4, quadratic for tetra10, in coordinates centred on v and scaled by
   the patch size) is fitted by least squares to the stresses sampled in the patch's
   elements (at the centroid of a tetra4, the 4 Gauss points of a tetra10).  Node values:

     interior corner node       its own patch's polynomial
     mid-side node              the mean of the patches of its edge's two (interior) ends
     boundary and other nodes   the mean of the interior patches that contain the node;
                                else of any patch that contains it
     no usable patch            the mean of the element stresses at the node (averaging)

   A patch is used when it has at least twice as many samples as its polynomial has terms
   and its normal matrix is well conditioned.  Boundary corner nodes take their values from
   the interior patches round them, where the fit is best, not from extrapolation of their
   own one-sided patch.  SPR is chosen over plain nodal averaging because its recovered
   field converges faster than sigma_h (so the estimate's effectivity tends to 1 as the mesh
   is refined) and it reproduces every stress field of the element's order exactly, so
   a patch under a linear (tetra4) or quadratic (tetra10) displacement field gives an
   indicator of zero to round-off.  ``recovery="average"`` gives the averaging variant.

3. **The indicator** of element e, in the energy norm::

       eta_e^2 = int_e (sigma* - sigma_h)^T C (sigma* - sigma_h) dV,   C = D^-1

   with sigma* interpolated by the element's shape functions from its node values.  For a
   straight element the integrand is a polynomial, sigma_h is exactly its own interpolant,
   and the integral is the exact ``V e^T M e`` with the element's reference mass matrix M
   (:func:`.fe.mass_matrix`); curved elements are integrated as their straight chord.

4. **Global figures**: eta^2 = sum eta_e^2, ||u_h||^2 = sum int sigma_h^T C sigma_h dV and
   the relative error eta / sqrt(||u_h||^2 + eta^2) (the ZZ convention, since
   ||u||^2 = ||u_h||^2 + ||e||^2 for the exact solution u).

Everything is numpy but the sums of the patches' normal equations (C kernel ``spr.c``).
"""
import numpy as np

from ..errors import InputError
from . import fe

CHUNK = 20000            # elements per pass: bounds the (M, nq, n, 3) temporaries
RECOVERIES = ("spr", "average")


class ErrorEstimate:
    """The result of :func:`estimate`.

    element_type  "tetra4" or "tetra10";  order  1 or 2
    indicator     (M,) eta_e, the energy-norm error indicator of each element
    energy        (M,) int sigma_h^T C sigma_h dV of each element (||u_h||^2 = sum)
    size          (M,) mean corner edge length of each element
    recovered     (N, 6) recovered nodal stresses sigma* (xx yy zz xy yz zx)
    element_stress (M, 6) sigma_h at the element centroid
    error_norm    eta = sqrt(sum eta_e^2);  energy_norm ||u_h||;  relative  the ZZ ratio
    recovery      "spr" or "average";  patches_used, patches_total
    """

    def __init__(self, **kw):
        self.__dict__.update(kw)

    @property
    def dofs(self):
        return 3 * self.n_nodes

    def summary(self):
        return ("%d %s, %d nodes: relative error %.3g %% (eta %.4g, ||u_h|| %.4g), %s "
                "recovery (%d of %d patches fitted)"
                % (len(self.indicator), self.element_type, self.n_nodes, 100 * self.relative,
                   self.error_norm, self.energy_norm, self.recovery, self.patches_used,
                   self.patches_total))

    def von_mises(self):
        """(N,) von Mises stress of the recovered nodal field."""
        s = self.recovered
        return np.sqrt(0.5 * ((s[:, 0] - s[:, 1]) ** 2 + (s[:, 1] - s[:, 2]) ** 2
                              + (s[:, 2] - s[:, 0]) ** 2)
                       + 3.0 * (s[:, 3] ** 2 + s[:, 4] ** 2 + s[:, 5] ** 2))


def _check(nodes, elements, etype, displacements):
    n = fe.nodes_per_element(etype)
    X = np.ascontiguousarray(nodes, dtype=np.float64)
    if X.ndim != 2 or X.shape[1] != 3:
        raise InputError("nodes must be an (N, 3) array, got shape %s" % (X.shape,))
    el = np.ascontiguousarray(elements, dtype=np.int64)
    if el.ndim != 2 or el.shape[1] != n:
        raise InputError("%s elements must be an (M, %d) array, got shape %s"
                         % (etype, n, el.shape))
    if not len(el):
        raise InputError("the mesh has no elements")
    if el.min() < 0 or el.max() >= len(X):
        raise InputError("the elements refer to nodes that do not exist (indices 0..%d)"
                         % (len(X) - 1))
    U = np.ascontiguousarray(displacements, dtype=np.float64)
    if U.shape != X.shape:
        raise InputError("one displacement vector a node is needed: %d nodes, displacements "
                         "of shape %s" % (len(X), U.shape))
    if not (np.isfinite(X).all() and np.isfinite(U).all()):
        raise InputError("the nodes or the displacements are not all finite numbers")
    return X, el, U


def _material(E, nu, m):
    """Per-element (E, nu) arrays and the groups of elements of one material."""
    Ea = np.broadcast_to(np.asarray(E, dtype=np.float64), (m,))
    na = np.broadcast_to(np.asarray(nu, dtype=np.float64), (m,))
    pairs = np.stack([Ea, na], axis=1)
    uniq, inv = np.unique(pairs, axis=0, return_inverse=True)
    for e, v in uniq:
        fe.check_material(e, v)
    return uniq, inv.ravel()


def element_fields(X, el, etype, U, D):
    """Stresses of the elements *el*: at the recovery samples (positions Y (M, nq, 3),
    stresses S (M, nq, 6)) and at the element's own nodes (M, n, 6)."""
    n = fe.nodes_per_element(etype)
    xi_s, _ = fe.sample_rule(etype)
    Ns = fe.shape_values(etype, xi_s)
    xi_n = fe.NODE_XI[:n]
    M = len(el)
    Y = np.empty((M, len(xi_s), 3))
    S = np.empty((M, len(xi_s), 6))
    Sn = np.empty((M, n, 6))
    xi = np.vstack([xi_s, xi_n]) if n == 10 else xi_s
    for s in range(0, M, CHUNK):
        e = el[s:s + CHUNK]
        Xe, Ue = X[e], U[e]
        Y[s:s + CHUNK] = Ns @ Xe
        sig = fe.voigt(fe.displacement_gradients(Xe, Ue, etype, xi)) @ D.T
        S[s:s + CHUNK] = sig[:, :len(xi_s)]
        Sn[s:s + CHUNK] = sig[:, len(xi_s):] if n == 10 else sig[:, :1]   # tetra4: constant
    return Y, S, Sn


def _basis(Z, order):
    """(k, T) polynomial terms at local coordinates Z (k, 3): 1, z (, z_i z_j)."""
    cols = [np.ones(len(Z)), Z[:, 0], Z[:, 1], Z[:, 2]]
    if order == 2:
        cols += [Z[:, 0] ** 2, Z[:, 1] ** 2, Z[:, 2] ** 2, Z[:, 0] * Z[:, 1],
                 Z[:, 1] * Z[:, 2], Z[:, 2] * Z[:, 0]]
    return np.stack(cols, axis=1)


def _spr_sums():
    import ctypes
    from . import native
    lib = native.load("spr")
    f = lib.fm_spr_sums
    if f.argtypes is None:
        c = ctypes.c_void_p
        f.argtypes = [ctypes.c_int64, ctypes.c_int64, c, ctypes.c_int64, c, c, c,
                      ctypes.c_int32, c, c, c, c]
        f.restype = ctypes.c_int
    return f


def _fit_patches(X, el, Y, S, order, n_nodes):
    """Least-squares polynomial of every corner-node patch.

    Returns (scale (n_nodes,), coefficients (n_nodes, T, 6), usable (n_nodes,) bool, number
    of corner nodes).  The normal equations are summed by the C kernel ``spr.c`` and solved
    all at once (:func:`_cholesky_solve`)."""
    from . import native
    T = 4 if order == 1 else 10
    M, nq = Y.shape[:2]
    verts, vid = np.unique(el[:, :4], return_inverse=True)
    nv = len(verts)
    vid = native.as_i32(vid.reshape(-1, 4))
    xv = native.as_f64(X[verts])
    Yc, Sc = native.as_f64(Y.reshape(-1, 3)), native.as_f64(S.reshape(-1, 6))
    sc = np.empty(nv)
    count = np.empty(nv, np.int64)
    A = np.empty((nv, T, T))
    B = np.empty((nv, T, 6))
    native.check(_spr_sums()(M, nq, vid.ctypes.data, nv, xv.ctypes.data, Yc.ctypes.data,
                             Sc.ctypes.data, order, sc.ctypes.data, count.ctypes.data,
                             A.ctypes.data, B.ctypes.data), "patch recovery")
    scale = np.ones(n_nodes)
    scale[verts] = sc
    usable = np.zeros(n_nodes, bool)
    coef = np.zeros((n_nodes, T, 6))
    sel = np.flatnonzero(count >= 2 * T)
    if len(sel):
        ok, sol = _cholesky_solve(np.moveaxis(A[sel], 0, 2), np.moveaxis(B[sel], 0, 2))
        good = verts[sel[ok]]
        coef[good] = np.moveaxis(sol[:, :, ok], 2, 0)
        usable[good] = True
    return scale, coef, usable, nv


def _cholesky_solve(A, B, rcond=1e-10):
    """Solve A x = B for many small symmetric positive definite systems at once.

    A (T, T, K), B (T, c, K), the last axis running over the systems (so that each step is
    one vector operation over all of them).  Returns (ok (K,), x (T, c, K)): ok is False
    where a pivot falls below rcond times the largest diagonal entry (an ill-conditioned
    patch)."""
    T, K = A.shape[0], A.shape[2]
    L = np.zeros_like(A)
    ok = np.ones(K, bool)
    top = np.max(np.stack([A[i, i] for i in range(T)]), axis=0)
    for j in range(T):
        d = A[j, j] - np.einsum("kn,kn->n", L[j, :j], L[j, :j]) if j else A[j, j].copy()
        ok &= d > rcond * top
        d = np.sqrt(np.where(d > 0, d, 1.0))
        L[j, j] = d
        for i in range(j + 1, T):
            v = A[i, j] - (np.einsum("kn,kn->n", L[i, :j], L[j, :j]) if j else 0.0)
            L[i, j] = v / d
    y = np.empty_like(B)
    for i in range(T):
        v = B[i] - (np.einsum("kn,kcn->cn", L[i, :i], y[:i]) if i else 0.0)
        y[i] = v / L[i, i]
    x = np.empty_like(B)
    for i in reversed(range(T)):
        v = y[i] - (np.einsum("kn,kcn->cn", L[i + 1:, i], x[i + 1:]) if i < T - 1 else 0.0)
        x[i] = v / L[i, i]
    return ok, x


def _evaluate(X, scale, coef, order, nodes_idx, patch_idx, out, weight):
    """Add the patch polynomials *patch_idx* evaluated at *nodes_idx* to out / weight."""
    step = 200000
    for s in range(0, len(nodes_idx), step):
        n_, v_ = nodes_idx[s:s + step], patch_idx[s:s + step]
        Z = (X[n_] - X[v_]) / scale[v_][:, None]
        vals = np.einsum("kt,ktc->kc", _basis(Z, order), coef[v_])
        for j in range(6):
            out[:, j] += np.bincount(n_, vals[:, j], minlength=len(out))
        weight += np.bincount(n_, minlength=len(out))


def recover(X, el, etype, Y, S, Sn, recovery="spr"):
    """Recovered nodal stresses (N, 6) and (patches fitted, corner nodes)."""
    n_nodes = len(X)
    n = fe.nodes_per_element(etype)
    order = 1 if n == 4 else 2
    # nodal averaging: the fallback, and the "average" recovery
    avg = np.zeros((n_nodes, 6))
    cnt = np.bincount(el.ravel(), minlength=n_nodes).astype(np.float64)
    flat = Sn.reshape(-1, 6)
    for j in range(6):
        avg[:, j] = np.bincount(el.ravel(), flat[:, j], minlength=n_nodes)
    used = cnt > 0
    avg[used] /= cnt[used][:, None]
    n_corner = len(np.unique(el[:, :4]))
    if recovery == "average":
        return avg, 0, n_corner
    if recovery != "spr":
        raise InputError("unknown recovery %r: choose one of %s" % (recovery, ", ".join(RECOVERIES)))
    scale, coef, usable, _ = _fit_patches(X, el, Y, S, order, n_nodes)
    inner = usable & ~fe.boundary_nodes(el, n_nodes)
    out = np.zeros((n_nodes, 6))
    weight = np.zeros(n_nodes)
    # interior corner nodes: their own patch
    own = np.flatnonzero(inner)
    _evaluate(X, scale, coef, order, own, own, out, weight)
    # mid-side nodes: the patches of their edge's two interior ends
    if n == 10:
        mids, first = np.unique(el[:, 4:], return_index=True)
        e_idx, slot = np.divmod(first, 6)
        ends = np.array(fe.TET10_EDGES)[slot]
        a = el[e_idx, ends[:, 0]]
        b = el[e_idx, ends[:, 1]]
        nn = np.concatenate([mids, mids])
        vv = np.concatenate([a, b])
        ok = inner[vv]
        _evaluate(X, scale, coef, order, nn[ok], vv[ok], out, weight)
    # the rest: interior patches containing the node, else any usable patch containing it
    for pool in (inner, usable):
        rest = weight == 0
        rest[~used] = False
        if not rest.any():
            break
        e_of, slot = np.nonzero(rest[el])
        nodes_of = el[e_of, slot]
        nn = np.repeat(nodes_of, 4)
        vv = el[e_of][:, :4].ravel()
        ok = pool[vv]
        key = np.unique(nn[ok] * n_nodes + vv[ok])
        _evaluate(X, scale, coef, order, key // n_nodes, key % n_nodes, out, weight)
    got = weight > 0
    out[got] /= weight[got][:, None]
    out[~got] = avg[~got]
    return out, int(usable.sum()), n_corner


def estimate(nodes, elements, element_type, displacements, E, nu, recovery="spr"):
    """The ZZ error estimate (:class:`ErrorEstimate`) of the displacements of a tetra4 or
    tetra10 mesh (0-based ``elements`` in SMESH order) with Young's modulus *E* and Poisson's
    ratio *nu* (numbers, or one per element)."""
    X, el, U = _check(nodes, elements, element_type, displacements)
    n = fe.nodes_per_element(element_type)
    mats, group = _material(E, nu, len(el))
    Mref = fe.mass_matrix(element_type)
    vol = fe.corner_volumes(X, el)
    if not (vol > 0).all():
        raise InputError("%d element(s) have zero volume: re-mesh the part"
                         % int((~(vol > 0)).sum()))
    eta2 = np.zeros(len(el))
    energy = np.zeros(len(el))
    recovered = np.zeros((len(X), 6))
    centre = np.zeros((len(el), 6))
    fitted = total = 0
    Nc = fe.shape_values(element_type, fe.centroid()[0])[0]
    for k, (Ek, nuk) in enumerate(mats):
        sel = np.flatnonzero(group == k)
        e_k = el[sel]
        D = fe.elasticity(Ek, nuk)
        C = fe.compliance(Ek, nuk)
        Y, S, Sn = element_fields(X, e_k, element_type, U, D)
        rec, used, tot = recover(X, e_k, element_type, Y, S, Sn, recovery)
        fitted += used
        total += tot
        nodes_k = np.unique(e_k)
        recovered[nodes_k] = rec[nodes_k]
        for s in range(0, len(sel), CHUNK):
            idx = sel[s:s + CHUNK]
            sn = Sn[s:s + CHUNK]
            err = rec[e_k[s:s + CHUNK]] - sn                       # (m, n, 6)
            eta2[idx] = vol[idx] * np.einsum("mai,mai->m", err, Mref @ (err @ C))
            energy[idx] = vol[idx] * np.einsum("mai,mai->m", sn, Mref @ (sn @ C))
            centre[idx] = Nc @ sn
    np.maximum(eta2, 0.0, out=eta2)
    e2, u2 = float(eta2.sum()), float(energy.sum())
    rel = float(np.sqrt(e2 / (u2 + e2))) if u2 + e2 > 0 else 0.0
    return ErrorEstimate(element_type=element_type, order=1 if n == 4 else 2,
                         indicator=np.sqrt(eta2), energy=energy,
                         size=fe.mean_edge_lengths(X, el), recovered=recovered,
                         element_stress=centre, error_norm=float(np.sqrt(e2)),
                         energy_norm=float(np.sqrt(u2)), relative=rel, recovery=recovery,
                         patches_used=fitted, patches_total=total, n_nodes=len(X),
                         n_elements=len(el))
