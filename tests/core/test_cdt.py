# SPDX-License-Identifier: LGPL-2.1-or-later
"""Constrained Delaunay triangulation of plane domains (core/cdt + native/cdt2.c).

Every result is checked against invariants decided independently of the kernel: triangles
counter-clockwise and non-degenerate (exactly), each directed edge at most once, every
segment an edge, the area of the polygon with holes (compensated sums), no triangle
outside (centroids by an even-odd ray test), and the constrained Delaunay property (no
edge that is not a segment fails the in-circle test; exact rationals where floating point
is unsure).  Domains: lattices and co-circular points, scaled by 1e9 and 1e-9, holes,
strips narrower than the point spacing, a periodic face's rectangle with its seam twice, a
pole segment, random polygons (hypothesis).  The result is compared with the Python path
of tests/core/cdt_reference.py (the former Python path of cad/facemesh.py) where the triangulation is unique, the
error messages with what they claim, and the kernel with itself under sanitizers.
"""
import itertools
import math
import os
import shutil
import subprocess
import sys
import textwrap
from fractions import Fraction

import numpy as np
import pytest

from freecad_fuzzymesh.core import cdt
from freecad_fuzzymesh.core.delaunay import Delaunay2D
from freecad_fuzzymesh.errors import InputError, MemoryLimitError

hypothesis = pytest.importorskip("hypothesis")
from hypothesis import HealthCheck, example, given, settings, strategies as st  # noqa: E402

pytest.importorskip("scipy.spatial")   # the oracle's convex hull

ROOT = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))


# ---- independent checks ---------------------------------------------------------------

def _F(x):
    return Fraction(float(x))


def incircle_signs(P, a, b, c, d):
    """Sign of the in-circle determinant of (a, b, c) counter-clockwise and d, for arrays
    of indices: > 0 when d is strictly inside.  Floating point with a generous bound,
    exact rationals where the bound leaves the sign open."""
    A, B, C, D = P[a] - P[d], P[b] - P[d], P[c] - P[d], None
    la, lb, lc = (A ** 2).sum(1), (B ** 2).sum(1), (C ** 2).sum(1)
    m1 = B[:, 0] * C[:, 1] - B[:, 1] * C[:, 0]
    m2 = A[:, 0] * C[:, 1] - A[:, 1] * C[:, 0]
    m3 = A[:, 0] * B[:, 1] - A[:, 1] * B[:, 0]
    det = la * m1 - lb * m2 + lc * m3
    perm = (la * (np.abs(B[:, 0] * C[:, 1]) + np.abs(B[:, 1] * C[:, 0]))
            + lb * (np.abs(A[:, 0] * C[:, 1]) + np.abs(A[:, 1] * C[:, 0]))
            + lc * (np.abs(A[:, 0] * B[:, 1]) + np.abs(A[:, 1] * B[:, 0])))
    out = np.sign(det).astype(int)
    del D
    for i in np.flatnonzero(np.abs(det) <= 1e-10 * perm):
        q = [[_F(x) - _F(y) for x, y in zip(P[v], P[d[i]])] for v in (a[i], b[i], c[i])]
        rows = [(x, y, x * x + y * y) for x, y in q]
        (a1, a2, a3), (b1, b2, b3), (c1, c2, c3) = rows
        e = a1 * (b2 * c3 - b3 * c2) - a2 * (b1 * c3 - b3 * c1) + a3 * (b1 * c2 - b2 * c1)
        out[i] = (e > 0) - (e < 0)
    return out


def directed_edges(tris):
    t = np.asarray(tris, dtype=np.int64)
    return np.concatenate([t[:, [0, 1]], t[:, [1, 2]], t[:, [2, 0]]])


def edge_set(tris):
    e = directed_edges(tris)
    return {(min(a, b), max(a, b)) for a, b in e.tolist()}


def in_loops(q, loops):
    """Even-odd test of points q against closed polygons (lists of (k, 2) arrays)."""
    inside = np.zeros(len(q), dtype=bool)
    for L in loops:
        a, b = L, np.roll(L, -1, axis=0)
        for (x0, y0), (x1, y1) in zip(a.tolist(), b.tolist()):
            if y0 == y1:
                continue
            cond = (y0 > q[:, 1]) != (y1 > q[:, 1])
            xi = x0 + (q[:, 1] - y0) * (x1 - x0) / (y1 - y0)
            inside ^= cond & (q[:, 0] < xi)
    return inside


def in_loops_exact(q, loops):
    """``in_loops`` for points q given as (x, y) Fractions, in exact arithmetic."""
    out = []
    for qx, qy in q:
        inside = False
        for L in loops:
            P = [(_F(x), _F(y)) for x, y in L.tolist()]
            for (x0, y0), (x1, y1) in zip(P, P[1:] + P[:1]):
                if y0 != y1 and (y0 > qy) != (y1 > qy):
                    inside ^= qx < x0 + (qy - y0) * (x1 - x0) / (y1 - y0)
        out.append(inside)
    return np.array(out, dtype=bool)


def loops_area(loops):
    """Area of the outer loop minus the holes' (each loop's shoelace sum with fsum)."""
    out = []
    for k, L in enumerate(loops):
        x, y = L[:, 0].tolist(), L[:, 1].tolist()
        m = len(x)
        a = abs(math.fsum(x[i] * y[(i + 1) % m] - x[(i + 1) % m] * y[i] for i in range(m))) / 2
        out.append(a if k == 0 else -a)
    return math.fsum(out)


def loops_area_exact(loops):
    """The same in rationals."""
    out = Fraction(0)
    for k, L in enumerate(loops):
        X = [(_F(x), _F(y)) for x, y in L.tolist()]
        m = len(X)
        a = abs(sum((X[i][0] * X[(i + 1) % m][1] - X[(i + 1) % m][0] * X[i][1]
                     for i in range(m)), Fraction(0))) / 2
        out += a if k == 0 else -a
    return out


def loop_segments(loops, offset=0):
    segs = []
    for L in loops:
        m = len(L)
        segs += [(offset + i, offset + (i + 1) % m) for i in range(m)]
        offset += m
    return np.array(segs, dtype=np.int64).reshape(-1, 2)


