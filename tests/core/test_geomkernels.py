# SPDX-License-Identifier: LGPL-2.1-or-later
"""Curve and surface kernels (numpy alone): B-spline basis identities, the C kernel against
the numpy reference, derivatives against finite differences, closed-form inverses, Newton
projection, periodic branches, arc length, argument errors and a sanitizer run."""
import math
import os
import shutil
import subprocess
import sys
import textwrap

import numpy as np
import pytest
from hypothesis import given, settings, strategies as st

from freecad_fuzzymesh.core import geomkernels as gk
from freecad_fuzzymesh.errors import NativeError

ROOT = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))


def random_knots(rng, p, npol, clamped=True, repeat=True):
    """Flat knots of a degree-p B-spline with npol poles: sorted, some interior knots
    repeated up to p times, clamped (end multiplicity p + 1) or not."""
    m = npol + p + 1
    inner = m - 2 * (p + 1) if clamped else m
    vals = np.sort(rng.uniform(0.0, 3.0, max(inner, 0)))
    if repeat and inner >= 3:
        k = rng.integers(1, inner - 1)
        r = min(p - 1, inner - k - 1, 2)     # interior multiplicity at most p
        vals[k:k + r + 1] = vals[k]
    if clamped:
        return np.concatenate([[0.0] * (p + 1), vals, [3.0] * (p + 1)])
    return vals


def random_curve(rng, p, npol, dim=3, rational=False, clamped=True):
    U = random_knots(rng, p, npol, clamped)
    poles = rng.normal(size=(npol, dim))
    w = rng.uniform(0.5, 2.0, npol) if rational else None
    return gk.BSplineCurve(U, poles, p, w)


def random_surface(rng, p, q, nu, nv, rational=False):
    U, V = random_knots(rng, p, nu), random_knots(rng, q, nv)
    w = rng.uniform(0.5, 2.0, (nu, nv)) if rational else None
    return gk.BSplineSurface(U, V, rng.normal(size=(nu, nv, 3)), p, q, w)


# ------------------------------------------------------------------------ basis
@pytest.mark.parametrize("p", [0, 1, 2, 3, 5, 8, 11])
def test_basis_is_a_partition_of_unity(p):
    rng = np.random.default_rng(p)
    for clamped in (True, False):
        npol = p + 1 + 6
        U = random_knots(rng, p, npol, clamped)
        lo, hi = U[p], U[npol]
        t = np.concatenate([rng.uniform(lo, hi, 200), np.unique(U[p:npol + 1])])
        span, ders = gk.basis_ders(U, p, t, 2)
        assert np.all(ders[0] >= -1e-14)
        assert np.allclose(ders[0].sum(axis=1), 1.0, atol=1e-13)
        # derivatives of a partition of unity sum to zero
        assert np.allclose(ders[1].sum(axis=1), 0.0, atol=1e-9 * (1 + np.abs(ders[1]).max()))
        assert np.all(U[span] < U[span + 1])                       # a non-empty interval
        inner = (t > U[p]) & (t < U[npol])
        assert np.all((U[span] <= t) & (t < U[span + 1])
                      | ~inner)


@pytest.mark.parametrize("p", [1, 2, 3, 4, 7])
def test_basis_derivatives_match_finite_differences(p):
    rng = np.random.default_rng(10 + p)
    c = random_curve(rng, p, p + 8)
    lo, hi = c.bounds
    t = rng.uniform(lo, hi, 300)
    kn = np.unique(c.U)
    t = t[np.min(np.abs(t[:, None] - kn[None, :]), axis=1) > 1e-3]   # away from knots
    C, C1, C2 = c.d_numpy(t, 2)
    h = 1e-6
    Cp, C1p = c.d_numpy(t + h, 1)
    Cm, C1m = c.d_numpy(t - h, 1)
    assert np.allclose(C1, (Cp - Cm) / (2 * h), rtol=1e-6, atol=1e-6 * np.abs(C1).max())
    if p >= 2:
        assert np.allclose(C2, (C1p - C1m) / (2 * h), rtol=1e-5, atol=1e-5 * np.abs(C2).max())
    else:
        assert np.allclose(C2, 0.0)


