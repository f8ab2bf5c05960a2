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
TRIA_EDGES = np.array([[0, 1], [1, 2], [2, 0]])
QUAD_EDGES = np.array([[0, 1], [1, 2], [2, 3], [3, 0]])
