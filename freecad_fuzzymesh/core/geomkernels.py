# SPDX-License-Identifier: LGPL-2.1-or-later
r"""Curves and surfaces evaluated for whole arrays of parameters, with numpy alone.

A kernel holds one curve or surface as plain arrays (no FreeCAD object, nothing global) and
answers for arrays of parameters:

    curve.d(t, order)      -> [C, C', C''][:order + 1], each (n, dim)       dim = 2 or 3
    surface.d(u, v, order) -> order 0: [S]; 1: [S, Su, Sv]; 2: [S, Su, Sv, Suu, Suv, Svv]
    kernel.invert(P, guess) -> parameters of the nearest point (analytic kernels only)

The parametrisations are OCCT's (the Geom / Geom2d packages FreeCAD exposes), with the
frame (O; X, Y, Z) of the elementary surfaces as given: a gp_Ax3 may be left-handed, so Y
is never recomputed from Z x X.

    plane      S = O + u X + v Y
    cylinder   S = O + r e(u) + v Z                      e(u) = cos u X + sin u Y
    cone       S = O + (r + v sin a) e(u) + v cos a Z    r: radius at v = 0, a: semi-angle,
                                                         v measured along the generatrix
    sphere     S = O + r cos v e(u) + r sin v Z          v in [-pi/2, pi/2]
    torus      S = O + (R + r cos v) e(u) + r sin v Z    u round the main axis, v round the tube
    extrusion  S = C(u) + v D
    revolution S = L + rot(A, u)(C(v) - L)               u the angle, v the curve parameter
    offset     S = B(u, v) + d N_B(u, v)                 N_B = Bu x Bv / |Bu x Bv|
    circle     C = O + r (cos t X + sin t Y)     ellipse   O + a cos t X + b sin t Y
    hyperbola  C = O + a cosh t X + b sinh t Y   parabola  O + t^2 / (4 f) X + t Y
    offset curve (3-D) C + d (C' x D) / |C' x D|;  (2-D) C + d (y', -x') / |C'|

B-splines are evaluated from their flat knot vector by the Cox-de Boor recursion, the
derivatives of the basis by the difference formula of Piegl and Tiller (The NURBS Book,
eq. 2.10), all spans of all points at once; rational ones in homogeneous coordinates and
the quotient rule.  A periodic B-spline is given here in its unperiodic form over one
period (OCCT's own unperiodising keeps poles and parameters) and its parameters are
reduced into that period before evaluation.
"""
import ctypes
import math

import numpy as np

from . import native

TWO_PI = 2.0 * math.pi
_D = ctypes.POINTER(ctypes.c_double)
_I64 = ctypes.c_int64
_bound = {}


def _bspline_lib():
    """The B-spline kernel (bspline.c), bound once."""
    if not _bound:
        lib = native.load("bspline")
        c = lib.fm_bspline_curve
        c.restype = ctypes.c_int
        c.argtypes = [_D, _I64, ctypes.c_int, _D, _I64, ctypes.c_int, ctypes.c_int, _D, _I64,
                      ctypes.c_int, _D]
        s = lib.fm_bspline_surface
        s.restype = ctypes.c_int
        s.argtypes = [_D, _I64, ctypes.c_int, _D, _I64, ctypes.c_int, _D, _I64, _I64,
                      ctypes.c_int, ctypes.c_int, _D, _D, _I64, ctypes.c_int, _D]
        _bound["curve"], _bound["surface"] = c, s
    return _bound


# ------------------------------------------------------------------------ small helpers
def _dot(a, b):
    return np.einsum("ij,ij->i", a, b)


def _outer(s, vec):
    """(n,) scalars times one vector -> (n, dim)."""
    return s[:, None] * vec[None, :]


def wrap(x, lo, hi, period):
    """Shift x by whole periods into [lo, hi] or, when it falls outside, to the nearer end
    of that interval (x is left in the branch closest to [lo, hi])."""
    x = np.asarray(x, dtype=np.float64)
    if not period:
        return x
    y = lo + np.mod(x - lo, period)            # in [lo, lo + period)
    above = y - hi                              # > 0: past the end of the range
    below = lo - (y - period)                   # distance of the previous branch to lo
    return np.where((above > 0) & (below < above), y - period, y)


def unwrap(x, ref, period):
    """Shift x by whole periods next to ref (within half a period)."""
    if not period:
        return np.asarray(x, dtype=np.float64)
    return x + period * np.round((np.asarray(ref) - x) / period)


def _safe_div(a, b):
    out = np.zeros(np.broadcast(a, b).shape)
    np.divide(a, b, out=out, where=b != 0)
    return out


# ------------------------------------------------------------------------ B-spline basis
def flat_knots(knots, mults):
    """The flat knot vector of distinct knots with multiplicities."""
    return np.repeat(np.asarray(knots, dtype=np.float64), np.asarray(mults, dtype=np.int64))


