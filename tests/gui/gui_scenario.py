# SPDX-License-Identifier: LGPL-2.1-or-later
"""The workbench GUI scenario, run inside the real FreeCAD GUI (``freecad gui_scenario.py``).

It does what a user does and writes one JSON result (FUZZYMESH_GUI_RESULT) with a record per
step, then ends FreeCAD with os._exit (exit code 0 when every step held):

  activate the workbench; make a mesh object from a Part; open its task panel; add a Hole
  pattern by selecting the hole's edge through Gui.Selection (a straight edge is refused by
  the gate); mesh; start a long mesh and cancel it half-way (the previous mesh stays);
  colour by quality and open the histogram; density preview; the geometry pattern's row
  switched off and on; save, close, reopen.

Screenshots go to FUZZYMESH_GUI_SHOTS when set.
"""
import json
import os
import sys
import time
import traceback

RESULT = os.environ.get("FUZZYMESH_GUI_RESULT", "/tmp/fuzzymesh_gui_result.json")
SHOTS = os.environ.get("FUZZYMESH_GUI_SHOTS", "")
WORK = os.environ.get("FUZZYMESH_GUI_WORK", "/tmp")
steps = []
T0 = time.perf_counter()


def record(name, ok, **detail):
    steps.append(dict(step=name, ok=bool(ok), t=round(time.perf_counter() - T0, 2), **detail))
    with open(RESULT, "w") as f:
        json.dump({"steps": steps, "finished": False}, f, indent=1, default=str)


def finish(code):
    with open(RESULT, "w") as f:
        json.dump({"steps": steps, "finished": True,
                   "ok": code == 0 and all(s["ok"] for s in steps)}, f, indent=1, default=str)
    sys.stdout.flush()
    os._exit(code)


