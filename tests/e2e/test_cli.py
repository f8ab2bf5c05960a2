# SPDX-License-Identifier: LGPL-2.1-or-later
"""The command line: STEP from FreeCAD -> fuzzymesh -> .inp -> the real CalculiX; exit codes
and one-line reasons for bad input.

The bar is 100 x 20 x 10 mm with a 8 mm hole, clamped at x = 0 and pulled by 10 MPa on the
face at x = 100: its end moves about sigma L / E = 0.0048 mm (a little more with the hole).
"""
import os
import re
import shutil
import subprocess
import sys

import pytest

import FreeCAD
import Part

ROOT = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
CCX = shutil.which("ccx") or "/usr/bin/ccx"
E, SIGMA, L = 210000.0, 10.0, 100.0


def fuzzymesh(*args, cwd=None):
    env = dict(os.environ, PYTHONPATH=ROOT)
    return subprocess.run([sys.executable, "-m", "freecad_fuzzymesh", *args], cwd=cwd or ROOT,
                          env=env, capture_output=True, text=True, timeout=120)


def face_number(shape, predicate):
    hits = [i + 1 for i, f in enumerate(shape.Faces) if predicate(f.CenterOfMass)]
    assert len(hits) == 1, hits
    return hits[0]


@pytest.fixture(scope="module")
def bar_step(tmp_path_factory):
    d = tmp_path_factory.mktemp("cli")
    bar = Part.makeBox(L, 20, 10).cut(Part.makeCylinder(4, 10, FreeCAD.Vector(50, 10, 0)))
    path = str(d / "bar.step")
    bar.exportStep(path)
    return path


DECK = """\
*MATERIAL, NAME=Steel
*ELASTIC
{E}, 0.3
*SOLID SECTION, ELSET=Eall, MATERIAL=Steel
*STEP
*STATIC
*BOUNDARY
Fixed, 1, 3
*DLOAD
Load, P, {p}
*NODE PRINT, NSET=Load
U
*NODE FILE
U
*END STEP
"""


def solve_bar(step, spacing, workdir):
    """Mesh *step* with the CLI (tetra10, groups Fixed and Load), append the deck, run the
    real CalculiX; return (mean u_x of the loaded face, the .inp text before the deck)."""
    shape = Part.read(step)
    fixed = face_number(shape, lambda c: abs(c.x) < 1e-6)
    loaded = face_number(shape, lambda c: abs(c.x - L) < 1e-6)
    inp = os.path.join(str(workdir), "bar.inp")
    r = fuzzymesh("mesh", step, "--spacing", str(spacing), "--order", "2",
                  "--group", "Fixed=Face%d" % fixed, "--group", "Load=Face%d" % loaded,
                  "-o", inp)
    assert r.returncode == 0, r.stderr
    assert "wrote" in r.stderr and r.stdout == ""
    text = open(inp).read()
    with open(inp, "a") as f:
        f.write(DECK.format(E=E, p=-SIGMA))          # negative pressure: tension
    run = subprocess.run([CCX, "bar"], cwd=str(workdir), capture_output=True, text=True,
                         timeout=120)
    assert run.returncode == 0 and "Job finished" in run.stdout, run.stdout[-2000:]
    assert os.path.exists(os.path.join(str(workdir), "bar.frd"))
    dat = open(os.path.join(str(workdir), "bar.dat")).read()
    rows = re.findall(r"^\s*\d+\s+(\S+)\s+(\S+)\s+(\S+)\s*$", dat, re.M)
    ux = [float(a) for a, _, _ in rows]
    assert len(ux) > 10
    return sum(ux) / len(ux), text


