# SPDX-License-Identifier: LGPL-2.1-or-later
"""Task panel of the FuzzyMesh mesh object: settings, patterns, Mesh with progress and Cancel.

Meshing runs in a worker thread (``meshjob.MeshRun``): the GUI thread reads everything the run needs
from the document first (``meshobject.prepare_run``), the worker only computes (the C kernels
release the GIL), and a QTimer in the GUI thread polls its progress.  The progress callback
records the fraction and stage and returns False once Cancel was pressed, which stops the
pipeline at its next stage with CancelledError.  Only a finished run is written to the
document (``meshobject.apply_mesh``, in the GUI thread); a cancelled or failed run leaves the
last good FemMesh as it was and shows why.

The pattern list starts with the geometry's own pattern (``patterns.FeatureSize``: the
spacing bounded by curvature, short edges, narrow faces, thin walls and gaps), a row with
a check box that switches it off and on (the mesh object's FeatureSize property); its
layers and elements per radian are the two boxes under the list.

The panel holds one transaction: OK commits every change made in it (settings, patterns,
meshes) as one undo step, Cancel aborts it.
"""
import os

from PySide import QtCore, QtGui

import FreeCAD
import FreeCADGui

from .. import registry
from ..app import meshobject as mo
from ..app import patternobject as po
from ..errors import FuzzyMeshError
from .icons import ROOT, icon, pattern_icon
from .meshjob import MeshRun, apply_run
from .panelbase import BackgroundRunPanel, TransactionPanel

translate = FreeCAD.Qt.translate

UI = os.path.join(ROOT, "resources", "ui", "MeshPanel.ui")
GEOMETRY_ROW = "FuzzyMesh:FeatureSize"     # the item data of the geometry pattern's row


def result_html(mesh, quality, seconds):
    q = quality or {}
    rows = [(translate("FuzzyMesh", "Nodes"), "%d" % len(mesh.nodes)),
            (translate("FuzzyMesh", "Elements"), mesh.describe_elements())]
    for key, label, fmt in (("min_dihedral_deg", translate("FuzzyMesh", "Smallest dihedral"), "%.1f°"),
                            ("p1_dihedral_deg", translate("FuzzyMesh", "1st percentile dihedral"), "%.1f°"),
                            ("min_angle_deg", translate("FuzzyMesh", "Smallest angle"), "%.1f°"),
                            ("min_sicn", translate("FuzzyMesh", "Smallest SICN"), "%.3f"),
                            ("mean_sicn", translate("FuzzyMesh", "Mean SICN"), "%.3f"),
                            ("min_jacobian_ratio", translate("FuzzyMesh", "Smallest Jacobian ratio"), "%.3f"),
                            ("straightened_midnodes", translate("FuzzyMesh", "Mid-side nodes on the straight chord"), "%d"),
                            ("inverted", translate("FuzzyMesh", "Inverted"), "%d")):
        if key in q:
            rows.append((label, fmt % q[key]))
    rows.append((translate("FuzzyMesh", "Time"), "%.2f s" % seconds))
    return "<table>" + "".join("<tr><td>%s&nbsp;&nbsp;</td><td><b>%s</b></td></tr>" % r
                               for r in rows) + "</table>"


