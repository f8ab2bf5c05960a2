# SPDX-License-Identifier: LGPL-2.1-or-later
"""FreeCAD geometry -> numeric anchors of node patterns (real Part shapes)."""
import json
import sys

sys.path.append("/usr/lib/freecad/lib")

import numpy as np  # noqa: E402
import pytest  # noqa: E402

FreeCAD = pytest.importorskip("FreeCAD")
import Part  # noqa: E402

import freecad_fuzzymesh as fm  # noqa: E402
from freecad_fuzzymesh.cad import anchors  # noqa: E402
from freecad_fuzzymesh.core import patterns as cp  # noqa: E402
from freecad_fuzzymesh.core.density import SpacingField  # noqa: E402
from freecad_fuzzymesh.errors import GeometryError  # noqa: E402


@pytest.fixture(scope="module")
def plate():
    return Part.makeBox(100, 40, 10).cut(Part.makeCylinder(5, 10, FreeCAD.Vector(50, 20, 0)))


def circular_edges(shape):
    return [e for e in shape.Edges if isinstance(e.Curve, Part.Circle)]


def straight_edges(shape):
    return [e for e in shape.Edges if isinstance(e.Curve, Part.Line)]


def test_hole_from_circular_edge_and_cylindrical_face(plate):
    e = circular_edges(plate)[0]
    a = anchors.circle_anchor(e)
    assert a.R == pytest.approx(5.0)
    assert np.allclose(a.c[:2], [50, 20]) and a.c[2] in (0.0, 10.0)
    assert abs(a.n[2]) == pytest.approx(1.0) and a.hl == 0
    f = [f for f in plate.Faces if isinstance(f.Surface, Part.Cylinder)][0]
    t = anchors.circle_anchor(f)
    assert np.allclose(t.c, [50, 20, 5]) and t.hl == pytest.approx(5.0)
    # the wall is at distance 0, a point 2 mm off the wall at mid height at 2
    assert t.distance(np.array([[55.0, 20, 7], [57.0, 20, 5]])) == pytest.approx([0, 2])
    h = fm.Hole(f, spacing=0.5, extent=15.0)
    d = json.loads(json.dumps(h.to_dict()))
    assert d["anchor"]["kind"] == "circle"
    assert fm.pattern_from_dict(d).anchor.hl == pytest.approx(5.0)
    h2 = fm.Hole(e, 0.5, 15.0, depth=10.0)
    assert h2.anchor.hl == 10.0


def test_hole_on_a_straight_edge_says_what_to_pick(plate):
    with pytest.raises(GeometryError, match="straight line.*circular rim edge.*EdgeRefinement"):
        fm.Hole(straight_edges(plate)[0], 0.5, 15.0)
    with pytest.raises(GeometryError, match="cylindrical face"):
        fm.Hole([f for f in plate.Faces if isinstance(f.Surface, Part.Plane)][0], 0.5, 15.0)
    with pytest.raises(GeometryError, match="vertex"):
        fm.Corner(straight_edges(plate)[0], 0.5, 5.0)
    with pytest.raises(GeometryError, match="face"):
        fm.FaceRefinement(plate.Vertexes[0], 0.5, 5.0)


def test_point_and_edges(plate):
    v = plate.Vertexes[3]
    a = anchors.point_anchor(v)
    assert np.allclose(a.c, [v.Point.x, v.Point.y, v.Point.z])
    assert np.allclose(anchors.point_anchor(FreeCAD.Vector(1, 2, 3)).c, [1, 2, 3])
    s = anchors.line_anchor(straight_edges(plate)[0])
    assert isinstance(s, cp.Segment)
    assert isinstance(anchors.line_anchor(circular_edges(plate)[0]), cp.Circle)
    arc = Part.ArcOfCircle(Part.Circle(FreeCAD.Vector(0, 0, 0), FreeCAD.Vector(0, 0, 1), 10),
                           0.0, 2.0).toShape()
    pl = anchors.line_anchor(arc, deflection=0.01)
    assert isinstance(pl, cp.Polyline)
    assert pl.length() == pytest.approx(20.0, rel=1e-3)
    r = np.linalg.norm(pl.V[:, :2], axis=1)
    assert np.allclose(r, 10.0)
    # distance from the arc's centre is its radius; an arc is also a circle for a Hole
    assert pl.distance(np.zeros((1, 3)))[0] == pytest.approx(10.0, abs=0.02)
    assert fm.Hole(arc, 0.5, 5.0).anchor.R == pytest.approx(10.0)
    spline = Part.BSplineCurve()
    spline.interpolate([FreeCAD.Vector(0, 0, 0), FreeCAD.Vector(5, 3, 0),
                        FreeCAD.Vector(10, 0, 1)])
    e = fm.EdgeRefinement(spline.toShape(), 0.5, 3.0)
    assert isinstance(e.anchor, cp.Polyline)
    assert e.anchor.distance(np.array([[5.0, 3.0, 0.0]]))[0] < 0.05
    tip = fm.CrackTip(spline.toShape(), 0.2, 2.0)
    assert isinstance(tip.anchor, cp.Polyline)
    assert isinstance(fm.CrackTip(plate.Vertexes[0], 0.2, 2.0).anchor, cp.Point)


