# SPDX-License-Identifier: LGPL-2.1-or-later
"""Quality measures on elements whose values are worked out by hand."""
import math

import numpy as np
import pytest

from freecad_fuzzymesh.core import quality as q
from freecad_fuzzymesh.core.mesh import TET_EDGES, Mesh

REG_DIHEDRAL = math.degrees(math.acos(1.0 / 3.0))  # 70.5288


def smesh(p):
    """Nodes and one tetra in SMESH orientation (swap 1 and 2 if needed)."""
    p = np.asarray(p, float)
    t = np.array([[0, 1, 2, 3]])
    if q.tet_volumes(p, t)[0] < 0:
        t = np.array([[0, 2, 1, 3]])
    return p, t


def regular():
    return smesh([[1, 1, 1], [1, -1, -1], [-1, 1, -1], [-1, -1, 1]])


def corner():
    return smesh([[0, 0, 0], [1, 0, 0], [0, 1, 0], [0, 0, 1]])


def sliver(h):
    return smesh([[1, 0, h], [-1, 0, h], [0, 1, -h], [0, -1, -h]])


def test_regular_tet_is_one_everywhere():
    p, t = regular()
    assert q.tet_volumes(p, t)[0] == pytest.approx(8.0 / 3.0)  # edge 2*sqrt2: a^3/(6 sqrt2)
    np.testing.assert_allclose(q.tet_dihedral_angles(p, t), REG_DIHEDRAL)
    assert q.tet_sicn(p, t)[0] == pytest.approx(1.0)
    assert q.tet_gamma(p, t)[0] == pytest.approx(1.0)
    assert q.tet_radius_ratio(p, t)[0] == pytest.approx(1.0)
    assert q.tet_circumradius(p, t)[0] == pytest.approx(math.sqrt(3.0))
    assert q.tet_inradius(p, t)[0] == pytest.approx(math.sqrt(3.0) / 3.0)


def test_right_corner_tet():
    p, t = corner()
    # V = 1/6; edges 1, 1, 1, sqrt2 x3 -> sum l^2 = 9; face areas 1/2 x3, sqrt3/2 ->
    # sum A^2 = 3/2; SICN = 18 V / sqrt(9 * 3/2) = sqrt(2/3) (gmsh 4.15 says 0.81649658)
    assert q.tet_volumes(p, t)[0] == pytest.approx(1.0 / 6.0)
    assert q.tet_sicn(p, t)[0] == pytest.approx(math.sqrt(2.0 / 3.0))
    # r = 3V/S = 0.5 / (1.5 + sqrt3/2), R = sqrt3/2 -> gamma = 3r/R = sqrt3 - 1
    assert q.tet_gamma(p, t)[0] == pytest.approx(math.sqrt(3.0) - 1.0)
    assert q.tet_radius_ratio(p, t)[0] == pytest.approx(1.0 / (math.sqrt(3.0) - 1.0))
    d = np.sort(q.tet_dihedral_angles(p, t)[0])
    # three right angles along the axes; the slanted face meets each axis plane at
    # acos(1/sqrt3) = 54.7356 deg
    np.testing.assert_allclose(d, [math.degrees(math.acos(1 / math.sqrt(3)))] * 3 + [90.0] * 3)


@pytest.mark.parametrize("h", [0.05, 0.2])
def test_sliver(h):
    p, t = sliver(h)
    # |V| = 8h/6; sum l^2 = 8 + 4 (2 + 4h^2); four faces of area sqrt(1+4h^2)
    # SICN = 24 h / sqrt(16 (1+h^2) * 4 (1+4h^2))  (gmsh: 0.14906936 for h = 0.05)
    assert q.tet_volumes(p, t)[0] == pytest.approx(4.0 * h / 3.0)
    sicn = 3 * h / math.sqrt((1 + h * h) * (1 + 4 * h * h))
    assert q.tet_sicn(p, t)[0] == pytest.approx(sicn)
    # circumcentre at the origin: R = sqrt(1+h^2); four congruent faces of area sqrt(1+4h^2)
    assert q.tet_gamma(p, t)[0] == pytest.approx(3 * h / math.sqrt((1 + 4 * h * h) * (1 + h * h)))
    d = q.tet_dihedral_angles(p, t)[0]
    lo = math.degrees(math.acos(1.0 / (1 + 4 * h * h)))
    hi = math.degrees(math.acos((4 * h * h - 1) / (1 + 4 * h * h)))
    np.testing.assert_allclose(np.sort(d), [lo] * 4 + [hi] * 2)