# ------------------------------------------------------------------------ C against numpy
@pytest.mark.parametrize("rational", [False, True])
@pytest.mark.parametrize("p", [0, 1, 2, 3, 6, 9])
def test_c_curve_kernel_matches_numpy(p, rational):
    rng = np.random.default_rng(100 + p + 7 * rational)
    for dim in (2, 3):
        for clamped in (True, False):
            c = random_curve(rng, p, p + 7, dim, rational, clamped)
            lo, hi = c.U[p], c.U[-p - 1]
            t = np.concatenate([rng.uniform(lo, hi, 500), np.unique(c.U), [lo - 0.5, hi + 0.5]])
            for order in (0, 1, 2):
                a, b = c.d(t, order), c.d_numpy(t, order)
                for x, y in zip(a, b):
                    assert x.shape == (len(t), dim)
                    assert np.allclose(x, y, rtol=1e-11, atol=1e-11 * (1 + np.abs(y).max()))


@pytest.mark.parametrize("rational", [False, True])
@pytest.mark.parametrize("pq", [(1, 1), (1, 3), (2, 2), (3, 3), (8, 1), (5, 9)])
def test_c_surface_kernel_matches_numpy(pq, rational):
    p, q = pq
    rng = np.random.default_rng(200 + 10 * p + q + rational)
    s = random_surface(rng, p, q, p + 5, q + 4, rational)
    u = np.concatenate([rng.uniform(s.bounds[0], s.bounds[1], 300), np.unique(s.U)[:3]])
    v = np.concatenate([rng.uniform(s.bounds[2], s.bounds[3], 300), np.unique(s.V)[:3]])
    for order in (0, 1, 2):
        a, b = s.d(u, v, order), s.d_numpy(u, v, order)
        assert len(a) == len(b) == (1, 3, 6)[order]
        for x, y in zip(a, b):
            assert np.allclose(x, y, rtol=1e-11, atol=1e-11 * (1 + np.abs(y).max()))


def test_surface_derivatives_match_finite_differences():
    rng = np.random.default_rng(5)
    s = random_surface(rng, 3, 2, 7, 6, rational=True)
    u = rng.uniform(s.bounds[0] + 0.01, s.bounds[1] - 0.01, 200)
    v = rng.uniform(s.bounds[2] + 0.01, s.bounds[3] - 0.01, 200)
    ok = (np.min(np.abs(u[:, None] - np.unique(s.U)), axis=1) > 1e-3) & \
         (np.min(np.abs(v[:, None] - np.unique(s.V)), axis=1) > 1e-3)
    u, v = u[ok], v[ok]
    S, Su, Sv, Suu, Suv, Svv = s.d(u, v, 2)
    h = 1e-6
    _, up, vp = s.d(u + h, v, 1)
    _, um, vm = s.d(u - h, v, 1)
    _, up2, vp2 = s.d(u, v + h, 1)
    _, um2, vm2 = s.d(u, v - h, 1)
    scale = 1 + max(np.abs(Suu).max(), np.abs(Svv).max())
    assert np.allclose(Su, (s.points(u + h, v) - s.points(u - h, v)) / (2 * h), atol=1e-6 * scale)
    assert np.allclose(Suu, (up - um) / (2 * h), atol=1e-5 * scale)
    assert np.allclose(Suv, (vp - vm) / (2 * h), atol=1e-5 * scale)
    assert np.allclose(Suv, (up2 - um2) / (2 * h), atol=1e-5 * scale)
    assert np.allclose(Svv, (vp2 - vm2) / (2 * h), atol=1e-5 * scale)


def test_c_kernel_rejects_bad_arguments_and_survives_nan():
    c = gk.BSplineCurve(np.array([0, 0, 0, 1, 2, 2, 2.0]), np.eye(4, 3), 2)
    out = c.d(np.array([np.nan, np.inf, -np.inf, 0.5]), 2)
    assert np.isnan(out[0][0]).all() and np.isfinite(out[0][3]).all()
    bad = gk.BSplineCurve(np.array([0, 0, 0, 1, 2, 2, 2.0]), np.eye(4, 3), 2)
    bad.U = np.array([0, 0, 1, 0.5, 2, 2, 2.0])            # not sorted
    with pytest.raises(NativeError):
        bad.d(np.array([0.5]), 0)
    bad.U = np.array([0, 0, 0, 1, 2, 2.0])                 # wrong length
    with pytest.raises(NativeError):
        bad.d(np.array([0.5]), 0)
    with pytest.raises(NativeError):
        c.d(np.array([0.5]), 3)                            # order above 2
    assert c.d(np.zeros(0), 2)[2].shape == (0, 3)


