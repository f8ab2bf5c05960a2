# SPDX-License-Identifier: LGPL-2.1-or-later
"""The pattern registry: each type declared once, and everything reads the declaration."""
import inspect

import numpy as np
import pytest

import freecad_fuzzymesh as fm
from freecad_fuzzymesh import cli, registry
from freecad_fuzzymesh.core import patterns as cp
from freecad_fuzzymesh.errors import InputError

BUILT_IN = ["FeatureSize", "Uniform", "Hole", "CrackTip", "Corner", "EdgeRefinement",
            "FaceRefinement", "Region", "ResultRefinement"]


def test_the_built_in_types_are_declared_and_exported():
    assert registry.names() == BUILT_IN
    assert registry.names(objects=True) == ["Hole", "CrackTip", "Corner", "EdgeRefinement",
                                             "FaceRefinement", "Region", "ResultRefinement"]
    for t in registry.types():
        assert getattr(fm, t.name) is t.cls
        assert issubclass(t.cls, fm.Pattern)


@pytest.mark.parametrize("name", BUILT_IN)
def test_every_parameter_is_a_keyword_of_the_class(name):
    t = registry.get(name)
    keywords = set(inspect.signature(t.cls.__init__).parameters)
    for p in t.parameters:
        assert p.name in keywords, (name, p.name)
        if p.default is not registry.REQUIRED:
            assert inspect.signature(t.cls.__init__).parameters[p.name].default == p.default, \
                (name, p.name)


def test_the_geometry_pattern_declares_its_settings():
    t = registry.get("FeatureSize")
    assert [p.name for p in t.parameters] == list(fm.FeatureSize().settings())
    assert t.placed_on == ("shape",) and not t.is_object and not t.anchored


def _estimate():
    """The numbers of an error estimate on a box of 2 x 2 x 2 cubes (no FreeCAD, no solve):
    the error at one corner."""
    from tetmesh import box as tet_box
    X, T = tet_box(2, size=(10.0, 10.0, 10.0))
    centre = X[T].mean(axis=1)
    return {"nodes": X, "tets": T, "indicator": 1.0 / (1.0 + np.linalg.norm(centre, axis=1)),
            "size": np.full(len(T), 5.0), "energy_sq": 1.0, "order": 1}


def _examples():
    box = cp.Box((0, 0, 0), (10, 10, 10))
    return [fm.Uniform(3.0), fm.Corner((1, 2, 3), spacing=0.5, extent=4, core=0.5),
            fm.CrackTip((0, 0, 0), spacing=0.2, extent=3, spokes=10, rosette=False),
            fm.EdgeRefinement(np.array([[0, 0, 0], [5, 0, 0], [5, 5, 0]]), spacing=0.4,
                              extent=2, grading="linear"),
            fm.Hole(cp.Circle((0, 0, 0), (0, 0, 1), 5.0, 2.0), spacing=0.5, extent=6,
                    rings=False, outer_spacing=3.0),
            fm.Region(box, spacing=1.0, transition=2.5),
            fm.FeatureSize(layers=3, curvature=False),
            fm.ResultRefinement(_estimate(), target_error=0.1, min_spacing=0.5)]


@pytest.mark.parametrize("pattern", _examples(), ids=lambda p: type(p).__name__)
def test_the_json_form_is_read_by_the_declaration(pattern):
    d = pattern.to_dict()
    back = fm.pattern_from_dict(d)
    assert type(back) is type(pattern) and back.to_dict() == d


def test_the_result_pattern_is_a_declaration():
    t = registry.get("ResultRefinement")
    assert t.cls is fm.ResultRefinement and t.placed_on == ("result",)
    assert t.is_object and not t.anchored and t.icon == "FuzzyMesh_PatternResultRefinement"
    assert t.properties == ["TargetError", "MaxRatio", "GradationRatio", "MinSpacing",
                            "MaxSpacing"]
    assert [q.name for q in t.extra_properties] == ["ResultData", "ResultSource"]
    assert ("ResultRefinement (result): data, target_error?, max_ratio?, gradation?, "
            "min_spacing?, max_spacing?") in " ".join(cli.epilog().split())
    adapt = cli.build_parser().parse_args(["adapt", "x.FCStd"])
    assert (adapt.target_error, adapt.max_ratio, adapt.gradation) == tuple(
        t.parameter(k).default for k in ("target_error", "max_ratio", "gradation"))


def test_a_missing_required_key_is_named():
    d = fm.Corner((1, 2, 3), spacing=0.5, extent=4).to_dict()
    del d["extent"]
    with pytest.raises(InputError, match="lacks 'extent'"):
        fm.pattern_from_dict(d)
    with pytest.raises(InputError, match="one of .*Hole"):
        fm.pattern_from_dict({"type": "NoSuchPattern"})


