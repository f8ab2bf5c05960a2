# SPDX-License-Identifier: LGPL-2.1-or-later
"""The FuzzyMesh mesh document object: a FEM mesh object that meshes its shape on recompute.

On FreeCAD 1.x it is a ``Fem::FemMeshShapeBaseObjectPython``, the type of FreeCAD's own Gmsh
and Netgen meshes, on 0.20 a ``Fem::FemMeshObjectPython`` (``compat.mesh_object_type``); both
have a ``Shape`` link, which FreeCAD's CalculiX writer reads to find the geometry of
constraints.  Documents saved on 0.20 keep their type and open on 1.x.  Settings are properties with units; patterns are kept as plain
dicts (JSON) beside the base spacing.  A failed or cancelled run keeps the last good mesh and
reports the reason in ``Status``.

The geometry's own pattern (``patterns.FeatureSize``) is three properties of group
"Geometry": ``FeatureSize`` (on/off), ``FeatureLayers`` (element layers through a thin wall)
and ``FeaturePerRadian`` (elements per radian of arc).  A document saved before they existed
gets them with their defaults when it is opened (``onDocumentRestored`` adds missing
properties), so it meshes as a new object would.
"""
import json
import time

import FreeCAD

from .. import compat
from .proxy import ProxyBase, add_property as _add
from ..errors import FuzzyMeshError, InputError

PROXY_TYPE = "FuzzyMesh::MeshObject"


class MeshObjectProxy(ProxyBase):
    """Proxy of the FuzzyMesh mesh object (see module docstring)."""

    Type = PROXY_TYPE
    view_provider = "attach_mesh"

    def __init__(self, obj):
        obj.Proxy = self
        self.add_properties(obj)

    def add_properties(self, obj):
        _add(obj, "App::PropertyLink", "Shape", "FuzzyMesh", "Part object to mesh")
        _add(obj, "App::PropertyLength", "BaseSpacing", "FuzzyMesh",
             "Node spacing of the uniform base pattern", 5.0)
        _add(obj, "App::PropertyEnumeration", "MeshKind", "FuzzyMesh",
             "Solid (tetrahedra) or Shell (triangles/quads on faces)")
        if not obj.getEnumerationsOfProperty("MeshKind"):
            obj.MeshKind = ["Solid", "Shell"]
        _add(obj, "App::PropertyEnumeration", "ElementOrder", "FuzzyMesh", "1st or 2nd order")
        if not obj.getEnumerationsOfProperty("ElementOrder"):
            obj.ElementOrder = ["2nd", "1st"]
        _add(obj, "App::PropertyBool", "Quads", "FuzzyMesh", "Shells: all-quad mesh", False)
        _add(obj, "App::PropertyInteger", "Smoothing", "FuzzyMesh", "Laplacian iterations", 5)
        _add(obj, "App::PropertyInteger", "TargetNodes", "FuzzyMesh",
             "Scale the spacing to reach this node count (0: off)", 0)
        _add(obj, "App::PropertyFloat", "Gradation", "FuzzyMesh",
             "Largest spacing ratio between neighbouring elements (0: off)", 0.0)
        _add(obj, "App::PropertyString", "PatternsData", "FuzzyMesh",
             "Local node patterns as JSON (managed by the pattern objects and the API)", "[]")
        _add(obj, "App::PropertyLinkList", "Group", "FuzzyMesh",
             "Local node patterns (NodePattern child objects)")
        _add(obj, "App::PropertyBool", "FeatureSize", "Geometry",
             "Bound the spacing by what the geometry needs: curvature, short edges, narrow "
             "faces, thin walls, narrow gaps (the FeatureSize pattern)", True)
        _add(obj, "App::PropertyInteger", "FeatureLayers", "Geometry",
             "Element layers at least through a thin wall", int(_features().LAYERS))
        _add(obj, "App::PropertyFloat", "FeaturePerRadian", "Geometry",
             "Elements at least per radian of arc on curved faces and edges",
             float(_features().PER_RADIAN))
        _add(obj, "App::PropertyString", "FeatureOptions", "Geometry",
             "The FeatureSize pattern's other settings as JSON (managed by the API)", "{}")
        obj.setEditorMode("FeatureOptions", 2)
        _add(obj, "App::PropertyString", "Status", "FuzzyMesh", "Result of the last meshing run", "")
        _add(obj, "App::PropertyInteger", "NodeCount", "FuzzyMesh", "Nodes of the last good mesh", 0)
        _add(obj, "App::PropertyInteger", "ElementCount", "FuzzyMesh", "Elements of the last good mesh", 0)
        for name in ("Status", "NodeCount", "ElementCount"):
            obj.setEditorMode(name, 1)
        obj.setEditorMode("PatternsData", 2)
        obj.setEditorMode("Group", 1)

    def execute(self, obj):
        if obj.Shape is None:
            obj.Status = "no shape linked: set the Shape property to a Part object"
            return
        try:
            mesh = run(obj)
        except FuzzyMeshError as exc:
            obj.Status = "failed, last good mesh kept: %s" % exc
            FreeCAD.Console.PrintError("FuzzyMesh %s: %s\n" % (obj.Label, exc))
            return
        apply_mesh(obj, mesh)


