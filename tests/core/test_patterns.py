# SPDX-License-Identifier: LGPL-2.1-or-later
"""Numeric node patterns and their anchors (paper, section 3.2)."""
import json
import math

import numpy as np
import pytest
from hypothesis import given, settings, strategies as st

from freecad_fuzzymesh.core import patterns as cp
from freecad_fuzzymesh.errors import FuzzyMeshError, GeometryError, InputError
import freecad_fuzzymesh as fm

RNG = np.random.default_rng(7)


def brute_segment(P, a, b, n=20001):
    t = np.linspace(0, 1, n)
    S = a + t[:, None] * (b - a)
    return np.array([np.min(np.linalg.norm(S - p, axis=1)) for p in P])


def test_point_segment_polyline_distance():
    P = RNG.uniform(-5, 5, (200, 3))
    assert np.allclose(cp.Point((1, 2, 3)).distance(P), np.linalg.norm(P - [1, 2, 3], axis=1))
    a, b = np.array([0.0, 0, 0]), np.array([3.0, 1, -1])
    assert np.allclose(cp.Segment(a, b).distance(P), brute_segment(P, a, b), atol=2e-3)
    V = np.array([[0, 0, 0], [2, 0, 0], [2, 2, 0], [0, 2, 1]], float)
    pl = cp.Polyline(V)
    ref = np.min([brute_segment(P, V[i], V[i + 1]) for i in range(3)], axis=0)
    assert np.allclose(pl.distance(P), ref, atol=2e-3)
    assert pl.length() == pytest.approx(2 + 2 + math.sqrt(5))


def test_circle_and_tube_distance():
    c = cp.Circle((1, 1, 1), (0, 0, 2), 2.0)
    t = np.linspace(0, 2 * np.pi, 20000, endpoint=False)
    C = np.column_stack([1 + 2 * np.cos(t), 1 + 2 * np.sin(t), np.ones_like(t)])
    P = RNG.uniform(-4, 6, (100, 3))
    ref = np.array([np.min(np.linalg.norm(C - p, axis=1)) for p in P])
    assert np.allclose(c.distance(P), ref, atol=1e-3)
    tube = cp.Circle((0, 0, 0), (0, 0, 1), 5.0, half_length=5.0)
    assert tube.distance(np.array([[7.0, 0, 3.0]]))[0] == pytest.approx(2.0)
    assert tube.distance(np.array([[5.0, 0, 8.0]]))[0] == pytest.approx(3.0)
    lo, hi = tube.bbox()
    assert np.allclose(lo, [-5, -5, -5]) and np.allclose(hi, [5, 5, 5])


def test_zone_distances_are_zero_inside():
    box = cp.Box((0, 0, 0), (2, 3, 4))
    assert box.distance(np.array([[1, 1, 1], [3, 3, 4], [-1, -1, -1.0]])) == pytest.approx(
        [0, 1, math.sqrt(3)])
    sph = cp.Sphere((0, 0, 0), 2)
    assert sph.distance(np.array([[1, 0, 0], [0, 3, 0.0]])) == pytest.approx([0, 1])
    cyl = cp.Cylinder((0, 0, 0), (0, 0, 1), 1.0, 2.0)
    assert cyl.distance(np.array([[0.5, 0, 1], [2, 0, 0], [0, 0, 3], [2, 0, 3.0]])) == \
        pytest.approx([0, 1, 1, math.sqrt(2)])


def test_sampled_face_plane():
    V = np.array([[0, 0, 0], [10, 0, 0], [10, 10, 0], [0, 10, 0]], float)
    T = np.array([[0, 1, 2], [0, 2, 3]])
    # refine so the samples are small, as cad.anchors does
    fine = cp.SampledFace.from_triangulation(*_refined(V, T, 0.5))
    P = np.column_stack([RNG.uniform(1, 9, 50), RNG.uniform(1, 9, 50), RNG.uniform(-3, 3, 50)])
    assert np.allclose(fine.distance(P), np.abs(P[:, 2]), atol=1e-9)
    out = fine.distance(np.array([[13.0, 5, 4]]))[0]
    assert 5.0 - 0.5 <= out <= 5.0 + 1e-9


def _refined(V, T, size):
    # 1 -> 4 splits, conforming enough for sampling
    for _ in range(8):
        A, B, C = V[T[:, 0]], V[T[:, 1]], V[T[:, 2]]
        if np.max(np.linalg.norm(B - A, axis=1)) <= size:
            break
        ab, bc, ca = (A + B) / 2, (B + C) / 2, (C + A) / 2
        n = len(T)
        V = np.vstack([A, B, C, ab, bc, ca])
        i = np.arange(n)
        a, b, c, x, y, z = i, i + n, i + 2 * n, i + 3 * n, i + 4 * n, i + 5 * n
        T = np.vstack([np.column_stack(t) for t in ((a, x, z), (x, b, y), (z, y, c), (x, y, z))])
    return V, T


