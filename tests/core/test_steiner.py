# SPDX-License-Identifier: LGPL-2.1-or-later
"""Slivers between boundary nodes: one new interior node where no flip can help."""
import math

import numpy as np

from freecad_fuzzymesh.core import quality as q, steiner
from freecad_fuzzymesh.core.smooth import hull_faces


def orient(x, t):
    t = np.array(t, dtype=np.int64).reshape(-1, 4)
    neg = q.tet_volumes(x, t) < 0
    t[neg] = t[neg][:, [0, 2, 1, 3]]
    return t


def bipyramid(flat=True):
    """A square of side 1 in z = 0 between apexes at z = +-0.7: the flat tetrahedron of the
    square's corners, two tetrahedra above it (split along one diagonal) and two below (the
    other diagonal), as a recovered surface mesh leaves it when every node is fixed."""
    x = np.array([[0, 0, 0], [1, 0, 0], [1, 1, 0], [0, 1, 0], [0.5, 0.5, 0.7],
                  [0.5, 0.5, -0.7]], float)
    t = [[0, 1, 2, 3], [0, 1, 2, 4], [0, 2, 3, 4], [1, 2, 3, 5], [1, 3, 0, 5]]
    return x, orient(x, t)


def test_flat_element_gets_an_interior_node():
    x, t = bipyramid()
    w = steiner.worst_angles(x, t)
    assert w.min() < 1e-6                       # the square's own tetrahedron is flat
    hull = hull_faces(t.astype(np.int32))
    stats = {}
    x2, t2, lab, added = steiner.split_slivers(x, t, hull, labels=np.zeros(len(t), np.int32),
                                               stats=stats)
    assert added == 1 and stats["steiner_nodes"] == 1 and len(x2) == len(x) + 1
    assert np.allclose(x2[:len(x)], x)           # no node moved
    assert np.allclose(x2[-1], [0.5, 0.5, 0.0])  # the centre of the flat element
    assert (q.tet_volumes(x2, t2) > 0).all()
    assert math.isclose(q.tet_volumes(x2, t2).sum(), q.tet_volumes(x, t).sum(), rel_tol=1e-12)
    assert steiner.worst_angles(x2, t2).min() > 30.0
    key = lambda f: set(map(tuple, np.sort(f, axis=1)))   # noqa: E731
    assert key(hull_faces(t2)) == key(hull)      # the boundary is untouched
    assert lab is not None and len(lab) == len(t2) and (lab == 0).all()


def test_constrained_face_stops_the_cavity():
    """The face between the flat element and one of its neighbours is a boundary face (an
    interface): the cavity cannot cross it, and the centre does not see it from the flat
    side, so nothing changes."""
    x, t = bipyramid()
    hull = hull_faces(t.astype(np.int32))
    inner = np.array([t[1][[0, 1, 2]]], np.int32)    # the face the flat element shares with t[1]
    x2, t2, _, added = steiner.split_slivers(x, t, np.vstack([hull, inner]))
    assert added == 0 and len(x2) == len(x) and np.array_equal(np.sort(t2, 1), np.sort(t, 1))


def test_worst_angles_match_the_dihedral_angles():
    rng = np.random.default_rng(3)
    x = rng.uniform(size=(40, 3))
    t = orient(x, [rng.choice(40, 4, replace=False) for _ in range(200)])
    A = q.tet_dihedral_angles(x, t)
    assert np.allclose(steiner.worst_angles(x, t), np.minimum(A.min(1), 180 - A.max(1)),
                       atol=1e-7)
    # an inverted element (two nodes swapped) counts as flat: 0 degrees
    assert (steiner.worst_angles(x, t[:, [1, 0, 2, 3]]) == 0.0).all()


def test_good_mesh_is_returned_as_it_is():
    x, t = bipyramid()
    t = t[1:]   # without the flat element: a hole in the middle, but every element is good
    x2, t2, lab, added = steiner.split_slivers(x, t, hull_faces(t.astype(np.int32)))
    assert added == 0 and lab is None and np.array_equal(t2, t)


def test_cavity_predicates_match_their_linear_algebra():
    rng = np.random.default_rng(4)
    t = np.arange(4)
    for i in range(2000):
        P = rng.random((4, 3))
        p = rng.random(3)
        a, b, c, d = P
        x = np.linalg.solve(np.array([b - a, c - a, d - a]),
                            0.5 * np.array([(b - a) @ (b - a), (c - a) @ (c - a), (d - a) @ (d - a)]))
        assert steiner._in_sphere(P, t, p) == ((p - a - x) @ (p - a - x) < (x @ x) * (1 - 1e-12))
        q = list(P)
        q[i % 4] = p
        ref = -np.dot(np.cross(q[1] - q[0], q[2] - q[0]), q[3] - q[0])
        assert abs(steiner._signed6_face(P, t, i % 4, p) - ref) <= 1e-12 * max(1.0, abs(ref))
    flat = np.array([[0, 0, 0], [1, 0, 0], [0, 1, 0], [1, 1, 0]], float)
    assert steiner._in_sphere(flat, t, np.array([0.5, 0.5, 3.0]))


def test_the_optimiser_s_topology_gives_the_same_result():
    # the neighbours and qualities handed on by optimize.improve stand
    # for the ones split_slivers would find itself: the same new nodes and elements
    from freecad_fuzzymesh.core import optimize
    x, t = bipyramid()
    hull = hull_faces(t.astype(np.int32))
    topo = {}
    # (with flips the optimiser would remove the flat element itself: here it only
    # hands the mesh on)
    x1, t1 = optimize.improve(x, t.astype(np.int32), hull, flips=False, smoothing=False,
                              topology=topo)
    assert steiner.worst_angles(x1, t1).min() < 1e-6
    a = steiner.split_slivers(x1, t1, hull, topology=topo)
    b = steiner.split_slivers(x1, t1, hull)
    assert a[3] == b[3] == 1
    np.testing.assert_array_equal(a[0], b[0])
    np.testing.assert_array_equal(a[1], b[1])
    # a topology of other elements is refused, not used
    bad = {k: v[:-1] for k, v in topo.items()}
    try:
        steiner.split_slivers(x1, t1, hull, topology=bad)
    except Exception as exc:
        assert "topology" in str(exc)
    else:
        raise AssertionError("a mismatched topology was accepted")