def check(xy, tris, segs, dl_oracle, loops=None, area=None, delaunay=True, pieces=None):
    """The invariants of the module docstring; *pieces*: the edges that must be present
    (the segments, or their pieces after splits)."""
    tris = np.asarray(tris)
    assert tris.dtype == np.int32 and tris.ndim == 2 and tris.shape[1] == 3
    assert len(tris) > 0
    assert dl_oracle.check_orientation(xy, tris) == 0           # counter-clockwise, exact
    d = directed_edges(tris)
    key = d[:, 0] * len(xy) + d[:, 1]
    assert len(np.unique(key)) == len(key)                      # each directed edge once
    edges = edge_set(tris)
    want = {(min(a, b), max(a, b)) for a, b in np.asarray(
        segs if pieces is None else pieces).tolist()}
    assert want <= edges, sorted(want - edges)[:5]
    if area is None and loops is not None:
        area = loops_area(loops)
    if area is not None and len(tris) <= 5000:
        # exactly: the triangles tile the polygon with holes
        X = [(_F(x), _F(y)) for x, y in xy.tolist()]
        twice = sum(((X[b][0] - X[a][0]) * (X[c][1] - X[a][1])
                     - (X[b][1] - X[a][1]) * (X[c][0] - X[a][0]) for a, b, c in tris.tolist()),
                    Fraction(0))
        assert twice / 2 == (loops_area_exact(loops) if loops is not None else _F(area))
    elif area is not None:
        assert dl_oracle.measure_sum(xy, tris) == pytest.approx(area, rel=1e-11, abs=0)
    if loops is not None:
        cen = xy[tris].mean(axis=1)
        ins = in_loops(cen, loops)
        # the centroid of a sliver along the boundary may round across it: those the
        # floating-point test puts outside are decided on the exact centroid
        X = [(_F(x), _F(y)) for x, y in xy.tolist()]
        out = np.flatnonzero(~ins)
        exact = [tuple(sum((X[v][k] for v in tris[t]), Fraction(0)) / 3 for k in range(2))
                 for t in out.tolist()]
        assert in_loops_exact(exact, loops).all()
    if delaunay:
        # interior edges that are no segment are locally Delaunay
        tri_of = {}
        for i, (a, b, c) in enumerate(tris.tolist()):
            tri_of[(a, b)] = c
            tri_of[(b, c)] = a
            tri_of[(c, a)] = b
        A, B, C, D = [], [], [], []
        for (x, y), z in tri_of.items():
            if x < y and (y, x) in tri_of and (x, y) not in want:
                A.append(z); B.append(x); C.append(y); D.append(tri_of[(y, x)])
        if A:
            s = incircle_signs(xy, *(np.array(v) for v in (A, B, C, D)))
            assert (s <= 0).all(), "%d edges are not locally Delaunay" % int((s > 0).sum())
    return edges


def canon(tris):
    t = np.asarray(tris, dtype=np.int64)
    k = np.argmin(t, axis=1)
    t = t[np.arange(len(t))[:, None], (k[:, None] + np.arange(3)) % 3]
    return set(map(tuple, t.tolist()))


# ---- domains ---------------------------------------------------------------------------

def star(rng, k, r0, r1, centre=(0.0, 0.0)):
    """A simple polygon, counter-clockwise: k vertices at increasing angles (gaps below
    pi), radii in [r0, r1]."""
    while True:
        g = rng.uniform(1.0, 1.9, k)
        ang = np.cumsum(g) / g.sum() * 2 * math.pi + rng.uniform(0, 2 * math.pi)
        if (g / g.sum()).max() < 0.5:
            break
    r = rng.uniform(r0, r1, k)
    return np.c_[centre[0] + r * np.cos(ang), centre[1] + r * np.sin(ang)]


def edge_distance(L):
    """Smallest distance from the origin to the edges of polygon L."""
    a, b = L, np.roll(L, -1, axis=0)
    d = b - a
    t = np.clip(-(a * d).sum(1) / (d * d).sum(1), 0, 1)
    return float(np.linalg.norm(a + t[:, None] * d, axis=1).min())


def random_domain(rng, k_out=24, holes=1, n_inner=150):
    outer = star(rng, k_out, 0.6, 1.0)
    loops = [outer]
    if holes:
        r = 0.8 * min(edge_distance(outer), 0.6)
        loops.append(star(rng, int(rng.integers(3, 10)), 0.3 * r, r)[::-1])
    q = rng.uniform(-1, 1, (4 * n_inner, 2))
    q = q[in_loops(q, loops)][:n_inner]
    xy = np.vstack(loops + [q])
    return xy, loop_segments(loops), loops


def lattice_domain(k=12, hole=(4, 4, 8, 7)):
    """All integer points of [0, k]^2 outside an open lattice rectangle hole, with the
    outer square and the hole's boundary as walls through every lattice point on them."""
    def ring(x0, y0, x1, y1):
        pts = [(x, y0) for x in range(x0, x1)] + [(x1, y) for y in range(y0, y1)]
        pts += [(x, y1) for x in range(x1, x0, -1)] + [(x0, y) for y in range(y1, y0, -1)]
        return pts
    outer = ring(0, 0, k, k)
    hx0, hy0, hx1, hy1 = hole
    inner = ring(hx0, hy0, hx1, hy1)[::-1]
    taken = set(outer) | set(inner)
    rest = [(x, y) for x in range(k + 1) for y in range(k + 1) if (x, y) not in taken
            and not (hx0 < x < hx1 and hy0 < y < hy1)]
    loops = [np.array(outer, float), np.array(inner, float)]
    xy = np.vstack(loops + [np.array(rest, float)])
    return xy, loop_segments(loops), loops


def circle_domain(r=25):
    """The integer points of the circle x^2 + y^2 = r^2 (all exactly co-circular) as a
    convex polygon, with its centre and a co-circular inner ring."""
    pts = [(x, y) for x, y in itertools.product(range(-r, r + 1), repeat=2)
           if x * x + y * y == r * r]
    pts.sort(key=lambda p: math.atan2(p[1], p[0]))
    inner = [(x, y) for x, y in itertools.product(range(-5, 6), repeat=2) if x * x + y * y == 25]
    loop = np.array(pts, float)
    xy = np.vstack([loop, np.array(inner + [(0, 0)], float)])
    return xy, loop_segments([loop]), [loop]


# ---- Python reference (cad/facemesh.py) ------------------------------------------------

def python_reference(xy, segs, inner=(), restore=True):
    """Steps 3-5 of FaceMesher.mesh_face in Python, plus (when *restore*) Lawson flips to
    the constrained Delaunay triangulation with exact in-circle tests; None if its
    recovery fails."""
    import cdt_reference as ref
    tris, nbr = ref.triangulate(xy)
    tri = ref.Triangulation([tuple(q) for q in xy.tolist()], tris.tolist(), nbr.tolist())
    constrained = set()
    for a, b in np.asarray(segs).tolist():
        if not tri.recover(a, b):
            return None
        constrained.add((min(a, b), max(a, b)))
    if any(not tri.has_edge(*s) for s in constrained):
        return None
    if restore:
        changed = True
        while changed:
            changed = False
            for t in range(len(tri.t)):
                for k in range(3):
                    u = tri.n[t][k]
                    a, b, c = tri.t[t][k], tri.t[t][(k + 1) % 3], tri.t[t][(k + 2) % 3]
                    if u < 0 or (min(b, c), max(b, c)) in constrained:
                        continue
                    d = [v for v in tri.t[u] if v != b and v != c][0]
                    s = incircle_signs(xy, *(np.array([v]) for v in (a, b, c, d)))[0]
                    if s > 0 and tri.flip(t, k):
                        changed = True
    walls = constrained - {(min(a, b), max(a, b)) for a, b in inner}
    inside = ref.classify(tri, walls)
    ref.remove_boundary_slivers(tri, constrained, inside)
    return [t for t, ok in zip(tri.t, inside) if ok]