# ------------------------------------------------------------------------ analytic kernels
def _frames(rng, left_handed):
    Q, _ = np.linalg.qr(rng.normal(size=(3, 3)))
    x, y = Q[:, 0], Q[:, 1]
    z = np.cross(x, y)
    return x, (-y if left_handed else y), z


@pytest.mark.parametrize("left", [False, True])
def test_elementary_inverses_and_derivatives(left):
    rng = np.random.default_rng(3 + left)
    o = rng.normal(size=3) * 10
    x, y, z = _frames(rng, left)
    kernels = [gk.Plane(o, x, y), gk.Cylinder(o, x, y, z, 2.5),
               gk.Cone(o, x, y, z, 1.5, 0.4), gk.Cone(o, x, y, z, 2.0, -0.3),
               gk.Cone(o, x, y, z, 0.0, 0.6), gk.Sphere(o, x, y, z, 3.0),
               gk.Torus(o, x, y, z, 5.0, 1.0), gk.Torus(o, x, y, z, 1.0, 3.0)]
    for k in kernels:
        n = 400
        u = rng.uniform(-1, 7, n)
        v = rng.uniform(-1.2, 1.2, n) if isinstance(k, gk.Sphere) else rng.uniform(-2, 2, n)
        if isinstance(k, gk.Cone):
            v = np.where(np.abs(k.r + v * k.sa) < 1e-3, v + 0.1, v)   # away from the apex
        S, Su, Sv, Suu, Suv, Svv = k.d(u, v, 2)
        h = 1e-6
        assert np.allclose(Su, (k.points(u + h, v) - k.points(u - h, v)) / (2 * h), atol=1e-6)
        assert np.allclose(Sv, (k.points(u, v + h) - k.points(u, v - h)) / (2 * h), atol=1e-6)
        assert np.allclose(Suu, (k.d(u + h, v, 1)[1] - k.d(u - h, v, 1)[1]) / (2 * h), atol=1e-5)
        assert np.allclose(Suv, (k.d(u, v + h, 1)[1] - k.d(u, v - h, 1)[1]) / (2 * h), atol=1e-5)
        assert np.allclose(Svv, (k.d(u, v + h, 1)[2] - k.d(u, v - h, 1)[2]) / (2 * h), atol=1e-5)
        # inverse of surface points: the same point again
        UV = k.invert(S)
        assert np.allclose(k.points(UV[:, 0], UV[:, 1]), S, atol=1e-12 * 20), k.kind
        # points off the surface: the residual is normal to the surface at the answer
        N = gk.unit_normals(Su, Sv)
        X = S + 0.05 * N
        UV = k.invert(X)
        Q, Qu, Qv = k.d(UV[:, 0], UV[:, 1], 1)
        r = X - Q
        assert np.abs(np.einsum("ij,ij->i", r, Qu)).max() < 1e-10 * 20
        assert np.abs(np.einsum("ij,ij->i", r, Qv)).max() < 1e-10 * 20
        assert np.linalg.norm(r, axis=1).max() <= 0.05 + 1e-12


def test_curve_kernels():
    rng = np.random.default_rng(8)
    o = rng.normal(size=3)
    x, y, _ = _frames(rng, False)
    for k in (gk.Line(o, x), gk.Circle(o, x, y, 2.0), gk.Ellipse(o, x, y, 3.0, 1.0),
              gk.Hyperbola(o, x, y, 2.0, 1.5), gk.Parabola(o, x, y, 0.7),
              gk.Line(o[:2], np.array([0.6, 0.8])), gk.Circle(o[:2], np.array([1.0, 0]),
                                                             np.array([0, -1.0]), 2.0)):
        t = rng.uniform(-1.5, 1.5, 300)
        C, C1, C2 = k.d(t, 2)
        h = 1e-6
        assert np.allclose(C1, (k.points(t + h) - k.points(t - h)) / (2 * h), atol=1e-6)
        assert np.allclose(C2, (k.d(t + h, 1)[1] - k.d(t - h, 1)[1]) / (2 * h), atol=1e-5)
        start = k.invert(C) if k.invert is not None else k.start(C)
        back = gk.newton_curve(k, C, start, 1e-13)
        assert np.allclose(k.points(back), C, atol=1e-11), k.kind


