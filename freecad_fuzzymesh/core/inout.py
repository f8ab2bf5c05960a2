# SPDX-License-Identifier: LGPL-2.1-or-later
"""Point-in-solid test against a closed boundary triangulation (C kernel ``inout.c``).

The paper's criterion (a) of node generation and its mis-match element removal (sections
3.3 and 3.4) both ask "is this point inside the domain?".  FreeCAD's ``Shape.isInside``
answers in ~75 us a point; this kernel answers millions of points a second from the
boundary triangulation by ray-crossing parity (see the C source for the robustness rule).
"""
import ctypes

import numpy as np

from . import native
from ..errors import InputError


def _lib():
    lib = native.load("inout")
    f = lib.fm_inout
    f.restype = ctypes.c_int
    f.argtypes = [ctypes.POINTER(ctypes.c_double), ctypes.c_int64, ctypes.POINTER(ctypes.c_int32),
                  ctypes.c_int64, ctypes.POINTER(ctypes.c_double), ctypes.c_int64, ctypes.c_int32,
                  ctypes.POINTER(ctypes.c_int8), ctypes.c_int64]
    return lib


def inside(vertices, triangles, points, axis=0, votes=1):
    """Boolean array: which *points* lie inside the closed surface (*vertices*, *triangles*).

    ``votes=3`` casts rays along x, y and z and takes the majority, which tolerates small
    cracks in a surface that is not exactly watertight.
    """
    v = native.as_f64(vertices, 3)
    t = native.as_i32(triangles, 3)
    p = native.as_f64(points, 3)
    if len(t) and (t.min() < 0 or t.max() >= len(v)):
        raise InputError("boundary triangulation refers to vertices that do not exist")
    f = _lib().fm_inout
    axes = [axis] if votes == 1 else [0, 1, 2]
    acc = np.zeros(len(p), dtype=np.int32)
    out = np.empty(len(p), dtype=np.int8)
    for ax in axes:
        st = f(native.ptr(v, ctypes.c_double), len(v), native.ptr(t, ctypes.c_int32), len(t),
               native.ptr(p, ctypes.c_double), len(p), ax, native.ptr(out, ctypes.c_int8),
               native.memory_cap_bytes())
        native.check(st, "IN/OUT test")
        acc += out
    return acc * 2 > len(axes)
