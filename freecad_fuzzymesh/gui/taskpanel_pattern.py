# SPDX-License-Identifier: LGPL-2.1-or-later
"""Task panel of a NodePattern: pick its anchor in the 3-D view, set its numbers, see its zone.

``PatternEditor`` is the form and its logic; the pattern task panel shows it alone, the mesh
task panel embeds it for adding and editing patterns.  Every change is written to the object
at once (so the zone preview is live); the panel holds one transaction, committed on OK and
aborted on Cancel, so a whole edit is one undo step.
"""
import os

from PySide import QtCore, QtGui

import FreeCAD
import FreeCADGui

from .. import registry
from ..app import patternobject as po
from ..errors import FuzzyMeshError
from .icons import ROOT
from .panelbase import TransactionPanel
from .selection import Picker

translate = FreeCAD.Qt.translate

UI = os.path.join(ROOT, "resources", "ui", "PatternPanel.ui")

LENGTHS = {"qs_spacing": "Spacing", "qs_extent": "Extent", "qs_core": "CoreSize",
           "qs_outer": "OuterSpacing", "qs_depth": "Depth"}
# the form's fields and the NodePattern properties they edit
FIELDS = dict(LENGTHS, cb_grading="Grading", ck_layout="Layout", sb_spokes="Spokes")


def parent_mesh(pattern_obj):
    from ..app.meshobject import is_fuzzymesh
    for o in pattern_obj.InList:
        if is_fuzzymesh(o) and pattern_obj in (getattr(o, "Group", []) or []):
            return o
    return None


def _connect_quantity(widget, slot):
    # Gui::QuantitySpinBox is wrapped as a plain QAbstractSpinBox: connect by signature
    QtCore.QObject.connect(widget, QtCore.SIGNAL("valueChanged(double)"), slot)


