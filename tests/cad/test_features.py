# SPDX-License-Identifier: LGPL-2.1-or-later
"""The geometry's feature-size pattern on generated shapes: thin walls, small holes, short
edges, narrow strips, a B-spline bump; off restores the user's spacing, a finer user pattern
keeps its own, node-count control still hits its target, the pattern's JSON form."""
import math

import numpy as np
import pytest
from scipy.spatial import cKDTree

FreeCAD = pytest.importorskip("FreeCAD")
import Part  # noqa: E402

import freecad_fuzzymesh as fm  # noqa: E402
from freecad_fuzzymesh.cad import features  # noqa: E402
from freecad_fuzzymesh.core import sizefield as sf  # noqa: E402
from freecad_fuzzymesh.mesher import build_field  # noqa: E402

V = FreeCAD.Vector


def field_of(shape, patterns, **kw):
    return build_field(patterns, shape=shape, feature_size=kw.pop("feature_size", True), **kw)


def edge_nodes(mesh, edge_index):
    kind, ent = mesh.stats["nodes_kind"], mesh.stats["nodes_entity"]
    return mesh.nodes[(kind == 1) & (ent == edge_index)]


# --------------------------------------------------------------------------- thin walls

@pytest.fixture(scope="module")
def thin_plate():
    return Part.makeBox(40, 30, 1.0)


def interior_cells(mesh, lo=(4, 4), hi=(36, 26), cell=2.0, band=(0.2, 0.8)):
    """Fraction of the (x, y) cells of the plate's inside that hold a node strictly inside
    the thickness (there is one only with two element layers or more)."""
    X = mesh.nodes
    mid = X[(X[:, 2] > band[0]) & (X[:, 2] < band[1])]
    nx, ny = int((hi[0] - lo[0]) / cell), int((hi[1] - lo[1]) / cell)
    hit = np.zeros((nx, ny), bool)
    i = np.floor((mid[:, 0] - lo[0]) / cell).astype(int)
    j = np.floor((mid[:, 1] - lo[1]) / cell).astype(int)
    ok = (i >= 0) & (i < nx) & (j >= 0) & (j < ny)
    hit[i[ok], j[ok]] = True
    return hit.mean()


def test_a_thin_plate_gets_two_element_layers_through_its_thickness(thin_plate):
    on = fm.mesh_shape(thin_plate, [fm.Uniform(5.0)])
    off = fm.mesh_shape(thin_plate, [fm.Uniform(5.0)], feature_size=False)
    print("cells with a node inside the thickness: on %.2f, off %.2f; nodes %d / %d"
          % (interior_cells(on), interior_cells(off), len(on.nodes), len(off.nodes)))
    assert interior_cells(on) >= 0.95
    assert interior_cells(off) == 0.0            # the old spacing: one sliver layer
    # the wall's field, t / (layers + 1/2), on the mid-plane and on both faces
    f = field_of(thin_plate, [fm.Uniform(5.0)])
    P = np.array([[20, 15, 0.5], [20, 15, 0.0], [20, 15, 1.0], [10, 7, 0.5]])
    assert np.all(f.spacing(P) <= 0.4 * (1 + 1e-9))
    four = field_of(thin_plate, [fm.Uniform(5.0)], feature_size=fm.FeatureSize(layers=4))
    assert np.all(four.spacing(P) <= 1 / 4.5 * (1 + 1e-9))
    assert on.stats["feature_reasons"]["wall thickness"][1] == pytest.approx(0.4, rel=1e-6)


def test_a_tube_wall_is_a_thin_wall():
    tube = Part.makeCylinder(10, 30).cut(Part.makeCylinder(9, 30))
    src = features.feature_sources(tube)
    wall = src.reason == sf.THICKNESS
    assert wall.any()
    assert np.median(src.h[wall]) == pytest.approx(1 / 2.5, rel=0.05)


# --------------------------------------------------------------------------- curvature

@pytest.mark.parametrize("per_radian", [2.0, 4.0])
def test_a_small_hole_gets_per_radian_segments_per_radian(per_radian):
    block = Part.makeBox(100, 100, 20).cut(Part.makeCylinder(1.0, 20, V(50, 50, 0)))
    m = fm.mesh_shape(block, [fm.Uniform(100 / 12.0)],
                      feature_size=fm.FeatureSize(per_radian=per_radian))
    rims = [i for i, e in enumerate(block.Edges)
            if isinstance(e.Curve, Part.Circle) and abs(e.Curve.Radius - 1.0) < 1e-9]
    assert len(rims) == 2
    for ei in rims:
        n = len(edge_nodes(m, ei)) + 1          # segments of the closed rim (its vertex too)
        per = n / (2 * math.pi)
        print("per_radian %g: %d segments round the hole, %.2f per radian" % (per_radian, n, per))
        assert 0.85 * per_radian <= per <= 1.35 * per_radian
    off = fm.mesh_shape(block, [fm.Uniform(100 / 12.0)], feature_size=False)
    assert len(edge_nodes(off, rims[0])) + 1 < 8


