# SPDX-License-Identifier: LGPL-2.1-or-later
"""FuzzyMesh GUI: commands, task panels, view providers (imported only when FreeCAD.GuiUp)."""
