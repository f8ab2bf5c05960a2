# SPDX-License-Identifier: LGPL-2.1-or-later
"""The spacing the geometry asks for: size sources and their graded field (C kernel
``sizefield.c``).

A *size source* is a ball (centre c_i, radius r_i) that wants a node spacing of at most
h_i there, with a reason: a short edge, a narrow face, a thin wall, a curved face or edge,
a narrow gap (``cad.features`` measures them on a shape).  The sources make one field,
graded like every spacing field of the project (a Lipschitz bound of slope g = ratio - 1):

    h_geo(x) = min_i  s * h_i + g * max(0, |x - c_i| - r_i)

(``s``: the node-count scale factor of the field it belongs to).  It is exact, not
sampled: a bounding-volume tree over the balls answers each point by branch and bound,
each node bounded twice (by the box of its balls and by the box of their centres, see
``sizefield.c``): about 1-2.5 million points a second for 10 000 synthetic sources on one
core in lattice order (``bench/bench_sizefield.py``); on the corpus parts' own queries
0.5-2.5 million (``elmer_shaft``'s 877 347 queries to 61 502 sources in 1.4-1.7 s, 2.1-2.7 s
with the ball boxes alone; ``trimesh_base_interface``'s 728 626 to 21 035 in 0.30-0.32 s,
0.25-0.27 s before); and ``box_min`` bounds the field from below over boxes.

:class:`FeatureSizeCore` is the numeric pattern of ``patterns.FeatureSize``: a *bound* in
the fuzzy superposition (see ``core.density``): it never coarsens the spacing the user's
patterns give, it makes it finer where the geometry needs it, h = min(h_user, h_geo).
"""
import ctypes
import math

import numpy as np

from . import native
from ..errors import InputError

SHORT_EDGE, NARROW_FACE, THICKNESS, FACE_CURVATURE, EDGE_CURVATURE, GAP = 1, 2, 3, 4, 5, 6
REASONS = {SHORT_EDGE: "short edge", NARROW_FACE: "narrow face", THICKNESS: "wall thickness",
           FACE_CURVATURE: "face curvature", EDGE_CURVATURE: "edge curvature",
           GAP: "narrow gap"}
DEFAULT_RATIO = 1.5          # the growth ratio of the geometry's field (measured: docs/patterns.md)
CHUNK = 65536
MERGE_CELL = 0.25            # Sources.merged: grid cell, times the spacing
MERGE_LEVEL = 1.25           # Sources.merged: spacings within this factor share a grid

_D = ctypes.POINTER(ctypes.c_double)
_I64 = ctypes.POINTER(ctypes.c_int64)


def _lib():
    lib = native.load("sizefield")
    lib.fm_sf_node_capacity.restype = ctypes.c_int64
    lib.fm_sf_node_capacity.argtypes = [ctypes.c_int64]
    b = lib.fm_sf_build
    b.restype = ctypes.c_int
    b.argtypes = [_D, _D, _D, ctypes.c_int64, ctypes.c_double, _I64, _D, _D, _D, _D, _I64, _I64,
                  ctypes.c_int64, _I64]
    tree = [_D, _D, _D, _I64, _D, _D, _D, _D, ctypes.c_double, _I64, _I64, ctypes.c_int64,
            ctypes.c_int64, ctypes.c_double, ctypes.c_double]
    e = lib.fm_sf_eval
    e.restype = ctypes.c_int
    e.argtypes = tree + [_D, ctypes.c_int64, _D, ctypes.c_double, _D, _I64]
    m = lib.fm_sf_box_min
    m.restype = ctypes.c_int
    m.argtypes = tree + [_D, ctypes.c_int64, _D]
    return lib


