# SPDX-License-Identifier: LGPL-2.1-or-later
"""Node sampling of faces: closed-form surface points, trimmed domains, spacing on faces."""
import numpy as np

import FreeCAD
import Part

import freecad_fuzzymesh as fm
from freecad_fuzzymesh.cad.domain import Domain, FACE, surface_points, _in_face_domain
from freecad_fuzzymesh.core.density import SpacingField

V = FreeCAD.Vector


def test_closed_form_points_match_freecad():
    shapes = [Part.makeCylinder(3, 7, V(1, 2, 3), V(1, 1, 0.3)),
              Part.makeBox(4, 5, 6, V(1, 1, 1), V(0.2, 1, 0.1))]
    rng = np.random.default_rng(0)
    for shape in shapes:
        for face in shape.Faces:
            u0, u1, v0, v1 = face.ParameterRange
            UV = np.column_stack([rng.uniform(u0, u1, 50), rng.uniform(v0, v1, 50)])
            ref = np.array([tuple(face.valueAt(float(a), float(b))) for a, b in UV])
            assert np.abs(surface_points(face, UV) - ref).max() < 1e-9


def test_trimmed_domain_matches_exact_test():
    plate = Part.makeBox(100, 40, 10).cut(Part.makeCylinder(5, 10, V(50, 20, 0)))
    top = [f for f in plate.Faces if abs(f.CenterOfMass.z - 10) < 1e-9][0]
    u0, u1, v0, v1 = top.ParameterRange
    nu, nv = 120, 50
    gu = u0 + (np.arange(nu) + 0.5) * (u1 - u0) / nu
    gv = v0 + (np.arange(nv) + 0.5) * (v1 - v0) / nv
    UV = np.stack(np.meshgrid(gu, gv, indexing="ij"), axis=-1).reshape(-1, 2)
    P = surface_points(top, UV)
    rim = np.array([tuple(p) for e in top.Edges for p in e.discretize(Distance=2.0)])
    got = _in_face_domain(top, UV, P, (nu, nv), rim, np.full(len(rim), 2.0))
    exact = np.array([top.isPartOfDomain(float(a), float(b)) for a, b in UV])
    assert np.array_equal(got, exact)
    assert (~exact).sum() > 0   # the hole is really there


def test_face_nodes_follow_the_spacing():
    shape = Part.makeSphere(20)
    dom = Domain(shape)
    ns = dom.sample(SpacingField([fm.Uniform(2.0).to_core()]))
    face_pts = ns.points[ns.kind == FACE]
    assert np.abs(np.linalg.norm(face_pts, axis=1) - 20).max() < 1e-9
    from scipy.spatial import cKDTree
    d, _ = cKDTree(ns.points).query(face_pts, k=2)
    assert 0.85 * 2.0 <= np.median(d[:, 1]) <= 1.15 * 2.0
    assert d[:, 1].min() >= 0.8 * 2.0


def test_trimmed_curved_face_matches_exact_test():
    # a cylinder with a radial hole: its side face is trimmed by a closed curve
    body = Part.makeCylinder(10, 40).cut(Part.makeCylinder(3, 30, V(-15, 0, 20), V(1, 0, 0)))
    side = [f for f in body.Faces if isinstance(f.Surface, Part.Cylinder)
            and abs(f.Surface.Radius - 10) < 1e-9][0]
    u0, u1, v0, v1 = side.ParameterRange
    nu, nv = 180, 120
    gu = u0 + (np.arange(nu) + 0.5) * (u1 - u0) / nu
    gv = v0 + (np.arange(nv) + 0.5) * (v1 - v0) / nv
    UV = np.stack(np.meshgrid(gu, gv, indexing="ij"), axis=-1).reshape(-1, 2)
    P = surface_points(side, UV)
    h = 1.0
    rim = np.array([tuple(p) for e in side.Edges for p in e.discretize(Distance=h)])
    got = _in_face_domain(side, UV, P, (nu, nv), rim, np.full(len(rim), h))
    exact = np.array([side.isPartOfDomain(float(a), float(b)) for a, b in UV])
    assert (~exact).sum() > 100
    assert np.array_equal(got, exact)


def test_edge_nodes_run_along_the_curve_parameter():
    shape = Part.makeBox(10, 20, 30)
    dom = Domain(shape)
    ns = dom.sample(SpacingField([fm.Uniform(3.0).to_core()]))
    P = ns.points
    for ei, edge in enumerate(dom.edges):
        ids, pars = ns.edge_nodes[ei]
        ref = np.array([tuple(edge.valueAt(float(t))) for t in pars])
        assert np.abs(P[ids] - ref).max() < 1e-9, ei


def test_face_with_an_inner_edge():
    # a plane split by an edge inside it (an open wire of the face): sampled, not a crash
    s = Part.makePlane(40, 40).generalFuse([Part.makePlane(40, 10, V(0, 20, 0), V(0, 1, 0))])[0]
    dom = Domain(s)
    ns = dom.sample(SpacingField([fm.Uniform(4.0).to_core()]))
    big = [i for i, f in enumerate(dom.faces) if abs(f.Area - 1600) < 1e-6][0]
    assert (ns.entity[ns.kind == FACE] == big).sum() > 50