# ---- basic results -----------------------------------------------------------------------

def test_square_docstring_example(dl_oracle):
    sq = np.array([[0, 0], [1, 0], [1, 1], [0, 1], [0.4, 0.5]], float)
    tris, info = cdt.triangulate(sq, [[0, 1], [1, 2], [2, 3], [3, 0]])
    check(sq, tris, [[0, 1], [1, 2], [2, 3], [3, 0]], dl_oracle, loops=[sq[:4]])
    assert info["inside"] == len(tris) == 4
    assert info["segments_present"] == 4 and info["parity_conflicts"] == 0


@pytest.mark.parametrize("seed", range(6))
@pytest.mark.parametrize("scale", [1.0, 1e9, 1e-9])
def test_random_polygons_with_holes(seed, scale, dl_oracle):
    rng = np.random.default_rng(seed)
    xy, segs, loops = random_domain(rng, k_out=int(rng.integers(5, 40)), holes=seed % 3 != 0,
                                    n_inner=int(rng.integers(0, 300)))
    xy = xy * scale
    tris, info = cdt.triangulate(xy, segs)
    check(xy, tris, segs, dl_oracle, loops=[L * scale for L in loops])
    assert info["parity_conflicts"] == 0


def test_recovery_fallback_gives_the_same_triangulation(dl_oracle):
    """A flip budget of 0 sends every recovery to the retriangulation of the crossed
    triangles: the constrained Delaunay triangulation is unique here, so both agree."""
    flipped = cavities = 0
    for seed in range(8):
        rng = np.random.default_rng(100 + seed)
        xy, segs, loops = random_domain(rng, k_out=30, holes=1, n_inner=200)
        t1, i1 = cdt.triangulate(xy, segs)
        t2, i2 = cdt.triangulate(xy, segs, _flip_budget=0)
        check(xy, t2, segs, dl_oracle, loops=loops)
        assert canon(t1) == canon(t2)
        flipped += i1["segments_flipped"]
        cavities += i2["cavity_retriangulations"]
        assert i1["cavity_retriangulations"] == 0
    assert flipped > 0 and cavities == flipped


@pytest.mark.parametrize("scale", [1.0, 1e9, 1e-9])
def test_lattice_with_hole(scale, dl_oracle):
    xy, segs, loops = lattice_domain()
    xy = xy * scale
    tris, info = cdt.triangulate(xy, segs)
    check(xy, tris, segs, dl_oracle, loops=[L * scale for L in loops])
    assert info["sliver_flips"] == 0


def test_lattice_exact_scalings_give_the_same_triangles():
    xy, segs, _ = lattice_domain(k=15, hole=(3, 5, 9, 8))
    ref = canon(cdt.triangulate(xy, segs)[0])
    for s in (2.0 ** 30, 2.0 ** -30, 2.0 ** 200):
        assert canon(cdt.triangulate(xy * s, segs)[0]) == ref


@pytest.mark.parametrize("scale", [1.0, 1e9, 1e-9])
def test_co_circular_points(scale, dl_oracle):
    xy, segs, loops = circle_domain()
    xy = xy * scale
    tris, _ = cdt.triangulate(xy, segs)
    check(xy, tris, segs, dl_oracle, loops=[L * scale for L in loops])
    # the convex polygon without segments inside is the whole hull
    hull, _ = cdt.triangulate(xy, np.zeros((0, 2), int), classify=False)
    area, hull_area = dl_oracle.measures(xy, hull)
    assert area == pytest.approx(hull_area, rel=1e-12)


def test_internal_segments_are_kept_and_do_not_change_side(dl_oracle):
    rng = np.random.default_rng(4)
    sq = np.array([[0, 0], [1, 0], [1, 1], [0, 1]], float)
    # a rib's foot: a polyline from one corner across the face to another, and a loose one
    rib = np.c_[np.linspace(0.0, 1.0, 9)[1:-1], 0.5 + 0.3 * np.sin(np.linspace(0, 3, 9)[1:-1])]
    loose = np.array([[0.2, 0.15], [0.45, 0.2], [0.7, 0.12]])
    q = rng.uniform(0.02, 0.98, (120, 2))
    xy = np.vstack([sq, rib, loose, q])
    walls = [(0, 1), (1, 2), (2, 3), (3, 0)]
    chain = [0] + list(range(4, 4 + len(rib))) + [2]
    inner = list(zip(chain[:-1], chain[1:])) + [(11, 12), (12, 13)]
    segs = np.array(walls + inner)
    flags = np.r_[np.ones(4, bool), np.zeros(len(inner), bool)]
    tris, info = cdt.triangulate(xy, segs, walls=flags)
    check(xy, tris, segs, dl_oracle, loops=[sq], area=1.0)
    assert info["parity_conflicts"] == 0
    # the same segments all made walls: the chain closes no loop, so they do not close
    with pytest.raises(cdt.CDTInputError) as e:
        cdt.triangulate(xy, segs)
    assert e.value.kind == "open" and set(e.value.points) == {0, 2, 11, 13}


def test_duplicate_segments_count_once():
    sq = np.array([[0, 0], [1, 0], [1, 1], [0, 1], [0.5, 0.5]], float)
    segs = [[0, 1], [1, 2], [2, 3], [3, 0], [1, 0], [2, 1]]
    tris, info = cdt.triangulate(sq, segs)
    assert len(tris) == 4 and info["segments_present"] == 6
    # a wall given again as an internal edge is internal: the square is then open
    with pytest.raises(cdt.CDTInputError):
        cdt.triangulate(sq, segs, walls=[1, 1, 1, 1, 0, 1])


# ---- faces as the face mesher makes them --------------------------------------------------

