# SPDX-License-Identifier: LGPL-2.1-or-later
r"""Constrained Delaunay triangulation of a plane domain (C kernel ``native/cdt2.c``).

The triangles of one CAD face in its scaled (u, v) plane, steps 3-6 of
``cad/facemesh.py``, in C after the 2-D Delaunay kernel::

    >>> import numpy as np
    >>> sq = np.array([[0, 0], [1, 0], [1, 1], [0, 1], [0.4, 0.5]], float)
    >>> tris, info = triangulate(sq, [[0, 1], [1, 2], [2, 3], [3, 0]])
    >>> len(tris), info["inside"]
    (4, 4)

:func:`triangulate` runs, on points ``xy`` with segments between them:

1. Delaunay triangulation of the points (``core.delaunay``: exact predicates, symbolic
   perturbation).  Points with equal coordinates are an error that names them.
2. Segment recovery by flips (Sloan's method): the edges crossing a missing segment are
   flipped until it is an edge, then the edges those flips changed are flipped back towards
   the Delaunay property, so the result is the constrained Delaunay triangulation (CDT).
   Orientation and in-circle tests are exact, and a flip is made only where the
   quadrilateral is strictly convex.  If the flip queue exceeds its budget (it never did in
   the tests), the triangles crossed by the segment are retriangulated directly; either way
   every segment becomes an edge, no point is added, and constrained edges are never
   flipped.  On co-circular points the CDT is not unique; the one returned is that of the
   kernel's tie-breaking (deterministic for the same input).
   A segment that passes exactly through another point (orientation exactly zero) raises
   :class:`CDTInputError` (``kind="through"``) naming both, unless ``on_point="split"``:
   then the segment is recovered as its pieces between the points on it, and
   ``info["splits"]`` lists (segment, point) pairs.  Two segments that cross raise
   ``kind="crossing"`` naming both by their point indices.
3. Classification: a flood fill from the convex hull that changes side each time it crosses
   a wall segment (``walls[i]`` True) and not when it crosses an internal segment (False:
   it stays a mesh edge, e.g. an edge lying inside a face).  Triangles outside (holes, the
   hull's extra triangles) are dropped.  The walls must close: every point must end an even
   number of wall segments, or ``kind="open"`` names the points that do not.
4. Slivers: an inside triangle of (nearly) zero area in xy (twice its area at most
   ``sliver_rel`` times its longest edge squared) with two constrained sides -- three
   nearly collinear boundary points -- has its third side flipped.
5. Quality (``xyz`` given and ``improve``): an edge is flipped where that raises the
   smallest 3-D angle of its two triangles by more than ``min_gain`` radians, keeping both
   counter-clockwise in xy (exact test), never a constrained edge nor an edge between two
   points of equal xyz (the copies of a pole); in rounds ordered by gain, at most
   ``max_flip_passes`` of them, as ``FaceMesher._improve``.

Segments given twice (either direction) count once; such an edge is a wall only if every
copy is.  A segment from a point to itself is an error.

In ``FaceMesher.mesh_face`` the call stands for steps 3-6: ``xy`` the scaled (u, v) of the
local points, ``segments`` its ``segs``, ``walls`` False for the pairs in ``inner`` (edges
oriented Internal/External), ``xyz = points[gid]`` (so the copies of a pole or of a seam
node have equal xyz and are never joined by a flip), ``improve`` False on planes and
cylinders; step 7 (node ids, collapsed pole triangles, orientation) stays with the caller.
A :class:`CDTInputError` names local point and segment indices, which ``gid`` maps back.

The exact predicates assume no overflow or underflow.  The points are therefore scaled by a
power of two (exactly) so that the largest coordinate magnitude lies in [0.5, 1), and a
coordinate below 2^-150 of it in magnitude is set to zero: a move below 1e-45 of the
domain's size that keeps every product of the predicates in the normal range.  Points that
become equal that way are duplicates.
"""
import ctypes
import math
import os
import types

import numpy as np

from . import native
from ..errors import InputError, MeshingError, NativeError

__all__ = ["triangulate", "CDTInputError"]

