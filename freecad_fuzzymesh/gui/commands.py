# SPDX-License-Identifier: LGPL-2.1-or-later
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
        """Make the mesh object and mesh it in the task panel's worker thread, with a
        progress dialog and Cancel (``meshjob.BackgroundMesh``); the object and its mesh
        are one undo step, committed when the run ends."""
        from ..app.meshobject import make_mesh
        from .. import patterns
        from .meshjob import BackgroundMesh
        part = selected_part_object()
        if part is None:
            FreeCAD.Console.PrintError(translate("FuzzyMesh", "Select a Part object with a solid first.\n"))
            return
        if BackgroundMesh.current is not None:
            FreeCAD.Console.PrintError(translate("FuzzyMesh", "A mesh is being made; wait for "
                                                              "it or cancel it first.\n"))
            return
        doc = part.Document
        doc.openTransaction(translate("FuzzyMesh", "FuzzyMesh mesh"))
        try:
            obj = make_mesh(doc, part, [patterns.Uniform(default_spacing(part.Shape))],
                            name="FuzzyMesh")
            analysis = _active_analysis()
            if analysis is not None:
                analysis.addObject(obj)
        except Exception:
            doc.abortTransaction()
            raise
        FreeCADGui.Selection.clearSelection()
        FreeCADGui.Selection.addSelection(obj)
        BackgroundMesh(obj).start()


def _active_analysis():
    try:
        import FemGui
        return FemGui.getActiveAnalysis()
    except Exception:  # no FEM GUI or no active analysis: the mesh stands alone
        return None


def selected_mesh_object():
    """The FuzzyMesh mesh object that is selected, or the one of the selected pattern or part."""
    from ..app.meshobject import is_fuzzymesh
    from ..app.patternobject import is_pattern
    sel = FreeCADGui.Selection.getSelectionEx()
    for s in sel:
        if is_fuzzymesh(s.Object):
            return s.Object
        if is_pattern(s.Object):
            from .taskpanel_pattern import parent_mesh
            m = parent_mesh(s.Object)
            if m is not None:
                return m
    for s in sel:
        meshes = [o for o in s.Object.InList if is_fuzzymesh(o) and o.Shape == s.Object]
        if len(meshes) == 1:
            return meshes[0]
    return None


def guess_pattern_type(element):
    """The pattern a picked element most likely wants (a circle: Hole, a vertex: Corner...)."""
    import Part
    if isinstance(element, Part.Vertex):
        return "Corner"
    if isinstance(element, Part.Edge):
        return "Hole" if isinstance(element.Curve, Part.Circle) else "EdgeRefinement"
    if isinstance(element, Part.Face):
        return "Hole" if isinstance(element.Surface, Part.Cylinder) else "FaceRefinement"
    return "Region"


def selected_element(mesh_obj):
    """(part object, sub name, element) of a picked vertex/edge/face of *mesh_obj*'s part."""
    for s in FreeCADGui.Selection.getSelectionEx():
        if mesh_obj.Shape is not None and s.Object == mesh_obj.Shape and s.SubElementNames:
            sub = s.SubElementNames[0]
            return s.Object, sub, s.Object.Shape.getElement(sub)
    return None


def _no_mesh_message():
    FreeCAD.Console.PrintError(translate(
        "FuzzyMesh", "Select a FuzzyMesh mesh object (or a pattern of it) first.\n"))


class EditMesh:
    """Open the task panel of the selected FuzzyMesh mesh object."""

    def GetResources(self):
        return {"Pixmap": icon("FuzzyMesh_EditMesh"),
                "MenuText": QT_TRANSLATE_NOOP("FuzzyMesh_EditMesh", "Edit mesh"),
                "ToolTip": QT_TRANSLATE_NOOP(
                    "FuzzyMesh_EditMesh",
                    "Settings, node patterns and meshing (with progress and cancel) of the "
                    "selected FuzzyMesh mesh")}

    def IsActive(self):
        return FreeCAD.ActiveDocument is not None and selected_mesh_object() is not None

    def Activated(self):
        obj = selected_mesh_object()
        if obj is None:
            return _no_mesh_message()
        if FreeCADGui.Control.activeDialog():
            FreeCADGui.Control.closeDialog()
        FreeCADGui.ActiveDocument.setEdit(obj.Name)


