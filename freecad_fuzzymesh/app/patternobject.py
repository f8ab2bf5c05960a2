# SPDX-License-Identifier: LGPL-2.1-or-later
"""The NodePattern document object: one local node pattern, a child of a FuzzyMesh mesh object.

An ``App::FeaturePython`` whose properties describe a pattern of ``freecad_fuzzymesh.patterns``:

    PatternType   Hole | CrackTip | Corner | EdgeRefinement | FaceRefinement | Region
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

The mesh object reads its children through ``to_pattern(obj)`` (``meshobject.patterns_of``).
The geometry is re-read from the referenced object at every call, so a pattern follows its edge
when the Part changes.  No FreeCADGui import here.
"""
import FreeCAD

from .proxy import ProxyBase, add_property as _add
from ..errors import GeometryError, InputError

TYPE = "App::FeaturePython"
PROXY_TYPE = "FuzzyMesh::NodePattern"

PATTERN_TYPES = ["Hole", "CrackTip", "Corner", "EdgeRefinement", "FaceRefinement", "Region"]
GRADINGS = ["geometric", "linear", "quadratic", "smooth"]

# which sub-elements each pattern type can be anchored on ("" is the whole object)
ACCEPTS = {"Hole": ("Edge", "Face"), "CrackTip": ("Vertex", "Edge"), "Corner": ("Vertex",),
           "EdgeRefinement": ("Edge",), "FaceRefinement": ("Face",), "Region": ("",)}


def fits(pattern_type, element):
    """Whether a picked shape *element* (Part.Vertex/Edge/Face, or a whole shape for a Region)
    can anchor a pattern of *pattern_type*; the selection gate of the pattern panel asks this."""
    import Part
    if pattern_type == "Hole":
        if isinstance(element, Part.Edge):
            return isinstance(element.Curve, Part.Circle)
        if isinstance(element, Part.Face):
            return isinstance(element.Surface, Part.Cylinder)
        return False
    if pattern_type == "CrackTip":
        return isinstance(element, (Part.Vertex, Part.Edge))
    if pattern_type == "Corner":
        return isinstance(element, Part.Vertex)
    if pattern_type == "EdgeRefinement":
        return isinstance(element, Part.Edge)
    if pattern_type == "FaceRefinement":
        return isinstance(element, Part.Face)
    if pattern_type == "Region":
        if not isinstance(element, Part.Shape) or not element.Solids:
            return False
        try:
            from ..cad.anchors import zone_anchor
            zone_anchor(element)
            return True
        except InputError:
            return False
    return False


class NodePatternProxy(ProxyBase):
    """Proxy of the NodePattern object (see module docstring)."""

    Type = PROXY_TYPE
    view_provider = "attach_pattern"

    def __init__(self, obj):
        obj.Proxy = self
        self.add_properties(obj)

    def add_properties(self, obj):
        _add(obj, "App::PropertyEnumeration", "PatternType", "Pattern", "Kind of node pattern")
        if not obj.getEnumerationsOfProperty("PatternType"):
            obj.PatternType = PATTERN_TYPES
        _add(obj, "App::PropertyLinkSub", "Reference", "Pattern",
             "Vertex, edge or face the pattern is anchored on (Region: a solid)")
        _add(obj, "App::PropertyLength", "Spacing", "Pattern", "Node spacing at the anchor", 1.0)
        _add(obj, "App::PropertyLength", "Extent", "Pattern",
             "Distance from the anchor where the spacing has graded out", 10.0)
        _add(obj, "App::PropertyLength", "CoreSize", "Pattern",
             "Distance from the anchor with the fine spacing before grading starts", 0.0)
        _add(obj, "App::PropertyLength", "OuterSpacing", "Pattern",
             "Spacing reached at the extent (0: the base spacing)", 0.0)
        _add(obj, "App::PropertyEnumeration", "Grading", "Pattern", "Grading law")
        if not obj.getEnumerationsOfProperty("Grading"):
            obj.Grading = GRADINGS
        _add(obj, "App::PropertyBool", "Layout", "Pattern",
             "Explicit node layout: rings round a hole, rosette round a crack tip", True)
        _add(obj, "App::PropertyLength", "Depth", "Pattern",
             "Hole on a rim edge: extend the rim along the axis by this length, both ways "
             "(0: the whole wall of the hole)", 0.0)
        _add(obj, "App::PropertyInteger", "Spokes", "Pattern",
             "Crack tip: nodes on the first ring of the rosette", 8)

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
    return {"Hole": "the hole's circular edge or cylindrical face",
            "CrackTip": "the crack-tip vertex or crack-front edge",
            "Corner": "the corner vertex", "EdgeRefinement": "an edge",
            "FaceRefinement": "a face", "Region": "a box, sphere or cylinder solid"
            }.get(pattern_type, "a vertex, edge or face")