def test_plain_bar_stretches_by_sigma_l_over_e(tmp_path):
    """Uniform tension, which tetra10 (C3D10) reproduces exactly: the mean end displacement
    is sigma L / E within 1 % (the clamped end, where the bar cannot contract sideways,
    stiffens it by about 0.5 %)."""
    step = str(tmp_path / "plain.step")
    Part.makeBox(L, 20, 10).exportStep(step)
    mean, _ = solve_bar(step, 4, tmp_path)
    ref = SIGMA * L / E
    print("plain bar: mean u_x %.5g mm, sigma L / E %.5g mm" % (mean, ref))
    assert mean == pytest.approx(ref, rel=0.01)


def test_step_to_inp_solved_by_calculix(bar_step, tmp_path):
    """The bar with a hole through the CLI and CalculiX.  The hole makes it softer than the
    plain bar (about 8 % here), and tetra10 at the 4 mm spacing is within 1 % of the same
    bar meshed twice as fine (a converged answer is within 1 % of both)."""
    mean, text = solve_bar(bar_step, 4, tmp_path)
    assert "TYPE=C3D10" in text and "*NSET, NSET=Fixed" in text
    assert "*SURFACE, NAME=Load, TYPE=ELEMENT" in text
    fine, _ = solve_bar(bar_step, 2, tmp_path)
    ref = SIGMA * L / E
    print("bar with a hole: mean u_x %.5g mm (spacing 4), %.5g mm (spacing 2), sigma L / E "
          "%.5g mm" % (mean, fine, ref))
    assert mean > 1.02 * ref
    assert mean == pytest.approx(fine, rel=0.01)


def one_line(err):
    lines = [x for x in err.splitlines() if x.strip()]
    assert len(lines) == 1, err
    return lines[0]


def test_missing_file_exit_3(tmp_path):
    path = str(tmp_path / "nowhere.step")
    r = fuzzymesh("mesh", path, "--spacing", "4", "-o", str(tmp_path / "x.inp"))
    assert r.returncode == 3
    line = one_line(r.stderr)
    assert path in line and "no such file" in line
    assert "Traceback" not in r.stderr


def test_unreadable_file_exit_3(tmp_path):
    path = str(tmp_path / "junk.step")
    with open(path, "w") as f:
        f.write("this is not a STEP file\n")
    r = fuzzymesh("mesh", path, "--spacing", "4", "-o", str(tmp_path / "x.inp"))
    assert r.returncode == 3
    line = one_line(r.stderr)
    assert path in line and "cannot read it as STEP" in line


def test_empty_file_exit_3(tmp_path):
    path = str(tmp_path / "empty.brep")
    open(path, "w").close()
    r = fuzzymesh("mesh", path, "--spacing", "4", "-o", str(tmp_path / "x.inp"))
    assert r.returncode == 3 and "empty" in one_line(r.stderr)


def test_no_solid_for_kind_solid_exit_3(tmp_path):
    path = str(tmp_path / "sheet.step")
    Part.makePlane(40, 20).exportStep(path)
    r = fuzzymesh("mesh", path, "--spacing", "4", "--kind", "solid",
                  "-o", str(tmp_path / "x.inp"))
    assert r.returncode == 3
    line = one_line(r.stderr)
    assert path in line and "no solid" in line and "--kind shell" in line


def test_usage_and_output_errors(bar_step, tmp_path):
    r = fuzzymesh("mesh", bar_step, "-o", str(tmp_path / "x.inp"))       # no spacing
    assert r.returncode == 2 and "--spacing" in one_line(r.stderr)
    r = fuzzymesh("mesh", bar_step, "--spacing", "-1", "-o", str(tmp_path / "x.inp"))
    assert r.returncode == 2 and "--spacing" in one_line(r.stderr)
    r = fuzzymesh("mesh", bar_step, "--spacing", "4", "-o", str(tmp_path / "x.docx"))
    assert r.returncode == 2 and "unknown output type" in one_line(r.stderr)
    out = str(tmp_path / "no" / "such" / "folder" / "x.inp")
    r = fuzzymesh("mesh", bar_step, "--spacing", "4", "-o", out)
    assert r.returncode == 5 and "does not exist" in one_line(r.stderr)
    r = fuzzymesh("mesh", bar_step, "--spacing", "4", "--group", "G=Face99",
                  "-q", "-o", str(tmp_path / "x.inp"))
    assert r.returncode == 3 and "Face99" in one_line(r.stderr)


