# SPDX-License-Identifier: LGPL-2.1-or-later
"""Feature detection for pattern suggestions (cad.suggest): holes, re-entrant edges and
corners, fillets; and the accepted suggestions as NodePattern objects of a mesh."""
import FreeCAD
import Part
import pytest

from freecad_fuzzymesh.cad import suggest as sg
from freecad_fuzzymesh.errors import InputError

V = FreeCAD.Vector


def plate_with_hole():
    return Part.makeBox(60, 30, 8).cut(Part.makeCylinder(5, 8, V(30, 15, 0)))


def l_bracket():
    return Part.makeBox(40, 40, 10).cut(Part.makeBox(30, 30, 10, V(10, 10, 0)))


def kinds(found):
    return sorted(s.type for s in found)


def test_hole_is_found_on_its_concave_cylinder():
    shape = plate_with_hole()
    found = sg.suggest(shape, 3.0)
    assert kinds(found) == ["Hole"]
    s = found[0]
    face = shape.getElement(s.ref)
    assert isinstance(face.Surface, Part.Cylinder) and abs(face.Surface.Radius - 5) < 1e-9
    assert s.spacing <= 1.5 and s.extent == 10
    # the rims named in the reason are the hole's circular edges
    for name in s.reason.split("rims ")[1].rstrip(")").split(", "):
        assert isinstance(shape.getElement(name).Curve, Part.Circle)


def test_a_boss_is_not_a_hole():
    boss = Part.makeBox(40, 40, 5).fuse(Part.makeCylinder(5, 10, V(20, 20, 5))).removeSplitter()
    assert "Hole" not in kinds(sg.suggest(boss, 3.0))


def test_reentrant_edge_of_an_l_bracket():
    shape = l_bracket()
    found = sg.suggest(shape, 3.0)
    assert kinds(found) == ["EdgeRefinement"]
    e = shape.getElement(found[0].ref)
    a, b = e.Vertexes[0].Point, e.Vertexes[1].Point
    assert (abs(a.x - 10) < 1e-9 and abs(a.y - 10) < 1e-9 and abs(b.x - 10) < 1e-9
            and abs(b.y - 10) < 1e-9)              # the inner edge, along z


def test_box_has_no_features():
    assert sg.suggest(Part.makeBox(10, 20, 30), 2.0) == []


def test_reentrant_corner_where_three_reentrant_edges_meet():
    shape = Part.makeBox(20, 20, 20).cut(Part.makeBox(10, 10, 10, V(10, 10, 10)))
    found = sg.suggest(shape, 3.0)
    assert kinds(found) == ["Corner", "EdgeRefinement", "EdgeRefinement", "EdgeRefinement"]
    corner = next(s for s in found if s.type == "Corner")
    p = shape.getElement(corner.ref).Point
    assert (p - V(10, 10, 10)).Length < 1e-9


def test_concave_fillet_replaces_the_reentrant_edge():
    L = l_bracket()
    inner = [e for e in L.Edges if all(abs(v.Point.x - 10) < 1e-9 and abs(v.Point.y - 10) < 1e-9
                                       for v in e.Vertexes)]
    shape = L.makeFillet(3, inner)
    found = sg.suggest(shape, 3.0)
    assert kinds(found) == ["FaceRefinement"]
    assert "concave fillet R=3" in found[0].reason
    assert found[0].spacing <= 0.5 * 3.14159 * 3 / 4 + 1e-9


def test_convex_round_is_ranked_after_concave_features():
    b = Part.makeBox(20, 20, 20).cut(Part.makeCylinder(3, 20, V(10, 10, 0)))
    rounded = b.makeFillet(2, [e for e in b.Edges if isinstance(e.Curve, Part.Line)][:1])
    found = sg.suggest(rounded, 3.0)
    assert [s.type for s in found] == ["Hole", "FaceRefinement"]
    assert "convex fillet" in found[1].reason


def test_convexity_of_single_edges():
    box = Part.makeBox(10, 10, 10)
    e = box.Edges[0]
    faces = box.ancestorsOfType(e, Part.Face)
    assert sg.edge_convexity(box, e, faces) == "convex"


def test_bad_input():
    with pytest.raises(InputError):
        sg.suggest(Part.makeBox(1, 1, 1).Faces[0], 1.0)
    with pytest.raises(InputError):
        sg.suggest(Part.makeBox(1, 1, 1), 0.0)


def test_accepted_suggestions_become_patterns_of_the_mesh():
    import freecad_fuzzymesh as fm
    from freecad_fuzzymesh.app.meshobject import patterns_of
    from freecad_fuzzymesh.app.patternobject import apply_suggestions, is_pattern
    doc = FreeCAD.newDocument("fmsuggest")
    try:
        part = doc.addObject("Part::Feature", "Plate")
        part.Shape = plate_with_hole()
        doc.recompute()
        obj = fm.make_mesh(doc, part, [fm.Uniform(spacing=3.0)], order=1)
        made = apply_suggestions(doc, obj, part, sg.suggest(part.Shape, 3.0))
        assert len(made) == 1 and is_pattern(made[0]) and made[0] in obj.Group
        pats = patterns_of(obj)
        assert [type(p).__name__ for p in pats] == ["Uniform", "Hole"]
        assert abs(pats[1].anchor.R - 5) < 1e-9 and pats[1].anchor.hl == pytest.approx(4.0)
    finally:
        FreeCAD.closeDocument(doc.Name)
