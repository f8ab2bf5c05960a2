# SPDX-License-Identifier: LGPL-2.1-or-later
r"""Bulk evaluation of the geometry of faces and edges: surfaces, 3-D curves, p-curves.

The geometry of a face or an edge is read from FreeCAD once (a few attribute reads and
derivative calls per entity); afterwards points, derivatives, normals, curvatures and
orthogonal projections are computed for whole numpy arrays of parameters by the kernels
of ``core.geomkernels``, with no Python work per point:

    se = SurfaceEval.of_face(face)
    P, Su, Sv = se.derivatives(UV)          # UV (n, 2) -> three (n, 3) arrays
    UV2 = se.parameters(P)                  # inverse: (u, v) of the nearest surface points
    ce = CurveEval.of_edge(edge)            # edge.valueAt(t) in bulk
    pc = CurveEval.of_pcurve(face, edge)    # face.curveOnSurface(edge) in bulk

What FreeCAD gives is what is evaluated: ``face.Surface`` and ``edge.Curve`` (FreeCAD 0.20
and 1.x) are read through BRepAdaptor, so they already carry the face's or edge's location
(Placement); the parametrisation is the one ``face.valueAt`` / ``edge.valueAt`` use.  Each
reader checks its result against FreeCAD at three parameters when it is built (a few
microseconds); when they disagree, or the type is one no kernel covers, the evaluator falls
back to calling FreeCAD point by point (correct, slow, ``exact`` is False).

Frames of the elementary surfaces are taken from derivatives at (0, 0) (Su = r Y, Suu = -r X
on a cylinder, and so on), not rebuilt from the axis, because the gp_Ax3 of a surface may be
left-handed (Y = -Z x X) and FreeCAD does not expose its X and Y directions.

A periodic B-spline is unperiodised on a copy (``setNotPeriodic`` keeps the poles and the
parameters) and evaluated with its parameters reduced to one period.  Seam edges have two
p-curves, one for each orientation of the edge in the face: ``CurveEval.of_pcurves(face,
edge)`` returns both, for ``edge`` as given and for ``edge.reversed()``.
"""
import math

import numpy as np

from ..core import geomkernels as gk

CHECK_TOL = 1e-9         # build-time check: |ours - FreeCAD| <= CHECK_TOL * (size + |P|)


def _v(vec):
    return np.array([vec.x, vec.y, vec.z], dtype=np.float64)


def _v2(vec):
    return np.array([vec.x, vec.y], dtype=np.float64)


def _vlist(vectors):
    return np.array([[p.x, p.y, p.z] for p in vectors], dtype=np.float64).reshape(-1, 3)


def _as_uv(UV):
    UV = np.asarray(UV, dtype=np.float64)
    if UV.ndim != 2 or UV.shape[1] != 2:
        UV = UV.reshape(-1, 2)
    return UV


def _as_t(t):
    return np.atleast_1d(np.asarray(t, dtype=np.float64)).ravel()


# ====================================================================== readers: curves
def _bspline_curve(c, dim):
    """Kernel of a Part.BSplineCurve / BSplineCurve2d / BezierCurve(2d)."""
    name = type(c).__name__
    conv = _v if dim == 3 else _v2
    if name.startswith("Bezier"):
        p = c.Degree
        U = np.array([0.0] * (p + 1) + [1.0] * (p + 1))
        poles = np.array([conv(q) for q in c.getPoles()])
        w = np.array(c.getWeights(), dtype=np.float64) if c.isRational() else None
        return gk.BSplineCurve(U, poles, p, w)
    period = None
    if c.isPeriodic():
        first, length = c.FirstParameter, c.LastParameter - c.FirstParameter
        c = c.copy()
        c.setNotPeriodic()
        period = (first, length)
    p = c.Degree
    U = gk.flat_knots(c.getKnots(), c.getMultiplicities())
    poles = np.array([conv(q) for q in c.getPoles()])
    w = np.array(c.getWeights(), dtype=np.float64) if c.isRational() else None
    return gk.BSplineCurve(U, poles, p, w, period)


def curve_kernel(c):
    """Kernel of a 3-D Part curve (Geom), or None when no kernel covers its type."""
    name = type(c).__name__
    if name == "Line":
        return gk.Line(_v(c.Location), _v(c.Direction))
    if name == "LineSegment":
        return gk.Line(_v(c.value(0.0)), _v(c.getD1(0.0)[1]))
    if name in ("Circle", "ArcOfCircle"):
        return gk.Circle(_v(c.Center), _v(c.XAxis), _v(c.YAxis), c.Radius)
    if name in ("Ellipse", "ArcOfEllipse"):
        return gk.Ellipse(_v(c.Center), _v(c.XAxis), _v(c.YAxis), c.MajorRadius, c.MinorRadius)
    if name in ("Hyperbola", "ArcOfHyperbola"):
        return gk.Hyperbola(_v(c.Center), _v(c.XAxis), _v(c.YAxis), c.MajorRadius, c.MinorRadius)
    if name in ("Parabola", "ArcOfParabola"):
        return gk.Parabola(_v(c.Center), _v(c.XAxis), _v(c.YAxis), c.Focal)
    if name in ("BSplineCurve", "BezierCurve"):
        return _bspline_curve(c, 3)
    if name == "OffsetCurve":
        basis = curve_kernel(c.BasisCurve)
        if basis is None:
            return None
        return gk.OffsetCurve(basis, c.OffsetValue, _v(c.OffsetDirection))
    return None


