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

Numpy, with the element loop (stresses at the sample points and nodes) and the patch fits
(normal equations summed and solved) in the C kernel ``spr.c``.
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
    stresses S (M, nq, 6)) and at the element's own nodes (M, n, 6).  The element loop is
    the C kernel ``spr.c`` (fm_tet_stresses); :func:`.fe.displacement_gradients` is the same
    computation in numpy, which the tests compare it with."""
    from . import native
    n = fe.nodes_per_element(etype)
    xi_s, _ = fe.sample_rule(etype)
    xi = np.vstack([xi_s, fe.NODE_XI[:n]]) if n == 10 else xi_s
    dN = native.as_f64(fe.shape_derivatives(etype, xi))
    Ns = native.as_f64(fe.shape_values(etype, xi_s))
    M = len(el)
    ns = len(xi_s)
    el = np.ascontiguousarray(el, dtype=np.int64)
    Xc, Uc, Dc = native.as_f64(X), native.as_f64(U), native.as_f64(D)
    sig = np.empty((M, len(xi), 6))
    Y = np.empty((M, ns, 3))
    st = _kernel("fm_tet_stresses")(M, n, el.ctypes.data, len(Xc), Xc.ctypes.data,
                                    Uc.ctypes.data, len(xi), dN.ctypes.data, ns, Ns.ctypes.data,
                                    Dc.ctypes.data, sig.ctypes.data, Y.ctypes.data)
    if st == native.FM_ERR_ARG:
        raise InputError("an element has a singular Jacobian (a flat or folded element): "
                         "re-mesh the part")
    native.check(st, "element stresses")
    S = sig[:, :ns]
    Sn = sig[:, ns:] if n == 10 else np.repeat(sig[:, :1], 4, axis=1)   # tetra4: constant
    return Y, S, Sn


def _basis(Z, order):
    """(k, T) polynomial terms at local coordinates Z (k, 3): 1, z (, z_i z_j)."""
    cols = [np.ones(len(Z)), Z[:, 0], Z[:, 1], Z[:, 2]]
    if order == 2:
        cols += [Z[:, 0] ** 2, Z[:, 1] ** 2, Z[:, 2] ** 2, Z[:, 0] * Z[:, 1],
                 Z[:, 1] * Z[:, 2], Z[:, 2] * Z[:, 0]]
    return np.stack(cols, axis=1)


def _kernel(name):
    """A function of the C kernel spr.c, its argument types set once."""
    import ctypes
    from . import native
    f = getattr(native.load("spr"), name)
    if f.argtypes is None:
        i64, i32, p, d = ctypes.c_int64, ctypes.c_int32, ctypes.c_void_p, ctypes.c_double
        f.argtypes = {"fm_spr_sums": [i64, i64, p, i64, p, p, p, i32, p, p, p, p],
                      "fm_spr_solve": [i64, i32, p, p, p, i64, d, p, p],
                      "fm_tet_stresses": [i64, i32, p, i64, p, p, i64, p, i64, p, p, p, p],
                      "fm_spr_eval": [i64, p, p, i64, p, p, p, i32, p, p]}[name]
        f.restype = ctypes.c_int
    return f


def _compact(idx, n):
    """(used values sorted, idx renumbered into them), in O(n) without sorting."""
    mark = np.zeros(n, bool)
    mark[idx.ravel()] = True
    used = np.flatnonzero(mark)
    new = np.full(n, -1, np.int64)
    new[used] = np.arange(len(used))
    return used, new[idx]


def _first_occurrence(values, n):
    """For each distinct value of *values* (flat), the value and the index of its first
    occurrence, without sorting (later writes of a reversed sweep win)."""
    first = np.full(n, -1, np.int64)
    v = values.ravel()
    first[v[::-1]] = np.arange(len(v) - 1, -1, -1)
    used = np.flatnonzero(first >= 0)
    return used, first[used]


def _fit_patches(X, el, Y, S, order, n_nodes):
    """Least-squares polynomial of every corner-node patch.

    Returns (scale (n_nodes,), coefficients (n_nodes, T, 6), usable (n_nodes,) bool, number
    of corner nodes).  The normal equations are summed and solved (Cholesky, with the
    conditioning check) by the C kernel ``spr.c``."""
    from . import native
    T = 4 if order == 1 else 10
    M, nq = Y.shape[:2]
    verts, vid = _compact(el[:, :4], len(X))
    nv = len(verts)
    vid = native.as_i32(vid.reshape(-1, 4))
    xv = native.as_f64(X[verts])
    Yc, Sc = native.as_f64(Y.reshape(-1, 3)), native.as_f64(S.reshape(-1, 6))
    sc = np.empty(nv)
    count = np.empty(nv, np.int64)
    A = np.empty((nv, T, T))
    B = np.empty((nv, T, 6))
    native.check(_kernel("fm_spr_sums")(M, nq, vid.ctypes.data, nv, xv.ctypes.data,
                                        Yc.ctypes.data, Sc.ctypes.data, order, sc.ctypes.data,
                                        count.ctypes.data, A.ctypes.data, B.ctypes.data),
                 "patch recovery")
    coef_v = np.empty((nv, T, 6))
    ok = np.empty(nv, np.int8)
    native.check(_kernel("fm_spr_solve")(nv, order, A.ctypes.data, B.ctypes.data,
                                         count.ctypes.data, 2 * T, 1e-10, coef_v.ctypes.data,
                                         ok.ctypes.data), "patch recovery")
    scale = np.ones(n_nodes)
    scale[verts] = sc
    usable = np.zeros(n_nodes, bool)
    usable[verts] = ok.astype(bool)
    coef = np.zeros((n_nodes, T, 6))
    coef[verts] = coef_v
    return scale, coef, usable, nv


def _evaluate(X, scale, coef, order, nodes_idx, patch_idx, out, weight):
    """Add the patch polynomials *patch_idx* evaluated at *nodes_idx* to out / weight (the
    C kernel's fm_spr_eval)."""
    from . import native
    pn = np.ascontiguousarray(nodes_idx, dtype=np.int64)
    pv = np.ascontiguousarray(patch_idx, dtype=np.int64)
    native.check(_kernel("fm_spr_eval")(len(pn), pn.ctypes.data, pv.ctypes.data, len(X),
                                        X.ctypes.data, scale.ctypes.data, coef.ctypes.data,
                                        order, out.ctypes.data, weight.ctypes.data),
                 "patch recovery")


def recover(X, el, etype, Y, S, Sn, recovery="spr", boundary=None):
    """Recovered nodal stresses (N, 6) and (patches fitted, corner nodes).  *boundary*: the
    (N,) mask of the boundary nodes when the caller has it (else found from the elements)."""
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
    if recovery == "average":
        return avg, 0, len(_compact(el[:, :4], n_nodes)[0])
    if recovery != "spr":
        raise InputError("unknown recovery %r: choose one of %s" % (recovery, ", ".join(RECOVERIES)))
    scale, coef, usable, n_corner = _fit_patches(X, el, Y, S, order, n_nodes)
    if boundary is None:
        boundary = fe.boundary_nodes(el, n_nodes)
    inner = usable & ~boundary
    out = np.zeros((n_nodes, 6))
    weight = np.zeros(n_nodes)
    # interior corner nodes: their own patch
    own = np.flatnonzero(inner)
    _evaluate(X, scale, coef, order, own, own, out, weight)
    # mid-side nodes: the patches of their edge's two interior ends
    if n == 10:
        mids, first = _first_occurrence(el[:, 4:], n_nodes)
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


def estimate(nodes, elements, element_type, displacements, E, nu, recovery="spr",
             boundary=None):
    """The ZZ error estimate (:class:`ErrorEstimate`) of the displacements of a tetra4 or
    tetra10 mesh (0-based ``elements`` in SMESH order) with Young's modulus *E* and Poisson's
    ratio *nu* (numbers, or one per element).  *boundary*: optionally the (F, >= 3) boundary
    faces of the mesh, which spare finding them from the elements (one material only: the
    faces between materials are boundaries of their recoveries)."""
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
    bmask = None
    if boundary is not None and len(mats) == 1:
        bmask = np.zeros(len(X), bool)
        bmask[np.asarray(boundary)[:, :3].ravel()] = True
    for k, (Ek, nuk) in enumerate(mats):
        sel = np.flatnonzero(group == k)
        e_k = el[sel]
        D = fe.elasticity(Ek, nuk)
        C = fe.compliance(Ek, nuk)
        Y, S, Sn = element_fields(X, e_k, element_type, U, D)
        rec, used, tot = recover(X, e_k, element_type, Y, S, Sn, recovery, bmask)
        fitted += used
        total += tot
        if len(mats) == 1:
            recovered = rec
        else:
            nodes_k = _compact(e_k, len(X))[0]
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
