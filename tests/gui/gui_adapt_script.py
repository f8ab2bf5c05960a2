# SPDX-License-Identifier: LGPL-2.1-or-later
"""Run inside the real FreeCAD GUI: the adaptive loop's command and task panel on a plate with
a hole in tension (CalculiX), a run to the end, a run cancelled in its solve, OK as one undo
step.  Writes FUZZYMESH_GUI_RESULT; screenshots into FUZZYMESH_GUI_SHOTS when set."""
import json
import os
import time
import traceback

out = os.environ["FUZZYMESH_GUI_RESULT"]
SHOTS = os.environ.get("FUZZYMESH_GUI_SHOTS", "")
result = {"ok": False}


def main():
    import FreeCAD
    import FreeCADGui
    import Part
    from PySide import QtCore, QtGui
    import freecad_fuzzymesh as fm
    from freecad_fuzzymesh import compat
    from freecad_fuzzymesh.app import patternobject as po
    from freecad_fuzzymesh.fem import analysis as an

    def pump(seconds=0.2):
        t = time.perf_counter()
        while time.perf_counter() - t < seconds:
            QtGui.QApplication.processEvents()
            time.sleep(0.01)

    mw = FreeCADGui.getMainWindow()
    mw.resize(1500, 1150)
    dock = compat.task_dock(mw)
    mw.resizeDocks([dock], [520], QtCore.Qt.Horizontal)
    FreeCADGui.activateWorkbench("FuzzyMeshWorkbench")
    doc = FreeCAD.newDocument("AdaptGui")
    part = doc.addObject("Part::Feature", "Plate")
    part.Shape = Part.makeBox(20, 10, 5).cut(Part.makeCylinder(3, 5)).Solids[0]
    doc.recompute()
    mesh = fm.make_mesh(doc, part, [fm.Uniform(2.5)], order=1)
    doc.recompute()
    end = an.faces_where(part.Shape, lambda c: abs(c.x - 20) < 1e-9)
    a = an.static_analysis(doc, part, mesh, fixed=None, pressure="10 MPa", pressure_faces=end)
    doc.ConstraintPressure.Reversed = True
    for k, name in enumerate("xyz"):
        an.add_displacement(a, part, an.faces_where(part.Shape, lambda c, k=k: abs(c[k]) < 1e-9),
                            name, "Sym" + name.upper())
    doc.recompute()
    FreeCADGui.SendMsgToActiveView("ViewFit")
    FreeCADGui.ActiveDocument.ActiveView.viewIsometric()
    part.ViewObject.Visibility = False
    first = mesh.FemMesh.NodeCount

    FreeCADGui.Selection.clearSelection()
    FreeCADGui.Selection.addSelection(mesh)
    pump()
    from freecad_fuzzymesh.gui import commands
    result["active"] = bool(commands.COMMANDS["FuzzyMesh_Adapt"].IsActive())
    FreeCADGui.runCommand("FuzzyMesh_Adapt")
    pump()
    from freecad_fuzzymesh.gui.taskpanel_adapt import AdaptTaskPanel
    panel = AdaptTaskPanel.current
    result["panel"] = panel is not None and bool(FreeCADGui.Control.activeDialog())
    panel.set_target(5.0)
    panel.set_steps(2)
    panel.set_quantity("max_von_mises")
    panel.form.pb_run.click()
    ticks, longest, last, t0 = 0, 0.0, time.perf_counter(), time.perf_counter()
    run = panel.run
    while panel.running and time.perf_counter() - t0 < 300:
        QtGui.QApplication.processEvents()
        now = time.perf_counter()
        longest, last = max(longest, now - last), now
        ticks += 1
        time.sleep(0.01)
        panel.poll()
    loop_s = time.perf_counter() - t0
    while panel.plot_pending and time.perf_counter() - t0 < 330:    # drawn in a thread
        pump(0.05)
    h = panel.history
    result.update(rows=len(h), table=panel.form.tw_history.rowCount(),
                  plot=not panel.form.l_plot.pixmap().isNull() if panel.form.l_plot.pixmap()
                  else False, reason=h.reason, errors=[r["error"] for r in h],
                  nodes=[r["nodes"] for r in h], mesh_nodes=mesh.FemMesh.NodeCount,
                  first=first, gui_ticks=ticks, longest_gui_gap_s=longest,
                  longest_resume=list(run.longest_resume),
                  loop_s=loop_s,
                  stage=panel.form.l_stage.text())
    kids = [o for o in mesh.Group if po.is_pattern(o) and o.PatternType == "ResultRefinement"]
    result["pattern"] = len(kids) == 1 and "target" in po.describe(kids[0])
    # the pattern editor reads the declaration: no geometry fields, nothing to pick, and a
    # pattern on geometry is not turned into one made from a result
    from freecad_fuzzymesh.gui.taskpanel_pattern import FIELDS, PatternEditor
    ed = PatternEditor()
    ed.form.ck_zone.setChecked(True)
    ed.edit(kids[0])
    result["editor"] = dict(fields=[n for n in FIELDS if getattr(ed.form, n).isEnabled()],
                            pick=ed.form.pb_pick.isEnabled() or ed.form.pb_pick.isChecked(),
                            hint=ed.form.l_hint.text(), status=ed.form.l_status.text())
    ed.release()
    corner = po.make_pattern(doc, None, "Corner", (part, "Vertex1"))
    ed.edit(corner)
    ed.type_changed(po.PATTERN_TYPES.index("ResultRefinement"))
    result["editor"].update(kept=corner.PatternType, refused=ed.form.l_status.text(),
                            corner_pick=ed.form.pb_pick.isEnabled())
    ed.release()
    doc.removeObject(corner.Name)
    from freecad_fuzzymesh.gui.preview import DensityPreview
    dp = DensityPreview()
    n, lo, hi = dp.show(mesh)
    result["density"] = [n, lo, hi]
    pump(0.3)
    if SHOTS:
        view_png = os.path.join(os.path.dirname(out), "view.png")
        FreeCADGui.ActiveDocument.ActiveView.saveImage(view_png, 900, 760, "White")
        left = dock.grab()
        right = QtGui.QPixmap(view_png)
        canvas = QtGui.QPixmap(left.width() + right.width(), max(left.height(), right.height()))
        canvas.fill(QtGui.QColor("white"))
        painter = QtGui.QPainter(canvas)
        painter.drawPixmap(0, 0, left)
        painter.drawPixmap(left.width(), 0, right)
        painter.end()
        canvas.save(os.path.join(SHOTS, "gui_adapt_panel.png"))
    dp.remove()

    # a second run, cancelled while CalculiX solves its first new mesh
    kept_nodes = mesh.FemMesh.NodeCount
    panel.set_target(0.5)
    panel.set_steps(4)
    panel.form.pb_run.click()
    t0 = time.perf_counter()
    cancelled_in = ""
    while panel.running and time.perf_counter() - t0 < 300:
        QtGui.QApplication.processEvents()
        time.sleep(0.01)
        panel.poll()
        run = panel.run
        if run is not None and not run.cancel_requested and "step 1" in run.loop.stage \
                and "solving" in run.loop.stage:
            cancelled_in = run.loop.stage
            panel.form.pb_cancel.click()
    h2 = panel.history
    est = fm.estimate_error(a)
    result.update(cancelled=h2.cancelled, cancelled_in=cancelled_in,
                  cancel_reason=h2.reason, kept=mesh.FemMesh.NodeCount == kept_nodes,
                  kept_error=abs(est.relative - h2[-1]["error"]) < 1e-9 if len(h2) else False,
                  results=len([o for o in a.Group if o.isDerivedFrom("Fem::FemResultObject")]),
                  run_enabled=panel.form.pb_run.isEnabled())
    panel.accept()
    pump()
    result["closed"] = AdaptTaskPanel.current is None and not FreeCADGui.Control.activeDialog()
    result["undo"] = list(doc.UndoNames)[:1]
    result["ok"] = True


try:
    main()
except Exception:
    result["error"] = traceback.format_exc()
with open(out, "w") as f:
    json.dump(result, f, indent=1, default=str)
os._exit(0)