def to_pattern(obj):
    """The public pattern (``freecad_fuzzymesh.patterns``) that *obj* describes."""
    from .. import patterns as pat
    part, sub, element = reference_element(obj)
    t = obj.PatternType
    if not fits(t, element):
        raise GeometryError("pattern %s: a %s cannot be anchored on %s: pick %s"
                            % (obj.Label, t, sub or part.Label, what_to_pick(t)))
    anchor = (part, sub) if sub else element
    outer = float(obj.OuterSpacing.getValueAs("mm")) or None
    common = dict(spacing=float(obj.Spacing.getValueAs("mm")), grading=obj.Grading,
                  outer_spacing=outer)
    extent = float(obj.Extent.getValueAs("mm"))
    core = float(obj.CoreSize.getValueAs("mm"))
    if t == "Region":
        p = pat.Region(anchor, transition=extent, **common)
    elif t == "Hole":
        depth = float(obj.Depth.getValueAs("mm"))
        p = pat.Hole(anchor, extent=extent, core=core, rings=bool(obj.Layout),
                     depth=depth if depth > 0 and sub.startswith("Edge") else None, **common)
    elif t == "CrackTip":
        p = pat.CrackTip(anchor, extent=extent, core=core, rosette=bool(obj.Layout),
                         spokes=int(obj.Spokes), **common)
    else:
        p = pat.PATTERN_TYPES[t](anchor, extent=extent, core=core, **common)
    if sub:
        p.ref = sub
    p.ref_object = part.Name
    return p


def make_pattern(doc, mesh_obj, pattern_type, reference=None, spacing=1.0, extent=10.0,
                 core=0.0, outer_spacing=0.0, grading="geometric", layout=True, depth=0.0,
                 spokes=8, name=None):
    """Make a NodePattern object of *pattern_type* as a child of *mesh_obj* (may be None).

    *reference* is ``(part_object, "Edge3")``, ``(part_object, "")`` for a Region, or None to
    pick it later in the pattern panel."""
    if pattern_type not in PATTERN_TYPES:
        raise InputError("unknown pattern type %r: choose one of %s"
                         % (pattern_type, ", ".join(PATTERN_TYPES)))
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
    if mesh_obj is not None:
        add_to_mesh(mesh_obj, obj)
    if FreeCAD.GuiUp:
        from ..gui import viewproviders
        viewproviders.attach_pattern(obj.ViewObject)
    return obj


def apply_suggestions(doc, mesh_obj, part_obj, suggestions):
    """Make NodePattern children of *mesh_obj* for the accepted *suggestions*
    (``cad.suggest.suggest``); return them."""
    made = []
    for s in suggestions:
        made.append(make_pattern(doc, mesh_obj, s.type, (part_obj, s.ref), spacing=s.spacing,
                                 extent=s.extent, depth=s.depth))
    return made


def add_to_mesh(mesh_obj, pattern_obj):
    group = list(getattr(mesh_obj, "Group", []) or [])
    if pattern_obj not in group:
        mesh_obj.Group = group + [pattern_obj]


def is_pattern(obj):
    return getattr(getattr(obj, "Proxy", None), "Type", None) == PROXY_TYPE