def basis_ders(U, p, t, nder):
    """Non-zero B-spline basis functions of degree p at parameters t and their derivatives.

    U: flat knots (m,), t: (n,).  Returns (span, ders): span (n,) int64, the knot interval
    [U[span], U[span + 1]) of each t (the first or last non-empty one of the valid range
    [U[p], U[m - p - 1]] for t outside it), and
    ders[k] (n, p + 1), the k-th derivative of N_{span - p + r, p} at t in column r
    (k = 0 .. nder; derivatives above p are zero).
    """
    t = np.asarray(t, dtype=np.float64)
    n = len(t)
    npol = len(U) - p - 1
    span = np.searchsorted(U, t, side="right") - 1
    # the first and last non-empty intervals of the valid range [U[p], U[npol]]
    lo = min(int(np.searchsorted(U, U[p], side="right")) - 1, npol - 1)
    hi = int(np.searchsorted(U, U[npol], side="left")) - 1
    np.clip(span, lo, max(lo, hi), out=span)
    left = [None] + [t - U[span + 1 - j] for j in range(1, p + 1)]
    right = [None] + [U[span + j] - t for j in range(1, p + 1)]
    # levels[j][:, r] = N_{span - j + r, j}
    levels = [np.ones((n, 1))]
    for j in range(1, p + 1):
        prev = levels[-1]
        cur = np.empty((n, j + 1))
        saved = np.zeros(n)
        for r in range(j):
            temp = _safe_div(prev[:, r], right[r + 1] + left[j - r])
            cur[:, r] = saved + right[r + 1] * temp
            saved = left[j - r] * temp
        cur[:, j] = saved
        levels.append(cur)
    ders = [levels[p]]
    if nder == 0:
        return span, ders
    base = span - p                       # index i of the first non-zero function
    for k in range(1, nder + 1):
        if k > p:
            ders.append(np.zeros((n, p + 1)))
            continue
        low = levels[p - k]
        out = np.zeros((n, p + 1))
        factor = math.factorial(p) / math.factorial(p - k)
        for r in range(p + 1):
            i = base + r
            # a[k][j] by the recurrence of eq. 2.10, from a[0][0] = 1
            a = [np.ones(n)]
            for kk in range(1, k + 1):
                b = [None] * (kk + 1)
                b[0] = _safe_div(a[0], U[i + p - kk + 1] - U[i])
                for j in range(1, kk):
                    b[j] = _safe_div(a[j] - a[j - 1], U[i + j + p - kk + 1] - U[i + j])
                b[kk] = _safe_div(-a[kk - 1], U[i + p + 1] - U[i + kk])
                a = b
            acc = np.zeros(n)
            for j in range(k + 1):
                col = r + j - k            # N_{i + j, p - k} is column r + j - k of low
                if 0 <= col <= p - k:
                    acc += a[j] * low[:, col]
            out[:, r] = factor * acc
        ders.append(out)
    return span, ders


def _reduce_periodic(t, period):
    if period is None:
        return t
    first, length = period
    return first + np.mod(t - first, length)


def _rational(H, dim):
    """Derivatives of A / w from those of the homogeneous (A, w), surfaces and curves.

    H: dict (a, b) -> (n, dim + 1) homogeneous derivative; returns dict of (n, dim)."""
    w = H[(0, 0)][:, dim:]
    S = {(0, 0): H[(0, 0)][:, :dim] / w}
    if (1, 0) in H:
        S[(1, 0)] = (H[(1, 0)][:, :dim] - H[(1, 0)][:, dim:] * S[(0, 0)]) / w
    if (0, 1) in H:
        S[(0, 1)] = (H[(0, 1)][:, :dim] - H[(0, 1)][:, dim:] * S[(0, 0)]) / w
    if (2, 0) in H:
        S[(2, 0)] = (H[(2, 0)][:, :dim] - 2.0 * H[(1, 0)][:, dim:] * S[(1, 0)]
                     - H[(2, 0)][:, dim:] * S[(0, 0)]) / w
    if (1, 1) in H:
        S[(1, 1)] = (H[(1, 1)][:, :dim] - H[(1, 0)][:, dim:] * S[(0, 1)]
                     - H[(0, 1)][:, dim:] * S[(1, 0)] - H[(1, 1)][:, dim:] * S[(0, 0)]) / w
    if (0, 2) in H:
        S[(0, 2)] = (H[(0, 2)][:, :dim] - 2.0 * H[(0, 1)][:, dim:] * S[(0, 1)]
                     - H[(0, 2)][:, dim:] * S[(0, 0)]) / w
    return S


_PAIRS = {0: [(0, 0)], 1: [(0, 0), (1, 0), (0, 1)],
          2: [(0, 0), (1, 0), (0, 1), (2, 0), (1, 1), (0, 2)]}


# ------------------------------------------------------------------------ curves
class CurveKernel:
    """Base of the curve kernels: dim, period (None or (first, length)), bounds (lo, hi)
    of the parameter outside which the curve is not defined (+-inf when it extends)."""
    kind = "curve"
    dim = 3
    period = None
    bounds = (-np.inf, np.inf)
    max_order = 2

    def points(self, t):
        return self.d(t, 0)[0]

    invert = None


class Point(CurveKernel):
    """A degenerated edge: one point for every parameter."""
    kind = "Point"

    def __init__(self, p):
        self.p = np.asarray(p, dtype=np.float64)
        self.dim = len(self.p)

    def d(self, t, order):
        n = len(np.asarray(t))
        out = [np.tile(self.p, (n, 1))]
        out += [np.zeros((n, self.dim)) for _ in range(order)]
        return out

    def invert(self, P, guess=None):
        """Any parameter: the guess's, else NaN."""
        return np.full(len(P), np.nan) if guess is None else np.asarray(guess, dtype=np.float64)


class Line(CurveKernel):
    kind = "Line"

    def __init__(self, origin, direction):
        self.o = np.asarray(origin, dtype=np.float64)
        self.dvec = np.asarray(direction, dtype=np.float64)
        self.dim = len(self.o)

    def d(self, t, order):
        t = np.asarray(t, dtype=np.float64)
        out = [self.o + _outer(t, self.dvec)]
        if order >= 1:
            out.append(np.tile(self.dvec, (len(t), 1)))
        if order >= 2:
            out.append(np.zeros((len(t), self.dim)))
        return out

    def invert(self, P, guess=None):
        return (np.asarray(P) - self.o) @ self.dvec / (self.dvec @ self.dvec)