def curve2d_kernel(c):
    """Kernel of a Part.Geom2d curve, or None when no kernel covers its type."""
    name = type(c).__name__
    if name == "Line2d":
        return gk.Line(_v2(c.Location), _v2(c.Direction))
    if name == "Line2dSegment":
        return gk.Line(_v2(c.value(0.0)), _v2(c.tangent(0.0)))
    if name in ("Circle2d", "ArcOfCircle2d"):
        return gk.Circle(_v2(c.Location), _v2(c.XAxis), _v2(c.YAxis), c.Radius)
    if name in ("Ellipse2d", "ArcOfEllipse2d"):
        return gk.Ellipse(_v2(c.Location), _v2(c.XAxis), _v2(c.YAxis), c.MajorRadius, c.MinorRadius)
    if name in ("Hyperbola2d", "ArcOfHyperbola2d"):
        return gk.Hyperbola(_v2(c.Location), _v2(c.XAxis), _v2(c.YAxis), c.MajorRadius,
                            c.MinorRadius)
    if name in ("Parabola2d", "ArcOfParabola2d"):
        return gk.Parabola(_v2(c.Location), _v2(c.XAxis), _v2(c.YAxis), c.Focal)
    if name in ("BSplineCurve2d", "BezierCurve2d"):
        return _bspline_curve(c, 2)
    if name == "OffsetCurve2d":
        basis = curve2d_kernel(c.BasisCurve)
        if basis is None:
            return None
        return gk.OffsetCurve(basis, c.OffsetValue)
    return None


# ====================================================================== readers: surfaces
def _bspline_surface(s):
    name = type(s).__name__
    if name == "BezierSurface":
        p, q = s.UDegree, s.VDegree
        U = np.array([0.0] * (p + 1) + [1.0] * (p + 1))
        V = np.array([0.0] * (q + 1) + [1.0] * (q + 1))
        poles = np.array([[_v(x) for x in row] for row in s.getPoles()])
        rational = s.isURational() or s.isVRational()
        w = np.array(s.getWeights(), dtype=np.float64) if rational else None
        return gk.BSplineSurface(U, V, poles, p, q, w)
    b = s.bounds()
    uper = (b[0], b[1] - b[0]) if s.isUPeriodic() else None
    vper = (b[2], b[3] - b[2]) if s.isVPeriodic() else None
    if uper or vper:
        s = s.copy()
        if uper:
            s.setUNotPeriodic()
        if vper:
            s.setVNotPeriodic()
    return _bspline_from(s, uper, vper)


def _bspline_from(s, uper, vper):
    p, q = s.UDegree, s.VDegree
    U = gk.flat_knots(s.getUKnots(), s.getUMultiplicities())
    V = gk.flat_knots(s.getVKnots(), s.getVMultiplicities())
    poles = np.array([[_v(x) for x in row] for row in s.getPoles()])
    rational = s.isURational() or s.isVRational()
    w = np.array(s.getWeights(), dtype=np.float64) if rational else None
    return gk.BSplineSurface(U, V, poles, p, q, w, uper, vper)


def surface_kernel(s):
    """Kernel of a Part surface (Geom), or None when no kernel covers its type."""
    name = type(s).__name__
    if name == "Plane":
        return gk.Plane(_v(s.Position), _v(s.getDN(0.0, 0.0, 1, 0)), _v(s.getDN(0.0, 0.0, 0, 1)))
    if name == "Cylinder":
        r = s.Radius
        return gk.Cylinder(_v(s.Center), -_v(s.getDN(0.0, 0.0, 2, 0)) / r,
                           _v(s.getDN(0.0, 0.0, 1, 0)) / r, _v(s.getDN(0.0, 0.0, 0, 1)), r)
    if name == "Cone":
        r, a = s.Radius, s.SemiAngle
        v = 0.0 if r != 0.0 else 1.0
        rho = r + v * math.sin(a)
        return gk.Cone(_v(s.Center), -_v(s.getDN(0.0, v, 2, 0)) / rho,
                       _v(s.getDN(0.0, v, 1, 0)) / rho, _v(s.Axis), r, a)
    if name == "Sphere":
        r = s.Radius
        return gk.Sphere(_v(s.Center), -_v(s.getDN(0.0, 0.0, 2, 0)) / r,
                         _v(s.getDN(0.0, 0.0, 1, 0)) / r, _v(s.getDN(0.0, 0.0, 0, 1)) / r, r)
    if name == "Toroid":
        R, r = s.MajorRadius, s.MinorRadius
        return gk.Torus(_v(s.Center), -_v(s.getDN(0.0, 0.0, 2, 0)) / (R + r),
                        _v(s.getDN(0.0, 0.0, 1, 0)) / (R + r), _v(s.getDN(0.0, 0.0, 0, 1)) / r, R, r)
    if name in ("BSplineSurface", "BezierSurface"):
        return _bspline_surface(s)
    if name == "SurfaceOfExtrusion":
        c = curve_kernel(s.BasisCurve)
        return None if c is None else gk.Extrusion(c, _v(s.Direction))
    if name == "SurfaceOfRevolution":
        c = curve_kernel(s.BasisCurve)
        return None if c is None else gk.Revolution(c, _v(s.Location), _v(s.Direction))
    if name == "OffsetSurface":
        b = surface_kernel(s.BasisSurface)
        return None if b is None or b.max_order < 2 else gk.OffsetSurface(b, s.OffsetValue)
    if name == "RectangularTrimmedSurface":
        return surface_kernel(s.BasisSurface)
    return None


