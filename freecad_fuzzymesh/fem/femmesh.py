# SPDX-License-Identifier: LGPL-2.1-or-later
"""Mesh -> Fem.FemMesh: the one place that builds FreeCAD FEM meshes.

Node ids are 1-based (node i of the Mesh is id i + 1).  Solid meshes get their boundary
faces as well (tria3 / tria6), numbered first, as FreeCAD's Gmsh meshes have them, so that
face-based constraints (force, pressure) find their elements; volumes follow.  A mixed
shell (quad-dominant) gets its quads, then its triangles (element index i is id i + 1).

``Mesh`` is the mesh the pipeline returns: ``core.mesh.Mesh`` (numbers only) with the
conversion as a method.  ``Fem`` is imported when a conversion is asked for, so that
importing the package does not import FreeCAD.
"""
from ..core import mesh as core_mesh
from ..errors import InputError


class Mesh(core_mesh.Mesh):
    __doc__ = core_mesh.Mesh.__doc__

    def to_femmesh(self):
        """A Fem.FemMesh (1-based ids) with volumes or faces, and boundary faces for solids."""
        return to_femmesh(self)


def to_femmesh(mesh):
    """*mesh* (a ``core.mesh.Mesh``) as a new Fem.FemMesh."""
    import Fem
    femmesh = Fem.FemMesh()
    nodes = mesh.nodes
    add_node = femmesh.addNode
    for i, (x, y, z) in enumerate(nodes.tolist()):
        add_node(x, y, z, i + 1)
    eid = 1
    el = (mesh.elements + 1).tolist()
    if mesh.is_solid:
        if mesh.boundary is not None:
            add_face = femmesh.addFace
            for f in (mesh.boundary + 1).tolist():
                add_face(f, eid)
                eid += 1
        add_vol = femmesh.addVolume
        for e in el:
            add_vol(e, eid)
            eid += 1
    elif mesh.element_type in ("tria3", "tria6", "quad4", "quad8"):
        add_face = femmesh.addFace
        for e in el + (mesh.triangles + 1).tolist():
            add_face(e, eid)
            eid += 1
    else:
        raise InputError("cannot make a FemMesh of %s elements" % mesh.element_type)
    return femmesh
