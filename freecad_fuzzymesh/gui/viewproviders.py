# SPDX-License-Identifier: LGPL-2.1-or-later
"""View providers of the FuzzyMesh document objects.

The mesh object shows its NodePattern children in the tree and opens the mesh task panel on
double-click; a NodePattern opens the pattern task panel.
"""
from .icons import icon, pattern_icon


class _Base:
    def __init__(self, vobj):
        vobj.Proxy = self

    def attach(self, vobj):
        self.Object = vobj.Object
        self.ViewObject = vobj

    def __getstate__(self):
        return None

    def __setstate__(self, state):
        return None

    def dumps(self):
        return None

    def loads(self, state):
        return None

    def doubleClicked(self, vobj):
        import FreeCADGui
        if FreeCADGui.Control.activeDialog():
            FreeCADGui.Control.closeDialog()
        vobj.Document.setEdit(vobj.Object.Name)
        return True

    def setupContextMenu(self, vobj, menu):
        import FreeCAD
        action = menu.addAction(FreeCAD.Qt.translate("FuzzyMesh", "Edit in task panel"))
        action.triggered.connect(lambda: self.doubleClicked(vobj))

    def unsetEdit(self, vobj, mode=0):
        import FreeCADGui
        FreeCADGui.Control.closeDialog()
        return True


class ViewProviderMesh(_Base):
    """View provider of the FuzzyMesh mesh object (the FEM mesh display is FreeCAD's own)."""

    def getIcon(self):
        return icon("FuzzyMesh_MeshObject")

    def claimChildren(self):
        return list(getattr(self.Object, "Group", []) or [])

    def onDelete(self, vobj, subelements):
        """Deleting the mesh deletes its NodePattern children (in the same undo step)."""
        from ..app.patternobject import is_pattern
        obj = vobj.Object
        children = [o for o in (getattr(obj, "Group", []) or []) if is_pattern(o)]
        obj.Group = []
        for child in children:
            if child.Document is not None and child.InList == []:
                child.Document.removeObject(child.Name)
        return True

    def setEdit(self, vobj, mode=0):
        if mode != 0:
            return None
        import FreeCADGui
        from .taskpanel_mesh import MeshTaskPanel
        FreeCADGui.Control.showDialog(MeshTaskPanel(vobj.Object))
        return True


class ViewProviderPattern(_Base):
    """View provider of a NodePattern: an icon per pattern type, the pattern panel on edit."""

    def getIcon(self):
        t = getattr(getattr(self, "Object", None), "PatternType", "Hole")
        return pattern_icon(t)

    def onChanged(self, vobj, prop):
        return None

    def updateData(self, obj, prop):
        if prop == "PatternType":
            try:
                self.ViewObject.signalChangeIcon()
            except Exception:  # an older FreeCAD without the signal: the icon updates later
                pass

    def setEdit(self, vobj, mode=0):
        if mode != 0:
            return None
        import FreeCADGui
        from .taskpanel_pattern import PatternTaskPanel
        FreeCADGui.Control.showDialog(PatternTaskPanel(vobj.Object))
        return True


def attach_mesh(vobj):
    if vobj is not None:
        ViewProviderMesh(vobj)


def attach_pattern(vobj):
    if vobj is not None:
        ViewProviderPattern(vobj)


def ensure_attached(obj, attach):
    """Give *obj* its view provider when it has none (a document made without the GUI)."""
    vobj = getattr(obj, "ViewObject", None)
    if vobj is not None and getattr(vobj, "Proxy", None) is None:
        attach(vobj)