class _Conic(CurveKernel):
    def __init__(self, center, xdir, ydir, a, b=None):
        self.o = np.asarray(center, dtype=np.float64)
        self.x = np.asarray(xdir, dtype=np.float64)
        self.y = np.asarray(ydir, dtype=np.float64)
        self.a = float(a)
        self.b = float(a if b is None else b)
        self.dim = len(self.o)

    def local(self, P):
        q = np.asarray(P, dtype=np.float64) - self.o
        return q @ self.x, q @ self.y


class Circle(_Conic):
    kind = "Circle"
    period = (0.0, TWO_PI)

    def d(self, t, order):
        t = np.asarray(t, dtype=np.float64)
        c, s = np.cos(t), np.sin(t)
        r = self.a
        out = [self.o + _outer(r * c, self.x) + _outer(r * s, self.y)]
        if order >= 1:
            out.append(_outer(-r * s, self.x) + _outer(r * c, self.y))
        if order >= 2:
            out.append(_outer(-r * c, self.x) + _outer(-r * s, self.y))
        return out

    def invert(self, P, guess=None):
        x, y = self.local(P)
        t = np.arctan2(y, x)
        if guess is not None:
            g = np.asarray(guess, dtype=np.float64)
            t = np.where(np.hypot(x, y) <= 1e-15 * self.a, g, t)
        return t


class Ellipse(_Conic):
    kind = "Ellipse"
    period = (0.0, TWO_PI)

    def d(self, t, order):
        t = np.asarray(t, dtype=np.float64)
        c, s = np.cos(t), np.sin(t)
        a, b = self.a, self.b
        out = [self.o + _outer(a * c, self.x) + _outer(b * s, self.y)]
        if order >= 1:
            out.append(_outer(-a * s, self.x) + _outer(b * c, self.y))
        if order >= 2:
            out.append(_outer(-a * c, self.x) + _outer(-b * s, self.y))
        return out

    def start(self, P):
        x, y = self.local(P)
        return np.arctan2(y / self.b, x / self.a)


class Hyperbola(_Conic):
    kind = "Hyperbola"

    def d(self, t, order):
        t = np.asarray(t, dtype=np.float64)
        c, s = np.cosh(t), np.sinh(t)
        a, b = self.a, self.b
        out = [self.o + _outer(a * c, self.x) + _outer(b * s, self.y)]
        if order >= 1:
            out.append(_outer(a * s, self.x) + _outer(b * c, self.y))
        if order >= 2:
            out.append(_outer(a * c, self.x) + _outer(b * s, self.y))
        return out

    def start(self, P):
        x, y = self.local(P)
        return np.arcsinh(y / self.b)


class Parabola(_Conic):
    """a is the focal distance f: C = O + t^2 / (4 f) X + t Y."""
    kind = "Parabola"

    def d(self, t, order):
        t = np.asarray(t, dtype=np.float64)
        k = 0.25 / self.a
        out = [self.o + _outer(k * t * t, self.x) + _outer(t, self.y)]
        if order >= 1:
            out.append(_outer(2.0 * k * t, self.x) + np.tile(self.y, (len(t), 1)))
        if order >= 2:
            out.append(np.tile(2.0 * k * self.x, (len(t), 1)))
        return out

    def start(self, P):
        return self.local(P)[1]


class BSplineCurve(CurveKernel):
    """B-spline (or Bezier) curve from flat knots U, poles (m, dim), weights (m,) or None.

    period: None or (first, length) for a periodic curve given in unperiodic form."""
    kind = "BSplineCurve"

    def __init__(self, U, poles, degree, weights=None, period=None):
        self.U = np.ascontiguousarray(U, dtype=np.float64)
        self.p = int(degree)
        poles = np.asarray(poles, dtype=np.float64)
        self.dim = poles.shape[1]
        self.rational = weights is not None and not np.allclose(weights, weights[0], rtol=0,
                                                                atol=1e-15 * abs(weights[0]))
        if self.rational:
            w = np.asarray(weights, dtype=np.float64)
            self.H = np.column_stack([poles * w[:, None], w])
        else:
            self.H = poles
        self.H = np.ascontiguousarray(self.H, dtype=np.float64)
        self.period = period
        self.bounds = (-np.inf, np.inf) if period else (self.U[self.p], self.U[-self.p - 1])
        self.nspans = max(1, len(np.unique(self.U[self.p:len(self.U) - self.p])) - 1)

    use_native = True

    def d(self, t, order):
        t = _reduce_periodic(np.asarray(t, dtype=np.float64), self.period)
        if self.use_native:
            t = np.ascontiguousarray(t)
            out = np.empty((len(t), order + 1, self.dim))
            st = _bspline_lib()["curve"](
                native.ptr(self.U, ctypes.c_double), len(self.U), self.p,
                native.ptr(self.H, ctypes.c_double), len(self.H), self.H.shape[1],
                int(self.rational), native.ptr(t, ctypes.c_double), len(t), order,
                native.ptr(out, ctypes.c_double))
            native.check(st, "B-spline curve evaluation")
            return [out[:, k] for k in range(order + 1)]
        return self.d_numpy(t, order)

    def d_numpy(self, t, order):
        """The same in numpy (the reference of the C kernel)."""
        t = _reduce_periodic(np.asarray(t, dtype=np.float64), self.period)
        span, N = basis_ders(self.U, self.p, t, order)
        idx = (span - self.p)[:, None] + np.arange(self.p + 1)
        G = self.H[idx]                                 # (n, p + 1, dim or dim + 1)
        D = [np.einsum("na,nac->nc", N[k], G) for k in range(order + 1)]
        if not self.rational:
            return D
        H = {(k, 0): D[k] for k in range(order + 1)}
        S = _rational(H, self.dim)
        return [S[(k, 0)] for k in range(order + 1)]