def _features():
    from ..cad import features
    return features


def feature_size_of(obj):
    """The ``feature_size`` argument of mesh_shape that the object's properties say."""
    from .. import patterns as pat
    if not getattr(obj, "FeatureSize", True):
        return False
    f = _features()
    layers = int(getattr(obj, "FeatureLayers", f.LAYERS))
    per_radian = float(getattr(obj, "FeaturePerRadian", f.PER_RADIAN))
    try:
        options = json.loads(getattr(obj, "FeatureOptions", "") or "{}")
        options = {k: v for k, v in options.items() if k not in ("layers", "per_radian")}
        return pat.FeatureSize(layers=layers, per_radian=per_radian, **options)
    except (ValueError, TypeError) as exc:
        raise InputError("%s: FeatureOptions is not valid FeatureSize settings: %s"
                         % (obj.Label, exc)) from None
    except InputError as exc:
        raise InputError("%s: the Geometry properties are wrong: %s" % (obj.Label, exc)) from None


def settings_of(obj):
    return dict(kind=obj.MeshKind.lower(), order=2 if obj.ElementOrder == "2nd" else 1,
                smoothing=int(obj.Smoothing), quads=bool(obj.Quads),
                target_nodes=int(obj.TargetNodes) or None,
                gradation=float(obj.Gradation) or None,
                feature_size=feature_size_of(obj))


def patterns_of(obj):
    """The patterns of the object: the uniform base pattern, then the local ones."""
    from .. import patterns as pat
    out = [pat.Uniform(spacing=float(obj.BaseSpacing.getValueAs("mm")))]
    data = json.loads(obj.PatternsData or "[]")
    if data:
        from_dict = getattr(pat, "pattern_from_dict", None)
        if from_dict is None:
            raise InputError("this FuzzyMesh version cannot read the stored local patterns")
        out += [from_dict(d) for d in data]
    for child in getattr(obj, "Group", []) or []:
        to_pattern = getattr(getattr(child, "Proxy", None), "to_pattern", None)
        if to_pattern is not None:
            out.append(to_pattern(child))
    return out


def prepare_run(obj):
    """Everything a run needs, read from the document now: (shape copy, patterns, settings).

    A GUI meshes in a worker thread with ``run_prepared``; only this part touches document
    objects, so it is called in the GUI thread before the worker starts."""
    if obj.Shape is None:
        raise InputError("no shape linked: set the Shape property to a Part object")
    return obj.Shape.Shape.copy(), patterns_of(obj), settings_of(obj)


def run_prepared(job, progress=None):
    """Mesh a job of ``prepare_run``; touches no document object."""
    from ..mesher import mesh_shape
    shape, patterns, settings = job
    return mesh_shape(shape, patterns, progress=progress, **settings)


def run(obj, progress=None):
    """Mesh the object's shape with its settings and patterns; return the Mesh."""
    return run_prepared(prepare_run(obj), progress)


