# SPDX-License-Identifier: LGPL-2.1-or-later
"""The error estimate of a solved analysis: FreeCAD's objects read into the numbers of
``core.estimate``.

    analysis ──► the FuzzyMesh mesh object in it (its nodes and tetrahedra)
             ──► the static CalculiX result (FreeCAD's result object: NodeNumbers and
                 DisplacementVectors, in mm), checked to be on that very mesh
             ──► the material (YoungsModulus, PoissonRatio as quantities), per solid
             ──► core.estimate.estimate: element stresses, recovery, ZZ indicator

``estimate_error`` returns the core's ``ErrorEstimate`` with the mesh it belongs to
(``nodes``, ``elements``, ``mesh``) and ``source`` (which result of which mesh).  Every
missing piece is an ``InputError`` that says what to do: no result (run the solver), a
result of another mesh (solve again), no material, a shell or beam mesh.

Shells: FreeCAD's shell result holds the displacements of the shell's nodes but not the
rotations of its normals (nor the through-thickness stresses the elements integrate), so
the bending stresses, which govern most shells, cannot be computed again from it, and the
estimate would measure the membrane part alone; a shell mesh is refused with that reason.
"""
import numpy as np

import FreeCAD

from ..errors import InputError
from ..core import estimate as core_estimate
from ..core.mesh import Mesh

SOLID_NODES = {4: "tetra4", 10: "tetra10"}


def fuzzymesh_meshes(analysis):
    from ..app.meshobject import is_fuzzymesh
    return [o for o in analysis.Group if is_fuzzymesh(o)]


def mesh_object_of(analysis, mesh_obj=None):
    """The FuzzyMesh mesh object of *analysis* (or check that *mesh_obj* is in it)."""
    _check_analysis(analysis)
    meshes = fuzzymesh_meshes(analysis)
    if mesh_obj is not None:
        if mesh_obj not in analysis.Group:
            raise InputError("%s is not in the analysis %s: add it to the analysis"
                             % (mesh_obj.Label, analysis.Label))
        from ..app.meshobject import is_fuzzymesh
        if not is_fuzzymesh(mesh_obj):
            raise InputError("%s is not a FuzzyMesh mesh: the adaptive loop re-meshes "
                             "FuzzyMesh meshes only; mesh the part with FuzzyMesh"
                             % mesh_obj.Label)
        return mesh_obj
    if not meshes:
        raise InputError("the analysis %s has no FuzzyMesh mesh: mesh the part with FuzzyMesh "
                         "and put the mesh in the analysis" % analysis.Label)
    if len(meshes) > 1:
        raise InputError("the analysis %s has %d FuzzyMesh meshes (%s): say which one"
                         % (analysis.Label, len(meshes), ", ".join(m.Label for m in meshes)))
    return meshes[0]


def _check_analysis(analysis):
    if analysis is None or not hasattr(analysis, "Group") or not analysis.isDerivedFrom(
            "Fem::FemAnalysis"):
        raise InputError("expected a FEM analysis object (Fem::FemAnalysis), got %r"
                         % (getattr(analysis, "Label", analysis),))


def results_of(analysis):
    return [o for o in analysis.Group if o.isDerivedFrom("Fem::FemResultObject")]


def result_of(analysis):
    """The analysis's (last) mechanical result object."""
    res = [r for r in results_of(analysis) if "DisplacementVectors" in r.PropertiesList]
    if not res:
        raise InputError("the analysis %s has no result: run the CalculiX solver first "
                         "(a static analysis)" % analysis.Label)
    return res[-1]


def mesh_of(mesh_obj):
    """The ``core.mesh.Mesh`` of a FuzzyMesh mesh object: the arrays of its last run, or
    read back from its FemMesh (a document opened from a file)."""
    mesh = getattr(getattr(mesh_obj, "Proxy", None), "mesh", None)
    fm = mesh_obj.FemMesh
    if mesh is not None and len(mesh.nodes) == fm.NodeCount:
        return mesh
    return mesh_from_femmesh(fm, mesh_obj.Label)