# kernel status codes beyond native.FM_* (see cdt2.c)
_GEOM = 16
_MORE = 17
_E_CROSS, _E_THROUGH, _E_SEGMENT, _E_TRIANGLE, _E_OPEN = 1, 2, 3, 4, 5
_INFO = ["segments_present", "segments_flipped", "recovery_flips", "delaunay_flips",
         "cavity_retriangulations", "n_splits", "parity_conflicts", "sliver_flips",
         "improve_flips", "improve_passes", "inside", "peak_bytes"]

_ptr, _i64 = ctypes.c_void_p, ctypes.c_int64   # arrays go as addresses: fm_cdt2 is called
                                              # once a face, and data_as costs per call


class CDTInputError(InputError):
    """The points and segments have no constrained triangulation as given.

    ``kind``: ``"duplicate"`` (points with equal coordinates), ``"crossing"`` (two segments
    cross), ``"through"`` (a segment passes through a point), ``"open"`` (points that end
    an odd number of wall segments).  ``points`` and ``segments`` hold the indices named.
    """

    def __init__(self, message, kind, points=(), segments=()):
        super().__init__(message)
        self.kind = kind
        self.points = tuple(int(p) for p in points)
        self.segments = tuple(int(s) for s in segments)


_bound = {}


def _lib():
    """The kernel's functions: fm_cdt2, and the 2-D Delaunay kernel's C API (fresh function
    objects, so that their argument types -- addresses -- are ours alone)."""
    key = (os.environ.get("FUZZYMESH_CFLAGS", ""), os.environ.get("FUZZYMESH_BUILD_DIR", ""))
    fns = _bound.get(key)
    if fns is not None:
        return fns
    lib, dl = native.load("cdt2"), native.load("delaunay")
    spec = {"cdt": (lib, "fm_cdt2", [_ptr, _i64, _ptr, _ptr, _ptr, _i64, _ptr, _ptr, _i64, _ptr,
                                     _ptr, _i64, _ptr, _ptr, _ptr, _i64, _ptr, _ptr]),
            "new": (dl, "fm_del2_new", [_i64, _ptr]),
            "insert": (dl, "fm_del2_insert", [_ptr, _ptr, _i64]),
            "counts": (dl, "fm_del2_counts", [_ptr, _ptr]),
            "cells": (dl, "fm_del2_cells", [_ptr, _ptr, _ptr, _i64]),
            "duplicates": (dl, "fm_del2_duplicates", [_ptr, _ptr, _i64]),
            "free": (dl, "fm_del2_free", [_ptr])}
    fns = types.SimpleNamespace()
    for name, (so, sym, args) in spec.items():
        f = so[sym]
        f.restype = None if name == "free" else ctypes.c_int
        f.argtypes = args
        setattr(fns, name, f)
    _bound[key] = fns
    return fns


def _delaunay(fns, p):
    """Triangles, neighbours and the duplicate map of the Delaunay triangulation of *p*: the
    calls of ``delaunay.Delaunay2D`` in one go, the handle freed before returning."""
    what = "2-D Delaunay triangulation"
    h = ctypes.c_void_p()
    native.check(fns.new(native.memory_cap_bytes(), ctypes.addressof(h)), what)
    try:
        native.check(fns.insert(h, p.ctypes.data, len(p)), what)
        counts = np.zeros(5, dtype=np.int64)
        native.check(fns.counts(h, counts.ctypes.data), what)
        dup = np.empty(len(p), dtype=np.int32)
        native.check(fns.duplicates(h, dup.ctypes.data, len(p)), what)
        m = int(counts[3])
        tri = np.empty((m, 3), dtype=np.int32)
        nbr = np.empty((m, 3), dtype=np.int32)
        if m:
            native.check(fns.cells(h, tri.ctypes.data, nbr.ctypes.data, m), what)
    finally:
        fns.free(h)
    return tri, nbr, dup


