# SPDX-License-Identifier: LGPL-2.1-or-later
"""Second-order elements never fold (core.order2.unfold): a mid-side node that would fold
its element goes back to the straight chord and is counted; inverted corners are an error."""
import numpy as np
import pytest

from freecad_fuzzymesh.core import order2
from freecad_fuzzymesh.core import quality as q
from freecad_fuzzymesh.core.mesh import Mesh, TET_EDGES
from freecad_fuzzymesh.errors import MeshingError

# an SMESH-oriented corner tetrahedron: det[b-a, c-a, d-a] < 0
CORNERS = np.array([[0, 0, 0], [0, 1, 0], [1, 0, 0], [0, 0, 1]], dtype=np.float64)


def tet10(corners=CORNERS, push=None):
    """One tetra10 on *corners*; push = (mid-node k, offset vector) moves one mid-node."""
    mids = np.array([0.5 * (corners[i] + corners[j]) for i, j in TET_EDGES])
    if push is not None:
        mids[push[0]] += push[1]
    return np.vstack([corners, mids]), np.arange(10)[None, :]


def test_straight_tetra10_is_left_alone():
    P, E = tet10()
    out, moved = order2.unfold(P, E, "tetra10")
    assert len(moved) == 0 and np.array_equal(out, P)


def test_folding_mid_node_goes_back_to_its_chord():
    # the mid-node of edge 01 pushed past the opposite face: det J < 0 at node 1
    P, E = tet10(push=(0, np.array([0.0, 0.45, 0.0])))
    assert q.signed_jacobian_ratios(P, E, "tetra10").min() <= 0
    out, moved = order2.unfold(P, E, "tetra10")
    assert moved.tolist() == [4]
    assert np.allclose(out[4], 0.5 * (P[0] + P[1]))
    assert q.signed_jacobian_ratios(out, E, "tetra10").min() > 0


def test_only_the_folding_element_is_straightened():
    """Two tetrahedra sharing the face of nodes 0 1 2 and the (gently curved) mid-node of
    edge 0-1; a mid-node of the second only, pushed through it, folds it: that one goes
    back to its chord, the shared curved one stays."""
    P, E = tet10(push=(0, np.array([-0.05, 0.0, 0.0])))        # mid-node 4 of edge 0-1
    corners = [0, 2, 1, 10]                                     # below the face 0 1 2
    apex = np.array([0.0, 0.0, -1.0])
    X = np.vstack([P, apex])
    ids = []
    for i, j in TET_EDGES:
        a, b = corners[i], corners[j]
        if {a, b} == {0, 1}:
            ids.append(4)
            continue
        X = np.vstack([X, 0.5 * (X[a] + X[b])])
        ids.append(len(X) - 1)
    pushed = ids[4]                                             # edge 13: node 2 - apex
    X[pushed] += np.array([0.0, 0.0, 0.9])
    E2 = np.vstack([E, [corners + ids]])
    r = q.signed_jacobian_ratios(X, E2, "tetra10").min(axis=1)
    assert r[0] > order2.MIN_RATIO and r[1] <= 0
    out, moved = order2.unfold(X, E2, "tetra10")
    assert pushed in moved.tolist() and 4 not in moved.tolist()
    assert np.allclose(out[4], X[4])
    assert q.signed_jacobian_ratios(out, E2, "tetra10").min() > 0


def test_inverted_corners_raise_instead_of_passing():
    bad = CORNERS[[0, 2, 1, 3]]                    # the other orientation: inverted for SMESH
    P, E = tet10(bad)
    # the plain ratio divides by the element's own determinant and calls it perfect
    assert q.tet10_jacobian_ratios(P, E).min() == pytest.approx(1.0)
    assert q.signed_jacobian_ratios(P, E, "tetra10").max() == pytest.approx(-1.0)
    with pytest.raises(MeshingError, match="non-positive Jacobian"):
        order2.unfold(P, E, "tetra10", what="tetrahedron")


def quad8(corners):
    c = np.array([[x, y, 0.0] for x, y in corners])
    mids = [0.5 * (c[i] + c[(i + 1) % 4]) for i in range(4)]
    return np.vstack([c, mids]), np.arange(8)[None, :]


def test_quad8_with_a_reflex_corner_raises():
    P, E = quad8([(0, 0), (2, 0), (0.5, 0.5), (0, 2)])         # corner 2 is reflex
    assert q.surface2_jacobian_ratios(P, E).min() == pytest.approx(1.0)
    assert q.signed_jacobian_ratios(P, E, "quad8").min() < 0
    with pytest.raises(MeshingError):
        order2.unfold(P, E, "quad8")


def test_tria6_fold_is_repaired_and_reported():
    c = np.array([[0, 0, 0], [1, 0, 0], [0, 1, 0]], dtype=np.float64)
    mids = np.array([[0.5, 0, 0], [0.5, 0.5, 0], [0, 0.5, 0]])
    mids[0] += np.array([0.3, 0.0, 0.0])                       # 1 - 4 d < 0 at node 1
    P, E = np.vstack([c, mids]), np.arange(6)[None, :]
    assert Mesh(P, E, "tria6").quality()["negative_jacobian"] == 1
    out, moved = order2.unfold(P, E, "tria6")
    assert moved.tolist() == [3]
    m = Mesh(out, E, "tria6", stats={"order2_straightened": len(moved)})
    rep = m.quality()
    assert rep["negative_jacobian"] == 0 and rep["straightened_midnodes"] == 1
