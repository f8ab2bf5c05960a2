# SPDX-License-Identifier: LGPL-2.1-or-later
"""The workbench GUI in the real FreeCAD under xvfb-run (what the GUI promises).

One FreeCAD GUI session runs ``gui_scenario.py``: activate the workbench, make a mesh object
from a Part, open its task panel, add a Hole pattern by selecting the hole's edge through
Gui.Selection, mesh, cancel a long run half-way (the previous mesh stays), colour by quality,
density preview, save, close and reopen.  Its screenshots go to a temporary folder, so a
test run leaves the work tree as it was; ``make gui-images`` runs the same scenario with
FUZZYMESH_GUI_SHOTS=docs/img to refresh the pictures of docs/gui.md and the README.
"""
import hashlib
import json
import os
import shutil
import subprocess

import pytest

HERE = os.path.dirname(os.path.abspath(__file__))
ROOT = os.path.dirname(os.path.dirname(HERE))
SCENARIO = os.path.join(HERE, "gui_scenario.py")
DOC_IMAGES = os.path.join(ROOT, "docs", "img")
SHOT_NAMES = ("gui_mesh_panel.png", "gui_pattern_panel.png", "gui_meshed_part.png",
              "gui_density.png", "gui_quality_histogram.png", "gui_suggest.png")

needs_gui = pytest.mark.skipif(not (shutil.which("freecad") and shutil.which("xvfb-run")),
                               reason="needs the FreeCAD GUI and xvfb-run")


def _mod_linked():
    from freecad_fuzzymesh import compat
    mod = os.path.join(compat.user_mod_dir(), "FuzzyMesh")
    return os.path.realpath(mod) == os.path.realpath(ROOT)


def _headless_document(path):
    """A document with a mesh object and one pattern, saved without the GUI."""
    import FreeCAD
    import Part
    import freecad_fuzzymesh as fm
    from freecad_fuzzymesh.app.patternobject import make_pattern
    doc = FreeCAD.newDocument("fmheadless")
    try:
        part = doc.addObject("Part::Feature", "Plate")
        part.Shape = Part.makeBox(20, 10, 4).cut(Part.makeCylinder(2, 4, FreeCAD.Vector(10, 5, 0)))
        doc.recompute()
        obj = fm.make_mesh(doc, part, [fm.Uniform(spacing=2.0)], order=1)
        rim = next("Edge%d" % (i + 1) for i, e in enumerate(part.Shape.Edges)
                   if isinstance(e.Curve, Part.Circle))
        make_pattern(doc, obj, "Hole", (part, rim), spacing=0.5, extent=3.0)
        doc.saveAs(path)
    finally:
        FreeCAD.closeDocument(doc.Name)
    return path


@pytest.fixture(scope="module")
def scenario(tmp_path_factory):
    if not _mod_linked():
        pytest.skip("the workbench is not linked into FreeCAD's Mod folder: run scripts/setup.sh")
    work = tmp_path_factory.mktemp("gui")
    result = work / "result.json"
    # screenshots: a temporary folder, unless 'make gui-images' asks for docs/img
    shots = os.environ.get("FUZZYMESH_GUI_SHOTS") or str(work / "shots")
    os.makedirs(shots, exist_ok=True)
    before = _digests(DOC_IMAGES)
    env = dict(os.environ, QTWEBENGINE_DISABLE_SANDBOX="1", FUZZYMESH_GUI_RESULT=str(result),
               FUZZYMESH_GUI_SHOTS=shots, FUZZYMESH_GUI_WORK=str(work),
               FUZZYMESH_GUI_HEADLESS_DOC=_headless_document(str(work / "headless.FCStd")))
    proc = subprocess.run(["xvfb-run", "-a", "-s", "-screen 0 1600x1200x24", "freecad", SCENARIO],
                          env=env, cwd=str(work), stdout=subprocess.PIPE,
                          stderr=subprocess.STDOUT, timeout=240)
    assert result.exists(), "FreeCAD wrote no result:\n" + proc.stdout.decode(errors="replace")[-3000:]
    data = json.loads(result.read_text())
    data["returncode"] = proc.returncode
    data["log"] = proc.stdout.decode(errors="replace")[-3000:]
    data["shots"] = shots
    data["doc_images_before"], data["doc_images_after"] = before, _digests(DOC_IMAGES)
    return data


def _digests(folder):
    """{file name: sha256} of the PNG files in *folder*."""
    out = {}
    for name in sorted(os.listdir(folder)) if os.path.isdir(folder) else []:
        if name.endswith(".png"):
            with open(os.path.join(folder, name), "rb") as f:
                out[name] = hashlib.sha256(f.read()).hexdigest()
    return out


def _step(data, name):
    for s in data["steps"]:
        if s["step"] == name:
            return s
    failed = [s for s in data["steps"] if not s["ok"]]
    pytest.fail("step %r not reached; failed steps: %s" % (name, json.dumps(failed, indent=1)))


STEPS = ["workbench", "mesh object from a Part", "mesh task panel open",
         "hole pattern by Gui.Selection", "mesh with the hole pattern",
         "colour by quality and histogram", "quality colours off",
         "cancel keeps the last good mesh", "suggest patterns",
         "mesh with the accepted suggestion", "density preview", "geometry pattern row",
         "panel closed as one undo step",
         "pattern task panel by double-click", "undo and redo of a panel edit",
         "add pattern command, then cancel", "save, close, reopen",
         "toolbar commands on the reopened mesh", "deleting the mesh deletes its patterns",
         "a file made without the GUI gets its view providers"]


@needs_gui
@pytest.mark.parametrize("name", STEPS)
def test_step(scenario, name):
    s = _step(scenario, name)
    assert s["ok"], json.dumps(s, indent=1)


@needs_gui
def test_scenario_finished(scenario):
    assert scenario["finished"] and scenario["ok"] and scenario["returncode"] == 0, scenario["log"]


@needs_gui
def test_screenshots_written(scenario):
    for name in SHOT_NAMES:
        path = os.path.join(scenario["shots"], name)
        assert os.path.getsize(path) > 10000, path


@needs_gui
def test_a_test_run_leaves_the_documentation_pictures_alone(scenario):
    """The tracked pictures in docs/img are written only by 'make gui-images'."""
    if os.path.realpath(scenario["shots"]) == os.path.realpath(DOC_IMAGES):
        pytest.skip("this run refreshes docs/img (make gui-images)")
    assert os.path.realpath(scenario["shots"]) != os.path.realpath(DOC_IMAGES)
    assert scenario["doc_images_after"] == scenario["doc_images_before"]