def _coords(a, cols, what):
    try:
        p = np.ascontiguousarray(a, dtype=np.float64)
    except (TypeError, ValueError) as exc:
        raise InputError("cdt: %s must be numbers (%s)" % (what, exc)) from exc
    if p.size == 0:
        p = p.reshape(0, cols)
    if p.ndim != 2 or p.shape[1] != cols:
        raise InputError("cdt: %s must be an (n, %d) array, got shape %s" % (what, cols, p.shape))
    if np.isfinite(p).all():
        return p
    bad = np.flatnonzero(~np.isfinite(p).all(axis=1))
    if len(bad):
        raise InputError("cdt: %d of the %s are not finite (NaN or inf), the first at index "
                         "%d: %s" % (len(bad), what, bad[0], p[bad[0]].tolist()))
    return p


def _segments(segments, walls, n):
    s = np.asarray(segments)
    if s.size == 0:
        s = np.zeros((0, 2), dtype=np.int64)
    if s.ndim != 2 or s.shape[1] != 2:
        raise InputError("cdt: segments must be an (s, 2) array of point indices, got shape %s"
                         % (s.shape,))
    if not (np.issubdtype(s.dtype, np.integer) or
            (np.issubdtype(s.dtype, np.floating) and np.all(s == np.round(s)))):
        raise InputError("cdt: segments must be integer point indices")
    s = s.astype(np.int64)
    if len(s) and (s.min() < 0 or s.max() >= n):
        out = np.flatnonzero((s < 0).any(axis=1) | (s >= n).any(axis=1))
        i = out[0]
        raise InputError("cdt: segment %d (points %d-%d) names a point out of range 0..%d "
                         "(%d segment(s) do)" % (i, s[i, 0], s[i, 1], n - 1, len(out)))
    if len(s) and not (s[:, 0] != s[:, 1]).all():
        loops = np.flatnonzero(s[:, 0] == s[:, 1])
        raise InputError("cdt: segment %d joins point %d to itself" % (loops[0], s[loops[0], 0]))
    if walls is None:
        w = np.ones(len(s), dtype=bool)
    else:
        w = np.asarray(walls, dtype=bool).reshape(-1)
        if len(w) != len(s):
            raise InputError("cdt: walls must have one flag a segment (%d), got %d"
                             % (len(s), len(w)))
    return s, w


def _dedupe(s, w, n):
    """Unique segments in the order of their first occurrence: (segments, walls -- a wall
    only if every copy is --, index of each in the caller's array)."""
    if not len(s):
        return s, w, np.zeros(0, dtype=np.int64)
    key = np.minimum(s[:, 0], s[:, 1]) * n + np.maximum(s[:, 0], s[:, 1])
    _, first, inv = np.unique(key, return_index=True, return_inverse=True)
    inv = inv.reshape(-1)
    internal = np.zeros(len(first), dtype=bool)
    internal[inv[~w]] = True
    order = np.argsort(first, kind="stable")
    return s[first[order]], ~internal[order], first[order]


def _check_closed(s, w, n, given=None, given_walls=None, xy=None):
    """Raise ``kind="open"`` when a point ends an odd number of the (unique) wall segments
    *s*; *given*: the caller's segments, to name walls given twice between the same points;
    *xy*: the points, to name loose ends that nearly meet."""
    ends = s[w].reshape(-1)
    if not len(ends):
        return
    odd = np.flatnonzero(np.bincount(ends, minlength=n) % 2)
    if not len(odd):
        return
    show = ", ".join(str(int(p)) for p in odd[:8]) + (", ..." if len(odd) > 8 else "")
    why, pair = "", []
    if given is not None:
        g = given[given_walls]
        idx = np.flatnonzero(given_walls)
        key = np.minimum(g[:, 0], g[:, 1]) * n + np.maximum(g[:, 0], g[:, 1])
        order = np.argsort(key, kind="stable")
        same = np.flatnonzero(key[order][1:] == key[order][:-1])
        oddset = set(odd.tolist())
        for k in same:
            i, j = idx[order[k]], idx[order[k + 1]]
            if int(given[i, 0]) in oddset or int(given[i, 1]) in oddset:
                pair = [int(i), int(j)]
                why = ("; walls %d and %d both join points %d and %d, and count once: a loop of "
                       "two segments between the same points encloses no area (an edge loop "
                       "with too few points: put more points on those edges)"
                       % (i, j, given[i, 0], given[i, 1]))
                break
    if not why and xy is not None and len(odd) >= 2:
        q = xy[odd[:256]]
        d = np.linalg.norm(q[:, None, :] - q[None, :, :], axis=2)
        np.fill_diagonal(d, np.inf)
        i, j = np.unravel_index(np.argmin(d), d.shape)
        size = float(np.max(xy.max(axis=0) - xy.min(axis=0))) or 1.0
        if d[i, j] <= 1e-3 * size:
            pair = []
            why = ("; points %d and %d are %.3g apart (%.2g of the domain's size): two ends of "
                   "a loop that do not meet, e.g. edges that meet only within the model's "
                   "tolerance" % (odd[i], odd[j], d[i, j], d[i, j] / size))
    raise CDTInputError(
        "cdt: the walls do not close: %d point(s) end an odd number of wall segments (%s)%s; "
        "each boundary loop must be closed, or the segments that do not bound the domain "
        "marked walls=False" % (len(odd), show, why), "open", points=odd[:64], segments=pair)