def main():
    import FreeCAD
    import FreeCADGui
    import Part
    from PySide import QtGui

    def pump(seconds=0.2):
        t = time.perf_counter()
        while time.perf_counter() - t < seconds:
            QtGui.QApplication.processEvents()
            time.sleep(0.01)

    def shot_panel(name):
        """The task panel beside the 3-D view (grab() cannot read the OpenGL view)."""
        if not SHOTS:
            return
        pump(0.4)
        view_png = os.path.join(WORK, "view_tmp.png")
        FreeCADGui.ActiveDocument.ActiveView.saveImage(view_png, 900, 760, "White")
        left = dock.grab()
        right = QtGui.QPixmap(view_png)
        canvas = QtGui.QPixmap(left.width() + right.width(), max(left.height(), right.height()))
        canvas.fill(QtGui.QColor("white"))
        painter = QtGui.QPainter(canvas)
        painter.drawPixmap(0, 0, left)
        painter.drawPixmap(left.width(), 0, right)
        painter.end()
        canvas.save(os.path.join(SHOTS, name))

    def shot_view(name):
        if SHOTS:
            pump(0.3)
            FreeCADGui.ActiveDocument.ActiveView.saveImage(os.path.join(SHOTS, name), 1000, 700,
                                                           "White")

    def near_line(obj, x, y, r=2.0):
        import numpy as np
        P = np.array([tuple(v) for v in obj.FemMesh.Nodes.values()])
        return int((np.hypot(P[:, 0] - x, P[:, 1] - y) < r).sum())

    mw = FreeCADGui.getMainWindow()
    mw.resize(1500, 1150)
    from PySide import QtCore
    from freecad_fuzzymesh import compat
    dock = compat.task_dock(mw)      # the dock that shows the task panel
    mw.resizeDocks([dock], [460], QtCore.Qt.Horizontal)
    FreeCADGui.activateWorkbench("FuzzyMeshWorkbench")
    from freecad_fuzzymesh.gui import commands
    from freecad_fuzzymesh.gui.taskpanel_mesh import MeshTaskPanel
    from freecad_fuzzymesh.app.meshobject import is_fuzzymesh
    from freecad_fuzzymesh.app.patternobject import is_pattern
    record("workbench", FreeCADGui.activeWorkbench().name() == "FuzzyMeshWorkbench"
           and all(c in FreeCADGui.listCommands() for c in commands.COMMANDS),
           commands=sorted(commands.COMMANDS))

    doc = FreeCAD.newDocument("GuiScenario")
    part = doc.addObject("Part::Feature", "Plate")
    part.Shape = (Part.makeBox(60, 30, 8).cut(Part.makeCylinder(5, 8, FreeCAD.Vector(30, 15, 0)))
                  .cut(Part.makeBox(10, 10, 8, FreeCAD.Vector(50, 20, 0))))   # a notch
    doc.recompute()
    FreeCADGui.SendMsgToActiveView("ViewFit")
    FreeCADGui.ActiveDocument.ActiveView.viewIsometric()
    rim = next("Edge%d" % (i + 1) for i, e in enumerate(part.Shape.Edges)
               if isinstance(e.Curve, Part.Circle) and abs(e.Vertexes[0].Point.z - 8) < 1e-6)
    straight = next("Edge%d" % (i + 1) for i, e in enumerate(part.Shape.Edges)
                    if isinstance(e.Curve, Part.Line))

    FreeCADGui.Selection.clearSelection()
    FreeCADGui.Selection.addSelection(part)
    FreeCADGui.runCommand("FuzzyMesh_MeshShape")
    from freecad_fuzzymesh.gui.meshjob import BackgroundMesh
    if BackgroundMesh.current is not None:
        BackgroundMesh.current.wait(90)
    pump()
    meshes = [o for o in doc.Objects if is_fuzzymesh(o)]
    obj = meshes[0] if meshes else None
    first = obj.FemMesh.NodeCount if obj else 0
    record("mesh object from a Part", obj is not None and obj.Shape == part and first > 0,
           nodes=first, undo=list(doc.UndoNames))

    FreeCADGui.Selection.clearSelection()
    FreeCADGui.Selection.addSelection(obj)
    FreeCADGui.runCommand("FuzzyMesh_EditMesh")
    pump()
    panel = MeshTaskPanel.current
    record("mesh task panel open", panel is not None and FreeCADGui.Control.activeDialog())

    panel.set_base_spacing(3.0)
    panel.set_order("1st")
    pattern = panel.add_pattern("Hole")
    pump()
    FreeCADGui.Selection.addSelection(part, straight)        # the gate refuses a straight edge
    pump()
    refused = pattern.Reference is None or pattern.Reference[0] is None
    FreeCADGui.Selection.clearSelection()
    FreeCADGui.Selection.addSelection(part, rim)             # the hole's rim edge
    pump()
    ref = pattern.Reference
    picked = ref is not None and ref[0] == part and list(ref[1]) == [rim]
    panel.editor.set_quantity("qs_spacing", 0.8)
    panel.editor.set_quantity("qs_extent", 8.0)
    pump(0.5)
    zone_points = panel.editor.zone.cloud.point_count if panel.editor.zone else 0
    record("hole pattern by Gui.Selection", is_pattern(pattern) and refused and picked
           and abs(float(pattern.Spacing) - 0.8) < 1e-9 and zone_points > 0
           and pattern in obj.Group,
           refused_straight=refused, reference=str(ref), zone_points=zone_points,
           status=panel.editor.form.l_status.text())

    t0 = time.perf_counter()
    panel.start_mesh()
    panel.wait(90)
    fine = obj.FemMesh.NodeCount
    import numpy as np
    P = np.array([tuple(v) for v in obj.FemMesh.Nodes.values()])
    r = np.hypot(P[:, 0] - 30, P[:, 1] - 15)
    near = int(((r > 5) & (r < 7)).sum())
    record("mesh with the hole pattern", fine != first and near > 300 and "ok" in obj.Status,
           nodes=fine, near_hole=near, seconds=time.perf_counter() - t0,
           result=panel.form.l_result.text())

    panel.form.pb_quality.setChecked(True)
    pump(0.5)
    from freecad_fuzzymesh.gui.quality import coloured_nodes
    coloured = coloured_nodes(obj)
    dlg = panel.open_histogram()
    pump(0.3)
    record("colour by quality and histogram", coloured == obj.FemMesh.NodeCount
           and dlg is not None and os.path.exists(dlg.image_path), coloured=coloured)
    if SHOTS:
        import shutil
        shutil.copy(dlg.image_path, os.path.join(SHOTS, "gui_quality_histogram.png"))
    dlg.close()
    part.ViewObject.Visibility = False
    panel.editor.release()
    panel.editor.form.setVisible(False)
    shot_panel("gui_mesh_panel.png")
    panel.form.pb_quality.setChecked(False)
    pump()
    record("quality colours off", coloured_nodes(obj) == 0)

    # a long run, cancelled half-way: the previous mesh stays
    panel.set_base_spacing(1.1)
    pattern_spacing = float(pattern.Spacing)
    panel.start_mesh()
    run = panel.run
    t = time.perf_counter()
    ticks, longest = 0, 0.0
    last = time.perf_counter()
    while run.fraction < 0.25 and not run.done and time.perf_counter() - t < 60:
        QtGui.QApplication.processEvents()
        now = time.perf_counter()
        longest = max(longest, now - last)
        last = now
        ticks += 1
        time.sleep(0.01)
    half = run.fraction
    panel.form.pb_cancel.click()
    panel.wait(60)
    record("cancel keeps the last good mesh", obj.FemMesh.NodeCount == fine and 0 < half < 1
           and "cancelled" in obj.Status and panel.form.pb_mesh.isEnabled()
           and ticks >= 2 and longest < 3.0,      # the GUI kept processing events
           fraction_at_cancel=half, nodes=obj.FemMesh.NodeCount, status=obj.Status,
           gui_ticks=ticks, longest_gui_gap_s=longest)
    panel.set_base_spacing(3.0)

    panel.form.pb_suggest.click()
    pump(0.3)
    proposed = [(sg.type, sg.ref) for sg in panel.suggestions.suggestions]
    shot_panel("gui_suggest.png")
    made = panel.suggestions.accept()
    pump()
    record("suggest patterns", proposed == [("EdgeRefinement", proposed[0][1] if proposed else "")]
           and len(made) == 1 and len(obj.Group) == 2, proposed=proposed)
    notch_before = near_line(obj, 50, 20)
    panel.start_mesh()
    panel.wait(90)
    fine = obj.FemMesh.NodeCount
    notch_after = near_line(obj, 50, 20)
    record("mesh with the accepted suggestion", notch_after > 2 * notch_before
           and "ok" in obj.Status, nodes=fine, near_notch_before=notch_before,
           near_notch_after=notch_after)

    panel.form.pb_density.setChecked(True)
    pump(0.5)
    n_density = panel.density.cloud.point_count if panel.density else 0
    obj.ViewObject.Visibility = False
    part.ViewObject.Visibility = True
    part.ViewObject.Transparency = 60
    shot_view("gui_density.png")
    panel.form.pb_density.setChecked(False)
    obj.ViewObject.Visibility = True
    part.ViewObject.Visibility = False
    part.ViewObject.Transparency = 0
    record("density preview", n_density > 500 and panel.density is None, points=n_density)

    # the geometry's pattern: the first row of the list, switched off and on by its box
    panel.set_base_spacing(12.0)        # coarser than the plate's walls and its hole want
    on = panel.show_density()
    mean_on = float(panel.density.spacing.mean())
    row = panel.geometry_row()
    first_row = panel.form.lw_patterns.item(0) is row
    row.setCheckState(QtCore.Qt.Unchecked)
    pump()
    off = panel.show_density()
    mean_off = float(panel.density.spacing.mean())
    switched_off = obj.FeatureSize is False and not panel.form.sb_layers.isEnabled()
    panel.geometry_row().setCheckState(QtCore.Qt.Checked)
    pump()
    panel.toggle_density(False)
    panel.set_base_spacing(3.0)
    record("geometry pattern row", first_row and switched_off and obj.FeatureSize is True
           and "layers" in panel.geometry_row().text() and on[1] <= off[1]
           and mean_on < mean_off, density_on=on, density_off=off,
           mean_spacing_on=mean_on, mean_spacing_off=mean_off)

    panel.accept()
    pump()
    record("panel closed as one undo step", MeshTaskPanel.current is None
           and not FreeCADGui.Control.activeDialog()
           and doc.UndoNames[:1] == ["Edit FuzzyMesh mesh"], undo=list(doc.UndoNames))
    FreeCADGui.SendMsgToActiveView("ViewFit")
    shot_view("gui_meshed_part.png")

    from freecad_fuzzymesh.gui.taskpanel_pattern import PatternTaskPanel
    part.ViewObject.Visibility = True
    obj.ViewObject.Visibility = False
    pattern.ViewObject.Proxy.doubleClicked(pattern.ViewObject)
    pump(0.5)
    ppanel = PatternTaskPanel.current
    shot_panel("gui_pattern_panel.png")
    opened = ppanel is not None and ppanel.obj == pattern
    ppanel.editor.set_quantity("qs_extent", 9.0)
    ppanel.accept()
    pump()
    record("pattern task panel by double-click", opened and float(pattern.Extent) == 9.0
           and doc.UndoNames[:1] == ["Edit node pattern"], undo=list(doc.UndoNames))
    doc.undo()
    undone = float(pattern.Extent)
    doc.redo()
    record("undo and redo of a panel edit", undone == 8.0 and float(pattern.Extent) == 9.0,
           undone=undone)

    bottom = next("Edge%d" % (i + 1) for i, e in enumerate(part.Shape.Edges)
                  if isinstance(e.Curve, Part.Circle) and abs(e.Vertexes[0].Point.z) < 1e-6)
    FreeCADGui.Selection.clearSelection()
    FreeCADGui.Selection.addSelection(obj)
    FreeCADGui.Selection.addSelection(part, bottom)
    FreeCADGui.runCommand("FuzzyMesh_AddPattern")
    pump(0.3)
    ppanel = PatternTaskPanel.current
    added = ppanel.obj if ppanel else None
    name = added.Name if added else ""
    guessed = (added is not None and added.PatternType == "Hole"
               and list(added.Reference[1]) == [bottom] and len(obj.Group) == 3)
    ppanel.reject()
    pump()
    record("add pattern command, then cancel", guessed and doc.getObject(name) is None
           and len(obj.Group) == 2 and not FreeCADGui.Control.activeDialog(),
           guessed=guessed, group=len(obj.Group))
    obj.ViewObject.Visibility = True

    path = os.path.join(WORK, "gui_scenario.FCStd")
    doc.saveAs(path)
    FreeCAD.closeDocument(doc.Name)
    pump()
    doc = FreeCAD.openDocument(path)
    pump()
    obj = next(o for o in doc.Objects if is_fuzzymesh(o))
    pats = [o for o in obj.Group if is_pattern(o)]
    ok = (obj.FemMesh.NodeCount == fine and len(pats) == 2 and pats[0].PatternType == "Hole"
          and pats[0].Reference[0].Name == "Plate" and list(pats[0].Reference[1]) == [rim]
          and abs(float(pats[0].Spacing) - pattern_spacing) < 1e-9)
    from freecad_fuzzymesh.app.meshobject import patterns_of
    kinds = [type(p).__name__ for p in patterns_of(obj)]
    vp = obj.ViewObject.Proxy
    record("save, close, reopen", ok and kinds == ["Uniform", "Hole", "EdgeRefinement"]
           and pats[0] in vp.claimChildren(), nodes=obj.FemMesh.NodeCount, patterns=kinds)

    # the toolbar commands on the reopened mesh (outside the panel)
    from freecad_fuzzymesh.gui.quality import coloured_nodes
    FreeCADGui.Selection.clearSelection()
    FreeCADGui.Selection.addSelection(obj)
    FreeCADGui.runCommand("FuzzyMesh_ColorByQuality")
    pump()
    on = coloured_nodes(obj)
    FreeCADGui.runCommand("FuzzyMesh_ColorByQuality")
    pump()
    off = coloured_nodes(obj)
    FreeCADGui.runCommand("FuzzyMesh_QualityHistogram")
    pump()
    hist = commands.COMMANDS["FuzzyMesh_QualityHistogram"].dialog
    hist_ok = hist is not None and hist.isVisible()
    hist.close()
    FreeCADGui.runCommand("FuzzyMesh_DensityPreview")
    pump()
    dens = commands.COMMANDS["FuzzyMesh_DensityPreview"].preview
    dens_points = dens.cloud.point_count if dens is not None else 0
    FreeCADGui.runCommand("FuzzyMesh_DensityPreview")
    pump()
    record("toolbar commands on the reopened mesh", on == obj.FemMesh.NodeCount and off == 0
           and hist_ok and dens_points > 500
           and commands.COMMANDS["FuzzyMesh_DensityPreview"].preview is None,
           coloured=on, density_points=dens_points)

    names = [p.Name for p in obj.Group]
    FreeCADGui.Selection.clearSelection()
    FreeCADGui.Selection.addSelection(obj)
    FreeCADGui.runCommand("Std_Delete")
    pump()
    record("deleting the mesh deletes its patterns", not any(o for o in doc.Objects
                                                             if is_fuzzymesh(o))
           and all(doc.getObject(n) is None for n in names) and doc.getObject("Plate"),
           patterns=names)
    FreeCAD.closeDocument(doc.Name)

    headless = os.environ.get("FUZZYMESH_GUI_HEADLESS_DOC")
    if headless:
        from freecad_fuzzymesh.gui.viewproviders import ViewProviderMesh, ViewProviderPattern
        doc = FreeCAD.openDocument(headless)
        pump()
        m = next(o for o in doc.Objects if is_fuzzymesh(o))
        kids = [o for o in m.Group if is_pattern(o)]
        record("a file made without the GUI gets its view providers",
               isinstance(m.ViewObject.Proxy, ViewProviderMesh) and len(kids) == 1
               and isinstance(kids[0].ViewObject.Proxy, ViewProviderPattern)
               and kids[0] in m.ViewObject.Proxy.claimChildren())
        FreeCAD.closeDocument(doc.Name)
    finish(0 if all(s["ok"] for s in steps) else 1)


try:
    main()
except Exception:
    record("exception", False, traceback=traceback.format_exc())
    finish(2)