class OffsetCurve(CurveKernel):
    """Offset of a basis curve: 3-D along (C' x D)/|C' x D|, 2-D along (y', -x')/|C'|.
    Second derivatives are central differences of the first (relative error ~1e-9)."""
    kind = "OffsetCurve"

    def __init__(self, basis, offset, direction=None):
        self.basis = basis
        self.off = float(offset)
        self.dirv = None if direction is None else np.asarray(direction, dtype=np.float64)
        self.dim = basis.dim
        self.period = basis.period
        self.bounds = basis.bounds
        self.h = 1e-6

    def _d1(self, t):
        C, C1, C2 = self.basis.d(t, 2)
        if self.dim == 3:
            n = np.cross(C1, self.dirv)
            dn = np.cross(C2, self.dirv)
        else:
            n = np.column_stack([C1[:, 1], -C1[:, 0]])
            dn = np.column_stack([C2[:, 1], -C2[:, 0]])
        ln = np.linalg.norm(n, axis=1)[:, None]
        nn = n / ln
        dnn = (dn - nn * _dot(nn, dn)[:, None]) / ln
        return C + self.off * nn, C1 + self.off * dnn

    def d(self, t, order):
        t = np.asarray(t, dtype=np.float64)
        P, P1 = self._d1(t)
        out = [P, P1][:order + 1]
        if order >= 2:
            h = self.h * max(1.0, float(np.max(np.abs(t))) if len(t) else 1.0)
            out.append((self._d1(t + h)[1] - self._d1(t - h)[1]) / (2 * h))
        return out


# ------------------------------------------------------------------------ surfaces
class SurfaceKernel:
    """Base of the surface kernels: uperiod / vperiod (None or (first, length)) and bounds
    (u0, u1, v0, v1) of the parameters (+-inf where the surface extends)."""
    kind = "surface"
    uperiod = None
    vperiod = None
    bounds = (-np.inf, np.inf, -np.inf, np.inf)
    max_order = 2
    invert = None

    def points(self, u, v):
        return self.d(u, v, 0)[0]


class _Elementary(SurfaceKernel):
    def __init__(self, o, x, y, z):
        self.o = np.asarray(o, dtype=np.float64)
        self.x = np.asarray(x, dtype=np.float64)
        self.y = np.asarray(y, dtype=np.float64)
        self.z = np.asarray(z, dtype=np.float64)

    def local(self, P):
        q = np.asarray(P, dtype=np.float64) - self.o
        return q @ self.x, q @ self.y, q @ self.z

    def _e(self, u):
        c, s = np.cos(u), np.sin(u)
        e = _outer(c, self.x) + _outer(s, self.y)
        de = _outer(-s, self.x) + _outer(c, self.y)
        return e, de

    @staticmethod
    def _angle(x, y, guess, col, scale, tol=0.0):
        """atan2(y, x); on the axis (within tol, or 1e-12 of scale), where it is undefined
        or arbitrary, the guess's or NaN."""
        u = np.arctan2(y, x)
        axis = np.hypot(x, y) <= np.maximum(1e-12 * scale, tol)
        if axis.any():
            g = np.nan if guess is None else np.asarray(guess, dtype=np.float64)[:, col]
            u = np.where(axis, g, u)
        return u


class Plane(_Elementary):
    kind = "Plane"

    def __init__(self, o, x, y):
        super().__init__(o, x, y, np.cross(x, y))

    def d(self, u, v, order):
        u = np.asarray(u, dtype=np.float64)
        v = np.asarray(v, dtype=np.float64)
        n = len(u)
        out = [self.o + _outer(u, self.x) + _outer(v, self.y)]
        if order >= 1:
            out += [np.tile(self.x, (n, 1)), np.tile(self.y, (n, 1))]
        if order >= 2:
            z = np.zeros((n, 3))
            out += [z, z, z]
        return out

    def invert(self, P, guess=None, tol=0.0):
        x, y, _ = self.local(P)
        return np.column_stack([x, y])


class Cylinder(_Elementary):
    kind = "Cylinder"
    uperiod = (0.0, TWO_PI)

    def __init__(self, o, x, y, z, r):
        super().__init__(o, x, y, z)
        self.r = float(r)

    def d(self, u, v, order):
        e, de = self._e(np.asarray(u, dtype=np.float64))
        v = np.asarray(v, dtype=np.float64)
        r = self.r
        out = [self.o + r * e + _outer(v, self.z)]
        if order >= 1:
            out += [r * de, np.tile(self.z, (len(v), 1))]
        if order >= 2:
            z = np.zeros((len(v), 3))
            out += [-r * e, z, z]
        return out

    def invert(self, P, guess=None, tol=0.0):
        x, y, z = self.local(P)
        return np.column_stack([self._angle(x, y, guess, 0, self.r, tol), z])


