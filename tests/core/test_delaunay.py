# SPDX-License-Identifier: LGPL-2.1-or-later
"""Delaunay kernels (core/delaunay + native/delaunay.c): validity on the point sets of
issue 3, at scales 1, 1e9 and 1e-9, checked by the independent oracle of conftest.py
(exact orientation, exact empty circumspheres on a sample, compensated volume equal to the
convex hull's, symmetric neighbours), plus degenerate input, duplicates, the incremental
API and the memory cap.  Timings are printed by bench/bench_delaunay.py, never asserted.
"""
import itertools

import numpy as np
import pytest

from freecad_fuzzymesh.core import delaunay
from freecad_fuzzymesh.errors import InputError, MemoryLimitError

scipy_spatial = pytest.importorskip("scipy.spatial")

SCALES = [1.0, 1e9, 1e-9]


# ---- point sets -------------------------------------------------------------------------

def uniform3(n=100_000):
    return np.random.default_rng(3).random((n, 3))


def lattice3(k=40):
    g = np.arange(float(k))
    return np.stack(np.meshgrid(g, g, g, indexing="ij"), -1).reshape(-1, 3)


def grid3():
    x, y, z = np.arange(14) * 1.0, np.arange(11) * 0.5, np.arange(9) * 0.25
    return np.stack(np.meshgrid(x, y, z, indexing="ij"), -1).reshape(-1, 3)


def sphere3(n=1500):
    v = np.random.default_rng(5).normal(size=(n, 3))
    return v / np.linalg.norm(v, axis=1)[:, None]


def integer_sphere3(r=15):
    """All integer points on the sphere x^2 + y^2 + z^2 = r^2 (exactly co-spherical), plus
    the centre."""
    pts = [(x, y, z) for x, y, z in itertools.product(range(-r, r + 1), repeat=3)
           if x * x + y * y + z * z == r * r]
    return np.array(pts + [(0, 0, 0)], dtype=float)


def duplicates3():
    rng = np.random.default_rng(7)
    p = rng.random((3000, 3))
    return np.concatenate([p, p[rng.integers(0, 3000, 800)]])[rng.permutation(3800)]


def nearly_coplanar3():
    p = np.random.default_rng(11).random((5000, 3))
    p[:, 2] *= 1e-7
    return p


def uniform2(n=100_000):
    return np.random.default_rng(3).random((n, 2))


def grid2():
    x, y = np.arange(150) * 1.0, np.arange(120) * 0.5
    return np.stack(np.meshgrid(x, y, indexing="ij"), -1).reshape(-1, 2)


def circle2(n=1500):
    t = np.random.default_rng(5).random(n) * 2 * np.pi
    return np.c_[np.cos(t), np.sin(t)]


def integer_circle2(r=65):
    """Integer points on x^2 + y^2 = r^2 (65 has many), plus the centre."""
    pts = [(x, y) for x in range(-r, r + 1) for y in range(-r, r + 1) if x * x + y * y == r * r]
    return np.array(pts + [(0, 0)], dtype=float)


def duplicates2():
    rng = np.random.default_rng(7)
    p = rng.random((4000, 2))
    return np.concatenate([p, p[rng.integers(0, 4000, 1000)]])[rng.permutation(5000)]


def nearly_collinear2():
    p = np.random.default_rng(11).random((5000, 2))
    p[:, 1] *= 1e-9
    return p


SETS3 = {"uniform_1e5": uniform3, "lattice_40": lattice3, "grid": grid3, "sphere": sphere3,
         "integer_sphere": integer_sphere3, "duplicates": duplicates3,
         "nearly_coplanar": nearly_coplanar3}
SETS2 = {"uniform_1e5": uniform2, "grid": grid2, "circle": circle2,
         "integer_circle": integer_circle2, "duplicates": duplicates2,
         "nearly_collinear": nearly_collinear2}


# ---- validity ---------------------------------------------------------------------------

