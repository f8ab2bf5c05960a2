# SPDX-License-Identifier: LGPL-2.1-or-later
"""Mesh groups for the analysis members' references, as FreeCAD's Gmsh mesh object makes them.

FreeCAD 0.20's CalculiX writer finds the element faces of a pressure on a *shell* mesh only
through a mesh group whose name starts with ``<constraint name>_`` and whose type is
"Face" (``femmesh.meshtools.get_pressure_obj_faces``); for node-based constraints it also
prefers a "Node" group named that way (``get_femnodes_by_femobj_with_references``) to its
geometric node search.  FreeCAD's Gmsh object makes such groups at mesh time for every
analysis member with references (``meshtools.get_analysis_group_elements``).  This module
does the same from the groups a FuzzyMesh shell mesh already carries ("Face<i>" elements
and nodes, "Edge<i>" nodes), so no geometric search is needed at all:

  ``<key>_Faces``  type Face: the shell elements on the referenced faces
  ``<key>_Nodes``  type Node: the nodes on the referenced faces, edges or vertices

``key`` is the member's Name (its Label when it has ``UseLabel`` set), as in FreeCAD.
Mesh element ids are those of ``fem.femmesh.to_femmesh`` (shell element i is id i + 1).
"""
import numpy as np

from ..errors import InputError


def _find_index(shapes, ref):
    """Index of *ref* in *shapes*: same topology first, else the same geometry (FreeCAD's test)."""
    for i, s in enumerate(shapes):
        if s.isSame(ref):
            return i
    from femtools import geomtools
    for i, s in enumerate(shapes):
        if geomtools.is_same_geometry(s, ref):
            return i
    return None


def member_key(obj):
    return obj.Label if getattr(obj, "UseLabel", False) else obj.Name


def reference_groups(mesh, shape, references, key):
    """(element ids 0-based, node ids 0-based) of the mesh on the referenced sub-shapes.

    references: an FEM object's References, [(document object, ("Face1", "Edge2", ...)), ...];
    shape: the shape that was meshed (its Faces / Edges / Vertexes numbering is the mesh's).
    """
    elems, nodes = [], []
    for parent, subs in references:
        if isinstance(subs, str):
            subs = (subs,)
        for sub in subs:
            ref = parent.Shape.getElement(sub)
            st = ref.ShapeType
            if st == "Face":
                i = _find_index(shape.Faces, ref)
                if i is None:
                    raise InputError("%s: %s of %s is not a face of the meshed shape: reference "
                                     "faces of the meshed part" % (key, sub, parent.Label))
                elems.append(mesh.element_groups.get("Face%d" % (i + 1), np.zeros(0, np.int32)))
                nodes.append(mesh.node_groups.get("Face%d" % (i + 1), np.zeros(0, np.int32)))
            elif st == "Edge":
                i = _find_index(shape.Edges, ref)
                if i is None:
                    raise InputError("%s: %s of %s is not an edge of the meshed shape"
                                     % (key, sub, parent.Label))
                nodes.append(mesh.node_groups.get("Edge%d" % (i + 1), np.zeros(0, np.int32)))
            elif st == "Vertex":
                p = np.array([ref.Point.x, ref.Point.y, ref.Point.z])
                d = np.linalg.norm(mesh.nodes - p, axis=1)
                nodes.append(np.array([int(np.argmin(d))], np.int32))
            else:
                raise InputError("%s: %s references a %s; shell meshes take faces, edges and "
                                 "vertices" % (key, sub, st.lower()))
    e = np.unique(np.concatenate(elems)) if elems else np.zeros(0, np.int32)
    n = np.unique(np.concatenate(nodes)) if nodes else np.zeros(0, np.int32)
    return e.astype(np.int32), n.astype(np.int32)


def analysis_groups(analysis, mesh, shape):
    """dict group name -> (type, 1-based ids) for the members of *analysis* with references."""
    out = {}
    for m in analysis.Group:
        refs = getattr(m, "References", None)
        if not refs:
            continue
        key = member_key(m)
        e, n = reference_groups(mesh, shape, refs, key)
        if len(e):
            out[key + "_Faces"] = ("Face", (e + 1).tolist())
        if len(n):
            out[key + "_Nodes"] = ("Node", (n + 1).tolist())
    return out


def add_groups(femmesh, groups, replace=True):
    """Add the groups (name -> (type, ids)) to a Fem.FemMesh; existing ones of the same name
    are replaced.  Returns the femmesh."""
    if replace and femmesh.GroupCount:
        for g in list(femmesh.Groups):
            if femmesh.getGroupName(g) in groups:
                femmesh.removeGroup(g)
    for name in sorted(groups):
        typ, ids = groups[name]
        gid = femmesh.addGroup(name, typ)
        femmesh.addGroupElements(gid, [int(i) for i in ids])
    return femmesh


def add_analysis_groups(femmesh, analysis, mesh, shape):
    """Make the analysis members' groups (see module docstring) and add them to *femmesh*.

    femmesh: the Fem.FemMesh made from *mesh* (``mesh.to_femmesh()``); shape: the shape that
    was meshed.  Call it at mesh time when the mesh object sits in an analysis.
    """
    if mesh.is_solid:
        return femmesh      # solid meshes: the writer finds faces and nodes itself
    return add_groups(femmesh, analysis_groups(analysis, mesh, shape))


def analysis_of(obj):
    """The FEM analysis that holds document object *obj*, or None."""
    for p in getattr(obj, "InList", []):
        if p.isDerivedFrom("Fem::FemAnalysis"):
            return p
    return None