def test_offset_curves():
    rng = np.random.default_rng(9)
    base = random_curve(rng, 3, 8)
    lo, hi = base.bounds
    t = rng.uniform(lo, hi, 100)
    off = gk.OffsetCurve(base, 0.3, np.array([0.0, 0.0, 1.0]))
    P, P1 = off.d(t, 1)
    C, C1 = base.d(t, 1)
    n = np.cross(C1, [0.0, 0.0, 1.0])
    assert np.allclose(P, C + 0.3 * n / np.linalg.norm(n, axis=1)[:, None])
    h = 1e-6
    assert np.allclose(P1, (off.points(t + h) - off.points(t - h)) / (2 * h), atol=1e-5)
    flat = gk.OffsetCurve(random_curve(rng, 2, 5, dim=2), -0.2)
    Q, Q1 = flat.d(np.linspace(*flat.bounds, 9), 1)
    assert Q.shape == (9, 2)


def test_newton_projects_onto_a_bspline_surface():
    rng = np.random.default_rng(4)
    grid = np.stack(np.meshgrid(np.arange(6.0), np.arange(6.0), indexing="ij"), -1)
    poles = np.concatenate([grid, 0.4 * rng.normal(size=(6, 6, 1))], axis=2)
    s = gk.BSplineSurface(random_knots(rng, 3, 6, repeat=False), random_knots(rng, 3, 6, repeat=False),
                          poles, 3, 3)
    u = rng.uniform(s.bounds[0] + 0.3, s.bounds[1] - 0.3, 200)
    v = rng.uniform(s.bounds[2] + 0.3, s.bounds[3] - 0.3, 200)
    S, Su, Sv = s.d(u, v, 1)
    X = S + 0.01 * gk.unit_normals(Su, Sv)
    start = np.column_stack([u, v]) + rng.normal(scale=0.05, size=(200, 2))
    UV = gk.newton_surface(s, X, start, 1e-13)
    assert np.allclose(UV, np.column_stack([u, v]), atol=1e-8)


def test_periodic_bspline_reduces_its_parameters():
    rng = np.random.default_rng(6)
    c = random_curve(rng, 3, 9, clamped=False)
    first, length = c.U[3], c.U[-4] - c.U[3]
    c.period = (first, length)
    t = rng.uniform(first, first + length, 50)
    for k in (-2, 1, 3):
        assert np.allclose(c.points(t + k * length), c.points(t), atol=1e-12)


@settings(max_examples=200, deadline=None)
@given(st.floats(-1e3, 1e3), st.floats(-10, 10), st.floats(0.01, 6.28))
def test_wrap_lands_in_or_next_to_the_range(x, lo, width):
    period = 2 * math.pi
    hi = lo + width
    y = float(gk.wrap(np.array([x]), lo, hi, period)[0])
    k = (y - x) / period
    assert abs(k - round(k)) < 1e-6                         # shifted by whole periods
    dist = max(lo - y, y - hi, 0.0)
    for j in (-1, 1):                                        # no other branch is nearer
        alt = y + j * period
        assert dist <= max(lo - alt, alt - hi, 0.0) + 1e-9
    z = float(gk.unwrap(np.array([x]), y + 1.0, period)[0])
    assert abs(z - (y + 1.0)) <= 0.5 * period + 1e-9