def assert_valid(points, tri, cells, oracle, sample=25, seed=0):
    dim = points.shape[1]
    assert cells.dtype == np.int32 and cells.ndim == 2 and cells.shape[1] == dim + 1
    assert tri.check() == {"links": 0, "orientation": 0, "delaunay": 0, "hull": 0}
    assert oracle.check_orientation(points, cells) == 0
    assert oracle.check_neighbors(cells, tri.neighbors()) == 0
    assert oracle.check_empty_spheres(points, cells, sample, np.random.default_rng(seed)) == 0
    vol, hull = oracle.measure_sum(points, cells), oracle.hull_measure(points)
    assert vol == pytest.approx(hull, rel=1e-9, abs=0)
    # every distinct point is a vertex; the duplicates are exactly the points left out
    dup = tri.duplicates()
    used = np.zeros(len(points), dtype=bool)
    used[cells.ravel()] = True
    assert np.array_equal(used, dup < 0)
    kept = np.flatnonzero(dup >= 0)
    assert np.array_equal(points[kept], points[dup[kept]])
    assert (dup[dup[kept]] == -1).all()
    assert len(np.unique(points, axis=0)) == int((dup < 0).sum())


@pytest.mark.parametrize("scale", SCALES)
@pytest.mark.parametrize("name", sorted(SETS3))
def test_valid_3d(name, scale, dl_oracle):
    pts = SETS3[name]() * scale
    tri = delaunay.Delaunay3D(pts)
    tets = tri.tetrahedra()
    assert len(tets) > 0
    assert_valid(pts, tri, tets, dl_oracle)


@pytest.mark.parametrize("scale", SCALES)
@pytest.mark.parametrize("name", sorted(SETS2))
def test_valid_2d(name, scale, dl_oracle):
    pts = SETS2[name]() * scale
    tri = delaunay.Delaunay2D(pts)
    tris = tri.triangles()
    assert len(tris) > 0
    assert_valid(pts, tri, tris, dl_oracle)


def test_lattice_tets_fill_cubes():
    """A 40^3 lattice: every tet lies in one unit cube (the Delaunay cells of a cubic
    lattice are its cubes), and the volumes add up to 39^3 exactly."""
    pts = lattice3()
    tets = delaunay.delaunay_3d(pts)
    P = pts[tets]
    assert (P.max(axis=1) - P.min(axis=1) <= 1.0).all()
    E = P[:, 1:] - P[:, :1]
    vol6 = np.einsum("ij,ij->i", E[:, 0], np.cross(E[:, 1], E[:, 2]))
    assert (vol6 > 0).all() and vol6.sum() == 6 * 39 ** 3


