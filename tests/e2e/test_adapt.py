# SPDX-License-Identifier: LGPL-2.1-or-later
"""The error estimate of a real CalculiX result and the adaptive loop, in a real FreeCAD
document: a bar in uniform tension (the indicator vanishes), a plate with a hole (the
estimate falls at the element order's rate; the loop refines it), cancelling, saving and
re-applying, and the errors a user meets."""
import os
import shutil

import numpy as np
import pytest

import FreeCAD
import Part

import freecad_fuzzymesh as fm
from freecad_fuzzymesh.app import patternobject as po
from freecad_fuzzymesh.errors import InputError
from freecad_fuzzymesh.fem import analysis as an

pytestmark = pytest.mark.skipif(not (shutil.which("ccx") or os.path.exists("/usr/bin/ccx")),
                                reason="CalculiX (ccx) is not installed")

# a quarter of a plate with a hole in its middle, half its thickness (three symmetry planes)
L, H, T, R = 20.0, 10.0, 5.0, 3.0


@pytest.fixture
def doc():
    d = FreeCAD.newDocument("adapt")
    name = d.Name
    yield d
    if name in FreeCAD.listDocuments():
        FreeCAD.closeDocument(name)


def symmetric_analysis(doc, shape, spacing, order, pressure="10 MPa", feature_size=True):
    """Tension on x = L, symmetry on x = 0, y = 0 and z = 0."""
    part = doc.addObject("Part::Feature", "Part")
    part.Shape = shape
    doc.recompute()
    mesh = fm.make_mesh(doc, part, [fm.Uniform(spacing)], order=order,
                        feature_size=feature_size)
    doc.recompute()
    end = an.faces_where(part.Shape, lambda c: abs(c.x - shape.BoundBox.XMax) < 1e-9)
    a = an.static_analysis(doc, part, mesh, fixed=None, pressure=pressure, pressure_faces=end)
    doc.ConstraintPressure.Reversed = True          # pulling
    for k, name in enumerate("xyz"):
        faces = an.faces_where(part.Shape, lambda c, k=k: abs(c[k]) < 1e-9)
        an.add_displacement(a, part, faces, name, "Sym" + name.upper())
    doc.recompute()
    return part, mesh, a


def plate():
    return Part.makeBox(L, H, T).cut(Part.makeCylinder(R, T)).Solids[0]


@pytest.mark.parametrize("order", [1, 2])
def test_uniform_tension_gives_a_zero_indicator(doc, order):
    """The exact solution is linear, the elements reproduce it, the recovery too: what is
    left is the .frd's six significant digits."""
    part, mesh, a = symmetric_analysis(doc, Part.makeBox(20, 10, 5), 3.0, order)
    an.run_ccx(a)
    est = fm.estimate_error(a)
    assert est.energy_norm > 0
    assert est.relative < 2e-5, est.summary()
    # a stress state of 10 MPa along x, recovered as such
    assert np.allclose(est.recovered[:, 0], 10.0, rtol=1e-4)


@pytest.mark.parametrize("order,sizes,theory", [(1, (1.0, 0.7, 0.5), 1 / 3),
                                                (2, (2.0, 1.4, 1.0), 2 / 3)])
def test_estimate_falls_at_the_rate_of_the_element_order(doc, order, sizes, theory):
    """Uniform refinement of a smooth problem: eta ~ h^p ~ N^(-p/3).  Uniform means without
    the geometry's pattern, which refines the hole more at the coarse sizes than at the fine
    ones and so flattens the slope (tetra10: -0.32 with it)."""
    rows = []
    for h in sizes:
        for o in list(doc.Objects):
            doc.removeObject(o.Name)
        part, mesh, a = symmetric_analysis(doc, plate(), h, order, feature_size=False)
        an.run_ccx(a)
        est = fm.estimate_error(a)
        rows.append((est.dofs, est.relative))
    N, eta = np.array(rows).T
    assert (np.diff(eta) < 0).all(), rows
    slope = np.polyfit(np.log(N), np.log(eta), 1)[0]
    assert abs(slope + theory) < 0.15, (slope, rows)


