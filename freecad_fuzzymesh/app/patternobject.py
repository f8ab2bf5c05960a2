# SPDX-License-Identifier: LGPL-2.1-or-later
"""The NodePattern document object: one local node pattern, a child of a FuzzyMesh mesh object.

An ``App::FeaturePython`` whose properties describe a pattern of ``freecad_fuzzymesh.patterns``:

    PatternType   Hole | CrackTip | Corner | EdgeRefinement | FaceRefinement | Region | ...
    Reference     (Part object, ["Edge3"]): the picked vertex, edge or face; for a Region the
                  whole object (a box, sphere or cylinder solid) with no sub-element
    Spacing       node spacing at the anchor (mm)
    Extent        distance from the anchor over which the spacing grades out (Region: the
                  transition outside the zone)
    CoreSize      distance from the anchor that keeps the fine spacing before grading starts
    OuterSpacing  spacing reached at the extent (0: the mesh object's base spacing)
    Grading       geometric | linear | quadratic | smooth
    Layout        explicit node layout (Hole: rings, CrackTip: rosette)
    Depth         Hole on a rim edge: length along the axis, both ways (0: the whole wall of
                  the hole the rim bounds, found when the mesher binds the pattern)
    Spokes        CrackTip: nodes on the first ring

These are the properties the built-in types declare (``registry``); a type declared by
another module adds its own, and every declared type that a NodePattern describes is a
PatternType (the list is read from the registry when an object is made or restored).  A
type not placed on picked geometry has no Reference: a ``ResultRefinement``
(``resultpattern``) is made from a solved analysis and keeps its parameters (TargetError,
MaxRatio, GradationRatio, MinSpacing, MaxSpacing) and its error estimate (the included file
ResultData) in the properties that module declares.

The mesh object reads its children through ``to_pattern(obj)`` (``meshobject.patterns_of``).
The geometry is re-read from the referenced object at every call, so a pattern follows its edge
when the Part changes.  No FreeCADGui import here.
"""
import FreeCAD

from .proxy import ProxyBase, add_property as _add
from .. import registry
from ..errors import GeometryError, InputError

TYPE = "App::FeaturePython"
PROXY_TYPE = "FuzzyMesh::NodePattern"

GRADINGS = list(registry.get("Hole").parameter("grading").choices)


def __getattr__(name):
    if name == "PATTERN_TYPES":            # the declared types a NodePattern describes, now
        return registry.names(objects=True)
    raise AttributeError("module %r has no attribute %r" % (__name__, name))


def fits(pattern_type, element):
    """Whether a picked shape *element* (Part.Vertex/Edge/Face, or a whole shape for a Region)
    can anchor a pattern of *pattern_type*; the selection gate of the pattern panel asks this."""
    decl = registry.get(pattern_type)
    return decl is not None and decl.fits(element)


def extra_properties():
    """The further document properties (``registry.Property``) the declared types keep in a
    NodePattern, each once (a result pattern's estimate file)."""
    seen = {}
    for t in registry.types():
        if t.is_object:
            for q in t.extra_properties:
                seen.setdefault(q.name, q)
    return list(seen.values())


def object_parameters():
    """(property, Parameter) of every NodePattern property the declared types use, each
    once, in declaration order."""
    seen = {}
    for t in registry.types():
        if t.is_object:
            for p in t.parameters:
                if p.prop and p.prop not in seen:
                    seen[p.prop] = p
    return list(seen.items())


class NodePatternProxy(ProxyBase):
    """Proxy of the NodePattern object (see module docstring)."""

    Type = PROXY_TYPE
    view_provider = "attach_pattern"

    def __init__(self, obj):
        obj.Proxy = self
        self.add_properties(obj)

    def add_properties(self, obj):
        _add(obj, "App::PropertyEnumeration", "PatternType", "Pattern", "Kind of node pattern")
        types = registry.names(objects=True)
        known = list(obj.getEnumerationsOfProperty("PatternType") or [])
        if known != types:             # new, or saved when fewer types were declared
            current = obj.PatternType if known else None
            obj.PatternType = types
            if current in types:
                obj.PatternType = current
        _add(obj, "App::PropertyLinkSub", "Reference", "Pattern",
             "Vertex, edge or face the pattern is anchored on (Region: a solid)")
        for prop, p in object_parameters():
            _add(obj, p.property_type, prop, "Pattern", p.help,
                 None if p.kind == "choice" else p.prop_default)
            if p.kind == "choice" and not obj.getEnumerationsOfProperty(prop):
                setattr(obj, prop, list(p.choices))
        for q in extra_properties():
            _add(obj, q.type, q.name, "Pattern", q.help, q.default)
            if q.mode:
                obj.setEditorMode(q.name, q.mode)

    def execute(self, obj):
        return None

    def to_pattern(self, obj):
        return to_pattern(obj)


