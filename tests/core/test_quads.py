# SPDX-License-Identifier: LGPL-2.1-or-later
"""Triangle -> quad conversion (paper, section 3.6) and the surface mesh wrapper."""
import numpy as np
import pytest
from hypothesis import given, settings, strategies as st
from scipy.spatial import Delaunay

from freecad_fuzzymesh.core import quads as Q
from freecad_fuzzymesh.core.surface import SurfaceMesh
from freecad_fuzzymesh.core.quality import triangle_angles
from freecad_fuzzymesh.core.smooth import smooth_surface


def _disc_mesh(seed=0, radius=8.0, jitter=0.15):
    """A Delaunay mesh of jittered hexagonal-lattice points in a disc, CCW, no hull slivers."""
    rng = np.random.default_rng(seed)
    n = int(2 * radius + 6)
    i, j = np.meshgrid(np.arange(n), np.arange(n), indexing="ij")
    g = np.stack([i + 0.5 * (j % 2), j * np.sqrt(3) / 2], axis=-1).reshape(-1, 2).astype(float)
    g += rng.uniform(-jitter, jitter, g.shape)
    g = g[np.linalg.norm(g - g.mean(axis=0), axis=1) < radius]
    t = Delaunay(g).simplices.astype(np.int32)
    p = np.c_[g, np.zeros(len(g))]
    a = p[t]
    s = np.cross(a[:, 1] - a[:, 0], a[:, 2] - a[:, 0])[:, 2]
    t[s < 0] = t[s < 0][:, [0, 2, 1]]
    t = t[triangle_angles(p, t).min(axis=1) > 20]
    return p, t


def _areas(p, f):
    return SurfaceMesh(p, f).area()


def test_pair_quads_are_ccw_and_cover_the_pair():
    p = np.array([[0, 0, 0], [1, 0, 0], [1, 1, 0], [0, 1, 0]], float)
    tris = np.array([[0, 1, 2], [0, 2, 3]])
    pairs, quads, w = Q.match_triangles(p, tris)
    assert len(pairs) == 1
    assert sorted(quads[0].tolist()) == [0, 1, 2, 3]
    assert w[0] == pytest.approx(1.0)
    assert (Q.quad_scaled_jacobians(p, quads, np.array([[0, 0, 1.0]])) > 0.99).all()


def test_labels_keep_pairs_inside_a_region():
    p = np.array([[0, 0, 0], [1, 0, 0], [1, 1, 0], [0, 1, 0]], float)
    tris = np.array([[0, 1, 2], [0, 2, 3]])
    pairs, _, _ = Q.match_triangles(p, tris, labels=[0, 1])
    assert len(pairs) == 0


def test_matching_is_valid_and_local_search_beats_greedy():
    p, t = _disc_mesh(1)
    res = {}
    for m in ("greedy", "local", "exact"):
        pairs, quads, w = Q.match_triangles(p, t, method=m)
        assert len(np.unique(pairs)) == pairs.size          # a matching: no triangle twice
        assert (w >= Q.MIN_PAIR_QUALITY).all()
        res[m] = w.sum()
    assert res["greedy"] <= res["local"] + 1e-9 <= res["exact"] + 1e-6
    assert res["local"] >= 0.95 * res["exact"]


def test_split_counts_conformity_and_area():
    p, t = _disc_mesh(2)
    pairs, quads, _ = Q.match_triangles(p, t)
    left = np.setdiff1d(np.arange(len(t)), pairs.ravel())
    sp = Q.split_to_quads(len(p), quads, t[left])
    assert len(sp["quads"]) == 4 * len(quads) + 3 * len(left)
    x = Q.split_points(p, sp, quads, t[left])
    assert _areas(x, sp["quads"]) == pytest.approx(_areas(p, t), rel=1e-12)
    surf = SurfaceMesh(x, sp["quads"])
    assert surf.is_manifold()
    assert len(surf.boundary_loops()) == 1                  # conforming: one outer loop only
    # all quads positive about +z
    sj = Q.quad_scaled_jacobians(x, sp["quads"], np.array([[0, 0, 1.0]]))
    assert (sj > 0).all()


