# SPDX-License-Identifier: LGPL-2.1-or-later
"""The geometry's pattern, ``FeatureSize``: the spacing bounded by what the shape needs.

One module and its declaration (``registry.declare``): the class of the scripting API, its
parameters, what it is placed on (the shape itself, measured by ``cad.features``) and how it
builds its core numerics (``core.sizefield.FeatureSizeCore``).  It is the example of adding a
pattern type: nothing else in the package names its parameters.
"""
import numpy as np

from .core import patterns as _core
from .errors import InputError
from .registry import Parameter, Pattern, PatternType, declare

TOLERANCE = 0.02      # relative tolerance of the geometry field's search in the mesher


class FeatureSize(Pattern):
    """The geometry's own pattern: it bounds the local spacing by what the shape needs.

    ``bind(shape)`` (called by the mesher) measures the shape (``cad.features``): the
    curvature of faces and edges (``per_radian`` elements per radian of arc: h <= R /
    per_radian), short edges (h <= the edge's length), narrow faces (h <= the face's width),
    thin walls (``layers`` elements through the wall: h <= t / layers; solids only) and
    narrow gaps (``gap_layers`` across: h <= gap / gap_layers; solids only).  The sources
    make one field graded at ``ratio`` (default ``cad.features.RATIO``, or the mesh's
    gradation limit when steeper), floored at ``min_spacing`` (default diag / 2000); the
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

    @classmethod
    def from_dict(cls, d):
        """The pattern ``to_dict()`` wrote; an unknown key is an error."""
        allowed = [p.key for p in TYPE.parameters]
        unknown = sorted(set(d) - set(allowed) - {"type"})
        if unknown:
            raise InputError("FeatureSize pattern description has unknown keys %s; it takes %s"
                             % (", ".join(unknown), ", ".join(allowed)))
        return cls(**{k: d[k] for k in allowed if k in d})

    def __repr__(self):
        off = [k for k in self.SWITCHES if not getattr(self, k)]
        return "FeatureSize(layers=%g, per_radian=%g%s)" % (
            self.layers, self.per_radian, "".join(", %s=False" % k for k in off))


def _switch(name, what):
    return Parameter(name, "bool", True, None, "Bound the spacing by %s" % what)


# the parameters in the order of the JSON form's keys; the mesh object keeps the first two
# as properties (FeatureLayers, FeaturePerRadian), the others in FeatureOptions
TYPE = declare(PatternType(
    "FeatureSize", FeatureSize, ("shape",),
    (Parameter("layers", "number", None, "FeatureLayers",
               "Element layers through a thin wall (default cad.features.LAYERS)"),
     Parameter("per_radian", "number", None, "FeaturePerRadian",
               "Elements per radian of arc on curved faces and edges"),
     Parameter("gap_layers", "number", None, None, "Element layers across a narrow gap"),
     Parameter("deviation", "number", None, None,
               "Chordal deviation, as a fraction of volume per boundary area (0: none)"),
     Parameter("min_spacing", "length", None, None, "Finest spacing (default: diag / 2000)",
               "mm"),
     Parameter("ratio", "ratio", None, None, "Growth ratio of the geometry's field"),
     _switch("curvature", "the curvature of faces and edges"),
     _switch("thickness", "wall thickness (solids)"),
     _switch("gaps", "narrow gaps (solids)"),
     _switch("short_edges", "short edges"),
     _switch("small_faces", "narrow faces")),
    icon="FuzzyMesh_SuggestPatterns", pick="nothing: it measures the shape"))


def _positive_number(v, name):
    try:
        x = float(v)
    except (TypeError, ValueError):
        raise InputError("%s must be a positive number, got %r" % (name, v)) from None
    if not np.isfinite(x) or x <= 0:
        raise InputError("%s must be a positive number, got %r" % (name, v))
    return x
