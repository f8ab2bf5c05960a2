# SPDX-License-Identifier: LGPL-2.1-or-later
"""Issue 7, done-when 1: a simply supported square plate, all-quad quad8 shell mesh, CalculiX.

Plate 1000 x 1000 x 10 mm, E = 210000 MPa, nu = 0.3, uniform pressure q = 0.01 MPa.
Kirchhoff: w_max = 0.00406 q a^4 / D with D = E t^3 / (12 (1 - nu^2)), 2.11 mm.
Simply supported: z fixed on the four edges; in-plane, the tangential displacement of each
edge is fixed too (x on the edges y = 0, a; y on x = 0, a), which removes the rigid modes
without restraining the rotations the plate needs (w = 0 along an edge makes the slope
along it zero, so its tangential displacement is zero through the thickness anyway).
"""
import os
import shutil
import sys

import numpy as np
import pytest

if __name__ == "__main__":
    sys.path.insert(0, os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__)))))
    from freecad_fuzzymesh import freecad_env
    freecad_env.ensure()
FreeCAD = pytest.importorskip("FreeCAD")
import Part  # noqa: E402

from freecad_fuzzymesh import compat  # noqa: E402

pytestmark = pytest.mark.skipif(shutil.which("ccx") is None, reason="CalculiX (ccx) not installed")

A, T, E, NU, Q = 1000.0, 10.0, 210000.0, 0.3, 0.01
D = E * T ** 3 / (12 * (1 - NU ** 2))
W_KIRCHHOFF = 0.00406 * Q * A ** 4 / D


def plate_analysis(doc, spacing=100.0, order=2, quads=True):
    import ObjectsFem
    import freecad_fuzzymesh as fm
    from freecad_fuzzymesh import shell
    from freecad_fuzzymesh.fem import shellgroups
    from freecad_fuzzymesh.mesher import build_field
    part = doc.addObject("Part::Feature", "Plate")
    part.Shape = Part.makePlane(A, A)
    doc.recompute()
    mesh = shell.mesh_shell(part.Shape, build_field([fm.Uniform(spacing)]), order=order,
                            quads=quads, smoothing=5)
    analysis = ObjectsFem.makeAnalysis(doc, "Analysis")
    solver = compat.make_ccx_solver(doc, "CalculiXccxTools")
    import tempfile
    solver.WorkingDir = tempfile.mkdtemp(prefix="fuzzymesh_plate_")
    solver.AnalysisType = "static"
    solver.GeometricalNonlinearity = "linear"
    solver.SplitInputWriter = False
    analysis.addObject(solver)
    analysis.addObject(ObjectsFem.makeElementGeometry2D(doc, T, "Thickness"))
    mat = ObjectsFem.makeMaterialSolid(doc, "Material")
    m = mat.Material
    m["Name"] = "Steel"
    m["YoungsModulus"] = "%g MPa" % E
    m["PoissonRatio"] = "%g" % NU
    mat.Material = m
    analysis.addObject(mat)
    edges = part.Shape.Edges
    along_x = ["Edge%d" % (i + 1) for i, e in enumerate(edges)
               if abs(e.Vertexes[0].Y - e.Vertexes[-1].Y) < 1e-9]
    along_y = ["Edge%d" % (i + 1) for i, e in enumerate(edges) if "Edge%d" % (i + 1) not in along_x]
    sx = doc.addObject("Fem::ConstraintDisplacement", "SupportAlongX")
    sx.References = [(part, along_x)]
    compat.fix_displacement(sx, "xz")
    sy = doc.addObject("Fem::ConstraintDisplacement", "SupportAlongY")
    sy.References = [(part, along_y)]
    compat.fix_displacement(sy, "yz")
    analysis.addObject(sx)
    analysis.addObject(sy)
    prs = ObjectsFem.makeConstraintPressure(doc, "ConstraintPressure")
    prs.References = [(part, "Face1")]
    compat.set_pressure(prs, "%g MPa" % Q)
    analysis.addObject(prs)
    femmesh = mesh.to_femmesh()
    shellgroups.add_analysis_groups(femmesh, analysis, mesh, part.Shape)
    mobj = doc.addObject("Fem::FemMeshObject", "PlateMesh")
    mobj.FemMesh = femmesh
    analysis.addObject(mobj)
    doc.recompute()
    return analysis, mesh


def solve_plate(spacing=100.0, order=2, quads=True):
    from freecad_fuzzymesh.fem.analysis import run_ccx
    doc = FreeCAD.newDocument("plate")
    try:
        analysis, mesh = plate_analysis(doc, spacing, order, quads)
        res = run_ccx(analysis)
        w = max(abs(d.z) for d in res.DisplacementVectors)
        return w, mesh
    finally:
        FreeCAD.closeDocument(doc.Name)