class PatternEditor:
    """The pattern form bound to one NodePattern object at a time (``edit(obj)``)."""

    def __init__(self, on_change=None):
        self.form = FreeCADGui.PySideUic.loadUi(UI)
        self.form.setWindowIcon(QtGui.QIcon(os.path.join(ROOT, "resources", "icons",
                                                         "FuzzyMesh_AddPattern.svg")))
        self.obj = None
        self.on_change = on_change
        self._loading = False
        self.zone = None
        self.picker = Picker(lambda: self.obj.PatternType if self.obj else "Hole", self.picked)
        f = self.form
        f.cb_type.addItems(po.PATTERN_TYPES)
        f.cb_grading.addItems(po.GRADINGS)
        f.cb_type.currentIndexChanged.connect(self.type_changed)
        f.cb_grading.currentIndexChanged.connect(self.value_changed)
        f.ck_layout.toggled.connect(self.value_changed)
        f.sb_spokes.valueChanged.connect(self.value_changed)
        for name in LENGTHS:
            _connect_quantity(getattr(f, name), self.value_changed)
        f.pb_pick.toggled.connect(self.pick_toggled)
        f.ck_zone.toggled.connect(self.update_zone)
        self._timer = QtCore.QTimer()
        self._timer.setSingleShot(True)
        self._timer.setInterval(150)
        self._timer.timeout.connect(self.update_zone)

    # ---------------------------------------------------------------- binding
    def edit(self, obj):
        self.obj = obj
        self._loading = True
        f = self.form
        try:
            f.cb_type.setCurrentIndex(po.PATTERN_TYPES.index(obj.PatternType))
            f.cb_grading.setCurrentIndex(po.GRADINGS.index(obj.Grading))
            for name, prop in LENGTHS.items():
                getattr(f, name).setProperty("rawValue", float(getattr(obj, prop).getValueAs("mm")))
            f.sb_spokes.setValue(int(obj.Spokes))
            f.ck_layout.setChecked(bool(obj.Layout))
        finally:
            self._loading = False
        self.update_widgets()
        has_ref = obj.Reference is not None and obj.Reference[0] is not None
        decl = registry.get(obj.PatternType)
        f.pb_pick.setChecked(not has_ref and decl is not None and decl.anchored)
        self.update_zone()

    def release(self):
        """Stop picking and take the zone out of the view."""
        self.form.pb_pick.setChecked(False)
        self.picker.stop()
        if self.zone is not None:
            self.zone.remove()
            self.zone = None
        self.obj = None

    def update_widgets(self):
        f, obj = self.form, self.obj
        t = obj.PatternType
        ref = obj.Reference
        if ref is not None and ref[0] is not None:
            sub = (list(ref[1] or []) or [""])[0]
            f.l_reference.setText("%s%s" % (ref[0].Label, "." + sub if sub else ""))
        else:
            f.l_reference.setText(translate("FuzzyMesh", "(none yet)"))
        decl = registry.get(t)
        if decl is not None and not decl.anchored:
            f.l_hint.setText(translate("FuzzyMesh", "Nothing to pick: a {} is made from {}.")
                             .format(t, decl.source))
        else:
            f.l_hint.setText(translate("FuzzyMesh", "Pick {} in the 3-D view.").format(
                po.what_to_pick(t)))
        # a field is live when the type declares its property (``registry``); the pick
        # button when the type is placed on picked geometry
        props = set(decl.properties) if decl is not None else set()
        for name, prop in FIELDS.items():
            getattr(f, name).setEnabled(prop in props)
        f.pb_pick.setEnabled(decl is not None and decl.anchored)

    # ---------------------------------------------------------------- slots
    def type_changed(self, index):
        if self._loading or self.obj is None or index < 0:
            return
        t = po.PATTERN_TYPES[index]
        if t == self.obj.PatternType:
            return
        decl = registry.get(t)
        if not decl.anchored:
            # made from a source (a solved analysis), never from a pattern on geometry
            self._loading = True
            self.form.cb_type.setCurrentIndex(po.PATTERN_TYPES.index(self.obj.PatternType))
            self._loading = False
            self.form.l_status.setText(translate(
                "FuzzyMesh", "A {} is made from {}: use Add in the mesh panel.").format(
                    t, decl.source))
            return
        self.obj.PatternType = t
        ref = self.obj.Reference
        if ref is not None and ref[0] is not None:
            from .selection import picked_element
            sub = (list(ref[1] or []) or [""])[0]
            el = picked_element(ref[0], sub, t)
            if el is None or not po.fits(t, el):
                self.obj.Reference = None
                self.form.pb_pick.setChecked(True)
        self.update_widgets()
        self.changed()

    def value_changed(self, *args):
        if self._loading or self.obj is None:
            return
        f, obj = self.form, self.obj
        for name, prop in LENGTHS.items():
            v = getattr(f, name).property("rawValue")
            if v is not None:
                setattr(obj, prop, float(v))
        obj.Grading = po.GRADINGS[max(0, f.cb_grading.currentIndex())]
        obj.Layout = f.ck_layout.isChecked()
        obj.Spokes = int(f.sb_spokes.value())
        self.changed()

    def set_quantity(self, name, value):
        """Set a quantity field (mm) as a user would, writing through to the object."""
        getattr(self.form, name).setProperty("rawValue", float(value))
        self.value_changed()

    def pick_toggled(self, on):
        if on and self.obj is not None:
            self.picker.start()
        else:
            self.picker.stop()

    def picked(self, obj, sub):
        """A pick let through by the gate: make it the anchor."""
        if self.obj is None:
            return
        t = self.obj.PatternType
        self.obj.Reference = (obj, [] if t == "Region" else [sub])
        self.update_widgets()
        self.changed()

    def changed(self):
        self._timer.start()
        if self.on_change is not None:
            self.on_change(self.obj)

    # ---------------------------------------------------------------- zone
    def update_zone(self, *args):
        f = self.form
        if self.obj is None:
            return
        if not f.ck_zone.isChecked():
            if self.zone is not None:
                self.zone.clear()
            return
        mesh = parent_mesh(self.obj)
        try:
            pattern = po.to_pattern(self.obj)
        except FuzzyMeshError as exc:
            if self.zone is not None:
                self.zone.clear()
            f.l_status.setText(str(exc))
            return
        if mesh is None or mesh.Shape is None or FreeCADGui.ActiveDocument is None:
            f.l_status.setText(translate("FuzzyMesh", "{} ready").format(pattern))
            return
        from .preview import ZonePreview
        if self.zone is None:
            self.zone = ZonePreview()
        base = float(mesh.BaseSpacing.getValueAs("mm"))
        try:
            n = self.zone.show(pattern, mesh.Shape.Shape, base)
        except FuzzyMeshError as exc:
            f.l_status.setText(str(exc))
            return
        if hasattr(pattern, "summary"):
            f.l_status.setText(translate("FuzzyMesh", "{} {} ({} surface points shown)")
                               .format(self.obj.PatternType, pattern.summary(), n))
            return
        f.l_status.setText(translate(
            "FuzzyMesh", "{}: spacing {:g} mm at the anchor, {:g} mm at {:g} mm from it "
            "({} surface points shown)").format(
                self.obj.PatternType,
                pattern.spacing, pattern.outer_spacing or base, pattern.extent, n))


class PatternTaskPanel(TransactionPanel):
    """Task panel of one NodePattern object (double-click in the tree)."""

    current = None          # the open panel, for macros and tests

    def __init__(self, obj, transaction_open=False):
        PatternTaskPanel.current = self
        self.obj = obj
        self.doc = obj.Document
        self.editor = PatternEditor()
        self.form = self.editor.form
        if not transaction_open:
            self.doc.openTransaction(translate("FuzzyMesh", "Edit node pattern"))
        self.editor.edit(obj)

    def _close(self):
        self.editor.release()
        FreeCADGui.Selection.clearSelection()
        if FreeCADGui.ActiveDocument is not None:
            FreeCADGui.ActiveDocument.resetEdit()
        FreeCADGui.Control.closeDialog()
        PatternTaskPanel.current = None

    def before_commit(self):
        self.obj.purgeTouched()
