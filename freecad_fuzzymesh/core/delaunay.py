# SPDX-License-Identifier: LGPL-2.1-or-later
"""Delaunay triangulations in 2-D and 3-D (C kernel ``native/delaunay.c``).

The paper builds its elements with Watson's incremental method (its ref. 3: D. F. Watson,
"Computing the n-dimensional Delaunay tessellation with application to Voronoi polytopes",
Computer J. 24, 1981).  The kernel is Bowyer-Watson over a BRIO/Hilbert insertion order,
located by a visibility walk from the previous point, with exact predicates (Shewchuk's
filtered expansion arithmetic) and symbolic perturbation, so co-spherical lattice nodes are
no special case; see the C source for the methods and their references.

    >>> import numpy as np
    >>> tets = delaunay_3d(np.random.default_rng(0).random((100, 3)))   # (M, 4) int32
    >>> tris = delaunay_2d(np.random.default_rng(0).random((100, 2)))   # (M, 3) int32

Every tetrahedron (a, b, c, d) is positively oriented, det[b-a, c-a, d-a] > 0; every
triangle is counter-clockwise.  Degenerate input (fewer than d+1 distinct points, or all
points coplanar in 3-D / collinear in 2-D) gives an empty (0, 4) / (0, 3) array.  Points
with exactly equal coordinates are merged: the first one inserted is kept and the others
are reported by :meth:`Delaunay3D.duplicates`.

For boundary recovery and refinement, :class:`Delaunay3D` and :class:`Delaunay2D` keep a
live triangulation that accepts more points::

    >>> d = Delaunay3D(np.random.default_rng(1).random((50, 3)))
    >>> d.insert([[0.5, 0.5, 0.5]])
    >>> t, n = d.tetrahedra(), d.neighbors()   # n[i, j]: tet across the face opposite t[i, j]
"""
import ctypes
import weakref

import numpy as np

from . import native
from .topology import TET_FACE_APEX
from ..errors import InputError

__all__ = ["delaunay_3d", "delaunay_2d", "Delaunay3D", "Delaunay2D"]

_c_void_pp = ctypes.POINTER(ctypes.c_void_p)
_c_i64p = ctypes.POINTER(ctypes.c_int64)
_c_i32p = ctypes.POINTER(ctypes.c_int32)
_c_f64p = ctypes.POINTER(ctypes.c_double)


def _bind(lib):
    if getattr(lib, "_fm_bound", False):
        return lib
    for d in ("2", "3"):
        f = getattr(lib, "fm_del%s_new" % d)
        f.restype, f.argtypes = ctypes.c_int, [ctypes.c_int64, _c_void_pp]
        f = getattr(lib, "fm_del%s_free" % d)
        f.restype, f.argtypes = None, [ctypes.c_void_p]
        f = getattr(lib, "fm_del%s_insert" % d)
        f.restype, f.argtypes = ctypes.c_int, [ctypes.c_void_p, _c_f64p, ctypes.c_int64]
        f = getattr(lib, "fm_del%s_counts" % d)
        f.restype, f.argtypes = ctypes.c_int, [ctypes.c_void_p, _c_i64p]
        f = getattr(lib, "fm_del%s_cells" % d)
        f.restype, f.argtypes = ctypes.c_int, [ctypes.c_void_p, _c_i32p, _c_i32p, ctypes.c_int64]
        f = getattr(lib, "fm_del%s_take" % d)
        f.restype, f.argtypes = ctypes.c_int, [ctypes.c_void_p, ctypes.POINTER(_c_i32p), _c_i64p]
        f = getattr(lib, "fm_del%s_duplicates" % d)
        f.restype, f.argtypes = ctypes.c_int, [ctypes.c_void_p, _c_i32p, ctypes.c_int64]
        f = getattr(lib, "fm_del%s_check" % d)
        f.restype, f.argtypes = ctypes.c_int, [ctypes.c_void_p, _c_i64p]
        f = getattr(lib, "fm_del%s_bytes" % d)
        f.restype, f.argtypes = ctypes.c_int64, [ctypes.c_void_p, ctypes.c_int]
    lib.fm_free.restype, lib.fm_free.argtypes = None, [ctypes.c_void_p]
    lib._fm_bound = True
    return lib


def _lib():
    return _bind(native.load("delaunay"))


def _points(points, dim):
    try:
        p = np.asarray(points, dtype=np.float64)
    except (TypeError, ValueError) as exc:
        raise InputError("Delaunay %d-D: points must be numbers (%s)" % (dim, exc)) from exc
    if p.size == 0:
        return np.zeros((0, dim))
    if p.ndim != 2 or p.shape[1] != dim:
        raise InputError("Delaunay %d-D: points must be an (N, %d) array, got shape %s"
                         % (dim, dim, p.shape))
    p = np.ascontiguousarray(p)
    finite = np.isfinite(p).all(axis=1)
    if not finite.all():
        bad = np.flatnonzero(~finite)
        raise InputError("Delaunay %d-D: %d point(s) have non-finite coordinates (NaN or inf), "
                         "the first at index %d: %s; remove or fix them"
                         % (dim, len(bad), bad[0], p[bad[0]].tolist()))
    if len(p) > 2 ** 31 - 16:
        raise InputError("Delaunay %d-D: at most 2^31 points, got %d" % (dim, len(p)))
    return p