def test_arc_length():
    c = gk.Circle(np.zeros(3), np.array([1.0, 0, 0]), np.array([0, 1.0, 0]), 2.0)
    table = gk.arc_length_table(c, np.linspace(0.3, 5.0, 17))
    assert abs(table[1][-1] - 2.0 * 4.7) < 1e-12
    t = np.array([0.3, 1.0, 2.5, 5.0])
    assert np.allclose(gk.arc_lengths(c, table, t), 2.0 * (t - 0.3), atol=1e-12)
    s = np.array([0.0, 1.0, 4.0, 9.4])
    assert np.allclose(gk.parameters_at_lengths(c, table, s, 1e-13), 0.3 + s / 2.0, atol=1e-12)
    rng = np.random.default_rng(2)
    b = random_curve(rng, 3, 10)
    tb = np.unique(np.concatenate([np.linspace(*b.bounds, 9), b.U]))
    tb = np.unique((tb[:-1, None] + np.diff(tb)[:, None] * np.linspace(0, 1, 4)).ravel())
    table = gk.arc_length_table(b, tb)
    dense = b.points(np.linspace(*b.bounds, 200001))
    assert abs(np.linalg.norm(np.diff(dense, axis=0), axis=1).sum() - table[1][-1]) < 1e-8
    s = np.linspace(0, table[1][-1], 11)
    back = gk.arc_lengths(b, table, gk.parameters_at_lengths(b, table, s, 1e-12))
    assert np.allclose(back, s, atol=1e-10)


# ------------------------------------------------------------------------ sanitizers
DRIVER = textwrap.dedent(r"""
    import sys
    import numpy as np
    sys.path.insert(0, %(root)r)
    from freecad_fuzzymesh.core import geomkernels as gk
    from freecad_fuzzymesh.errors import NativeError
    rng = np.random.default_rng(0)
    n = 0
    for p in (0, 1, 3, 8, 25):
        npol = p + 3
        U = np.array([0.0] * (p + 1) + [0.5] * (npol - p - 1) + [1.0] * (p + 1))
        for rational in (False, True):
            w = rng.uniform(0.5, 2, npol) if rational else None
            c = gk.BSplineCurve(U, rng.normal(size=(npol, 3)), p, w)
            t = np.concatenate([rng.uniform(-1, 2, 100), [np.nan, np.inf, -np.inf, 0, 1, 0.5]])
            for order in (0, 1, 2):
                c.d(t, order); n += 1
            s = gk.BSplineSurface(U, U, rng.normal(size=(npol, npol, 3)), p, p,
                                  rng.uniform(0.5, 2, (npol, npol)) if rational else None)
            for order in (0, 1, 2):
                s.d(t, t[::-1].copy(), order); n += 1
    c = gk.BSplineCurve(np.array([0, 0, 1, 1.0]), np.eye(2, 3), 1)
    for bad in (np.array([0, 1, 0, 1.0]), np.array([0, 0, 1.0]), np.array([np.nan, 0, 1, 1.0])):
        c.U = bad
        try:
            c.d(np.array([0.5]), 0); raise SystemExit("no NativeError")
        except NativeError:
            pass
    print("SANITIZED-RUN-OK", n)
""")


def _asan_runtime():
    cc = shutil.which("gcc")
    if not cc:
        return None
    path = subprocess.run([cc, "-print-file-name=libasan.so"], capture_output=True,
                          text=True).stdout.strip()
    return path if path and os.path.isabs(path) and os.path.exists(path) else None


@pytest.mark.skipif(_asan_runtime() is None, reason="gcc with libasan is needed")
def test_bspline_kernel_under_asan_and_ubsan(tmp_path):
    env = dict(os.environ)
    env.update({
        "FUZZYMESH_CC": shutil.which("gcc"),
        "FUZZYMESH_CFLAGS": "-fsanitize=address,undefined -fno-omit-frame-pointer "
                            "-fno-sanitize-recover=undefined -g",
        "FUZZYMESH_BUILD_DIR": str(tmp_path / "build"),
        "LD_PRELOAD": _asan_runtime(),
        "ASAN_OPTIONS": "detect_leaks=0:abort_on_error=0:halt_on_error=1",
        "UBSAN_OPTIONS": "print_stacktrace=1:halt_on_error=1",
    })
    res = subprocess.run([sys.executable, "-c", DRIVER % {"root": ROOT}], env=env,
                         capture_output=True, text=True, timeout=600)
    report = res.stdout[-3000:] + "\n" + res.stderr[-6000:]
    for marker in ("AddressSanitizer", "runtime error", "UndefinedBehaviorSanitizer"):
        assert marker not in res.stderr, report
    assert res.returncode == 0, report
    assert "SANITIZED-RUN-OK" in res.stdout, report
