# SPDX-License-Identifier: LGPL-2.1-or-later
"""The memory gate estimates the graded field: a large part with one small fine zone is
meshed, a fine field over the whole part is refused at once with a reason, and a refused
run keeps the document object's last good mesh.

The part is 2 m x 1 m x 0.5 m at a base spacing of 50 mm; the fine zone is a 20 mm cube
inside it at 1 mm, graded out over 40 mm.  Its smallest spacing filling the whole volume
would be about 1.5e9 nodes, far past the limit of 2e7.
"""
import numpy as np
import pytest
from scipy.spatial import cKDTree

import FreeCAD
import Part

import freecad_fuzzymesh as fm
from freecad_fuzzymesh import mesher, nodebudget

ZONE = FreeCAD.BoundBox(990, 490, 240, 1010, 510, 260)


def big_part():
    return Part.makeBox(2000, 1000, 500)


def fine_zone():
    return [fm.Uniform(50.0), fm.Region(ZONE, spacing=1.0, transition=40.0)]


def test_large_part_with_one_small_fine_zone_is_meshed():
    shape = big_part()
    field = mesher.build_field(fine_zone())
    bound = nodebudget.upper_bound(shape, field)
    assert bound > mesher.MAX_NODES_DEFAULT            # the smallest-spacing bound refuses
    est = nodebudget.estimate(shape, field)
    box = nodebudget.box_bound(shape, field, mesher.MAX_NODES_DEFAULT)
    mesh = fm.mesh_shape(shape, fine_zone())
    n = len(mesh.nodes)
    print("bound %.3g, box bound %.3g, estimate %.0f, meshed %d nodes" % (bound, box, est, n))
    # the box bound is an upper bound, and under the limit here: the gate passes the field
    # without integrating it
    assert n <= box <= mesher.MAX_NODES_DEFAULT
    # the estimate is the node-count prediction of core.nodecount (fit residuals within
    # 8 %), on a coarse quadrature (cells of two spacings): within 25 % is its claim here
    assert est == pytest.approx(n, rel=0.25)
    # and the zone really is fine: nodes in the cube are about 1 mm apart
    X = mesh.nodes
    d, _ = cKDTree(X).query(X, k=2)
    inz = np.all((X >= [ZONE.XMin + 2, ZONE.YMin + 2, ZONE.ZMin + 2])
                 & (X <= [ZONE.XMax - 2, ZONE.YMax - 2, ZONE.ZMax - 2]), axis=1)
    assert inz.sum() > 1000
    assert np.median(d[inz, 1]) == pytest.approx(1.0, rel=0.15)


def test_fine_fields_over_the_whole_part_are_refused():
    shape = big_part()
    # a fine base spacing: the advice is local patterns
    assert nodebudget.box_bound(shape, mesher.build_field([fm.Uniform(2.0)]),
                                mesher.MAX_NODES_DEFAULT) > mesher.MAX_NODES_DEFAULT
    with pytest.raises(fm.MemoryLimitError, match="local patterns") as err:
        fm.mesh_shape(shape, [fm.Uniform(2.0)])
    assert "limit 20000000" in str(err.value)
    # a fine zone that fills most of the part: the advice is smaller or coarser zones
    big_zone = fm.Region(FreeCAD.BoundBox(100, 100, 100, 1900, 900, 400), spacing=2.0)
    with pytest.raises(fm.MemoryLimitError, match="smaller or coarser"):
        fm.mesh_shape(shape, [fm.Uniform(50.0), big_zone])


def test_a_refused_run_keeps_the_last_good_mesh():
    doc = FreeCAD.newDocument("gate")
    try:
        part = doc.addObject("Part::Feature", "Block")
        part.Shape = big_part()
        obj = fm.make_mesh(doc, part, [fm.Uniform(100.0)], order=1)
        doc.recompute()
        good = obj.FemMesh.NodeCount
        assert good > 0 and obj.Status.startswith("ok")
        obj.BaseSpacing = 2.0
        doc.recompute()
        assert "last good mesh kept" in obj.Status and "local patterns" in obj.Status
        assert obj.FemMesh.NodeCount == good
    finally:
        FreeCAD.closeDocument(doc.Name)
