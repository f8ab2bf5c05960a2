# SPDX-License-Identifier: LGPL-2.1-or-later
"""Point-in-solid test against a closed boundary triangulation (C kernel ``inout.c``).

The paper's criterion (a) of node generation and its mis-match element removal (sections
3.3 and 3.4) both ask "is this point inside the domain?".  FreeCAD's ``Shape.isInside``
answers in ~75 us a point; this kernel answers millions of points a second from the
boundary triangulation by ray-crossing parity (see the C source for the robustness rule).

Building the kernel's index of the triangles costs more than answering a few thousand
points: ``InsideTest`` builds it once for a surface that is asked again and again (the
volume node generation asks at every level of its octree and in its C kernel); ``inside``
builds, answers and frees.
"""
import ctypes

import numpy as np

from . import native
from ..errors import InputError


def _lib():
    lib = native.load("inout")
    o = lib.fm_inout_open
    o.restype = ctypes.c_void_p
    o.argtypes = [ctypes.POINTER(ctypes.c_double), ctypes.c_int64, ctypes.POINTER(ctypes.c_int32),
                  ctypes.c_int64, ctypes.c_int32, ctypes.c_int64, ctypes.POINTER(ctypes.c_int32)]
    q = lib.fm_inout_query
    q.restype = ctypes.c_int
    q.argtypes = [ctypes.c_void_p, ctypes.POINTER(ctypes.c_double), ctypes.c_int64,
                  ctypes.POINTER(ctypes.c_int8)]
    c = lib.fm_inout_close
    c.restype = None
    c.argtypes = [ctypes.c_void_p]
    return lib


def _surface(vertices, triangles):
    v = native.as_f64(vertices, 3)
    t = native.as_i32(triangles, 3)
    if len(t) and (t.min() < 0 or t.max() >= len(v)):
        raise InputError("boundary triangulation refers to vertices that do not exist")
    return v, t


class InsideTest:
    """``test(points)``: which points lie inside the closed surface (*vertices*,
    *triangles*), as ``inside`` answers, from an index of the triangles built once.

    ``votes=3`` casts rays along x, y and z and takes the majority (three indices).  Use it
    as a context manager or call ``close``; the index is freed with the object otherwise.
    ``handle(axis)`` is the kernel's index for rays along that axis (for C kernels that take
    one, such as the volume node generation's), valid while the test is open."""

    def __init__(self, vertices, triangles, votes=1, axis=0):
        self.vertices, self.triangles = _surface(vertices, triangles)
        self._lib = _lib()
        self._handles = {}
        axes = [axis] if votes == 1 else [0, 1, 2]
        if not len(self.triangles):
            self._axes = axes
            return
        try:
            for ax in axes:
                st = ctypes.c_int32(0)
                h = self._lib.fm_inout_open(
                    native.ptr(self.vertices, ctypes.c_double), len(self.vertices),
                    native.ptr(self.triangles, ctypes.c_int32), len(self.triangles), ax,
                    native.memory_cap_bytes(), ctypes.byref(st))
                if not h:
                    native.check(st.value or native.FM_ERR_INTERNAL, "IN/OUT test")
                self._handles[ax] = h
        except BaseException:
            self.close()
            raise
        self._axes = axes

    def handle(self, axis=0):
        return self._handles.get(axis)

    def __call__(self, points):
        p = native.as_f64(points, 3)
        if not self._handles:
            if len(self.triangles):
                raise InputError("the IN/OUT test was closed")
            return np.zeros(len(p), dtype=bool)
        acc = np.zeros(len(p), dtype=np.int32)
        out = np.empty(len(p), dtype=np.int8)
        for ax in self._axes:
            st = self._lib.fm_inout_query(self._handles[ax], native.ptr(p, ctypes.c_double),
                                          len(p), native.ptr(out, ctypes.c_int8))
            native.check(st, "IN/OUT test")
            acc += out
        return acc * 2 > len(self._axes)

    def close(self):
        handles, self._handles = getattr(self, "_handles", {}), {}
        for h in handles.values():
            self._lib.fm_inout_close(h)

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.close()

    def __del__(self):
        try:
            self.close()
        except Exception:       # interpreter shutdown: the library may be gone
            pass


def inside(vertices, triangles, points, axis=0, votes=1):
    """Boolean array: which *points* lie inside the closed surface (*vertices*, *triangles*).

    ``votes=3`` casts rays along x, y and z and takes the majority, which tolerates small
    cracks in a surface that is not exactly watertight.
    """
    with InsideTest(vertices, triangles, votes=votes, axis=axis) as test:
        return test(points)