@pytest.mark.parametrize("width", [1e-3, 1e-6])
def test_strip_narrower_than_the_spacing(width, dl_oracle):
    """Boundary points only: two long sides at spacing 0.05, one shifted by half of it, a
    width far below the spacing -- straight and bent into an arc."""
    n = 41
    x = np.linspace(0, 2, n)
    xs = np.r_[0, (x[:-1] + x[1:]) / 2, 2]
    for bend in (False, True):
        low = np.c_[x, np.zeros(n)]
        high = np.c_[xs[::-1], np.full(len(xs), width)]
        if bend:
            # radius R: the chords' sagitta (spacing^2 / 8 R) stays below the width
            R = 0.01 / width

            def arc(p):
                r = R + p[:, 1]
                return np.c_[r * np.cos(p[:, 0] / R), r * np.sin(p[:, 0] / R)]
            low, high = arc(low), arc(high)
        loop = np.vstack([low, high])
        segs = loop_segments([loop])
        tris, info = cdt.triangulate(loop, segs)
        check(loop, tris, segs, dl_oracle, loops=[loop])
        assert len(tris) == len(loop) - 2
        # with 3-D positions (the strip lying on a cylinder) the quality flips keep it valid
        xyz = np.c_[loop[:, 0], np.cos(loop[:, 1] * 50), np.sin(loop[:, 1] * 50)]
        tris3, _ = cdt.triangulate(loop, segs, xyz=xyz)
        check(loop, tris3, segs, dl_oracle, loops=[loop], delaunay=False)


def _cylinder_rectangle(nu=24, nv=6, rng=None):
    """(u, v) in [0, 2 pi] x [0, 1]: bottom and top edges, the seam at u = 0 and again at
    u = 2 pi (distinct points, equal 3-D positions), jittered interior points."""
    u = np.linspace(0, 2 * math.pi, nu + 1)
    v = np.linspace(0, 1, nv + 1)
    loop = np.vstack([np.c_[u[:-1], np.zeros(nu)], np.c_[np.full(nv, u[-1]), v[:-1]],
                      np.c_[u[::-1][:-1], np.ones(nu)], np.c_[np.zeros(nv), v[::-1][:-1]]])
    g = np.stack(np.meshgrid(u[1:-1], v[1:-1]), -1).reshape(-1, 2)
    g += (rng.random(g.shape) - 0.5) * 0.2 * np.array([u[1], v[1]])
    xy = np.vstack([loop, g])
    xyz = np.c_[np.cos(xy[:, 0]), np.sin(xy[:, 0]), xy[:, 1]]
    return xy, loop_segments([loop]), loop, xyz


def test_periodic_face_with_its_seam_twice(dl_oracle):
    xy, segs, loop, xyz = _cylinder_rectangle(rng=np.random.default_rng(2))
    xyz[:, 2] *= 3.0               # a taller cylinder: the scaled (u, v) is no isometry
    tris, info = cdt.triangulate(xy, segs, xyz=xyz)
    check(xy, tris, segs, dl_oracle, loops=[loop], delaunay=False)
    assert info["parity_conflicts"] == 0
    # no edge joins a seam point to its twin
    P = xyz[directed_edges(tris)]
    assert (np.linalg.norm(P[:, 0] - P[:, 1], axis=1) > 0).all()


def _min_angles(P, tris):
    from freecad_fuzzymesh.cad.facemesh import _min_angles as ma
    t = np.asarray(tris)
    return ma(P, t[:, 0], t[:, 1], t[:, 2])


def test_sphere_patch_with_a_pole_segment(dl_oracle):
    """(u, v) of a sphere from the equator (v = 0) to the pole (v = pi/2): the pole is a
    segment of 25 points that all stand for one vertex (equal xyz), the seam twice."""
    rng = np.random.default_rng(3)
    nu, nv = 24, 8
    u = np.linspace(0, 2 * math.pi, nu + 1)
    v = np.linspace(0, math.pi / 2, nv + 1)
    loop = np.vstack([np.c_[u[:-1], np.zeros(nu)], np.c_[np.full(nv, u[-1]), v[:-1]],
                      np.c_[u[::-1][:-1], np.full(nu, v[-1])], np.c_[np.zeros(nv), v[::-1][:-1]]])
    g = np.stack(np.meshgrid(u[1:-1], v[1:-1]), -1).reshape(-1, 2)
    g += (rng.random(g.shape) - 0.5) * 0.3 * np.array([u[1], v[1]])
    xy = np.vstack([loop, g])
    xyz = np.c_[np.cos(xy[:, 1]) * np.cos(xy[:, 0]), np.cos(xy[:, 1]) * np.sin(xy[:, 0]),
                np.sin(xy[:, 1])]
    pole = np.flatnonzero(xy[:, 1] == v[-1])
    xyz[pole] = [0.0, 0.0, 1.0]
    segs = loop_segments([loop])
    t0, _ = cdt.triangulate(xy, segs, improve=False)
    tris, info = cdt.triangulate(xy, segs, xyz=xyz)
    check(xy, tris, segs, dl_oracle, loops=[loop], delaunay=False)
    assert info["improve_flips"] > 0
    # edges between two pole copies are only the pole's own segments
    pole_set = set(pole.tolist())
    segset = {(min(a, b), max(a, b)) for a, b in segs.tolist()}
    for a, b in edge_set(tris):
        if a in pole_set and b in pole_set:
            assert (a, b) in segset
    # away from the pole (triangles with at most one pole corner) the flips do not lower
    # the smallest 3-D angle
    def off_pole(t):
        return t[np.isin(t, pole).sum(axis=1) <= 1]
    assert _min_angles(xyz, off_pole(tris)).min() >= _min_angles(xyz, off_pole(t0)).min() - 1e-12


def test_quality_flips_raise_the_smallest_angle_as_the_python_path_does(dl_oracle):
    """A sphere patch meshed in a parameter plane with a poor metric: the C flips and
    the Python reference (tests/core/cdt_reference.py) both raise the smallest 3-D angle; the C result is valid, keeps the
    walls, and is at least as good as the Python one to within a small margin."""
    import cdt_reference as ref
    rng = np.random.default_rng(8)
    xy, segs, loops = random_domain(rng, k_out=40, holes=1, n_inner=600)
    s = 1.3
    xyz = np.c_[np.cos(xy[:, 1] * s) * np.cos(xy[:, 0] * 2 * s),
                np.cos(xy[:, 1] * s) * np.sin(xy[:, 0] * 2 * s), np.sin(xy[:, 1] * s)]
    t0, _ = cdt.triangulate(xy, segs, improve=False)
    tris, info = cdt.triangulate(xy, segs, xyz=xyz)
    check(xy, tris, segs, dl_oracle, loops=loops, delaunay=False)
    assert info["improve_flips"] > 0 and 1 <= info["improve_passes"] <= 12
    a0, a1 = _min_angles(xyz, t0), _min_angles(xyz, tris)
    assert a1.min() >= a0.min() - 1e-12
    assert np.mean(a1) > np.mean(a0)
    # the Python flips from the same constrained triangulation
    full, _ = cdt.triangulate(xy, segs, improve=False, classify=False)
    pt = ref.Triangulation([tuple(q) for q in xy.tolist()], full.tolist(),
                           ref.neighbours(full, len(xy)).tolist())
    cons = {(min(a, b), max(a, b)) for a, b in segs.tolist()}
    inside = ref.classify(pt, cons)
    assert canon([t for t, ok in zip(pt.t, inside) if ok]) == canon(t0)
    ref.improve(xyz, pt, cons, inside, np.arange(len(xy)))
    py = np.array([t for t, ok in zip(pt.t, inside) if ok])
    ap = _min_angles(xyz, py)
    assert a1.min() >= ap.min() - math.radians(2.0)
    assert np.mean(a1) >= np.mean(ap) - math.radians(0.5)