def _point(anchor):
    """(core Point, sub-element name) of a point, a core Point or a (shape or document
    object, "Vertex3") selection."""
    if isinstance(anchor, (tuple, list)) and len(anchor) == 2 and isinstance(anchor[1], str):
        obj, sub = anchor
        v = getattr(obj, "Shape", obj).getElement(sub).Point
        return cp.Point((v.x, v.y, v.z)), sub
    if isinstance(anchor, cp.Anchor):
        return anchor, None
    return cp.Point(anchor), None


class Shell(fm.Pattern):
    """A ball of fine spacing round a point, graded out beyond it: a pattern type added by
    one module (this one)."""

    def __init__(self, anchor, spacing, extent, radius=0.0, ref=None):
        self.anchor, sub = _point(anchor)
        self.spacing = cp.check_spacing(spacing)
        self.extent = cp.check_length(extent, "extent")
        self.radius = cp.check_length(radius, "radius")
        self.ref = ref if ref is not None else sub
        self.ref_object = None

    def to_core(self):
        return cp.GradedCore(self.anchor, kind="corner", spacing=self.spacing,
                             extent=self.extent, core=self.radius)

    def to_dict(self):
        d = {"type": "Shell", "anchor": self.anchor.to_dict(), "spacing": self.spacing,
             "extent": self.extent, "radius": self.radius}
        if self.ref is not None:
            d["ref"] = self.ref
        return d


def _fits_vertex(element):
    import Part
    return isinstance(element, Part.Vertex)


@pytest.fixture
def shell_type(monkeypatch):
    monkeypatch.setattr(registry, "_TYPES", dict(registry._TYPES))
    registry.get("Hole")                     # the built-in modules loaded first
    return registry.declare(registry.PatternType(
        "Shell", Shell, ("vertex", "point"),
        (registry.Parameter("spacing", "length", registry.REQUIRED, "Spacing", "spacing", "mm"),
         registry.Parameter("extent", "length", registry.REQUIRED, "Extent", "extent", "mm"),
         registry.Parameter("radius", "length", 0.0, "ShellRadius",
                            "Radius of the ball kept at the fine spacing", "mm")),
        pick="a vertex", fits=_fits_vertex))


def test_a_new_type_is_one_declaration(shell_type):
    p = Shell((1.0, 2.0, 3.0), spacing=0.5, extent=4.0, radius=1.0)
    back = fm.pattern_from_dict(p.to_dict())             # the JSON reader
    assert isinstance(back, Shell) and back.to_dict() == p.to_dict()
    assert "Shell" in registry.names(objects=True)       # a NodePattern type
    assert "Shell (vertex, point): anchor, spacing, extent, radius?" in cli.epilog()
    assert shell_type.icon == "FuzzyMesh_PatternShell"
    from freecad_fuzzymesh.core.density import SpacingField
    field = SpacingField([fm.Uniform(5.0).to_core(), back.to_core()])
    h = field.spacing(np.array([[1.0, 2.0, 3.0], [1.9, 2.0, 3.0], [9.0, 2.0, 3.0]]))
    assert h[0] == pytest.approx(0.5) and h[1] == pytest.approx(0.5)   # inside the radius
    assert h[2] == pytest.approx(5.0)                                   # beyond the extent


def test_a_new_type_reads_the_clis_pattern_dicts(shell_type):
    Part = pytest.importorskip("Part")
    box = Part.makeBox(10, 10, 10)
    v = box.Vertexes[2].Point
    by_name = cli.pattern_of({"type": "Shell", "anchor": "Vertex3", "spacing": 0.5,
                              "extent": 4, "radius": 1}, box)
    assert isinstance(by_name, Shell) and by_name.ref == "Vertex3"
    assert by_name.anchor.to_dict() == cp.Point((v.x, v.y, v.z)).to_dict()
    by_point = cli.pattern_of({"type": "Shell", "anchor": [1, 2, 3], "spacing": 0.5,
                               "extent": 4}, box)
    assert by_point.radius == 0.0 and by_point.ref is None
    with pytest.raises(InputError, match="unknown key thickness; a Shell takes "
                                         "spacing, extent, radius"):
        cli.pattern_of({"type": "Shell", "anchor": "Vertex3", "spacing": 0.5, "extent": 4,
                        "thickness": 1}, box)


