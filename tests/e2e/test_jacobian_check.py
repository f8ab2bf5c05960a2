# SPDX-License-Identifier: LGPL-2.1-or-later
"""Elements with a non-positive Jacobian: FuzzyMesh's own check finds them before CalculiX
runs, and a CalculiX run that stops on them names them; either way run_ccx raises an error
that says which elements and what to do (FreeCAD 1.x's solvers no longer highlight them)."""
import shutil

import numpy as np
import pytest

import FreeCAD
import Part

import freecad_fuzzymesh as fm
from freecad_fuzzymesh.app.meshobject import apply_mesh
from freecad_fuzzymesh.core.mesh import TET_EDGES
from freecad_fuzzymesh.errors import FuzzyMeshError
from freecad_fuzzymesh.fem import analysis as an

pytestmark = pytest.mark.skipif(shutil.which("ccx") is None, reason="CalculiX (ccx) not installed")


def fold(mesh, k=0):
    """Push a mid-side node of element k past the far end of its edge: the tetra10 folds."""
    a, b = TET_EDGES[0]
    e = mesh.elements[k]
    mid = e[4]
    mesh.nodes[mid] = mesh.nodes[e[a]] + 2.5 * (mesh.nodes[e[b]] - mesh.nodes[e[a]])
    return mesh


@pytest.fixture
def doc():
    d = FreeCAD.newDocument("jacobian")
    yield d
    FreeCAD.closeDocument(d.Name)


def _box(doc):
    box = doc.addObject("Part::Box", "Box")
    box.Length, box.Width, box.Height = 40, 10, 10
    doc.recompute()
    return box


def test_own_check_finds_the_folded_element():
    mesh = fm.mesh_shape(Part.makeBox(40, 10, 10), [fm.Uniform(spacing=5.0)], order=2)
    assert len(an.nonpositive_jacobian_elements(mesh)) == 0
    bad = an.nonpositive_jacobian_elements(fold(mesh))
    assert 0 in bad.tolist()
    assert an.femmesh_element_ids(mesh, [0]) == [len(mesh.boundary) + 1]


def test_run_ccx_stops_before_calculix_on_a_folded_fuzzymesh(doc):
    box = _box(doc)
    obj = fm.make_mesh(doc, box, [fm.Uniform(spacing=5.0)], order=2)
    doc.recompute()
    analysis = an.static_analysis(doc, box, obj, fixed=an.faces_where(box.Shape, lambda c: c.x < 1e-6),
                                  force="1 kN", force_faces=an.faces_where(box.Shape, lambda c: c.x > 40 - 1e-6))
    apply_mesh(obj, fold(obj.Proxy.mesh))        # after the recompute, which would re-mesh
    with pytest.raises(FuzzyMeshError) as info:
        an.run_ccx(analysis)
    msg = str(info.value)
    assert "FuzzyMesh's mesh check" in msg and "non-positive Jacobian" in msg
    assert str(an.femmesh_element_ids(obj.Proxy.mesh, [0])[0]) in msg
    assert "smaller spacing" in msg


def test_calculix_report_of_a_folded_element_is_named(doc):
    box = _box(doc)
    mesh = fold(fm.mesh_shape(box.Shape, [fm.Uniform(spacing=5.0)], order=2))
    plain = doc.addObject("Fem::FemMeshObject", "PlainMesh")   # not FuzzyMesh's: no own check
    plain.FemMesh = mesh.to_femmesh()
    analysis = an.static_analysis(doc, box, plain, fixed=an.faces_where(box.Shape, lambda c: c.x < 1e-6),
                                  force="1 kN", force_faces=an.faces_where(box.Shape, lambda c: c.x > 40 - 1e-6))
    with pytest.raises(FuzzyMeshError) as info:
        an.run_ccx(analysis)
    msg = str(info.value)
    assert msg.startswith("CalculiX:") and "non-positive Jacobian" in msg
    ids = [int(x) for x in msg.split("(ids ")[1].split(")")[0].replace(", ...", "").split(", ")]
    expected = set(an.femmesh_element_ids(mesh, an.nonpositive_jacobian_elements(mesh)))
    assert set(ids) <= expected and an.femmesh_element_ids(mesh, [0])[0] in expected
    assert np.all(np.array(ids) > len(mesh.boundary))