def test_selection_tuple_keeps_the_subelement_name(plate):
    doc = FreeCAD.newDocument("AnchorTest")
    try:
        obj = doc.addObject("Part::Feature", "Plate")
        obj.Shape = plate
        names = ["Edge%d" % (i + 1) for i, e in enumerate(plate.Edges)
                 if isinstance(e.Curve, Part.Circle)]
        h = fm.Hole((obj, names[0]), 0.5, 15.0)
        d = h.to_dict()
        assert d["ref"] == names[0] and d["ref_object"] == "Plate"
        json.dumps(d)
        q = fm.pattern_from_dict(d)
        assert q.ref == names[0] and q.ref_object == "Plate"
        with pytest.raises(GeometryError, match="sub-element"):
            fm.Hole((obj, "Edge999"), 0.5, 15.0)
    finally:
        FreeCAD.closeDocument(doc.Name)


def test_face_sampling_distance(plate):
    top = [f for f in plate.Faces if isinstance(f.Surface, Part.Plane)
           and abs(f.CenterOfMass.z - 10) < 1e-9][0]
    a = anchors.face_anchor(top, sample=2.0)
    P = np.array([[10.0, 10, 13], [30.0, 5, 10], [50.0, 20, 12], [-3.0, 20, 10]])
    d = a.distance(P)
    assert d[0] == pytest.approx(3.0, abs=1e-9) and d[1] == pytest.approx(0.0, abs=1e-9)
    # above the hole the face is 5 mm away sideways, 2 mm up
    assert d[2] == pytest.approx(np.hypot(5.0, 2.0), abs=2.0)
    assert d[3] == pytest.approx(3.0, abs=2.0)
    cyl = [f for f in plate.Faces if isinstance(f.Surface, Part.Cylinder)][0]
    c = anchors.face_anchor(cyl, sample=0.5)
    Q = np.array([[50.0, 20, 5], [53.0, 20, 5]])
    assert c.distance(Q) == pytest.approx([5.0, 2.0], abs=0.1)


def test_zones():
    bb = FreeCAD.BoundBox(0, 0, 0, 1, 2, 3)
    assert isinstance(anchors.zone_anchor(bb), cp.Box)
    s = anchors.zone_anchor(Part.makeSphere(2, FreeCAD.Vector(1, 1, 1)))
    assert isinstance(s, cp.Sphere) and s.R == 2
    c = anchors.zone_anchor(Part.makeCylinder(1, 4, FreeCAD.Vector(0, 0, 0),
                                              FreeCAD.Vector(1, 0, 0)))
    assert isinstance(c, cp.Cylinder) and np.allclose(c.c, [2, 0, 0]) and c.hl == 2
    assert isinstance(anchors.zone_anchor(Part.makeBox(1, 2, 3)), cp.Box)
    with pytest.raises(GeometryError, match="BoundBox"):
        anchors.zone_anchor(Part.makeCone(1, 2, 3))
    r = fm.Region(Part.makeBox(10, 10, 10), 1.0, transition=2.0)
    f = SpacingField([cp.UniformCore(4.0), r.to_core()])
    assert f.spacing(np.array([[5.0, 5, 5], [20.0, 5, 5]])) == pytest.approx([1.0, 4.0])


def test_importing_the_package_does_not_import_freecad():
    import subprocess
    code = ("import sys; import freecad_fuzzymesh as fm; fm.Hole; "
            "fm.Corner((0, 0, 0), 1.0, 2.0); print('FreeCAD' in sys.modules)")
    import os
    root = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
    out = subprocess.run([sys.executable, "-c", code], cwd=root, capture_output=True,
                         text=True, check=True).stdout.strip()
    assert out == "False"


def test_hole_on_a_rim_edge_binds_to_the_wall(plate):
    for e in circular_edges(plate):
        h = fm.Hole(e, 0.5, 15.0)
        assert h.anchor.hl == 0
        b = h.bind(plate)
        assert b is not h and b.anchor.hl == pytest.approx(5.0)
        assert np.allclose(b.anchor.c, [50, 20, 5])
        assert h.anchor.hl == 0                       # the original is unchanged
    other = Part.makeBox(10, 10, 10)
    h = fm.Hole(circular_edges(plate)[0], 0.5, 15.0)
    assert h.bind(other) is h                        # no matching wall: unchanged
    assert fm.Hole(circular_edges(plate)[0], 0.5, 15.0, depth=2.0).bind(plate).anchor.hl == 2
    assert fm.Uniform(3.0).bind(plate).spacing == 3.0
