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
            "FaceRefinement", "Region"]


def test_the_built_in_types_are_declared_and_exported():
    assert registry.names() == BUILT_IN
    assert registry.names(objects=True) == ["Hole", "CrackTip", "Corner", "EdgeRefinement",
                                             "FaceRefinement", "Region"]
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


def _examples():
    box = cp.Box((0, 0, 0), (10, 10, 10))
    return [fm.Uniform(3.0), fm.Corner((1, 2, 3), spacing=0.5, extent=4, core=0.5),
            fm.CrackTip((0, 0, 0), spacing=0.2, extent=3, spokes=10, rosette=False),
            fm.EdgeRefinement(np.array([[0, 0, 0], [5, 0, 0], [5, 5, 0]]), spacing=0.4,
                              extent=2, grading="linear"),
            fm.Hole(cp.Circle((0, 0, 0), (0, 0, 1), 5.0, 2.0), spacing=0.5, extent=6,
                    rings=False, outer_spacing=3.0),
            fm.Region(box, spacing=1.0, transition=2.5),
            fm.FeatureSize(layers=3, curvature=False)]


@pytest.mark.parametrize("pattern", _examples(), ids=lambda p: type(p).__name__)
def test_the_json_form_is_read_by_the_declaration(pattern):
    d = pattern.to_dict()
    back = fm.pattern_from_dict(d)
    assert type(back) is type(pattern) and back.to_dict() == d


def test_a_missing_required_key_is_named():
    d = fm.Corner((1, 2, 3), spacing=0.5, extent=4).to_dict()
    del d["extent"]
    with pytest.raises(InputError, match="lacks 'extent'"):
        fm.pattern_from_dict(d)
    with pytest.raises(InputError, match="one of .*Hole"):
        fm.pattern_from_dict({"type": "NoSuchPattern"})


class Shell(fm.Pattern):
    """A spherical shell of fine spacing: a pattern type added by one module."""

    def __init__(self, anchor, spacing, extent, ref=None):
        self.anchor = anchor if isinstance(anchor, cp.Anchor) else cp.Point(anchor)
        self.spacing, self.extent, self.ref = float(spacing), float(extent), ref

    def to_core(self):
        return cp.GradedCore(self.anchor, kind="corner", spacing=self.spacing,
                             extent=self.extent)

    def to_dict(self):
        return {"type": "Shell", "anchor": self.anchor.to_dict(), "spacing": self.spacing,
                "extent": self.extent}


@pytest.fixture
def shell_type(monkeypatch):
    monkeypatch.setattr(registry, "_TYPES", dict(registry._TYPES))
    registry.get("Hole")                     # the built-in modules loaded first
    return registry.declare(registry.PatternType(
        "Shell", Shell, ("point",),
        (registry.Parameter("spacing", "length", registry.REQUIRED, "Spacing", "spacing", "mm"),
         registry.Parameter("extent", "length", registry.REQUIRED, "Extent", "extent", "mm")),
        pick="a point"))


def test_a_new_type_is_one_declaration(shell_type):
    p = Shell((1.0, 2.0, 3.0), spacing=0.5, extent=4.0)
    back = fm.pattern_from_dict(p.to_dict())             # the JSON reader
    assert isinstance(back, Shell) and back.to_dict() == p.to_dict()
    assert "Shell" in registry.names(objects=True)       # a NodePattern type
    assert "Shell (point): anchor, spacing, extent" in cli.epilog()    # the CLI's help
    assert shell_type.icon == "FuzzyMesh_PatternShell"
    from freecad_fuzzymesh.core.density import SpacingField
    field = SpacingField([fm.Uniform(5.0).to_core(), back.to_core()])
    assert field.spacing(np.array([[1.0, 2.0, 3.0]]))[0] == pytest.approx(0.5)


def test_the_declarations_leave_with_the_fixture():
    assert "Shell" not in registry.names()
