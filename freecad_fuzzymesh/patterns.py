# SPDX-License-Identifier: LGPL-2.1-or-later
"""Node patterns of the scripting API (paper, section 3.2).

A pattern is anchored on geometry and carries a spacing at its core, an extent and a grading
law; ``to_core()`` gives the numeric pattern (``core.patterns``) that the spacing field
combines by fuzzy superposition: at each point the pattern with the largest membership gives
the spacing, and a node of a pattern's explicit layout (rings round a hole, a rosette round a
crack tip) is kept only where that pattern's membership is at least every other's
(``core.density`` states the rule in full).

Anchors are FreeCAD geometry (``Part.Edge``, ``Part.Vertex``, ``Part.Face``, a
``FreeCAD.BoundBox``, a solid for a Region), a ``(document_object, "Edge3")`` selection, or
plain numbers (a point as three numbers, an edge as an (N, 3) polyline, the numeric anchors of
``core.patterns`` or their dicts).  FreeCAD geometry is turned into numbers at once
(``cad.anchors``); ``to_dict()`` stores only numbers, plus the sub-element name when the
pattern was made from a selection, so a document object can re-resolve it.

All lengths are in mm.  ``extent`` is measured from the anchor (the rim of a hole, the tip of
a crack, the edge, the face): beyond it the pattern has no say.  ``outer_spacing`` defaults to
the base (Uniform) spacing, reached at the extent.  ``grading`` is one of "geometric"
(constant growth ratio, the default), "linear", "quadratic", "smooth".
"""
import numpy as np

from .errors import InputError, GeometryError
from .core import patterns as _core
from .featurepattern import FeatureSize  # noqa: F401  (the geometry's pattern, own module)
from .registry import (REQUIRED, Parameter, Pattern, PatternType, declare,  # noqa: F401
                       pattern_from_dict)


# --------------------------------------------------------------------------- anchors

def _is_freecad(obj):
    mod = type(obj).__module__ or ""
    return (hasattr(obj, "ShapeType") or mod.split(".")[0] in ("FreeCAD", "Base", "Part", "App")
            or (hasattr(obj, "Shape") and hasattr(obj, "Name")))


def _split_selection(anchor):
    """(geometry, ref, object name) from an anchor that may be a (obj, "Edge3") selection."""
    if (isinstance(anchor, (tuple, list)) and len(anchor) == 2 and isinstance(anchor[1], str)
            and not isinstance(anchor[0], (int, float))):
        obj, sub = anchor
        shape = getattr(obj, "Shape", obj)
        if not hasattr(shape, "getElement"):
            raise InputError("a selection anchor is (document object or shape, 'Edge3'), got %r"
                             % (anchor,))
        try:
            geom = shape.getElement(sub)
        except Exception:
            raise GeometryError("%s has no sub-element %r: pick an edge, vertex or face of it"
                                % (getattr(obj, "Name", "the shape"), sub)) from None
        return geom, sub, getattr(obj, "Name", None)
    return anchor, None, None


def _numeric(anchor):
    """A numeric anchor from numbers: an Anchor, its dict, 3 numbers (point), (N, 3) points."""
    if isinstance(anchor, _core.Anchor):
        return anchor
    if isinstance(anchor, dict):
        return _core.anchor_from_dict(anchor)
    try:
        a = np.asarray(anchor, dtype=np.float64)
    except (TypeError, ValueError):
        raise InputError("cannot read %r as an anchor: give FreeCAD geometry, a point "
                         "(x, y, z), an (N, 3) polyline or a core.patterns anchor" % (anchor,)
                         ) from None
    if a.shape == (3,):
        return _core.Point(a)
    if a.ndim == 2 and a.shape[1] == 3 and len(a) >= 2:
        return _core.Segment(a[0], a[1]) if len(a) == 2 else _core.Polyline(a)
    raise InputError("cannot read an anchor of shape %s: give a point (x, y, z) or an (N, 3) "
                     "array of points along an edge" % (a.shape,))


def _resolve(anchor, want, spacing, extent):
    """(numeric anchor, ref, object name) for one of want = point | line | circle | face | zone."""
    geom, ref, objname = _split_selection(anchor)
    if _is_freecad(geom):
        from .cad import anchors as cad
        if want == "circle":
            a = cad.circle_anchor(geom)
        elif want == "point":
            a = cad.point_anchor(geom)
        elif want == "line":
            a = cad.line_anchor(geom, deflection=0.05 * spacing)
        elif want == "tip":
            a = cad.point_or_line_anchor(geom, deflection=0.05 * spacing)
        elif want == "face":
            a = cad.face_anchor(geom, sample=min(spacing, 0.25 * extent) if extent else spacing)
        else:
            a = cad.zone_anchor(geom)
    else:
        a = _numeric(geom)
    return a, ref, objname


