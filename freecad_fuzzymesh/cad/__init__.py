"""FreeCAD geometry to FuzzyMesh: domains, node sampling on vertices, edges and faces."""