class _Triangulation:
    _dim = None
    _what = None

    def __init__(self, points=None):
        self._libref = _lib()
        h = ctypes.c_void_p()
        native.check(getattr(self._libref, "fm_del%d_new" % self._dim)(
            native.memory_cap_bytes(), ctypes.byref(h)), self._what)
        self._h = h
        self._finalizer = weakref.finalize(self, getattr(self._libref, "fm_del%d_free" % self._dim), h)
        if points is not None:
            self.insert(points)

    def _f(self, name):
        return getattr(self._libref, "fm_del%d_%s" % (self._dim, name))

    def insert(self, points):
        """Insert more points; their indices continue after the points given so far."""
        p = _points(points, self._dim)
        if len(p):
            native.check(self._f("insert")(self._h, native.ptr(p, ctypes.c_double), len(p)), self._what)

    def _counts(self):
        c = np.zeros(5, dtype=np.int64)
        native.check(self._f("counts")(self._h, native.ptr(c, ctypes.c_int64)), self._what)
        return c

    @property
    def npoints(self):
        """Number of points received (inserted, merged as duplicates, or pending)."""
        return int(self._counts()[0])

    def _cells(self, with_neighbors):
        k = self._dim + 1
        m = int(self._counts()[3])
        cells = np.empty((m, k), dtype=np.int32)
        nbrs = np.empty((m, k), dtype=np.int32) if with_neighbors else None
        if m:
            native.check(self._f("cells")(self._h, native.ptr(cells, ctypes.c_int32),
                                          native.ptr(nbrs, ctypes.c_int32) if with_neighbors else None,
                                          m), self._what)
        return cells, nbrs

    def neighbors(self):
        """(M, d+1) int32: row of the element across the face opposite each vertex, -1 on
        the convex hull; rows match the current element array."""
        return self._cells(True)[1]

    def duplicates(self):
        """(N,) int32: -1 for a point that is a vertex (or pending), else the index of the
        point with equal coordinates it was merged into."""
        n = self.npoints
        out = np.empty(n, dtype=np.int32)
        if n:
            native.check(self._f("duplicates")(self._h, native.ptr(out, ctypes.c_int32), n), self._what)
        return out

    def check(self):
        """Exact debug check of the live structure: neighbour symmetry, positive orientation,
        local Delaunay property of every face, hull convexity.  Returns a dict of violation
        counts (all zero when valid)."""
        c = np.zeros(4, dtype=np.int64)
        native.check(self._f("check")(self._h, native.ptr(c, ctypes.c_int64)), self._what)
        return {"links": int(c[0]), "orientation": int(c[1]), "delaunay": int(c[2]), "hull": int(c[3])}

    def allocated_bytes(self, peak=False):
        """Bytes allocated by the kernel for this triangulation, now or at the peak (array
        capacities counted, whether touched or not)."""
        return int(self._f("bytes")(self._h, 1 if peak else 0))


class Delaunay3D(_Triangulation):
    """A live 3-D Delaunay triangulation: ``Delaunay3D(points)``, then ``insert(points)``."""
    _dim = 3
    _what = "3-D Delaunay triangulation"

    def tetrahedra(self):
        """(M, 4) int32, each positively oriented: det[b-a, c-a, d-a] > 0."""
        return self._cells(False)[0]

    def smesh_cells(self):
        """The tetrahedra in SMESH's orientation, (a, c, b, d) of each (a, b, c, d) above,
        (M, 4) int32, and the (M, 4) int64 elements across their ``topology.TET_FACES``
        faces, -1 on the hull (what ``conform.tet_neighbours`` finds, from the kernel's
        own adjacency)."""
        t, nb = self._cells(True)
        # TET_FACES face k of (a, c, b, d) is the kernel's face opposite vertex _FACE_OF[k]
        return (np.ascontiguousarray(t[:, [0, 2, 1, 3]]),
                np.ascontiguousarray(nb[:, self._FACE_OF], dtype=np.int64))

    # (SMESH vertex j is the kernel's vertex [0, 2, 1, 3][j])
    _FACE_OF = [[0, 2, 1, 3][a] for a in TET_FACE_APEX]


class Delaunay2D(_Triangulation):
    """A live 2-D Delaunay triangulation: ``Delaunay2D(points)``, then ``insert(points)``."""
    _dim = 2
    _what = "2-D Delaunay triangulation"

    def triangles(self):
        """(M, 3) int32, each counter-clockwise."""
        return self._cells(False)[0]


def _one_shot(cls, points, return_duplicates):
    p = _points(points, cls._dim)
    k = cls._dim + 1
    tri = cls(p)
    dups = tri.duplicates() if return_duplicates else None
    ptr = _c_i32p()
    m = ctypes.c_int64()
    # the kernel compacts its element array in place and hands the buffer over (no copy)
    native.check(tri._f("take")(tri._h, ctypes.byref(ptr), ctypes.byref(m)), cls._what)
    tri._finalizer()
    if m.value == 0:
        out = np.zeros((0, k), dtype=np.int32)
    else:
        addr = ctypes.cast(ptr, ctypes.c_void_p).value
        buf = (ctypes.c_int32 * (k * m.value)).from_address(addr)
        weakref.finalize(buf, tri._libref.fm_free, addr)
        out = np.frombuffer(buf, dtype=np.int32).reshape(m.value, k)
    return (out, dups) if return_duplicates else out


def delaunay_3d(points, return_duplicates=False):
    """Delaunay tetrahedra of (N, 3) *points*: (M, 4) int32, positively oriented.

    With ``return_duplicates=True`` also returns the (N,) duplicate map of
    :meth:`Delaunay3D.duplicates`.  Raises :class:`~freecad_fuzzymesh.errors.InputError` on
    non-finite coordinates and ``MemoryLimitError`` past the memory cap.
    """
    return _one_shot(Delaunay3D, points, return_duplicates)


def delaunay_2d(points, return_duplicates=False):
    """Delaunay triangles of (N, 2) *points*: (M, 3) int32, counter-clockwise."""
    return _one_shot(Delaunay2D, points, return_duplicates)
