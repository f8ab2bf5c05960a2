# SPDX-License-Identifier: LGPL-2.1-or-later
"""Picking pattern anchors in the 3-D view: a selection gate and a selection observer.

The gate lets through only what fits the current pattern type (``patternobject.fits``): a
circular edge or cylindrical face for a Hole, a vertex for a Corner, any edge for an
EdgeRefinement...  For a Region a click on any sub-element of a box, sphere or cylinder solid
picks the whole object.  The observer hands each accepted pick to a callback.
"""
import FreeCAD
import FreeCADGui

from ..app.patternobject import fits


def picked_element(obj, sub, pattern_type):
    """The shape element a pick of (obj, sub) stands for, or None when the pick is not geometry."""
    if obj is None or not hasattr(obj, "Shape") or obj.isDerivedFrom("Fem::FemMeshObject"):
        return None
    if pattern_type == "Region" or not sub:
        return obj.Shape
    try:
        return obj.Shape.getElement(sub)
    except Exception:  # a sub-element name the shape does not have (e.g. a stale pick)
        return None


class PatternGate:
    """Selection gate: ``allow`` is asked by FreeCAD for every pre-selection and pick."""

    def __init__(self, type_getter, excluded=()):
        self.type_getter = type_getter
        self.excluded = set(excluded)
        self.notAllowedReason = ""

    def allow(self, doc, obj, sub):
        if obj is None or obj.Name in self.excluded:
            return False
        t = self.type_getter()
        element = picked_element(obj, sub, t)
        ok = element is not None and fits(t, element)
        if not ok:
            from ..app.patternobject import what_to_pick
            self.notAllowedReason = FreeCAD.Qt.translate(
                "FuzzyMesh", "A {} needs {}").format(t, what_to_pick(t))
        return ok


class PickObserver:
    """Selection observer that calls ``callback(obj, sub)`` for each pick."""

    def __init__(self, callback):
        self.callback = callback

    def addSelection(self, doc_name, obj_name, sub, pnt):
        doc = FreeCAD.getDocument(doc_name)
        obj = doc.getObject(obj_name) if doc else None
        if obj is not None:
            self.callback(obj, sub)


class Picker:
    """Gate + observer installed together; ``stop()`` removes both (safe to call twice)."""

    def __init__(self, type_getter, callback, excluded=()):
        self.gate = PatternGate(type_getter, excluded)
        self.observer = PickObserver(callback)
        self.active = False

    def start(self):
        if self.active:
            return
        FreeCADGui.Selection.clearSelection()
        FreeCADGui.Selection.addSelectionGate(self.gate)
        FreeCADGui.Selection.addObserver(self.observer)
        self.active = True

    def stop(self):
        if not self.active:
            return
        FreeCADGui.Selection.removeObserver(self.observer)
        FreeCADGui.Selection.removeSelectionGate()
        self.active = False