ANCHORS = [cp.Point((0, 0, 0)), cp.Segment((0, 0, 0), (3, 0, 1)),
           cp.Polyline([[0, 0, 0], [1, 1, 0], [2, 0, 3]]), cp.Circle((0, 0, 0), (1, 1, 0), 2),
           cp.Circle((0, 0, 0), (0, 0, 1), 2, 1.5), cp.Box((0, 0, 0), (1, 2, 3)),
           cp.Sphere((1, 1, 1), 1.5), cp.Cylinder((0, 0, 0), (0, 1, 0), 1, 2)]


@settings(max_examples=40, deadline=None)
@given(st.integers(0, len(ANCHORS) - 1),
       st.lists(st.floats(-6, 6), min_size=6, max_size=6))
def test_anchor_distance_is_one_lipschitz_and_bbox_holds_the_zero_set(k, xy):
    a = ANCHORS[k]
    P = np.array([xy[:3], xy[3:]], float)
    d = a.distance(P)
    assert np.all(d >= 0)
    assert abs(d[0] - d[1]) <= np.linalg.norm(P[0] - P[1]) + 1e-9
    lo, hi = a.bbox()
    Q = RNG.uniform(lo - 1, hi + 1, (300, 3))
    zero = a.distance(Q) <= 1e-12
    assert np.all((Q[zero] >= lo - 1e-9) & (Q[zero] <= hi + 1e-9))


def test_anchor_dict_round_trip():
    for a in ANCHORS + [cp.SampledFace([[0, 0, 0], [1, 0, 0]], [[0, 0, 1], [0, 0, 1]],
                                       radii=[0.5, 0.5])]:
        d = json.loads(json.dumps(a.to_dict()))
        b = cp.anchor_from_dict(d)
        P = RNG.uniform(-3, 3, (50, 3))
        assert np.allclose(a.distance(P), b.distance(P))


@pytest.mark.parametrize("law", cp.GRADING_LAWS)
def test_membership_and_law(law):
    p = cp.GradedCore(cp.Point((0, 0, 0)), 0.5, 10.0, core=1.0, grading=law,
                      outer_spacing=4.0)
    d = np.linspace(0, 12, 1201)
    mu, h = p.law_of_distance(d)
    assert np.all((mu >= 0) & (mu <= 1))
    assert np.all(mu[d <= 1.0] == 1) and np.all(h[d <= 1.0] == 0.5)
    assert np.all(mu[d >= 10.0] == 0) and np.allclose(h[d >= 10.0], 4.0)
    assert np.all(np.diff(mu) <= 1e-15) and np.all(np.diff(h) >= -1e-15)
    # mu is the normalised density
    inner = (d > 1) & (d < 10)
    assert np.allclose(mu[inner], (1 / h[inner] - 1 / 4.0) / (1 / 0.5 - 1 / 4.0))


def test_equal_core_and_outer_spacing_gives_linear_membership():
    p = cp.GradedCore(cp.Point((0, 0, 0)), 2.0, 10.0, outer_spacing=2.0)
    mu, h = p.law_of_distance(np.array([0.0, 5.0, 10.0]))
    assert np.allclose(mu, [1, 0.5, 0]) and np.allclose(h, 2.0)


def test_coarsening_pattern_has_membership_in_range():
    p = cp.GradedCore(cp.Point((0, 0, 0)), 8.0, 10.0, outer_spacing=2.0)
    mu, h = p.law_of_distance(np.linspace(0, 11, 100))
    assert np.all((mu >= 0) & (mu <= 1)) and mu[0] == 1 and mu[-1] == 0


def test_sharp_region():
    p = cp.GradedCore(cp.Box((0, 0, 0), (1, 1, 1)), 0.3, 0.0, kind="region", outer_spacing=2)
    mu, h = p.law_of_distance(p.anchor.distance(np.array([[0.5, 0.5, 0.5], [1.2, 0.5, 0.5]])))
    assert list(mu) == [1.0, 0.0] and list(h) == [0.3, 2.0]


@pytest.mark.parametrize("bad", [0, -1, float("nan"), "x", None])
def test_bad_spacing(bad):
    with pytest.raises(InputError, match="spacing"):
        cp.UniformCore(bad)
    with pytest.raises(InputError):
        fm.Corner((0, 0, 0), bad, 5.0)