def test_flat_and_inverted():
    p, t = sliver(0.0)
    assert q.tet_sicn(p, t)[0] == 0.0
    assert q.tet_gamma(p, t)[0] == 0.0
    assert q.tet_radius_ratio(p, t)[0] == math.inf
    p, t = regular()
    inv = t[:, [0, 2, 1, 3]]
    assert q.tet_sicn(p, inv)[0] == pytest.approx(-1.0)
    assert q.tet_gamma(p, inv)[0] == pytest.approx(-1.0)
    s = q.tet_summary(p, np.vstack([t, inv]))
    assert s["inverted"] == 1 and s["min_sicn"] == pytest.approx(-1.0)


def test_needle_has_fine_angles_but_low_sicn():
    e = 0.1
    p, t = smesh([[0, 0, 0], [e, 0, 0], [0, e, 0], [0, 0, 1]])
    # sum l^2 = 3 + 6 e^2, V = e^2/6, face areas e^2/2, e/2, e/2, e sqrt(2+e^2)/2
    # (gmsh: 0.17107144 for e = 0.1)
    a2 = e ** 4 / 4 + e * e / 2 + e * e * (2 + e * e) / 4
    assert q.tet_sicn(p, t)[0] == pytest.approx(3 * e * e / math.sqrt((3 + 6 * e * e) * a2))
    assert q.tet_sicn(p, t)[0] == pytest.approx(0.17107144, abs=1e-8)
    assert q.tet_gamma(p, t)[0] == pytest.approx(0.16888336, abs=1e-8)
    d = np.sort(q.tet_dihedral_angles(p, t)[0])
    slanted = math.sqrt(2 / e ** 2 + 1)
    expect = sorted([math.degrees(math.acos((1 / e) / slanted))] * 2
                    + [math.degrees(math.acos(1 / slanted))] + [90.0] * 3)
    np.testing.assert_allclose(d, expect)


def test_scale_invariance_and_summary():
    p, t = corner()
    for s in (1e-6, 1e6):
        assert q.tet_sicn(p * s, t)[0] == pytest.approx(q.tet_sicn(p, t)[0])
        assert q.tet_gamma(p * s, t)[0] == pytest.approx(q.tet_gamma(p, t)[0])
    m = Mesh(p, t, "tetra4")
    s = m.quality()
    for key in ("min_dihedral_deg", "p1_dihedral_deg", "max_dihedral_deg", "min_sicn",
                "mean_sicn", "min_gamma", "max_radius_ratio", "inverted"):
        assert key in s
    assert s["max_dihedral_deg"] == pytest.approx(90.0)


def tri(points):
    p = np.array([[x, y, 0.0] for x, y in points])
    return p, np.arange(len(points))[None, :]


def test_equilateral_triangle():
    p, t = tri([(0, 0), (1, 0), (0.5, math.sqrt(3) / 2)])
    np.testing.assert_allclose(q.triangle_angles(p, t), 60.0)
    assert q.aspect_ratio(p, t)[0] == pytest.approx(1.0)
    assert q.scaled_jacobian(p, t)[0] == pytest.approx(1.0)
    assert q.surface_sicn(p, t)[0] == pytest.approx(1.0)


def test_right_isoceles_triangle():
    p, t = tri([(0, 0), (1, 0), (0, 1)])
    np.testing.assert_allclose(q.triangle_angles(p, t)[0], [90, 45, 45])
    assert q.aspect_ratio(p, t)[0] == pytest.approx((math.sqrt(2) + 1) / math.sqrt(3))
    assert q.scaled_jacobian(p, t)[0] == pytest.approx(math.sin(math.pi / 4) * 2 / math.sqrt(3))
    assert q.surface_sicn(p, t)[0] == pytest.approx(math.sqrt(3) / 2)


