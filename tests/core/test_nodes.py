# SPDX-License-Identifier: LGPL-2.1-or-later
"""Bucketing node generation (paper, section 3.3): core.nodes.accept and core.nodes.fill_volume.

The closed surfaces are built here in numpy (no FreeCAD): a box with grid-triangulated faces,
a latitude-longitude sphere, a box with a cylindrical hole and a box with an interior void.
"""
import numpy as np
import pytest
from scipy.spatial import cKDTree

from freecad_fuzzymesh.core import inout, nodes
from freecad_fuzzymesh.core.density import SpacingField
from freecad_fuzzymesh.core.patterns import UniformCore
from freecad_fuzzymesh.errors import FuzzyMeshError, InputError, MemoryLimitError


# ---------------------------------------------------------------------------------------
# closed triangulations
# ---------------------------------------------------------------------------------------

def box_surface(lo, hi, h):
    """Box with every face triangulated on a grid of spacing about h (shared edge vertices)."""
    lo, hi = np.asarray(lo, float), np.asarray(hi, float)
    n = np.maximum(1, np.ceil((hi - lo) / h).astype(int))
    ids = {}
    V, T = [], []

    def vid(ijk):
        k = tuple(int(x) for x in ijk)
        if k not in ids:
            ids[k] = len(V)
            V.append(lo + (hi - lo) * np.array(k) / n)
        return ids[k]

    for ax in range(3):
        u, v = [d for d in range(3) if d != ax]
        for side in (0, n[ax]):
            for a in range(n[u]):
                for b in range(n[v]):
                    q = []
                    for da, db in ((0, 0), (1, 0), (1, 1), (0, 1)):
                        ijk = [0, 0, 0]
                        ijk[ax], ijk[u], ijk[v] = side, a + da, b + db
                        q.append(vid(ijk))
                    T += [(q[0], q[1], q[2]), (q[0], q[2], q[3])]
    return np.array(V), np.array(T)


def sphere_surface(radius, n_lat, n_lon, center=(0.0, 0.0, 0.0)):
    """Latitude-longitude sphere closed by two pole vertices."""
    th = np.linspace(0, np.pi, n_lat + 1)[1:-1]
    ph = np.linspace(0, 2 * np.pi, n_lon, endpoint=False)
    T_, P_ = np.meshgrid(th, ph, indexing="ij")
    ring = np.column_stack([np.sin(T_).ravel() * np.cos(P_).ravel(),
                            np.sin(T_).ravel() * np.sin(P_).ravel(), np.cos(T_).ravel()])
    V = np.vstack([[0, 0, 1], ring, [0, 0, -1]]) * radius + np.asarray(center)
    south = len(V) - 1
    tris = []

    def r(i, j):
        return 1 + i * n_lon + (j % n_lon)

    for j in range(n_lon):
        tris.append((0, r(0, j), r(0, j + 1)))
        tris.append((south, r(n_lat - 2, j + 1), r(n_lat - 2, j)))
        for i in range(n_lat - 2):
            tris += [(r(i, j), r(i + 1, j), r(i + 1, j + 1)),
                     (r(i, j), r(i + 1, j + 1), r(i, j + 1))]
    return V, np.array(tris)


def holed_box_surface(a, radius, height, n):
    """Square [-a, a]^2 x [0, height] with a through hole of the given radius along z.

    Top and bottom: strips between the circle and the square along the same rays (n a
    multiple of 8, so the square's corners are vertices); walls: one strip each."""
    ang = 2 * np.pi * np.arange(n) / n
    c, s = np.cos(ang), np.sin(ang)
    circ = np.column_stack([radius * c, radius * s])
    sq = np.column_stack([c, s]) * (a / np.maximum(np.abs(c), np.abs(s)))[:, None]
    V = np.vstack([np.column_stack([circ, np.zeros(n)]), np.column_stack([sq, np.zeros(n)]),
                   np.column_stack([circ, np.full(n, height)]),
                   np.column_stack([sq, np.full(n, height)])])
    cb, sb, ct, st = 0, n, 2 * n, 3 * n
    T = []
    for i in range(n):
        j = (i + 1) % n
        for A, B in ((cb, sb), (ct, st), (cb, ct), (sb, st)):
            T += [(A + i, B + i, B + j), (A + i, B + j, A + j)]
    return V, np.array(T)


