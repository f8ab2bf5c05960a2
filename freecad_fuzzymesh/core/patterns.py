# SPDX-License-Identifier: LGPL-2.1-or-later
"""Numeric node patterns: what the core sees of a user's pattern (paper, section 3.2).

A numeric pattern is an *anchor* (a point, segment, polyline, circle or tube, box, sphere,
cylinder or sampled face, all plain numbers) with

* a distance ``d(x)`` from the anchor (0 on or inside it),
* a core radius ``r0`` and an extent ``r1 >= r0`` (both measured from the anchor),
* a core spacing ``hc`` and an outer spacing ``ho`` (by default the base spacing of the field,
  i.e. the ``Uniform`` pattern's),
* a grading law ``g`` that takes ``t = (d - r0) / (r1 - r0)`` in [0, 1] to the spacing::

      h(x) = hc                         d <= r0
           = g(hc, ho, t)               r0 < d < r1
           = ho (and the pattern ends)  d >= r1

* a membership that is the pattern's normalised node density (the paper lets "the membership
  function correspond to node density as well")::

      mu(x) = (1/h(x) - 1/ho) / (1/hc - 1/ho)      (= 1 - t when hc == ho)

  so mu is 1 on the core, falls monotonically and is 0 from the extent on.  A zone with
  ``r1 == r0`` (a Region without transition) has mu = 1 inside and 0 outside.
* optionally an explicit node layout (rings round a hole, a rosette round a crack tip),
  filtered by the max-membership rule in :class:`~.density.SpacingField`.

The spacing field combines patterns; see :mod:`.density` for the rule.  Everything here is
vectorised numpy: a pattern answers only for the points inside its bounding box grown by its
reach, which is what keeps ten patterns above five million points a second.
"""
import math

import numpy as np

from ..errors import InputError, GeometryError, MemoryLimitError

GRADING_LAWS = ("geometric", "linear", "quadratic", "smooth")
LAYOUT_MAX_NODES = 20_000_000     # an explicit layout larger than this is refused


def _layout_guard(count, kind):
    if count > LAYOUT_MAX_NODES:
        raise MemoryLimitError(
            "the %s pattern's explicit layout would have more than %d nodes: use a larger "
            "spacing or a smaller extent, or switch the layout off (rings=False / "
            "rosette=False)" % (kind, LAYOUT_MAX_NODES))


# --------------------------------------------------------------------------- checks

def check_spacing(value, name="spacing"):
    try:
        h = float(value)
    except (TypeError, ValueError):
        raise InputError("%s must be a number of millimetres, got %r" % (name, value)) from None
    if not np.isfinite(h) or h <= 0:
        raise InputError("%s must be a positive length, got %r: give the node spacing in mm, "
                         "for example Uniform(spacing=5.0)" % (name, value))
    return h


def check_length(value, name, allow_zero=True):
    try:
        v = float(value)
    except (TypeError, ValueError):
        raise InputError("%s must be a length in mm, got %r" % (name, value)) from None
    if not np.isfinite(v) or v < 0 or (v == 0 and not allow_zero):
        raise InputError("%s must be a %s length in mm, got %r"
                         % (name, "non-negative" if allow_zero else "positive", value))
    return v


def check_grading(law):
    if law not in GRADING_LAWS:
        raise InputError("unknown grading law %r: choose one of %s"
                         % (law, ", ".join(GRADING_LAWS)))
    return law


def _vec3(v, name):
    try:
        a = np.asarray([float(x) for x in v], dtype=np.float64)
    except (TypeError, ValueError):
        a = np.zeros(0)
    if a.shape != (3,) or not np.all(np.isfinite(a)):
        raise InputError("%s must be three finite numbers (x, y, z), got %r" % (name, v))
    return a


def _unit(v, name):
    a = _vec3(v, name)
    n = np.linalg.norm(a)
    if n == 0:
        raise InputError("%s must be a non-zero direction, got %r" % (name, v))
    return a / n


def _points(P):
    return np.ascontiguousarray(P, dtype=np.float64).reshape(-1, 3)


def _norm_rows(V):
    return np.sqrt(np.einsum("ij,ij->i", V, V))


def _axial_radial(P, c, n):
    """Axial coordinate z and distance from the axis r of the points P, for the axis through
    c along the unit vector n (two new arrays, computed in place)."""
    x, y, w = _offsets(P, c)
    z = x * n[0]
    z += y * n[1]
    z += w * n[2]
    x *= x
    y *= y
    w *= w
    x += y
    x += w
    x -= z * z                                         # squared distance from the axis
    np.maximum(x, 0.0, out=x)
    return z, np.sqrt(x, out=x)


