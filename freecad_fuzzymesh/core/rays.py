# SPDX-License-Identifier: LGPL-2.1-or-later
"""First hits of rays on a triangulated surface (C kernel ``rays.c``).

The feature-size pattern measures wall thickness and gap widths by casting rays from
points of a shape's surface, inward and outward along the normal, against a triangulation
of that surface: ``RayTarget(V, T).first_hit(origins, directions, tmax, skip)`` gives the
distance to the first triangle each ray meets (+inf for none) and that triangle's index.
"""
import ctypes

import numpy as np

from . import native
from ..errors import InputError

_D = ctypes.POINTER(ctypes.c_double)
_I64 = ctypes.POINTER(ctypes.c_int64)
_I32 = ctypes.POINTER(ctypes.c_int32)


def _lib():
    lib = native.load("rays")
    lib.fm_rays_node_capacity.restype = ctypes.c_int64
    lib.fm_rays_node_capacity.argtypes = [ctypes.c_int64]
    b = lib.fm_rays_build
    b.restype = ctypes.c_int
    b.argtypes = [_D, ctypes.c_int64, _I32, ctypes.c_int64, _D, _I64, _D, _I64, _I64,
                  ctypes.c_int64, _I64]
    q = lib.fm_rays_first_hit
    q.restype = ctypes.c_int
    q.argtypes = [_D, ctypes.c_int64, _I32, ctypes.c_int64, _I64, _D, _I64, _I64,
                  ctypes.c_int64, _D, _D, _D, _I64, ctypes.c_int64, ctypes.c_double, _D, _I64]
    return lib


class RayTarget:
    """A triangulated surface (V (n, 3), T (m, 3)) prepared for ray queries."""

    def __init__(self, vertices, triangles):
        self.V = native.as_f64(vertices, 3)
        self.T = native.as_i32(np.asarray(triangles).reshape(-1, 3), 3)
        if len(self.T) and (self.T.min() < 0 or self.T.max() >= len(self.V)):
            raise InputError("the ray target's triangles refer to vertices that do not exist")
        if not np.all(np.isfinite(self.V)):
            raise InputError("the ray target has non-finite vertices")
        lib = _lib()
        nt = len(self.T)
        cap = int(lib.fm_rays_node_capacity(nt))
        self._perm = np.empty(max(nt, 1), np.int64)
        self._box = np.empty((cap, 6))
        self._span = np.empty((cap, 2), np.int64)
        self._kid = np.empty((cap, 2), np.int64)
        cen = np.empty((max(nt, 1), 3))
        n = ctypes.c_int64(0)
        st = lib.fm_rays_build(native.ptr(self.V, ctypes.c_double), len(self.V),
                               native.ptr(self.T, ctypes.c_int32), nt,
                               native.ptr(cen, ctypes.c_double), native.ptr(self._perm, ctypes.c_int64),
                               native.ptr(self._box, ctypes.c_double),
                               native.ptr(self._span, ctypes.c_int64),
                               native.ptr(self._kid, ctypes.c_int64), cap, ctypes.byref(n))
        native.check(st, "ray target tree")
        self._n = n.value
        self._lib = lib

    def first_hit(self, origins, directions, tmax=None, skip=None, tmin=0.0):
        """(t (r,), triangle (r,)) of the first hit of each ray in (tmin, tmax]; +inf, -1
        where a ray meets nothing.  ``directions`` need not be unit vectors: they are
        normalised; ``skip`` (r,) is a triangle each ray ignores (-1: none)."""
        O = native.as_f64(origins, 3)
        D = np.array(directions, dtype=np.float64).reshape(-1, 3)
        if len(D) != len(O):
            raise InputError("one direction per ray origin, got %d and %d" % (len(D), len(O)))
        nrm = np.sqrt(np.einsum("ij,ij->i", D, D))
        nrm[nrm == 0] = 1.0
        D = np.ascontiguousarray(D / nrm[:, None])
        r = len(O)
        tm = None if tmax is None else np.ascontiguousarray(
            np.broadcast_to(np.asarray(tmax, dtype=np.float64), (r,)))
        sk = None if skip is None else np.ascontiguousarray(
            np.broadcast_to(np.asarray(skip, dtype=np.int64), (r,)))
        t = np.empty(r)
        tri = np.empty(r, np.int64)
        st = self._lib.fm_rays_first_hit(
            native.ptr(self.V, ctypes.c_double), len(self.V), native.ptr(self.T, ctypes.c_int32),
            len(self.T), native.ptr(self._perm, ctypes.c_int64),
            native.ptr(self._box, ctypes.c_double), native.ptr(self._span, ctypes.c_int64),
            native.ptr(self._kid, ctypes.c_int64), self._n, native.ptr(O, ctypes.c_double),
            native.ptr(D, ctypes.c_double), None if tm is None else native.ptr(tm, ctypes.c_double),
            None if sk is None else native.ptr(sk, ctypes.c_int64), r, float(tmin),
            native.ptr(t, ctypes.c_double), native.ptr(tri, ctypes.c_int64))
        native.check(st, "ray casting")
        return t, tri