# ====================================================================== fallbacks
class _FaceCalls(gk.SurfaceKernel):
    """FreeCAD called point by point: a face of a type no kernel covers."""
    kind = "FreeCAD"

    def __init__(self, face, surface):
        self.face = face
        self.surface = surface
        if surface is not None:
            self.uperiod = (0.0, surface.UPeriod()) if surface.isUPeriodic() else None
            self.vperiod = (0.0, surface.VPeriod()) if surface.isVPeriodic() else None
            b = [float(x) for x in surface.bounds()]      # +-2e100 where unbounded
            lo_u, hi_u, lo_v, hi_v = [x if abs(x) < 1e99 else math.copysign(np.inf, x) for x in b]
            if self.uperiod:
                lo_u, hi_u = -np.inf, np.inf
            if self.vperiod:
                lo_v, hi_v = -np.inf, np.inf
            self.bounds = (lo_u, hi_u, lo_v, hi_v)

    def d(self, u, v, order):
        f = self.face
        uv = list(zip(np.asarray(u, dtype=float).tolist(), np.asarray(v, dtype=float).tolist()))
        out = [_vlist([f.valueAt(a, b) for a, b in uv])]
        if order >= 1:
            d1 = [f.derivative1At(a, b) for a, b in uv]
            out += [_vlist([x[0] for x in d1]), _vlist([x[1] for x in d1])]
        if order >= 2:
            s = self.surface
            out += [_vlist([s.getDN(a, b, 2, 0) for a, b in uv]),
                    _vlist([s.getDN(a, b, 1, 1) for a, b in uv]),
                    _vlist([s.getDN(a, b, 0, 2) for a, b in uv])]
        return out

    @property
    def max_order(self):
        return 2 if self.surface is not None else 1


class _CurveCalls(gk.CurveKernel):
    """FreeCAD called point by point: an edge or a p-curve no kernel covers.

    value(t) -> Vector / Vector2d; d1, d2 (optional) -> derivative vectors."""
    kind = "FreeCAD"

    def __init__(self, value, dim, d1=None, d2=None, period=None):
        self.value, self.d1, self.d2 = value, d1, d2
        self.dim = dim
        self.period = period
        self.conv = _v if dim == 3 else _v2
        self.h = 1e-7

    def _eval(self, fn, t):
        return np.array([self.conv(fn(x)) for x in t], dtype=np.float64).reshape(-1, self.dim)

    def d(self, t, order):
        t = np.asarray(t, dtype=float).tolist()
        out = [self._eval(self.value, t)]
        h = self.h * max(1.0, max((abs(x) for x in t), default=1.0))
        if order >= 1:
            if self.d1 is not None:
                out.append(self._eval(self.d1, t))
            else:
                out.append((self._eval(self.value, [x + h for x in t]) -
                            self._eval(self.value, [x - h for x in t])) / (2 * h))
        if order >= 2:
            if self.d2 is not None:
                out.append(self._eval(self.d2, t))
            else:
                out.append((self._eval(self.value, [x + h for x in t]) - 2 * out[0] +
                            self._eval(self.value, [x - h for x in t])) / (h * h))
        return out


class _SurfaceInverse(gk.CurveKernel):
    """A p-curve that FreeCAD does not store: the surface parameters of the edge's points.

    Periodic parameters follow the curve continuously (a circle on a whole cylinder runs
    from u = 0 to u = 2 pi): a table of 65 samples, unwrapped one after the other and
    shifted by whole periods to put its middle into the face's range, gives the branch
    near each parameter."""
    kind = "SurfaceInverse"
    dim = 2

    def __init__(self, surf, curve):
        self.surf, self.curve = surf, curve
        self.period = curve.kernel.period
        self.h = 1e-7
        t0, t1 = curve.range
        self.ts = np.linspace(t0, t1, 65)
        uv = surf.parameters(curve.points(self.ts))
        # at a pole or an apex one parameter is arbitrary: take it from the neighbours
        _, Su, Sv = surf.derivatives(uv)
        lu, lv = np.linalg.norm(Su, axis=1), np.linalg.norm(Sv, axis=1)
        for col, length in ((0, lu), (1, lv)):
            sing = length <= 1e-9 * max(float(length.max(initial=0)), 1e-300)
            if sing.any() and not sing.all():
                uv[sing, col] = np.interp(self.ts[sing], self.ts[~sing], uv[~sing, col])
        for j in range(1, len(uv)):
            uv[j] = surf.unwrap(uv[j:j + 1], uv[j - 1])[0]
        # the branch: the one that puts the curve's middle into the face's range (a start
        # on the seam itself could be taken at either end of the range)
        mid = uv.mean(axis=0, keepdims=True)
        self.table = uv + (surf.wrap(mid) - mid)

    def _uv(self, C, t):
        ref = np.column_stack([np.interp(t, self.ts, self.table[:, 0]),
                               np.interp(t, self.ts, self.table[:, 1])])
        return self.surf.unwrap(self.surf.parameters(C, guess=ref), ref)

    def _d1(self, t):
        C, C1 = self.curve.derivatives(t)
        UV = self._uv(C, t)
        _, Su, Sv = self.surf.derivatives(UV)
        a, b, c = gk._dot(Su, Su), gk._dot(Su, Sv), gk._dot(Sv, Sv)
        fu, fv = gk._dot(Su, C1), gk._dot(Sv, C1)
        det = a * c - b * b
        with np.errstate(invalid="ignore", divide="ignore"):
            du = (c * fu - b * fv) / det
            dv = (a * fv - b * fu) / det
        return UV, np.column_stack([du, dv])

    def d(self, t, order):
        t = np.asarray(t, dtype=np.float64)
        if order == 0:
            return [self._uv(self.curve.points(t), t)]
        UV, D1 = self._d1(t)
        out = [UV, D1]
        if order >= 2:
            h = self.h * max(1.0, float(np.max(np.abs(t), initial=0)))
            out.append((self._d1(t + h)[1] - self._d1(t - h)[1]) / (2 * h))
        return out