class LinearField:
    """h = h0 + g * |x - c|: a graded numeric field."""

    def __init__(self, c, h0, g, hmax=np.inf):
        self.c, self.h0, self.g, self.hmax = np.asarray(c, float), h0, g, hmax

    def spacing(self, P):
        d = np.linalg.norm(np.asarray(P) - self.c, axis=1)
        return np.minimum(self.h0 + self.g * d, self.hmax)

    def min_spacing(self):
        return self.h0

    def max_spacing(self):
        return self.hmax


def uniform(h):
    return SpacingField([UniformCore(h)])


def point_tri_dist(P, V, T):
    """Distance of each point to the triangulation (brute force over the triangles)."""
    A, B, C = V[T[:, 0]], V[T[:, 1]], V[T[:, 2]]
    # exact: the plane distance where the projection falls inside, else the nearest edge
    best = np.full(len(P), np.inf)
    for a, b, c in zip(A, B, C):
        ab, ac = b - a, c - a
        nrm = np.cross(ab, ac)
        nn = nrm @ nrm
        ap = P - a
        # projection onto the plane, barycentric coordinates
        v = (np.cross(ap, ac) @ nrm) / nn
        w = (np.cross(ab, ap) @ nrm) / nn
        inside = (v >= 0) & (w >= 0) & (v + w <= 1)
        dplane = np.abs(ap @ nrm) / np.sqrt(nn)
        d = np.where(inside, dplane, np.inf)
        for p0, p1 in ((a, b), (b, c), (c, a)):
            e = p1 - p0
            t = np.clip(((P - p0) @ e) / (e @ e), 0, 1)
            d = np.minimum(d, np.linalg.norm(P - p0 - t[:, None] * e, axis=1))
        best = np.minimum(best, d)
    return best


def nn_ratio(P, fixed, field):
    allp = np.vstack([fixed, P]) if len(fixed) else P
    d, _ = cKDTree(allp).query(P, k=2)
    return d[:, 1] / field.spacing(P)


# ---------------------------------------------------------------------------------------
# accept (criterion (b) alone, as the pipeline uses it for face nodes)
# ---------------------------------------------------------------------------------------

def test_accept_keeps_greedy_meaning():
    c = np.array([[0, 0, 0], [0.5, 0, 0], [1.0, 0, 0], [2.0, 0, 0]], float)
    keep = nodes.accept(c, 1.0, ratio=0.85)
    assert keep.tolist() == [True, False, True, True]
    keep = nodes.accept(c, 1.0, fixed=[[0.1, 0, 0]], hfixed=1.0, ratio=0.85)
    assert keep.tolist() == [False, False, True, True]


# ---------------------------------------------------------------------------------------
# fill_volume
# ---------------------------------------------------------------------------------------

def check_inside_and_margin(P, V, T, field, margin=nodes.MARGIN):
    assert len(P) > 0
    assert np.all(np.isfinite(P))
    assert inout.inside(V, T, P, votes=3).all()
    d = point_tri_dist(P, V, T)
    assert np.all(d >= margin * field.spacing(P) * (1 - 1e-9))


def test_box_uniform():
    h = 1.0
    V, T = box_surface([0, 0, 0], [8, 6, 5], h)
    f = uniform(h)
    P = nodes.fill_volume(V, T, f, V, h)
    check_inside_and_margin(P, V, T, f)
    q = nn_ratio(P, V, f)
    assert 0.85 <= np.median(q) <= 1.15
    assert q.min() >= 0.7
    # the count follows DENSITY * integral dV / h^3 over the part one spacing in from the
    # surface nodes (an FCC packing there)
    inner = (8 - 2) * (6 - 2) * (5 - 2)
    assert 0.7 * nodes.DENSITY * inner < len(P) < 1.6 * nodes.DENSITY * inner


