# SPDX-License-Identifier: LGPL-2.1-or-later
"""A document saved on FreeCAD 0.20 opens, recomputes and solves on the running FreeCAD.

tests/data/plate_saved_0.20.FCStd was written by tests/data/make_plate_saved.py on FreeCAD
0.20.2: a plate with a hole (100 x 40 x 10 mm, hole 10 mm) with a FuzzyMesh mesh object
(tetra10, 2464 nodes) and a Hole pattern object, in a CalculiX analysis that holds one end and
pulls the other with 10 kN, solved there to a maximum von Mises stress of 78.28 MPa.  On 1.x
this is the migration test: FreeCAD 1.0 reads the 0.20 force (a float in N) as a quantity.
"""
import os
import shutil

import pytest

import FreeCAD

from freecad_fuzzymesh import compat
from freecad_fuzzymesh.app.meshobject import is_fuzzymesh
from freecad_fuzzymesh.app.patternobject import is_pattern
from freecad_fuzzymesh.fem import analysis as an

DATA = os.path.join(os.path.dirname(os.path.dirname(os.path.abspath(__file__))), "data",
                    "plate_saved_0.20.FCStd")
SAVED_NODES, SAVED_VON_MISES = 2464, 78.28

pytestmark = pytest.mark.skipif(shutil.which("ccx") is None, reason="CalculiX (ccx) not installed")


@pytest.fixture
def saved(tmp_path):
    path = str(tmp_path / "plate.FCStd")
    shutil.copy(DATA, path)
    doc = FreeCAD.openDocument(path)
    yield doc
    FreeCAD.closeDocument(doc.Name)


def test_saved_document_opens_with_its_mesh_patterns_and_results(saved):
    obj = saved.getObject("FuzzyMesh")
    assert is_fuzzymesh(obj) and compat.is_mesh_object(obj)
    assert obj.TypeId == compat.LEGACY_MESH_TYPE          # a 0.20 file keeps its type
    assert obj.Shape == saved.getObject("Plate")
    assert obj.FemMesh.NodeCount == SAVED_NODES
    assert [is_pattern(c) for c in obj.Group] == [True]
    force = saved.getObject("ConstraintForce")
    assert compat.get_quantity(force, "Force").getValueAs("N") == pytest.approx(10000.0)
    results = [o for o in saved.Objects if o.isDerivedFrom("Fem::FemResultObject")]
    assert len(results) == 1
    assert max(results[0].vonMises) == pytest.approx(SAVED_VON_MISES, abs=0.01)


def test_saved_document_recomputes_and_solves(saved, tmp_path):
    obj = saved.getObject("FuzzyMesh")
    obj.touch()
    saved.recompute()
    assert obj.Status.startswith("ok"), obj.Status
    # the 0.20 file has no Geometry properties: it opens with the geometry's pattern on (the
    # default), which only refines its mesh (the hole's curvature, the plate's thickness)
    assert obj.FeatureSize is True
    assert obj.FemMesh.NodeCount >= SAVED_NODES
    analysis = saved.getObject("Analysis")
    solver = saved.getObject("CalculiXccxTools")
    solver.WorkingDir = str(tmp_path / "ccx")
    os.makedirs(solver.WorkingDir)
    result = an.run_ccx(analysis)
    # (its finer mesh at the hole finds a higher peak: 82.4 MPa against the saved 78.3, the
    # net-section stress 33.3 MPa times Heywood's K_t 2.42 being 80.7)
    assert an.max_von_mises(result) == pytest.approx(SAVED_VON_MISES, rel=0.1)
    path = str(tmp_path / "again.FCStd")
    saved.saveCopy(path)
    again = FreeCAD.openDocument(path)
    try:
        assert again.getObject("FuzzyMesh").FemMesh.NodeCount == obj.FemMesh.NodeCount
    finally:
        FreeCAD.closeDocument(again.Name)
