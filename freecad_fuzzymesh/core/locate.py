# SPDX-License-Identifier: LGPL-2.1-or-later
"""Fields that live on a tetrahedral mesh: point location and the Lipschitz envelope
(C kernel ``meshfield.c``).

``TetLocator(nodes, tets)`` files the tetrahedra in a hierarchy of grids once (each one
where it touches at most eight cells, so strongly graded meshes cost no more than uniform
ones) and then answers, for any points, the tetrahedron that holds each one and its
barycentric coordinates; a point outside the mesh gets the nearest tetrahedron among its
grid neighbours with clamped coordinates.  ``interpolate(P, values)`` is the piecewise
linear field of nodal values at P.

``lipschitz_envelope(values, edges, lengths, slope)`` is min_j (v_j + slope * dist(i, j))
over the graph of the mesh's edges: the largest field below the values whose growth along
every edge path is at most *slope* (a gradation limit on the mesh itself).
"""
import ctypes

import numpy as np

from . import native
from ..errors import InputError

_i64 = ctypes.c_int64
_ptr = ctypes.c_void_p
_fns = {}


def _lib():
    key = native.library_path("meshfield")
    if key not in _fns:
        lib = native.load("meshfield")
        spec = {"new": ("fm_loc_new", [_ptr, _i64, _ptr, _i64, _i64, _ptr]),
                "query": ("fm_loc_query", [_ptr, _ptr, _i64, _ptr, _ptr, _ptr]),
                "free": ("fm_loc_free", [_ptr]),
                "lipschitz": ("fm_lipschitz", [_i64, _ptr, _ptr, _ptr, _ptr, ctypes.c_double,
                                               _ptr, _i64])}
        fns = {}
        for name, (sym, args) in spec.items():
            f = lib[sym]
            f.argtypes = args
            f.restype = None if name == "free" else ctypes.c_int
            fns[name] = f
        _fns[key] = fns
    return _fns[key]


class TetLocator:
    """Point location in the tetrahedra *tets* (M, >= 4; the first four columns are used) of
    *nodes* (N, 3).  The C handle is freed with the object."""

    def __init__(self, nodes, tets):
        X = native.as_f64(nodes)
        T = np.asarray(tets)
        if X.ndim != 2 or X.shape[1] != 3 or len(X) < 4:
            raise InputError("point location needs (N, 3) nodes, N >= 4")
        if T.ndim != 2 or T.shape[1] < 4 or len(T) == 0:
            raise InputError("point location needs (M, 4) tetrahedra, M >= 1")
        T = native.as_i32(T[:, :4])
        if T.min() < 0 or T.max() >= len(X):
            raise InputError("the tetrahedra refer to nodes that do not exist")
        self.nodes, self.tets = X, T
        self._h = None
        h = ctypes.c_void_p()
        fns = _lib()
        native.check(fns["new"](X.ctypes.data, len(X), T.ctypes.data, len(T),
                                native.memory_cap_bytes(), ctypes.addressof(h)),
                     "point location (building the grids)")
        self._h = h
        self._free = fns["free"]

    def __del__(self):
        h, self._h = getattr(self, "_h", None), None
        if h:
            self._free(h)

    def locate(self, points):
        """(elem (n,) int32, barycentric (n, 4), inside (n,) bool) of the points."""
        P = native.as_f64(points).reshape(-1, 3)
        n = len(P)
        elem = np.empty(n, np.int32)
        lam = np.empty((n, 4))
        inside = np.empty(n, np.int8)
        if n:
            native.check(_lib()["query"](self._h, P.ctypes.data, n, elem.ctypes.data,
                                         lam.ctypes.data, inside.ctypes.data),
                         "point location")
        return elem, lam, inside.astype(bool)

    def interpolate(self, points, values):
        """The piecewise-linear field of the nodal *values* (N,) at *points* (n, 3)."""
        elem, lam, _ = self.locate(points)
        v = np.asarray(values, dtype=np.float64)
        return np.einsum("nk,nk->n", lam, v[self.tets[elem]])


def mesh_edges(tets, n_nodes=None):
    """(E, 2) unique corner edges of tetrahedra (i < j)."""
    T = np.asarray(tets)[:, :4].astype(np.int64)
    e = np.sort(T[:, [0, 1, 1, 2, 0, 2, 0, 3, 1, 3, 2, 3]].reshape(-1, 2), axis=1)
    m = int(T.max()) + 1 if n_nodes is None else int(n_nodes)
    key = np.unique(e[:, 0] * m + e[:, 1])
    return np.stack([key // m, key % m], axis=1)


def lipschitz_envelope(values, edges, lengths, slope):
    """min_j (values_j + slope * dist(i, j)) on the graph of *edges* (E, 2) with *lengths*."""
    v = native.as_f64(values).ravel()
    e = np.asarray(edges, dtype=np.int64).reshape(-1, 2)
    w = native.as_f64(lengths).ravel()
    n = len(v)
    if len(w) != len(e):
        raise InputError("one length an edge is needed")
    if len(e) and (e.min() < 0 or e.max() >= n):
        raise InputError("the edges refer to nodes that do not exist")
    src = np.concatenate([e[:, 0], e[:, 1]])
    dst = np.concatenate([e[:, 1], e[:, 0]]).astype(np.int32)
    ww = np.concatenate([w, w])
    order = np.argsort(src, kind="stable")
    indptr = np.zeros(n + 1, np.int64)
    np.cumsum(np.bincount(src, minlength=n), out=indptr[1:])
    dst = np.ascontiguousarray(dst[order])
    ww = np.ascontiguousarray(ww[order])
    out = np.empty(n)
    native.check(_lib()["lipschitz"](n, v.ctypes.data, indptr.ctypes.data, dst.ctypes.data,
                                     ww.ctypes.data, float(slope), out.ctypes.data,
                                     native.memory_cap_bytes()), "Lipschitz envelope")
    return out
