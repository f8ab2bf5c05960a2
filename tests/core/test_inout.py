# SPDX-License-Identifier: LGPL-2.1-or-later
"""The IN/OUT kernel against exact answers on closed triangulations."""
import numpy as np
import pytest

from freecad_fuzzymesh.core import inout

CUBE_V = np.array([[0, 0, 0], [1, 0, 0], [1, 1, 0], [0, 1, 0],
                   [0, 0, 1], [1, 0, 1], [1, 1, 1], [0, 1, 1]], float)
CUBE_T = np.array([[0, 2, 1], [0, 3, 2], [4, 5, 6], [4, 6, 7], [0, 1, 5], [0, 5, 4],
                   [1, 2, 6], [1, 6, 5], [2, 3, 7], [2, 7, 6], [3, 0, 4], [3, 4, 7]])


def test_random_points_in_cube():
    rng = np.random.default_rng(0)
    P = rng.uniform(-0.5, 1.5, (200000, 3))
    exact = np.all((P > 0) & (P < 1), axis=1)
    for axis in range(3):
        assert np.array_equal(inout.inside(CUBE_V, CUBE_T, P, axis=axis), exact)


def test_rays_through_edges_and_vertices_count_once():
    # lattice points whose rays hit the cube's vertices, edges and diagonals exactly
    g = np.mgrid[0.25:1:0.25, 0.25:1:0.25, 0.25:1:0.25].reshape(3, -1).T
    g = np.vstack([g, [[0.5, 0.5, 0.5], [0.5, 0.0, 0.0] + np.array([0, 0.5, 0.5])]])
    assert inout.inside(CUBE_V, CUBE_T, g).all()
    outside = g + np.array([0.0, 2.0, 0.0])
    assert not inout.inside(CUBE_V, CUBE_T, outside).any()
    # rays exactly along the cube's edges' projections (y, z on the boundary lines)
    diag = np.array([[0.3, 0.5, 0.5], [0.7, 0.25, 0.75], [0.5, 0.9999, 0.0001]])
    assert inout.inside(CUBE_V, CUBE_T, diag).all()


def test_sphere_and_scaling():
    # an octahedron subdivided, pushed to the unit sphere
    v = np.array([[1, 0, 0], [-1, 0, 0], [0, 1, 0], [0, -1, 0], [0, 0, 1], [0, 0, -1]], float)
    t = np.array([[0, 2, 4], [2, 1, 4], [1, 3, 4], [3, 0, 4], [2, 0, 5], [1, 2, 5], [3, 1, 5], [0, 3, 5]])
    for _ in range(4):
        mids = {}
        nt = []
        vl = list(v)

        def mid(a, b):
            k = (min(a, b), max(a, b))
            if k not in mids:
                m = (vl[a] + vl[b]) / 2
                vl.append(m / np.linalg.norm(m))
                mids[k] = len(vl) - 1
            return mids[k]
        for a, b, c in t:
            ab, bc, ca = mid(a, b), mid(b, c), mid(c, a)
            nt += [[a, ab, ca], [ab, b, bc], [ca, bc, c], [ab, bc, ca]]
        v, t = np.array(vl), np.array(nt)
    rng = np.random.default_rng(3)
    P = rng.uniform(-1.2, 1.2, (50000, 3))
    r = np.linalg.norm(P, axis=1)
    clear = (r < 0.98) | (r > 1.0)
    for scale in (1.0, 1e9, 1e-9):
        got = inout.inside(v * scale, t, P * scale)
        assert np.array_equal(got[clear], (r < 1)[clear]), scale


def test_bad_triangulation_is_an_error():
    from freecad_fuzzymesh.errors import FuzzyMeshError
    with pytest.raises(FuzzyMeshError):
        inout.inside(CUBE_V, CUBE_T + 10, np.zeros((1, 3)))


def test_one_index_answers_every_question_as_a_fresh_one():
    """An InsideTest asked many times (as the volume fill asks at each octree level) gives
    what a test built for each question gives, on every axis and with three votes; once
    closed it refuses to answer rather than read freed memory."""
    rng = np.random.default_rng(5)
    with inout.InsideTest(CUBE_V, CUBE_T, votes=3) as test3:
        tests = [inout.InsideTest(CUBE_V, CUBE_T, axis=a) for a in range(3)]
        for _ in range(5):
            P = rng.uniform(-0.5, 1.5, (3000, 3))
            exact = np.all((P > 0) & (P < 1), axis=1)
            for a, t in enumerate(tests):
                assert np.array_equal(t(P), exact), a
            assert np.array_equal(test3(P), exact)
        assert test3.handle(0) and test3.handle(2) and tests[1].handle(0) is None
    for t in tests:
        t.close()
    from freecad_fuzzymesh.errors import FuzzyMeshError
    with pytest.raises(FuzzyMeshError, match="closed"):
        test3(np.zeros((1, 3)))
    # the non-finite point is outside, as in a one-off test
    assert inout.inside(CUBE_V, CUBE_T, [[np.nan, 0.5, 0.5], [0.5, 0.5, 0.5]]).tolist() == \
        [False, True]