class Cone(_Elementary):
    kind = "Cone"
    uperiod = (0.0, TWO_PI)

    def __init__(self, o, x, y, z, r, semi_angle):
        super().__init__(o, x, y, z)
        self.r = float(r)
        self.sa, self.ca = math.sin(semi_angle), math.cos(semi_angle)

    def d(self, u, v, order):
        e, de = self._e(np.asarray(u, dtype=np.float64))
        v = np.asarray(v, dtype=np.float64)
        rho = (self.r + v * self.sa)[:, None]
        out = [self.o + rho * e + _outer(v * self.ca, self.z)]
        if order >= 1:
            out += [rho * de, self.sa * e + self.ca * self.z]
        if order >= 2:
            out += [-rho * e, self.sa * de, np.zeros((len(v), 3))]
        return out

    def invert(self, P, guess=None, tol=0.0):
        x, y, z = self.local(P)
        rho = np.hypot(x, y)
        u = self._angle(x, y, guess, 0, abs(self.r) + np.abs(z) + 1e-300, tol)
        # the generatrix at u and the one at u + pi lie in the plane of P and the axis
        v1 = (rho - self.r) * self.sa + z * self.ca
        v2 = (-rho - self.r) * self.sa + z * self.ca
        d1 = (rho - self.r - v1 * self.sa) ** 2 + (z - v1 * self.ca) ** 2
        d2 = (-rho - self.r - v2 * self.sa) ** 2 + (z - v2 * self.ca) ** 2
        # on the axis both are as near: keep u (the guess's where it had to be guessed)
        far = (d2 < d1) & (rho > np.maximum(1e-12 * (abs(self.r) + np.abs(z)), tol))
        return np.column_stack([np.where(far, u + math.pi, u), np.where(far, v2, v1)])


class Sphere(_Elementary):
    kind = "Sphere"
    uperiod = (0.0, TWO_PI)
    bounds = (-np.inf, np.inf, -0.5 * math.pi, 0.5 * math.pi)

    def __init__(self, o, x, y, z, r):
        super().__init__(o, x, y, z)
        self.r = float(r)

    def d(self, u, v, order):
        e, de = self._e(np.asarray(u, dtype=np.float64))
        v = np.asarray(v, dtype=np.float64)
        r = self.r
        cv, sv = (r * np.cos(v))[:, None], (r * np.sin(v))[:, None]
        out = [self.o + cv * e + sv * self.z]
        if order >= 1:
            out += [cv * de, -sv * e + cv * self.z]
        if order >= 2:
            out += [-cv * e, -sv * de, -cv * e - sv * self.z]
        return out

    def invert(self, P, guess=None, tol=0.0):
        x, y, z = self.local(P)
        return np.column_stack([self._angle(x, y, guess, 0, self.r, tol),
                                np.arctan2(z, np.hypot(x, y))])


class Torus(_Elementary):
    kind = "Toroid"
    uperiod = (0.0, TWO_PI)
    vperiod = (0.0, TWO_PI)

    def __init__(self, o, x, y, z, major, minor):
        super().__init__(o, x, y, z)
        self.R, self.r = float(major), float(minor)

    def d(self, u, v, order):
        e, de = self._e(np.asarray(u, dtype=np.float64))
        v = np.asarray(v, dtype=np.float64)
        r = self.r
        cv, sv = np.cos(v)[:, None], np.sin(v)[:, None]
        rho = self.R + r * cv
        out = [self.o + rho * e + (r * sv) * self.z]
        if order >= 1:
            out += [rho * de, -r * sv * e + r * cv * self.z]
        if order >= 2:
            out += [-rho * e, -r * sv * de, -r * cv * e - r * sv * self.z]
        return out

    def invert(self, P, guess=None, tol=0.0):
        x, y, z = self.local(P)
        u = self._angle(x, y, guess, 0, self.R + self.r, tol)
        rho = np.hypot(x, y)
        # the tube circles at u and at u + pi both lie in the plane of P and the axis; the
        # second is the nearer one for points of a spindle torus (r > R) past the axis
        d1 = np.abs(np.hypot(rho - self.R, z) - self.r)
        d2 = np.abs(np.hypot(rho + self.R, z) - self.r)
        far = (d2 < d1 - 1e-14 * (self.R + self.r)) & \
            (rho > np.maximum(1e-12 * (self.R + self.r), tol))
        return np.column_stack([np.where(far, u + math.pi, u),
                                np.where(far, np.arctan2(z, -rho - self.R),
                                         np.arctan2(z, rho - self.R))])


class BSplineSurface(SurfaceKernel):
    """Tensor-product B-spline (or Bezier) surface: flat knots U, V, poles (nu, nv, 3),
    weights (nu, nv) or None; uperiod / vperiod as for BSplineCurve."""
    kind = "BSplineSurface"

    def __init__(self, U, V, poles, udeg, vdeg, weights=None, uperiod=None, vperiod=None):
        self.U = np.ascontiguousarray(U, dtype=np.float64)
        self.V = np.ascontiguousarray(V, dtype=np.float64)
        self.p, self.q = int(udeg), int(vdeg)
        poles = np.asarray(poles, dtype=np.float64)
        w = None if weights is None else np.asarray(weights, dtype=np.float64)
        self.rational = w is not None and np.ptp(w) > 1e-15 * abs(w.flat[0])
        if self.rational:
            self.H = np.concatenate([poles * w[..., None], w[..., None]], axis=2)
        else:
            self.H = poles
        self.H = np.ascontiguousarray(self.H, dtype=np.float64)
        self.uperiod, self.vperiod = uperiod, vperiod
        self.bounds = ((-np.inf, np.inf) if uperiod else (self.U[self.p], self.U[-self.p - 1])) + \
                      ((-np.inf, np.inf) if vperiod else (self.V[self.q], self.V[-self.q - 1]))
        self.nspans = (max(1, len(np.unique(self.U[self.p:len(self.U) - self.p])) - 1),
                       max(1, len(np.unique(self.V[self.q:len(self.V) - self.q])) - 1))

    use_native = True

    def d(self, u, v, order):
        if not self.use_native:
            return self.d_numpy(u, v, order)
        u = np.ascontiguousarray(_reduce_periodic(np.asarray(u, dtype=np.float64), self.uperiod))
        v = np.ascontiguousarray(_reduce_periodic(np.asarray(v, dtype=np.float64), self.vperiod))
        npairs = len(_PAIRS[order])
        out = np.empty((len(u), npairs, 3))
        st = _bspline_lib()["surface"](
            native.ptr(self.U, ctypes.c_double), len(self.U), self.p,
            native.ptr(self.V, ctypes.c_double), len(self.V), self.q,
            native.ptr(self.H, ctypes.c_double), self.H.shape[0], self.H.shape[1],
            self.H.shape[2], int(self.rational), native.ptr(u, ctypes.c_double),
            native.ptr(v, ctypes.c_double), len(u), order, native.ptr(out, ctypes.c_double))
        native.check(st, "B-spline surface evaluation")
        return [out[:, k] for k in range(npairs)]

    def d_numpy(self, u, v, order):
        """The same in numpy (the reference of the C kernel)."""
        u = _reduce_periodic(np.asarray(u, dtype=np.float64), self.uperiod)
        v = _reduce_periodic(np.asarray(v, dtype=np.float64), self.vperiod)
        su, Nu = basis_ders(self.U, self.p, u, order)
        sv, Nv = basis_ders(self.V, self.q, v, order)
        rows = (su - self.p)[:, None, None] + np.arange(self.p + 1)[None, :, None]
        cols = (sv - self.q)[:, None, None] + np.arange(self.q + 1)[None, None, :]
        G = self.H[rows, cols]                           # (n, p + 1, q + 1, c)
        T = {}
        D = {}
        for a, b in _PAIRS[order]:
            if a not in T:
                T[a] = np.einsum("na,nabc->nbc", Nu[a], G)
            D[(a, b)] = np.einsum("nb,nbc->nc", Nv[b], T[a])
        if self.rational:
            D = _rational(D, 3)
        return [D[k] for k in _PAIRS[order]]