def reference_element(obj):
    """(Part object, sub-element name, shape element) of the pattern's reference."""
    ref = obj.Reference
    if ref is None or ref[0] is None:
        raise InputError("pattern %s has no geometry: open it and pick %s in the 3-D view"
                         % (obj.Label, what_to_pick(obj.PatternType)))
    part, subs = ref[0], list(ref[1] or [])
    sub = subs[0] if subs else ""
    if not hasattr(part, "Shape"):
        raise GeometryError("pattern %s refers to %s, which has no shape" % (obj.Label, part.Label))
    if not sub:
        return part, "", part.Shape
    try:
        element = part.Shape.getElement(sub)
    except Exception:
        raise GeometryError("pattern %s refers to %s.%s, which no longer exists (the Part "
                            "changed): pick the geometry again" % (obj.Label, part.Label, sub)
                            ) from None
    return part, sub, element


def what_to_pick(pattern_type):
    decl = registry.get(pattern_type)
    return decl.pick if decl is not None and decl.pick else "a vertex, edge or face"


def to_pattern(obj):
    """The public pattern (``freecad_fuzzymesh.patterns``) that *obj* describes, its keywords
    read from the properties its type declares (``registry``)."""
    t = obj.PatternType
    decl = registry.get(t)
    if decl is None:
        raise InputError("pattern %s has the unknown type %r: choose one of %s"
                         % (obj.Label, t, ", ".join(registry.names(objects=True))))
    if not decl.anchored:
        return decl.load(obj, _values(obj, decl))
    part, sub, element = reference_element(obj)
    if not decl.fits(element):
        raise GeometryError("pattern %s: a %s cannot be anchored on %s: pick %s"
                            % (obj.Label, t, sub or part.Label, what_to_pick(t)))
    anchor = (part, sub) if sub else element
    p = decl.make(anchor, _values(obj, decl, sub.rstrip("0123456789").lower()))
    if sub:
        p.ref = sub
    p.ref_object = part.Name
    return p


def _values(obj, decl, placed=None):
    """The keyword values of the parameters *decl* keeps in properties of *obj* (a
    parameter that applies only on some placements is None elsewhere)."""
    values = {}
    for p in decl.parameters:
        if p.prop is None:
            continue
        v = p.from_property(getattr(obj, p.prop))
        if p.on is not None and placed not in p.on:
            v = None
        values[p.name] = v
    return values


def write_pattern(obj, pattern):
    """Write *pattern* into the NodePattern object *obj* of its type, when that type is made
    from a source rather than placed on picked geometry (a result pattern given a new
    estimate): its parameters' properties, then what the type saves itself."""
    decl = registry.get(obj.PatternType)
    if decl is None or decl.anchored or not isinstance(pattern, decl.cls):
        raise InputError("pattern %s: a %s cannot be written into a %s object"
                         % (obj.Label, type(pattern).__name__, obj.PatternType))
    for p in decl.parameters:
        if p.prop is not None:
            setattr(obj, p.prop, p.to_property(getattr(pattern, p.name)))
    if decl.save is not None:
        decl.save(obj, pattern)


