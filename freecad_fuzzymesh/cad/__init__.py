# SPDX-License-Identifier: LGPL-2.1-or-later
"""FreeCAD geometry to FuzzyMesh: domains, node sampling on vertices, edges and faces."""