def apply_mesh(obj, mesh):
    """Store *mesh* in the object (the one place the FemMesh property is written)."""
    t = time.perf_counter()
    fem = mesh.to_femmesh()
    if not mesh.is_solid and obj.Shape is not None:
        # FreeCAD 0.20's CalculiX writer finds the faces of shell constraints only through
        # mesh groups named after the constraints, as FreeCAD's Gmsh object makes them
        from ..fem import shellgroups
        analysis = shellgroups.analysis_of(obj)
        if analysis is not None:
            shellgroups.add_analysis_groups(fem, analysis, mesh, obj.Shape.Shape)
    obj.FemMesh = fem
    mesh.stats["t_femmesh"] = time.perf_counter() - t
    proxy = getattr(obj, "Proxy", None)
    if proxy is not None:
        proxy.mesh = mesh   # transient: the arrays of the last good mesh (not saved)
    obj.NodeCount = len(mesh.nodes)
    obj.ElementCount = mesh.element_count
    q = mesh.quality()
    obj.Status = "ok: %d nodes, %s, %s" % (
        len(mesh.nodes), mesh.describe_elements(),
        ", ".join("%s %.3g" % (k, v) for k, v in q.items() if k in
                  ("min_dihedral_deg", "min_sicn", "min_angle_deg", "inverted")
                  or (k == "straightened_midnodes" and v)))


def make_mesh(doc, part_obj, patterns=None, name="FuzzyMesh", spacing=None, kind="solid",
              order=2, smoothing=5, quads=False, target_nodes=None, gradation=None,
              feature_size=True):
    """Make a FuzzyMesh mesh object for *part_obj* in *doc*.

    *patterns* is a list of patterns; a ``Uniform`` among them sets the base spacing (or give
    ``spacing``), a ``FeatureSize`` the Geometry properties (as ``feature_size`` does: True
    the defaults, False off, a ``FeatureSize(...)`` its layers and per radian), the others
    are kept as the object's local patterns.
    """
    from .. import patterns as pat
    if part_obj is None or not hasattr(part_obj, "Shape"):
        raise InputError("make_mesh needs a Part document object with a Shape, got %r" % (part_obj,))
    base = spacing
    local = []
    for p in patterns or []:
        if isinstance(p, pat.Uniform) and base is None:
            base = p.spacing
        elif isinstance(p, pat.FeatureSize):
            if feature_size is True:
                feature_size = p
        else:
            local.append(p)
    if feature_size not in (True, False, None) and not isinstance(feature_size, pat.FeatureSize):
        raise InputError("feature_size must be True, False or a FeatureSize(...) pattern, got %r"
                         % (feature_size,))
    if base is None:
        raise InputError("give a base spacing: spacing=... or a Uniform(spacing=...) pattern")
    pat.Uniform(base)  # validates
    obj = doc.addObject(compat.mesh_object_type(), name)
    MeshObjectProxy(obj)
    obj.Shape = part_obj
    obj.BaseSpacing = float(base)
    obj.MeshKind = kind.capitalize()
    obj.ElementOrder = "2nd" if int(order) == 2 else "1st"
    obj.Smoothing = int(smoothing)
    obj.Quads = bool(quads)
    obj.TargetNodes = int(target_nodes or 0)
    obj.Gradation = float(gradation or 0.0)
    obj.PatternsData = json.dumps([p.to_dict() for p in local])
    obj.FeatureSize = bool(feature_size)
    if isinstance(feature_size, pat.FeatureSize):
        obj.FeatureLayers = int(round(feature_size.layers))
        obj.FeaturePerRadian = float(feature_size.per_radian)
        default = pat.FeatureSize().settings()
        obj.FeatureOptions = json.dumps({k: v for k, v in feature_size.settings().items()
                                         if k not in ("layers", "per_radian")
                                         and v != default[k]})
    if FreeCAD.GuiUp:
        from ..gui import viewproviders
        viewproviders.attach_mesh(obj.ViewObject)
    return obj


def is_fuzzymesh(obj):
    return getattr(getattr(obj, "Proxy", None), "Type", None) == PROXY_TYPE
