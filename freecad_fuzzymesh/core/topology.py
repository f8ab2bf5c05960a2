# SPDX-License-Identifier: LGPL-2.1-or-later
"""The tables every stage shares: element types and their local edges and faces, and the
CAD classification of a node.

A node of the mesh lies on a CAD vertex, on the interior of a CAD edge, on the interior of
a CAD face, or inside the volume: ``VERTEX``, ``EDGE``, ``FACE``, ``VOLUME`` (int8 in the
per-node array ``on``), with the index of that vertex, edge or face beside it (``entity``,
-1 for volume nodes).

Element node order is FreeCAD's (SMESH's); see ``core.mesh`` for the orientation.
"""
import numpy as np

VERTEX, EDGE, FACE, VOLUME = 0, 1, 2, 3

NODES_PER_ELEMENT = {"tetra4": 4, "tetra10": 10, "tria3": 3, "tria6": 6, "quad4": 4, "quad8": 8}
LINEAR = {"tetra10": "tetra4", "tria6": "tria3", "quad8": "quad4"}
TET_EDGES = np.array([[0, 1], [1, 2], [0, 2], [0, 3], [1, 3], [2, 3]])
# faces of an SMESH-oriented tetra, each listed counter-clockwise seen from outside
TET_FACES = np.array([[0, 1, 2], [0, 3, 1], [1, 3, 2], [0, 2, 3]])
# the vertex off each TET_FACES face, and the TET_FACES face opposite each vertex (per-face
# and per-vertex neighbour arrays convert with them: per_vertex[:, TET_FACE_APEX] = per_face)
TET_FACE_APEX = [int(np.setdiff1d(np.arange(4), f)[0]) for f in TET_FACES]
TET_VERTEX_FACE = [TET_FACE_APEX.index(v) for v in range(4)]
TRIA_EDGES = np.array([[0, 1], [1, 2], [2, 0]])
QUAD_EDGES = np.array([[0, 1], [1, 2], [2, 3], [3, 0]])


def unique_edges(elements, edge_table):
    """The distinct undirected edges of *elements* ((M, k) node ids) whose local edges are
    *edge_table* (TET_EDGES, TRIA_EDGES, ...): ``edges`` (E, 2) int32 sorted pairs in
    lexicographic order, and ``elem_edges`` (M, len(edge_table)) int32, the index in
    ``edges`` of each element edge."""
    el = np.asarray(elements, dtype=np.int64).reshape(len(elements), -1)
    table = np.asarray(edge_table)
    e = np.sort(el[:, table].reshape(-1, 2), axis=1)
    n = int(e.max()) + 1 if len(e) else 1
    key, inv = np.unique(e[:, 0] * n + e[:, 1], return_inverse=True)
    edges = np.stack([key // n, key % n], axis=1).astype(np.int32)
    return edges, inv.reshape(len(el), len(table)).astype(np.int32)
