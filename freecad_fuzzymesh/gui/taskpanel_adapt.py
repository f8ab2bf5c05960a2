# SPDX-License-Identifier: LGPL-2.1-or-later
"""Task panel of the adaptive loop: targets, Adapt with progress and Cancel, the history and
its convergence plot (estimated error and quantity against DOFs, log-log).

The loop runs through ``adaptjob.AdaptRun``: computations in a worker thread, CalculiX as a
polled process, every document change in the GUI thread.  Cancel stops it with the last
solved mesh and result kept.  The panel holds one transaction: OK commits the whole
adaptation (meshes, the result pattern, results) as one undo step, Cancel aborts it.
"""
import os
import tempfile
import threading

from PySide import QtCore, QtGui

import FreeCAD
import FreeCADGui

from ..errors import FuzzyMeshError
from ..fem import adapt as fa
from .icons import ROOT, icon
from .panelbase import BackgroundRunPanel, TransactionPanel

translate = FreeCAD.Qt.translate

UI = os.path.join(ROOT, "resources", "ui", "AdaptPanel.ui")
QUANTITIES = [("", "none (the error alone)"), ("max_von_mises", "maximum von Mises stress"),
              ("max_displacement", "maximum displacement"),
              ("displacement", "displacement at a point")]
COLUMNS = ["step", "nodes", "DOFs", "error %", "quantity", "mesh s", "solve s", "estimate s"]


