# SPDX-License-Identifier: LGPL-2.1-or-later
"""FEM workbench helpers: a static CalculiX analysis on a FuzzyMesh mesh object."""
import os
import re
import tempfile

import FreeCAD

from .. import compat
from ..errors import FuzzyMeshError


def faces_where(shape, predicate):
    """Sub-element names ("Face3", ...) of the faces whose centre of mass satisfies predicate."""
    return ["Face%d" % (i + 1) for i, f in enumerate(shape.Faces) if predicate(f.CenterOfMass)]


def static_analysis(doc, part_obj, mesh_obj, fixed, force=None, force_faces=None,
                    force_direction_edge=None, pressure=None, pressure_faces=None,
                    youngs_modulus="210000 MPa", poisson_ratio="0.30", name="Analysis"):
    """An analysis with CalculiX (ccxtools), a solid material, a fixed constraint on the
    faces *fixed*, and a force or a pressure on other faces, each a quantity with units
    (``force="10 kN"``, ``pressure="1 MPa"``; a bare number is refused)."""
    import ObjectsFem
    analysis = ObjectsFem.makeAnalysis(doc, name)
    solver = compat.make_ccx_solver(doc, "CalculiXccxTools")
    solver.WorkingDir = tempfile.mkdtemp(prefix="fuzzymesh_ccx_")
    solver.AnalysisType = "static"
    solver.GeometricalNonlinearity = "linear"
    solver.SplitInputWriter = False
    analysis.addObject(solver)
    mat = ObjectsFem.makeMaterialSolid(doc, "Material")
    m = mat.Material
    m["Name"] = "Steel"
    m["YoungsModulus"] = youngs_modulus
    m["PoissonRatio"] = poisson_ratio
    m["Density"] = "7900 kg/m^3"
    mat.Material = m
    analysis.addObject(mat)
    fix = ObjectsFem.makeConstraintFixed(doc, "ConstraintFixed")
    fix.References = [(part_obj, fixed)]
    analysis.addObject(fix)
    if force is not None:
        con = ObjectsFem.makeConstraintForce(doc, "ConstraintForce")
        con.References = [(part_obj, force_faces)]
        compat.set_force(con, force)
        if force_direction_edge:
            con.Direction = (part_obj, [force_direction_edge])
        con.Reversed = False
        analysis.addObject(con)
    if pressure is not None:
        con = ObjectsFem.makeConstraintPressure(doc, "ConstraintPressure")
        con.References = [(part_obj, pressure_faces)]
        compat.set_pressure(con, pressure)
        analysis.addObject(con)
    analysis.addObject(mesh_obj)
    doc.recompute()
    return analysis


def nonpositive_jacobian_elements(mesh):
    """0-based indices of the elements of a FuzzyMesh Mesh whose Jacobian is not positive
    everywhere it is sampled: inverted straight elements, and second-order elements folded by
    their mid-side nodes (``core.quality.jacobian_ratios``).  FuzzyMesh's own check, the same on
    every FreeCAD line, whatever the solver reports."""
    import numpy as np
    from ..core import quality as cq
    el = mesh.corner_elements()
    if len(el) == 0:
        return np.zeros(0, dtype=np.int64)
    if mesh.is_solid:
        bad = ~(cq.tet_volumes(mesh.nodes, el) > 0)
    else:
        bad = ~(cq.scaled_jacobian(mesh.nodes, el) > 0)
    if mesh.element_type not in ("tetra4", "tria3", "quad4"):
        bad |= ~(cq.jacobian_ratios(mesh.nodes, mesh.elements, mesh.element_type).min(axis=1) > 0)
    return np.flatnonzero(bad)


def femmesh_element_ids(mesh, indices):
    """FemMesh ids of elements *indices* of *mesh* (``fem.femmesh.to_femmesh`` numbers a solid
    mesh's boundary faces first)."""
    offset = len(mesh.boundary) if mesh.is_solid and mesh.boundary is not None else 0
    return [int(i) + offset + 1 for i in indices]


def ccx_jacobian_elements(ccx_output):
    """Element ids CalculiX reports with a non-positive Jacobian determinant."""
    return sorted({int(m) for m in re.findall(r"nonpositive jacobian\s+determinant in element\s+(\d+)",
                                                ccx_output or "", flags=re.I)})


def _jacobian_failure(mesh_obj, ids, who):
    """Show the elements *ids* (FemMesh ids) in the quality colours and raise."""
    if FreeCAD.GuiUp and mesh_obj is not None and getattr(mesh_obj, "ViewObject", None):
        from ..gui import quality
        mesh = getattr(getattr(mesh_obj, "Proxy", None), "mesh", None)
        quality.colour_by_quality(mesh_obj, mesh, highlight=ids)
    shown = ", ".join(str(i) for i in ids[:10]) + (", ..." if len(ids) > 10 else "")
    raise FuzzyMeshError(
        "%s: %d element(s) of %s have a non-positive Jacobian (ids %s), shown red in the "
        "quality colours: re-mesh with a smaller spacing where they are, more smoothing, or "
        "first-order elements" % (who, len(ids), mesh_obj.Label if mesh_obj else "the mesh",
                                  shown))


def run_ccx(analysis):
    """Write the input, run CalculiX, load the results; return the result object.

    Elements with a non-positive Jacobian stop the run with an error that names them and
    shows them in FuzzyMesh's quality colours: found by FuzzyMesh's own check before CalculiX
    runs, or from CalculiX's report."""
    from femtools import ccxtools
    from ..app.meshobject import is_fuzzymesh
    solver = [m for m in analysis.Group if m.isDerivedFrom("Fem::FemSolverObjectPython")][0]
    for m in analysis.Group:
        mesh = getattr(getattr(m, "Proxy", None), "mesh", None) if is_fuzzymesh(m) else None
        if mesh is not None:
            bad = nonpositive_jacobian_elements(mesh)
            if len(bad):
                _jacobian_failure(m, femmesh_element_ids(mesh, bad), "FuzzyMesh's mesh check")
    fea = ccxtools.FemToolsCcx(analysis, solver)
    fea.update_objects()
    fea.setup_working_dir(solver.WorkingDir)
    fea.setup_ccx()
    message = fea.check_prerequisites()
    if message:
        raise FuzzyMeshError("the analysis is not ready for CalculiX: %s" % message)
    fea.write_inp_file()
    if not fea.inp_file_name or not os.path.exists(fea.inp_file_name):
        raise FuzzyMeshError("FreeCAD's CalculiX writer wrote no input file")
    fea.ccx_run()
    bad = ccx_jacobian_elements(getattr(fea, "ccx_stdout", ""))
    if bad:
        _jacobian_failure(getattr(fea, "mesh", None), bad, "CalculiX")
    fea.load_results()
    results = [m for m in analysis.Group if m.isDerivedFrom("Fem::FemResultObject")]
    if not results:
        raise FuzzyMeshError("CalculiX produced no result; see %s" % solver.WorkingDir)
    return results[-1]


def max_displacement(result):
    return max(result.DisplacementLengths)


def max_von_mises(result):
    return max(result.vonMises)
