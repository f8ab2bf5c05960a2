# SPDX-License-Identifier: LGPL-2.1-or-later
"""Suggested patterns in the mesh task panel: a checkable list the user accepts or drops.

``cad.suggest`` finds the features; this box lists one line per proposal (type, geometry,
spacing, extent, why), highlights a proposal's geometry when its line is selected, and makes
NodePattern children for the checked lines on Accept (inside the panel's transaction, so they
undo with it).  Drop empties the list.
"""
from PySide import QtCore, QtGui

import FreeCAD
import FreeCADGui

from .icons import pattern_icon

translate = FreeCAD.Qt.translate


class SuggestBox:
    """The suggestion group box of a MeshTaskPanel."""

    def __init__(self, panel):
        self.panel = panel
        self.suggestions = []
        self.box = QtGui.QGroupBox(translate("FuzzyMesh", "Suggested patterns"))
        lay = QtGui.QVBoxLayout(self.box)
        self.list = QtGui.QListWidget()
        self.list.setMaximumHeight(120)
        lay.addWidget(self.list)
        row = QtGui.QHBoxLayout()
        self.accept_button = QtGui.QPushButton(translate("FuzzyMesh", "Accept checked"))
        self.accept_button.setToolTip(translate(
            "FuzzyMesh", "Add the checked proposals as node patterns of this mesh"))
        self.drop_button = QtGui.QPushButton(translate("FuzzyMesh", "Drop all"))
        row.addWidget(self.accept_button)
        row.addWidget(self.drop_button)
        lay.addLayout(row)
        self.info = QtGui.QLabel()
        self.info.setWordWrap(True)
        lay.addWidget(self.info)
        self.accept_button.clicked.connect(self.accept)
        self.drop_button.clicked.connect(self.drop)
        self.list.currentItemChanged.connect(self.highlight)
        self.box.setVisible(False)

    def find(self):
        """Run the detection on the mesh object's part; return the proposals."""
        from ..cad.suggest import suggest
        from ..errors import FuzzyMeshError
        obj = self.panel.obj
        self.list.clear()
        self.suggestions = []
        self.box.setVisible(True)
        if obj.Shape is None:
            self.info.setText(translate("FuzzyMesh", "No shape linked."))
            return []
        base = float(obj.BaseSpacing.getValueAs("mm"))
        try:
            found = suggest(obj.Shape.Shape, base)
        except FuzzyMeshError as exc:
            self.info.setText(str(exc))
            return []
        taken = set()
        for p in self.panel.patterns():
            ref = p.Reference
            if ref is not None and ref[0] is not None:
                taken.add((ref[0].Name, (list(ref[1] or []) or [""])[0]))
        self.suggestions = [s for s in found
                            if not any((obj.Shape.Name, r) in taken for r in s.related)]
        for s in self.suggestions:
            item = QtGui.QListWidgetItem(
                QtGui.QIcon(pattern_icon(s.type)),
                translate("FuzzyMesh", "{} on {}: h={:g} mm, extent {:g} mm ({})").format(
                    s.type, s.ref, s.spacing, s.extent, s.reason))
            item.setFlags(item.flags() | QtCore.Qt.ItemIsUserCheckable)
            item.setCheckState(QtCore.Qt.Checked if s.rank <= 2 else QtCore.Qt.Unchecked)
            self.list.addItem(item)
        skipped = len(found) - len(self.suggestions)
        self.info.setText(translate("FuzzyMesh", "{} proposals{}.").format(
            len(self.suggestions),
            translate("FuzzyMesh", " ({} already have a pattern)").format(skipped)
            if skipped else ""))
        return self.suggestions

    def checked(self):
        return [s for i, s in enumerate(self.suggestions)
                if self.list.item(i).checkState() == QtCore.Qt.Checked]

    def highlight(self, item, previous=None):
        row = self.list.row(item) if item is not None else -1
        if 0 <= row < len(self.suggestions) and self.panel.obj.Shape is not None:
            self.panel.editor.release()
            self.panel.editor.form.setVisible(False)
            FreeCADGui.Selection.clearSelection()
            FreeCADGui.Selection.addSelection(self.panel.obj.Shape, self.suggestions[row].ref)

    def accept(self):
        """Make patterns for the checked proposals; return them."""
        from ..app.patternobject import apply_suggestions
        chosen = self.checked()
        obj = self.panel.obj
        made = apply_suggestions(obj.Document, obj, obj.Shape, chosen) if chosen else []
        self.drop()
        self.panel.refresh_patterns()
        self.panel.form.l_stage.setText(translate("FuzzyMesh", "{} suggested patterns added.")
                                        .format(len(made)))
        return made

    def drop(self):
        self.suggestions = []
        self.list.clear()
        FreeCADGui.Selection.clearSelection()
        self.box.setVisible(False)

    def close(self):
        self.drop()
