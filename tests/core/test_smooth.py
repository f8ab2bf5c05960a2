# SPDX-License-Identifier: LGPL-2.1-or-later
"""Laplacian smoothing with guarded moves: never inverts, never lowers the worst element."""
import math

import numpy as np
import pytest

from freecad_fuzzymesh.core import quality as q, smooth


def orient(x, t):
    t = np.array(t, dtype=np.int32).reshape(-1, 4)
    neg = q.tet_volumes(x, t) < 0
    t[neg] = t[neg][:, [0, 2, 1, 3]]
    return t


def kuhn_box(n, jitter, seed=0, face_jitter=True):
    """n^3 lattice cubes, 6 tetrahedra each; interior nodes jittered, face nodes jittered
    in their face (when face_jitter), edge and corner nodes exact."""
    rng = np.random.default_rng(seed)
    g = np.stack(np.meshgrid(*[np.arange(n + 1)] * 3, indexing="ij"), -1).reshape(-1, 3).astype(float)
    idx = lambda i, j, k: (i * (n + 1) + j) * (n + 1) + k
    tets = []
    for i in range(n):
        for j in range(n):
            for k in range(n):
                for p in [(0, 1, 2), (0, 2, 1), (1, 0, 2), (1, 2, 0), (2, 0, 1), (2, 1, 0)]:
                    c = [i, j, k]
                    vs = [idx(*c)]
                    for axis in p:
                        c[axis] += 1
                        vs.append(idx(*c))
                    tets.append(vs)
    on = (g == 0) | (g == n)
    nface = on.sum(axis=1)
    d = rng.uniform(-jitter, jitter, g.shape)
    d[on] = 0.0
    if not face_jitter:
        d[nface >= 1] = 0.0
    d[nface >= 2] = 0.0
    t = orient(g, tets)
    x = g + d
    while True:  # halve the jitter of the nodes of inverted tetrahedra until none is left
        bad = np.unique(t[q.tet_volumes(x, t) <= 0].ravel())
        if not len(bad):
            return x, t, on, nface
        d[bad] *= 0.5
        x = g + d


def worst(x, t):
    return np.sin(np.radians(q.tet_dihedral_angles(x, t))).min()


def test_interior_smoothing_improves_and_keeps_boundary():
    x, t, on, nface = kuhn_box(5, 0.35, 1)
    st = {}
    x2 = smooth.smooth_tets(x, t, iterations=5, stats=st)
    assert (q.tet_volumes(x2, t) > 0).all()
    assert worst(x2, t) >= worst(x, t) - 1e-12
    b = nface > 0
    np.testing.assert_array_equal(x2[b], x[b])
    assert st["moves"][0][0] > 0 and all(m[1] == 0 for m in st["moves"])
    sicn = lambda y: q.tet_sicn(y, t).mean()
    assert sicn(x2) > sicn(x)
    # volume is unchanged when the boundary does not move
    assert math.fsum(q.tet_volumes(x2, t)) == pytest.approx(125.0)


def test_fixed_nodes_stay():
    x, t, on, nface = kuhn_box(4, 0.3, 2)
    fixed = np.zeros(len(x), bool)
    fixed[::3] = True
    x2 = smooth.smooth_tets(x, t, fixed_mask=fixed, iterations=3)
    np.testing.assert_array_equal(x2[fixed], x[fixed])
    assert (x2[~fixed & (nface == 0)] != x[~fixed & (nface == 0)]).any()


def box_projection(n):
    calls = []

    def project(ids, pts):
        calls.append(len(ids))
        out = pts.copy()
        home = X0[ids]
        # each face node goes back onto its own box face
        for c in range(3):
            for v in (0.0, float(n)):
                m = home[:, c] == v
                out[m, c] = v
        return out
    return project, calls


def test_boundary_nodes_slide_on_their_face():
    global X0
    n = 4
    x, t, on, nface = kuhn_box(n, 0.3, 3)
    X0 = x
    fixed = nface >= 2  # CAD edges and vertices
    project, calls = box_projection(n)
    st = {}
    x2 = smooth.smooth_tets(x, t, fixed_mask=fixed, iterations=4, project=project, stats=st)
    assert calls and sum(m[1] for m in st["moves"]) > 0
    assert (q.tet_volumes(x2, t) > 0).all()
    assert worst(x2, t) >= worst(x, t) - 1e-12
    # face nodes stay on their face plane, edge and corner nodes stay put
    face = nface == 1
    np.testing.assert_array_equal(x2[on & face[:, None]], x[on & face[:, None]])
    assert (x2[face] != x[face]).any()
    np.testing.assert_array_equal(x2[fixed], x[fixed])
    assert math.fsum(q.tet_volumes(x2, t)) == pytest.approx(float(n ** 3))