def test_bad_inputs_name_problem_and_fix():
    with pytest.raises(InputError, match="extent .* smaller than the core"):
        cp.GradedCore(cp.Point((0, 0, 0)), 1.0, 2.0, core=3.0)
    with pytest.raises(InputError, match="smaller than the core"):
        fm.CrackTip((0, 0, 0), 0.1, 1.0, core=2.0)
    with pytest.raises(InputError, match="grading law"):
        fm.Corner((0, 0, 0), 1.0, 5.0, grading="cubic")
    with pytest.raises(GeometryError, match="circular rim edge"):
        fm.Hole([[0, 0, 0], [10, 0, 0]], 0.5, 10.0)
    with pytest.raises(GeometryError, match="Hole"):
        cp.HoleCore(cp.Point((0, 0, 0)), 0.5, 10.0)
    with pytest.raises(GeometryError, match="crack"):
        fm.CrackTip(cp.Sphere((0, 0, 0), 1), 0.5, 10.0)
    with pytest.raises(GeometryError):
        cp.Box((1, 1, 1), (0, 0, 0))
    with pytest.raises(GeometryError, match="zero length"):
        cp.Segment((1, 1, 1), (1, 1, 1))
    with pytest.raises(InputError, match="spokes"):
        fm.CrackTip((0, 0, 0), 0.5, 10.0, spokes=2)
    with pytest.raises(InputError, match="positive"):
        fm.Corner((0, 0, 0), 1.0, 0.0)
    with pytest.raises(InputError, match="outer spacing"):
        cp.HoleCore(cp.Circle((0, 0, 0), (0, 0, 1), 1), 0.5, 5).membership(np.zeros((1, 3)))
    assert issubclass(GeometryError, FuzzyMeshError)


def _min_pair_ratio(X, h):
    from scipy.spatial import cKDTree
    pairs = cKDTree(X).query_pairs(h.max(), output_type="ndarray")
    d = np.linalg.norm(X[pairs[:, 0]] - X[pairs[:, 1]], axis=1)
    return np.min(d / np.minimum(h[pairs[:, 0]], h[pairs[:, 1]]))


def test_hole_rings_follow_the_law():
    p = cp.HoleCore(cp.Circle((0, 0, 0), (0, 0, 1), 3.0), 0.5, 8.0,
                    outer_spacing=3.0).resolved(3.0)
    X = p.layout()
    d = p.anchor.distance(X)
    assert np.all(d > 0) and np.all(d < 8.0)
    assert np.allclose(X[:, 2], 0)
    assert _min_pair_ratio(X, p.spacing(X)) > 0.7
    tube = cp.HoleCore(cp.Circle((0, 0, 0), (0, 0, 1), 3.0, 2.0), 0.5, 4.0, outer_spacing=2.0)
    Y = tube.layout()
    assert Y[:, 2].min() == pytest.approx(-2) and Y[:, 2].max() == pytest.approx(2)
    assert _min_pair_ratio(Y, tube.spacing(Y)) > 0.7


def test_rosette_point_plane_and_front():
    p = cp.CrackTipCore(cp.Point((1, 2, 3)), 0.2, 3.0, outer_spacing=1.0, normal=(0, 0, 1))
    X = p.layout()
    assert np.allclose(X[0], [1, 2, 3]) and np.allclose(X[:, 2], 3)
    r = np.linalg.norm(X[1:9] - X[0], axis=1)
    assert np.allclose(r, p.first_ring())                # first ring: 8 spokes
    assert np.linalg.norm(X[1] - X[2]) == pytest.approx(p.spacing(X[1:2])[0], rel=1e-3)
    assert _min_pair_ratio(X, p.spacing(X)) > 0.7
    s = cp.CrackTipCore(cp.Point((0, 0, 0)), 0.2, 2.0, outer_spacing=1.0).layout()
    assert _min_pair_ratio(s, cp.CrackTipCore(cp.Point((0, 0, 0)), 0.2, 2.0,
                                              outer_spacing=1.0).spacing(s)) > 0.6
    f = cp.CrackTipCore(cp.Segment((0, 0, 0), (4, 0, 0)), 0.25, 2.0, outer_spacing=1.0)
    F = f.layout()
    assert np.all(f.anchor.distance(F) < 2.0)
    assert _min_pair_ratio(F, f.spacing(F)) > 0.7