class _Block:
    """A FreeCAD document with a 10 mm box and a FuzzyMesh mesh object of it (base spacing
    4 mm), saved and opened again by ``reopened()``."""

    def __init__(self, path):
        import FreeCAD
        self.FreeCAD, self.path = FreeCAD, path
        self.doc = FreeCAD.newDocument("fmregistry")
        self.part = self.doc.addObject("Part::Box", "Block")
        self.doc.recompute()
        self.mesh = fm.make_mesh(self.doc, self.part, [fm.Uniform(spacing=4.0)], order=1)

    def patterns(self):
        from freecad_fuzzymesh.app.meshobject import patterns_of
        return patterns_of(self.mesh)

    def reopened(self):
        """The mesh object's patterns read from the document saved and opened again."""
        name = self.mesh.Name
        self.doc.saveAs(self.path)
        self.FreeCAD.closeDocument(self.doc.Name)
        self.doc = self.FreeCAD.openDocument(self.path)
        self.part, self.mesh = self.doc.getObject("Block"), self.doc.getObject(name)
        return self.patterns()

    def close(self):
        self.FreeCAD.closeDocument(self.doc.Name)


@pytest.fixture
def block(tmp_path):
    pytest.importorskip("FreeCAD")
    b = _Block(str(tmp_path / "block.FCStd"))
    yield b
    b.close()


def test_a_new_type_is_a_document_object(shell_type, block):
    from freecad_fuzzymesh.app import patternobject as po
    doc, part = block.doc, block.part
    obj = po.make_pattern(doc, block.mesh, "Shell", (part, "Vertex8"), spacing=0.5,
                          extent=4.0, radius=1.5)
    assert "Shell" in obj.getEnumerationsOfProperty("PatternType")
    assert "ShellRadius" in obj.PropertiesList                # its own property
    assert obj.ShellRadius.getValueAs("mm") == pytest.approx(1.5)
    assert po.what_to_pick("Shell") == "a vertex"
    assert po.fits("Shell", part.Shape.Vertexes[0])
    assert not po.fits("Shell", part.Shape.Edges[0])
    n = len(doc.Objects)
    with pytest.raises(InputError, match="a Shell has no parameter 'rings'; it takes "
                                         "spacing, extent, radius"):
        po.make_pattern(doc, None, "Shell", (part, "Vertex8"), rings=False)
    assert len(doc.Objects) == n                             # refused before making it
    got = block.patterns()
    assert [type(p).__name__ for p in got] == ["Uniform", "Shell"]
    shell = got[1]
    corner = part.Shape.Vertexes[7].Point
    c = np.array([corner.x, corner.y, corner.z])
    assert shell.anchor.to_dict() == cp.Point(c).to_dict()
    assert (shell.spacing, shell.extent, shell.radius) == (0.5, 4.0, 1.5)
    assert (shell.ref, shell.ref_object) == ("Vertex8", "Block")
    again = block.reopened()
    assert again[1].to_dict() == shell.to_dict()             # saved with the document
    fine = fm.mesh_shape(block.part.Shape, again, order=1, feature_size=False)
    plain = fm.mesh_shape(block.part.Shape, again[:1], order=1, feature_size=False)

    def near(m):
        return int((np.linalg.norm(m.nodes - c, axis=1) < 2.0).sum())
    assert near(fine) > 10 * max(1, near(plain))               # meshed fine there


def test_the_declarations_leave_with_the_fixture():
    assert "Shell" not in registry.names()


def test_the_result_pattern_is_a_document_object(block):
    from freecad_fuzzymesh.app import patternobject as po
    doc, mesh = block.doc, block.mesh
    with pytest.raises(InputError, match="a ResultRefinement is made from a solved "
                                         "analysis .*: pass source="):
        po.make_pattern(doc, mesh, "ResultRefinement")        # the mesh is in no analysis
    assert len(mesh.Group) == 0
    obj = po.make_pattern(doc, mesh, "ResultRefinement", source=_estimate(),
                          target_error=0.1, min_spacing=0.5)
    assert obj.Reference is None or obj.Reference[0] is None
    assert obj.TargetError == pytest.approx(0.1) and obj.MaxRatio == pytest.approx(3.0)
    assert obj.MinSpacing.getValueAs("mm") == pytest.approx(0.5)
    assert obj.MaxSpacing.getValueAs("mm") == 0.0                    # no limit
    assert obj.getEditorMode("ResultData") == ["Hidden"]
    assert obj.getEditorMode("ResultSource") == ["ReadOnly"]
    assert po.describe(obj).startswith("ResultRefinement  target 10 %, step ratio 3")
    got = block.patterns()[1]
    assert isinstance(got, fm.ResultRefinement)
    assert (got.target_error, got.min_spacing, got.max_spacing) == (0.1, 0.5, None)
    po.write_pattern(obj, got.with_parameters(target_error=0.2))   # a new estimate
    assert po.to_pattern(obj).target_error == pytest.approx(0.2)
    with pytest.raises(InputError, match="cannot be written into a ResultRefinement"):
        po.write_pattern(obj, fm.Uniform(2.0))
    before = po.to_pattern(obj).to_dict()
    again = block.reopened()[1]                                      # saved with the document
    assert again.to_dict() == before and again.target_error == pytest.approx(0.2)
