# SPDX-License-Identifier: LGPL-2.1-or-later
"""Named face groups: the right nodes and faces, FemMesh groups named for FreeCAD's CalculiX
writer, and .inp sets and element-face surfaces that match the elements written."""
import numpy as np
import pytest

import FreeCAD
import Part

import freecad_fuzzymesh as fm
from freecad_fuzzymesh.errors import InputError
from freecad_fuzzymesh.fem import groups as fg


@pytest.fixture(scope="module")
def block():
    shape = Part.makeBox(20, 10, 10).cut(Part.makeCylinder(2.5, 10, FreeCAD.Vector(10, 5, 0)))
    mesh = fm.mesh_shape(shape, [fm.Uniform(3.0)], order=2)
    return shape, mesh


def face_at(shape, pred):
    return "Face%d" % next(i + 1 for i, f in enumerate(shape.Faces) if pred(f.CenterOfMass))


def test_parse_group_spec():
    assert fg.parse_group_spec("Fixed=Face1, Face6") == ("Fixed", ["Face1", "Face6"])
    for bad in ("Fixed", "=Face1", "1x=Face1", "A=", "A=Face0", "A=Solid1", "A=face2"):
        with pytest.raises(InputError):
            fg.parse_group_spec(bad)


def test_face_group_nodes_and_faces(block):
    shape, mesh = block
    x0 = face_at(shape, lambda c: abs(c.x) < 1e-9)
    faces, nodes = fg.group_sets(mesh, shape, "End", [x0])
    assert len(faces) and len(nodes)
    assert np.allclose(mesh.nodes[nodes, 0], 0.0, atol=1e-9)
    # every node of the mesh on x = 0 is in the group, mid-side nodes too
    assert set(np.nonzero(np.abs(mesh.nodes[:, 0]) < 1e-9)[0]) == set(nodes.tolist())
    assert set(np.unique(mesh.boundary[faces]).tolist()) == set(nodes.tolist())
    with pytest.raises(InputError):
        fg.group_sets(mesh, shape, "G", ["Face99"])


def test_edge_and_vertex_groups(block):
    shape, mesh = block
    rim = [i for i, e in enumerate(shape.Edges) if hasattr(e.Curve, "Radius")][0]
    _, nodes = fg.group_sets(mesh, shape, "Rim", ["Edge%d" % (rim + 1)])
    c = shape.Edges[rim].Curve
    r = np.hypot(mesh.nodes[nodes, 0] - c.Center.x, mesh.nodes[nodes, 1] - c.Center.y)
    assert np.allclose(mesh.nodes[nodes, 2], c.Center.z, atol=1e-9)
    # every node of the group lies on the circle (corner nodes, and mid-side nodes, which
    # the mesher puts on the CAD edge) except a mid-side node that would have folded its
    # element: that one is counted in stats["order2_straightened"] and sits at the exact
    # mid-point of its chord between two rim nodes
    on = np.abs(r - c.Radius) < 1e-6
    assert on.sum() >= 8
    off = nodes[~on]
    assert len(off) <= mesh.stats["order2_straightened"]
    from freecad_fuzzymesh.core.mesh import TET_EDGES
    rim_set = set(nodes[on].tolist())
    for n in off.tolist():
        row, k = [(i, j) for i, j in zip(*np.nonzero(mesh.elements[:, 4:] == n))][0]
        a, b = mesh.elements[row, TET_EDGES[k]]
        assert {int(a), int(b)} <= rim_set
        assert np.allclose(mesh.nodes[n], 0.5 * (mesh.nodes[a] + mesh.nodes[b]), atol=1e-9)
    # and the group holds every mesh node on the rim
    X = mesh.nodes
    at_rim = (np.abs(np.hypot(X[:, 0] - c.Center.x, X[:, 1] - c.Center.y) - c.Radius) < 1e-6) \
        & (np.abs(X[:, 2] - c.Center.z) < 1e-9)
    assert set(np.flatnonzero(at_rim).tolist()) <= set(nodes.tolist())
    _, v = fg.group_sets(mesh, shape, "V", ["Vertex1"])
    p = shape.Vertexes[0].Point
    assert len(v) == 1 and np.allclose(mesh.nodes[v[0]], [p.x, p.y, p.z], atol=1e-9)


def test_femmesh_groups_and_inp(block, tmp_path):
    shape, mesh = block
    x0 = face_at(shape, lambda c: abs(c.x) < 1e-9)
    groups = fg.mesh_groups(mesh, shape, {"ConstraintFixed": [x0]})
    femmesh = fg.add_to_femmesh(mesh.to_femmesh(), groups)
    names = {femmesh.getGroupName(g): femmesh.getGroupElementType(g) for g in femmesh.Groups}
    assert names == {"ConstraintFixed_Nodes": "Node", "ConstraintFixed_Faces": "Face"}
    for g in femmesh.Groups:
        if femmesh.getGroupElementType(g) == "Face":
            for eid in femmesh.getGroupElements(g):
                xs = [femmesh.Nodes[n].x for n in femmesh.getElementNodes(eid)]
                assert max(abs(x) for x in xs) < 1e-9
    inp = str(tmp_path / "m.inp")
    femmesh.write(inp)
    text = fg.inp_text(mesh, groups, inp)
    assert "*NSET, NSET=ConstraintFixed" in text
    rows = text.split("*SURFACE, NAME=ConstraintFixed, TYPE=ELEMENT\n")[1].strip().splitlines()
    assert len(rows) == len(groups["ConstraintFixed"][0])
    elems = fg._read_inp_elements(inp)
    ccx_faces = {"S1": (0, 1, 2), "S2": (0, 3, 1), "S3": (1, 3, 2), "S4": (2, 3, 0)}
    for row in rows:
        eid, side = [s.strip() for s in row.split(",")]
        corner = [elems[int(eid)][k] for k in ccx_faces[side]]
        assert all(abs(femmesh.Nodes[n].x) < 1e-9 for n in corner), row


def test_pattern_groups_name_the_hole_wall(block):
    shape, _ = block
    rim = [i for i, e in enumerate(shape.Edges) if hasattr(e.Curve, "Radius")][0]
    hole = fm.Hole((shape, "Edge%d" % (rim + 1)), spacing=1.0, extent=4.0)
    groups = fg.pattern_groups([fm.Uniform(3.0), hole], shape)
    wall = [n for n in groups["Hole1"] if n.startswith("Face")]
    assert len(wall) == 1
    assert type(shape.getElement(wall[0]).Surface).__name__ == "Cylinder"
