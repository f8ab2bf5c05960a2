# SPDX-License-Identifier: LGPL-2.1-or-later
"""The NodePattern document object, headless: types, anchors, the gate's fits(), the mesh
object reading its children, save and reopen."""
import FreeCAD
import Part
import pytest

import freecad_fuzzymesh as fm
from freecad_fuzzymesh.app import patternobject as po
from freecad_fuzzymesh.app.meshobject import patterns_of
from freecad_fuzzymesh.errors import GeometryError, InputError

V = FreeCAD.Vector


@pytest.fixture
def doc():
    d = FreeCAD.newDocument("fmpattern")
    name = d.Name
    yield d
    if name in FreeCAD.listDocuments():
        FreeCAD.closeDocument(name)


def _plate(doc):
    part = doc.addObject("Part::Feature", "Plate")
    part.Shape = Part.makeBox(60, 30, 8).cut(Part.makeCylinder(5, 8, V(30, 15, 0)))
    doc.recompute()
    return part


def _names(shape, test):
    return ["Edge%d" % (i + 1) for i, e in enumerate(shape.Edges) if test(e)]


def test_fits_is_the_gate_rule(doc):
    part = _plate(doc)
    sh = part.Shape
    circle = sh.getElement(_names(sh, lambda e: isinstance(e.Curve, Part.Circle))[0])
    line = sh.getElement(_names(sh, lambda e: isinstance(e.Curve, Part.Line))[0])
    vertex = sh.Vertexes[0]
    cyl = next(f for f in sh.Faces if isinstance(f.Surface, Part.Cylinder))
    plane = next(f for f in sh.Faces if isinstance(f.Surface, Part.Plane))
    assert po.fits("Hole", circle) and po.fits("Hole", cyl)
    assert not po.fits("Hole", line) and not po.fits("Hole", plane) and not po.fits("Hole", vertex)
    assert po.fits("Corner", vertex) and not po.fits("Corner", line)
    assert po.fits("CrackTip", vertex) and po.fits("CrackTip", line)
    assert po.fits("EdgeRefinement", line) and po.fits("EdgeRefinement", circle)
    assert po.fits("FaceRefinement", plane) and not po.fits("FaceRefinement", line)
    assert po.fits("Region", Part.makeBox(5, 5, 5)) and po.fits("Region", Part.makeSphere(3))
    assert not po.fits("Region", sh)                       # a plate with a hole is no zone


def test_every_type_gives_its_public_pattern(doc):
    part = _plate(doc)
    sh = part.Shape
    rim = _names(sh, lambda e: isinstance(e.Curve, Part.Circle))[0]
    line = _names(sh, lambda e: isinstance(e.Curve, Part.Line))[0]
    box = doc.addObject("Part::Box", "Zone")
    doc.recompute()
    mesh = fm.make_mesh(doc, part, [fm.Uniform(spacing=3.0)], order=1)
    cases = [("Hole", (part, rim)), ("Corner", (part, "Vertex1")),
             ("CrackTip", (part, "Vertex2")), ("EdgeRefinement", (part, line)),
             ("FaceRefinement", (part, "Face1")), ("Region", (box, ""))]
    for t, ref in cases:
        po.make_pattern(doc, mesh, t, ref, spacing=1.0, extent=5.0)
    got = patterns_of(mesh)
    assert [type(p).__name__ for p in got] == ["Uniform"] + [t for t, _ in cases]
    assert got[1].ref == rim and got[1].ref_object == "Plate"


def test_wrong_or_missing_geometry_says_what_to_pick(doc):
    part = _plate(doc)
    line = _names(part.Shape, lambda e: isinstance(e.Curve, Part.Line))[0]
    p = po.make_pattern(doc, None, "Hole", (part, line), spacing=1.0, extent=5.0)
    with pytest.raises(GeometryError, match="circular edge"):
        po.to_pattern(p)
    q = po.make_pattern(doc, None, "Corner", None)
    with pytest.raises(InputError, match="corner vertex"):
        po.to_pattern(q)
    with pytest.raises(InputError):
        po.make_pattern(doc, None, "Blob")


def test_children_refine_the_mesh_and_survive_reopen(doc, tmp_path):
    part = _plate(doc)
    mesh = fm.make_mesh(doc, part, [fm.Uniform(spacing=4.0)], order=1)
    doc.recompute()
    coarse = mesh.FemMesh.NodeCount
    rim = _names(part.Shape, lambda e: isinstance(e.Curve, Part.Circle))[0]
    po.make_pattern(doc, mesh, "Hole", (part, rim), spacing=1.0, extent=6.0, depth=8.0)
    doc.recompute()
    fine = mesh.FemMesh.NodeCount
    assert fine > coarse
    path = str(tmp_path / "p.FCStd")
    mesh_name = mesh.Name
    doc.saveAs(path)
    name = doc.Name
    FreeCAD.closeDocument(name)
    d2 = FreeCAD.openDocument(path)
    try:
        m2 = d2.getObject(mesh_name)
        kids = [o for o in m2.Group if po.is_pattern(o)]
        assert len(kids) == 1 and kids[0].PatternType == "Hole"
        assert kids[0].Reference[0].Name == "Plate" and list(kids[0].Reference[1]) == [rim]
        assert float(kids[0].Depth) == 8.0 and m2.FemMesh.NodeCount == fine
        assert [type(p).__name__ for p in patterns_of(m2)] == ["Uniform", "Hole"]
    finally:
        FreeCAD.closeDocument(d2.Name)
