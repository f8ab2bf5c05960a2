# SPDX-License-Identifier: LGPL-2.1-or-later
"""tetra10 on the geometry: boundary mid-side nodes on the CAD shape, no negative Jacobian."""
import os
import sys

import numpy as np
import pytest

import Part

import freecad_fuzzymesh as fm

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
from test_conforming_suite import bracket  # noqa: E402


def surface_distance(shape, points):
    """Distance of each point to the faces of *shape* (a solid's distToShape is 0 inside)."""
    import FreeCAD
    faces = Part.makeCompound(shape.Faces)
    return np.array([faces.distToShape(Part.Vertex(FreeCAD.Vector(*p)))[0] for p in points])


@pytest.mark.parametrize("name, make, h", [("sphere", lambda: Part.makeSphere(20), 2.5),
                                           ("bracket", bracket, 2.5)])
def test_mid_nodes_on_the_shape(name, make, h):
    shape = make()
    mesh = fm.mesh_shape(shape, [fm.Uniform(spacing=h)], order=2)
    assert mesh.element_type == "tetra10"
    q = mesh.quality()
    assert q["negative_jacobian"] == 0 and q["min_jacobian_ratio"] > 0, name
    assert q["straightened_midnodes"] == 0, name
    mids = np.unique(mesh.boundary[:, 3:])
    d = surface_distance(shape, mesh.nodes[mids])
    assert d.max() <= 1e-6, (name, d.max())
    # and they really are mid-side nodes: between the corners of their boundary edge
    b = mesh.boundary
    for (i, j), k in (((0, 1), 3), ((1, 2), 4), ((2, 0), 5)):
        chord = np.linalg.norm(mesh.nodes[b[:, i]] - mesh.nodes[b[:, j]], axis=1)
        off = np.linalg.norm(mesh.nodes[b[:, k]] - 0.5 * (mesh.nodes[b[:, i]] + mesh.nodes[b[:, j]]), axis=1)
        assert (off <= 0.5 * chord).all()


def _off_shape(shape, nodes, ids, tol=1e-6):
    """How many of the nodes *ids* are further than *tol* from the shape's faces."""
    return int((surface_distance(shape, nodes[ids]) > tol).sum())


def test_folding_mid_nodes_are_straightened_counted_and_reported():
    """A torus of tube radius 1.5 at spacing 1.5: boundary edges are as long as the tube is
    thick, and a mid-node on the torus would fold its tetrahedron.  Those mid-nodes stay on
    the chord; their number is in stats and in the quality report, and it is exactly the
    number of boundary mid-nodes that are not on the shape.  No element folds."""
    from freecad_fuzzymesh.core import quality as cq
    shape = Part.makeTorus(10, 1.5)
    # (without the geometry's pattern, which would refine the tube and leave nothing to fold)
    mesh = fm.mesh_shape(shape, [fm.Uniform(spacing=1.5)], order=2, feature_size=False)
    n = mesh.stats["order2_straightened"]
    q = mesh.quality()
    print("torus: %d of %d boundary mid-nodes straightened, min Jacobian ratio %.3f"
          % (n, len(np.unique(mesh.boundary[:, 3:])), q["min_jacobian_ratio"]))
    assert n > 0 and q["straightened_midnodes"] == n
    assert _off_shape(shape, mesh.nodes, np.unique(mesh.boundary[:, 3:])) == n
    assert cq.signed_jacobian_ratios(mesh.nodes, mesh.elements, "tetra10").min() > 0
    assert q["negative_jacobian"] == 0


def test_shell_quad8_fold_repair():
    """The same for an all-quad quad8 shell of a small sphere (quads of about 1.5 on
    radius 3): every element positive, the straightened mid-nodes counted."""
    from freecad_fuzzymesh.core import quality as cq
    shape = Part.makeSphere(3)
    mesh = fm.mesh_shape(shape, [fm.Uniform(spacing=1.5)], kind="shell", quads=True, order=2,
                         feature_size=False)
    n = mesh.stats["order2_straightened"]
    assert n > 0 and mesh.quality()["straightened_midnodes"] == n
    assert _off_shape(shape, mesh.nodes, np.unique(mesh.elements[:, 4:])) == n
    assert cq.signed_jacobian_ratios(mesh.nodes, mesh.elements, "quad8").min() > 0


def test_inverted_linear_quads_are_refused_at_order_2():
    """A thin ring's all-quad mesh at a coarse spacing has inverted quads (the linear mesh's
    fault, reported as 'inverted' at order 1); at order 2 the mesher raises instead of
    returning quad8 elements with a negative Jacobian."""
    ring = Part.makeCylinder(10, 2).cut(Part.makeCylinder(9, 2))
    linear = fm.mesh_shape(ring, [fm.Uniform(3.0)], kind="shell", quads=True, order=1,
                           feature_size=False)
    assert linear.quality()["inverted"] > 0
    with pytest.raises(fm.MeshingError, match="non-positive Jacobian"):
        fm.mesh_shape(ring, [fm.Uniform(3.0)], kind="shell", quads=True, order=2,
                      feature_size=False)