def test_all_quad_after_smoothing_meets_issue_bounds():
    p, t = _disc_mesh(3)
    x, quads, tris = Q.triangles_to_quads(p, t)
    assert len(tris) == 0
    fixed = Q.boundary_nodes(quads, Q.QUAD_EDGES)
    x = smooth_surface(x, quads, iterations=8)
    interior = ~np.isin(quads, fixed).any(axis=1)
    ang = Q.quad_angles(x, quads[interior])
    assert ang.min() >= 30 and ang.max() <= 155     # the CAD tests check [30, 150] on faces
    sj = Q.quad_quality(x, quads)
    assert (sj > 0).all() and (sj >= 0.3).mean() >= 0.99


def test_quad_dominant_keeps_leftover_triangles():
    p, t = _disc_mesh(4)
    x, quads, tris = Q.triangles_to_quads(p, t, all_quad=False)
    assert len(x) == len(p)
    assert 2 * len(quads) + len(tris) == len(t)
    assert len(quads) > len(tris)


def test_smoothing_projects_through_callback():
    # a hemisphere-like cap: nodes lifted onto z = sqrt(R^2 - r^2); projection keeps them there
    p, t = _disc_mesh(5)
    c = p[:, :2] - p[:, :2].mean(axis=0)
    r = 20.0
    p = np.c_[c, np.sqrt(r * r - (c ** 2).sum(axis=1))]
    x, quads, _ = Q.triangles_to_quads(p, t)
    proj = lambda pts, ids: r * pts / np.linalg.norm(pts, axis=1, keepdims=True)
    x = proj(x, None)
    y = smooth_surface(x, quads, iterations=4, project=lambda ids, pts: proj(pts, ids))
    assert np.allclose(np.linalg.norm(y, axis=1), r)
    assert (Q.quad_quality(y, quads) > 0).all()


@settings(max_examples=15, deadline=None)
@given(st.integers(0, 10_000), st.floats(0.0, 0.3))
def test_split_invariants_property(seed, jitter):
    p, t = _disc_mesh(seed, radius=5.0, jitter=jitter)
    x, quads, _ = Q.triangles_to_quads(p, t)
    # every edge of the all-quad mesh is used once (boundary) or twice in opposite directions
    surf = SurfaceMesh(x, quads)
    assert surf.non_manifold_edges() == []
    assert surf.euler_characteristic() == SurfaceMesh(p, t).euler_characteristic()
    assert _areas(x, quads) == pytest.approx(_areas(p, t), rel=1e-10)


# ---------------------------------------------------------------- SurfaceMesh
def _cube():
    v = np.array([[x, y, z] for z in (0, 1) for y in (0, 1) for x in (0, 1)], float)
    f = np.array([[0, 2, 3, 1], [4, 5, 7, 6], [0, 1, 5, 4],
                  [2, 6, 7, 3], [0, 4, 6, 2], [1, 3, 7, 5]])
    return v, f


def test_surface_checks_on_closed_and_open_meshes():
    v, f = _cube()
    s = SurfaceMesh(v, f)
    assert s.is_closed() and s.euler_characteristic() == 2 and s.boundary_loops() == []
    o = SurfaceMesh(v, f[1:])
    assert not o.is_closed() and o.is_manifold()
    loops = o.boundary_loops()
    assert len(loops) == 1 and sorted(loops[0]) == [0, 1, 2, 3]
    flipped = f.copy()
    flipped[0] = flipped[0][::-1]
    assert SurfaceMesh(v, flipped).non_manifold_edges()


def test_non_manifold_vertex_detected():
    v = np.array([[0, 0, 0], [1, 0, 0], [0, 1, 0], [-1, 0, 0], [0, -1, 0]], float)
    s = SurfaceMesh(v, np.array([[0, 1, 2], [0, 3, 4]]))   # two fans touching at node 0
    assert s.non_manifold_vertices() == [0]


def test_openmesh_roundtrip(tmp_path):
    om = pytest.importorskip("openmesh")
    v, f = _cube()
    s = SurfaceMesh(v, f)
    assert s.polymesh.n_faces() == 6 and s.polymesh.n_vertices() == 8
    o = SurfaceMesh(v, f[1:])
    assert o.openmesh_boundary_vertices() == [0, 1, 2, 3]
    for ext in (".obj", ".off", ".ply", ".stl"):
        path = str(tmp_path / ("cube" + ext))
        s.write(path)
        back = om.read_polymesh(path)
        assert back.n_faces() == (12 if ext == ".stl" else 6)