def test_move_refused_when_it_would_invert_or_worsen():
    # node 4 splits the tetrahedron 0123 into four; try three targets for it
    x = np.array([[0, 0, 0], [4, 0, 0], [0, 4, 0], [0, 0, 4], [0.6, 0.6, 0.6]], float)
    t = orient(x, [[4, 1, 2, 3], [0, 4, 2, 3], [0, 1, 4, 3], [0, 1, 2, 4]])
    lib = smooth._lib()
    csr = smooth.node_element_csr(t, len(x))

    def attempt(target, halfway=False):
        y = x.copy()
        n = smooth._run(lib, y, t, 4, None, csr, np.array([4]), np.array([target], float), halfway)
        return n, y

    n, y = attempt([5.0, 5.0, 5.0])  # outside the cavity: inverts
    assert n == 0 and np.array_equal(y, x)
    n, y = attempt([0.2, 0.2, 0.2])  # inside, but the worst element gets worse
    assert n == 0 and np.array_equal(y, x)
    n, y = attempt([1.0, 1.0, 1.0])  # the centroid of 0123: better
    assert n == 1 and np.allclose(y[4], 1.0)
    n, y = attempt([1.4, 1.4, 1.4], halfway=True)  # outside; its half-way point is not
    assert n == 1 and np.allclose(y[4], 1.0)


def test_project_shape_checked():
    x, t, on, nface = kuhn_box(2, 0.2, 4)
    with pytest.raises(ValueError):
        smooth.smooth_tets(x, t, iterations=1, project=lambda ids, p: p[:1],
                           fixed_mask=nface >= 2)


def grid_surface(n, jitter, seed, quads):
    rng = np.random.default_rng(seed)
    g = np.stack(np.meshgrid(np.arange(n + 1.0), np.arange(n + 1.0), indexing="ij"), -1).reshape(-1, 2)
    inner = ((g > 0) & (g < n)).all(axis=1)
    g[inner] += rng.uniform(-jitter, jitter, (inner.sum(), 2))
    x = np.column_stack([g, np.zeros(len(g))])
    idx = lambda i, j: i * (n + 1) + j
    el = []
    for i in range(n):
        for j in range(n):
            a, b, c, d = idx(i, j), idx(i + 1, j), idx(i + 1, j + 1), idx(i, j + 1)
            el += [[a, b, c, d]] if quads else [[a, b, c], [a, c, d]]
    return x, np.array(el, dtype=np.int32), inner


@pytest.mark.parametrize("quads", [False, True])
def test_surface_smoothing(quads):
    x, e, inner = grid_surface(8, 0.4, 5, quads)
    measure = q.scaled_jacobian
    x2 = smooth.smooth_surface(x, e, iterations=5)
    assert measure(x2, e).min() >= measure(x, e).min() - 1e-12
    assert (measure(x2, e) > 0).all()
    np.testing.assert_array_equal(x2[~inner], x[~inner])  # border nodes stay
    assert q.surface_sicn(x2, e).mean() > q.surface_sicn(x, e).mean()
    assert np.allclose(x2[:, 2], 0.0)


def test_surface_smoothing_on_a_cylinder_with_projection():
    # a triangulated cylinder patch (r = 5), nodes pushed off their place along the surface
    n = 10
    th = np.linspace(0, math.pi / 2, n + 1)
    z = np.linspace(0, 5, n + 1)
    T, Z = np.meshgrid(th, z, indexing="ij")
    rng = np.random.default_rng(0)
    inner = (np.arange(n + 1)[:, None] > 0) & (np.arange(n + 1)[:, None] < n) & \
            (np.arange(n + 1)[None, :] > 0) & (np.arange(n + 1)[None, :] < n)
    T = T + np.where(inner, rng.uniform(-0.05, 0.05, T.shape), 0)
    Z = Z + np.where(inner, rng.uniform(-0.2, 0.2, Z.shape), 0)
    x = np.column_stack([5 * np.cos(T).ravel(), 5 * np.sin(T).ravel(), Z.ravel()])
    idx = lambda i, j: i * (n + 1) + j
    e = []
    for i in range(n):
        for j in range(n):
            a, b, c, d = idx(i, j), idx(i + 1, j), idx(i + 1, j + 1), idx(i, j + 1)
            e += [[a, b, c], [a, c, d]]
    e = np.array(e, dtype=np.int32)

    def project(ids, p):
        r = np.hypot(p[:, 0], p[:, 1])
        return np.column_stack([5 * p[:, 0] / r, 5 * p[:, 1] / r, p[:, 2]])

    x2 = smooth.smooth_surface(x, e, iterations=5, project=project)
    np.testing.assert_allclose(np.hypot(x2[:, 0], x2[:, 1]), 5.0)
    assert q.surface_sicn(x2, e).min() >= q.surface_sicn(x, e).min() - 1e-9
    assert q.surface_sicn(x2, e).mean() > q.surface_sicn(x, e).mean()