class Extrusion(SurfaceKernel):
    kind = "SurfaceOfExtrusion"

    def __init__(self, curve, direction):
        self.c = curve
        self.dvec = np.asarray(direction, dtype=np.float64)
        self.uperiod = curve.period
        self.bounds = tuple(curve.bounds) + (-np.inf, np.inf)

    def d(self, u, v, order):
        v = np.asarray(v, dtype=np.float64)
        C = self.c.d(u, order)
        out = [C[0] + _outer(v, self.dvec)]
        if order >= 1:
            out += [C[1], np.tile(self.dvec, (len(v), 1))]
        if order >= 2:
            z = np.zeros((len(v), 3))
            out += [C[2], z, z]
        return out


class Revolution(SurfaceKernel):
    kind = "SurfaceOfRevolution"
    uperiod = (0.0, TWO_PI)

    def __init__(self, curve, location, axis):
        self.c = curve
        self.loc = np.asarray(location, dtype=np.float64)
        a = np.asarray(axis, dtype=np.float64)
        self.a = a / np.linalg.norm(a)
        self.vperiod = curve.period
        self.bounds = (-np.inf, np.inf) + tuple(curve.bounds)

    def _rot(self, w, c, s):
        """rot(A, u) w and its first two u-derivatives, for rows w and cos/sin of u."""
        par = _outer(w @ self.a, self.a)
        perp = w - par
        cr = np.cross(self.a[None, :], w)
        c, s = c[:, None], s[:, None]
        return par + c * perp + s * cr, -s * perp + c * cr, -c * perp - s * cr

    def d(self, u, v, order):
        u = np.asarray(u, dtype=np.float64)
        c, s = np.cos(u), np.sin(u)
        C = self.c.d(v, order)
        R0, R1, R2 = self._rot(C[0] - self.loc, c, s)
        out = [self.loc + R0]
        if order >= 1:
            D0, D1, _ = self._rot(C[1], c, s)
            out += [R1, D0]
        if order >= 2:
            E0, _, _ = self._rot(C[2], c, s)
            out += [R2, D1, E0]
        return out


class OffsetSurface(SurfaceKernel):
    """S = B + d N_B.  Second derivatives are central differences of the first."""
    kind = "OffsetSurface"

    def __init__(self, basis, offset):
        self.b = basis
        self.off = float(offset)
        self.uperiod, self.vperiod = basis.uperiod, basis.vperiod
        self.bounds = basis.bounds
        self.h = 1e-6

    def _d1(self, u, v):
        B, Bu, Bv, Buu, Buv, Bvv = self.b.d(u, v, 2)
        n = np.cross(Bu, Bv)
        nu = np.cross(Buu, Bv) + np.cross(Bu, Buv)
        nv = np.cross(Buv, Bv) + np.cross(Bu, Bvv)
        ln = np.linalg.norm(n, axis=1)[:, None]
        N = n / ln
        Nu = (nu - N * _dot(N, nu)[:, None]) / ln
        Nv = (nv - N * _dot(N, nv)[:, None]) / ln
        d = self.off
        return B + d * N, Bu + d * Nu, Bv + d * Nv

    def d(self, u, v, order):
        u = np.asarray(u, dtype=np.float64)
        v = np.asarray(v, dtype=np.float64)
        S, Su, Sv = self._d1(u, v)
        out = [S, Su, Sv][:1 if order == 0 else 3]
        if order >= 2:
            hu = self.h * max(1.0, float(np.max(np.abs(u), initial=0)))
            hv = self.h * max(1.0, float(np.max(np.abs(v), initial=0)))
            _, up, vp = self._d1(u + hu, v)
            _, um, vm = self._d1(u - hu, v)
            _, up2, vp2 = self._d1(u, v + hv)
            _, um2, vm2 = self._d1(u, v - hv)
            Suu = (up - um) / (2 * hu)
            Svv = (vp2 - vm2) / (2 * hv)
            Suv = 0.5 * ((vp - vm) / (2 * hu) + (up2 - um2) / (2 * hv))
            out += [Suu, Suv, Svv]
        return out