def test_square_rectangle_rhombus():
    p, t = tri([(0, 0), (1, 0), (1, 1), (0, 1)])
    np.testing.assert_allclose(q.quad_angles(p, t), 90.0)
    assert q.aspect_ratio(p, t)[0] == pytest.approx(1.0)
    assert q.scaled_jacobian(p, t)[0] == pytest.approx(1.0)
    assert q.surface_sicn(p, t)[0] == pytest.approx(1.0)
    p, t = tri([(0, 0), (2, 0), (2, 1), (0, 1)])
    assert q.aspect_ratio(p, t)[0] == pytest.approx(2.0)
    assert q.scaled_jacobian(p, t)[0] == pytest.approx(1.0)
    assert q.surface_sicn(p, t)[0] == pytest.approx(0.8)  # 2*2*1/(4+1)
    s3 = math.sqrt(3) / 2
    p, t = tri([(0, 0), (1, 0), (1.5, s3), (0.5, s3)])
    np.testing.assert_allclose(q.quad_angles(p, t)[0], [60, 120, 60, 120])
    assert q.aspect_ratio(p, t)[0] == pytest.approx(1.0)
    assert q.scaled_jacobian(p, t)[0] == pytest.approx(s3)
    assert q.surface_sicn(p, t)[0] == pytest.approx(s3)
    s = Mesh(p, t, "quad4").quality()
    assert s["min_angle_deg"] == pytest.approx(60) and s["max_angle_deg"] == pytest.approx(120)


def test_folded_quad_is_negative():
    p, t = tri([(0, 0), (1, 0), (0.2, 0.2), (0, 1)])  # n2 pulled inside: reflex corner
    assert q.scaled_jacobian(p, t)[0] < 0


def tet10(p, t, d=0.0):
    """Straight tetra10 of one tetra, with mid-node of edge 01 moved by d (x1 - x0)."""
    c = t[0]
    mids = [0.5 * (p[c[i]] + p[c[j]]) for i, j in TET_EDGES]
    mids[0] = mids[0] + d * (p[c[1]] - p[c[0]])
    nodes = np.vstack([p, mids])
    return nodes, np.array([list(c) + [4, 5, 6, 7, 8, 9]])


def test_tet10_jacobian_ratio():
    p, t = corner()
    n, e = tet10(p, t)
    np.testing.assert_allclose(q.tet10_jacobian_ratios(n, e), 1.0)
    # mid-node of edge 01 moved along the edge by d: det J = 1 + 4d at n0, 1 - 4d at n1
    for d in (0.1, 0.3):
        n, e = tet10(p, t, d)
        r = q.tet10_jacobian_ratios(n, e)[0]
        assert r[0] == pytest.approx(1 + 4 * d) and r[1] == pytest.approx(1 - 4 * d)
        assert r.min() == pytest.approx(1 - 4 * d)
    s = Mesh(n, e, "tetra10").quality()
    assert s["negative_jacobian"] == 1 and s["min_jacobian_ratio"] == pytest.approx(-0.2)


def test_tria6_and_quad8_straight_are_one():
    p, t = tri([(0, 0), (1, 0), (0, 1)])
    mids = [0.5 * (p[i] + p[j]) for i, j in ((0, 1), (1, 2), (2, 0))]
    n = np.vstack([p, mids])
    np.testing.assert_allclose(q.surface2_jacobian_ratios(n, np.array([[0, 1, 2, 3, 4, 5]])), 1.0)
    p, t = tri([(0, 0), (2, 0), (2.5, 1), (0, 1)])
    mids = [0.5 * (p[i] + p[(i + 1) % 4]) for i in range(4)]
    n = np.vstack([p, mids])
    e = np.array([list(range(8))])
    np.testing.assert_allclose(q.surface2_jacobian_ratios(n, e), 1.0)
    # mid-node of edge 01 moved along the edge by d (x1 - x0): as for a 3-node bar,
    # dx/dxi = 1 + 4d at n0 and 1 - 4d at n1, where the element folds for d > 1/4
    n2 = n.copy()
    n2[4] += 0.3 * (n[1] - n[0])
    r = q.surface2_jacobian_ratios(n2, e)[0]
    assert r[0] == pytest.approx(1 + 4 * 0.3) and r[1] == pytest.approx(1 - 4 * 0.3)
    assert Mesh(n2, e, "quad8").quality()["negative_jacobian"] == 1