class AddPattern:
    """Add a node pattern to the selected mesh object; a picked edge, vertex or face of its
    part becomes the anchor (its kind decides the pattern type), else pick it in the panel."""

    def GetResources(self):
        return {"Pixmap": icon("FuzzyMesh_AddPattern"),
                "MenuText": QT_TRANSLATE_NOOP("FuzzyMesh_AddPattern", "Add node pattern"),
                "ToolTip": QT_TRANSLATE_NOOP(
                    "FuzzyMesh_AddPattern",
                    "Add a local node pattern (hole, crack tip, corner, edge, face, region) to "
                    "the selected FuzzyMesh mesh; pick its geometry in the 3-D view")}

    def IsActive(self):
        return (FreeCAD.ActiveDocument is not None and selected_mesh_object() is not None
                and not FreeCADGui.Control.activeDialog())

    def Activated(self):
        from ..app.patternobject import fits, make_pattern
        obj = selected_mesh_object()
        if obj is None:
            return _no_mesh_message()
        picked = selected_element(obj)
        kind, ref = "Hole", None
        if picked is not None:
            kind = guess_pattern_type(picked[2])
            if fits(kind, picked[2]):
                ref = (picked[0], picked[1])
        base = float(obj.BaseSpacing.getValueAs("mm"))
        doc = obj.Document
        doc.openTransaction(translate("FuzzyMesh", "Add node pattern"))
        p = make_pattern(doc, obj, kind, ref, spacing=round(base / 4.0, 4),
                         extent=round(3.0 * base, 4))
        from .taskpanel_pattern import PatternTaskPanel
        FreeCADGui.Control.showDialog(PatternTaskPanel(p, transaction_open=True))


class ColorByQuality:
    """Colour the selected mesh by element quality (again: back to plain)."""

    def GetResources(self):
        return {"Pixmap": icon("FuzzyMesh_ColorByQuality"),
                "MenuText": QT_TRANSLATE_NOOP("FuzzyMesh_ColorByQuality", "Colour by quality"),
                "ToolTip": QT_TRANSLATE_NOOP(
                    "FuzzyMesh_ColorByQuality",
                    "Colour the selected mesh by element quality: red at poor elements "
                    "(small dihedral or corner angles), green at good ones; again to reset")}

    def IsActive(self):
        obj = selected_mesh_object()
        return obj is not None and obj.FemMesh.NodeCount > 0

    def Activated(self):
        from . import quality
        obj = selected_mesh_object()
        if obj is None:
            return _no_mesh_message()
        if quality.coloured_nodes(obj):
            quality.reset_colours(obj)
        else:
            quality.colour_by_quality(obj)


class QualityHistogram:
    """A histogram of the element quality of the selected mesh."""

    def GetResources(self):
        return {"Pixmap": icon("FuzzyMesh_QualityHistogram"),
                "MenuText": QT_TRANSLATE_NOOP("FuzzyMesh_QualityHistogram", "Quality histogram"),
                "ToolTip": QT_TRANSLATE_NOOP(
                    "FuzzyMesh_QualityHistogram",
                    "Histogram of the smallest dihedral (solids) or corner (shells) angle of "
                    "the elements of the selected mesh")}

    def IsActive(self):
        obj = selected_mesh_object()
        return obj is not None and obj.FemMesh.NodeCount > 0

    def Activated(self):
        from . import quality
        obj = selected_mesh_object()
        if obj is None:
            return _no_mesh_message()
        self.dialog = quality.show_histogram(obj)


class DensityPreview:
    """Show (again: hide) the combined node density of the selected mesh's patterns."""

    preview = None

    def GetResources(self):
        return {"Pixmap": icon("FuzzyMesh_DensityPreview"),
                "MenuText": QT_TRANSLATE_NOOP("FuzzyMesh_DensityPreview", "Density preview"),
                "ToolTip": QT_TRANSLATE_NOOP(
                    "FuzzyMesh_DensityPreview",
                    "Colour the part's surfaces by the node spacing all patterns of the "
                    "selected mesh give together (red fine, blue coarse), before meshing; "
                    "again to hide")}

    def IsActive(self):
        return self.preview is not None or selected_mesh_object() is not None

    def Activated(self):
        from .preview import DensityPreview as Preview
        if self.preview is not None:
            self.preview.remove()
            self.preview = None
            return
        obj = selected_mesh_object()
        if obj is None:
            return _no_mesh_message()
        self.preview = Preview()
        try:
            n, lo, hi = self.preview.show(obj)
        except Exception as exc:
            self.preview.remove()
            self.preview = None
            FreeCAD.Console.PrintError("FuzzyMesh: %s\n" % exc)
            return
        FreeCAD.Console.PrintMessage(translate(
            "FuzzyMesh", "FuzzyMesh density: spacing {:.3g} mm (red) to {:.3g} mm (blue)\n")
            .format(lo, hi))