def _read(reader, geometry):
    """(kernel, None) or (None, why not).  A reader meets only FreeCAD's own attributes:
    an error here means an API that differs (another FreeCAD version), and the evaluator
    falls back to FreeCAD's calls rather than fail; a wrong value is caught by _agrees."""
    try:
        kernel = reader(geometry)
    except (AttributeError, TypeError, ValueError, RuntimeError) as exc:
        return None, "%s reading a %s: %s" % (type(exc).__name__, type(geometry).__name__, exc)
    if kernel is None:
        return None, "no kernel for a %s" % type(geometry).__name__
    return kernel, None


def _check_points(ours, ref, size):
    """Every row of ours within CHECK_TOL * (size + |ref|) of ref (plain floats: three
    points are quicker in Python than in numpy)."""
    for a, b in zip(ours.tolist(), ref):
        d = math.sqrt(sum((x - y) ** 2 for x, y in zip(a, b)))
        if not d <= CHECK_TOL * (size + math.sqrt(sum(y * y for y in b))):
            return False
    return True


# ====================================================================== surfaces
class SurfaceEval:
    """The surface of one face, evaluated in bulk on (n, 2) arrays of (u, v).

    kind      the surface type ("Plane", "BSplineSurface", ...; "FreeCAD" for the fallback)
    exact     True when numpy evaluates it, False when FreeCAD is called per point
    range     the face's ParameterRange (u0, u1, v0, v1)
    periodic_u, periodic_v, period_u, period_v   (periods None where not periodic)
    reversed  the face is reversed: normals() turn round
    size      the diagonal of the face's bounding box (the scale of tolerances)
    """

    def __init__(self, kernel, rng, reversed=False, size=1.0, kind=None, exact=True):
        self.kernel = kernel
        self.range = tuple(float(x) for x in rng)
        self.reversed = bool(reversed)
        self.size = float(size) if size > 0 else 1.0
        self.kind = kind or kernel.kind
        self.exact = bool(exact)
        self.period_u = kernel.uperiod[1] if kernel.uperiod else None
        self.period_v = kernel.vperiod[1] if kernel.vperiod else None
        self.periodic_u = self.period_u is not None
        self.periodic_v = self.period_v is not None
        self._seeds = None
        self.reason = None          # why an evaluator falls back (exact False)
        kb, (u0, u1, v0, v1) = kernel.bounds, self.range
        # Newton may reach the face's range where it overhangs the surface's bounds by the
        # tolerance of the boundary (the surface extends naturally there)
        self._nbounds = (min(kb[0], u0), max(kb[1], u1), min(kb[2], v0), max(kb[3], v1))

    # ------------------------------------------------------------------ construction
    @classmethod
    def of_face(cls, face, check=True, fallback=False):
        """The evaluator of face.valueAt(u, v) (numpy where a kernel covers the type).

        check: compare with FreeCAD at three parameters (falls back on disagreement);
        fallback: call FreeCAD point by point whatever the type (a reference).  Why an
        evaluator falls back is in its ``reason``."""
        rng = face.ParameterRange
        bb = face.BoundBox
        size = bb.DiagonalLength if bb.isValid() else 1.0
        rev = face.Orientation == "Reversed"
        try:
            surface = face.Surface
        except (TypeError, RuntimeError):   # FreeCAD has no Python type for this surface
            surface = None
        name = type(surface).__name__ if surface is not None else "unknown"
        kernel, reason = None, "asked for" if fallback else None
        if surface is None:
            reason = "FreeCAD gives no Python object for the surface"
        elif not fallback:
            kernel, reason = _read(surface_kernel, surface)
            if kernel is not None and check and not cls._agrees(kernel, face, surface, rng, size):
                # a surface that does not carry the face's location yet (not so in FreeCAD
                # 0.20): try it moved by the face's placement before giving up
                moved = surface.copy()
                moved.transform(face.Placement.toMatrix())
                kernel, reason = _read(surface_kernel, moved)
                if kernel is not None and not cls._agrees(kernel, face, moved, rng, size):
                    kernel, reason = None, "differs from face.valueAt"
        if kernel is None:
            out = cls(_FaceCalls(face, surface), rng, rev, size, kind=name, exact=False)
            out.reason = reason
            return out
        return cls(kernel, rng, rev, size, kind=name)

    @classmethod
    def of_surface(cls, surface, rng=None):
        """The evaluator of a Part surface (no face: no orientation, range its bounds)."""
        kernel = surface_kernel(surface)
        if kernel is None:
            raise TypeError("no bulk evaluator for a %s" % type(surface).__name__)
        if rng is None:
            rng = [max(min(x, 1e6), -1e6) for x in surface.bounds()]
        return cls(kernel, rng)

    @staticmethod
    def _agrees(kernel, face, surface, rng, size):
        """The kernel's points against FreeCAD's at three parameters: the face's own
        evaluation at one (the location: face.valueAt costs up to 0.1 ms on a face with
        many edges), the surface's at the two others (its frame and parametrisation)."""
        u0, u1, v0, v1 = rng
        fr = np.array([[0.31, 0.57], [0.83, 0.12], [0.05, 0.93]])
        UV = np.column_stack([u0 + fr[:, 0] * (u1 - u0), v0 + fr[:, 1] * (v1 - v0)])
        pts = [face.valueAt(*UV[0].tolist())] + [surface.value(*x) for x in UV[1:].tolist()]
        ref = [(p.x, p.y, p.z) for p in pts]
        try:
            ours = kernel.d(UV[:, 0], UV[:, 1], 0)[0]
        except (FloatingPointError, ValueError, IndexError):
            return False
        return _check_points(ours, ref, size)

    # ------------------------------------------------------------------ evaluation
    def points(self, UV):
        """Surface points (n, 3) at parameters UV (n, 2)."""
        UV = _as_uv(UV)
        return self.kernel.d(UV[:, 0], UV[:, 1], 0)[0]

    def derivatives(self, UV):
        """(P, Su, Sv), each (n, 3)."""
        UV = _as_uv(UV)
        return tuple(self.kernel.d(UV[:, 0], UV[:, 1], 1))

    def second_derivatives(self, UV):
        """(P, Su, Sv, Suu, Suv, Svv), each (n, 3)."""
        UV = _as_uv(UV)
        if self.kernel.max_order >= 2:
            return tuple(self.kernel.d(UV[:, 0], UV[:, 1], 2))
        P, Su, Sv = self.derivatives(UV)
        h = 1e-6 * max(1.0, float(np.abs(UV).max(initial=0)))
        eu, ev = np.array([h, 0.0]), np.array([0.0, h])
        _, up, vp = self.derivatives(UV + eu)
        _, um, vm = self.derivatives(UV - eu)
        _, up2, vp2 = self.derivatives(UV + ev)
        _, um2, vm2 = self.derivatives(UV - ev)
        return (P, Su, Sv, (up - um) / (2 * h),
                0.25 * ((vp - vm) + (up2 - um2)) / h, (vp2 - vm2) / (2 * h))

    def _toward(self, UV):
        u0, u1, v0, v1 = self.range
        return np.column_stack([0.5 * (u0 + u1) - UV[:, 0], 0.5 * (v0 + v1) - UV[:, 1]])

    def normals(self, UV):
        """Unit outward normals of the face (n, 3): Su x Sv, turned round on a reversed
        face; at a pole or an apex the limit from inside the face's parameter range."""
        UV = _as_uv(UV)
        _, Su, Sv = self.derivatives(UV)
        N = gk.unit_normals(Su, Sv, self._limit(UV))
        return -N if self.reversed else N

    def _limit(self, UV):
        def second(idx):
            D = self.second_derivatives(UV[idx])
            return D[3], D[4], D[5], self._toward(UV[idx])
        return second

    def curvatures(self, UV):
        """Principal curvatures (k1, k2), k1 >= k2, each (n,), signed against the outward
        normal: positive where the face is convex (the outside of a ball), negative where
        it is concave (the inside of a hole).  At a pole, the limit from inside the face."""
        UV = _as_uv(UV)
        D = self.second_derivatives(UV)
        N = gk.unit_normals(D[1], D[2], lambda i: (D[3][i], D[4][i], D[5][i],
                                                  self._toward(UV[i])))
        N = -N if self.reversed else N
        k1, k2 = gk.principal_curvatures(D[1], D[2], D[3], D[4], D[5], N)
        bad = ~(np.isfinite(k1) & np.isfinite(k2))
        if bad.any():
            # a singular parametrisation (pole, apex): step into the face a little
            t = self._toward(UV[bad])
            span = max(self.range[1] - self.range[0], self.range[3] - self.range[2], 1e-300)
            lt = np.maximum(np.linalg.norm(t, axis=1), 1e-300)[:, None]
            shifted = UV[bad] + 1e-6 * span * t / lt
            D2 = self.second_derivatives(shifted)
            N2 = gk.unit_normals(D2[1], D2[2])
            N2 = -N2 if self.reversed else N2
            a, b = gk.principal_curvatures(D2[1], D2[2], D2[3], D2[4], D2[5], N2)
            k1[bad], k2[bad] = a, b
        return k1, k2

    def max_curvature(self, UV):
        """max(|k1|, |k2|) (n,)."""
        k1, k2 = self.curvatures(UV)
        return np.maximum(np.abs(k1), np.abs(k2))

    # ------------------------------------------------------------------ inversion
    def wrap(self, UV):
        """Periodic parameters shifted by whole periods into the face's range branch
        ([u0, u1] when inside it, else next to its nearer end)."""
        UV = np.array(_as_uv(UV), dtype=np.float64, copy=True)
        u0, u1, v0, v1 = self.range
        if self.period_u:
            UV[:, 0] = gk.wrap(UV[:, 0], u0, u1, self.period_u)
        if self.period_v:
            UV[:, 1] = gk.wrap(UV[:, 1], v0, v1, self.period_v)
        return UV

    def unwrap(self, UV, ref):
        """Periodic parameters shifted by whole periods next to ref (n, 2) or (2,)."""
        UV = np.array(_as_uv(UV), dtype=np.float64, copy=True)
        ref = np.broadcast_to(np.asarray(ref, dtype=np.float64), UV.shape)
        UV[:, 0] = gk.unwrap(UV[:, 0], ref[:, 0], self.period_u)
        UV[:, 1] = gk.unwrap(UV[:, 1], ref[:, 1], self.period_v)
        return UV

    def _seed(self, P, count=1):
        """(u, v) of the nearest point(s) of a sample grid over the face's range:
        (n, 2), or (n, count, 2) for count > 1."""
        if self._seeds is None:
            u0, u1, v0, v1 = self.range
            k = self.kernel
            nu = nv = 12
            if isinstance(k, gk.BSplineSurface):
                fu = (u1 - u0) / max(k.bounds[1] - k.bounds[0], 1e-300) if not k.uperiod else 1.0
                fv = (v1 - v0) / max(k.bounds[3] - k.bounds[2], 1e-300) if not k.vperiod else 1.0
                nu = int(min(64, max(8, 2 * (k.p + 1) * k.nspans[0] * min(fu, 1.0))))
                nv = int(min(64, max(8, 2 * (k.q + 1) * k.nspans[1] * min(fv, 1.0))))
            elif not self.exact:
                nu = nv = 9
            gu = np.linspace(u0, u1, nu)
            gv = np.linspace(v0, v1, nv)
            G = np.stack(np.meshgrid(gu, gv, indexing="ij"), axis=-1).reshape(-1, 2)
            from scipy.spatial import cKDTree
            self._seeds = (G, cKDTree(self.points(G)))
        G, tree = self._seeds
        return G[tree.query(P, k=min(count, len(G)))[1]]

    def _newton(self, P, start):
        """Newton from start; points where it ends at no critical point of the distance
        (stopped at the border of a closed but non-periodic surface whose grid seed lay on
        the wrong side of its seam) are tried again from the next nearest grid points."""
        k = self.kernel
        tol = 1e-13 * self.size
        UV = gk.newton_surface(k, P, start, tol, bounds=self._nbounds)
        S, Su, Sv = k.d(UV[:, 0], UV[:, 1], 1)
        r = S - P
        lr = np.linalg.norm(r, axis=1)
        # the residual's part along the surface, against what Newton's tolerance leaves
        slack = 1e-6 * lr + 1e3 * tol
        bad = (np.abs(gk._dot(r, Su)) > slack * np.linalg.norm(Su, axis=1)) | \
            (np.abs(gk._dot(r, Sv)) > slack * np.linalg.norm(Sv, axis=1))
        idx = np.nonzero(bad)[0]
        if len(idx):
            seeds = self._seed(P[idx], count=6)
            best, dbest = UV[idx], lr[idx]
            for j in range(1, seeds.shape[1]):
                cand = gk.newton_surface(k, P[idx], seeds[:, j], tol, bounds=self._nbounds)
                dc = np.linalg.norm(k.d(cand[:, 0], cand[:, 1], 0)[0] - P[idx], axis=1)
                better = dc < dbest - tol            # not an equal point elsewhere (a pole)
                best[better], dbest[better] = cand[better], dc[better]
            UV[idx] = best
        return UV

    def parameters(self, P, guess=None):
        """(u, v) (n, 2) of the orthogonal projections of points P (n, 3) on the surface.

        Closed form on planes, cylinders, cones, spheres and tori; elsewhere Newton's
        method from `guess` (n, 2) or from the nearest point of a coarse grid over the
        face.  Periodic parameters come back in the face's range branch (see wrap);
        where the angle is undefined (a point on the axis) the guess's is kept."""
        P = np.asarray(P, dtype=np.float64).reshape(-1, 3)
        k = self.kernel
        if guess is not None:
            guess = _as_uv(guess)
        if k.invert is not None and self.exact:
            # within 1e-9 of the face's size of an axis the angle is arbitrary: the guess's
            UV = k.invert(P, guess, tol=1e-9 * self.size)
            undefined = np.isnan(UV[:, 0])      # on the axis: any angle, take the range's middle
            if undefined.any():
                UV[undefined, 0] = 0.5 * (self.range[0] + self.range[1])
        elif not self.exact and k.surface is not None:
            s = k.surface
            import FreeCAD
            UV = np.array([s.parameter(FreeCAD.Vector(*p)) for p in P.tolist()],
                          dtype=np.float64).reshape(-1, 2)
        else:
            UV = self._newton(P, guess if guess is not None else self._seed(P))
        return self.wrap(UV)

    def project(self, P, guess=None):
        """(UV, Q): the parameters and the points of the orthogonal projections of P."""
        UV = self.parameters(P, guess)
        return UV, self.points(UV)


