# SPDX-License-Identifier: LGPL-2.1-or-later
"""tetra10 on the geometry: boundary mid-side nodes on the CAD shape, no negative Jacobian."""
import os
import sys

import numpy as np
import pytest

import Part

import freecad_fuzzymesh as fm
from freecad_fuzzymesh.cad.domain import Domain

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
from test_conforming_suite import bracket  # noqa: E402


@pytest.mark.parametrize("name, make, h", [("sphere", lambda: Part.makeSphere(20), 2.5),
                                           ("bracket", bracket, 2.5)])
def test_mid_nodes_on_the_shape(name, make, h):
    shape = make()
    mesh = fm.mesh_shape(shape, [fm.Uniform(spacing=h)], order=2)
    assert mesh.element_type == "tetra10"
    q = mesh.quality()
    assert q["negative_jacobian"] == 0 and q["min_jacobian_ratio"] > 0, name
    mids = np.unique(mesh.boundary[:, 3:])
    d = Domain(shape).distance_to_shape(mesh.nodes[mids])
    assert d.max() <= 1e-6, (name, d.max())
    # and they really are mid-side nodes: between the corners of their boundary edge
    b = mesh.boundary
    for (i, j), k in (((0, 1), 3), ((1, 2), 4), ((2, 0), 5)):
        chord = np.linalg.norm(mesh.nodes[b[:, i]] - mesh.nodes[b[:, j]], axis=1)
        off = np.linalg.norm(mesh.nodes[b[:, k]] - 0.5 * (mesh.nodes[b[:, i]] + mesh.nodes[b[:, j]]), axis=1)
        assert (off <= 0.5 * chord).all()
