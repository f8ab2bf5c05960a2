# SPDX-License-Identifier: LGPL-2.1-or-later
"""FEM workbench helpers: a static CalculiX analysis on a FuzzyMesh mesh object."""
import os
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


def run_ccx(analysis):
    """Write the input, run CalculiX, load the results; return the result object."""
    from femtools import ccxtools
    solver = [m for m in analysis.Group if m.isDerivedFrom("Fem::FemSolverObjectPython")][0]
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
    fea.load_results()
    results = [m for m in analysis.Group if m.isDerivedFrom("Fem::FemResultObject")]
    if not results:
        raise FuzzyMeshError("CalculiX produced no result; see %s" % solver.WorkingDir)
    return results[-1]


def max_displacement(result):
    return max(result.DisplacementLengths)


def max_von_mises(result):
    return max(result.vonMises)