# ====================================================================== curves
class CurveEval:
    """One curve evaluated in bulk on (n,) arrays of parameters: an edge's 3-D curve
    (dim 3) or an edge's curve on a face (dim 2).

    kind, exact, dim, range (t0, t1), periodic, period (None where not periodic).
    """

    def __init__(self, kernel, rng, kind=None, exact=True, size=1.0, inverse=None):
        self.kernel = kernel
        self.range = (float(rng[0]), float(rng[1]))
        self.kind = kind or kernel.kind
        self.exact = bool(exact)
        self.dim = kernel.dim
        self.period = kernel.period[1] if kernel.period else None
        self.periodic = self.period is not None
        self.size = float(size) if size > 0 else 1.0
        self._inverse = inverse
        self._seeds = None
        self._table = None
        self.reason = None          # why an evaluator falls back (exact False)

    # ------------------------------------------------------------------ construction
    @classmethod
    def of_edge(cls, edge, check=True, fallback=False):
        """The evaluator of edge.valueAt(t) over [FirstParameter, LastParameter]
        (check, fallback, reason: as for SurfaceEval.of_face).  A degenerated edge is its
        vertex."""
        rng = (edge.FirstParameter, edge.LastParameter)
        bb = edge.BoundBox
        size = bb.DiagonalLength if bb.isValid() else 1.0
        if edge.Degenerated:
            return cls(gk.Point(_v(edge.Vertexes[0].Point)), rng, kind="Degenerated", size=size)
        try:
            curve = edge.Curve
        except (TypeError, RuntimeError):   # FreeCAD has no Python type for this curve
            curve = None
        name = type(curve).__name__ if curve is not None else "unknown"
        kernel, reason = None, "asked for" if fallback else None
        if curve is None:
            reason = "FreeCAD gives no Python object for the curve"
        elif not fallback:
            kernel, reason = _read(curve_kernel, curve)
            if kernel is not None and check and not cls._agrees(kernel, edge.valueAt, rng, size, 3):
                moved = curve.copy()
                moved.transform(edge.Placement.toMatrix())
                kernel, reason = _read(curve_kernel, moved)
                if kernel is not None and not cls._agrees(kernel, edge.valueAt, rng, size, 3):
                    kernel, reason = None, "differs from edge.valueAt"
        if kernel is None:
            inverse = None
            if curve is not None:
                import FreeCAD
                inverse = lambda p: curve.parameter(FreeCAD.Vector(*p))   # noqa: E731
            out = cls(_CurveCalls(edge.valueAt, 3, edge.derivative1At, edge.derivative2At),
                      rng, kind=name, exact=False, size=size, inverse=inverse)
            out.reason = reason
            return out
        return cls(kernel, rng, kind=name, size=size)

    @classmethod
    def of_curve(cls, curve, rng=None):
        """The evaluator of a Part curve (3-D or Geom2d)."""
        is2d = "2d" in type(curve).__name__        # Circle2d, Line2dSegment, ...
        kernel = curve2d_kernel(curve) if is2d else curve_kernel(curve)
        if kernel is None:
            raise TypeError("no bulk evaluator for a %s" % type(curve).__name__)
        if rng is None:
            rng = (max(curve.FirstParameter, -1e6), min(curve.LastParameter, 1e6))
        return cls(kernel, rng)

    @classmethod
    def of_pcurve(cls, face, edge, check=True, surface=None, stored=True):
        """The evaluator of the edge's curve on the face, (u, v) against the edge's
        parameter, for the edge's orientation as given (a seam edge has a second p-curve:
        pass edge.reversed(), or use of_pcurves).  When FreeCAD has none (or stored is
        False), the surface parameters of the edge's points: see of_inverse."""
        r = face.curveOnSurface(edge) if stored else None
        if r is None:
            return cls.of_inverse(face, edge, surface)
        c2, t0, t1 = r
        name = type(c2).__name__
        kernel, reason = _read(curve2d_kernel, c2)
        if kernel is not None and check and not cls._agrees(kernel, c2.value, (t0, t1), 1.0, 2):
            kernel, reason = None, "differs from the p-curve's value()"
        if kernel is None:
            out = cls(_CurveCalls(c2.value, 2), (t0, t1), kind=name, exact=False)
            out.reason = reason
            return out
        return cls(kernel, (t0, t1), kind=name)

    @classmethod
    def of_inverse(cls, face, edge, surface=None):
        """The p-curve as the surface parameters of the edge's 3-D points, continuous
        along the edge, in the face's range branch; derivatives by the chain
        rule.  surface: the face's SurfaceEval when already built.  A seam edge has two
        p-curves with the same points: this gives one of them (FreeCAD stores both)."""
        surf = surface if surface is not None else SurfaceEval.of_face(face)
        c3 = cls.of_edge(edge)
        return cls(_SurfaceInverse(surf, c3), c3.range, kind="SurfaceInverse",
                   exact=surf.exact and c3.exact, size=c3.size)

    @classmethod
    def of_pcurves(cls, face, edge, surface=None):
        """The p-curves of the edge on the face: [edge as given] or, for a seam edge,
        [edge as given, edge reversed] (on a cylinder: u = 2 pi, then u = 0)."""
        seam = (not edge.Degenerated) and edge.isSeam(face)
        out = [cls.of_pcurve(face, edge, surface=surface)]
        if seam:
            out.append(cls.of_pcurve(face, edge.reversed(), surface=surface))
        return out

    @staticmethod
    def _agrees(kernel, value, rng, size, dim):
        t0, t1 = rng
        if not (math.isfinite(t0) and math.isfinite(t1)):
            t0, t1 = (t0 if math.isfinite(t0) else -1.0), (t1 if math.isfinite(t1) else 1.0)
        ts = t0 + np.array([0.13, 0.58, 0.91]) * (t1 - t0)
        pts = [value(float(t)) for t in ts]
        ref = [(p.x, p.y, p.z) for p in pts] if dim == 3 else [(p.x, p.y) for p in pts]
        try:
            ours = kernel.d(ts, 0)[0]
        except (FloatingPointError, ValueError, IndexError):
            return False
        return _check_points(ours, ref, size)

    # ------------------------------------------------------------------ evaluation
    def points(self, t):
        """Curve points (n, dim) at parameters t (n,)."""
        return self.kernel.d(_as_t(t), 0)[0]

    def derivative(self, t):
        """First derivatives dC/dt (n, dim)."""
        return self.kernel.d(_as_t(t), 1)[1]

    def derivatives(self, t):
        """(C, C') each (n, dim)."""
        return tuple(self.kernel.d(_as_t(t), 1))

    def second_derivatives(self, t):
        """(C, C', C'') each (n, dim)."""
        return tuple(self.kernel.d(_as_t(t), 2))

    def wrap(self, t):
        """Periodic parameters shifted by whole periods into the range branch."""
        return gk.wrap(_as_t(t), self.range[0], self.range[1], self.period)

    def _seed(self, P, count=1):
        if self._seeds is None:
            t0, t1 = self.range
            k = self.kernel
            n = 33
            if isinstance(k, gk.BSplineCurve):
                n = int(min(512, max(17, 2 * (k.p + 1) * k.nspans)))
            elif not self.exact:
                n = 17
            G = np.linspace(t0, t1, n)
            from scipy.spatial import cKDTree
            self._seeds = (G, cKDTree(self.points(G)))
        G, tree = self._seeds
        return G[tree.query(P, k=min(count, len(G)))[1]]

    def parameters(self, P, guess=None):
        """Parameters (n,) of the orthogonal projections of points P (n, dim) on the curve:
        closed form on lines and circles, Newton's method from guess or from the nearest
        of a sample of the curve's range elsewhere; periodic ones in the range branch."""
        P = np.asarray(P, dtype=np.float64).reshape(-1, self.dim)
        k = self.kernel
        g = None if guess is None else _as_t(guess)
        if self._inverse is not None:
            t = np.array([self._inverse(p) for p in P.tolist()], dtype=np.float64)
        elif k.invert is not None:
            t = k.invert(P, g)
            t = np.where(np.isnan(t), self.range[0], t)      # a degenerated edge
        else:
            if g is None:
                g = k.start(P) if hasattr(k, "start") else self._seed(P)
            t = self._newton(P, g)
        return self.wrap(t)

    def _newton(self, P, start):
        """Newton from start, and again from the next nearest samples where it ends at no
        critical point of the distance (see SurfaceEval._newton)."""
        k = self.kernel
        tol = 1e-13 * self.size
        lo, hi = k.bounds
        bounds = (min(lo, min(self.range)), max(hi, max(self.range)))
        t = gk.newton_curve(k, P, start, tol, bounds=bounds)
        C, C1 = k.d(t, 1)
        r = C - P
        lr = np.linalg.norm(r, axis=1)
        bad = np.abs(gk._dot(r, C1)) > (1e-6 * lr + 1e3 * tol) * np.linalg.norm(C1, axis=1)
        idx = np.nonzero(bad)[0]
        if len(idx):
            seeds = self._seed(P[idx], count=6)
            best, dbest = t[idx], lr[idx]
            for j in range(seeds.shape[1]):
                cand = gk.newton_curve(k, P[idx], seeds[:, j], tol, bounds=bounds)
                dc = np.linalg.norm(k.d(cand, 0)[0] - P[idx], axis=1)
                better = dc < dbest - tol
                best[better], dbest[better] = cand[better], dc[better]
            t[idx] = best
        return t

    def project(self, P, guess=None):
        """(t, Q): parameters and points of the orthogonal projections of P."""
        t = self.parameters(P, guess)
        return t, self.points(t)

    # ------------------------------------------------------------------ arc length
    def _length_table(self):
        if self._table is None:
            t0, t1 = self.range
            k = self.kernel
            if isinstance(k, (gk.Line, gk.Point, gk.Circle)):
                tb = np.array([t0, t1])          # constant speed
            else:
                pieces = 16
                if isinstance(k, gk.Ellipse):
                    pieces = int(math.ceil(abs(t1 - t0) / (math.pi / 8))) or 1
                tb = np.linspace(t0, t1, pieces + 1)
                if isinstance(k, gk.BSplineCurve):
                    kn = np.unique(k.U)
                    if k.period:
                        first, length = k.period
                        lo = math.floor((t0 - first) / length)
                        hi = math.ceil((t1 - first) / length)
                        kn = np.concatenate([kn + j * length for j in range(lo, hi + 1)])
                    inner = kn[(kn > min(t0, t1)) & (kn < max(t0, t1))]
                    sub = np.linspace(0.0, 1.0, 3)
                    tb = np.unique(np.concatenate([tb, inner]))
                    tb = np.unique((tb[:-1, None] + np.diff(tb)[:, None] * sub[None, :]).ravel())
                    if t1 < t0:
                        tb = tb[::-1]
            self._table = gk.arc_length_table(k, tb)
        return self._table

    @property
    def length(self):
        """Arc length over the range."""
        return float(self._length_table()[1][-1])

    def arc_lengths(self, t):
        """Arc length from the start of the range to each parameter t (n,)."""
        return gk.arc_lengths(self.kernel, self._length_table(), _as_t(t))

    def parameters_at_lengths(self, s):
        """Parameters (n,) at arc lengths s (n,) from the start of the range."""
        return gk.parameters_at_lengths(self.kernel, self._length_table(), _as_t(s),
                                        1e-13 * max(self.size, self.length))
