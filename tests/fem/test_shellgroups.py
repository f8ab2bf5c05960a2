# SPDX-License-Identifier: LGPL-2.1-or-later
"""Mesh groups for analysis references on shell meshes of faces picked from a solid."""
import numpy as np
import pytest

FreeCAD = pytest.importorskip("FreeCAD")
import Part  # noqa: E402

import freecad_fuzzymesh as fm  # noqa: E402
from freecad_fuzzymesh import shell  # noqa: E402
from freecad_fuzzymesh.fem import shellgroups  # noqa: E402
from freecad_fuzzymesh.mesher import build_field  # noqa: E402


@pytest.fixture
def doc():
    d = FreeCAD.newDocument("shellgroups")
    yield d
    FreeCAD.closeDocument(d.Name)


def test_groups_of_faces_picked_from_a_solid(doc):
    import ObjectsFem
    box = doc.addObject("Part::Box", "Box")
    box.Length, box.Width, box.Height = 40, 30, 20
    doc.recompute()
    solid = box.Shape
    top = [i for i, f in enumerate(solid.Faces) if abs(f.CenterOfMass.z - 20) < 1e-9][0]
    sides = [i for i, f in enumerate(solid.Faces) if abs(f.CenterOfMass.z - 10) < 1e-9]
    picked = [solid.Faces[i] for i in [top] + sides]          # an open box, lid on top
    mesh = shell.mesh_shell(picked, build_field([fm.Uniform(4.0)]), quads=True, order=2)
    shape = shell.shell_shape(picked)
    analysis = ObjectsFem.makeAnalysis(doc, "Analysis")
    prs = ObjectsFem.makeConstraintPressure(doc, "Load")
    prs.References = [(box, "Face%d" % (top + 1))]
    analysis.addObject(prs)
    fix = ObjectsFem.makeConstraintFixed(doc, "Fix")
    bottom_edges = ["Edge%d" % (i + 1) for i, e in enumerate(solid.Edges)
                    if abs(e.CenterOfMass.z) < 1e-9]
    fix.References = [(box, bottom_edges)]
    analysis.addObject(fix)
    groups = shellgroups.analysis_groups(analysis, mesh, shape)
    assert set(groups) == {"Load_Faces", "Load_Nodes", "Fix_Nodes"}
    typ, ids = groups["Load_Faces"]
    assert typ == "Face"
    elems = np.array(ids) - 1
    assert len(elems) == len(mesh.element_groups["Face1"])       # the lid is Face1 of the shell
    assert np.allclose(mesh.nodes[mesh.elements[elems].ravel(), 2], 20.0)
    _, fix_nodes = groups["Fix_Nodes"]
    z = mesh.nodes[np.array(fix_nodes) - 1, 2]
    assert np.allclose(z, 0.0)
    assert len(fix_nodes) == int(np.sum(np.abs(mesh.nodes[:, 2]) < 1e-9))
    femmesh = mesh.to_femmesh()
    shellgroups.add_analysis_groups(femmesh, analysis, mesh, shape)
    names = [femmesh.getGroupName(g) for g in femmesh.Groups]
    assert sorted(names) == ["Fix_Nodes", "Load_Faces", "Load_Nodes"]
    # adding again replaces, never duplicates
    shellgroups.add_analysis_groups(femmesh, analysis, mesh, shape)
    assert femmesh.GroupCount == 3
    from femmesh import meshtools
    found = meshtools.get_femmesh_groupdata_sets_by_name(femmesh, {"Object": prs}, "Face")
    assert sorted(found) == sorted(ids)


def test_reference_outside_the_mesh_is_reported(doc):
    import ObjectsFem
    other = doc.addObject("Part::Feature", "Other")
    other.Shape = Part.makeBox(1, 1, 1, FreeCAD.Vector(100, 0, 0))
    doc.recompute()
    face = Part.makePlane(10, 10)
    mesh = shell.mesh_shell(face, build_field([fm.Uniform(5.0)]))
    analysis = ObjectsFem.makeAnalysis(doc, "Analysis")
    prs = ObjectsFem.makeConstraintPressure(doc, "Load")
    prs.References = [(other, "Face1")]
    analysis.addObject(prs)
    with pytest.raises(fm.InputError, match="not a face of the meshed shape"):
        shellgroups.analysis_groups(analysis, mesh, face)
