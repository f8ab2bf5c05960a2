# SPDX-License-Identifier: LGPL-2.1-or-later
"""Run inside the real FreeCAD GUI: activate FuzzyMesh, mesh a selected box by its command."""
import json
import os
import sys
import traceback

out = os.environ["FUZZYMESH_GUI_RESULT"]
result = {"ok": False}
try:
    import FreeCAD
    import FreeCADGui
    from PySide import QtGui
    FreeCADGui.activateWorkbench("FuzzyMeshWorkbench")
    result["workbench"] = FreeCADGui.activeWorkbench().name()
    result["commands"] = [c for c in FreeCADGui.listCommands() if c.startswith("FuzzyMesh_")]
    mw = FreeCADGui.getMainWindow()
    result["toolbar"] = [t.windowTitle() for t in mw.findChildren(QtGui.QToolBar)
                         if t.windowTitle() == "FuzzyMesh"]
    result["menu"] = [a.text() for a in mw.menuBar().actions() if "FuzzyMesh" in a.text()]
    doc = FreeCAD.newDocument("smoke")
    box = doc.addObject("Part::Box", "Box")
    box.Length, box.Width, box.Height = 40, 20, 10
    doc.recompute()
    FreeCADGui.Selection.clearSelection()
    FreeCADGui.Selection.addSelection(box)
    QtGui.QApplication.processEvents()
    from freecad_fuzzymesh.gui.meshjob import BackgroundMesh
    FreeCADGui.runCommand("FuzzyMesh_MeshShape")
    job = BackgroundMesh.current
    # the command returns at once: the mesh is made by the worker, the dialog shows progress
    result["returned_while_meshing"] = job is not None and job.outcome is None
    result["dialog"] = bool(job is not None and job.dialog is not None
                            and job.dialog.isVisible() and job.dialog.isModal())
    result["nodes_while_meshing"] = sum(o.FemMesh.NodeCount for o in doc.Objects
                                        if o.TypeId == "Fem::FemMeshObjectPython")
    result["finished"] = job.wait(120) if job is not None else False
    result["dialog_closed"] = job is not None and job.dialog is None
    QtGui.QApplication.processEvents()
    from freecad_fuzzymesh.app.meshobject import is_fuzzymesh
    meshes = [o for o in doc.Objects if is_fuzzymesh(o)]
    result["meshes"] = len(meshes)
    if meshes:
        m = meshes[0]
        result["nodes"] = m.FemMesh.NodeCount
        result["volumes"] = m.FemMesh.VolumeCount
        result["status"] = m.Status
        result["undo"] = doc.UndoNames
        result["icon"] = bool(m.ViewObject.Proxy.getIcon())
        result["touched"] = "Touched" in m.State
        # quality colours with a solver-reported element shown red
        import numpy as np
        from freecad_fuzzymesh.gui import quality
        vid = m.FemMesh.Volumes[0]
        quality.colour_by_quality(m, m.Proxy.mesh, highlight=[vid])
        result["coloured"] = quality.coloured_nodes(m)
        red = quality._red_nodes(m, m.Proxy.mesh, [vid], np.arange(1, m.FemMesh.NodeCount + 1))
        result["red"] = [int(i) + 1 for i in red]
        result["highlighted"] = [int(n) for n in m.FemMesh.getElementNodes(vid)]
        # Cancel: a second run of the command, cancelled at once, keeps its new object with
        # the reason in Status and no mesh, as one more undo step
        FreeCADGui.Selection.clearSelection()
        FreeCADGui.Selection.addSelection(box)
        FreeCADGui.runCommand("FuzzyMesh_MeshShape")
        job = BackgroundMesh.current
        job.cancel()
        job.wait(120)
        second = [o for o in doc.Objects if is_fuzzymesh(o)][1]
        result["cancel_status"] = second.Status
        result["cancel_nodes"] = second.FemMesh.NodeCount
        result["cancel_undo"] = doc.UndoNames
    # the FEM workbench: FuzzyMesh's mesh commands in its Mesh menu and toolbar (1.x), and the
    # toolbar button meshes the selection there
    result["manipulators"] = hasattr(FreeCADGui, "addWorkbenchManipulator")
    FreeCADGui.activateWorkbench("FemWorkbench")
    QtGui.QApplication.processEvents()
    result["fem_menu"] = []
    for action in mw.menuBar().actions():
        menu = action.menu()
        if menu is not None and action.text().replace("&", "") == "Mesh":
            result["fem_menu"] = [x.objectName() for x in menu.actions()]
    bars = [t for t in mw.findChildren(QtGui.QToolBar) if t.objectName() == "Mesh"]
    result["fem_toolbar"] = [x.objectName() for x in bars[0].actions()] if bars else []
    button = [x for x in (bars[0].actions() if bars else []) if x.objectName() == "FuzzyMesh_MeshShape"]
    if button:
        FreeCADGui.Selection.clearSelection()
        FreeCADGui.Selection.addSelection(box)
        import time
        for _ in range(50):                  # the button is enabled once the selection is seen
            QtGui.QApplication.processEvents()
            if button[0].isEnabled():
                break
            time.sleep(0.02)
        result["fem_button_enabled"] = button[0].isEnabled()
        button[0].trigger()
        fem_job = BackgroundMesh.current
        if fem_job is not None:
            fem_job.wait(120)
        QtGui.QApplication.processEvents()
        result["fem_meshes"] = len([o for o in doc.Objects if is_fuzzymesh(o)])
    result["ok"] = True
except Exception:
    result["error"] = traceback.format_exc()
with open(out, "w") as f:
    json.dump(result, f)
sys.stdout.flush()
os._exit(0)
