# SPDX-License-Identifier: LGPL-2.1-or-later
"""A cantilever solved by the real CalculiX through FreeCAD's ccxtools on a FuzzyMesh mesh.

8000 x 1000 x 1000 mm, E = 210000 MPa, nu = 0.3, fixed at x = 0, 9 MN on the end face:
the maximum displacement is 87.8 mm (FreeCAD's own reference for this example).
"""
import FreeCAD
import pytest

import freecad_fuzzymesh as fm
from freecad_fuzzymesh.fem import analysis as an


@pytest.fixture
def doc():
    d = FreeCAD.newDocument("cantilever")
    yield d
    FreeCAD.closeDocument(d.Name)


def test_cantilever_tetra10_matches_reference(doc):
    box = doc.addObject("Part::Box", "Box")
    box.Length, box.Width, box.Height = 8000, 1000, 1000
    doc.recompute()
    mesh_obj = fm.make_mesh(doc, box, [fm.Uniform(spacing=400.0)], order=2)
    doc.recompute()
    assert mesh_obj.Status.startswith("ok"), mesh_obj.Status
    fixed = an.faces_where(box.Shape, lambda c: abs(c.x) < 1e-6)
    loaded = an.faces_where(box.Shape, lambda c: abs(c.x - 8000) < 1e-6)
    analysis = an.static_analysis(doc, box, mesh_obj, fixed=fixed, force="9 MN", force_faces=loaded,
                                  force_direction_edge="Edge5")
    doc.ConstraintForce.Reversed = True
    doc.recompute()
    result = an.run_ccx(analysis)
    d = an.max_displacement(result)
    assert abs(d / 87.8 - 1) < 0.03, d
    assert an.max_von_mises(result) > 0
