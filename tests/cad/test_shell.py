# SPDX-License-Identifier: LGPL-2.1-or-later
"""Shell meshes (issue 7): all-quad meshes of curved faces, groups, order 2, picked faces."""
import os
import sys

import numpy as np
import pytest

if __name__ == "__main__":
    sys.path.insert(0, os.path.join(os.path.dirname(os.path.abspath(__file__)), "..", ".."))
    from freecad_fuzzymesh import freecad_env
    freecad_env.ensure()
FreeCAD = pytest.importorskip("FreeCAD")
import Part  # noqa: E402

import freecad_fuzzymesh as fm  # noqa: E402
from freecad_fuzzymesh import shell  # noqa: E402
from freecad_fuzzymesh.mesher import build_field  # noqa: E402
from freecad_fuzzymesh.core import quads as Q  # noqa: E402
from freecad_fuzzymesh.core.surface import SurfaceMesh  # noqa: E402

sys.path.insert(0, os.path.join(os.path.dirname(__file__), "..", "..", "examples"))


def _face_of(shape, kind):
    return [f for f in shape.Faces if type(f.Surface).__name__ == kind][0]


def cylinder_side():
    return _face_of(Part.makeCylinder(10, 30), "Cylinder")


def spherical_cap():
    sphere = Part.makeSphere(20, FreeCAD.Vector(), FreeCAD.Vector(0, 0, 1), 40, 90)
    return _face_of(sphere, "Sphere")


def bspline_face():
    pts = [[FreeCAD.Vector(10 * i, 10 * j, 3 * np.sin(i) * np.cos(j)) for j in range(5)]
           for i in range(5)]
    s = Part.BSplineSurface()
    s.interpolate(pts)
    return s.toShape()


def bellows():
    import bellows as ex
    return ex.bellows_shape()


def ellipsoid():
    m = FreeCAD.Matrix(2, 0, 0, 0, 0, 1, 0, 0, 0, 0, 0.7, 0, 0, 0, 0, 1)
    return Part.makeSphere(10).transformGeometry(m)      # a B-spline surface with two poles


CASES = {"cylinder": (cylinder_side, 2.0), "cap": (spherical_cap, 2.5),
         "bspline": (bspline_face, 2.5), "bellows": (bellows, 4.0),
         "ellipsoid": (ellipsoid, 2.0)}


def _mesh(shape, h, **kw):
    return shell.mesh_shell(shape, build_field([fm.Uniform(h)]), **kw)