def _check_anchor(a, allowed, pattern, fix):
    if not isinstance(a, allowed):
        raise GeometryError("a %s cannot be anchored on a %s: %s" % (pattern, a.kind, fix))
    return a


# --------------------------------------------------------------------------- patterns

class Uniform(Pattern):
    """The base pattern: the same node spacing over the whole domain (membership 0, so every
    local pattern wins where it reaches)."""

    kind = "uniform"

    def __init__(self, spacing):
        self.spacing = _core.check_spacing(spacing)

    def to_core(self):
        return _core.UniformCore(self.spacing)

    def to_dict(self):
        return {"type": "Uniform", "spacing": self.spacing}

    def __repr__(self):
        return "Uniform(spacing=%g)" % self.spacing


class _Local(Pattern):
    """Shared part of the local patterns: anchor, spacing, extent, grading, outer spacing."""

    type_name = None
    want = None
    allowed = ()
    fix = ""
    core_kind = None

    def __init__(self, anchor, spacing, extent, grading="geometric", outer_spacing=None,
                 core=0.0, ref=None):
        self.spacing = _core.check_spacing(spacing)
        self.extent = _core.check_length(extent, "extent")
        self.core = _core.check_length(core, "core")
        if self.extent == 0 and self.type_name != "Region":
            raise InputError("%s: extent must be a positive length in mm (the distance from the "
                             "anchor over which the spacing grades out to the base spacing)"
                             % self.type_name)
        if self.extent < self.core:
            raise InputError("%s: extent %g is smaller than the core %g; the extent is the "
                             "distance from the anchor where the pattern ends: give extent >= "
                             "core" % (self.type_name, self.extent, self.core))
        self.grading = _core.check_grading(grading)
        self.outer_spacing = (None if outer_spacing is None
                              else _core.check_spacing(outer_spacing, "outer_spacing"))
        a, sub, objname = _resolve(anchor, self.want, self.spacing, self.extent)
        self.anchor = _check_anchor(a, self.allowed, self.type_name, self.fix)
        self.ref = ref if ref is not None else sub
        self.ref_object = objname

    def _core_args(self):
        return dict(spacing=self.spacing, extent=self.extent, core=self.core,
                    grading=self.grading, outer_spacing=self.outer_spacing)

    def _extra(self):
        return {}

    def to_core(self):
        return _core.GradedCore(self.anchor, kind=self.core_kind, **self._core_args())

    def to_dict(self):
        d = {"type": self.type_name, "anchor": self.anchor.to_dict(), "spacing": self.spacing,
             "extent": self.extent, "core": self.core, "grading": self.grading,
             "outer_spacing": self.outer_spacing}
        d.update(self._extra())
        if self.ref is not None:
            d["ref"] = self.ref
        if self.ref_object is not None:
            d["ref_object"] = self.ref_object
        return d

    def __repr__(self):
        return "%s(%s, spacing=%g, extent=%g)" % (self.type_name, self.anchor.kind,
                                                 self.spacing, self.extent)


class Region(_Local):
    """Uniform ``spacing`` inside a finite zone: a box (``FreeCAD.BoundBox``, a box solid, a
    ``core.patterns.Box``), a sphere or a cylinder (a solid or the numeric anchor).
    Membership 1 inside, 0 outside; with ``transition > 0`` the spacing grades to the outer
    spacing over that distance outside the zone."""

    type_name = "Region"
    want = "zone"
    allowed = (_core.Box, _core.Sphere, _core.Cylinder)
    fix = "give a box, a sphere or a cylinder (a FreeCAD BoundBox, a box/sphere/cylinder " \
          "solid, or core.patterns.Box/Sphere/Cylinder)"
    core_kind = "region"

    def __init__(self, zone, spacing, transition=0.0, grading="geometric", outer_spacing=None,
                 ref=None):
        super().__init__(zone, spacing, transition, grading, outer_spacing, 0.0, ref)

    @property
    def transition(self):
        return self.extent

    def __repr__(self):
        return "Region(%s, spacing=%g, transition=%g)" % (self.anchor.kind, self.spacing,
                                                          self.extent)


