# SPDX-License-Identifier: LGPL-2.1-or-later
"""The adaptive loop in the real FreeCAD GUI (Xvfb) with the real CalculiX: the command, the
task panel's run with its history table and convergence plot, the GUI kept answering,
Cancel in a solve keeping the last solved mesh and result, OK as one undo step."""
import os
import shutil

import pytest

from test_gui_smoke import run_gui_script

HERE = os.path.dirname(os.path.abspath(__file__))


@pytest.mark.skipif(not (shutil.which("ccx") or os.path.exists("/usr/bin/ccx")),
                    reason="CalculiX (ccx) is not installed")
def test_adapt_panel_runs_cancels_and_commits(tmp_path):
    r = run_gui_script(os.path.join(HERE, "gui_adapt_script.py"), tmp_path, timeout=400)
    assert r["ok"], r.get("error")
    assert r["active"] and r["panel"]
    assert r["rows"] >= 2 and r["table"] == r["rows"], r
    assert r["errors"][-1] < r["errors"][0], r
    assert r["mesh_nodes"] == r["nodes"][-1] != r["first"], r
    assert r["plot"], r
    assert r["pattern"], r
    ed = r["editor"]
    assert ed["fields"] == [] and not ed["pick"], ed
    assert ed["hint"].startswith("Nothing to pick: a ResultRefinement is made from a solved "
                                 "analysis"), ed
    assert ed["status"].startswith("ResultRefinement from "), ed      # its summary
    assert ed["kept"] == "Corner" and "made from a solved analysis" in ed["refused"], ed
    assert ed["corner_pick"], ed
    assert r["density"][0] > 100 and r["density"][1] < r["density"][2], r
    # it kept answering: a GUI that waited for the loop would show one gap of a whole step
    # (a mesh and a solve).  What the GUI thread does itself is the document's update with
    # each new mesh and FreeCAD's CalculiX writer and result import (the convergence plot is
    # drawn in a thread); on a loaded machine that takes longer, so the bound is a quarter
    # of the loop, 3 s at the least
    print("longest GUI pause %.2f s in a loop of %.1f s; the GUI thread's longest share "
          "%.2f s (%s)" % (r["longest_gui_gap_s"], r["loop_s"], r["longest_resume"][0],
                           r["longest_resume"][1]))
    assert r["gui_ticks"] >= 3, r
    assert r["longest_gui_gap_s"] < max(3.0, 0.25 * r["loop_s"]), r
    assert r["longest_resume"][0] <= r["longest_gui_gap_s"] + 0.5, r
    assert r["cancelled"] and "step 1" in r["cancelled_in"], r
    assert r["kept"] and r["kept_error"] and r["results"] == 1 and r["run_enabled"], r
    assert r["closed"] and r["undo"] == ["Adapt FuzzyMesh mesh"], r
