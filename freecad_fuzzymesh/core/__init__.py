# SPDX-License-Identifier: LGPL-2.1-or-later
"""Pure numerics of FuzzyMesh: numpy (and the C kernels in ``native``), never FreeCAD.

Each stage takes numpy arrays and returns numpy arrays: density (spacing field), nodes,
delaunay, conform, smooth, quality, quads, mesh.
"""