class Hole(_Local):
    """Fine at the rim of a hole, graded out to the base spacing at ``extent`` (from the rim).

    Anchor: the hole's circular edge or its cylindrical face (or a ``core.patterns.Circle``).
    On an edge the pattern is the rim circle; ``depth`` (mm) extends it both ways along the
    axis, a cylindrical face gives the wall itself, and ``bind(shape)`` (called by the
    mesher) extends a rim edge without ``depth`` to the wall of the shape it bounds.
    Explicit layout (``rings=True``): rings of nodes round the axis, each one local spacing
    further out (paper, Fig. 3(a))."""

    type_name = "Hole"
    want = "circle"
    allowed = (_core.Circle,)
    fix = "pick the circular rim edge of the hole or its cylindrical face; for a straight " \
          "or free-form edge use EdgeRefinement"
    core_kind = "hole"

    def __init__(self, anchor, spacing, extent, grading="geometric", outer_spacing=None,
                 core=0.0, rings=True, depth=None, ref=None):
        super().__init__(anchor, spacing, extent, grading, outer_spacing, core, ref)
        self.rings = bool(rings)
        self.depth = depth
        if depth is not None:
            a = self.anchor
            self.anchor = _core.Circle(a.c, a.n, a.R, _core.check_length(depth, "depth"))

    def bind(self, shape):
        """A Hole on a rim edge (a circle, no ``depth``) extended to the cylindrical wall of
        ``shape`` that the rim bounds, so a through hole is fine along its whole depth."""
        if self.depth is not None or self.anchor.hl > 0:
            return self
        from .cad import anchors as cad
        wall = cad.hole_wall(self.anchor, shape)
        if wall is None:
            return self
        p = object.__new__(type(self))
        p.__dict__.update(self.__dict__)
        p.anchor = wall
        return p

    def to_core(self):
        return _core.HoleCore(self.anchor, rings=self.rings, **self._core_args())

    def _extra(self):
        return {"rings": self.rings}


class CrackTip(_Local):
    """A fine rosette at a crack tip, graded outward to ``extent``.

    Anchor: the tip (a vertex or a point) or the crack front (an edge or a polyline).
    Explicit layout (``rosette=True``): the tip node(s) and rings of at least ``spokes`` nodes
    (paper, Fig. 3(b)); round a point tip the rings lie in the plane normal to ``normal`` when
    given, else they are spherical shells; round a front they lie in its normal planes."""

    type_name = "CrackTip"
    want = "tip"
    allowed = (_core.Point, _core.Segment, _core.Polyline)
    fix = "pick the crack-tip vertex or the crack-front edge"
    core_kind = "crack_tip"

    def __init__(self, anchor, spacing, extent, grading="geometric", outer_spacing=None,
                 core=0.0, rosette=True, spokes=8, normal=None, ref=None):
        super().__init__(anchor, spacing, extent, grading, outer_spacing, core, ref)
        self.rosette = bool(rosette)
        self.spokes = int(spokes)
        self.normal = None
        if normal is not None:
            self.normal = _core._unit(_as_xyz(normal), "normal").tolist()
        self.to_core()                     # validate spokes now, not at meshing time

    def to_core(self):
        return _core.CrackTipCore(self.anchor, rosette=self.rosette, spokes=self.spokes,
                                  normal=self.normal, **self._core_args())

    def _extra(self):
        return {"rosette": self.rosette, "spokes": self.spokes, "normal": self.normal}


class Corner(_Local):
    """Stress concentration at a corner: fine at the vertex, graded out to ``extent``."""

    type_name = "Corner"
    want = "point"
    allowed = (_core.Point,)
    fix = "pick the corner vertex (or give its point (x, y, z))"
    core_kind = "corner"


class EdgeRefinement(_Local):
    """Fine along an edge (any curve: segment, polyline by arc length, circle), graded out to
    ``extent`` from it."""

    type_name = "EdgeRefinement"
    want = "line"
    allowed = (_core.Segment, _core.Polyline, _core.Circle)
    fix = "pick an edge (or give an (N, 3) polyline)"
    core_kind = "edge"


class FaceRefinement(_Local):
    """Fine along a face (sampled by a triangulation), graded out to ``extent`` from it."""

    type_name = "FaceRefinement"
    want = "face"
    allowed = (_core.SampledFace,)
    fix = "pick a face (or give a core.patterns.SampledFace)"
    core_kind = "face"


def _as_xyz(v):
    if hasattr(v, "x") and hasattr(v, "y") and hasattr(v, "z"):
        return (v.x, v.y, v.z)
    return v


# ------------------------------------------------------------------ the declarations
GRADINGS = ["geometric", "linear", "quadratic", "smooth"]


def _spacing():
    return Parameter("spacing", "length", REQUIRED, "Spacing", "Node spacing at the anchor",
                     "mm", prop_default=1.0)