def test_box_graded():
    V, T = box_surface([0, 0, 0], [12, 10, 8], 1.0)
    f = LinearField([0, 0, 0], 0.4, 0.15, hmax=3.0)
    P = nodes.fill_volume(V, T, f, np.zeros((0, 3)))
    check_inside_and_margin(P, V, T, f)
    q = nn_ratio(P, [], f)
    assert 0.85 <= np.median(q) <= 1.15
    # no two nodes closer than 0.7 h (h of the nearer-to-fine node)
    d, j = cKDTree(P).query(P, k=2)
    hmin_pair = np.minimum(f.spacing(P), f.spacing(P[j[:, 1]]))
    assert np.all(d[:, 1] >= 0.7 * hmin_pair)
    # finer near the origin than far away
    r = np.linalg.norm(P, axis=1)
    near, far = P[r < 4], P[r > 10]
    assert len(near) / (np.pi / 6 * 4 ** 3) > 4 * len(far) / (12 * 10 * 8 - np.pi / 6 * 10 ** 3)


def test_sphere_uniform_and_fixed_nodes():
    V, T = sphere_surface(5.0, 24, 48)
    f = uniform(0.8)
    P = nodes.fill_volume(V, T, f, V, 0.8)
    check_inside_and_margin(P, V, T, f)
    q = nn_ratio(P, V, f)
    assert 0.85 <= np.median(q) <= 1.15
    # none closer than the rule to the fixed (surface) nodes
    d, _ = cKDTree(V).query(P)
    assert d.min() >= nodes.RATIO * 0.8 * (1 - 1e-12)


def test_holed_box_graded_toward_the_hole():
    V, T = holed_box_surface(6.0, 2.0, 4.0, 64)
    f = LinearField([0, 0, 2.0], 0.35, 0.2, hmax=2.0)
    P = nodes.fill_volume(V, T, f, None)
    check_inside_and_margin(P, V, T, f)
    rho = np.hypot(P[:, 0], P[:, 1])
    assert rho.min() > 2.0
    q = nn_ratio(P, [], f)
    assert 0.85 <= np.median(q) <= 1.15


def test_interior_void_is_outside():
    Vo, To = box_surface([0, 0, 0], [6, 6, 6], 2.0)
    Vi, Ti = box_surface([2, 2, 2], [4, 4, 4], 1.0)
    V = np.vstack([Vo, Vi])
    T = np.vstack([To, Ti + len(Vo)])
    f = uniform(0.5)
    P = nodes.fill_volume(V, T, f, None)
    in_void = np.all((P > 2) & (P < 4), axis=1)
    assert not in_void.any()
    check_inside_and_margin(P, V, T, f)


def test_deterministic():
    V, T = sphere_surface(3.0, 12, 24)
    f = LinearField([1, 0, 0], 0.3, 0.2, hmax=1.5)
    a = nodes.fill_volume(V, T, f, V)
    b = nodes.fill_volume(V, T, f, V)
    assert a.shape == b.shape and np.array_equal(a, b)


def test_stats_and_classes():
    V, T = box_surface([0, 0, 0], [10, 10, 10], 2.0)
    st = {}
    P = nodes.fill_volume(V, T, uniform(0.5), None, stats=st)
    assert st["buckets_inside"] > 0 and st["buckets_boundary"] > 0
    assert st["candidates"] < 4 * len(P)


# ---------------------------------------------------------------------------------------
# bad input: a clear FuzzyMeshError, never a crash
# ---------------------------------------------------------------------------------------

class BadField(LinearField):
    def __init__(self, value, hmin=1.0):
        super().__init__([0, 0, 0], 1.0, 0.0)
        self.value, self.hmin = value, hmin

    def spacing(self, P):
        return np.full(len(P), self.value)

    def min_spacing(self):
        return self.hmin

    def max_spacing(self):
        return 2.0