def _duplicates(dup, xy):
    k = np.flatnonzero(dup >= 0)
    pairs = [(int(dup[i]), int(i)) for i in k[:5]]
    text = "; ".join("points %d and %d at %s" % (a, b, xy[b].tolist()) for a, b in pairs)
    raise CDTInputError("cdt: %d point(s) have the same coordinates as an earlier one: %s%s"
                        % (len(k), text, "; ..." if len(k) > 5 else ""), "duplicate",
                        points=[p for ab in pairs for p in ab])


def _normalised(p):
    """*p* scaled by a power of two to a largest magnitude in [0.5, 1), components below
    2^-150 set to zero (see the module docstring)."""
    m = float(np.abs(p).max()) if p.size else 0.0
    if m == 0.0:
        return p
    q = np.ldexp(p, -math.frexp(m)[1])
    q[np.abs(q) < 2.0 ** -150] = 0.0
    return q


def _seg_text(i, s):
    return "segment %d (points %d-%d)" % (i, s[0], s[1])


def triangulate(xy, segments, walls=None, xyz=None, improve=True, max_flip_passes=12,
                on_point="raise", sliver_rel=1e-10, min_gain=1e-9, classify=True,
                no_chords=0, _flip_budget=-1):
    """Triangles of the domain bounded by *segments* (see the module docstring).

    xy : (n, 2) float -- the points (the scaled parameter plane of a face).
    segments : (s, 2) int -- constrained edges between point indices.
    walls : (s,) bool or None -- True (default for all) where a segment bounds the domain;
        False for an internal edge, kept as a mesh edge without changing side.
    xyz : (n, 3) float or None -- 3-D positions of the points, for the quality flips.
    improve, max_flip_passes, min_gain : the quality flips (step 5).
    on_point : "raise" or "split" -- a segment passing exactly through a point.
    sliver_rel : the sliver threshold of step 4.
    classify : False returns every triangle of the convex hull (steps 3 skipped; steps 4
        and 5 then treat every triangle as inside).
    no_chords : the first *no_chords* points are boundary points: no quality flip makes an
        edge between two of them (on a curved face such a chord leaves the surface).

    Returns ``(tris, info)``: (t, 3) int32 counter-clockwise in xy, and a dict of counts
    (``recovery_flips``, ``delaunay_flips``, ``improve_flips``, ``improve_passes``,
    ``splits`` as (segment, point) pairs, ...).  Raises :class:`CDTInputError` (an
    :class:`~freecad_fuzzymesh.errors.InputError`) on points and segments that have no
    constrained triangulation, ``InputError`` on malformed arrays, ``MemoryLimitError`` past
    the kernel's memory cap.
    """
    if on_point not in ("raise", "split"):
        raise InputError("cdt: on_point must be 'raise' or 'split', got %r" % (on_point,))
    p = _coords(xy, 2, "points xy")
    n = len(p)
    s, w = _segments(segments, walls, n)
    P3 = None
    if xyz is not None:
        P3 = _coords(xyz, 3, "3-D positions xyz")
        if len(P3) != n:
            raise InputError("cdt: xyz has %d rows, xy %d" % (len(P3), n))
        P3 = _normalised(P3)       # angles do not change; no overflow in their products
    p0, p = p, _normalised(p)
    info = {"points": n, "segments": len(s), "triangles": 0, "splits": []}
    fns = _lib()
    if n < 3:
        tri = np.zeros((0, 3), dtype=np.int32)
        nbr = tri
    else:
        tri, nbr, dup = _delaunay(fns, p)
        if dup.max() >= 0:
            _duplicates(dup, p0)
    if len(tri) == 0:
        if len(s):
            raise CDTInputError("cdt: the %d points are collinear (or fewer than 3): they bound "
                                "no area, so segments cannot be edges of triangles" % n,
                                "collinear")
        info.update({k: 0 for k in _INFO})
        return np.zeros((0, 3), dtype=np.int32), info
    nt = len(tri)
    seg32 = np.ascontiguousarray(s, dtype=np.int32).reshape(-1, 2)
    wall8 = np.ascontiguousarray(w, dtype=np.uint8)
    dpar = np.array([sliver_rel, min_gain], dtype=np.float64)
    ipar = np.array([1 if improve else 0, int(max_flip_passes), 1 if on_point == "split" else 0,
                     int(_flip_budget), 1 if classify else 0, int(no_chords)], dtype=np.int64)
    out = np.empty((nt, 3), dtype=np.int32)
    nout = np.zeros(1, dtype=np.int64)
    spcap = max(16, len(s)) if on_point == "split" else 0
    while True:
        split = np.empty((max(spcap, 1), 2), dtype=np.int32)
        kinfo = np.zeros(16, dtype=np.int64)
        err = np.zeros(8, dtype=np.int64)
        st = fns.cdt(p.ctypes.data, n, P3.ctypes.data if P3 is not None else None,
                         tri.ctypes.data, nbr.ctypes.data, nt, seg32.ctypes.data,
                         wall8.ctypes.data, len(seg32), dpar.ctypes.data, ipar.ctypes.data,
                         native.memory_cap_bytes(), out.ctypes.data, nout.ctypes.data,
                         split.ctypes.data, spcap, kinfo.ctypes.data, err.ctypes.data)
        if st != _MORE:
            break
        spcap = int(kinfo[5])
    if st == _GEOM:
        _raise_geom(err, s, w, p0)
    native.check(st, "constrained Delaunay triangulation")
    info.update({k: int(v) for k, v in zip(_INFO, kinfo)})
    info["triangles"] = nt
    if on_point == "split":
        info["splits"] = [(int(a), int(b)) for a, b in split[:int(kinfo[5])].tolist()]
    return out[:int(nout[0])].copy(), info


