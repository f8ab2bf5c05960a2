"""Mesh -> Fem.FemMesh: the one place that builds FreeCAD FEM meshes.

Node ids are 1-based (node i of the Mesh is id i + 1).  Solid meshes get their boundary
faces as well (tria3 / tria6), numbered first, as FreeCAD's Gmsh meshes have them, so that
face-based constraints (force, pressure) find their elements; volumes follow.
"""
import numpy as np

import Fem

from ..errors import InputError


def to_femmesh(mesh):
    fm = Fem.FemMesh()
    nodes = mesh.nodes
    add_node = fm.addNode
    for i, (x, y, z) in enumerate(nodes.tolist()):
        add_node(x, y, z, i + 1)
    eid = 1
    el = (mesh.elements + 1).tolist()
    if mesh.is_solid:
        if mesh.boundary is not None:
            add_face = fm.addFace
            for f in (mesh.boundary + 1).tolist():
                add_face(f, eid)
                eid += 1
        add_vol = fm.addVolume
        for e in el:
            add_vol(e, eid)
            eid += 1
    elif mesh.element_type in ("tria3", "tria6", "quad4", "quad8"):
        add_face = fm.addFace
        for e in el:
            add_face(e, eid)
            eid += 1
    else:
        raise InputError("cannot make a FemMesh of %s elements" % mesh.element_type)
    return fm


def femmesh_arrays(femmesh):
    """(nodes (N,3), volumes (M,k) 0-based) of a Fem.FemMesh whose node ids are 1..N."""
    nodes = femmesh.Nodes          # FreeCAD builds this dict anew at each access: read it once
    ids = sorted(nodes)
    pts = np.array([tuple(nodes[i]) for i in ids])
    index = {nid: k for k, nid in enumerate(ids)}
    vols = [[index[n] for n in femmesh.getElementNodes(v)] for v in femmesh.Volumes]
    return pts, np.array(vols, dtype=np.int32)