@pytest.mark.parametrize("case", ["nan_vertex", "open", "empty", "bad_index", "flat",
                                  "h_zero", "h_negative_field", "h_nan_field", "fixed_nan",
                                  "fixed_h_zero", "ratio", "shape"])
def test_bad_input(case):
    V, T = box_surface([0, 0, 0], [3, 3, 3], 1.0)
    f = uniform(1.0)
    fixed, hf, kw = None, None, {}
    if case == "nan_vertex":
        V = V.copy(); V[3, 1] = np.nan
    elif case == "open":
        T = T[1:]
    elif case == "empty":
        V, T = np.zeros((0, 3)), np.zeros((0, 3), int)
    elif case == "bad_index":
        T = T.copy(); T[0, 0] = len(V) + 5
    elif case == "flat":
        V = V.copy(); V[:, 2] = 0.0
    elif case == "h_zero":
        f = BadField(1.0, hmin=0.0)
    elif case == "h_negative_field":
        f = BadField(-1.0)
    elif case == "h_nan_field":
        f = BadField(np.nan)
    elif case == "fixed_nan":
        fixed = np.array([[np.nan, 0, 0]])
    elif case == "fixed_h_zero":
        fixed, hf = V, 0.0
    elif case == "ratio":
        kw = {"ratio": -1.0}
    elif case == "shape":
        V = V[:, :2]
    with pytest.raises(InputError):
        nodes.fill_volume(V, T, f, fixed, hf, **kw)
    assert issubclass(InputError, FuzzyMeshError)


def test_memory_limit_before_allocating():
    V, T = box_surface([0, 0, 0], [1000, 1000, 1000], 500.0)
    with pytest.raises(MemoryLimitError):
        nodes.fill_volume(V, T, uniform(1e-4), None)
    # graded: fine everywhere near a corner of a large box
    with pytest.raises(MemoryLimitError):
        nodes.fill_volume(V, T, LinearField([0, 0, 0], 1e-3, 1e-6, hmax=1.0), None)


def test_jitter_keeps_the_invariants():
    V, T = sphere_surface(3.0, 12, 24)
    f = uniform(0.5)
    P = nodes.fill_volume(V, T, f, V, 0.5, jitter=0.3)
    check_inside_and_margin(P, V, T, f)
    d, _ = cKDTree(np.vstack([V, P])).query(P, k=2)
    assert d[:, 1].min() >= nodes.RATIO * 0.5 * (1 - 1e-12)
    assert 0.85 <= np.median(d[:, 1] / 0.5) <= 1.15


def test_hole_pattern_field():
    from freecad_fuzzymesh.core.patterns import Circle, HoleCore
    V, T = holed_box_surface(6.0, 2.0, 4.0, 64)
    f = SpacingField([UniformCore(1.2),
                      HoleCore(Circle((0, 0, 2.0), (0, 0, 1), 2.0, half_length=2.0),
                               spacing=0.4, extent=3.0)])
    P = nodes.fill_volume(V, T, f, None)
    check_inside_and_margin(P, V, T, f)
    q = nn_ratio(P, [], f)
    assert 0.85 <= np.median(q) <= 1.15
    rho = np.hypot(P[:, 0], P[:, 1])
    assert np.median(q[rho < 3.0]) < 1.15


def spacing_rule_violations(P, fixed, hfixed, field, ratio=nodes.RATIO):
    """Pairs (volume-volume or volume-fixed) closer than ratio * (h_i + h_j) / 2."""
    allp = np.vstack([fixed, P]) if len(fixed) else P
    hall = np.concatenate([np.broadcast_to(hfixed, (len(fixed),)), field.spacing(P)])
    pairs = cKDTree(allp).query_pairs(ratio * hall.max(), output_type="ndarray")
    pairs = pairs[pairs[:, 1] >= len(fixed)]          # query_pairs gives i < j
    d = np.linalg.norm(allp[pairs[:, 0]] - allp[pairs[:, 1]], axis=1)
    lim = ratio * 0.5 * (hall[pairs[:, 0]] + hall[pairs[:, 1]])
    return int(np.count_nonzero(d < lim * (1 - 1e-12)))