def test_help_documents_exit_codes():
    r = fuzzymesh("mesh", "--help")
    assert r.returncode == 0
    for code in ("0", "2", "3", "4", "5"):
        assert re.search(r"^\s+%s\s+\S" % code, r.stdout, re.M), code


def test_exports_and_fcstd_round_trip(bar_step, tmp_path):
    """Every FEM format through FreeCAD's writers reads back with the same counts; the .FCStd
    holds the Part object and a FuzzyMesh mesh object with the named groups."""
    import Fem
    counts = {}
    for ext in (".unv", ".vtk", ".med", ".FCStd"):
        out = str(tmp_path / ("bar" + ext))
        r = fuzzymesh("mesh", bar_step, "--spacing", "8", "--order", "1", "-q",
                      "--group", "End=Face1", "-o", out)
        assert r.returncode == 0, r.stderr
        if ext == ".FCStd":
            doc = FreeCAD.openDocument(out)
            try:
                kinds = {o.Name: o.TypeId for o in doc.Objects}
                assert kinds["Part"] == "Part::Feature"
                fem = doc.getObject("FuzzyMesh")
                assert fem.Proxy.Type == "FuzzyMesh::MeshObject" and fem.Shape.Name == "Part"
                fm = fem.FemMesh
                names = [fm.getGroupName(g) for g in fm.Groups]
                assert "End_Nodes" in names and "End_Faces" in names
                counts[ext] = (fm.NodeCount, fm.VolumeCount)
            finally:
                FreeCAD.closeDocument(doc.Name)
        else:
            fm = Fem.read(out)
            counts[ext] = (fm.NodeCount, fm.VolumeCount)
    assert len(set(counts.values())) == 1 and list(counts.values())[0][1] > 0, counts


def test_shell_surface_export(tmp_path):
    path = str(tmp_path / "sphere.step")
    Part.makeSphere(10).exportStep(path)
    out = str(tmp_path / "sphere.obj")
    r = fuzzymesh("mesh", path, "--kind", "shell", "--quads", "--spacing", "3", "-q", "-o", out)
    assert r.returncode == 0, r.stderr
    faces = [x for x in open(out) if x.startswith("f ")]
    assert faces and all(len(x.split()) == 5 for x in faces)        # all quads


