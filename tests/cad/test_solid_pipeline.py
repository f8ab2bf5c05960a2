# SPDX-License-Identifier: LGPL-2.1-or-later
"""The solid pipeline on real Part shapes: validity, volume, nodes on the shape."""
import numpy as np
import pytest

import FreeCAD
import Part

import freecad_fuzzymesh as fm
from freecad_fuzzymesh.cad.domain import Domain

V = FreeCAD.Vector


def plate_with_hole():
    return Part.makeBox(100, 40, 10).cut(Part.makeCylinder(5, 10, V(50, 20, 0)))


def filleted_block():
    b = Part.makeBox(60, 40, 30)
    return b.makeFillet(6, b.Edges[:4])


SHAPES = {
    "box": (lambda: Part.makeBox(100, 40, 10), 3.0),
    "plate_with_hole": (plate_with_hole, 2.0),
    "sphere": (lambda: Part.makeSphere(20), 1.5),
    "filleted_block": (filleted_block, 2.5),
}


@pytest.fixture(scope="module", params=sorted(SHAPES))
def meshed(request):
    make, h = SHAPES[request.param]
    shape = make()
    return request.param, shape, fm.mesh_shape(shape, [fm.Uniform(spacing=h)], order=2)


def test_no_inverted_element(meshed):
    name, shape, mesh = meshed
    q = mesh.quality()
    assert mesh.element_type == "tetra10"
    assert q["inverted"] == 0, name
    assert q["negative_jacobian"] == 0, name


def test_volume_within_one_percent(meshed):
    name, shape, mesh = meshed
    err = abs(mesh.volume() / shape.Volume - 1.0)
    assert err < 0.01, (name, err)


def test_boundary_nodes_on_the_shape(meshed):
    name, shape, mesh = meshed
    ids = np.unique(mesh.boundary)
    rng = np.random.default_rng(1)
    sample = rng.choice(ids, size=min(300, len(ids)), replace=False)
    dom = Domain(shape)
    dist = dom.distance_to_shape(mesh.nodes[sample])
    assert dist.max() <= 1e-6 * dom.size, (name, dist.max())


def test_boundary_is_closed_and_oriented_outward(meshed):
    name, shape, mesh = meshed
    tri = mesh.boundary[:, :3]
    edges = np.sort(np.concatenate([tri[:, [0, 1]], tri[:, [1, 2]], tri[:, [2, 0]]]), axis=1)
    _, counts = np.unique(edges, axis=0, return_counts=True)
    assert (counts == 2).all(), name   # closed and manifold
    # divergence theorem: outward faces enclose the mesh volume
    p = mesh.nodes[tri]
    vol = np.einsum("ij,ij->i", p[:, 0], np.cross(p[:, 1], p[:, 2])).sum() / 6.0
    assert vol == pytest.approx(mesh.volume(), rel=1e-9)


def test_boundary_faces_know_their_cad_face(meshed):
    name, shape, mesh = meshed
    assert (mesh.boundary_face_ids >= 0).all()
    assert set(np.unique(mesh.boundary_face_ids)) == set(range(len(shape.Faces)))


def test_linear_mesh_and_femmesh():
    shape = plate_with_hole()
    mesh = fm.mesh_shape(shape, [fm.Uniform(spacing=4.0)], order=1, smoothing=3)
    assert mesh.element_type == "tetra4"
    fem = mesh.to_femmesh()
    assert fem.NodeCount == len(mesh.nodes)
    assert fem.VolumeCount == len(mesh.elements)
    assert fem.FaceCount == len(mesh.boundary)
    # FreeCAD finds our nodes on a CAD face geometrically (as its CalculiX writer does)
    hole = [f for f in shape.Faces if isinstance(f.Surface, Part.Cylinder)][0]
    found = set(fem.getNodesByFace(hole))
    idx = shape.Faces.index(hole) if hole in shape.Faces else \
        [i for i, f in enumerate(shape.Faces) if f.isSame(hole)][0]
    ours = set((mesh.node_groups["Face%d" % (idx + 1)] + 1).tolist())
    assert ours <= found


def test_smoothing_keeps_elements_valid_and_boundary_fixed():
    shape = plate_with_hole()
    raw = fm.mesh_shape(shape, [fm.Uniform(spacing=3.0)], order=1, smoothing=0)
    smooth = fm.mesh_shape(shape, [fm.Uniform(spacing=3.0)], order=1, smoothing=8)
    assert smooth.quality()["inverted"] == 0
    assert len(raw.nodes) == len(smooth.nodes)
    b = np.unique(raw.boundary)
    assert np.array_equal(raw.nodes[b], smooth.nodes[b])
    assert not np.array_equal(raw.nodes, smooth.nodes)