class SuggestPatterns:
    """Open the mesh panel of the selected mesh with pattern proposals for its part."""

    def GetResources(self):
        return {"Pixmap": icon("FuzzyMesh_SuggestPatterns"),
                "MenuText": QT_TRANSLATE_NOOP("FuzzyMesh_SuggestPatterns", "Suggest patterns"),
                "ToolTip": QT_TRANSLATE_NOOP(
                    "FuzzyMesh_SuggestPatterns",
                    "Find holes, re-entrant edges and corners and fillets of the selected "
                    "mesh's part and propose node patterns to accept or drop")}

    def IsActive(self):
        return FreeCAD.ActiveDocument is not None and selected_mesh_object() is not None

    def Activated(self):
        from .taskpanel_mesh import MeshTaskPanel
        obj = selected_mesh_object()
        if obj is None:
            return _no_mesh_message()
        if MeshTaskPanel.current is None or MeshTaskPanel.current.obj != obj:
            if FreeCADGui.Control.activeDialog():
                FreeCADGui.Control.closeDialog()
            FreeCADGui.ActiveDocument.setEdit(obj.Name)
        if MeshTaskPanel.current is not None:
            MeshTaskPanel.current.suggest()


def adapt_target():
    """(analysis, FuzzyMesh mesh) from the selection: a mesh in an analysis, or an analysis
    (the selected one, else FEM's active one) with one FuzzyMesh mesh; else None."""
    from ..fem.estimate import fuzzymesh_meshes
    from ..fem.shellgroups import analysis_of
    mesh = selected_mesh_object()
    if mesh is not None:
        a = analysis_of(mesh)
        return (a, mesh) if a is not None else None
    analyses = [s.Object for s in FreeCADGui.Selection.getSelectionEx()
                if s.Object.isDerivedFrom("Fem::FemAnalysis")]
    active = _active_analysis()
    for a in analyses + ([active] if active is not None else []):
        meshes = fuzzymesh_meshes(a)
        if len(meshes) == 1:
            return a, meshes[0]
    return None


class Adapt:
    """Open the adaptive loop's task panel for the selected analysis or mesh."""

    def GetResources(self):
        return {"Pixmap": icon("FuzzyMesh_Adapt"),
                "MenuText": QT_TRANSLATE_NOOP("FuzzyMesh_Adapt", "Adapt mesh to results"),
                "ToolTip": QT_TRANSLATE_NOOP(
                    "FuzzyMesh_Adapt",
                    "Solve the analysis with CalculiX, estimate the error of its result and "
                    "re-mesh with a result pattern until the error or a quantity settles")}

    def IsActive(self):
        return (FreeCAD.ActiveDocument is not None and not FreeCADGui.Control.activeDialog()
                and adapt_target() is not None)

    def Activated(self):
        target = adapt_target()
        if target is None:
            FreeCAD.Console.PrintError(translate(
                "FuzzyMesh", "Select a FuzzyMesh mesh in an analysis, or the analysis.\n"))
            return
        from .taskpanel_adapt import AdaptTaskPanel
        FreeCADGui.Control.showDialog(AdaptTaskPanel(*target))


COMMANDS = {"FuzzyMesh_MeshShape": MeshSelectedShape(),
            "FuzzyMesh_EditMesh": EditMesh(),
            "FuzzyMesh_AddPattern": AddPattern(),
            "FuzzyMesh_SuggestPatterns": SuggestPatterns(),
            "FuzzyMesh_DensityPreview": DensityPreview(),
            "FuzzyMesh_ColorByQuality": ColorByQuality(),
            "FuzzyMesh_QualityHistogram": QualityHistogram(),
            "FuzzyMesh_Adapt": Adapt()}
TOOLBAR = ["FuzzyMesh_MeshShape", "FuzzyMesh_EditMesh", "FuzzyMesh_AddPattern",
           "FuzzyMesh_SuggestPatterns",
           "FuzzyMesh_DensityPreview", "FuzzyMesh_ColorByQuality", "FuzzyMesh_QualityHistogram",
           "FuzzyMesh_Adapt"]
MENU = list(TOOLBAR)

for _name, _cmd in COMMANDS.items():
    FreeCADGui.addCommand(_name, _cmd)