def test_pressure_groups_for_shell_mesh():
    from freecad_fuzzymesh.fem import shellgroups
    doc = FreeCAD.newDocument("plategroups")
    try:
        analysis, mesh = plate_analysis(doc, spacing=250.0)
        fem = [m for m in analysis.Group if m.TypeId == "Fem::FemMeshObject"][0].FemMesh
        names = {fem.getGroupName(g): g for g in fem.Groups}
        g = names["ConstraintPressure_Faces"]
        assert fem.getGroupElementType(g) == "Face"
        assert len(fem.getGroupElements(g)) == len(mesh.elements)
        gx = names["SupportAlongX_Nodes"]
        ids = np.array(fem.getGroupElements(gx)) - 1
        y = mesh.nodes[ids, 1]
        assert np.all((np.abs(y) < 1e-6) | (np.abs(y - A) < 1e-6))
        # every node on the two edges, corner and mid-side nodes alike
        y_all = mesh.nodes[:, 1]
        on = np.nonzero((np.abs(y_all) < 1e-6) | (np.abs(y_all - A) < 1e-6))[0]
        assert set(on.tolist()) == set(ids.tolist())
        assert shellgroups.analysis_of(
            [m for m in analysis.Group if m.TypeId == "Fem::FemMeshObject"][0]) == analysis
    finally:
        FreeCAD.closeDocument(doc.Name)


def test_simply_supported_plate_matches_kirchhoff():
    w, mesh = solve_plate(60.0)
    assert mesh.element_type == "quad8"
    assert W_KIRCHHOFF == pytest.approx(2.11, abs=0.005)
    assert w == pytest.approx(W_KIRCHHOFF, rel=0.03), (w, W_KIRCHHOFF)


@pytest.mark.parametrize("etype, spacing, order, quads, rel", [
    ("tria6", 60.0, 2, False, 0.03),
    ("quad4", 40.0, 1, True, 0.03),
])
def test_other_shell_elements_match_kirchhoff(etype, spacing, order, quads, rel):
    w, mesh = solve_plate(spacing, order, quads)
    assert mesh.element_type == etype
    assert w == pytest.approx(W_KIRCHHOFF, rel=rel), (etype, w, W_KIRCHHOFF)


def test_quad_dominant_mixed_shell_matches_kirchhoff():
    """Quads and the left-over triangles both go to CalculiX (S4 and S3 in one shell
    section): every node of the mesh gets a result, and the plate deflects as the all-quad
    one does (within 3 %, as quad4 above)."""
    import glob
    from freecad_fuzzymesh.fem.analysis import run_ccx
    doc = FreeCAD.newDocument("platemixed")
    try:
        analysis, mesh = plate_analysis(doc, 40.0, 1, "dominant")
        fem = [m for m in analysis.Group if m.TypeId == "Fem::FemMeshObject"][0].FemMesh
        names = {fem.getGroupName(g): g for g in fem.Groups}
        loaded = fem.getGroupElements(names["ConstraintPressure_Faces"])
        assert len(loaded) == mesh.element_count == fem.FaceCount   # quads and triangles
        res = run_ccx(analysis)
        w = max(abs(d.z) for d in res.DisplacementVectors)
        n_result = len(res.NodeNumbers)
        solver = [m for m in analysis.Group if m.TypeId.startswith("Fem::FemSolver")][0]
        inp = open(glob.glob(os.path.join(solver.WorkingDir, "*.inp"))[0]).read()
    finally:
        FreeCAD.closeDocument(doc.Name)
    assert mesh.is_mixed and mesh.element_type == "quad4"
    assert "TYPE=S3" in inp and "TYPE=S4" in inp
    assert n_result == len(mesh.nodes)
    assert w == pytest.approx(W_KIRCHHOFF, rel=0.03), (w, W_KIRCHHOFF)


def test_tria3_shell_is_accepted():
    # CalculiX expands S3 into linear wedges, which lock in bending (about -80 % here at
    # h = 40 mm): the mesh is accepted and solved, the element is the limit
    w, mesh = solve_plate(60.0, 1, False)
    assert mesh.element_type == "tria3"
    assert 0 < w < W_KIRCHHOFF


# ------------------------------------------------------------------ curved shell, quad8
R_CYL, H_CYL, T_CYL, P_CYL = 100.0, 200.0, 2.0, 0.1


def quarter_shell():
    """A cylinder's side as four quarter faces (vertices where the supports go)."""
    V = FreeCAD.Vector
    faces = []
    for k in range(4):
        f = [f for f in Part.makeCylinder(R_CYL, H_CYL, V(), V(0, 0, 1), 90).Faces
             if type(f.Surface).__name__ == "Cylinder"][0]
        f.rotate(V(), V(0, 0, 1), 90 * k)
        faces.append(f)
    return Part.Shell(faces)