@pytest.mark.parametrize("graded", [False, True])
def test_spacing_rule_holds_exactly(graded):
    V, T = holed_box_surface(5.0, 1.5, 3.0, 48)
    f = LinearField([0, 0, 1.5], 0.25, 0.15, hmax=1.0) if graded else uniform(0.4)
    fixed = V[nodes.accept(V, f.spacing(V), ratio=nodes.RATIO)]
    hf = f.spacing(fixed)
    P = nodes.fill_volume(V, T, f, fixed, hf)
    assert spacing_rule_violations(P, fixed, hf, f) == 0


@pytest.mark.parametrize("case", ["sphere", "void"])
def test_octree_without_the_outside_cubes_gives_the_same_nodes(case, monkeypatch):
    """Cubes found wholly outside the surface (the corners of a sphere's box, a void in a
    box) are neither sampled nor split; the nodes are the same as from the full octree
    (an exact field), and every node is inside.  Graded from a point on the surface, big
    outside cubes lie next to layers of small boundary ones, where a neighbour probe a
    quarter of the big cube out would land beyond them."""
    if case == "sphere":
        V, T = sphere_surface(10.0, 40, 80)
        f = LinearField([10.0, 0, 0], 0.3, 0.25, hmax=4.0)
    else:
        Vo, To = box_surface([0, 0, 0], [40, 40, 40], 4.0)
        Vi, Ti = box_surface([8, 8, 8], [32, 32, 32], 4.0)
        V, T = np.vstack([Vo, Vi]), np.vstack([To, Ti + len(Vo)])
        f = LinearField([8.0, 20.0, 20.0], 0.3, 0.25, hmax=4.0)
    found = []
    outside = nodes._outside_cells

    def counted(*a):
        out = outside(*a)
        found.append(0 if out is None else int(out.sum()))
        return out
    monkeypatch.setattr(nodes, "_outside_cells", counted)
    P = nodes.fill_volume(V, T, f, np.zeros((0, 3)))
    assert sum(found) > 0                              # some cubes were found outside
    monkeypatch.setattr(nodes, "_outside_cells", lambda *a: None)
    Q = nodes.fill_volume(V, T, f, np.zeros((0, 3)))
    assert len(P) > 100 and np.array_equal(P, Q)
    assert inout.inside(V, T, P, votes=3).all()


def test_octree_samples_are_the_field_at_each_cubes_lattice():
    """Every cube of the graded octree holds the field at its 27 lattice points (corners,
    edge and face midpoints, centre), whether sampled at its level or taken from its
    parent's samples: the cubes rebuilt from the returned tree, compared point by point."""
    V, T = sphere_surface(10.0, 40, 80)
    f = LinearField([10.0, 0, 0], 0.3, 0.25, hmax=4.0)
    lo_bb, hi_bb = V.min(axis=0), V.max(axis=0)
    vol = 4.0 / 3.0 * np.pi * 1000.0
    lo, S0, n, child, samples, _, _, known_out = nodes._buckets(
        f, lo_bb, hi_bb, vol, f.min_spacing(), f.max_spacing(), nodes.MARGIN, nodes.LATTICE,
        1 << 34, V, T)
    corner = np.zeros((len(child), 3))
    side = np.zeros(len(child))
    corner[:int(np.prod(n))] = lo + np.indices(n).reshape(3, -1).T * S0
    side[:int(np.prod(n))] = S0
    for t in range(len(child)):           # children come after their parent
        if child[t] >= 0:
            k = child[t] + np.arange(8)
            side[k] = 0.5 * side[t]
            corner[k] = corner[t] + nodes._OFF8 * side[k][:, None]
    assert (child >= 0).sum() > 20 and side.min() < S0 / 8     # a few levels deep
    live = np.flatnonzero(known_out == 0)
    P = corner[live][:, None, :] + nodes._OFF27[None, :, :] * side[live][:, None, None]
    ref = f.spacing(P.reshape(-1, 3)).reshape(-1, 27)
    np.testing.assert_allclose(samples[live], ref, rtol=1e-12)