def _axis_bbox(c, n, R, hl):
    """Box round a ring of radius R about axis n through c, swept +-hl along n."""
    ext = R * np.sqrt(np.maximum(1.0 - n ** 2, 0.0)) + hl * np.abs(n)
    return c - ext, c + ext


def _offsets(P, c):
    """x, y, z of P - c as three contiguous arrays (column arithmetic is several times
    faster than row arithmetic on (N, 3) arrays)."""
    T = np.array(P.T, dtype=np.float64, order="C", copy=True)   # never a view of P
    T[0] -= c[0]
    T[1] -= c[1]
    T[2] -= c[2]
    return T[0], T[1], T[2]


def _segments_distance(P, A, U, L2):
    """Distance from each point to the nearest of the segments A + t U, t in [0, 1]."""
    n = len(P)
    out = np.full(n, np.inf)
    m = len(A)
    step = max(1, 2_000_000 // max(m, 1))
    for s in range(0, n, step):
        Q = P[s:s + step]
        D = Q[:, None, :] - A[None, :, :]                    # (q, m, 3)
        t = np.clip(np.einsum("qmk,mk->qm", D, U) / L2, 0.0, 1.0)
        D -= t[:, :, None] * U[None, :, :]
        out[s:s + step] = np.sqrt(np.einsum("qmk,qmk->qm", D, D).min(axis=1))
    return out


def _basis(n):
    """Two unit vectors that make (e1, e2, n) a right-handed orthonormal frame."""
    a = np.array([1.0, 0.0, 0.0]) if abs(n[0]) < 0.9 else np.array([0.0, 1.0, 0.0])
    e1 = np.cross(n, a)
    e1 /= np.linalg.norm(e1)
    return e1, np.cross(n, e1)


# --------------------------------------------------------------------------- anchors

class Anchor:
    """Numeric geometry a pattern is measured from.  ``distance(P)`` is 0 on (or inside) the
    anchor and 1-Lipschitz; ``bbox()`` bounds the set where it is 0."""

    kind = None

    def distance(self, P):
        raise NotImplementedError

    def bbox(self):
        raise NotImplementedError

    def to_dict(self):
        raise NotImplementedError


class Point(Anchor):
    kind = "point"

    def __init__(self, centre):
        self.c = _vec3(centre, "point")

    def distance(self, P):
        x, y, z = _offsets(P, self.c)
        x *= x
        y *= y
        z *= z
        x += y
        x += z
        return np.sqrt(x, out=x)

    def bbox(self):
        return self.c.copy(), self.c.copy()

    def to_dict(self):
        return {"kind": "point", "centre": self.c.tolist()}


class Segment(Anchor):
    kind = "segment"

    def __init__(self, a, b):
        self.a = _vec3(a, "segment start")
        self.b = _vec3(b, "segment end")
        self.u = self.b - self.a
        self.L2 = float(self.u @ self.u)
        if self.L2 == 0:
            raise GeometryError("the segment has zero length: give two different end points, "
                                "or use a point anchor")

    def distance(self, P):
        x, y, z = _offsets(P, self.a)
        u = self.u
        t = x * (u[0] / self.L2)
        t += y * (u[1] / self.L2)
        t += z * (u[2] / self.L2)
        np.clip(t, 0.0, 1.0, out=t)
        x -= t * u[0]
        y -= t * u[1]
        z -= t * u[2]
        x *= x
        y *= y
        z *= z
        x += y
        x += z
        return np.sqrt(x, out=x)

    def bbox(self):
        return np.minimum(self.a, self.b), np.maximum(self.a, self.b)

    def length(self):
        return math.sqrt(self.L2)

    def to_dict(self):
        return {"kind": "segment", "a": self.a.tolist(), "b": self.b.tolist()}


class Polyline(Anchor):
    """A chain of segments (an edge discretised by arc length), optionally closed."""

    kind = "polyline"

    def __init__(self, points, closed=False):
        V = np.asarray(points, dtype=np.float64)
        if V.ndim != 2 or V.shape[1] != 3 or len(V) < 2 or not np.all(np.isfinite(V)):
            raise InputError("a polyline needs an (N, 3) array of N >= 2 finite points")
        if closed and np.any(V[0] != V[-1]):
            V = np.vstack([V, V[:1]])
        keep = np.ones(len(V), bool)
        keep[1:] = np.any(V[1:] != V[:-1], axis=1)
        V = V[keep]
        if len(V) < 2:
            raise GeometryError("the polyline has zero length: its points all coincide")
        self.V = np.ascontiguousarray(V)
        self.closed = bool(closed)
        self.A = self.V[:-1]
        self.U = self.V[1:] - self.V[:-1]
        self.L2 = np.einsum("ij,ij->i", self.U, self.U)

    def distance(self, P, cap=None):
        """Distance to the chain.  With ``cap``, distances beyond it come back as +inf (a
        pattern has no use for them), and only the segments of chunks whose box grown by
        ``cap`` holds a point are measured, so the cost stays near that of a few segments."""
        P = np.ascontiguousarray(P, dtype=np.float64).reshape(-1, 3)
        if cap is None or not np.isfinite(cap) or len(self.A) <= 8:
            return _segments_distance(P, self.A, self.U, self.L2)
        if not hasattr(self, "_chunks"):
            G = 8
            self._chunks = []
            for s in range(0, len(self.A), G):
                A, U = self.A[s:s + G], self.U[s:s + G]
                lo = np.minimum(A, A + U).min(axis=0)
                hi = np.maximum(A, A + U).max(axis=0)
                self._chunks.append((lo, hi, A, U, self.L2[s:s + G]))
        out = np.full(len(P), np.inf)
        x = P[:, 0]
        for lo, hi, A, U, L2 in self._chunks:
            lo_c, hi_c = lo - cap, hi + cap
            m = (x >= lo_c[0]) & (x <= hi_c[0])
            idx = np.flatnonzero(m)
            if idx.size == 0:
                continue
            Q = P[idx]
            m = ((Q[:, 1] >= lo_c[1]) & (Q[:, 1] <= hi_c[1]) & (Q[:, 2] >= lo_c[2])
                 & (Q[:, 2] <= hi_c[2]))
            if not m.any():
                continue
            idx = idx[m]
            d = _segments_distance(Q[m], A, U, L2)
            out[idx] = np.minimum(out[idx], d)
        out[out > cap] = np.inf
        return out

    def bbox(self):
        return self.V.min(axis=0), self.V.max(axis=0)

    def length(self):
        return float(np.sqrt(self.L2).sum())

    def resample(self, step):
        """Points along the chain every ``step`` (about), both ends included, with tangents."""
        seg = np.sqrt(self.L2)
        s = np.concatenate([[0.0], np.cumsum(seg)])
        n = max(1, int(round(s[-1] / step)))
        if self.closed:
            q = np.linspace(0.0, s[-1], n, endpoint=False)
        else:
            q = np.linspace(0.0, s[-1], n + 1)
        i = np.clip(np.searchsorted(s, q, side="right") - 1, 0, len(seg) - 1)
        f = (q - s[i]) / seg[i]
        X = self.V[i] + f[:, None] * self.U[i]
        T = self.U[i] / seg[i][:, None]
        return X, T

    def to_dict(self):
        V = self.V[:-1] if self.closed else self.V
        return {"kind": "polyline", "points": V.tolist(), "closed": self.closed}


class Circle(Anchor):
    """A circle (centre, unit axis, radius); with ``half_length > 0`` the tube of that radius
    from ``centre - half_length*axis`` to ``centre + half_length*axis`` (the wall of a hole)."""

    kind = "circle"

    def __init__(self, centre, axis, radius, half_length=0.0):
        self.c = _vec3(centre, "circle centre")
        self.n = _unit(axis, "circle axis")
        self.R = check_length(radius, "circle radius", allow_zero=False)
        self.hl = check_length(half_length, "half_length")
        self.e1, self.e2 = _basis(self.n)

    def distance(self, P):
        z, dr = _axial_radial(P, self.c, self.n)
        dr -= self.R
        dr *= dr
        if self.hl > 0:
            np.abs(z, out=z)
            z -= self.hl
            np.maximum(z, 0.0, out=z)
        z *= z
        dr += z
        return np.sqrt(dr, out=dr)

    def bbox(self):
        return _axis_bbox(self.c, self.n, self.R, self.hl)

    def to_dict(self):
        return {"kind": "circle", "centre": self.c.tolist(), "axis": self.n.tolist(),
                "radius": self.R, "half_length": self.hl}


class Box(Anchor):
    """An axis-aligned box; distance 0 inside."""

    kind = "box"

    def __init__(self, lo, hi):
        self.lo = _vec3(lo, "box lower corner")
        self.hi = _vec3(hi, "box upper corner")
        if np.any(self.hi < self.lo):
            raise GeometryError("box upper corner %s is below its lower corner %s: give "
                                "(xmin, ymin, zmin) then (xmax, ymax, zmax)"
                                % (self.hi.tolist(), self.lo.tolist()))

    def distance(self, P):
        c = 0.5 * (self.lo + self.hi)
        half = 0.5 * (self.hi - self.lo)
        out = None
        for k, a in enumerate(_offsets(P, c)):
            np.abs(a, out=a)
            a -= half[k]
            np.maximum(a, 0.0, out=a)
            a *= a
            if out is None:
                out = a
            else:
                out += a
        return np.sqrt(out, out=out)

    def bbox(self):
        return self.lo.copy(), self.hi.copy()

    def to_dict(self):
        return {"kind": "box", "lo": self.lo.tolist(), "hi": self.hi.tolist()}


class Sphere(Anchor):
    """A ball; distance 0 inside."""

    kind = "sphere"

    def __init__(self, centre, radius):
        self.c = _vec3(centre, "sphere centre")
        self.R = check_length(radius, "sphere radius", allow_zero=False)

    def distance(self, P):
        x, y, z = _offsets(P, self.c)
        x *= x
        y *= y
        z *= z
        x += y
        x += z
        np.sqrt(x, out=x)
        x -= self.R
        return np.maximum(x, 0.0, out=x)

    def bbox(self):
        return self.c - self.R, self.c + self.R

    def to_dict(self):
        return {"kind": "sphere", "centre": self.c.tolist(), "radius": self.R}


class Cylinder(Anchor):
    """A solid cylinder about ``axis`` through ``centre`` (its mid point), ``radius``,
    ``half_length``; distance 0 inside."""

    kind = "cylinder"

    def __init__(self, centre, axis, radius, half_length):
        self.c = _vec3(centre, "cylinder centre")
        self.n = _unit(axis, "cylinder axis")
        self.R = check_length(radius, "cylinder radius", allow_zero=False)
        self.hl = check_length(half_length, "cylinder half_length", allow_zero=False)

    def distance(self, P):
        z, dr = _axial_radial(P, self.c, self.n)
        dr -= self.R
        np.maximum(dr, 0.0, out=dr)
        dr *= dr
        np.abs(z, out=z)
        z -= self.hl
        np.maximum(z, 0.0, out=z)
        z *= z
        dr += z
        return np.sqrt(dr, out=dr)

    def bbox(self):
        return _axis_bbox(self.c, self.n, self.R, self.hl)

    def to_dict(self):
        return {"kind": "cylinder", "centre": self.c.tolist(), "axis": self.n.tolist(),
                "radius": self.R, "half_length": self.hl}


class SampledFace(Anchor):
    """A face given by samples: points with unit normals and the radius of the disc each one
    stands for (from its area).  The distance to the face is the distance to the nearest of the
    discs among the 8 nearest samples, exact for a plane and within the sample size for a
    curved face.  ``from_triangulation(V, T)`` samples a triangulation at its triangle
    centroids, each disc covering its triangle (refine big triangles first, as
    ``cad.anchors.face_anchor`` does, so that the discs stay small)."""

    kind = "sampled_face"

    def __init__(self, points, normals, radii=None, areas=None):
        X = np.ascontiguousarray(points, dtype=np.float64).reshape(-1, 3)
        N = np.ascontiguousarray(normals, dtype=np.float64).reshape(-1, 3)
        if len(X) == 0 or len(N) != len(X):
            raise InputError("a sampled face needs N points and N normals, N >= 1")
        if not (np.all(np.isfinite(X)) and np.all(np.isfinite(N))):
            raise InputError("a sampled face has non-finite points or normals")
        nn = _norm_rows(N)
        nn[nn == 0] = 1.0
        self.X = X
        self.N = N / nn[:, None]
        if radii is None:
            if areas is None:
                radii = np.zeros(len(X))
            else:
                radii = np.sqrt(np.maximum(np.asarray(areas, dtype=np.float64), 0) / math.pi)
        self.r = np.ascontiguousarray(radii, dtype=np.float64).reshape(-1)
        if len(self.r) != len(X):
            raise InputError("a sampled face needs one radius (or area) per sample point")
        self._tree = None

    @classmethod
    def from_triangulation(cls, vertices, triangles):
        V = np.asarray(vertices, dtype=np.float64).reshape(-1, 3)
        T = np.asarray(triangles, dtype=np.int64).reshape(-1, 3)
        if len(T) == 0 or T.min() < 0 or T.max() >= len(V):
            raise InputError("a face triangulation needs (M, 3) vertex indices into vertices")
        A, B, C = V[T[:, 0]], V[T[:, 1]], V[T[:, 2]]
        cr = np.cross(B - A, C - A)
        area = 0.5 * _norm_rows(cr)
        ok = area > 0
        cen = (A + B + C)[ok] / 3.0
        nrm = cr[ok]
        # radius of each triangle about its centroid: the discs cover the triangle (and reach
        # past the face rim by at most one triangle size)
        rad = np.maximum.reduce([_norm_rows(A[ok] - cen), _norm_rows(B[ok] - cen),
                                 _norm_rows(C[ok] - cen)])
        return cls(cen, nrm, radii=rad)

    def _query(self, P, k, bound=np.inf):
        """Indices (n, k) of the k nearest samples; len(X) where none lies within ``bound``."""
        k = min(k, len(self.X))
        try:
            from scipy.spatial import cKDTree
        except ImportError:                                   # pragma: no cover
            cKDTree = None
        if cKDTree is not None:
            if self._tree is None:
                self._tree = cKDTree(self.X)
            _, idx = self._tree.query(P, k=k, distance_upper_bound=bound)
            return idx.reshape(len(P), k)
        idx = np.empty((len(P), k), np.int64)
        step = max(1, 4_000_000 // len(self.X))
        for s in range(0, len(P), step):
            D = ((P[s:s + step, None, :] - self.X[None]) ** 2).sum(-1)
            part = np.argpartition(D, k - 1, axis=1)[:, :k]
            far = np.take_along_axis(D, part, axis=1) > bound * bound
            part[far] = len(self.X)
            idx[s:s + step] = part
        return idx

    def distance(self, P, cap=None):
        """Distance to the nearest disc among the 8 nearest samples; with ``cap``, +inf for
        points farther than that from every sample (the k-d tree then prunes early)."""
        P = np.ascontiguousarray(P, dtype=np.float64).reshape(-1, 3)
        if len(P) == 0:
            return np.zeros(0)
        bound = np.inf if cap is None else float(cap) + float(self.r.max())
        idx = self._query(P, 8, bound)
        valid = idx < len(self.X)
        idx = np.where(valid, idx, 0)
        D = P[:, None, :] - self.X[idx]                              # (n, k, 3)
        dn = np.einsum("nkc,nkc->nk", D, self.N[idx])
        lat = np.sqrt(np.maximum(np.einsum("nkc,nkc->nk", D, D) - dn * dn, 0.0))
        lat = np.maximum(lat - self.r[idx], 0.0)
        d = np.sqrt(lat * lat + dn * dn)
        d[~valid] = np.inf
        return d.min(axis=1)

    def bbox(self):
        return (self.X - self.r[:, None]).min(axis=0), (self.X + self.r[:, None]).max(axis=0)

    def to_dict(self):
        return {"kind": "sampled_face", "points": self.X.tolist(), "normals": self.N.tolist(),
                "radii": self.r.tolist()}


ANCHOR_KINDS = {c.kind: c for c in (Point, Segment, Polyline, Circle, Box, Sphere, Cylinder,
                                    SampledFace)}


def anchor_from_dict(d):
    """Rebuild a numeric anchor from ``Anchor.to_dict()``."""
    if isinstance(d, Anchor):
        return d
    if not isinstance(d, dict) or d.get("kind") not in ANCHOR_KINDS:
        raise InputError("not an anchor description: %r; expected a dict with 'kind' one of %s"
                         % (d, ", ".join(ANCHOR_KINDS)))
    k = d["kind"]
    try:
        if k == "point":
            return Point(d["centre"])
        if k == "segment":
            return Segment(d["a"], d["b"])
        if k == "polyline":
            return Polyline(d["points"], d.get("closed", False))
        if k == "circle":
            return Circle(d["centre"], d["axis"], d["radius"], d.get("half_length", 0.0))
        if k == "box":
            return Box(d["lo"], d["hi"])
        if k == "sphere":
            return Sphere(d["centre"], d["radius"])
        if k == "cylinder":
            return Cylinder(d["centre"], d["axis"], d["radius"], d["half_length"])
        return SampledFace(d["points"], d["normals"], radii=d.get("radii"),
                           areas=d.get("areas"))
    except KeyError as e:
        raise InputError("%s anchor description lacks %s" % (k, e)) from None


# --------------------------------------------------------------------------- laws

def grading_spacing(law, hc, ho, t):
    """Spacing at normalised distance ``t`` in [0, 1] from the core (hc) to the extent (ho)."""
    if law == "geometric":
        return hc * (ho / hc) ** t
    if law == "linear":
        return hc + (ho - hc) * t
    if law == "quadratic":
        return hc + (ho - hc) * (t * t)
    if law == "smooth":
        return hc + (ho - hc) * (t * t * (3.0 - 2.0 * t))
    raise InputError("unknown grading law %r: choose one of %s" % (law, ", ".join(GRADING_LAWS)))


# --------------------------------------------------------------------------- patterns

class UniformCore:
    """The base pattern: membership 0 everywhere (any local pattern wins where it reaches),
    constant spacing."""

    kind = "uniform"
    is_global = True
    has_layout = False

    def __init__(self, spacing):
        self.h = check_spacing(spacing)

    def membership(self, P):
        return np.zeros(len(_points(P)))

    def spacing(self, P):
        return np.full(len(_points(P)), self.h)

    def min_spacing(self):
        return self.h

    def max_spacing(self):
        return self.h

    def layout(self, scale=1.0):
        return None

    def resolved(self, base):
        return self


class GradedCore:
    """A local numeric pattern: an anchor, a core spacing graded to an outer spacing between the
    core radius and the extent (see the module docstring for h(x) and mu(x)).

    ``outer_spacing=None`` means "the base spacing of the field", filled in by
    :meth:`resolved` when the :class:`~.density.SpacingField` is built.
    """

    is_global = False
    has_layout = False

    def __init__(self, anchor, spacing, extent, core=0.0, grading="geometric",
                 outer_spacing=None, kind="local"):
        if not isinstance(anchor, Anchor):
            anchor = anchor_from_dict(anchor)
        self.anchor = anchor
        self.kind = kind
        self.hc = check_spacing(spacing)
        self.r0 = check_length(core, "core radius")
        self.r1 = check_length(extent, "extent")
        if self.r1 < self.r0:
            raise InputError("extent %g is smaller than the core radius %g: the extent is the "
                             "distance from the anchor where the pattern ends, so give "
                             "extent >= core" % (self.r1, self.r0))
        if self.r1 == 0 and not isinstance(anchor, (Box, Sphere, Cylinder)):
            raise InputError("extent must be positive for a %s pattern: it is the distance from "
                             "the anchor over which the spacing grades out" % kind)
        self.law = check_grading(grading)
        self.ho = None if outer_spacing is None else check_spacing(outer_spacing,
                                                                   "outer_spacing")
        lo, hi = anchor.bbox()
        self.lo, self.hi = lo - self.r1, hi + self.r1

    # ---- set-up
    def resolved(self, base):
        """This pattern with its outer spacing fixed (``base`` when it was left open)."""
        if self.ho is not None:
            return self
        if base is None:
            raise InputError("the %s pattern has no outer spacing: add a Uniform(spacing=...) "
                             "base pattern or give outer_spacing=..." % self.kind)
        c = object.__new__(type(self))
        c.__dict__.update(self.__dict__)
        c.ho = check_spacing(base, "outer spacing")
        return c

    def _need_ho(self):
        if self.ho is None:
            raise InputError("the %s pattern has no outer spacing yet: combine it with a Uniform "
                             "pattern in a SpacingField, or give outer_spacing=..." % self.kind)
        return self.ho

    # ---- the law as a function of the anchor distance
    def law_of_distance(self, d):
        """(mu, h) at anchor distances ``d``; mu = 0 (and h = ho) from the extent on."""
        ho = self._need_ho()
        hc = self.hc
        d = np.asarray(d, dtype=np.float64)
        if self.r1 == self.r0:
            inside = d <= self.r0
            return inside.astype(np.float64), np.where(inside, hc, ho)
        t = (d - self.r0) * (1.0 / (self.r1 - self.r0))
        np.clip(t, 0.0, 1.0, out=t)
        if hc == ho:
            return 1.0 - t, np.full(t.shape, hc)
        a = hc / ho
        if self.law == "geometric":
            q = np.exp(t * math.log(a))               # hc / h
            q[t == 1.0] = a                           # exactly ho (and mu = 0) at the extent
            h = hc / q
        else:
            h = grading_spacing(self.law, hc, ho, t)
            q = hc / h
        q -= a
        q *= 1.0 / (1.0 - a)
        np.clip(q, 0.0, 1.0, out=q)
        return q, h

    def in_force(self, d):
        """Where the pattern takes part in the superposition (mu > 0)."""
        return d <= self.r0 if self.r1 == self.r0 else d < self.r1

    def distance(self, P, cap=None):
        """Anchor distance; with ``cap`` (default: the extent) a chain anchor may answer +inf
        beyond it."""
        cap = self.r1 if cap is None else cap
        if isinstance(self.anchor, (Polyline, SampledFace)):
            return self.anchor.distance(_points(P), cap)
        return self.anchor.distance(_points(P))

    def membership(self, P):
        return self.law_of_distance(self.distance(P))[0]

    def spacing(self, P):
        return self.law_of_distance(self.distance(P))[1]

    def min_spacing(self):
        return min(self.hc, self._need_ho())

    def max_spacing(self):
        return max(self.hc, self._need_ho())

    def layout(self, scale=1.0):
        """Explicit layout nodes, (K, 3), or None when the pattern has none."""
        return None

    # ---- for the layouts: march outward so that each step is the local spacing
    def _radial_stations(self, scale, start=None, stop=None):
        """Anchor distances d_0 < d_1 < ... with d_{k+1} - d_k = h(midpoint) * scale."""
        d = self.hc * scale if start is None else start
        stop = self.r1 if stop is None else stop
        out = []
        while d < stop - 1e-9 * max(stop, 1.0):
            out.append(d)
            _layout_guard(len(out), self.kind)
            h0 = self.law_of_distance(np.array([d]))[1][0] * scale
            h1 = self.law_of_distance(np.array([d + 0.5 * h0]))[1][0] * scale
            d += h1
        return np.array(out)

    def describe(self):
        return {"anchor": self.anchor.to_dict(), "spacing": self.hc, "extent": self.r1,
                "core": self.r0, "grading": self.law, "outer_spacing": self.ho}


def _ring(centre, e1, e2, radius, count, phase):
    a = (np.arange(count) + phase) * (2.0 * math.pi / count)
    return (centre + radius * np.cos(a)[:, None] * e1 + radius * np.sin(a)[:, None] * e2)


class HoleCore(GradedCore):
    """A hole: anchor a :class:`Circle` (the rim; a tube when ``half_length > 0``).

    Layout: rings round the axis at rim distances d_k (d_0 = one core spacing off the rim, the
    rim itself being meshed with its edge or face), each step the local spacing, ring node
    count round(2 pi rho / h), alternate rings turned by half a step.  On a tube the rings are
    stacked along the axis at the ring's own spacing."""

    def __init__(self, anchor, spacing, extent, core=0.0, grading="geometric",
                 outer_spacing=None, rings=True):
        if not isinstance(anchor, Anchor):
            anchor = anchor_from_dict(anchor)
        if not isinstance(anchor, Circle):
            raise GeometryError("a Hole is anchored on a circle (the rim edge or the cylindrical "
                                "face of the hole), got a %s anchor: use EdgeRefinement for a "
                                "straight or free-form edge" % anchor.kind)
        super().__init__(anchor, spacing, extent, core, grading, outer_spacing, kind="hole")
        self.rings = bool(rings)
        self.has_layout = self.rings

    def layout(self, scale=1.0):
        if not self.rings:
            return None
        A = self.anchor
        out = []
        plan = []
        total = 0
        for k, d in enumerate(self._radial_stations(scale)):
            h = self.law_of_distance(np.array([d]))[1][0] * scale
            rho = A.R + d
            m = max(3, int(round(2.0 * math.pi * rho / h)))
            if A.hl > 0:
                nz = max(1, int(round(2.0 * A.hl / h)))
                zs = np.linspace(-A.hl, A.hl, nz + 1)
            else:
                zs = np.zeros(1)
            total += m * len(zs)
            _layout_guard(total, self.kind)
            plan.append((k, rho, m, zs))
        for k, rho, m, zs in plan:
            for j, z in enumerate(zs):
                out.append(_ring(A.c + z * A.n, A.e1, A.e2, rho, m, 0.5 * ((k + j) % 2)))
        return np.vstack(out) if out else np.zeros((0, 3))


class CrackTipCore(GradedCore):
    """A crack tip: anchor a :class:`Point` (the tip) or a :class:`Polyline` /
    :class:`Segment` (the crack front).

    Layout, the rosette: the tip node, then rings at distances d_k (d_0 such that the spokes
    of the first ring are one local spacing apart, each further step the local spacing) with
    max(spokes, round(2 pi d / h)) nodes; spokes keep their angle from ring to ring while the
    count stays at ``spokes``.  Round a point the rings lie
    in the plane normal to ``normal`` (when given), otherwise they become spherical shells;
    round a front they lie in the planes normal to the front, at stations along it spaced by
    the ring's own spacing."""

    def __init__(self, anchor, spacing, extent, core=0.0, grading="geometric",
                 outer_spacing=None, rosette=True, spokes=8, normal=None):
        if not isinstance(anchor, Anchor):
            anchor = anchor_from_dict(anchor)
        if not isinstance(anchor, (Point, Segment, Polyline)):
            raise GeometryError("a CrackTip is anchored on the tip (a vertex or point) or the "
                                "crack front (an edge or polyline), got a %s anchor"
                                % anchor.kind)
        super().__init__(anchor, spacing, extent, core, grading, outer_spacing,
                         kind="crack_tip")
        self.rosette = bool(rosette)
        self.has_layout = self.rosette
        self.spokes = int(spokes)
        if self.spokes < 3:
            raise InputError("a rosette needs at least 3 spokes, got %r" % spokes)
        self.normal = None if normal is None else _unit(normal, "crack-tip plane normal")

    def _count(self, d, h):
        return max(self.spokes, int(round(2.0 * math.pi * d / h)))

    def first_ring(self, scale=1.0):
        """Radius of the first ring: its ``spokes`` nodes are one local spacing apart,
        d0 = h(d0) / (2 sin(pi / spokes)) (a few fixed-point steps)."""
        k = 1.0 / (2.0 * math.sin(math.pi / self.spokes))
        d = max(1.0, k) * self.hc * scale
        for _ in range(20):
            d = max(self.hc * scale, k * self.law_of_distance(np.array([d]))[1][0] * scale)
        return d

    def layout(self, scale=1.0):
        if not self.rosette:
            return None
        A = self.anchor
        stations = self._radial_stations(scale, start=self.first_ring(scale))
        hs = self.law_of_distance(stations)[1] * scale if len(stations) else stations
        if isinstance(A, Point):
            out = [A.c[None, :]]
            _layout_guard(sum(max(self.spokes, 4.0 * math.pi * d * d / (0.866 * h * h))
                              for d, h in zip(stations, hs)), self.kind)
            if self.normal is not None:
                e1, e2 = _basis(self.normal)
                for k, (d, h) in enumerate(zip(stations, hs)):
                    m = self._count(d, h)
                    ph = 0.0 if m == self.spokes else 0.5 * (k % 2)
                    out.append(_ring(A.c, e1, e2, d, m, ph))
            else:
                for d, h in zip(stations, hs):
                    m = max(self.spokes, int(round(4.0 * math.pi * d * d / (0.866 * h * h))))
                    out.append(A.c + d * _fibonacci_sphere(m))
            return np.vstack(out)
        line = A if isinstance(A, Polyline) else Polyline([A.a, A.b])
        X0, _ = line.resample(self.hc * scale)
        out = [X0]
        L = line.length()
        _layout_guard(sum(self._count(d, h) * (L / h + 1) for d, h in zip(stations, hs)),
                      self.kind)
        for k, (d, h) in enumerate(zip(stations, hs)):
            X, T = line.resample(h)
            m = self._count(d, h)
            ph = 0.0 if m == self.spokes else 0.5 * (k % 2)
            for x, t in zip(X, T):
                e1, e2 = _basis(t)
                out.append(_ring(x, e1, e2, d, m, ph))
        return np.vstack(out)


def _fibonacci_sphere(m):
    i = np.arange(m) + 0.5
    z = 1.0 - 2.0 * i / m
    r = np.sqrt(np.maximum(1.0 - z * z, 0.0))
    a = i * (math.pi * (3.0 - math.sqrt(5.0)))
    return np.column_stack([r * np.cos(a), r * np.sin(a), z])


CORE_CLASSES = {"hole": HoleCore, "crack_tip": CrackTipCore}