def test_a_rod_keeps_its_volume():
    rod = Part.makeCylinder(5, 200)
    on = fm.mesh_shape(rod, [fm.Uniform(rod.BoundBox.DiagonalLength / 25)])
    off = fm.mesh_shape(rod, [fm.Uniform(rod.BoundBox.DiagonalLength / 25)], feature_size=False)
    err_on, err_off = on.volume() / rod.Volume - 1, off.volume() / rod.Volume - 1
    print("rod volume error: on %+.3f %%, off %+.3f %%" % (100 * err_on, 100 * err_off))
    assert abs(err_on) < 0.01 < abs(err_off)


def bump_face(height=2.0, size=50.0, n=13):
    """A B-spline patch, flat but for a narrow bump in its middle."""
    poles = []
    for i in range(n):
        row = []
        for j in range(n):
            z = height if (i, j) == (n // 2, n // 2) else 0.0
            row.append(V(size * i / (n - 1), size * j / (n - 1), z))
        poles.append(row)
    s = Part.BSplineSurface()
    knots = [0.0] + [k / (n - 3) for k in range(1, n - 3)] + [1.0]
    mults = [4] + [1] * (n - 4) + [4]
    s.buildFromPolesMultsKnots(poles, mults, mults, knots, knots, False, False, 3, 3)
    return s.toShape()


def test_a_bspline_face_with_a_small_bump_is_fine_on_the_bump_only():
    face = bump_face()
    # the largest curvature on the bump, by FreeCAD on a fine parameter grid
    best = (0.0, None)
    for u in np.linspace(0.35, 0.65, 31):
        for v in np.linspace(0.35, 0.65, 31):
            k = max(abs(c) for c in face.curvatureAt(float(u), float(v)))
            if k > best[0]:
                best = (k, face.valueAt(float(u), float(v)))
    kmax, peak = best
    K = 2.0
    f = build_field([fm.Uniform(10.0)], shape=face, feature_size=fm.FeatureSize(per_radian=K),
                    kind="shell")
    h_peak = f.spacing(np.array([tuple(peak)]))[0]
    corner = f.spacing(np.array([[3.0, 3.0, 0.0]]))[0]
    print("bump: largest curvature %.3f, wanted %.3f, field %.3f; far corner %.3f"
          % (kmax, 1 / (K * kmax), h_peak, corner))
    assert h_peak <= 1.3 / (K * kmax)
    assert h_peak >= 0.5 / (K * kmax)
    assert corner > 3 * h_peak
    m = fm.mesh_shape(face, [fm.Uniform(10.0)], kind="shell",
                      feature_size=fm.FeatureSize(per_radian=K))
    d, _ = cKDTree(m.nodes).query(np.array([tuple(peak)]), k=2)
    assert d[0, 1] <= 2.0 / (K * kmax)
    assert "wall thickness" not in m.stats["feature_reasons"]


def test_a_bspline_ellipsoid_asks_for_the_curvature_it_has():
    """Semi-axes 30, 15, 10: the largest principal curvature is 30 / 10^2 = 0.3 (at the
    ends of the long axis).  The triangulation's facets fan out from the poles as needles,
    whose angles alone read up to 20 times that; the sources must not."""
    m = FreeCAD.Matrix()
    m.scale(3, 1.5, 1)
    shape = Part.makeSphere(10).transformGeometry(m).Solids[0]
    st = {}
    src = features.feature_sources(shape, thickness=False, gaps=False, stats=st)
    curved = src.select(src.reason == sf.FACE_CURVATURE)
    assert len(curved)
    finest = features.curvature_spacing(np.array([0.3]), features.PER_RADIAN,
                                        st["deviation"])[0]
    print("finest face-curvature source %.3f, the curvature 0.3 asks for %.3f"
          % (curved.h.min(), finest))
    assert curved.h.min() >= 0.95 * finest
    assert curved.h.min() <= 1.3 * finest   # the ends of the long axis are found


def revolved_tip():
    """A B-spline profile revolved about the axis it meets at both ends, at an angle: two
    conical tips, where the surface's curvature has no bound."""
    pts = [V(0, 0, 0), V(6, 0, 5), V(4, 0, 12), V(0, 0, 18)]
    c = Part.BSplineCurve()
    c.interpolate(pts)
    w = Part.Wire([c.toShape(), Part.makeLine(pts[-1], pts[0])])
    return Part.Face(w).revolve(V(0, 0, 0), V(0, 0, 1), 360).Solids[0]


def test_an_unbounded_curvature_asks_for_a_bounded_number_of_samples():
    st = {}
    src = features.feature_sources(revolved_tip(), stats=st)
    print("samples %d, sources %d, finest %.4g" % (st["samples"], len(src), src.h.min()))
    assert st["samples"] <= features.MAX_SAMPLES
    assert len(src) and np.all(np.isfinite(src.h)) and src.h.min() > 0


def test_sample_cells_never_exceed_their_cap():
    rng = np.random.default_rng(3)
    A = rng.uniform(0, 10, (500, 3))
    B, C = A + rng.uniform(-1, 1, (500, 3)), A + rng.uniform(-1, 1, (500, 3))
    cells = features._Cells(A, B, C, np.full(500, 1e-9), most=10_000)
    assert len(cells) <= 2 * 10_000
    # under the cap: the sizes asked for
    loose = features._Cells(A, B, C, np.full(500, 0.5), most=10 ** 9)
    plain = features._Cells(A, B, C, np.full(500, 0.5))
    assert len(loose) == len(plain) and np.array_equal(loose.size(), plain.size())


# --------------------------------------------------------------------------- short edges, strips

def test_an_edge_shorter_than_the_spacing_gets_its_length_near_it():
    base = Part.makeBox(60, 40, 10)
    step = Part.makeBox(1.5, 1.5, 1.5, V(30, 20, 10))
    shape = base.fuse(step).removeSplitter()
    short = [e for e in shape.Edges if abs(e.Length - 1.5) < 1e-9]
    assert short
    f = field_of(shape, [fm.Uniform(8.0)])
    for e in short:
        mid = e.valueAt(0.5 * (e.FirstParameter + e.LastParameter))
        assert f.spacing(np.array([tuple(mid)]))[0] <= 1.5 * (1 + 1e-9)
    m = fm.mesh_shape(shape, [fm.Uniform(8.0)])
    X = m.nodes
    near = np.linalg.norm(X - np.array([30.75, 20.75, 10.75]), axis=1) < 1.5
    d, _ = cKDTree(X).query(X[near], k=2)
    print("short edges: median node spacing near them %.2f (edge 1.5, base 8)"
          % np.median(d[:, 1]))
    assert np.median(d[:, 1]) <= 1.5


def test_a_strip_narrower_than_the_spacing():
    base = Part.makeBox(60, 20, 10)
    ledge = Part.makeBox(60, 10, 0.8, V(0, 0, 10))
    shape = base.fuse(ledge).removeSplitter()
    strips = [f for f in shape.Faces if abs(f.Area - 60 * 0.8) < 1e-6]
    assert strips
    src = features.feature_sources(shape)
    narrow = src.reason == sf.NARROW_FACE
    assert narrow.any() and src.h[narrow].min() == pytest.approx(0.8, rel=0.02)
    f = field_of(shape, [fm.Uniform(8.0)])
    strip = strips[0]
    P = np.array([tuple(strip.valueAt(u, v)) for u, v in
                  [(a, b) for a in np.linspace(*strip.ParameterRange[:2], 7)
                   for b in np.linspace(*strip.ParameterRange[2:], 3)]])
    assert np.all(f.spacing(P) <= 0.8 * 1.15)


@pytest.mark.parametrize("height", [0.1, 0.01])
def test_a_shoulder_a_thousandth_of_the_part_is_meshed_at_its_width(height):
    """A 0.1 mm step on a 170 mm part (6e-4 of its diagonal, a turned shoulder) asks for
    its own width; a 0.01 mm one (tolerance scale) for no less than the floor, diag / 2000."""
    base = Part.makeBox(100, 100, 100)
    step = Part.makeBox(100, 50, height, V(0, 0, 100))
    shape = base.fuse(step).removeSplitter()
    diag = shape.BoundBox.DiagonalLength
    assert any(abs(f.Area - 100 * height) < 1e-6 for f in shape.Faces)
    src = features.feature_sources(shape)
    narrow = src.reason == sf.NARROW_FACE
    floor = features.MIN_RELATIVE * diag
    assert features.MIN_RELATIVE == 5e-4 and narrow.any()
    assert src.h.min() >= floor * (1 - 1e-12)
    assert src.h[narrow].min() == pytest.approx(max(height, floor), rel=0.02)


# --------------------------------------------------------------------------- the combination

def test_switched_off_it_restores_the_users_spacing():
    plate = Part.makeBox(100, 40, 10).cut(Part.makeCylinder(5, 10, V(50, 20, 0)))
    off = field_of(plate, [fm.Uniform(4.0)], feature_size=False)
    P = np.random.default_rng(0).uniform((0, 0, 0), (100, 40, 10), (5000, 3))
    assert np.all(off.spacing(P) == 4.0)
    assert not off.bounds
    m = fm.mesh_shape(plate, [fm.Uniform(4.0)], feature_size=False)
    assert "feature_sources" not in m.stats
    on = fm.mesh_shape(plate, [fm.Uniform(4.0)])
    assert on.stats["feature_sources"] > 0 and len(on.nodes) > len(m.nodes)


def test_a_finer_user_hole_keeps_its_spacing():
    plate = Part.makeBox(100, 40, 10).cut(Part.makeCylinder(5, 10, V(50, 20, 0)))
    wall = [f for f in plate.Faces if isinstance(f.Surface, Part.Cylinder)][0]
    pats = [fm.Uniform(4.0), fm.Hole(wall, spacing=0.3, extent=6.0)]
    on = field_of(plate, pats)
    off = field_of(plate, pats, feature_size=False)
    a = np.linspace(0, 2 * np.pi, 50)
    P = np.column_stack([50 + 5.5 * np.cos(a), 20 + 5.5 * np.sin(a), np.full(50, 5.0)])
    assert np.allclose(on.spacing(P), off.spacing(P))     # the bound never coarsens ...
    Q = np.random.default_rng(1).uniform((0, 0, 0), (100, 40, 10), (20000, 3))
    assert np.all(on.spacing(Q) <= off.spacing(Q) + 1e-12)  # ... anywhere
    m = fm.mesh_shape(plate, pats)
    X = m.nodes
    rim = np.abs(np.hypot(X[:, 0] - 50, X[:, 1] - 20) - 5.0) < 0.6
    d, _ = cKDTree(X).query(X[rim], k=2)
    print("finer user hole: median spacing at the rim %.3f (0.3)" % np.median(d[:, 1]))
    assert np.median(d[:, 1]) == pytest.approx(0.3, rel=0.2)


def test_target_nodes_still_hits_its_target():
    plate = Part.makeBox(100, 40, 10).cut(Part.makeCylinder(5, 10, V(50, 20, 0)))
    m = fm.mesh_shape(plate, [fm.Uniform(4.0)], target_nodes=5000)
    print("target 5000: %d nodes" % len(m.nodes))
    assert len(m.nodes) == pytest.approx(5000, rel=0.05)


def test_a_shell_has_curvature_and_no_wall_thickness():
    cyl = Part.makeCylinder(3, 40)
    side = [f for f in cyl.Faces if isinstance(f.Surface, Part.Cylinder)]
    m = fm.mesh_shape(side, [fm.Uniform(5.0)], kind="shell")
    reasons = m.stats["feature_reasons"]
    assert "face curvature" in reasons and "wall thickness" not in reasons
    off = fm.mesh_shape(side, [fm.Uniform(5.0)], kind="shell", feature_size=False)
    assert len(m.nodes) > len(off.nodes)


# --------------------------------------------------------------------------- the pattern itself

def test_pattern_json_round_trip(tmp_path):
    p = fm.FeatureSize(layers=3, per_radian=1.5, gaps=False, min_spacing=0.05)
    d = p.to_dict()
    q = fm.pattern_from_dict(d)
    assert isinstance(q, fm.FeatureSize) and q.to_dict() == d
    path = str(tmp_path / "patterns.json")
    fm.save_patterns([fm.Uniform(4.0), p], path)
    back = fm.load_patterns(path)
    assert [type(x).__name__ for x in back] == ["Uniform", "FeatureSize"]
    assert back[1].settings() == p.settings()
    with pytest.raises(fm.InputError):
        fm.pattern_from_dict({"type": "FeatureSize", "layer": 2})
    with pytest.raises(fm.InputError):
        fm.FeatureSize(layers=0)
    with pytest.raises(fm.InputError):
        fm.FeatureSize().to_core()             # not measured on a shape yet


def test_bind_measures_once_when_asked_and_keeps_the_settings():
    box = Part.makeBox(10, 10, 10)
    p = fm.FeatureSize(per_radian=3)
    b = p.bind(box)
    assert b is not p and b.bound and not p.bound
    assert b.bind(box) is b
    assert b.stats == {}                         # measured when first asked for
    assert "wall thickness" in b.sources.summary()
    assert b.per_radian == 3 and b.stats["t_total"] > 0
    first = b.sources
    assert b.sources is first                    # once
