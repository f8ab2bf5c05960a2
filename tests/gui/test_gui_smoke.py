# SPDX-License-Identifier: LGPL-2.1-or-later
"""The workbench loads in the real FreeCAD GUI (under Xvfb) and its command meshes a box."""
import json
import os
import shutil
import subprocess

import pytest

HERE = os.path.dirname(os.path.abspath(__file__))


def run_gui_script(script, tmp_path, timeout=240):
    if not shutil.which("xvfb-run") or not shutil.which("freecad"):
        pytest.fail("the GUI tests need xvfb-run and freecad: run 'make test' (it installs them)")
    result = tmp_path / "result.json"
    env = dict(os.environ, FUZZYMESH_GUI_RESULT=str(result), QTWEBENGINE_DISABLE_SANDBOX="1")
    subprocess.run(["xvfb-run", "-a", "-s", "-screen 0 1280x900x24", "freecad", script],
                   env=env, timeout=timeout, capture_output=True)
    assert result.exists(), "FreeCAD did not run the GUI script"
    return json.loads(result.read_text())


def test_workbench_loads_and_meshes_the_selection(tmp_path):
    r = run_gui_script(os.path.join(HERE, "gui_smoke_script.py"), tmp_path)
    assert r["ok"], r.get("error")
    assert r["workbench"] == "FuzzyMeshWorkbench"
    assert "FuzzyMesh_MeshShape" in r["commands"]
    assert r["toolbar"] == ["FuzzyMesh"]
    assert r["menu"]
    assert r["meshes"] == 1
    # meshed in the worker thread: the command returned before the mesh was there, with a
    # modal progress dialog, which closed when the run ended
    assert r["returned_while_meshing"] and r["dialog"] and r["nodes_while_meshing"] == 0, r
    assert r["finished"] and r["dialog_closed"], r
    assert r["nodes"] > 0 and r["volumes"] > 0, r
    assert r["status"].startswith("ok"), r["status"]
    assert r["undo"] == ["FuzzyMesh mesh"]
    assert not r["touched"]                 # a later recompute does not mesh again
    assert r["icon"]
    assert r["cancel_status"].startswith("cancelled"), r["cancel_status"]
    assert r["cancel_nodes"] == 0
    assert r["cancel_undo"] == ["FuzzyMesh mesh", "FuzzyMesh mesh"]
    assert r["coloured"] > 0
    assert sorted(r["red"]) == sorted(r["highlighted"])   # the sound box has no other red node


def test_mesh_commands_in_the_fem_workbench(tmp_path):
    """Where FreeCAD has workbench manipulators (1.x) the FEM workbench's Mesh menu and
    toolbar carry FuzzyMesh's mesh commands beside Gmsh and Netgen, and the button meshes;
    where it has none (0.20) FEM's bars are FreeCAD's own."""
    r = run_gui_script(os.path.join(HERE, "gui_smoke_script.py"), tmp_path)
    assert r["ok"], r.get("error")
    menu, bar = r["fem_menu"], r["fem_toolbar"]
    assert "FEM_MeshGmshFromShape" in menu and "FEM_MeshGmshFromShape" in bar, r
    if r["manipulators"]:
        gmsh = menu.index("FEM_MeshGmshFromShape")
        assert menu[gmsh + 1:gmsh + 3] == ["FuzzyMesh_MeshShape", "FuzzyMesh_EditMesh"], menu
        gmsh = bar.index("FEM_MeshGmshFromShape")
        assert bar[gmsh - 2:gmsh] == ["FuzzyMesh_MeshShape", "FuzzyMesh_EditMesh"], bar
        # one from the FuzzyMesh workbench, the cancelled one, one from FEM's button
        assert r["fem_meshes"] == 3, r
    else:
        assert not any(c.startswith("FuzzyMesh_") for c in menu + bar), r
