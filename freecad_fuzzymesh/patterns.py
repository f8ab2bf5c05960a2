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

class Pattern:
    """Base class of the node patterns: ``to_core()`` (numeric pattern), ``to_dict()``."""

    kind = None

    def to_core(self):
        raise NotImplementedError

    def to_dict(self):
        raise NotImplementedError

    def bind(self, shape):
        """This pattern completed from the shape being meshed (the same pattern by default;
        a Hole picked by a rim edge takes the whole hole wall)."""
        return self

    @classmethod
    def from_dict(cls, d):
        return pattern_from_dict(d)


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


TOLERANCE = 0.02      # relative tolerance of the geometry field's search in the mesher


class FeatureSize(Pattern):
    """The geometry's own pattern: it bounds the local spacing by what the shape needs.

    ``bind(shape)`` (called by the mesher) measures the shape (``cad.features``): the
    curvature of faces and edges (``per_radian`` elements per radian of arc: h <= R /
    per_radian), short edges (h <= the edge's length), narrow faces (h <= the face's width),
    thin walls (``layers`` elements through the wall: h <= t / layers; solids only) and
    narrow gaps (``gap_layers`` across: h <= gap / gap_layers; solids only).  The sources
    make one field graded at ``ratio`` (default ``cad.features.RATIO``, or the mesh's
    gradation limit when steeper), floored at ``min_spacing`` (default diag / 1000); the
    curvature bound also keeps the chordal deviation below ``deviation`` times the solid's
    volume per boundary area (``cad.features``), so the chordal volume loss stays below
    about 2/3 of ``deviation``.

    In the superposition it is a bound (``core.density``, rule 4): h = min(h_user, h_geo),
    so it never coarsens a user pattern's zone, and a user pattern finer than the geometry
    keeps its spacing.  ``mesh_shape`` adds ``FeatureSize()`` to every pattern list that
    holds none, unless ``feature_size=False``.  Shells: curvature, short edges and narrow
    faces only."""

    kind = "feature_size"
    type_name = "FeatureSize"
    SWITCHES = ("curvature", "thickness", "gaps", "short_edges", "small_faces")

    def __init__(self, layers=None, per_radian=None, curvature=True, thickness=True,
                 gaps=True, short_edges=True, small_faces=True, gap_layers=None,
                 min_spacing=None, ratio=None, deviation=None):
        from .cad import features as _f  # noqa: F401  (constants only: no FreeCAD import)
        self.layers = _positive_number(_f.LAYERS if layers is None else layers, "layers")
        self.per_radian = _positive_number(_f.PER_RADIAN if per_radian is None else per_radian,
                                           "per_radian")
        self.gap_layers = _positive_number(_f.GAP_LAYERS if gap_layers is None else gap_layers,
                                           "gap_layers")
        self.deviation = float(_f.DEVIATION if deviation is None else deviation)
        if not np.isfinite(self.deviation) or self.deviation < 0:
            raise InputError("deviation must be a number >= 0 (0: no chordal bound), got %r"
                             % (deviation,))
        self.min_spacing = (None if min_spacing is None
                            else _core.check_spacing(min_spacing, "min_spacing"))
        if ratio is not None:
            from .core.gradation import check_ratio
            ratio = check_ratio(ratio)
        self.ratio = ratio
        self.curvature = bool(curvature)
        self.thickness = bool(thickness)
        self.gaps = bool(gaps)
        self.short_edges = bool(short_edges)
        self.small_faces = bool(small_faces)
        self._shape = None           # set by bind()
        self._sources = None         # measured from it when first asked for
        self.stats = {}

    def settings(self):
        return dict(layers=self.layers, per_radian=self.per_radian, gap_layers=self.gap_layers,
                    deviation=self.deviation, min_spacing=self.min_spacing, ratio=self.ratio,
                    curvature=self.curvature,
                    thickness=self.thickness, gaps=self.gaps, short_edges=self.short_edges,
                    small_faces=self.small_faces)

    def for_surfaces(self):
        """The same pattern for a shell mesh: no wall thickness, no gaps."""
        d = self.settings()
        d.update(thickness=False, gaps=False)
        return FeatureSize(**d)

    def bind(self, shape):
        """This pattern for *shape* (a new pattern; binding the same shape again returns it
        unchanged).  The shape is measured when the sources are first asked for (by
        ``to_core()``), so binding costs nothing until the field is built."""
        if self._shape is shape:
            return self
        p = FeatureSize(**self.settings())
        p._shape = shape
        return p

    @property
    def sources(self):
        """The size sources (``core.sizefield.Sources``) measured on the bound shape; None
        before ``bind``."""
        if self._sources is None and self._shape is not None:
            from .cad import features
            st = {}
            self._sources = features.feature_sources(
                self._shape, layers=self.layers, per_radian=self.per_radian,
                gap_layers=self.gap_layers, deviation=self.deviation,
                min_spacing=self.min_spacing, curvature=self.curvature,
                thickness=self.thickness, gaps=self.gaps, short_edges=self.short_edges,
                small_faces=self.small_faces, stats=st)
            self.stats = st
        return self._sources

    @property
    def bound(self):
        return self._shape is not None

    def to_core(self):
        if not self.bound:
            raise InputError("FeatureSize measures the shape it meshes: mesh_shape binds it; "
                             "to use it alone, call pattern.bind(shape) first")
        from .core import sizefield
        from .cad import features
        return sizefield.FeatureSizeCore(self.sources, self.ratio or features.RATIO,
                                         tolerance=TOLERANCE)

    def to_dict(self):
        d = {"type": "FeatureSize"}
        d.update(self.settings())
        return d

    def __repr__(self):
        off = [k for k in self.SWITCHES if not getattr(self, k)]
        return "FeatureSize(layers=%g, per_radian=%g%s)" % (
            self.layers, self.per_radian, "".join(", %s=False" % k for k in off))