def test_adapt_refines_where_the_error_is_and_saves_the_pattern(doc, tmp_path):
    part, mesh, a = symmetric_analysis(doc, plate(), 2.5, 2)
    seen = []
    h = fm.adapt(a, target_error=0.01, max_steps=2, quantity="max_von_mises",
                 progress=lambda f, t: seen.append((f, t)) or True)
    assert len(h) >= 2 and h[0]["step"] == 0
    assert h[-1]["error"] < h[0]["error"]
    assert all(r["dofs"] == 3 * r["nodes"] for r in h)
    assert all(r["t_solve"] > 0 and r["t_estimate"] > 0 for r in h[1:])
    assert seen and all(0.0 <= f <= 1.0 for f, _ in seen)
    assert h.reason
    # the mesh object holds the last mesh, the analysis its result, the child its estimate
    assert mesh.FemMesh.NodeCount == h[-1]["nodes"]
    results = [o for o in a.Group if o.isDerivedFrom("Fem::FemResultObject")]
    assert len(results) == 1
    est = fm.estimate_error(a)
    assert est.relative == pytest.approx(h[-1]["error"])
    kids = [o for o in mesh.Group if po.is_pattern(o) and o.PatternType == "ResultRefinement"]
    assert len(kids) == 1
    # finer at the hole than at the far end
    m = mesh.Proxy.mesh
    c = m.nodes[m.elements[:, :4]].mean(axis=1)
    size = fe_size(m)
    near = np.hypot(c[:, 0], c[:, 1]) < R + 1.0
    far = c[:, 0] > L - 4.0
    assert size[near].mean() < 0.8 * size[far].mean()
    # saved with the document, re-applied after reopening
    path = str(tmp_path / "adapted.FCStd")
    name = mesh.Name
    doc.saveAs(path)
    FreeCAD.closeDocument(doc.Name)
    d2 = FreeCAD.openDocument(path)
    try:
        m2 = d2.getObject(name)
        p = [o for o in m2.Group if po.is_pattern(o)][0]
        pattern = po.to_pattern(p)
        assert isinstance(pattern, fm.ResultRefinement)
        m2.touch()
        d2.recompute()
        assert m2.Status.startswith("ok"), m2.Status
        assert abs(m2.FemMesh.NodeCount / h[-1]["nodes"] - 1) < 0.05
    finally:
        FreeCAD.closeDocument(d2.Name)


def fe_size(mesh):
    from freecad_fuzzymesh.core import fe
    return fe.mean_edge_lengths(mesh.nodes, mesh.elements)


def test_cancel_keeps_the_last_solved_mesh_and_result(doc):
    part, mesh, a = symmetric_analysis(doc, plate(), 2.5, 1)

    def stop_in_step_one_solve(fraction, text):
        return not ("step 1" in text and "solving" in text)
    h = fm.adapt(a, target_error=0.001, max_steps=3, progress=stop_in_step_one_solve)
    assert h.cancelled and "cancelled" in h.reason
    assert len(h) == 1
    assert mesh.FemMesh.NodeCount == h[0]["nodes"]
    est = fm.estimate_error(a)                    # the result is on the kept mesh
    assert est.relative == pytest.approx(h[0]["error"])
    assert not [o for o in mesh.Group if po.is_pattern(o)]
    # cancelled while meshing step 1: nothing changes either
    h = fm.adapt(a, target_error=0.001, max_steps=3,
                 progress=lambda f, t: not ("step 1" in t and "meshing" in t))
    assert h.cancelled and len(h) == 1 and mesh.FemMesh.NodeCount == h[0]["nodes"]


def test_errors_name_the_problem_and_the_fix(doc):
    part, mesh, a = symmetric_analysis(doc, plate(), 3.0, 1)
    with pytest.raises(InputError, match="no result: run the CalculiX solver"):
        fm.estimate_error(a)
    an.run_ccx(a)
    # a result of another mesh
    mesh.BaseSpacing = 2.0
    doc.recompute()
    with pytest.raises(InputError, match="another mesh"):
        fm.estimate_error(a)
    with pytest.raises(InputError, match="target_error"):
        fm.adapt(a, target_error=2.0)
    # no material
    doc.removeObject("Material")
    with pytest.raises(InputError, match="no material"):
        fm.adapt(a)
    with pytest.raises(InputError, match="FEM analysis"):
        fm.estimate_error(part)