def test_public_patterns_numeric_and_json_round_trip():
    pats = [fm.Uniform(4.0),
            fm.Region(cp.Box((0, 0, 0), (10, 10, 10)), 1.0, transition=2.0),
            fm.Region({"kind": "sphere", "centre": [0, 0, 0], "radius": 2}, 0.5),
            fm.Hole(cp.Circle((5, 5, 0), (0, 0, 1), 2.0), 0.5, 6.0, depth=3.0, rings=False),
            fm.CrackTip((1, 2, 3), 0.2, 4.0, normal=(0, 0, 1), spokes=12),
            fm.CrackTip([[0, 0, 0], [1, 0, 0], [2, 1, 0]], 0.2, 4.0),
            fm.Corner((0, 0, 0), 0.3, 5.0, grading="linear", outer_spacing=3.0),
            fm.EdgeRefinement([[0, 0, 0], [10, 0, 0]], 0.5, 3.0, core=0.5),
            fm.FaceRefinement(cp.SampledFace([[0, 0, 0]], [[0, 0, 1]], radii=[5.0]), 0.5, 2.0)]
    assert pats[3].anchor.hl == 3.0
    P = RNG.uniform(-2, 12, (500, 3))
    for p in pats:
        d = json.loads(json.dumps(p.to_dict()))
        q = fm.pattern_from_dict(d)
        assert type(q) is type(p)
        assert q.to_dict() == d
        a, b = p.to_core().resolved(4.0), q.to_core().resolved(4.0)
        assert np.allclose(a.spacing(P), b.spacing(P))
        assert np.allclose(a.membership(P), b.membership(P))
    with pytest.raises(InputError, match="pattern description"):
        fm.pattern_from_dict({"type": "Blob"})
    with pytest.raises(InputError, match="lacks"):
        fm.pattern_from_dict({"type": "Hole", "anchor": pats[3].anchor.to_dict()})


def test_a_huge_layout_is_refused_before_it_is_built():
    from freecad_fuzzymesh.errors import MemoryLimitError
    p = cp.HoleCore(cp.Circle((0, 0, 0), (0, 0, 1), 50.0, 50.0), 0.001, 100.0,
                    outer_spacing=5.0)
    with pytest.raises(MemoryLimitError, match="rings=False"):
        p.layout()
    q = cp.CrackTipCore(cp.Segment((0, 0, 0), (1000, 0, 0)), 0.001, 10.0, outer_spacing=5.0)
    with pytest.raises(MemoryLimitError, match="larger spacing"):
        q.layout()


def test_long_polyline_capped_distance_is_exact_within_the_cap():
    t = np.linspace(0, np.pi, 101)
    V = np.column_stack([50 + 40 * np.cos(t), 20 + 15 * np.sin(t), np.full_like(t, 5)])
    pl = cp.Polyline(V)
    P = RNG.uniform([0, 0, 0], [100, 40, 10], (20000, 3))
    full = pl.distance(P)
    capped = pl.distance(P, 5.0)
    near = full < 5.0
    assert np.allclose(capped[near], full[near], atol=1e-12)
    assert np.all(np.isinf(capped[~near]) | (capped[~near] >= 5.0))
    p = cp.GradedCore(pl, 0.5, 5.0, outer_spacing=4.0)
    assert np.allclose(p.membership(P), cp.GradedCore(cp.Polyline(V), 0.5, 5.0,
                                                      outer_spacing=4.0).law_of_distance(full)[0])


def test_pattern_file_round_trip(tmp_path):
    pats = [fm.Uniform(4.0), fm.Corner((0, 0, 0), 0.3, 5.0),
            fm.Hole(cp.Circle((5, 5, 0), (0, 0, 1), 2.0, 1.0), 0.5, 6.0)]
    path = tmp_path / "p.json"
    fm.save_patterns(pats, str(path))
    back = fm.load_patterns(str(path))
    assert [p.to_dict() for p in back] == [p.to_dict() for p in pats]
    bad = tmp_path / "bad.json"
    bad.write_text("{\"x\": 1}")
    with pytest.raises(InputError, match="not a FuzzyMesh pattern file"):
        fm.load_patterns(str(bad))
    with pytest.raises(InputError, match="cannot read"):
        fm.load_patterns(str(tmp_path / "missing.json"))


@pytest.mark.parametrize("k", range(len(ANCHORS)))
def test_distance_leaves_its_input_alone(k):
    a = ANCHORS[k]
    for P in (np.array([[1.0, 2.0, 3.0]]), np.asfortranarray(RNG.uniform(-3, 3, (40, 3))),
              RNG.uniform(-3, 3, (5, 3))):
        Q = P.copy()
        d1 = a.distance(P)
        assert np.array_equal(P, Q)
        assert np.allclose(a.distance(P), d1)