class AdaptTaskPanel(BackgroundRunPanel, TransactionPanel):
    """Task panel of the adaptive loop for a FuzzyMesh mesh in an analysis."""

    current = None          # the open panel, for macros and tests
    wait_timeout = 600.0

    def __init__(self, analysis, mesh_obj):
        AdaptTaskPanel.current = self
        self.analysis, self.obj = analysis, mesh_obj
        self.doc = analysis.Document
        self.form = FreeCADGui.PySideUic.loadUi(UI)
        self.form.setWindowIcon(QtGui.QIcon(icon("FuzzyMesh_Adapt")))
        self.init_run()
        self.history = None
        self._plot_thread = self._plot_wanted = self._plot_path_drawing = None
        self._plot_error = None
        self.plot_timer = QtCore.QTimer()
        self.plot_timer.setInterval(100)
        self.plot_timer.timeout.connect(self.poll_plot)
        f = self.form
        f.l_analysis.setText(analysis.Label)
        f.l_mesh.setText("%s (%d nodes)" % (mesh_obj.Label, mesh_obj.FemMesh.NodeCount))
        for key, text in QUANTITIES:
            f.cb_quantity.addItem(translate("FuzzyMesh", text), key)
        f.cb_quantity.currentIndexChanged.connect(self.update_widgets)
        f.tw_history.setColumnCount(len(COLUMNS))
        f.tw_history.setHorizontalHeaderLabels(COLUMNS)
        f.tw_history.verticalHeader().setVisible(False)
        f.pb_run.clicked.connect(self.start)
        self.doc.openTransaction(translate("FuzzyMesh", "Adapt FuzzyMesh mesh"))
        self.update_widgets()

    def update_widgets(self, *args):
        f = self.form
        point = f.cb_quantity.currentData() == "displacement"
        f.le_point.setEnabled(point)
        busy = self.run is not None
        f.pb_run.setEnabled(not busy)
        f.pb_cancel.setEnabled(busy)

    # ---------------------------------------------------------------- settings
    def set_target(self, percent):
        self.form.ds_target.setValue(float(percent))

    def set_steps(self, n):
        self.form.sb_steps.setValue(int(n))

    def set_quantity(self, key, point=None):
        f = self.form
        f.cb_quantity.setCurrentIndex(max(0, f.cb_quantity.findData(key)))
        if point is not None:
            f.le_point.setText(", ".join("%g" % v for v in point))

    def quantity(self):
        f = self.form
        key = f.cb_quantity.currentData()
        if not key:
            return None
        if key == "displacement":
            try:
                xyz = tuple(float(v) for v in f.le_point.text().split(","))
            except ValueError:
                xyz = ()
            if len(xyz) != 3:
                raise FuzzyMeshError("the point of the displacement is three numbers x, y, z "
                                     "(mm), got %r" % f.le_point.text())
            return ("displacement", xyz)
        return key

    # ---------------------------------------------------------------- the loop
    def start(self):
        if not self.start_run(self._new_run, translate("FuzzyMesh", "adapting...")):
            return False
        self.poll()             # the loop's first stage at once
        return True

    def _new_run(self):
        from .adaptjob import AdaptRun
        f = self.form
        loop = fa.AdaptiveLoop(self.analysis, self.obj,
                               target_error=f.ds_target.value() / 100.0,
                               max_steps=f.sb_steps.value(), quantity=self.quantity(),
                               quantity_tol=f.ds_qtol.value() / 100.0,
                               max_ratio=f.ds_ratio.value(),
                               gradation=f.ds_gradation.value())
        self.history = loop.history
        return AdaptRun(loop)

    def show_progress(self, run):
        run.poll()
        loop = run.loop
        text = None             # "cancelling..." stays until the loop has stopped
        if not run.cancel_requested:
            extra = (": " + run.inner) if run.inner and "meshing" in loop.stage else ""
            text = loop.stage + extra
        self.show_stage(loop.fraction, text, run.t0)
        if self.form.tw_history.rowCount() != len(loop.history):
            self.show_history(loop.history)

    def show_outcome(self, run):
        f, history = self.form, run.loop.history
        f.l_mesh.setText("%s (%d nodes)" % (self.obj.Label, self.obj.FemMesh.NodeCount))
        if run.error is not None:
            self.show_error(run.error)
            FreeCAD.Console.PrintError("FuzzyMesh adapt: %s\n" % run.error)
        else:
            f.pr_progress.setValue(100 if history.converged else f.pr_progress.value())
            f.l_stage.setText(history.reason)
        self.show_history(history)

    def show_history(self, history):
        tw = self.form.tw_history
        tw.setRowCount(len(history))
        for i, r in enumerate(history):
            q = "-" if r["quantity"] is None else "%.5g" % r["quantity"]
            cells = ["%d" % r["step"], "%d" % r["nodes"], "%d" % r["dofs"],
                     "%.3f" % (100 * r["error"]), q, "%.2f" % r["t_mesh"],
                     "%.2f" % r["t_solve"], "%.2f" % r["t_estimate"]]
            for j, c in enumerate(cells):
                tw.setItem(i, j, QtGui.QTableWidgetItem(c))
        tw.resizeColumnsToContents()
        if len(history):
            self.show_plot(history)

    def show_plot(self, history):
        """Draw the convergence plot of *history* in a worker thread (matplotlib takes about
        a second a plot, which the GUI thread would stand still for); the picture is shown
        when it is ready, the newest history winning over one asked for while drawing."""
        q = self.form.cb_quantity.currentText() if self.form.cb_quantity.currentData() else None
        self._plot_wanted = ([dict(r) for r in history], q or "quantity")
        if self._plot_thread is None:
            self._start_plot()
        if not self.plot_timer.isActive():
            self.plot_timer.start()

    def _start_plot(self):
        rows, label = self._plot_wanted
        self._plot_wanted = None
        fd, path = tempfile.mkstemp(prefix="fuzzymesh_adapt_", suffix=".png")
        os.close(fd)

        def draw():
            from ..core.plots import plot_convergence
            try:
                plot_convergence(rows, path=path, quantity_label=label, size=(4.6, 4.2),
                                 dpi=90)
            except Exception as exc:            # shown in the report view by the GUI thread
                self._plot_error = exc
        self._plot_path_drawing = path
        self._plot_thread = threading.Thread(target=draw, daemon=True,
                                             name="FuzzyMesh convergence plot")
        self._plot_thread.start()

    def poll_plot(self):
        """The plot timer's tick: show a finished picture, start the next one."""
        t = self._plot_thread
        if t is None or t.is_alive():
            return
        self._plot_thread = None
        path, self._plot_path_drawing = self._plot_path_drawing, None
        if self._plot_error is not None:
            FreeCAD.Console.PrintWarning("FuzzyMesh adapt: the convergence plot failed: %s\n"
                                         % self._plot_error)
            self._plot_error = None
        else:
            pix = QtGui.QPixmap(path)
            self.form.l_plot.setPixmap(pix)
            self.pixmap = pix
        if os.path.exists(path):
            os.remove(path)
        if self._plot_wanted is not None:
            self._start_plot()
        else:
            self.plot_timer.stop()

    @property
    def plot_pending(self):
        """True while a convergence plot is being drawn or waits to be."""
        return self._plot_thread is not None or self._plot_wanted is not None

    # ---------------------------------------------------------------- closing
    def _close(self):
        if self.run is not None:
            self.run.cancel()
            self.wait(120)
        self.timer.stop()
        self.plot_timer.stop()
        self._plot_wanted = None
        if self._plot_thread is not None:
            self._plot_thread.join(30)
            self.poll_plot()
        FreeCADGui.Control.closeDialog()
        AdaptTaskPanel.current = None