def test_slivers_of_nearly_collinear_boundary_points(dl_oracle):
    """A straight wall subdivided by points a hair off its line: the slivers that fill the
    hairs are flipped away (their third side, inside)."""
    rng = np.random.default_rng(6)
    n = 30
    t = np.linspace(0, 1, n + 1)[:-1]
    bottom = np.c_[t, 1e-17 * rng.choice([-1, 1], n)]
    bottom[0] = 0
    loop = np.vstack([bottom, [[1, 0], [1, 1], [0, 1]]])
    q = rng.uniform(0.05, 0.95, (80, 2))
    xy = np.vstack([loop, q])
    segs = loop_segments([loop])
    tris, info = cdt.triangulate(xy, segs)
    check(xy, tris, segs, dl_oracle, loops=[loop], delaunay=False)
    P = xy[tris]
    area2 = ((P[:, 1, 0] - P[:, 0, 0]) * (P[:, 2, 1] - P[:, 0, 1])
             - (P[:, 1, 1] - P[:, 0, 1]) * (P[:, 2, 0] - P[:, 0, 0]))
    cons = {(min(a, b), max(a, b)) for a, b in segs.tolist()}
    for k, tr in enumerate(tris.tolist()):
        sides = sum((min(x, y), max(x, y)) in cons for x, y in zip(tr, tr[1:] + tr[:1]))
        if sides >= 2:
            l2 = max(((P[k, i] - P[k, i - 1]) ** 2).sum() for i in range(3))
            assert area2[k] > 1e-10 * l2


# ---- against the Python path -------------------------------------------------------------

@pytest.mark.parametrize("seed", range(10))
def test_same_inside_triangles_as_the_python_path(seed):
    """Random domains (unique constrained Delaunay triangulation): the Python recovery,
    flood fill and sliver flips of cad/facemesh.py, with Lawson flips to the constrained
    Delaunay triangulation added, give the same inside triangles."""
    rng = np.random.default_rng(200 + seed)
    xy, segs, loops = random_domain(rng, k_out=int(rng.integers(6, 30)), holes=seed % 2,
                                    n_inner=int(rng.integers(20, 250)))
    inner = []
    if seed % 3 == 0:
        # an internal segment between two interior points
        k = len(xy) - 2
        inner = [(k, k + 1)]
        segs = np.vstack([segs, inner])
        flags = np.r_[np.ones(len(segs) - 1, bool), False]
    else:
        flags = None
    try:
        ours, info = cdt.triangulate(xy, segs, walls=flags)
    except cdt.CDTInputError as e:   # the internal segment may cross a wall: then it must
        assert inner and e.kind == "crossing" and len(segs) - 1 in e.segments
        return
    ref = python_reference(xy, segs, inner=inner)
    assert ref is not None
    assert canon(ours) == canon(ref)
    if info["segments_flipped"] == 0:
        # nothing to recover: the Python path needs no Delaunay restoration either
        assert canon(python_reference(xy, segs, inner=inner, restore=False)) == canon(ours)


def test_python_path_without_recovery_flips_matches_exactly():
    """Boundary and interior points as the face mesher places them (interior at about the
    spacing from the boundary): Delaunay has every segment, and the two paths agree."""
    rng = np.random.default_rng(11)
    xy, segs, loop, _ = _cylinder_rectangle(nu=30, nv=10, rng=rng)
    ours, info = cdt.triangulate(xy, segs)
    assert info["segments_flipped"] == 0
    assert canon(ours) == canon(python_reference(xy, segs, restore=False))


# ---- property-based ---------------------------------------------------------------------

@st.composite
def star_domains(draw):
    k = draw(st.integers(3, 16))
    gaps = np.array(draw(st.lists(st.floats(1.0, 1.9), min_size=k, max_size=k)))
    phase = draw(st.floats(0, 2 * math.pi))
    radii = np.array(draw(st.lists(st.floats(0.5, 1.0), min_size=k, max_size=k)))
    ang = np.cumsum(gaps) / gaps.sum() * 2 * math.pi + phase
    outer = np.c_[radii * np.cos(ang), radii * np.sin(ang)]
    loops = [outer]
    if draw(st.booleans()):
        r = 0.8 * min(edge_distance(outer), 0.5)
        m = draw(st.integers(3, 8))
        hr = np.array(draw(st.lists(st.floats(0.3, 1.0), min_size=m, max_size=m))) * r
        ha = np.arange(m) * 2 * math.pi / m
        loops.append(np.c_[hr * np.cos(ha), hr * np.sin(ha)][::-1])
    pts = draw(st.lists(st.tuples(st.floats(-1, 1), st.floats(-1, 1)), max_size=40))
    q = np.array(pts, float).reshape(-1, 2)
    quantum = draw(st.sampled_from([0.0, 1 / 8, 1 / 32]))
    scale = draw(st.sampled_from([1.0, 1e9, 1e-9, 3.0]))
    if quantum:
        loops = [np.round(L / quantum) * quantum for L in loops]
        q = np.round(q / quantum) * quantum
    q = q[in_loops(q, loops)] if len(q) else q
    return [L * scale for L in loops], q * scale


def _exact_orient(a, b, c):
    a, b, c = ([_F(x) for x in p] for p in (a, b, c))
    d = (b[0] - a[0]) * (c[1] - a[1]) - (b[1] - a[1]) * (c[0] - a[0])
    return (d > 0) - (d < 0)


def _on_segment(p, a, b):
    if _exact_orient(a, b, p) != 0:
        return False
    return all(min(a[k], b[k]) <= p[k] <= max(a[k], b[k]) for k in range(2))


def _segments_meet(a, b, c, d):
    o1, o2 = _exact_orient(a, b, c), _exact_orient(a, b, d)
    o3, o4 = _exact_orient(c, d, a), _exact_orient(c, d, b)
    if o1 * o2 < 0 and o3 * o4 < 0:
        return True
    return any(_on_segment(p, x, y) for p, x, y in ((c, a, b), (d, a, b), (a, c, d), (b, c, d)))


