"""Bucketing node generation (paper, section 3.3): greedy acceptance of lattice candidates.

``accept(candidates, h, fixed, hfixed, ratio)`` keeps a candidate when no node accepted
before it (fixed nodes first, then candidates in the order given) lies closer than
``ratio * min(h_candidate, h_node)``.  The C kernel ``nodes.c`` does it bucket by bucket.
"""
import ctypes

import numpy as np

from . import native

_D = ctypes.POINTER(ctypes.c_double)


def _lib():
    lib = native.load("nodes")
    f = lib.fm_accept
    f.restype = ctypes.c_int
    f.argtypes = [_D, _D, ctypes.c_int64, _D, _D, ctypes.c_int64, ctypes.c_double,
                  ctypes.POINTER(ctypes.c_int8), ctypes.c_int64]
    return lib


def accept(candidates, h, fixed=None, hfixed=None, ratio=0.85):
    """Boolean mask of the accepted candidates (see module docstring)."""
    c = native.as_f64(candidates, 3)
    hc = np.ascontiguousarray(np.broadcast_to(h, (len(c),)), dtype=np.float64)
    if fixed is None:
        fixed = np.zeros((0, 3))
    f = native.as_f64(fixed, 3)
    hf = np.ascontiguousarray(np.broadcast_to(hfixed if hfixed is not None else 1.0, (len(f),)),
                              dtype=np.float64)
    out = np.zeros(len(c), dtype=np.int8)
    st = _lib().fm_accept(native.ptr(f, ctypes.c_double), native.ptr(hf, ctypes.c_double), len(f),
                          native.ptr(c, ctypes.c_double), native.ptr(hc, ctypes.c_double), len(c),
                          float(ratio), native.ptr(out, ctypes.c_int8), native.memory_cap_bytes())
    native.check(st, "node acceptance")
    return out.astype(bool)
