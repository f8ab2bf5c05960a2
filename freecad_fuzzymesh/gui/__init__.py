"""FuzzyMesh GUI: commands, task panels, view providers (imported only when FreeCAD.GuiUp)."""