def as_read(xy, *more):
    """*xy* (and the arrays *more*) as the kernel reads them, by the module docstring of
    ``cdt``: a coordinate under 2^-150 of the largest magnitude, rounded up to a power of two
    (the scale that brings it into [0.5, 1)), is zero.  The triangulation is exact for
    these points."""
    m = float(np.abs(xy).max())
    if m == 0.0:
        return (xy,) + more
    tiny = 2.0 ** (math.frexp(m)[1] - 150)
    return tuple(np.where(np.abs(a) < tiny, 0.0, a) for a in (xy,) + more)


# a point 2e-44 from another, whose x of 3.5e-46 is under the kernel's zero (point 8 is
# inside the circle of 5, 6, 7 by 1e-46 as given, outside once x is zero)
_NEAR_TWIN = ([np.array([[0.4119105658787508, 0.9112242784942943],
                         [-0.3393337189610588, 0.9406660550780267],
                         [-0.8987747791640891, 0.4384106480670182],
                         [-0.9501970624719626, -0.3116497111656824],
                         [-0.28491176987658395, -0.9585537456949362],
                         [0.9228926359241315, -0.3850573756688845],
                         [0.9303286669859279, 0.3667268348296679]])],
              np.array([[0.0, 0.0], [3.503246160812043e-46, 2.2420775429197073e-44]]))


# a point 1.2e-16 above the reflex vertex of a notch: the triangle between them and the
# notch's next vertex is a sliver whose rounded centroid falls outside the polygon
_NOTCH = ([np.array([[9.21476212e-01, 3.88434796e-01], [6.98236818e-01, 7.15866849e-01],
                     [3.65341024e-01, 9.30873749e-01], [-2.49306917e-02, 9.99689182e-01],
                     [-4.11287103e-01, 9.11505852e-01], [-7.33051872e-01, 6.80172738e-01],
                     [-9.39692621e-01, 3.42020143e-01], [-9.98756921e-01, -4.98458857e-02],
                     [-9.00968868e-01, -4.33883739e-01], [-6.61685838e-01, -7.49781203e-01],
                     [-3.18486650e-01, -9.47927346e-01], [7.47300936e-02, -9.97203797e-01],
                     [4.56210657e-01, -8.89871809e-01], [7.66044443e-01, -6.42787610e-01],
                     [5.00000000e-01, -1.22464680e-16]])],
          np.array([[0.0, 0.0], [0.5, 0.0]]))


@settings(max_examples=150, deadline=None,
          suppress_health_check=[HealthCheck.too_slow, HealthCheck.filter_too_much])
@given(dom=star_domains(), split=st.booleans())
@example(dom=_NEAR_TWIN, split=False)
@example(dom=_NOTCH, split=False)
def test_random_polygons_property(dom, split, dl_oracle):
    """Either a valid constrained Delaunay triangulation of the polygon with holes, or an
    error whose claim holds exactly (equal points, segments that meet, a point on a
    segment), both for the points as the kernel reads them."""
    loops, q = dom
    xy = np.vstack(loops + [q])
    if len(q) == 2 and np.array_equal(q, _NEAR_TWIN[1]):     # the example is what it says
        assert incircle_signs(xy, *(np.array([v]) for v in (5, 6, 7, 8)))[0] > 0
        assert incircle_signs(as_read(xy)[0], *(np.array([v]) for v in (5, 6, 7, 8)))[0] < 0
    given_xy = xy
    xy, *loops = as_read(xy, *loops)        # what the checks below read
    segs = loop_segments(loops)
    try:
        tris, info = cdt.triangulate(given_xy, segs, on_point="split" if split else "raise")
    except cdt.CDTInputError as e:
        if e.kind == "duplicate":
            # equal, or equal once components below 2^-150 of the largest are zero
            p, tiny = e.points, 2.0 ** -149 * np.abs(xy).max()
            assert len(p) >= 2 and all(np.all(np.abs(xy[p[i]] - xy[p[i + 1]]) < tiny)
                                       for i in range(0, len(p), 2))
        elif e.kind == "crossing":
            a, b, c, d = e.points
            assert _segments_meet(xy[a], xy[b], xy[c], xy[d])
        elif e.kind == "through":
            a, b, p = e.points
            assert not split and _on_segment(xy[p], xy[a], xy[b]) and p not in (a, b)
        else:
            raise
        return
    pieces = segs
    if split and info["splits"]:
        # the split points lie on their segments; the pieces are edges
        out = []
        by_seg = {}
        for s, p in info["splits"]:
            by_seg.setdefault(s, []).append(p)
        for s, (a, b) in enumerate(segs.tolist()):
            chain = [a] + by_seg.get(s, []) + [b]
            for p in by_seg.get(s, []):
                assert _on_segment(xy[p], xy[a], xy[b])
            out += list(zip(chain[:-1], chain[1:]))
        pieces = np.array(out)
    if len(q) == 2 and np.array_equal(q, _NOTCH[1]) and np.array_equal(loops[0], _NOTCH[0][0]):
        # the example is what it says: a centroid that rounds outside, exactly inside
        out = ~in_loops(xy[tris].mean(axis=1), loops)
        assert out.any()
        assert not in_loops_exact([(_F(0.0), _F(0.0))], [np.array([[1.0, 1.0], [2.0, 1.0],
                                                                   [2.0, 2.0]])])[0]
    check(xy, tris, segs, dl_oracle, loops=loops, pieces=pieces)
    assert info["parity_conflicts"] == 0


# ---- errors ------------------------------------------------------------------------------

SQUARE = np.array([[0, 0], [1, 0], [1, 1], [0, 1]], float)
SQ_SEGS = [[0, 1], [1, 2], [2, 3], [3, 0]]


def test_crossing_segments_are_named():
    xy = np.vstack([SQUARE, [[0.2, 0.2], [0.8, 0.8], [0.2, 0.8], [0.8, 0.2]]])
    segs = SQ_SEGS + [[4, 5], [6, 7]]
    with pytest.raises(cdt.CDTInputError) as e:
        cdt.triangulate(xy, segs, walls=[1, 1, 1, 1, 0, 0])
    msg = str(e.value)
    assert e.value.kind == "crossing" and set(e.value.segments) == {4, 5}
    assert "segment 5 (points 6-7)" in msg and "segment 4 (points 4-5)" in msg
    assert "crosses" in msg


def test_a_wall_crossing_an_internal_segment_is_named():
    xy = np.vstack([SQUARE, [[0.5, 0.5], [0.5, 0.5 + 1e-9]], [[1.5, 0.5]]])
    # a point outside, so that the internal segment 4-6 crosses wall 1-2
    with pytest.raises(cdt.CDTInputError) as e:
        cdt.triangulate(xy, SQ_SEGS + [[4, 6]], walls=[1, 1, 1, 1, 0])
    assert e.value.kind == "crossing" and set(e.value.segments) == {1, 4}
    assert "points 1-2" in str(e.value) and "points 4-6" in str(e.value)


