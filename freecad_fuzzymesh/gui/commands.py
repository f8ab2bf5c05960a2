"""FuzzyMesh commands; each one that changes the document is one undo step."""
import FreeCAD
import FreeCADGui

from .icons import icon

translate = FreeCAD.Qt.translate


def QT_TRANSLATE_NOOP(context, text):
    return text


def selected_part_object():
    for sel in FreeCADGui.Selection.getSelectionEx():
        obj = sel.Object
        if hasattr(obj, "Shape") and not obj.isDerivedFrom("Fem::FemMeshObject") and obj.Shape.Solids:
            return obj
    return None


def default_spacing(shape):
    """A base spacing that gives a coarse first mesh: 1/25 of the bounding-box diagonal."""
    return round(shape.BoundBox.DiagonalLength / 25.0, 3)


class MeshSelectedShape:
    """Make a FuzzyMesh mesh object with a uniform pattern for the selected Part object."""

    def GetResources(self):
        return {"Pixmap": icon("FuzzyMesh_MeshShape"),
                "MenuText": QT_TRANSLATE_NOOP("FuzzyMesh_MeshShape", "Mesh selected shape"),
                "ToolTip": QT_TRANSLATE_NOOP(
                    "FuzzyMesh_MeshShape",
                    "Make a FuzzyMesh FEM mesh of the selected solid with a uniform node pattern")}

    def IsActive(self):
        return FreeCAD.ActiveDocument is not None and selected_part_object() is not None

    def Activated(self):
        from ..app.meshobject import make_mesh
        from .. import patterns
        part = selected_part_object()
        if part is None:
            FreeCAD.Console.PrintError(translate("FuzzyMesh", "Select a Part object with a solid first.\n"))
            return
        doc = part.Document
        doc.openTransaction(translate("FuzzyMesh", "FuzzyMesh mesh"))
        try:
            obj = make_mesh(doc, part, [patterns.Uniform(default_spacing(part.Shape))],
                            name="FuzzyMesh")
            analysis = _active_analysis()
            if analysis is not None:
                analysis.addObject(obj)
            doc.recompute()
        finally:
            doc.commitTransaction()
        FreeCADGui.Selection.clearSelection()
        FreeCADGui.Selection.addSelection(obj)


def _active_analysis():
    try:
        import FemGui
        return FemGui.getActiveAnalysis()
    except Exception:  # no FEM GUI or no active analysis: the mesh stands alone
        return None


COMMANDS = {"FuzzyMesh_MeshShape": MeshSelectedShape()}
TOOLBAR = ["FuzzyMesh_MeshShape"]
MENU = ["FuzzyMesh_MeshShape"]

for _name, _cmd in COMMANDS.items():
    FreeCADGui.addCommand(_name, _cmd)