def mesh_from_femmesh(fm, label="the mesh"):
    """Nodes (0-based, in id order) and the volume elements of a Fem.FemMesh."""
    if fm.NodeCount == 0:
        raise InputError("%s has no nodes: mesh it first" % label)
    ids = np.array(sorted(fm.Nodes), dtype=np.int64)
    if ids[0] != 1 or ids[-1] != len(ids):
        raise InputError("%s does not number its nodes 1..N: not a FuzzyMesh mesh" % label)
    nodes = np.array([tuple(fm.Nodes[i]) for i in ids.tolist()], dtype=np.float64)
    vols = list(fm.Volumes)
    if not vols:
        raise InputError(_shell_reason(label))
    els = [fm.getElementNodes(v) for v in vols]
    k = {len(e) for e in els}
    if len(k) != 1 or next(iter(k)) not in SOLID_NODES:
        raise InputError("%s has volume elements of %s nodes: the estimate works on tetra4 and "
                         "tetra10 meshes" % (label, "/".join(str(x) for x in sorted(k))))
    etype = SOLID_NODES[next(iter(k))]
    return Mesh(nodes, np.array(els, dtype=np.int64) - 1, etype)


def _shell_reason(label):
    return ("%s is a shell (or beam) mesh: the error estimate needs the element stresses, and "
            "FreeCAD's shell result holds the displacements of the shell's nodes without the "
            "rotations of its normals, so the bending stresses cannot be computed again from "
            "it; mesh the part as a solid (tetrahedra) to adapt it" % label)


def displacements(result, mesh, label="the mesh"):
    """(N, 3) displacements of the mesh's nodes from a result object, after checking that
    the result was computed on this mesh."""
    nums = np.asarray(result.NodeNumbers, dtype=np.int64)
    vecs = result.DisplacementVectors
    if len(nums) == 0 or len(vecs) != len(nums):
        raise InputError("the result %s holds no displacements: run a static analysis"
                         % result.Label)
    n = len(mesh.nodes)
    used = np.unique(mesh.elements)
    U = np.full((n, 3), np.nan)
    ok = (nums >= 1) & (nums <= n)
    if not ok.all() or not np.isin(used + 1, nums).all():
        raise InputError("the result %s was computed on another mesh (%d result nodes, %s has "
                         "%d): run the solver again on the current mesh"
                         % (result.Label, len(nums), label, n))
    U[nums - 1] = np.array([(v.x, v.y, v.z) for v in vecs], dtype=np.float64)
    rmesh = getattr(result, "Mesh", None)
    fm = getattr(rmesh, "FemMesh", None)
    if fm is not None and fm.NodeCount:
        pick = used[np.linspace(0, len(used) - 1, min(len(used), 400)).astype(np.int64)]
        # the .frd keeps 6 significant digits of a coordinate; another mesh is off by a
        # spacing
        tol = 2e-5 * float(np.abs(mesh.nodes).max()) + 1e-12
        try:
            there = np.array([tuple(fm.getNodeById(int(i) + 1)) for i in pick])
        except Exception:          # a node id the result mesh does not have
            there = None
        if there is None or np.abs(there - mesh.nodes[pick]).max() > tol:
            raise InputError("the result %s was computed on another mesh (its nodes are not "
                             "those of %s): run the solver again on the current mesh"
                             % (result.Label, label))
    U[~np.isfinite(U).all(axis=1)] = 0.0          # nodes no element uses
    return U


def _quantity(value, unit, what):
    try:
        return float(FreeCAD.Units.Quantity(str(value)).getValueAs(unit))
    except Exception as exc:
        raise InputError("%s: %r is not a value FreeCAD can read (%s): set it in the material"
                         % (what, value, exc)) from None


def materials_of(analysis):
    return [o for o in analysis.Group if isinstance(getattr(o, "Material", None), dict)
            and getattr(getattr(o, "Proxy", None), "Type", "") != "Fem::MaterialFluid"]