class Sources:
    """Size sources: ``points`` (k, 3) ball centres, ``h`` (k,) wanted spacings, ``radius``
    (k,) ball radii (0: points), ``reason`` (k,) int8 codes of :data:`REASONS`."""

    def __init__(self, points=None, h=None, radius=None, reason=None):
        P = np.zeros((0, 3)) if points is None else np.asarray(points, dtype=np.float64)
        self.points = np.ascontiguousarray(P.reshape(-1, 3))
        k = len(self.points)
        self.h = np.ascontiguousarray(np.broadcast_to(
            np.asarray(0.0 if h is None else h, dtype=np.float64), (k,)))
        self.radius = np.ascontiguousarray(np.broadcast_to(
            np.asarray(0.0 if radius is None else radius, dtype=np.float64), (k,)))
        self.reason = np.ascontiguousarray(np.broadcast_to(
            np.asarray(0 if reason is None else reason, dtype=np.int8), (k,)))
        if k and not (np.all(np.isfinite(self.points)) and np.all(np.isfinite(self.h))
                      and np.all(np.isfinite(self.radius))):
            raise InputError("size sources must have finite points, spacings and radii")
        if k and (self.h.min() <= 0 or self.radius.min() < 0):
            raise InputError("size sources need positive spacings and non-negative radii")

    def __len__(self):
        return len(self.points)

    @classmethod
    def join(cls, parts):
        parts = [p for p in parts if len(p)]
        if not parts:
            return cls()
        return cls(np.vstack([p.points for p in parts]), np.concatenate([p.h for p in parts]),
                   np.concatenate([p.radius for p in parts]),
                   np.concatenate([p.reason for p in parts]))

    def select(self, mask):
        return Sources(self.points[mask], self.h[mask], self.radius[mask], self.reason[mask])

    def floored(self, hmin):
        """The sources with every spacing raised to at least ``hmin``."""
        return Sources(self.points, np.maximum(self.h, float(hmin)), self.radius, self.reason)

    def merged(self, cell=MERGE_CELL, level=MERGE_LEVEL):
        """Fewer sources for the same field, never coarser: the sources whose spacings lie
        within one factor *level* of each other and whose centres fall in one grid cell of
        side *cell* times that spacing become one ball (the smallest spacing, the members'
        mean centre c, the radius max |c_j - c| + r_j, so the ball holds every member's and
        the field is at most each member's anywhere); finer than the original by at most
        the slope times the grown radius, about *cell* times the spacing."""
        k = len(self)
        if k < 2:
            return self
        lev = np.floor(np.log(self.h) / math.log(level)).astype(np.int64)
        side = cell * level ** lev.astype(np.float64)
        q = np.floor(self.points / side[:, None]).astype(np.int64)
        # the group of each source: its level and grid cell ranked into one integer, a
        # column at a time (1-D sorts, far cheaper than unique rows)
        inv = np.zeros(k, np.int64)
        for col in (lev, q[:, 0], q[:, 1], q[:, 2]):
            _, r = np.unique(col, return_inverse=True)
            _, inv = np.unique(inv * (int(r.max()) + 1) + r.ravel(), return_inverse=True)
            inv = inv.ravel()
        cnt = np.bincount(inv)
        if len(cnt) == k:
            return self
        c = np.column_stack([np.bincount(inv, weights=self.points[:, d]) for d in range(3)])
        c /= cnt[:, None]
        reach = np.linalg.norm(self.points - c[inv], axis=1) + self.radius
        order = np.lexsort((self.h, inv))        # per group, its finest member first
        starts = np.r_[0, np.flatnonzero(np.diff(inv[order])) + 1]
        first = order[starts]
        r = np.maximum.reduceat(reach[order], starts)
        return Sources(c, self.h[first], r, self.reason[first])

    def summary(self):
        """{reason name: (count, smallest h)}."""
        out = {}
        for code, name in REASONS.items():
            m = self.reason == code
            if m.any():
                out[name] = (int(m.sum()), float(self.h[m].min()))
        return out

    def to_dict(self):
        return {"points": self.points.tolist(), "h": self.h.tolist(),
                "radius": self.radius.tolist(), "reason": self.reason.tolist()}

    @classmethod
    def from_dict(cls, d):
        return cls(d["points"], d["h"], d.get("radius"), d.get("reason"))


