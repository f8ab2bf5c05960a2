# SPDX-License-Identifier: LGPL-2.1-or-later
"""Quad-dominant shells are mixed quad4 / tria3 meshes: the left-over triangles are elements
of the Mesh, of its face groups, of the FemMesh, of its groups and of the CalculiX element
sets, so the FEM mesh covers the whole area.

The shapes have straight edges only, so a mesh that covers them has their area to rounding
(1e-9 relative); a missing triangle shows as a deficit of a whole element's area.
"""
import numpy as np
import pytest

import FreeCAD
import Part

import freecad_fuzzymesh as fm
from freecad_fuzzymesh.fem import groups as fg

EXACT = 1e-9        # area sums of planar elements on straight-edged faces: rounding only


def femmesh_faces(fem):
    """{element id: (M, 3) node coordinates of its corners} of every face of a FemMesh."""
    table = fem.Nodes
    out = {}
    for eid in fem.Faces:
        n = fem.getElementNodes(eid)
        k = 3 if len(n) in (3, 6) else 4
        out[eid] = np.array([tuple(table[i]) for i in n[:k]])
    return out


def polygon_area(P):
    """Area of a planar polygon (corner coordinates in order)."""
    c = np.zeros(3)
    for a, b in zip(P, np.roll(P, -1, axis=0)):
        c += np.cross(a, b)
    return 0.5 * float(np.linalg.norm(c))


def plate_with_square_hole():
    return Part.makePlane(40, 30).cut(Part.makeBox(10, 10, 1, FreeCAD.Vector(15, 10, -0.5)))


@pytest.mark.parametrize("make", [plate_with_square_hole, lambda: Part.makeBox(20, 15, 10)],
                         ids=["plate", "box"])
def test_quad_dominant_femmesh_covers_the_whole_area(make):
    shape = make()
    mesh = fm.mesh_shape(shape, [fm.Uniform(2.5)], kind="shell", quads="dominant")
    assert mesh.is_mixed and len(mesh.triangles) > 0
    assert mesh.element_count == len(mesh.elements) + len(mesh.triangles)
    assert mesh.area() == pytest.approx(shape.Area, rel=EXACT)
    fem = mesh.to_femmesh()
    assert fem.QuadrangleCount == len(mesh.elements)
    assert fem.TriangleCount == len(mesh.triangles)
    faces = femmesh_faces(fem)
    total = sum(polygon_area(P) for P in faces.values())
    print("%s: %d quads, %d triangles, FemMesh area %.9g, shape %.9g"
          % (shape.ShapeType, len(mesh.elements), len(mesh.triangles), total, shape.Area))
    assert total == pytest.approx(shape.Area, rel=EXACT)
    # each CAD face: its element group (quads and triangles) covers it, in the Mesh and in
    # the FemMesh groups the CalculiX writer reads
    named = {"F%d" % (i + 1): ["Face%d" % (i + 1)] for i in range(len(shape.Faces))}
    groups = fg.mesh_groups(mesh, shape, named)
    fem = fg.add_to_femmesh(fem, groups)
    by_name = {fem.getGroupName(g): g for g in fem.Groups}
    for i, face in enumerate(shape.Faces):
        ids = fem.getGroupElements(by_name["F%d_Faces" % (i + 1)])
        area = sum(polygon_area(faces[e]) for e in ids)
        assert area == pytest.approx(face.Area, rel=EXACT), (i, area, face.Area)
        nodes = set(n - 1 for n in fem.getGroupElements(by_name["F%d_Nodes" % (i + 1)]))
        assert set(mesh.element_nodes(mesh.element_groups["Face%d" % (i + 1)])) == nodes


def test_quad_dominant_inp_element_sets_hold_the_triangles(tmp_path):
    """FreeCAD's .inp writer puts out S4 and S3 elements; the *ELSET of a face names both,
    and together they cover the face."""
    shape = plate_with_square_hole()
    mesh = fm.mesh_shape(shape, [fm.Uniform(2.5)], kind="shell", quads="dominant")
    groups = fg.mesh_groups(mesh, shape, {"Plate": ["Face1"]})
    fem = fg.add_to_femmesh(mesh.to_femmesh(), groups)
    path = str(tmp_path / "plate.inp")
    fem.write(path)
    with open(path, "a") as f:
        f.write(fg.inp_text(mesh, groups, path))
    text = open(path).read()
    assert "TYPE=S3" in text and "TYPE=S4" in text
    elems = fg._read_inp_elements(path)
    assert len(elems) == mesh.element_count
    block = text.split("*ELSET, ELSET=Plate")[1].split("*")[0]
    ids = [int(v) for v in block.replace(",", " ").split()]
    assert sorted({len(elems[i]) for i in ids}) == [3, 4]
    X = mesh.nodes
    area = sum(polygon_area(X[np.array(elems[i]) - 1]) for i in ids)
    assert area == pytest.approx(shape.Area, rel=EXACT)


def test_quad_dominant_quality_judges_the_triangles_too():
    mesh = fm.mesh_shape(plate_with_square_hole(), [fm.Uniform(2.5)], kind="shell",
                         quads="dominant")
    q = mesh.quality()
    from freecad_fuzzymesh.core import quality as cq
    tri_min = cq.triangle_angles(mesh.nodes, mesh.triangles).min()
    quad_min = cq.quad_angles(mesh.nodes, mesh.elements).min()
    assert q["elements"] == mesh.element_count
    assert q["min_angle_deg"] == pytest.approx(min(tri_min, quad_min))
    assert "tria3" in repr(mesh) and "quad4" in repr(mesh)