def test_a_shell_mesh_is_refused_with_the_reason(doc):
    part = doc.addObject("Part::Feature", "Sheet")
    part.Shape = Part.makePlane(20, 10)
    doc.recompute()
    mesh = fm.make_mesh(doc, part, [fm.Uniform(3.0)], kind="shell", order=1)
    doc.recompute()
    import ObjectsFem
    a = ObjectsFem.makeAnalysis(doc, "Analysis")
    a.addObject(mesh)
    mat = ObjectsFem.makeMaterialSolid(doc, "Material")
    a.addObject(mat)
    with pytest.raises(InputError, match="rotations"):
        fm.estimate_error(a)
    with pytest.raises(InputError, match="shell"):
        fm.adapt(a)


def test_cli_adapt_headless(doc, tmp_path):
    import json
    import subprocess
    import sys
    root = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
    symmetric_analysis(doc, plate(), 2.5, 1)
    src = str(tmp_path / "plate.FCStd")
    doc.saveAs(src)
    out, hist = str(tmp_path / "plate_out.FCStd"), str(tmp_path / "history.json")
    env = dict(os.environ, PYTHONPATH=root)
    res = subprocess.run([sys.executable, "-m", "freecad_fuzzymesh", "adapt", src,
                          "--target-error", "0.02", "--max-steps", "2", "--quantity",
                          "displacement:20,5,2.5", "-o", out, "--history", hist],
                         env=env, capture_output=True, text=True, timeout=300)
    assert res.returncode == 0, res.stderr[-2000:]
    lines = res.stdout.strip().splitlines()
    assert lines[0].startswith("step") and len(lines) >= 3, res.stdout
    assert "ccx_elset" not in res.stdout            # FreeCAD's writer prints go to stderr
    data = json.load(open(hist))
    rows = data["history"]
    assert rows[-1]["error"] < rows[0]["error"] and rows[0]["quantity"] > 0
    assert os.path.getsize(out) > 0 and os.path.exists(src)
    d2 = FreeCAD.openDocument(out)
    try:
        m = [o for o in d2.Objects if o.isDerivedFrom("Fem::FemMeshObject")
             and getattr(getattr(o, "Proxy", None), "Type", "") == "FuzzyMesh::MeshObject"][0]
        assert m.FemMesh.NodeCount == rows[-1]["nodes"]
    finally:
        FreeCAD.closeDocument(d2.Name)
    # a document without an analysis: exit code 3 and the reason
    bare = FreeCAD.newDocument("bare")
    bare.addObject("Part::Feature", "Box").Shape = Part.makeBox(1, 1, 1)
    bare_path = str(tmp_path / "bare.FCStd")
    bare.saveAs(bare_path)
    FreeCAD.closeDocument(bare.Name)
    res = subprocess.run([sys.executable, "-m", "freecad_fuzzymesh", "adapt", bare_path],
                         env=env, capture_output=True, text=True, timeout=120)
    assert res.returncode == 3 and "no FEM analysis" in res.stderr, res.stderr


def test_the_readme_adapt_example_runs(doc):
    """The README's adaptive-loop example, on the plate's analysis, as written."""
    import re
    root = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
    text = open(os.path.join(root, "README.md"), encoding="utf-8").read()
    section = text.split("## Adaptive meshing from CalculiX results", 1)[1]
    code = re.search(r"```python\n(.*?)```", section, re.S).group(1)
    part, mesh, a = symmetric_analysis(doc, plate(), 2.5, 2)
    env = {"fm": fm, "analysis": a}
    exec(compile(code, "README.md", "exec"), env)
    h = env["history"]
    assert len(h) >= 1 and h[-1]["error"] <= 0.05 and h.converged, h.table()
    assert h[-1]["quantity"] > 10.0          # the peak von Mises over the 10 MPa tension
