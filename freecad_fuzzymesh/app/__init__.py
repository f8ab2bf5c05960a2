"""FuzzyMesh document objects (no FreeCADGui import here)."""
