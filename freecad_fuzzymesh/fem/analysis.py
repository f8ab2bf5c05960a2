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
    faces *fixed* (None: none; add supports with ``add_displacement``), and a force or a
    pressure on other faces, each a quantity with units (``force="10 kN"``,
    ``pressure="1 MPa"``; a bare number is refused)."""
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
    if fixed:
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


def add_displacement(analysis, part_obj, subs, dofs, name="ConstraintDisplacement"):
    """A displacement constraint holding the translations *dofs* ("x", "yz", ...) of the
    sub-elements *subs* ("Face3", "Vertex2", ...) at zero: a symmetry plane, a support."""
    import ObjectsFem
    doc = analysis.Document
    con = ObjectsFem.makeConstraintDisplacement(doc, name)
    con.References = [(part_obj, list(subs))]
    compat.fix_displacement(con, dofs)
    analysis.addObject(con)
    return con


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


class CcxJob:
    """One CalculiX run of *analysis* in steps, so that a caller can wait for it or poll it:
    ``prepare()`` (the input file, in the thread that owns the document), ``start()`` (the
    ccx process), ``poll()`` / ``wait()`` / ``kill()``, ``finish()`` (the results loaded into
    the analysis; returns the result object).

    Elements with a non-positive Jacobian stop the run with an error that names them and
    shows them in FuzzyMesh's quality colours: found by FuzzyMesh's own check before CalculiX
    runs, or from CalculiX's report."""

    def __init__(self, analysis):
        self.analysis = analysis
        self.process = None
        self.fea = None
        self.log_path = None
        self.t0 = None
        self.seconds = 0.0

    def prepare(self):
        from femtools import ccxtools
        from ..app.meshobject import is_fuzzymesh
        analysis = self.analysis
        solvers = [m for m in analysis.Group if m.isDerivedFrom("Fem::FemSolverObjectPython")]
        if not solvers:
            raise FuzzyMeshError("the analysis %s has no solver: add a CalculiX solver (ccxtools)"
                                 % analysis.Label)
        solver = solvers[0]
        for m in analysis.Group:
            mesh = getattr(getattr(m, "Proxy", None), "mesh", None) if is_fuzzymesh(m) else None
            if mesh is not None:
                bad = nonpositive_jacobian_elements(mesh)
                if len(bad):
                    _jacobian_failure(m, femmesh_element_ids(mesh, bad), "FuzzyMesh's mesh check")
        fea = ccxtools.FemToolsCcx(analysis, solver)
        fea.update_objects()
        folder = solver.WorkingDir
        if not folder or not os.path.isdir(folder):
            # a document saved elsewhere: its temporary folder is gone
            folder = tempfile.mkdtemp(prefix="fuzzymesh_ccx_")
        fea.setup_working_dir(folder)
        fea.setup_ccx()
        message = fea.check_prerequisites()
        if message:
            raise FuzzyMeshError("the analysis is not ready for CalculiX: %s" % message)
        fea.write_inp_file()
        if not fea.inp_file_name or not os.path.exists(fea.inp_file_name):
            raise FuzzyMeshError("FreeCAD's CalculiX writer wrote no input file")
        if not getattr(fea, "ccx_binary", None):
            raise FuzzyMeshError("CalculiX (ccx) was not found: install it (Debian: apt install "
                                 "calculix-ccx) or set its path in FreeCAD's FEM preferences")
        self.fea = fea
        return self

    def start(self):
        import subprocess
        fea = self.fea
        folder, name = os.path.split(os.path.splitext(fea.inp_file_name)[0])
        env = dict(os.environ)
        if "OMP_NUM_THREADS" not in env:
            n = FreeCAD.ParamGet("User parameter:BaseApp/Preferences/Mod/Fem/Ccx").GetInt(
                "AnalysisNumCPUs", 1)
            env["OMP_NUM_THREADS"] = str(n if n > 1 else (os.cpu_count() or 1))
        self.log_path = os.path.join(folder, name + "_ccx_output.txt")
        self._log = open(self.log_path, "w")
        import time
        self.t0 = time.perf_counter()
        try:
            self.process = subprocess.Popen([fea.ccx_binary, "-i", name], cwd=folder, env=env,
                                            stdout=self._log, stderr=subprocess.STDOUT)
        except OSError as exc:
            self._log.close()
            raise FuzzyMeshError("CalculiX (%s) could not be started: %s"
                                 % (fea.ccx_binary, exc)) from exc
        return self

    def poll(self):
        """True once the ccx process has ended."""
        return self.process is not None and self.process.poll() is not None

    def wait(self, timeout=None):
        self.process.wait(timeout)

    def kill(self):
        if self.process is not None and self.process.poll() is None:
            self.process.kill()
            self.process.wait()
        self._close_log()

    def _close_log(self):
        log = getattr(self, "_log", None)
        if log is not None and not log.closed:
            log.close()

    def output(self):
        try:
            with open(self.log_path, errors="replace") as f:
                return f.read()
        except (OSError, TypeError):
            return ""

    def finish(self):
        """Read the results into the analysis; the new result object."""
        import time
        self._close_log()
        self.seconds = time.perf_counter() - self.t0
        fea = self.fea
        text = self.output()
        fea.ccx_stdout = text
        bad = ccx_jacobian_elements(text)
        if bad:
            _jacobian_failure(getattr(fea, "mesh", None), bad, "CalculiX")
        if self.process.returncode != 0 or "Job finished" not in text:
            tail = " ".join(text.strip().splitlines()[-3:])
            raise FuzzyMeshError("CalculiX failed (exit code %s): %s; see %s"
                                 % (self.process.returncode, tail or "no output",
                                    self.log_path))
        before = set(o.Name for o in results_of(self.analysis))
        fea.load_results()
        new = [m for m in results_of(self.analysis) if m.Name not in before]
        if not new:
            raise FuzzyMeshError("CalculiX produced no result; see %s"
                                 % os.path.dirname(self.log_path))
        return new[-1]

    def run(self):
        """prepare, start, wait, finish: the result object."""
        self.prepare().start()
        self.wait()
        return self.finish()


def results_of(analysis):
    return [m for m in analysis.Group if m.isDerivedFrom("Fem::FemResultObject")]


def remove_results(analysis, keep=()):
    """Remove the analysis's result objects (and their result meshes) except *keep*."""
    doc = analysis.Document
    names = {k.Name for k in keep}
    for r in results_of(analysis):
        if r.Name in names:
            continue
        rmesh = getattr(r, "Mesh", None)
        doc.removeObject(r.Name)
        if rmesh is not None and rmesh.Document is not None and not rmesh.InList:
            doc.removeObject(rmesh.Name)


def run_ccx(analysis):
    """Write the input, run CalculiX, load the results; return the result object.

    Elements with a non-positive Jacobian stop the run with an error that names them and
    shows them in FuzzyMesh's quality colours: found by FuzzyMesh's own check before CalculiX
    runs, or from CalculiX's report."""
    return CcxJob(analysis).run()


def max_displacement(result):
    return max(result.DisplacementLengths)


def max_von_mises(result):
    return max(result.vonMises)