def solve_cylinder(spacing=25.0):
    """Internal pressure on an open-ended cylinder, all-quad quad8 mesh of its four faces.

    Membrane solution: hoop stress p R / t, radial displacement p R^2 / (E t), axial
    shortening nu p R H / (E t) at the free end.  Supports: z on the bottom edges, y at
    (+-R, 0, 0), x at (0, R, 0): no rigid mode left, the expansion is not restrained.
    """
    import tempfile
    import ObjectsFem
    import freecad_fuzzymesh as fm
    from freecad_fuzzymesh import shell
    from freecad_fuzzymesh.fem import shellgroups
    from freecad_fuzzymesh.fem.analysis import run_ccx
    from freecad_fuzzymesh.mesher import build_field
    doc = FreeCAD.newDocument("cylinder")
    try:
        part = doc.addObject("Part::Feature", "Tube")
        part.Shape = quarter_shell()
        doc.recompute()
        shape = part.Shape
        mesh = shell.mesh_shell(shape, build_field([fm.Uniform(spacing)]), order=2, quads=True)
        analysis = ObjectsFem.makeAnalysis(doc, "Analysis")
        solver = compat.make_ccx_solver(doc, "CalculiXccxTools")
        solver.WorkingDir = tempfile.mkdtemp(prefix="fuzzymesh_tube_")
        solver.AnalysisType = "static"
        solver.GeometricalNonlinearity = "linear"
        solver.SplitInputWriter = False
        analysis.addObject(solver)
        analysis.addObject(ObjectsFem.makeElementGeometry2D(doc, T_CYL, "Thickness"))
        mat = ObjectsFem.makeMaterialSolid(doc, "Material")
        m = mat.Material
        m["Name"] = "Steel"
        m["YoungsModulus"] = "%g MPa" % E
        m["PoissonRatio"] = "%g" % NU
        mat.Material = m
        analysis.addObject(mat)

        def vertex(x, y):
            return ["Vertex%d" % (i + 1) for i, v in enumerate(shape.Vertexes)
                    if abs(v.X - x) < 1e-6 and abs(v.Y - y) < 1e-6 and abs(v.Z) < 1e-6]
        bottom = ["Edge%d" % (i + 1) for i, e in enumerate(shape.Edges)
                  if abs(e.BoundBox.ZMax) < 1e-6]
        for name, refs, dof in (("Bottom", bottom, "z"),
                                ("AtXPlus", vertex(R_CYL, 0), "y"),
                                ("AtXMinus", vertex(-R_CYL, 0), "y"),
                                ("AtYPlus", vertex(0, R_CYL), "x")):
            c = doc.addObject("Fem::ConstraintDisplacement", name)
            c.References = [(part, refs)]
            compat.fix_displacement(c, dof)
            analysis.addObject(c)
        prs = ObjectsFem.makeConstraintPressure(doc, "ConstraintPressure")
        prs.References = [(part, ["Face%d" % (i + 1) for i in range(len(shape.Faces))])]
        compat.set_pressure(prs, "%g MPa" % P_CYL)
        analysis.addObject(prs)
        femmesh = mesh.to_femmesh()
        shellgroups.add_analysis_groups(femmesh, analysis, mesh, shape)
        mobj = doc.addObject("Fem::FemMeshObject", "TubeMesh")
        mobj.FemMesh = femmesh
        analysis.addObject(mobj)
        doc.recompute()
        res = run_ccx(analysis)
        ids = np.array(res.NodeNumbers) - 1
        u = np.array([[d.x, d.y, d.z] for d in res.DisplacementVectors])
        x = mesh.nodes[ids]
        ur = (u[:, 0] * x[:, 0] + u[:, 1] * x[:, 1]) / np.hypot(x[:, 0], x[:, 1])
        top = np.abs(x[:, 2] - H_CYL) < 1e-6
        return ur, u[top, 2], mesh
    finally:
        FreeCAD.closeDocument(doc.Name)


def test_cylinder_under_internal_pressure_matches_membrane_theory():
    ur, uz_top, mesh = solve_cylinder(25.0)
    ur_exact = P_CYL * R_CYL ** 2 / (E * T_CYL)
    uz_exact = -NU * P_CYL * R_CYL * H_CYL / (E * T_CYL)
    # the sign of a shell pressure follows FreeCAD's face normal convention: compare magnitudes
    assert np.abs(ur).mean() == pytest.approx(ur_exact, rel=0.02)
    assert np.abs(ur).max() == pytest.approx(ur_exact, rel=0.03)
    assert np.abs(uz_top).mean() == pytest.approx(abs(uz_exact), rel=0.03)


if __name__ == "__main__":
    # figures: /usr/bin/python3 tests/e2e/test_shell_ccx.py
    for h in (250.0, 100.0, 60.0, 40.0):
        w, mesh = solve_plate(h)
        print("spacing %5.0f mm: %5d nodes %4d %s  w_max %.4f mm  Kirchhoff %.4f mm  error %+.2f %%"
              % (h, len(mesh.nodes), len(mesh.elements), mesh.element_type, w, W_KIRCHHOFF,
                 100 * (w / W_KIRCHHOFF - 1)))
    ur, uz_top, mesh = solve_cylinder(25.0)
    ur_exact = P_CYL * R_CYL ** 2 / (E * T_CYL)
    print("tube: %d nodes %d %s  radial displacement mean %.4e max %.4e, membrane %.4e mm"
          % (len(mesh.nodes), len(mesh.elements), mesh.element_type, np.abs(ur).mean(),
             np.abs(ur).max(), ur_exact))