def test_duplicate_points_are_named():
    xy = np.vstack([SQUARE, [[0.3, 0.3], [0.6, 0.6], [0.3, 0.3]]])
    with pytest.raises(cdt.CDTInputError) as e:
        cdt.triangulate(xy, SQ_SEGS)
    assert e.value.kind == "duplicate" and set(e.value.points) == {4, 6}
    assert "points 4 and 6" in str(e.value)


def test_segment_through_a_point_is_reported_or_split(dl_oracle):
    xy = np.vstack([SQUARE, [[0.5, 0.0], [0.25, 0.0]], [[0.4, 0.6]]])
    with pytest.raises(cdt.CDTInputError) as e:
        cdt.triangulate(xy, SQ_SEGS)
    assert e.value.kind == "through" and e.value.segments == (0,)
    assert e.value.points[2] in (4, 5)
    assert "segment 0 (points 0-1) passes through point" in str(e.value)
    tris, info = cdt.triangulate(xy, SQ_SEGS, on_point="split")
    assert info["splits"] == [(0, 5), (0, 4)]
    check(xy, tris, SQ_SEGS[1:] + [[0, 5], [5, 4], [4, 1]], dl_oracle, loops=[SQUARE])
    # also when the point is a corner of a triangle the walk enters (not a neighbour of a)
    rng = np.random.default_rng(1)
    xy2 = np.vstack([SQUARE, [[0.5, 0.5]], rng.uniform(0.05, 0.95, (60, 2))])
    segs2 = SQ_SEGS + [[0, 2]]
    with pytest.raises(cdt.CDTInputError) as e:
        cdt.triangulate(xy2, segs2, walls=[1, 1, 1, 1, 0])
    assert e.value.kind == "through" and e.value.points[2] == 4
    tris, info = cdt.triangulate(xy2, segs2, walls=[1, 1, 1, 1, 0], on_point="split")
    assert info["splits"] == [(4, 4)]
    check(xy2, tris, SQ_SEGS + [[0, 4], [4, 2]], dl_oracle, loops=[SQUARE], area=1.0)


def test_a_loop_of_two_segments_between_the_same_points_is_named():
    """A hole bounded by two curves that got only their end points: walls 4-5 and 5-4 are
    one edge, so the walls do not close (a triangle lost in silence otherwise)."""
    xy = np.vstack([SQUARE, [[0.3, 0.5], [0.7, 0.5]]])
    with pytest.raises(cdt.CDTInputError) as e:
        cdt.triangulate(xy, SQ_SEGS + [[4, 5], [5, 4]])
    assert e.value.kind == "open" and set(e.value.points) == {4, 5}
    assert e.value.segments == (4, 5)
    assert "walls 4 and 5 both join points 4 and 5" in str(e.value)


def test_loose_ends_that_nearly_meet_are_named():
    """A loop whose two ends miss each other by 2e-5 (a p-curve that ends within the
    model's tolerance of its vertex, not on it)."""
    xy = np.array([[0, 0], [6.28, 0], [6.28, 9], [2e-5, 9], [0, 9], [3, 4]], float)
    with pytest.raises(cdt.CDTInputError) as e:
        cdt.triangulate(xy, [[0, 1], [1, 2], [2, 3], [4, 0]])
    assert e.value.kind == "open" and set(e.value.points) == {3, 4}
    assert "points 3 and 4 are 2e-05 apart" in str(e.value)


def test_open_walls_name_their_ends():
    xy = np.vstack([SQUARE, [[0.5, 0.5]]])
    with pytest.raises(cdt.CDTInputError) as e:
        cdt.triangulate(xy, SQ_SEGS[:3])
    assert e.value.kind == "open" and set(e.value.points) == {0, 3}
    assert "0, 3" in str(e.value)


@pytest.mark.parametrize("bad", [np.nan, np.inf, -np.inf])
def test_non_finite_input(bad):
    xy = np.vstack([SQUARE, [[0.5, 0.5]]])
    xy[2, 1] = bad
    with pytest.raises(InputError, match="index 2"):
        cdt.triangulate(xy, SQ_SEGS)
    xyz = np.zeros((5, 3))
    xyz[4, 0] = bad
    with pytest.raises(InputError, match="xyz.*index 4"):
        cdt.triangulate(np.vstack([SQUARE, [[0.5, 0.5]]]), SQ_SEGS, xyz=xyz)


def test_malformed_segments():
    xy = np.vstack([SQUARE, [[0.5, 0.5]]])
    with pytest.raises(InputError, match="segment 4 .*out of range"):
        cdt.triangulate(xy, SQ_SEGS + [[2, 7]])
    with pytest.raises(InputError, match="segment 1 .*out of range"):
        cdt.triangulate(xy, [[0, 1], [-1, 2]])
    with pytest.raises(InputError, match="segment 2 joins point 3 to itself"):
        cdt.triangulate(xy, [[0, 1], [1, 2], [3, 3]])
    with pytest.raises(InputError, match="integer"):
        cdt.triangulate(xy, [[0, 1.5], [1, 2]])
    with pytest.raises(InputError, match="one flag a segment"):
        cdt.triangulate(xy, SQ_SEGS, walls=[True, False])
    with pytest.raises(InputError, match="on_point"):
        cdt.triangulate(xy, SQ_SEGS, on_point="ignore")
    with pytest.raises(InputError, match=r"\(n, 2\)"):
        cdt.triangulate(np.zeros((4, 3)), SQ_SEGS)


def test_degenerate_point_sets():
    line = np.c_[np.arange(5.0), np.zeros(5)]
    tris, info = cdt.triangulate(line, np.zeros((0, 2), int))
    assert tris.shape == (0, 3)
    with pytest.raises(cdt.CDTInputError, match="collinear"):
        cdt.triangulate(line, [[0, 1], [1, 2]], walls=[False, False])
    tris, _ = cdt.triangulate(np.zeros((0, 2)), np.zeros((0, 2), int))
    assert tris.shape == (0, 3)


def test_memory_cap(monkeypatch):
    rng = np.random.default_rng(0)
    xy, segs, _ = random_domain(rng, k_out=40, holes=1, n_inner=20000)
    xyz = np.c_[xy, np.zeros(len(xy))]
    _, info = cdt.triangulate(xy, segs, xyz=xyz)
    d = Delaunay2D(xy)
    d_peak = d.allocated_bytes(peak=True)
    del d
    if info["peak_bytes"] <= d_peak * 1.2:
        pytest.skip("the kernel's peak is not above the Delaunay kernel's here")
    cap = (d_peak * 1.1 + info["peak_bytes"]) / 2
    monkeypatch.setenv("FUZZYMESH_MEMORY_CAP_MB", str(cap / (1 << 20)))
    with pytest.raises(MemoryLimitError):
        cdt.triangulate(xy, segs, xyz=xyz)