def test_outside_cells_does_without_where_the_cubes_span_too_far():
    """Cubes whose indices span more than 2^20 along an axis cannot be keyed: the lookup
    answers None (no pruning), not an error; a near set of cubes is answered."""
    V, T = box_surface([0, 0, 0], [4, 4, 4], 4.0)
    lo = np.full(3, -3.0)                        # cubes of side 2: [-3, -1], [-1, 1], ...
    far = np.array([[0, 0, 0], [2 ** 21, 0, 0]], np.int64)
    assert nodes._outside_cells(V, T, lo, 2.0, far) is None
    # outside and free, touched by the surface, inside and free, outside and free
    near = np.array([[0, 0, 0], [1, 1, 1], [2, 2, 2], [5, 5, 5]], np.int64)
    out = nodes._outside_cells(V, T, lo, 2.0, near)
    assert out.tolist() == [True, False, False, True]


def test_tile_interp_is_bilinear_between_every_strideth_lattice_point():
    """The spacing at face candidates from samples on each tile's coarse nodes (every
    stride-th lattice index and the last): a field linear in the lattice indices comes back
    exactly at every lattice point, a sampled point gives its sample, and a point outside
    its tile is refused."""
    rng = np.random.default_rng(11)
    stride = 3
    mu = rng.integers(1, 12, 20)
    mv = rng.integers(1, 12, 20)
    cu = np.where(mu == 1, 1, (mu - 2) // stride + 2)
    cv = np.where(mv == 1, 1, (mv - 2) // stride + 2)
    off = np.cumsum(cu * cv) - cu * cv
    coef = rng.uniform(0.5, 2.0, (20, 3))

    def lin(k, i, j):
        return coef[k, 0] + coef[k, 1] * i + coef[k, 2] * j

    hc = np.empty(int((cu * cv).sum()))
    for k in range(20):
        a = np.minimum(np.arange(cu[k]) * stride, mu[k] - 1)
        b = np.minimum(np.arange(cv[k]) * stride, mv[k] - 1)
        hc[off[k]:off[k] + cu[k] * cv[k]] = lin(k, a[:, None], b[None, :]).ravel()
    t = np.repeat(np.arange(20), mu * mv)
    i = np.concatenate([np.repeat(np.arange(m), n) for m, n in zip(mu, mv)])
    j = np.concatenate([np.tile(np.arange(n), m) for m, n in zip(mu, mv)])
    got = nodes.tile_interp(t, i, j, mu, mv, cu, cv, off, stride, hc)
    np.testing.assert_allclose(got, lin(t, i, j), rtol=1e-13)
    on = (i % stride == 0) & (j % stride == 0)
    assert np.array_equal(got[on], lin(t, i, j)[on])        # the samples themselves, exactly
    from freecad_fuzzymesh.errors import FuzzyMeshError
    with pytest.raises(FuzzyMeshError):
        nodes.tile_interp([0], [mu[0]], [0], mu, mv, cu, cv, off, stride, hc)


def test_outside_cells_answers_a_cube_given_twice_as_its_first_copy():
    """The cube lookup is a hash table: a cube listed twice gets the same answer both times
    (touched by the surface, or free and outside), beside cubes listed once."""
    V, T = box_surface([0, 0, 0], [4, 4, 4], 4.0)
    lo = np.full(3, -3.0)
    cells = np.array([[1, 1, 1], [0, 0, 0], [1, 1, 1], [5, 5, 5], [0, 0, 0], [2, 2, 2]],
                     np.int64)
    out = nodes._outside_cells(V, T, lo, 2.0, cells)
    assert out.tolist() == [False, True, False, True, True, False]