# ------------------------------------------------------------------------ differential geometry
def unit_normals(Su, Sv, limit=None):
    """Unit Su x Sv.  Where it vanishes (a pole, an apex) and limit is given: its limit
    along the direction into the face, from second derivatives.  limit(idx) returns
    (Suu, Suv, Svv, toward) for those rows, toward the (du, dv) direction into the face."""
    n = np.cross(Su, Sv)
    ln = np.linalg.norm(n, axis=1)
    lu, lv = np.linalg.norm(Su, axis=1), np.linalg.norm(Sv, axis=1)
    bad = np.nonzero(ln <= 1e-12 * (lu * lv + lu * lu + lv * lv))[0]
    if len(bad) and limit is not None:
        Suu, Suv, Svv, toward = limit(bad)
        du, dv = toward[:, :1], toward[:, 1:]
        # d/ds (Su x Sv) along (du, dv)
        dn = np.cross(Suu * du + Suv * dv, Sv[bad]) + np.cross(Su[bad], Suv * du + Svv * dv)
        n[bad] = dn
        ln[bad] = np.linalg.norm(dn, axis=1)
    with np.errstate(invalid="ignore", divide="ignore"):
        return n / ln[:, None]


def principal_curvatures(Su, Sv, Suu, Suv, Svv, N):
    """(k1, k2), k1 >= k2, principal curvatures relative to the unit normals N: positive
    where the surface bends away from N (the outside of a ball with N pointing out)."""
    E, F, G = _dot(Su, Su), _dot(Su, Sv), _dot(Sv, Sv)
    L, M, Nn = -_dot(Suu, N), -_dot(Suv, N), -_dot(Svv, N)
    det = E * G - F * F
    det = np.where(det > 1e-20 * (E + G) ** 2, det, np.nan)    # NaN at a singular point
    with np.errstate(invalid="ignore", divide="ignore"):
        K = (L * Nn - M * M) / det
        H = 0.5 * (E * Nn - 2.0 * F * M + G * L) / det
        root = np.sqrt(np.maximum(H * H - K, 0.0))
    return H + root, H - root


# ------------------------------------------------------------------------ inversion
def _line_search(evaluate, x, step, target, d0, tol, lo, hi):
    """Trial points x + step (clipped to [lo, hi]); where the squared distance to target
    grows past d0, the step is halved (up to 30 times).  evaluate(x) -> points.
    Returns (trial, ok): the accepted points, and which were accepted."""
    trial = np.clip(x + step, lo, hi)
    q = evaluate(trial) - target
    ok = _dot(q, q) <= d0 * (1.0 + 1e-12) + (tol * 1e-3) ** 2
    todo = np.nonzero(~ok)[0]
    step = step.copy()
    for _h in range(30):
        if not len(todo):
            break
        step[todo] *= 0.5
        tr = np.clip(x[todo] + step[todo], lo, hi)
        q = evaluate(tr) - target[todo]
        good = _dot(q, q) <= d0[todo] * (1.0 + 1e-12) + (tol * 1e-3) ** 2
        trial[todo[good]] = tr[good]
        ok[todo[good]] = True
        todo = todo[~good]
    return trial, ok


def newton_surface(kernel, P, UV, tol, iters=40, bounds=None):
    """Orthogonal projection of points P (n, 3) on the kernel's surface by damped Newton
    steps on (u, v) from UV (n, 2): full Newton where the Hessian of the squared distance
    is positive definite, a Gauss-Newton step with a small damping term elsewhere, a step
    halved until the distance does not grow; non-periodic parameters kept within the
    surface's bounds (or the given ones).  tol: convergence length in 3-D.  Returns the
    (u, v).  One evaluation with derivatives per iteration: that of the accepted step."""
    P = np.asarray(P, dtype=np.float64).reshape(-1, 3)
    UV = np.array(UV, dtype=np.float64, copy=True).reshape(-1, 2)
    b = kernel.bounds if bounds is None else bounds
    lo = np.array([b[0], b[2]])
    hi = np.array([b[1], b[3]])
    np.clip(UV, lo, hi, out=UV)
    order = min(2, kernel.max_order)
    act = np.arange(len(P))
    D = kernel.d(UV[:, 0], UV[:, 1], order)

    def points(x):
        return kernel.d(x[:, 0], x[:, 1], 0)[0]

    for _ in range(iters):
        if not len(act):
            break
        uv, Pa = UV[act], P[act]
        S, Su, Sv = D[0], D[1], D[2]
        r = S - Pa
        fu, fv = _dot(Su, r), _dot(Sv, r)
        a0, b0, c0 = _dot(Su, Su), _dot(Su, Sv), _dot(Sv, Sv)
        if order >= 2:
            a, bb, c = a0 + _dot(D[3], r), b0 + _dot(D[4], r), c0 + _dot(D[5], r)
        else:
            a, bb, c = a0, b0, c0
        det = a * c - bb * bb
        pd = (a > 0) & (det > 1e-14 * (a * c + 1e-300))
        lam = 1e-10 * (a0 + c0) + 1e-300
        ga, gc = np.where(pd, a, a0 + lam), np.where(pd, c, c0 + lam)
        gb = np.where(pd, bb, b0)
        gdet = ga * gc - gb * gb
        step = np.column_stack([-(gc * fu - gb * fv) / gdet, -(ga * fv - gb * fu) / gdet])
        new, ok = _line_search(points, uv, step, Pa, _dot(r, r), tol, lo, hi)
        new = np.where(ok[:, None], new, uv)
        moved = np.abs(new - uv)
        UV[act] = new
        lstep = np.sqrt(moved[:, 0] ** 2 * a0 + moved[:, 1] ** 2 * c0)
        keep = ok & (lstep > tol)
        act = act[keep]
        D = kernel.d(new[keep, 0], new[keep, 1], order) if len(act) else None
    return UV