class MeshTaskPanel(BackgroundRunPanel, TransactionPanel):
    """Task panel of a FuzzyMesh mesh object (double-click in the tree)."""

    current = None          # the open panel, for macros and tests

    def __init__(self, obj):
        MeshTaskPanel.current = self
        self.obj = obj
        self.doc = obj.Document
        self.form = FreeCADGui.PySideUic.loadUi(UI)
        self.form.setWindowIcon(QtGui.QIcon(icon("FuzzyMesh_MeshObject")))
        self.init_run()
        self.last_mesh = None
        self.last_quality = None
        self.density = None
        self.histogram = None
        self.suggestions = None
        self.doc.openTransaction(translate("FuzzyMesh", "Edit FuzzyMesh mesh"))

        from .taskpanel_pattern import PatternEditor
        self.editor = PatternEditor(on_change=lambda o: self.refresh_patterns(keep=o))
        self.editor.form.setVisible(False)
        self.form.layout().insertWidget(2, self.editor.form)
        from .suggestbox import SuggestBox
        self.suggestions = SuggestBox(self)
        self.form.layout().insertWidget(2, self.suggestions.box)
        self.form.layout().addStretch(1)     # hidden boxes leave no gaps between the others

        f = self.form
        f.cb_kind.addItems(obj.getEnumerationsOfProperty("MeshKind"))
        f.cb_order.addItems(obj.getEnumerationsOfProperty("ElementOrder"))
        f.cb_add_type.addItems(po.PATTERN_TYPES)
        f.cb_add_type.setCurrentIndex(po.PATTERN_TYPES.index("Hole"))
        f.pb_add.clicked.connect(lambda: self.add_pattern(f.cb_add_type.currentText()))
        f.pb_edit.clicked.connect(self.edit_selected)
        f.pb_remove.clicked.connect(self.remove_selected)
        f.lw_patterns.itemDoubleClicked.connect(lambda item: self.edit_selected())
        f.lw_patterns.itemChanged.connect(self._item_changed)
        f.pb_mesh.clicked.connect(self.start_mesh)
        f.pb_quality.toggled.connect(self.toggle_quality)
        f.pb_histogram.clicked.connect(self.open_histogram)
        f.pb_density.toggled.connect(self.toggle_density)
        f.pb_suggest.clicked.connect(self.suggest)
        self.load_settings()
        self.refresh_patterns()
        f.sb_layers.valueChanged.connect(self._geometry_numbers_changed)
        f.ds_per_radian.valueChanged.connect(self._geometry_numbers_changed)
        f.l_result.setText(obj.Status or translate("FuzzyMesh", "Not meshed yet."))
        self.update_widgets()

    # ---------------------------------------------------------------- settings
    def load_settings(self):
        f, obj = self.form, self.obj
        f.l_shape.setText(obj.Shape.Label if obj.Shape is not None else translate(
            "FuzzyMesh", "(no shape linked)"))
        f.qs_base.setProperty("rawValue", float(obj.BaseSpacing.getValueAs("mm")))
        f.cb_kind.setCurrentIndex(max(0, f.cb_kind.findText(obj.MeshKind)))
        f.cb_order.setCurrentIndex(max(0, f.cb_order.findText(obj.ElementOrder)))
        f.sb_smoothing.setValue(int(obj.Smoothing))
        f.sb_target.setValue(int(obj.TargetNodes))
        f.ds_gradation.setValue(float(obj.Gradation))
        f.ck_quads.setChecked(bool(obj.Quads))
        f.sb_layers.setValue(int(obj.FeatureLayers))
        f.ds_per_radian.setValue(float(obj.FeaturePerRadian))

    def store_settings(self):
        f, obj = self.form, self.obj
        values = dict(BaseSpacing=float(f.qs_base.property("rawValue")),
                      MeshKind=f.cb_kind.currentText(), ElementOrder=f.cb_order.currentText(),
                      Smoothing=int(f.sb_smoothing.value()), TargetNodes=int(f.sb_target.value()),
                      Gradation=float(f.ds_gradation.value()), Quads=f.ck_quads.isChecked(),
                      FeatureLayers=int(f.sb_layers.value()),
                      FeaturePerRadian=float(f.ds_per_radian.value()))
        for name, value in values.items():
            old = getattr(obj, name)
            old = float(old.getValueAs("mm")) if hasattr(old, "getValueAs") else old
            if old != value:
                setattr(obj, name, value)

    def set_base_spacing(self, mm):
        """Set the base spacing field as a user would (written to the object at once)."""
        self.form.qs_base.setProperty("rawValue", float(mm))
        self.store_settings()

    def set_order(self, text):
        self.form.cb_order.setCurrentIndex(max(0, self.form.cb_order.findText(text)))
        self.store_settings()

    # ---------------------------------------------------------------- patterns
    def patterns(self):
        return [o for o in (getattr(self.obj, "Group", []) or []) if po.is_pattern(o)]

    def geometry_row_text(self):
        obj = self.obj
        return translate("FuzzyMesh", "Geometry (feature size): {} layers through walls, {:g} "
                         "per radian; short edges, narrow faces, gaps").format(
            int(obj.FeatureLayers), float(obj.FeaturePerRadian))

    def geometry_row(self):
        lw = self.form.lw_patterns
        for i in range(lw.count()):
            if lw.item(i).data(QtCore.Qt.UserRole) == GEOMETRY_ROW:
                return lw.item(i)
        return None

    def set_feature_size(self, on):
        """Switch the geometry pattern on or off (as its row's check box does)."""
        if bool(self.obj.FeatureSize) != bool(on):
            self.obj.FeatureSize = bool(on)
        self.refresh_patterns()

    def _geometry_numbers_changed(self, _value=None):
        self.store_settings()
        self.refresh_patterns()

    def _item_changed(self, item):
        if item.data(QtCore.Qt.UserRole) == GEOMETRY_ROW:
            self.set_feature_size(item.checkState() == QtCore.Qt.Checked)

    def refresh_patterns(self, keep=None):
        lw = self.form.lw_patterns
        current = keep or self.selected_pattern()
        lw.blockSignals(True)
        lw.clear()
        geo = QtGui.QListWidgetItem(QtGui.QIcon(icon("FuzzyMesh_MeshObject")),
                                    self.geometry_row_text())
        geo.setData(QtCore.Qt.UserRole, GEOMETRY_ROW)
        geo.setFlags(QtCore.Qt.ItemIsEnabled | QtCore.Qt.ItemIsSelectable
                     | QtCore.Qt.ItemIsUserCheckable)
        geo.setCheckState(QtCore.Qt.Checked if self.obj.FeatureSize else QtCore.Qt.Unchecked)
        geo.setToolTip(translate("FuzzyMesh", "The geometry bounds the spacing where it needs "
                                 "a finer one than the patterns give; clear the box to mesh "
                                 "with the patterns alone"))
        lw.addItem(geo)
        self.form.sb_layers.setEnabled(bool(self.obj.FeatureSize))
        self.form.ds_per_radian.setEnabled(bool(self.obj.FeatureSize))
        for o in self.patterns():
            item = QtGui.QListWidgetItem(QtGui.QIcon(pattern_icon(o.PatternType)),
                                         po.describe(o))
            item.setData(QtCore.Qt.UserRole, o.Name)
            lw.addItem(item)
            if current is not None and o.Name == current.Name:
                lw.setCurrentItem(item)
        lw.blockSignals(False)
        if self.density is not None:
            self.show_density()

    def selected_pattern(self):
        item = self.form.lw_patterns.currentItem()
        if item is None or item.data(QtCore.Qt.UserRole) == GEOMETRY_ROW:
            return None
        return self.doc.getObject(item.data(QtCore.Qt.UserRole))

    def add_pattern(self, pattern_type, reference=None, **numbers):
        """Add a NodePattern child of *pattern_type* and open it in the editor."""
        base = float(self.form.qs_base.property("rawValue") or self.obj.BaseSpacing)
        if not registry.get(pattern_type).anchored:
            # made from a source (a result pattern: the solved analysis the mesh is in)
            try:
                p = po.make_pattern(self.doc, self.obj, pattern_type,
                                    source=numbers.get("source"))
            except FuzzyMeshError as exc:
                self.show_error(exc)
                return None
            self.refresh_patterns(keep=p)
            self.edit_pattern(p)
            return p
        numbers.setdefault("spacing", round(base / 4.0, 4))
        numbers.setdefault("extent", round(3.0 * base, 4))
        p = po.make_pattern(self.doc, self.obj, pattern_type, reference, **numbers)
        self.refresh_patterns(keep=p)
        self.edit_pattern(p)
        return p

    def edit_selected(self):
        p = self.selected_pattern()
        if p is not None:
            self.edit_pattern(p)

    def edit_pattern(self, p):
        self.editor.release()
        self.editor.form.setVisible(True)
        self.editor.edit(p)

    def remove_selected(self):
        item = self.form.lw_patterns.currentItem()
        if item is not None and item.data(QtCore.Qt.UserRole) == GEOMETRY_ROW:
            self.set_feature_size(False)        # the geometry's row is switched off, not removed
            return
        p = self.selected_pattern()
        if p is None:
            return
        if self.editor.obj is p:
            self.editor.release()
            self.editor.form.setVisible(False)
        self.obj.Group = [o for o in self.obj.Group if o != p]
        self.doc.removeObject(p.Name)
        self.refresh_patterns()

    # ---------------------------------------------------------------- meshing
    def start_mesh(self):
        return self.start_run(self._new_run, translate("FuzzyMesh", "meshing..."))

    cancel_mesh = BackgroundRunPanel.cancel

    def _new_run(self):
        self.store_settings()
        return MeshRun(mo.prepare_run(self.obj))

    def show_progress(self, run):
        self.show_stage(run.fraction, run.text, run.t0)

    def show_outcome(self, run):
        f = self.form
        ok, what = apply_run(self.obj, run)
        if ok:
            self.last_mesh, self.last_quality = run.mesh, run.quality
            f.pr_progress.setValue(100)
            f.l_stage.setText(translate("FuzzyMesh", "done"))
            f.l_result.setText(result_html(run.mesh, run.quality, run.seconds))
            if f.pb_quality.isChecked():
                self.toggle_quality(True)
        else:
            f.pr_progress.setValue(0)
            self.show_error(what)

    def update_widgets(self):
        f = self.form
        busy = self.run is not None
        f.pb_mesh.setEnabled(not busy)
        f.pb_cancel.setEnabled(busy)
        has_mesh = self.obj.FemMesh.NodeCount > 0
        f.pb_quality.setEnabled(has_mesh and not busy)
        f.pb_histogram.setEnabled(has_mesh and not busy)

    # ---------------------------------------------------------------- views
    def toggle_quality(self, on):
        from . import quality
        if on:
            mesh = self.last_mesh if self.last_mesh is not None and len(
                self.last_mesh.nodes) == self.obj.FemMesh.NodeCount else None
            self.quality_values, self.quality_kind = quality.colour_by_quality(self.obj, mesh)
        else:
            quality.reset_colours(self.obj)

    def open_histogram(self):
        from . import quality
        values = kind = None
        if self.last_mesh is not None and self.obj.FemMesh.NodeCount == len(self.last_mesh.nodes):
            m = self.last_mesh
            kind = "solid" if m.is_solid else "surface"
            values = quality.element_quality(m.nodes, quality.corner_blocks(m), kind)
        self.histogram = quality.show_histogram(self.obj, values, kind)
        return self.histogram

    def toggle_density(self, on):
        if on:
            self.show_density()
        elif self.density is not None:
            self.density.remove()
            self.density = None

    def show_density(self):
        from .preview import DensityPreview
        if self.density is None:
            self.density = DensityPreview()
        self.store_settings()
        try:
            n, lo, hi = self.density.show(self.obj)
        except FuzzyMeshError as exc:
            self.show_error(exc)
            return None
        self.form.l_stage.setText(translate(
            "FuzzyMesh", "density preview: spacing {:.3g} mm (red) to {:.3g} mm (blue) on {} "
            "surface points").format(lo, hi, n))
        return n, lo, hi

    def suggest(self):
        """Propose patterns for the part's features (accept or drop them in the panel)."""
        self.store_settings()
        return self.suggestions.find()

    # ---------------------------------------------------------------- closing
    def _close(self):
        if self.run is not None:
            self.run.cancel()
            self.run.wait()
            self.run = None
        self.timer.stop()
        self.editor.release()
        self.toggle_density(False)
        if self.histogram is not None:
            self.histogram.close()
        self.suggestions.close()
        FreeCADGui.Selection.clearSelection()
        if FreeCADGui.ActiveDocument is not None:
            FreeCADGui.ActiveDocument.resetEdit()
        FreeCADGui.Control.closeDialog()
        MeshTaskPanel.current = None

    def before_commit(self):
        self.store_settings()    # settings changed after the last run leave the object touched