@pytest.mark.parametrize("pts", [uniform3(20_000), lattice3(12)], ids=["uniform", "lattice"])
def test_smesh_cells_neighbours_are_the_face_adjacency(pts):
    """smesh_cells: SMESH-oriented tetrahedra (negative kernel volume) and, across each
    TET_FACES face, the element that shares that face (the same array the face-matching
    kernel conform.tet_neighbours builds), after points inserted in two batches."""
    from freecad_fuzzymesh.core import conform, quality
    tri = delaunay.Delaunay3D(pts[: len(pts) // 2])
    tri.insert(pts[len(pts) // 2:])
    tets, nb = tri.smesh_cells()
    assert len(tets) and (quality.tet_volumes(pts, tets) > 0).all()
    ref = conform.tet_neighbours(tets, len(pts))
    assert nb.dtype == np.int64 and np.array_equal(nb, ref)
    assert (nb < 0).sum() > 0      # the hull: faces with no element across


# ---- against scipy in general position (the triangulation is unique there) -----------------

@pytest.mark.parametrize("dim", [2, 3])
def test_same_as_scipy_in_general_position(dim):
    pts = np.random.default_rng(21).random((20_000, dim))
    ours = (delaunay.delaunay_3d if dim == 3 else delaunay.delaunay_2d)(pts)
    ref = scipy_spatial.Delaunay(pts).simplices
    assert len(ours) == len(ref)
    a = np.unique(np.sort(ours, axis=1), axis=0)
    b = np.unique(np.sort(ref, axis=1), axis=0)
    assert np.array_equal(a, b)


# ---- degenerate input ---------------------------------------------------------------------

@pytest.mark.parametrize("pts", [
    np.zeros((0, 3)), np.zeros((1, 3)), np.zeros((3, 3)), np.ones((10, 3)),
    np.array([[0, 0, 0], [1, 0, 0], [0, 1, 0], [1, 1, 0.0]]),
    np.c_[np.random.default_rng(1).random((500, 2)), np.zeros(500)],                 # coplanar
    np.random.default_rng(1).integers(-50, 50, (500, 2)) @ np.array([[1, 2, 3], [-1, 0, 2.0]]),  # tilted
    np.outer(np.random.default_rng(1).random(300), [1.0, 2.0, 4.0]),                # collinear
], ids=["empty", "one", "three", "same", "square", "coplanar", "tilted", "collinear"])
def test_degenerate_3d_gives_empty(pts):
    out = delaunay.delaunay_3d(pts)
    assert out.shape == (0, 4) and out.dtype == np.int32


@pytest.mark.parametrize("pts", [
    np.zeros((0, 2)), np.zeros((1, 2)), np.zeros((2, 2)), np.ones((10, 2)),
    np.outer(np.random.default_rng(1).random(300), [1.0, 2.0]),                     # collinear
    np.c_[np.arange(100.0), np.arange(100.0) * 0.5],
], ids=["empty", "one", "two", "same", "collinear", "collinear_grid"])
def test_degenerate_2d_gives_empty(pts):
    out = delaunay.delaunay_2d(pts)
    assert out.shape == (0, 3) and out.dtype == np.int32


def test_tiny_cases():
    t = delaunay.delaunay_3d(np.array([[0, 0, 0], [1, 0, 0], [0, 1, 0], [0, 0, 1.0]]))
    assert t.shape == (1, 4)
    a, b, c, d = np.array([[0, 0, 0], [1, 0, 0], [0, 1, 0], [0, 0, 1.0]])[t[0]]
    assert np.linalg.det(np.array([b - a, c - a, d - a])) > 0
    s = delaunay.delaunay_2d(np.array([[0, 0], [0, 1], [1, 0.0]]))
    assert s.shape == (1, 3)
    # four co-circular points: two triangles, either diagonal
    s = delaunay.delaunay_2d(np.array([[0, 0], [1, 0], [1, 1], [0, 1.0]]))
    assert s.shape == (2, 3)


@pytest.mark.parametrize("bad", [np.nan, np.inf, -np.inf])
def test_non_finite_raises(bad):
    p = np.random.default_rng(0).random((20, 3))
    p[7, 1] = bad
    with pytest.raises(InputError, match="non-finite"):
        delaunay.delaunay_3d(p)
    with pytest.raises(InputError, match="non-finite"):
        delaunay.delaunay_2d(p[:, :2])
    tri = delaunay.Delaunay3D(np.random.default_rng(0).random((20, 3)))
    with pytest.raises(InputError):
        tri.insert(p)
    assert tri.npoints == 20 and tri.check()["links"] == 0


def test_bad_shapes_raise():
    with pytest.raises(InputError):
        delaunay.delaunay_3d(np.zeros((5, 2)))
    with pytest.raises(InputError):
        delaunay.delaunay_2d(np.zeros(6))
    with pytest.raises(InputError):
        delaunay.delaunay_3d([["a", "b", "c"]])


# ---- duplicates, incremental use, independence, memory cap -------------------------------

def test_duplicate_map():
    rng = np.random.default_rng(2)
    base = rng.random((500, 3))
    pts = np.concatenate([base, base[:100], base[50:60]])
    tets, dup = delaunay.delaunay_3d(pts, return_duplicates=True)
    assert (dup[:500] == -1).all()
    assert np.array_equal(dup[500:600], np.arange(100))
    assert np.array_equal(dup[600:], np.arange(50, 60))
    ref = delaunay.delaunay_3d(base)
    assert np.array_equal(np.unique(np.sort(tets, 1), axis=0), np.unique(np.sort(ref, 1), axis=0))
    tris, dup2 = delaunay.delaunay_2d(pts[:, :2], return_duplicates=True)
    assert np.array_equal(dup2, dup)


@pytest.mark.parametrize("dim", [2, 3])
def test_incremental_insert_matches_one_shot(dim, dl_oracle):
    pts = np.random.default_rng(4).random((6000, dim))
    cls = delaunay.Delaunay3D if dim == 3 else delaunay.Delaunay2D
    tri = cls(pts[:10])
    for chunk in np.array_split(pts[10:], 7):
        tri.insert(chunk)
        assert tri.check() == {"links": 0, "orientation": 0, "delaunay": 0, "hull": 0}
    cells = tri.tetrahedra() if dim == 3 else tri.triangles()
    ref = (delaunay.delaunay_3d if dim == 3 else delaunay.delaunay_2d)(pts)
    assert np.array_equal(np.unique(np.sort(cells, 1), axis=0), np.unique(np.sort(ref, 1), axis=0))
    assert dl_oracle.check_neighbors(cells, tri.neighbors()) == 0
    assert tri.npoints == len(pts)


def test_incremental_starts_when_the_set_becomes_3d():
    flat = np.c_[np.random.default_rng(0).random((50, 2)), np.zeros(50)]
    tri = delaunay.Delaunay3D(flat)
    assert tri.tetrahedra().shape == (0, 4) and tri.neighbors().shape == (0, 4)
    tri.insert([[0.5, 0.5, 1.0], [0.5, 0.5, 1.0]])       # one apex, given twice
    tets = tri.tetrahedra()
    assert len(tets) > 0 and tri.check()["delaunay"] == 0
    assert set(np.unique(tets)) == set(range(51))
    assert tri.duplicates()[51] == 50
    line = np.c_[np.arange(10.0), np.zeros(10)]
    t2 = delaunay.Delaunay2D(line)
    assert len(t2.triangles()) == 0
    t2.insert([[3.5, 1.0]])
    assert len(t2.triangles()) == 9 and t2.check()["delaunay"] == 0


def test_points_on_hull_faces_and_edges():
    """Points inserted exactly on hull faces, hull edges and inside faces of a cube."""
    cube = np.array(list(itertools.product([0.0, 1.0], repeat=3)))
    extra = np.array([[0.5, 0.5, 0.0], [0.5, 0.0, 0.0], [0.25, 0.25, 0.0], [0.5, 0.5, 0.5],
                      [1.0, 0.5, 0.5], [0.5, 1.0, 1.0], [0.0, 0.0, 0.5], [2.0, 0.5, 0.5]])
    tri = delaunay.Delaunay3D(cube)
    for e in extra:
        tri.insert(e[None])
        assert tri.check() == {"links": 0, "orientation": 0, "delaunay": 0, "hull": 0}
    tets = tri.tetrahedra()
    pts = np.concatenate([cube, extra])
    assert set(np.unique(tets)) == set(range(len(pts)))


def test_two_triangulations_at_once():
    rng = np.random.default_rng(9)
    a, b = rng.random((3000, 3)), rng.random((3000, 3)) * 10
    ta, tb = delaunay.Delaunay3D(a[:5]), delaunay.Delaunay3D(b[:5])
    for i in range(5, 3000, 500):
        ta.insert(a[i:i + 500])
        tb.insert(b[i:i + 500])
    for t, p in ((ta, a), (tb, b)):
        ref = delaunay.delaunay_3d(p)
        assert np.array_equal(np.unique(np.sort(t.tetrahedra(), 1), axis=0),
                              np.unique(np.sort(ref, 1), axis=0))


def test_memory_cap(monkeypatch):
    monkeypatch.setenv("FUZZYMESH_MEMORY_CAP_MB", "2")
    pts = np.random.default_rng(0).random((100_000, 3))
    with pytest.raises(MemoryLimitError, match="memory cap"):
        delaunay.delaunay_3d(pts)
    with pytest.raises(MemoryLimitError):
        delaunay.delaunay_2d(pts[:, :2])
    monkeypatch.setenv("FUZZYMESH_MEMORY_CAP_MB", "8")
    small = delaunay.Delaunay3D(pts[:2000])
    with pytest.raises(MemoryLimitError):
        small.insert(pts)          # fails cleanly ...
    assert small.check()["links"] == 0


def test_returned_array_owns_kernel_buffer():
    """delaunay_3d hands over the kernel's buffer: the array stays valid after the
    triangulation object is gone, and is writable like any numpy array."""
    pts = np.random.default_rng(0).random((2000, 3))
    out = delaunay.delaunay_3d(pts)
    view = out[10:20]
    del out
    import gc
    gc.collect()
    assert view.shape == (10, 4) and (view >= 0).all() and (view < 2000).all()
    view[0, 0] = view[0, 0]


def test_hilbert_table_keys_equal_skillings():
    """The BRIO order's one-look-up-a-level Hilbert keys equal Skilling's transpose
    algorithm, evaluated word by word, on random 2-D and 3-D points of 1 to 20 bits."""
    import ctypes
    lib = delaunay._lib()
    f = lib.fm_hilbert_selftest
    f.restype, f.argtypes = ctypes.c_int64, [ctypes.c_int64, ctypes.c_uint64]
    assert f(400_000, 12345) == 0
    assert f(400_000, 987654321) == 0
