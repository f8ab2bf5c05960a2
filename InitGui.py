# SPDX-License-Identifier: LGPL-2.1-or-later
# FuzzyMesh: FreeCAD start-up (GUI side). Registers the workbench and, where FreeCAD has
# workbench manipulators, FuzzyMesh's mesh commands in the FEM workbench; nothing else.
import FreeCADGui


class FuzzyMeshWorkbench(FreeCADGui.Workbench):
    """Finite-element meshes by fuzzy node patterns."""

    def __init__(self):
        import os
        import freecad_fuzzymesh
        root = os.path.dirname(os.path.dirname(os.path.abspath(freecad_fuzzymesh.__file__)))
        self.__class__.Icon = os.path.join(root, "resources", "icons", "FuzzyMesh_Workbench.svg")
        self.__class__.MenuText = "FuzzyMesh"
        self.__class__.ToolTip = "Finite-element meshes by fuzzy node patterns, for the FEM workbench"

    def Initialize(self):
        from freecad_fuzzymesh.gui import commands
        self.appendToolbar("FuzzyMesh", commands.TOOLBAR)
        self.appendMenu("&FuzzyMesh", commands.MENU)

    def GetClassName(self):
        return "Gui::PythonWorkbench"


FreeCADGui.addWorkbench(FuzzyMeshWorkbench())


def _fem_workbench_entries():
    from freecad_fuzzymesh.gui import femworkbench
    femworkbench.install()


_fem_workbench_entries()
