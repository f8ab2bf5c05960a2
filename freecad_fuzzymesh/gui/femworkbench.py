# SPDX-License-Identifier: LGPL-2.1-or-later
"""FuzzyMesh's mesh commands in the FEM workbench, beside FreeCAD's Gmsh and Netgen meshers.

On FreeCAD versions with workbench manipulators (1.x, ``compat.add_workbench_manipulator``)
the commands of ``FEM_COMMANDS`` go into the FEM workbench's Mesh menu after
"FEM mesh from shape by Gmsh" and into its Mesh toolbar before the Gmsh button (after
Netgen's, where FreeCAD is built with Netgen), so a FEM
user meshes with FuzzyMesh without switching workbenches.  The entries are placed relative to
FEM's own commands, which no other workbench has, so no other workbench changes.  Where
FreeCAD has no manipulators (0.20) nothing is installed and the FuzzyMesh workbench is the
way in.
"""
from .. import compat

FEM_COMMANDS = ["FuzzyMesh_MeshShape", "FuzzyMesh_EditMesh"]
MENU_AFTER = "FEM_MeshGmshFromShape"
TOOLBAR_BEFORE = "FEM_MeshGmshFromShape"


def _commands_registered():
    from . import commands  # noqa: F401  (registers the FuzzyMesh commands on import)


class FemMeshManipulator:
    """The workbench manipulator (FreeCAD calls it whenever a workbench sets up its bars)."""

    def modifyMenuBar(self):
        _commands_registered()
        items, after = [], MENU_AFTER
        for name in FEM_COMMANDS:
            items.append({"insert": name, "menuItem": after, "after": ""})
            after = name
        return items

    def modifyToolBars(self):
        _commands_registered()
        return [{"insert": name, "toolItem": TOOLBAR_BEFORE} for name in FEM_COMMANDS]


MANIPULATOR = FemMeshManipulator()
_installed = []


def install():
    """Install the manipulator once; True when this FreeCAD has manipulators."""
    if _installed:
        return True
    if compat.add_workbench_manipulator(MANIPULATOR):
        _installed.append(MANIPULATOR)
        return True
    return False