def _extent(name="extent", help="Distance from the anchor where the spacing has graded out"):
    return Parameter(name, "length", REQUIRED if name == "extent" else 0.0, "Extent", help,
                     "mm", key="extent", prop_default=10.0)


def _graded():
    return (Parameter("grading", "choice", "geometric", "Grading", "Grading law",
                      choices=GRADINGS),
            Parameter("outer_spacing", "length", None, "OuterSpacing",
                      "Spacing reached at the extent (0: the base spacing)", "mm",
                      zero_is_none=True, prop_default=0.0))


def _local(*own):
    """spacing, extent, core, outer spacing, grading, then the type's own parameters."""
    grading, outer = _graded()
    return (_spacing(), _extent(),
            Parameter("core", "length", 0.0, "CoreSize",
                      "Distance from the anchor with the fine spacing before grading starts",
                      "mm"),
            outer, grading) + own


def _layout(name, default=True):
    return Parameter(name, "bool", default, "Layout",
                     "Explicit node layout: rings round a hole, rosette round a crack tip")


def _part(name):
    import Part
    return getattr(Part, name)


def _fits_hole(e):
    if isinstance(e, _part("Edge")):
        return isinstance(e.Curve, _part("Circle"))
    if isinstance(e, _part("Face")):
        return isinstance(e.Surface, _part("Cylinder"))
    return False


def _fits_region(e):
    if not isinstance(e, _part("Shape")) or not e.Solids:
        return False
    try:
        from .cad.anchors import zone_anchor
        zone_anchor(e)
        return True
    except InputError:
        return False


declare(PatternType("Uniform", Uniform, ("domain",), (_spacing(),),
                    icon="FuzzyMesh_MeshObject", make=lambda anchor, v: Uniform(v["spacing"])))
declare(PatternType(
    "Hole", Hole, ("edge", "face"),
    _local(_layout("rings"),
           Parameter("depth", "length", None, "Depth",
                     "Hole on a rim edge: extend the rim along the axis by this length, both "
                     "ways (0: the whole wall of the hole)", "mm", stored=False,
                     zero_is_none=True, on=("edge",), prop_default=0.0)),
    pick="the hole's circular edge or cylindrical face", fits=_fits_hole))
declare(PatternType(
    "CrackTip", CrackTip, ("vertex", "edge", "point"),
    _local(_layout("rosette"),
           Parameter("spokes", "count", 8, "Spokes",
                     "Crack tip: nodes on the first ring of the rosette"),
           Parameter("normal", "vector", None, None,
                     "Crack tip: the normal of the plane of its rings (None: spheres)")),
    pick="the crack-tip vertex or crack-front edge",
    fits=lambda e: isinstance(e, (_part("Vertex"), _part("Edge")))))
declare(PatternType("Corner", Corner, ("vertex", "point"), _local(),
                    pick="the corner vertex", fits=lambda e: isinstance(e, _part("Vertex"))))
declare(PatternType("EdgeRefinement", EdgeRefinement, ("edge",), _local(), pick="an edge",
                    fits=lambda e: isinstance(e, _part("Edge"))))
declare(PatternType("FaceRefinement", FaceRefinement, ("face",), _local(), pick="a face",
                    fits=lambda e: isinstance(e, _part("Face"))))
declare(PatternType(
    "Region", Region, ("box",),
    (_spacing(), _extent("transition", "Distance from the anchor where the spacing has "
                         "graded out")) + _graded(),
    pick="a box, sphere or cylinder solid", fits=_fits_region))


def __getattr__(name):
    if name == "PATTERN_TYPES":            # name -> API class of every declared type
        from . import registry
        return {t.name: t.cls for t in registry.types()}
    raise AttributeError("module %r has no attribute %r" % (__name__, name))


def save_patterns(patterns, path):
    """Write patterns to a JSON pattern file (a list of ``to_dict()``s)."""
    import json
    data = {"format": "fuzzymesh-patterns", "version": 1,
            "patterns": [p.to_dict() for p in patterns]}
    with open(path, "w") as fh:
        json.dump(data, fh, indent=1)


def load_patterns(path):
    """Read a pattern file written by :func:`save_patterns`."""
    import json
    try:
        with open(path) as fh:
            data = json.load(fh)
    except (OSError, ValueError) as e:
        raise InputError("cannot read the pattern file %s: %s" % (path, e)) from None
    if not isinstance(data, dict) or data.get("format") != "fuzzymesh-patterns":
        raise InputError("%s is not a FuzzyMesh pattern file (no 'format': "
                         "'fuzzymesh-patterns')" % path)
    return [pattern_from_dict(d) for d in data.get("patterns", [])]
