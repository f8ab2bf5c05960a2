# SPDX-License-Identifier: LGPL-2.1-or-later
"""The numbers behind the quality and density views, headless (no FreeCADGui)."""
import os

import FreeCAD
import numpy as np
import Part
import pytest

import freecad_fuzzymesh as fm
from freecad_fuzzymesh.gui import quality as qv
from freecad_fuzzymesh.gui import preview as pv


@pytest.fixture(scope="module")
def meshes():
    doc = FreeCAD.newDocument("fmviews")
    part = doc.addObject("Part::Feature", "Plate")
    part.Shape = Part.makeBox(30, 20, 6).cut(Part.makeCylinder(4, 6, FreeCAD.Vector(15, 10, 0)))
    doc.recompute()
    solid = fm.make_mesh(doc, part, [fm.Uniform(spacing=3.0)], order=2, name="Solid")
    shell = fm.make_mesh(doc, part, [fm.Uniform(spacing=3.0)], order=1, kind="shell",
                         name="Shell")
    quads = fm.make_mesh(doc, part, [fm.Uniform(spacing=3.0)], order=1, kind="shell",
                         quads=True, name="Quads")
    doc.recompute()
    yield part, solid, shell, quads
    FreeCAD.closeDocument(doc.Name)


def test_solid_quality_matches_the_core_measure(meshes):
    part, solid, shell, quads = meshes
    ids, nodes, el, kind = qv.mesh_arrays(solid.FemMesh)
    assert kind == "solid" and el.shape == (solid.FemMesh.VolumeCount, 4)
    assert len(ids) == solid.FemMesh.NodeCount
    q = qv.element_quality(nodes, el, kind)
    assert 0 < q.min() <= q.max() < 70.6
    nq = qv.node_quality(len(nodes), el, q)
    corner = np.unique(el)
    assert np.all(np.isfinite(nq[corner])) and nq[corner].min() == pytest.approx(q.min())
    mids = np.setdiff1d(np.arange(len(nodes)), corner)     # tetra10 mid-side nodes: no value
    assert len(mids) > 0 and np.all(np.isinf(nq[mids]))


@pytest.mark.parametrize("which", [2, 3])
def test_surface_quality(meshes, which):
    m = meshes[which]
    ids, nodes, el, kind = qv.mesh_arrays(m.FemMesh)
    assert kind == "surface" and len(el) > 0
    q = qv.element_quality(nodes, el, kind)
    smallest_possible = 60.0 if el.shape[1] == 3 else 90.0   # equilateral / square
    assert len(q) == len(el) and 0 < q.min() and q.max() <= smallest_possible + 1e-6


def test_mixed_shell_quality_judges_quads_and_triangles():
    """A quad-dominant shell: the FemMesh's quads and triangles each get their value, in the
    FemMesh's order (quads, then triangles), the same as from the core Mesh."""
    mesh = fm.mesh_shape(Part.makePlane(40, 30).cut(
        Part.makeBox(10, 10, 1, FreeCAD.Vector(15, 10, -0.5))), [fm.Uniform(2.5)],
        kind="shell", quads="dominant")
    assert mesh.is_mixed
    ids, nodes, el, kind = qv.mesh_arrays(mesh.to_femmesh())
    assert [b.shape[1] for b in el] == [4, 3]
    assert [len(b) for b in el] == [len(mesh.elements), len(mesh.triangles)]
    q = qv.element_quality(nodes, el, kind)
    assert len(q) == mesh.element_count
    assert np.allclose(q, qv.element_quality(mesh.nodes, qv.corner_blocks(mesh), kind))
    nq = qv.node_quality(len(nodes), el, q)
    assert np.all(np.isfinite(nq)) and nq.min() == pytest.approx(q.min())


def test_colours_run_red_to_green():
    rgb = qv.quality_colours([0.0, 5.0, 22.5, 40.0, 70.0], 5.0, 40.0)
    assert rgb[0].tolist() == [1.0, 0.0, 0.0] and rgb[1].tolist() == [1.0, 0.0, 0.0]
    assert rgb[2].tolist() == [1.0, 1.0, 0.0]
    assert rgb[3].tolist() == [0.0, 1.0, 0.0] and rgb[4].tolist() == [0.0, 1.0, 0.0]


def test_histogram_png(tmp_path, meshes):
    ids, nodes, el, kind = qv.mesh_arrays(meshes[1].FemMesh)
    path = qv.histogram_png(qv.element_quality(nodes, el, kind), kind, str(tmp_path / "h.png"))
    with open(path, "rb") as f:
        assert f.read(8) == b"\x89PNG\r\n\x1a\n"
    assert os.path.getsize(path) > 5000


def test_surface_samples_cover_every_face(meshes):
    part = meshes[0]
    P = pv.surface_samples(part.Shape)
    assert 1000 < len(P) <= 2 * pv.MAX_SAMPLES
    # every sample lies on the surface, and every face has samples
    for p in P[:: max(1, len(P) // 50)]:
        assert part.Shape.distToShape(Part.Vertex(FreeCAD.Vector(*p)))[0] < 0.05
    for face in part.Shape.Faces:
        near = min(face.distToShape(Part.Vertex(FreeCAD.Vector(*p)))[0]
                   for p in P[:: max(1, len(P) // 400)])
        assert near < 1.0


def test_spacing_colours_log_scale():
    rgb = pv.spacing_colours(np.array([0.5, 5.0, 50.0]))
    assert rgb[0, 0] == 1.0 and rgb[0, 2] == 0.0          # finest: red
    assert rgb[2, 2] == 1.0 and rgb[2, 0] == 0.0          # coarsest: blue
    assert rgb[1, 1] == pytest.approx(1.0)                # the log-middle: green
    assert np.all(pv.spacing_colours(np.array([2.0, 2.0])) == pv.spacing_colours(np.array([2.0]))[0])


def test_anchor_points_draw_each_kind():
    from freecad_fuzzymesh.core import patterns as cp
    ring = pv.anchor_points(cp.Circle((0, 0, 0), (0, 0, 1), 5.0))
    assert np.allclose(np.hypot(ring[:, 0], ring[:, 1]), 5.0) and np.allclose(ring[:, 2], 0)
    seg = pv.anchor_points(cp.Segment((0, 0, 0), (10, 0, 0)))
    assert seg[0].tolist() == [0, 0, 0] and seg[-1].tolist() == [10, 0, 0]
    assert pv.anchor_points(cp.Point((1, 2, 3))).tolist() == [[1, 2, 3]]
    assert len(pv.anchor_points(cp.Box((0, 0, 0), (1, 1, 1)))) == 8