def _positive_number(v, name):
    try:
        x = float(v)
    except (TypeError, ValueError):
        raise InputError("%s must be a positive number, got %r" % (name, v)) from None
    if not np.isfinite(x) or x <= 0:
        raise InputError("%s must be a positive number, got %r" % (name, v))
    return x


def _as_xyz(v):
    if hasattr(v, "x") and hasattr(v, "y") and hasattr(v, "z"):
        return (v.x, v.y, v.z)
    return v


PATTERN_TYPES = {c.__name__: c for c in (Uniform, Region, Hole, CrackTip, Corner,
                                         EdgeRefinement, FaceRefinement, FeatureSize)}
# pattern types declared in a module of their own: {type name: module of this package}
DECLARED_TYPES = {"ResultRefinement": "resultpattern"}


def declared_type(name):
    """The class of a pattern type declared in a module of its own, or None."""
    mod = DECLARED_TYPES.get(name)
    if mod is None:
        return None
    import importlib
    return getattr(importlib.import_module("." + mod, __package__), name)


def pattern_from_dict(d):
    """The pattern ``to_dict()`` wrote (plain JSON-able data)."""
    t = d.get("type") if isinstance(d, dict) else None
    if t in DECLARED_TYPES:
        return declared_type(t).from_dict(d)
    if t not in PATTERN_TYPES:
        raise InputError("not a pattern description: %r; expected a dict with 'type' one of %s"
                         % (d if not isinstance(d, dict) else t,
                            ", ".join(list(PATTERN_TYPES) + list(DECLARED_TYPES))))
    if t == "FeatureSize":
        allowed = ("layers", "per_radian", "gap_layers", "deviation", "min_spacing", "ratio") + \
            FeatureSize.SWITCHES
        unknown = sorted(set(d) - set(allowed) - {"type"})
        if unknown:
            raise InputError("FeatureSize pattern description has unknown keys %s; it takes %s"
                             % (", ".join(unknown), ", ".join(allowed)))
        return FeatureSize(**{k: d[k] for k in allowed if k in d})
    try:
        if t == "Uniform":
            return Uniform(d["spacing"])
        anchor = _core.anchor_from_dict(d["anchor"])
        common = dict(spacing=d["spacing"], grading=d.get("grading", "geometric"),
                      outer_spacing=d.get("outer_spacing"), ref=d.get("ref"))
        if t == "Region":
            p = Region(anchor, transition=d.get("extent", 0.0), **common)
        elif t == "Hole":
            p = Hole(anchor, extent=d["extent"], core=d.get("core", 0.0),
                     rings=d.get("rings", True), **common)
        elif t == "CrackTip":
            p = CrackTip(anchor, extent=d["extent"], core=d.get("core", 0.0),
                         rosette=d.get("rosette", True), spokes=d.get("spokes", 8),
                         normal=d.get("normal"), **common)
        else:
            p = PATTERN_TYPES[t](anchor, extent=d["extent"], core=d.get("core", 0.0), **common)
    except KeyError as e:
        raise InputError("%s pattern description lacks %s" % (t, e)) from None
    p.ref_object = d.get("ref_object")
    return p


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
