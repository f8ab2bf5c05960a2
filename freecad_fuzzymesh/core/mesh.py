# SPDX-License-Identifier: LGPL-2.1-or-later
"""The mesh a FuzzyMesh run returns: numpy arrays in FreeCAD's (SMESH) conventions.

Element types and node order (0-based here; FemMesh ids are these + 1):

  tetra4   n0 n1 n2 n3, oriented as SMESH stores it: (n1-n0) x (n2-n0) . (n3-n0) < 0
  tetra10  tetra4 + mid-side nodes of edges 01 12 02 03 13 23
  tria3    n0 n1 n2 (counter-clockwise about the outward normal)
  tria6    tria3 + mid-side nodes of 01 12 20
  quad4    n0 n1 n2 n3
  quad8    quad4 + mid-side nodes of 01 12 23 30

A quad-dominant shell is a mixed mesh: quad4 ``elements`` and, beside them, the tria3
``triangles`` left over by the pairing.  Element indices (in ``element_groups`` and
everywhere else) run over the quads first, then the triangles: index M + k is triangle k,
as the FemMesh numbers them (id = index + 1).
"""
import numpy as np

from ..errors import InputError

from .topology import (LINEAR, NODES_PER_ELEMENT, QUAD_EDGES, TET_EDGES,  # noqa: F401
                       TET_FACES, TRIA_EDGES)


class Mesh:
    """Nodes, elements and groups of one mesh.

    nodes          (N, 3) float64
    elements       (M, k) int32, 0-based, FreeCAD node order
    element_type   one of NODES_PER_ELEMENT
    boundary       (F, 3 or 6) int32 boundary faces of a solid mesh (tria3 / tria6), outward
    boundary_face_ids  (F,) int32: the CAD face (0-based index in shape.Faces) of each boundary face
    element_groups dict name -> int32 element indices (e.g. "Solid1")
    node_groups    dict name -> int32 node indices (e.g. "Face3")
    stats          dict of timings and counts filled by the pipeline
    triangles      (K, 3) int32 tria3 elements beside quad4 ``elements`` (a mixed,
                   quad-dominant shell); (0, 3) otherwise
    """

    def __init__(self, nodes, elements, element_type, boundary=None, boundary_face_ids=None,
                 element_groups=None, node_groups=None, stats=None, triangles=None):
        if element_type not in NODES_PER_ELEMENT:
            raise InputError("unknown element type %r" % element_type)
        self.nodes = np.ascontiguousarray(nodes, dtype=np.float64).reshape(-1, 3)
        self.elements = np.ascontiguousarray(elements, dtype=np.int32).reshape(
            -1, NODES_PER_ELEMENT[element_type])
        self.element_type = element_type
        self.boundary = None if boundary is None else np.ascontiguousarray(boundary, dtype=np.int32)
        self.boundary_face_ids = (None if boundary_face_ids is None
                                  else np.ascontiguousarray(boundary_face_ids, dtype=np.int32))
        self.element_groups = dict(element_groups or {})
        self.node_groups = dict(node_groups or {})
        self.stats = dict(stats or {})
        tri = np.zeros((0, 3), np.int32) if triangles is None else triangles
        self.triangles = np.ascontiguousarray(tri, dtype=np.int32).reshape(-1, 3)
        if len(self.triangles) and element_type != "quad4":
            raise InputError("triangles beside the elements make a mixed quad4/tria3 shell; "
                             "a %s mesh cannot hold them" % element_type)

    def __repr__(self):
        return "<Mesh %d nodes, %s>" % (len(self.nodes), self.describe_elements())

    @property
    def is_mixed(self):
        return len(self.triangles) > 0

    @property
    def element_count(self):
        """All elements: the ``elements`` and, in a mixed mesh, the ``triangles``."""
        return len(self.elements) + len(self.triangles)

    def blocks(self):
        """[(element type, (M, k) array), ...] in element index (FemMesh id) order."""
        out = [(self.element_type, self.elements)]
        if self.is_mixed:
            out.append(("tria3", self.triangles))
        return out

    def corner_blocks(self):
        """The corner-node connectivity of each block (see :meth:`corner_elements`)."""
        return [self.corner_elements()] + ([self.triangles] if self.is_mixed else [])

    def element_nodes(self, ids):
        """Sorted unique nodes (mid-side nodes included) of the elements with indices *ids*."""
        ids = np.asarray(ids, dtype=np.int64).ravel()
        m = len(self.elements)
        parts = [self.elements[ids[ids < m]].ravel(),
                 self.triangles[ids[ids >= m] - m].ravel()]
        return np.unique(np.concatenate(parts)).astype(np.int32)

    def describe_elements(self):
        """"1234 tetra10", or "1234 elements (1200 quad4, 34 tria3)" for a mixed mesh."""
        if not self.is_mixed:
            return "%d %s" % (len(self.elements), self.element_type)
        return "%d elements (%d %s, %d tria3)" % (self.element_count, len(self.elements),
                                                 self.element_type, len(self.triangles))

    @property
    def is_solid(self):
        return self.element_type.startswith("tetra")

    @property
    def order(self):
        return 2 if self.element_type in LINEAR else 1

    def corner_elements(self):
        """Elements with their corner nodes only (tetra4 / tria3 / quad4 connectivity)."""
        k = NODES_PER_ELEMENT[LINEAR.get(self.element_type, self.element_type)]
        return self.elements[:, :k]

    def volume(self):
        """Total volume of a solid mesh (straight-sided), with compensated summation."""
        if not self.is_solid:
            raise InputError("volume() is for solid meshes; use area() for shells")
        from .quality import tet_volumes
        import math
        return math.fsum(tet_volumes(self.nodes, self.corner_elements()))

    def area(self):
        """Total area of a shell mesh (straight-sided, triangles of a mixed mesh included)."""
        from .quality import surface_areas
        import math
        return math.fsum(np.concatenate([surface_areas(self.nodes, b)
                                         for b in self.corner_blocks()]))

    def quality(self):
        """Quality figures as Gmsh and Netgen users know them (see core.quality)."""
        from . import quality
        return quality.summary(self)

    def node_face_ids(self):
        """For each node, the CAD face it lies on (-1 for interior or unknown)."""
        out = np.full(len(self.nodes), -1, dtype=np.int32)
        for name, idx in self.node_groups.items():
            if name.startswith("Face"):
                out[idx] = int(name[4:]) - 1
        return out