def test_kernel_rejects_an_invalid_triangulation():
    """The C entry point checks what it is handed: a neighbour that does not point back,
    a clockwise triangle, an index out of range -- a status, not a crash."""
    xy = np.vstack([SQUARE, [[0.5, 0.5]]])
    tri, nbr = Delaunay2D(xy)._cells(True)
    kernel = cdt._lib().cdt

    def run(t, nb):
        t = np.ascontiguousarray(t, dtype=np.int32)
        nb = np.ascontiguousarray(nb, dtype=np.int32)
        out = np.empty_like(t)
        nout = np.zeros(1, np.int64)
        info, err = np.zeros(16, np.int64), np.zeros(8, np.int64)
        seg = np.array(SQ_SEGS, np.int32)
        wall = np.ones(4, np.uint8)
        dpar, ipar = np.array([1e-10, 1e-9]), np.array([0, 0, 0, -1, 1, 0], np.int64)
        st = kernel(xy.ctypes.data, len(xy), None, t.ctypes.data, nb.ctypes.data, len(t),
                    seg.ctypes.data, wall.ctypes.data, 4, dpar.ctypes.data, ipar.ctypes.data, 0,
                    out.ctypes.data, nout.ctypes.data, None, 0, info.ctypes.data,
                    err.ctypes.data)
        return st, err
    assert run(tri, nbr)[0] == 0
    bad = nbr.copy()
    bad[0, np.flatnonzero(bad[0] >= 0)[0]] = len(tri) + 5
    assert run(tri, bad)[0] == 16 and run(tri, bad)[1][0] == 4
    bad = nbr.copy()
    bad[bad == 1] = 2
    assert run(tri, bad)[0] == 16
    flipped = tri[:, [0, 2, 1]]
    assert run(flipped, nbr)[0] == 16
    oob = tri.copy()
    oob[1, 1] = 99
    assert run(oob, nbr)[0] == 16


# ---- sanitizers -------------------------------------------------------------------------

SAN_FLAGS = ("-fsanitize=address,undefined -fno-omit-frame-pointer "
             "-fno-sanitize-recover=undefined -g")

SAN_DRIVER = textwrap.dedent(r"""
    import sys
    import numpy as np
    sys.path.insert(0, %(root)r)
    sys.path.insert(0, %(tests)r)
    import test_cdt as T
    from freecad_fuzzymesh.core import cdt

    runs = 0
    def go(xy, segs, **kw):
        global runs
        runs += 1
        try:
            return cdt.triangulate(xy, segs, **kw)
        except cdt.CDTInputError:
            return None
    for seed in range(6):
        rng = np.random.default_rng(seed)
        xy, segs, _ = T.random_domain(rng, k_out=30, holes=1, n_inner=300)
        xyz = np.c_[xy, (xy ** 2).sum(1)]
        for s in (1.0, 1e9, 1e-9):
            go(xy * s, segs, xyz=xyz)
            go(xy * s, segs, _flip_budget=0)
            go(xy * s, segs, _flip_budget=3, on_point="split")
    for dom in (T.lattice_domain(), T.circle_domain()):
        xy, segs, _ = dom
        go(xy, segs, xyz=np.c_[xy, np.sin(xy[:, 0])])
        go(xy, segs, classify=False, _flip_budget=0)
        # every lattice diagonal as an internal segment: points on segments everywhere
        k = len(xy)
        go(xy, np.vstack([segs, [[0, k - 1]]]), walls=np.r_[np.ones(len(segs), bool), False],
           on_point="split")
        go(xy, np.vstack([segs, [[0, k - 1]]]), walls=np.r_[np.ones(len(segs), bool), False])
    xy, segs, loop, xyz = T._cylinder_rectangle(rng=np.random.default_rng(0))
    go(xy, segs, xyz=xyz)
    for w in (1e-3, 1e-9):
        x = np.linspace(0, 2, 41)
        loop = np.vstack([np.c_[x, np.zeros(41)], np.c_[x[::-1][:-1] - 0.025, np.full(40, w)]])
        go(loop, T.loop_segments([loop]), xyz=np.c_[loop, loop[:, 0] ** 2])
    sq = T.SQUARE
    go(np.vstack([sq, [[0.2, 0.2], [0.8, 0.8], [0.2, 0.8], [0.8, 0.2]]]),
       T.SQ_SEGS + [[4, 5], [6, 7]], walls=[1, 1, 1, 1, 0, 0])
    go(np.vstack([sq, [[0.5, 0.0]]]), T.SQ_SEGS)
    go(np.vstack([sq, [[0.5, 0.0]]]), T.SQ_SEGS, on_point="split")
    print("SANITIZED-RUN-OK", runs)
""")


def _asan_runtime():
    cc = shutil.which("gcc")
    if not cc:
        return None
    path = subprocess.run([cc, "-print-file-name=libasan.so"], capture_output=True,
                          text=True).stdout.strip()
    return path if path and os.path.isabs(path) and os.path.exists(path) else None


@pytest.mark.skipif(_asan_runtime() is None, reason="gcc with libasan is needed")
def test_kernel_under_asan_and_ubsan(tmp_path):
    env = dict(os.environ)
    env.update({
        "FUZZYMESH_CC": shutil.which("gcc"),
        "FUZZYMESH_CFLAGS": SAN_FLAGS,
        "FUZZYMESH_BUILD_DIR": str(tmp_path / "build"),
        "LD_PRELOAD": _asan_runtime(),
        "ASAN_OPTIONS": "detect_leaks=0:abort_on_error=0:halt_on_error=1",
        "UBSAN_OPTIONS": "print_stacktrace=1:halt_on_error=1",
        "PYTHONHASHSEED": "0",
    })
    env.pop("FUZZYMESH_MEMORY_CAP_MB", None)
    code = SAN_DRIVER % {"root": ROOT, "tests": os.path.dirname(os.path.abspath(__file__))}
    res = subprocess.run([sys.executable, "-c", code], env=env, capture_output=True, text=True,
                         timeout=900)
    report = res.stdout[-3000:] + "\n" + res.stderr[-6000:]
    assert any(f.startswith("libfm_cdt2") for f in os.listdir(str(tmp_path / "build"))), report
    for marker in ("AddressSanitizer", "runtime error", "UndefinedBehaviorSanitizer",
                   "LeakSanitizer"):
        assert marker not in res.stderr, report
    assert res.returncode == 0, report
    assert "SANITIZED-RUN-OK" in res.stdout, report