@pytest.mark.parametrize("name", sorted(CASES))
def test_all_quad_quality(name):
    make, h = CASES[name]
    shape = make()
    mesh = _mesh(shape, h, quads=True, smoothing=5)
    assert mesh.element_type == "quad4" and not mesh.is_mixed
    rep = Q.quad_report(mesh.nodes, mesh.elements)
    assert 30.0 <= rep["min_angle_deg"] and rep["max_angle_deg"] <= 150.0, rep
    assert rep["frac_sj_ge_0.3"] >= 0.99, rep
    s = SurfaceMesh(mesh.nodes, mesh.elements)
    assert s.is_manifold() and not s.non_manifold_edges()
    # final quad edges come out at about the requested spacing
    e = np.unique(np.sort(mesh.elements[:, Q.QUAD_EDGES].reshape(-1, 2), axis=1), axis=0)
    mean = np.linalg.norm(mesh.nodes[e[:, 0]] - mesh.nodes[e[:, 1]], axis=1).mean()
    assert 0.8 * h < mean < 1.2 * h
    # nodes on the surface
    from freecad_fuzzymesh.cad.domain import Domain
    dom = Domain(shape)
    for fi in range(len(shape.Faces)):
        ids = mesh.node_groups["Face%d" % (fi + 1)]
        p = mesh.nodes[ids[:: max(1, len(ids) // 150)]]
        assert np.abs(dom.project_to_face(fi, p) - p).max() < 1e-6


def test_quad8_mid_nodes_on_cylinder_and_groups():
    face = cylinder_side()
    mesh = _mesh(face, 3.0, quads=True, order=2, smoothing=3)
    assert mesh.element_type == "quad8" and mesh.elements.shape[1] == 8
    r = np.hypot(mesh.nodes[:, 0], mesh.nodes[:, 1])
    assert np.abs(r - 10.0).max() < 1e-6           # corner and mid-side nodes on the surface
    # mid-side nodes near the middle of their edge
    el = mesh.elements
    for k, (a, b) in enumerate(Q.QUAD_EDGES):
        m = mesh.nodes[el[:, 4 + k]]
        c = 0.5 * (mesh.nodes[el[:, a]] + mesh.nodes[el[:, b]])
        L = np.linalg.norm(mesh.nodes[el[:, a]] - mesh.nodes[el[:, b]], axis=1)
        assert (np.linalg.norm(m - c, axis=1) < 0.2 * L).all()
    # groups: the face holds every node; each circular edge's nodes lie on it
    assert len(mesh.node_groups["Face1"]) == len(mesh.nodes)
    for i, e in enumerate(face.Edges):
        ids = mesh.node_groups["Edge%d" % (i + 1)]
        if e.isSeam(face):
            assert np.abs(mesh.nodes[ids, 1]).max() < 1e-9 and (mesh.nodes[ids, 0] > 0).all()
        else:
            z = e.Vertexes[0].Z
            assert np.abs(mesh.nodes[ids, 2] - z).max() < 1e-9
            assert len(ids) == int(np.sum(np.abs(mesh.nodes[:, 2] - z) < 1e-9))
    assert mesh.to_femmesh().FaceCount == len(mesh.elements)


def test_triangles_tria6_on_sphere():
    sphere = Part.makeSphere(5)
    mesh = _mesh(sphere, 1.5, order=2)
    assert mesh.element_type == "tria6"
    assert np.abs(np.linalg.norm(mesh.nodes, axis=1) - 5).max() < 1e-6
    s = SurfaceMesh(mesh.nodes, mesh.corner_elements())
    assert s.is_closed()


def test_faces_picked_from_a_solid_conform():
    box = Part.makeBox(30, 20, 10).cut(Part.makeCylinder(4, 10, FreeCAD.Vector(15, 10, 0)))
    picked = [f for f in box.Faces if abs(f.CenterOfMass.z - 5) < 1e-6]   # the side walls
    mesh = _mesh(picked, 2.0, quads=True)
    s = SurfaceMesh(mesh.nodes, mesh.elements)
    assert s.is_manifold()
    # the four outer walls make one band (two boundary loops); the hole wall its own band
    assert len(s.boundary_loops()) == 4
    assert sorted(k for k in mesh.node_groups if k.startswith("Face")) == \
        sorted("Face%d" % (i + 1) for i in range(len(picked)))


def test_t_joint_of_a_stiffened_plate():
    V = FreeCAD.Vector
    base = Part.makePlane(40, 40)
    rib = Part.Face(Part.makePolygon([V(0, 20, 0), V(40, 20, 0), V(40, 20, 10), V(0, 20, 10),
                                      V(0, 20, 0)]))
    shape = Part.makeCompound(base.generalFuse([rib])[0].Faces)       # three faces, one T edge
    mesh = _mesh(shape, 3.0, quads=True, order=2)
    foot = [i for i, e in enumerate(shape.Edges)
            if abs(e.BoundBox.YMin - 20) < 1e-9 and abs(e.BoundBox.ZMax) < 1e-9][0]
    ids = mesh.node_groups["Edge%d" % (foot + 1)]
    assert np.allclose(mesh.nodes[ids, 1], 20) and np.allclose(mesh.nodes[ids, 2], 0)
    # the foot's mesh edges each join three quads: the rib and both halves of the plate
    corner = mesh.elements[:, :4]
    on_foot = np.isin(corner, ids)
    edge_hits = on_foot & np.roll(on_foot, -1, axis=1)
    assert edge_hits.sum() == 3 * (len(ids) - 1) // 2


def test_closed_shell_all_quad_is_closed():
    mesh = _mesh(Part.makeBox(10, 8, 6), 2.0, quads=True)
    assert SurfaceMesh(mesh.nodes, mesh.elements).is_closed()


def test_quad_dominant_keeps_triangles():
    mesh = _mesh(Part.makePlane(40, 30), 3.0, quads=True, quad_dominant=True)
    tris = mesh.triangles
    assert mesh.element_type == "quad4"
    assert len(mesh.elements) > 4 * len(tris)
    assert mesh.element_count == len(mesh.elements) + len(tris)
    s = SurfaceMesh(mesh.nodes, list(mesh.elements) + list(tris))
    assert s.is_manifold() and len(s.boundary_loops()) == 1


def test_quad_dominant_through_mesh_shape():
    mesh = fm.mesh_shape(Part.makePlane(40, 30), [fm.Uniform(3.0)], kind="shell", quads="dominant")
    assert mesh.element_type == "quad4"
    # no split: every quad is a pair of the triangle mesh's triangles
    assert mesh.stats["pairs"] == len(mesh.elements) and "mid_nodes" not in mesh.stats


def test_through_mesh_shape():
    mesh = fm.mesh_shape(Part.makePlane(20, 10), [fm.Uniform(2.0)], kind="shell", quads=True)
    assert mesh.element_type == "quad4"
    assert mesh.area() == pytest.approx(200.0, rel=1e-9)


@pytest.mark.parametrize("name, quads, order", [
    ("plate", False, 1), ("plate", False, 2), ("plate", True, 1), ("plate", True, 2),
    ("plate", "dominant", 1), ("bellows", True, 1), ("bellows", True, 2)])
def test_target_nodes_for_shells(name, quads, order):
    """target_nodes reaches the count within 5 %, as for solids (docs/cli.md, the API), for
    every shell element kind; the plate carries a Hole pattern, so the field is graded."""
    if name == "plate":
        shape = Part.makeBox(100, 40, 10).cut(Part.makeCylinder(5, 10, FreeCAD.Vector(50, 20, 0)))
        pats = [fm.Uniform(4.0), fm.Hole(_face_of(shape, "Cylinder"), 1.0, 10.0)]
    else:
        shape, pats = bellows(), [fm.Uniform(4.0)]
    target = 3000
    plain = fm.mesh_shape(shape, pats, kind="shell", quads=quads, order=order)
    mesh = fm.mesh_shape(shape, pats, kind="shell", quads=quads, order=order,
                         target_nodes=target)
    print("%s quads=%s order %d: %d nodes without the target, %d for %d (%+.1f %%)"
          % (name, quads, order, len(plain.nodes), len(mesh.nodes), target,
             100.0 * (len(mesh.nodes) / target - 1)))
    assert abs(len(plain.nodes) / target - 1) > 0.2         # the target has work to do
    assert len(mesh.nodes) == pytest.approx(target, rel=0.05)
    assert mesh.stats["target_nodes"] == target


def test_all_quad_split_never_folds_on_a_curved_shell():
    """The split's centre and mid-side nodes are projected onto the face; on the bellows'
    folds a coarse pair's projected centre can fold a child quad (seen at some node
    targets).  Such nodes go back to their straight place, so no quad of the all-quad mesh
    has a reflex corner in its own frame (what the solver's Jacobian sees) at any target,
    and the quad8 meshes built on them pass the Jacobian check."""
    shape = bellows()
    straightened = 0
    for target in range(1200, 3201, 400):
        mesh = fm.mesh_shape(shape, [fm.Uniform(4.0)], kind="shell", quads=True,
                             target_nodes=target)
        q = np.asarray(mesh.elements)
        sj = Q.quad_scaled_jacobians(np.asarray(mesh.nodes), q)
        assert sj.min() > 0, (target, sj.min())
        straightened += mesh.stats["split_nodes_straightened"]
    print("split nodes put back on their chords over the targets:", straightened)
    mesh = fm.mesh_shape(shape, [fm.Uniform(4.0)], kind="shell", quads=True, order=2,
                         target_nodes=3000)
    assert mesh.element_type == "quad8"


def test_bad_input_says_what_to_do():
    with pytest.raises(fm.InputError, match="Part.Face"):
        shell.shell_shape([Part.makeBox(1, 1, 1)])
    with pytest.raises(fm.GeometryError, match="no faces"):
        shell.shell_shape(Part.makeCircle(3))


def test_bellows_example_runs(capsys):
    import bellows as ex
    mesh = ex.main(spacing=6.0)
    out = capsys.readouterr().out
    assert "nodes %d, elements %d (quad4)" % (len(mesh.nodes), len(mesh.elements)) in out


if __name__ == "__main__":
    # figures: /usr/bin/python3 tests/cad/test_shell.py
    for name in sorted(CASES):
        make, h0 = CASES[name]
        shape = make()
        for f in (0.6, 1.0, 1.7):
            m = _mesh(shape, h0 * f, quads=True, smoothing=5)
            r = Q.quad_report(m.nodes, m.elements)
            print("%-8s h = %5.2f  %5d quads  angles %5.1f .. %5.1f deg  scaled Jacobian min %.2f, "
                  ">= 0.3 for %.2f %%" % (name, h0 * f, r["quads"], r["min_angle_deg"],
                                          r["max_angle_deg"], r["min_scaled_jacobian"],
                                          100 * r["frac_sj_ge_0.3"]))