def material_values(analysis):
    """[(material object, E in MPa, nu)] of the analysis's solid materials; an InputError
    when there is none or one is not a linear elastic material with both values."""
    mats = materials_of(analysis)
    if not mats:
        raise InputError("the analysis %s has no material: add a solid material with Young's "
                         "modulus and Poisson's ratio" % analysis.Label)
    for m in mats:
        t = getattr(getattr(m, "Proxy", None), "Type", "")
        if t in ("Fem::MaterialMechanicalNonlinear", "Fem::MaterialReinforced"):
            raise InputError("the material %s is %s: the error estimate is for linear elastic "
                             "materials" % (m.Label, t.split("::")[-1]))
    values = []
    for m in mats:
        d = m.Material
        if "YoungsModulus" not in d or "PoissonRatio" not in d:
            raise InputError("the material %s has no %s: set Young's modulus and Poisson's "
                             "ratio" % (m.Label, "YoungsModulus" if "YoungsModulus" not in d
                                        else "PoissonRatio"))
        E = _quantity(d["YoungsModulus"], "MPa", "%s: YoungsModulus" % m.Label)
        nu = float(FreeCAD.Units.Quantity(str(d["PoissonRatio"])).Value)
        values.append((m, E, nu))
    return values


def element_material(analysis, mesh):
    """(E (M,), nu (M,)) in MPa of every element from the analysis's solid material(s)."""
    values = material_values(analysis)
    M = mesh.element_count
    E = np.full(M, np.nan)
    nu = np.full(M, np.nan)
    for m, Ek, nuk in values:
        refs = list(getattr(m, "References", []) or [])
        if not refs:
            sel = np.arange(M)
        else:
            sel = []
            for _, subs in refs:
                for sub in (subs if isinstance(subs, (list, tuple)) else [subs]):
                    g = mesh.element_groups.get(sub)
                    if g is None:
                        if len(mesh.element_groups) <= 1 and sub in ("", "Solid1"):
                            g = np.arange(M)
                        else:
                            raise InputError(
                                "the material %s refers to %s, which the mesh's element "
                                "groups do not name (%s): recompute the mesh, or give the "
                                "material no references" % (m.Label, sub or "a whole part",
                                                            ", ".join(mesh.element_groups)
                                                            or "none"))
                    sel.append(np.asarray(g))
            sel = np.unique(np.concatenate(sel)) if sel else np.zeros(0, np.int64)
        E[sel] = Ek
        nu[sel] = nuk
    if np.isnan(E).any():
        raise InputError("%d element(s) of the mesh have no material: give every solid a "
                         "material (or one material without references)"
                         % int(np.isnan(E).sum()))
    return E, nu


def estimate_inputs(analysis, mesh_obj=None, result=None):
    """What the estimate needs, read from the document (the caller's thread): a dict of the
    mesh, the displacements, the materials and the source."""
    mesh_obj = mesh_object_of(analysis, mesh_obj)
    if not mesh_obj.FemMesh.Volumes and mesh_obj.FemMesh.NodeCount:
        raise InputError(_shell_reason(mesh_obj.Label))
    mesh = mesh_of(mesh_obj)
    if not mesh.is_solid:
        raise InputError(_shell_reason(mesh_obj.Label))
    result = result if result is not None else result_of(analysis)
    U = displacements(result, mesh, mesh_obj.Label)
    E, nu = element_material(analysis, mesh)
    return dict(mesh=mesh, U=U, E=E, nu=nu,
                source="%s on %s (%d nodes)" % (result.Label, mesh_obj.Label, len(mesh.nodes)))


def estimate_from_inputs(inputs, recovery="spr"):
    """The estimate of ``estimate_inputs``; touches no document object."""
    mesh = inputs["mesh"]
    est = core_estimate.estimate(mesh.nodes, mesh.elements, mesh.element_type, inputs["U"],
                                 inputs["E"], inputs["nu"], recovery=recovery,
                                 boundary=mesh.boundary)
    est.nodes, est.elements, est.mesh = mesh.nodes, mesh.elements, mesh
    est.displacements = inputs["U"]
    est.source = inputs["source"]
    return est


def estimate_error(analysis, mesh_obj=None, result=None, recovery="spr"):
    """The ZZ error estimate of the static result of *analysis* on its FuzzyMesh mesh."""
    return estimate_from_inputs(estimate_inputs(analysis, mesh_obj, result), recovery)