def _raise_geom(err, su, walls, p):
    kind, i, j, pt = (int(x) for x in err[:4])
    if kind == _E_OPEN:
        # the kernel names the first point; the message names them all
        _check_closed(*_dedupe(su, walls, len(p))[:2], len(p), su, walls, p)
        raise MeshingError("cdt: the walls do not close at point %d (%d points)" % (pt, err[4]))
    if kind == _E_CROSS:
        raise CDTInputError(
            "cdt: %s crosses %s: two segments that cross have no triangulation; split them at "
            "their crossing or move one" % (_seg_text(i, su[i]), _seg_text(j, su[j])),
            "crossing", points=list(su[i]) + list(su[j]), segments=[i, j])
    if kind == _E_THROUGH:
        raise CDTInputError(
            "cdt: %s passes through point %d at %s, which lies exactly on it; remove the point, "
            "split the segment there, or pass on_point='split'"
            % (_seg_text(i, su[i]), pt, p[pt].tolist()),
            "through", points=list(su[i]) + [pt], segments=[i])
    if kind == _E_SEGMENT:
        raise InputError("cdt: %s: point %d is in no triangle" % (_seg_text(i, su[i]), pt))
    if kind == _E_TRIANGLE:
        raise MeshingError("cdt: the Delaunay triangulation handed to the kernel is invalid at "
                           "triangle %d" % i)
    raise NativeError("cdt: the kernel reported an input error of unknown kind %d" % kind)