def newton_curve(kernel, P, t, tol, iters=40, bounds=None):
    """Orthogonal projection of points P (n, dim) on a curve by damped Newton steps on t,
    kept within the curve's bounds (or the given ones)."""
    P = np.asarray(P, dtype=np.float64)
    P = P.reshape(len(P), -1)
    t = np.array(t, dtype=np.float64, copy=True).reshape(-1)
    lo, hi = kernel.bounds if bounds is None else bounds
    np.clip(t, lo, hi, out=t)
    act = np.arange(len(P))
    order = min(2, kernel.max_order)
    D = kernel.d(t, order)

    def points(x):
        return kernel.d(x, 0)[0]

    for _ in range(iters):
        if not len(act):
            break
        ta, Pa = t[act], P[act]
        r = D[0] - Pa
        f = _dot(D[1], r)
        g0 = _dot(D[1], D[1])
        g = g0 + _dot(D[2], r) if order >= 2 else g0
        g = np.where(g > 0, g, g0 + 1e-300)
        new, ok = _line_search(points, ta, -f / g, Pa, _dot(r, r), tol, lo, hi)
        new = np.where(ok, new, ta)
        lstep = np.abs(new - ta) * np.sqrt(g0)
        t[act] = new
        keep = ok & (lstep > tol)
        act = act[keep]
        D = kernel.d(new[keep], order) if len(act) else None
    return t


# ------------------------------------------------------------------------ arc length
_GL_X, _GL_W = np.polynomial.legendre.leggauss(10)


def _gl(kernel, a, b):
    """10-point Gauss-Legendre integral of |C'| over each [a, b]."""
    half = 0.5 * (b - a)
    mid = 0.5 * (a + b)
    tq = (mid[:, None] + half[:, None] * _GL_X[None, :]).ravel()
    speed = np.linalg.norm(kernel.d(tq, 1)[1], axis=1).reshape(len(a), -1)
    return half * (speed @ _GL_W)


def arc_length_table(kernel, tb, rtol=1e-13, rounds=12):
    """The arc length from tb[0] to each breakpoint of a refinement of the sorted
    breakpoints tb: (breakpoints, cumulative lengths).  10-point Gauss-Legendre quadrature
    of |C'| on each piece; a piece is halved until its halves agree with it to rtol of the
    total (put a B-spline's knots among tb: the rule is exact only for smooth integrands).
    Lines and circles have a constant speed: one evaluation does."""
    tb = np.asarray(tb, dtype=np.float64)
    if isinstance(kernel, (Line, Circle, Point)):
        speed = float(np.linalg.norm(kernel.d(tb[:1], 1)[1][0]))
        return tb, speed * (tb - tb[0])
    a, b = tb[:-1], tb[1:]
    whole = _gl(kernel, a, b)
    total = max(float(np.sum(np.abs(whole))), 1e-300)
    done_a, done_b, done_v = [], [], []
    for r in range(rounds + 1):
        m = 0.5 * (a + b)
        left, right = _gl(kernel, a, m), _gl(kernel, m, b)
        ok = np.abs(whole - (left + right)) <= rtol * total
        if r == rounds:
            ok[:] = True
        done_a.append(a[ok])
        done_b.append(b[ok])
        done_v.append((left + right)[ok])
        if ok.all():
            break
        bad = ~ok
        a = np.concatenate([a[bad], m[bad]])
        b = np.concatenate([m[bad], b[bad]])
        whole = np.concatenate([left[bad], right[bad]])
    a, b, val = np.concatenate(done_a), np.concatenate(done_b), np.concatenate(done_v)
    order = np.argsort(a, kind="stable")
    tb = np.concatenate([a[order], b[order][-1:]])
    return tb, np.concatenate([[0.0], np.cumsum(val[order])])


def arc_lengths(kernel, table, t):
    """Arc length from the table's start to each parameter t (n,)."""
    tb, cum = table
    t = np.asarray(t, dtype=np.float64)
    k = np.clip(np.searchsorted(tb, t, side="right") - 1, 0, len(tb) - 2)
    half = 0.5 * (t - tb[k])
    mid = 0.5 * (t + tb[k])
    tq = (mid[:, None] + half[:, None] * _GL_X[None, :]).ravel()
    speed = np.linalg.norm(kernel.d(tq, 1)[1], axis=1).reshape(len(t), -1)
    return cum[k] + half * (speed @ _GL_W)


def parameters_at_lengths(kernel, table, s, tol, iters=20):
    """Parameters at arc lengths s from the table's start (monotone Newton on s(t))."""
    tb, cum = table
    s = np.asarray(s, dtype=np.float64)
    k = np.clip(np.searchsorted(cum, s, side="right") - 1, 0, len(tb) - 2)
    seg = np.maximum(cum[k + 1] - cum[k], 1e-300)
    t = tb[k] + (tb[k + 1] - tb[k]) * np.clip((s - cum[k]) / seg, 0.0, 1.0)
    lo, hi = tb[k], tb[k + 1]
    act = np.arange(len(s))
    for _ in range(iters):
        if not len(act):
            break
        ta = t[act]
        err = arc_lengths(kernel, table, ta) - s[act]
        speed = np.linalg.norm(kernel.d(ta, 1)[1], axis=1)
        nt = ta - err / np.maximum(speed, 1e-300)
        nt = np.clip(nt, lo[act], hi[act])
        t[act] = nt
        act = act[np.abs(err) > tol]
    return t