def brute_force(points, sources, slope, scale=1.0):
    """min_i scale * h_i + slope * max(0, |x - c_i| - r_i) by brute force (tests)."""
    P = np.asarray(points, dtype=np.float64).reshape(-1, 3)
    out = np.full(len(P), np.inf)
    if not len(sources):
        return out
    step = max(1, 2_000_000 // len(sources))
    for s in range(0, len(P), step):
        d = np.linalg.norm(P[s:s + step, None, :] - sources.points[None], axis=2)
        v = scale * sources.h[None] + slope * np.maximum(d - sources.radius[None], 0.0)
        out[s:s + step] = v.min(axis=1)
    return out


class SourceField:
    """The graded field of :class:`Sources` (module docstring), behind a C tree.

    ``tolerance``: the relative error the search may leave (0: exact).  The tree search
    then stops looking once no unvisited source can be more than that much finer, so a point
    far from every feature is answered by its nearest ones instead of every source within
    the cone's reach; the value is at most min / (1 - tolerance), never above a cap."""

    def __init__(self, sources, ratio=DEFAULT_RATIO, tolerance=0.0):
        from .gradation import check_ratio
        self.sources = sources if isinstance(sources, Sources) else Sources(*sources)
        self.ratio = check_ratio(ratio)
        self.slope = self.ratio - 1.0
        self.tolerance = float(tolerance)
        if not 0.0 <= self.tolerance < 0.5:
            raise InputError("the tolerance of the size field must be in [0, 0.5), got %r"
                             % (tolerance,))
        self._tree = None

    def _build(self):
        if self._tree is None:
            lib = _lib()
            s = self.sources
            k = len(s)
            cap = int(lib.fm_sf_node_capacity(k))
            perm = np.empty(max(k, 1), np.int64)
            box = np.empty((cap, 6))
            hmin = np.empty(cap)
            cbox = np.empty((cap, 6))
            amin = np.empty(cap)
            span = np.empty((cap, 2), np.int64)
            kid = np.empty((cap, 2), np.int64)
            n = ctypes.c_int64(0)
            st = lib.fm_sf_build(native.ptr(s.points, ctypes.c_double),
                                 native.ptr(s.radius, ctypes.c_double),
                                 native.ptr(s.h, ctypes.c_double), k, self.slope,
                                 native.ptr(perm, ctypes.c_int64), native.ptr(box, ctypes.c_double),
                                 native.ptr(hmin, ctypes.c_double), native.ptr(cbox, ctypes.c_double),
                                 native.ptr(amin, ctypes.c_double), native.ptr(span, ctypes.c_int64),
                                 native.ptr(kid, ctypes.c_int64), cap, ctypes.byref(n))
            native.check(st, "size-source tree")
            # the sources in tree order: a leaf's sources are then contiguous in memory
            p = perm[:k]
            self.sources = Sources(s.points[p], s.h[p], s.radius[p], s.reason[p])
            self.order = p
            perm[:k] = np.arange(k)
            # the arrays stay as built: their pointers are made once (a field is queried
            # thousands of times per mesh, a few hundred points at a time)
            s = self.sources
            ptrs = [native.ptr(s.points, ctypes.c_double), native.ptr(s.radius, ctypes.c_double),
                    native.ptr(s.h, ctypes.c_double), native.ptr(perm, ctypes.c_int64),
                    native.ptr(box, ctypes.c_double), native.ptr(hmin, ctypes.c_double),
                    native.ptr(cbox, ctypes.c_double), native.ptr(amin, ctypes.c_double),
                    self.slope, native.ptr(span, ctypes.c_int64), native.ptr(kid, ctypes.c_int64),
                    k, n.value]
            self._tree = (lib, (perm, box, hmin, cbox, amin, span, kid), ptrs)
        return self._tree

    def _args(self, scale, slope):
        lib, _, ptrs = self._build()
        g = self.slope if slope is None else float(slope)
        return lib, ptrs + [float(scale), g]

    def spacing(self, points, scale=1.0, cap=None, slope=None, winner=False):
        """h_geo at (N, 3) points (+inf where no source reaches, or ``cap`` (N,) where no
        source is below it); with ``winner`` also the (N,) index of the source (-1: none).
        ``slope`` overrides the field's own (a steeper gradation limit of the field it
        belongs to)."""
        P = native.as_f64(np.asarray(points, dtype=np.float64).reshape(-1, 3), 3)
        n = len(P)
        out = np.empty(n)
        who = np.empty(n, np.int64) if winner else None
        c = None if cap is None else np.ascontiguousarray(
            np.broadcast_to(np.asarray(cap, dtype=np.float64), (n,)))
        lib, args = self._args(scale, slope)
        st = lib.fm_sf_eval(*args, native.ptr(P, ctypes.c_double), n,
                            None if c is None else native.ptr(c, ctypes.c_double),
                            self.tolerance, native.ptr(out, ctypes.c_double),
                            None if who is None else native.ptr(who, ctypes.c_int64))
        native.check(st, "size-source field")
        return (out, who) if winner else out

    def box_min(self, lo, hi, scale=1.0, slope=None):
        """Smallest value of the field over each box [lo_j, hi_j] ((B, 3) each, or (3,))."""
        L = np.asarray(lo, dtype=np.float64).reshape(-1, 3)
        H = np.asarray(hi, dtype=np.float64).reshape(-1, 3)
        B = np.ascontiguousarray(np.hstack([L, H]))
        out = np.empty(len(B))
        lib, args = self._args(scale, slope)
        st = lib.fm_sf_box_min(*args, native.ptr(B, ctypes.c_double), len(B),
                               native.ptr(out, ctypes.c_double))
        native.check(st, "size-source field")
        return out


class FeatureSizeCore:
    """The numeric feature-size pattern: a *bound* of the superposition (``core.density``).

    ``sources``: :class:`Sources`; ``ratio``: the growth ratio of its field (a field's
    gradation limit, when steeper, takes over).  Where it is finer than the user's patterns
    its membership is 1 and it gives the spacing; elsewhere it has no say."""

    kind = "feature_size"
    is_global = False
    is_bound = True
    has_layout = False

    def __init__(self, sources, ratio=DEFAULT_RATIO, tolerance=0.0):
        self.field = (sources if isinstance(sources, SourceField)
                      else SourceField(sources, ratio, tolerance))
        self.ratio = self.field.ratio

    @property
    def sources(self):
        return self.field.sources

    def resolved(self, base):
        return self

    def pruned(self, hmax):
        """This pattern without the sources that cannot be finer than ``hmax`` anywhere."""
        s = self.sources
        keep = s.h < hmax
        if keep.all():
            return self
        return FeatureSizeCore(SourceField(s.select(keep), self.ratio, self.field.tolerance))

    def slope(self, gradation=None):
        q = self.ratio if gradation is None else min(self.ratio, float(gradation))
        return q - 1.0

    def spacing(self, P, scale=1.0, cap=None, gradation=None, winner=False):
        if not len(self.sources):
            n = len(np.asarray(P).reshape(-1, 3))
            out = np.full(n, np.inf) if cap is None else np.broadcast_to(
                np.asarray(cap, dtype=np.float64), (n,)).copy()
            return (out, np.full(n, -1, np.int64)) if winner else out
        return self.field.spacing(P, scale, cap, self.slope(gradation), winner)

    def membership(self, P):
        """1 wherever a source reaches (alone, the bound has no one to beat)."""
        return np.isfinite(self.spacing(P)).astype(np.float64)

    def min_spacing(self):
        return float(self.sources.h.min()) if len(self.sources) else np.inf

    def max_spacing(self):
        return float(self.sources.h.max()) if len(self.sources) else 0.0

    def box_min(self, lo, hi, scale=1.0, gradation=None):
        if not len(self.sources):
            return np.full(len(np.asarray(lo).reshape(-1, 3)), np.inf)
        return self.field.box_min(lo, hi, scale, self.slope(gradation))

    def layout(self, scale=1.0):
        return None

    def describe(self):
        return {"sources": len(self.sources), "ratio": self.ratio,
                "reasons": self.sources.summary()}