def make_pattern(doc, mesh_obj, pattern_type, reference=None, spacing=1.0, extent=10.0,
                 core=0.0, outer_spacing=0.0, grading="geometric", layout=True, depth=0.0,
                 spokes=8, name=None, source=None, **values):
    """Make a NodePattern object of *pattern_type* as a child of *mesh_obj* (may be None).

    *reference* is ``(part_object, "Edge3")``, ``(part_object, "")`` for a Region, or None to
    pick it later in the pattern panel.  *values*: other parameters of the type, by their
    keyword (``registry``), written to the properties it declares for them.  A type not
    placed on picked geometry takes *source* instead, what it is made from (a
    ResultRefinement: the ``fm.ResultRefinement`` itself, an error estimate or a solved
    analysis; by default the analysis *mesh_obj* is in)."""
    types = registry.names(objects=True)
    if pattern_type not in types:
        raise InputError("unknown pattern type %r: choose one of %s"
                         % (pattern_type, ", ".join(types)))
    decl = registry.get(pattern_type)
    props = {}
    for key, value in values.items():
        par = decl.parameter(key)
        if par is None or par.prop is None:
            raise InputError("a %s has no parameter %r; it takes %s" % (
                pattern_type, key, ", ".join(q.name for q in decl.parameters if q.prop)))
        props[par.prop] = par.to_property(value)
    pattern = None
    if not decl.anchored:
        pattern = _from_source(decl, mesh_obj, source, values)
    elif source is not None:
        raise InputError("a %s is placed on picked geometry (reference=...), not made from a "
                         "source" % pattern_type)
    obj = doc.addObject(TYPE, name or pattern_type)
    NodePatternProxy(obj)
    obj.PatternType = pattern_type
    if reference is not None:
        part, sub = reference
        obj.Reference = (part, [sub] if sub else [])
    obj.Spacing = float(spacing)
    obj.Extent = float(extent)
    obj.CoreSize = float(core)
    obj.OuterSpacing = float(outer_spacing or 0.0)
    obj.Grading = grading
    obj.Layout = bool(layout)
    obj.Depth = float(depth or 0.0)
    obj.Spokes = int(spokes)
    for prop, value in props.items():
        setattr(obj, prop, value)
    if pattern is not None:
        write_pattern(obj, pattern)
    if mesh_obj is not None:
        add_to_mesh(mesh_obj, obj)
    if FreeCAD.GuiUp:
        from ..gui import viewproviders
        viewproviders.attach_pattern(obj.ViewObject)
    return obj


def _from_source(decl, mesh_obj, source, values):
    """The pattern of a type made from a source: *source* itself when it is one, else the
    type made from it with *values* (no source: the type's default for *mesh_obj*)."""
    if isinstance(source, decl.cls):
        if values:
            raise InputError("give the parameters of a %s to the pattern itself, not beside "
                             "it" % decl.name)
        return source
    if source is None and decl.default_source is not None:
        source = decl.default_source(mesh_obj)
    if source is None:
        raise InputError("a %s is made from %s: pass source=..." % (decl.name, decl.source))
    return decl.make(source, values)


def apply_suggestions(doc, mesh_obj, part_obj, suggestions):
    """Make NodePattern children of *mesh_obj* for the accepted *suggestions*
    (``cad.suggest.suggest``); return them."""
    made = []
    for s in suggestions:
        made.append(make_pattern(doc, mesh_obj, s.type, (part_obj, s.ref), spacing=s.spacing,
                                 extent=s.extent, depth=s.depth))
    return made


def describe(obj):
    """One line for the pattern list of the mesh panel (as the type describes it, else its
    reference, spacing and extent)."""
    decl = registry.get(obj.PatternType)
    if decl is not None and decl.describe is not None:
        return decl.describe(obj)
    ref = obj.Reference
    where = "-"
    if ref is not None and ref[0] is not None:
        subs = list(ref[1] or [])
        where = ref[0].Label + ("." + subs[0] if subs else "")
    return "%s  %s  h=%g mm, extent %g mm" % (obj.Label, where,
                                             float(obj.Spacing.getValueAs("mm")),
                                             float(obj.Extent.getValueAs("mm")))


def add_to_mesh(mesh_obj, pattern_obj):
    group = list(getattr(mesh_obj, "Group", []) or [])
    if pattern_obj not in group:
        mesh_obj.Group = group + [pattern_obj]


def is_pattern(obj):
    return getattr(getattr(obj, "Proxy", None), "Type", None) == PROXY_TYPE