def test_fcstd_input_patterns_and_groups(tmp_path):
    """An FCStd input (the visible Cut, not its hidden Box), patterns from JSON anchored on
    sub-element names, and the groups the patterns give."""
    import json
    doc = FreeCAD.newDocument("cli_in")
    box = doc.addObject("Part::Box", "Box")
    box.Length, box.Width, box.Height = 40, 20, 10
    cyl = doc.addObject("Part::Cylinder", "Cyl")
    cyl.Radius, cyl.Height = 4, 10
    cyl.Placement.Base = FreeCAD.Vector(20, 10, 0)
    cut = doc.addObject("Part::Cut", "Cut")
    cut.Base, cut.Tool = box, cyl
    doc.recompute()
    box.Visibility = cyl.Visibility = False
    rim = [i + 1 for i, e in enumerate(cut.Shape.Edges) if hasattr(e.Curve, "Radius")][0]
    src = str(tmp_path / "part.FCStd")
    doc.saveAs(src)
    FreeCAD.closeDocument(doc.Name)
    pats = str(tmp_path / "patterns.json")
    with open(pats, "w") as f:
        json.dump([{"type": "Hole", "anchor": "Edge%d" % rim, "spacing": 1.0, "extent": 6,
                    "depth": 10},
                   {"type": "Corner", "anchor": [0, 0, 10], "spacing": 1.0, "extent": 4}], f)
    out = str(tmp_path / "part.inp")
    r = fuzzymesh("mesh", src, "--spacing", "5", "--order", "1", "--patterns", pats, "-o", out)
    assert r.returncode == 0, r.stderr
    assert "part.FCStd:Cut" in r.stderr and "groups Hole1" in r.stderr
    text = open(out).read()
    assert "*NSET, NSET=Hole1" in text and "*SURFACE, NAME=Hole1" in text
    n_fine = int(re.search(r"wrote .*?: (\d+) nodes", r.stderr).group(1))
    r = fuzzymesh("mesh", src, "--spacing", "5", "--order", "1", "--object", "Box", "-o", out)
    assert r.returncode == 0, r.stderr
    assert "part.FCStd:Box" in r.stderr
    n_box = int(re.search(r"wrote .*?: (\d+) nodes", r.stderr).group(1))
    assert n_fine > 2 * n_box
    bad = str(tmp_path / "bad.json")
    with open(bad, "w") as f:
        json.dump([{"type": "Hole", "anchor": "Edge1", "spacing": 1.0, "extent": 6}], f)
    r = fuzzymesh("mesh", src, "--spacing", "5", "--patterns", bad, "-o", out)
    assert r.returncode == 3
    line = one_line(r.stderr)
    assert "bad.json" in line and "pattern 1 (Hole)" in line and "circular" in line
    r = fuzzymesh("mesh", src, "--spacing", "5", "--object", "Nope", "-o", out)
    assert r.returncode == 3 and "Nope" in one_line(r.stderr)


def test_shell_target_nodes(tmp_path):
    """--target-nodes works for shells as docs/cli.md promises: alone (it picks the base
    spacing too) and beside --spacing, within 5 %."""
    path = str(tmp_path / "sheet.step")
    Part.makePlane(60, 40).cut(Part.makeCylinder(6, 2, FreeCAD.Vector(30, 20, -1))).exportStep(path)
    out = str(tmp_path / "sheet.inp")
    for extra in ([], ["--spacing", "8"]):
        r = fuzzymesh("mesh", path, "--kind", "shell", "--order", "1", "--target-nodes", "1500",
                      *extra, "-o", out)
        assert r.returncode == 0, r.stderr
        n = int(re.search(r"wrote .*?: (\d+) nodes", r.stderr).group(1))
        assert abs(n / 1500.0 - 1) <= 0.05, (extra, n)
        assert "TYPE=S3" in open(out).read()


def test_iges_faces_make_a_solid_and_info_lists_them(tmp_path):
    """IGES carries faces, not solids: for --kind solid the CLI sews them into one.  (A
    cylinder comes back from FreeCAD's IGES as a surface of revolution whose seam does not
    sew, so the block has a square hole.)"""
    path = str(tmp_path / "block.igs")
    Part.makeBox(30, 20, 10).cut(Part.makeBox(6, 6, 10, FreeCAD.Vector(12, 7, 0))).exportIges(path)
    assert not Part.read(path).Solids
    out = str(tmp_path / "block.inp")
    r = fuzzymesh("mesh", path, "--spacing", "5", "--order", "1", "-q", "-o", out)
    assert r.returncode == 0, r.stderr
    assert "TYPE=C3D4" in open(out).read()
    r = fuzzymesh("info", path)
    assert r.returncode == 0, r.stderr
    assert re.search(r"^Face10\s+Plane\s+area 60\s", r.stdout, re.M), r.stdout
    assert re.search(r"^Edge\d+\s+Line\s+length 6$", r.stdout, re.M), r.stdout


def test_suggest_adds_a_hole_pattern(bar_step, tmp_path):
    out = str(tmp_path / "bar.inp")
    # (without the geometry's pattern, which refines the hole on its own already)
    r = fuzzymesh("mesh", bar_step, "--spacing", "6", "--order", "1", "--no-feature-size",
                  "-o", out)
    assert r.returncode == 0, r.stderr
    plain = int(re.search(r"wrote .*?: (\d+) nodes", r.stderr).group(1))
    r = fuzzymesh("mesh", bar_step, "--spacing", "6", "--order", "1", "--suggest",
                  "--no-feature-size", "-o", out)
    assert r.returncode == 0, r.stderr
    assert re.search(r"suggested Hole on Face\d+", r.stderr), r.stderr
    assert int(re.search(r"wrote .*?: (\d+) nodes", r.stderr).group(1)) > 1.5 * plain
    assert "*NSET, NSET=Hole1" in open(out).read()
    r = fuzzymesh("mesh", bar_step, "--spacing", "6", "--kind", "shell", "--suggest", "-o", out)
    assert r.returncode == 2 and "--suggest" in one_line(r.stderr)


def test_patterns_file_faults_exit_3(bar_step, tmp_path):
    cases = {"bad.json": ("{not json", "not valid JSON"),
             "key.json": ('[{"type": "Hole", "anchor": "Edge1", "spacing": 1, "extent": 5, '
                          '"radius": 3}]', "unknown key radius"),
             "type.json": ('[{"type": "Blob", "spacing": 1}]', "Blob"),
             "ref.json": ('[{"type": "Corner", "anchor": "Vertex99", "spacing": 1, '
                          '"extent": 5}]', "no Vertex99")}
    for name, (text, want) in cases.items():
        path = str(tmp_path / name)
        with open(path, "w") as f:
            f.write(text)
        r = fuzzymesh("mesh", bar_step, "--spacing", "5", "--patterns", path,
                      "-o", str(tmp_path / "x.inp"))
        assert r.returncode == 3, (name, r.stderr)
        line = one_line(r.stderr)
        assert name in line and want in line, line


def test_geometry_pattern_options(tmp_path):
    """--no-feature-size, --layers, --per-radian: a 1 mm plate meshed at 5 mm gets layers
    through its thickness unless the geometry's pattern is left out; the .FCStd keeps the
    settings as the mesh object's Geometry properties."""
    import Fem
    path = str(tmp_path / "plate.step")
    Part.makeBox(40, 30, 1.0).exportStep(path)
    counts = {}
    for name, opts in (("on", []), ("off", ["--no-feature-size"]),
                       ("three", ["--layers", "3", "--per-radian", "1.5"])):
        out = str(tmp_path / ("plate_%s.unv" % name))
        r = fuzzymesh("mesh", path, "--spacing", "5", "--order", "1", "-q", *opts, "-o", out)
        assert r.returncode == 0, r.stderr
        counts[name] = Fem.read(out).NodeCount
    assert counts["off"] < counts["on"] < counts["three"]
    out = str(tmp_path / "plate.FCStd")
    r = fuzzymesh("mesh", path, "--spacing", "5", "--order", "1", "-q", "--layers", "3",
                  "-o", out)
    assert r.returncode == 0, r.stderr
    doc = FreeCAD.openDocument(out)
    try:
        obj = doc.getObject("FuzzyMesh")
        assert obj.FeatureSize and obj.FeatureLayers == 3
    finally:
        FreeCAD.closeDocument(doc.Name)
    r = fuzzymesh("mesh", path, "--spacing", "5", "--no-feature-size", "--layers", "3",
                  "-o", str(tmp_path / "x.inp"))
    assert r.returncode == 2 and "--no-feature-size" in one_line(r.stderr)
    r = fuzzymesh("mesh", path, "--spacing", "5", "--layers", "0", "-o", str(tmp_path / "x.inp"))
    assert r.returncode == 2 and "--layers" in one_line(r.stderr)
    r = fuzzymesh("mesh", "--help")
    assert "--no-feature-size" in r.stdout and "--per-radian" in r.stdout
