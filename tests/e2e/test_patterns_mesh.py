# SPDX-License-Identifier: LGPL-2.1-or-later
"""Node patterns in real meshes (issue 4): spacing at a hole, node-count control, gradation.

The 50 000-node cases run with FUZZYMESH_SLOW=1; the 500 000-node case is a benchmark
(``bench/bench_density.py --target 500000``), too slow for a test run.
"""
import os
import sys

sys.path.append("/usr/lib/freecad/lib")

import numpy as np  # noqa: E402
import pytest  # noqa: E402
from scipy.spatial import cKDTree  # noqa: E402

FreeCAD = pytest.importorskip("FreeCAD")
import Part  # noqa: E402

import freecad_fuzzymesh as fm  # noqa: E402
from freecad_fuzzymesh.core.mesh import TET_EDGES  # noqa: E402

SLOW = os.environ.get("FUZZYMESH_SLOW") == "1"


def plate_with_hole():
    return Part.makeBox(100, 40, 10).cut(Part.makeCylinder(5, 10, FreeCAD.Vector(50, 20, 0)))


def bracket():
    s = Part.makeBox(80, 50, 8).fuse(Part.makeBox(8, 50, 40))
    for x, y in ((25, 15), (25, 35), (55, 15), (55, 35)):
        s = s.cut(Part.makeCylinder(4, 8, FreeCAD.Vector(x, y, 0)))
    s = s.cut(Part.makeCylinder(5, 8, FreeCAD.Vector(0, 25, 25), FreeCAD.Vector(1, 0, 0)))
    return s.removeSplitter()


def walls(shape):
    return [f for f in shape.Faces if isinstance(f.Surface, Part.Cylinder)]


def nn_distance(X):
    d, _ = cKDTree(X).query(X, k=2)
    return d[:, 1]


@pytest.fixture(scope="module")
def plate_mesh():
    plate = plate_with_hole()
    return fm.mesh_shape(plate, [fm.Uniform(4.0), fm.Hole(walls(plate)[0], 0.5, 15.0)],
                         kind="solid")


def test_hole_spacing_at_the_rim_and_beyond_the_extent(plate_mesh):
    X = plate_mesh.nodes
    rim = np.abs(np.hypot(X[:, 0] - 50, X[:, 1] - 20) - 5.0)
    nn = nn_distance(X)
    near, far = np.median(nn[rim <= 1.0]), np.median(nn[rim > 15.0])
    print("median nearest-neighbour distance: rim %.3f (0.5), beyond the extent %.3f (4)"
          % (near, far))
    assert near == pytest.approx(0.5, rel=0.15)
    assert far == pytest.approx(4.0, rel=0.15)


@pytest.mark.parametrize("part", ["plate", "bracket"])
@pytest.mark.parametrize("target", [5000] + ([50000] if SLOW else []))
def test_target_nodes(part, target):
    shape = plate_with_hole() if part == "plate" else bracket()
    pats = [fm.Uniform(4.0)] + [fm.Hole(w, 0.8, 10.0) for w in walls(shape)]
    m = fm.mesh_shape(shape, pats, kind="solid", target_nodes=target)
    print("%s: target %d, %d nodes" % (part, target, len(m.nodes)))
    assert len(m.nodes) == pytest.approx(target, rel=0.05)


def edge_jumps(mesh):
    """Per mesh edge: (jump, length / local spacing), the local spacing of a node being the
    mean length of its edges and the jump the ratio of the two nodes' local spacings."""
    T = mesh.corner_elements()
    E = np.unique(np.sort(T[:, TET_EDGES].reshape(-1, 2), axis=1), axis=0)
    L = np.linalg.norm(mesh.nodes[E[:, 0]] - mesh.nodes[E[:, 1]], axis=1)
    n = len(mesh.nodes)
    s = np.bincount(E[:, 0], L, n) + np.bincount(E[:, 1], L, n)
    c = np.bincount(E[:, 0], None, n) + np.bincount(E[:, 1], None, n)
    s /= np.maximum(c, 1)
    a, b = s[E[:, 0]], s[E[:, 1]]
    return np.maximum(a, b) / np.minimum(a, b), L / np.minimum(a, b)


def test_overlapping_patterns_with_gradation_have_no_spacing_jump():
    box = Part.makeBox(60, 30, 10)
    ratio = 1.3
    pats = [fm.Uniform(4.0), fm.Corner((0, 0, 10), 0.6, 6.0),
            fm.EdgeRefinement([[0, 0, 10], [60, 0, 10]], 1.0, 3.0),
            fm.Region(FreeCAD.BoundBox(20, 10, 0, 35, 20, 10), 1.2)]
    uniform = fm.mesh_shape(box, [fm.Uniform(2.5)], kind="solid")
    graded = fm.mesh_shape(box, pats, kind="solid", gradation=ratio)
    # a uniform mesh sets the noise of the measure: its 99th percentile jump
    noise = np.percentile(edge_jumps(uniform)[0], 99)
    jump, rel_len = edge_jumps(graded)
    allowed = (1.0 + (ratio - 1.0) * rel_len) * noise
    print("99th percentile jump / allowed: %.3f (uniform noise %.3f)"
          % (np.percentile(jump / allowed, 99), noise))
    assert np.percentile(jump / allowed, 99) <= 1.0
    # without the limit the same patterns do jump (the measure has teeth)
    raw = fm.mesh_shape(box, pats, kind="solid")
    jump, rel_len = edge_jumps(raw)
    assert np.percentile(jump / ((1.0 + (ratio - 1.0) * rel_len) * noise), 99) > 1.0


def domain_samples(shape, field):
    from freecad_fuzzymesh.core import inout, nodecount
    pts, tris = shape.tessellate(1e-3 * shape.BoundBox.DiagonalLength)
    V = np.array([[p.x, p.y, p.z] for p in pts])
    T = np.array(tris, dtype=np.int32)
    bb = shape.BoundBox
    edges = [np.array([[p.x, p.y, p.z] for p in e.discretize(Number=max(8, int(e.Length)))])
             for e in shape.Edges if not e.Degenerated]
    return nodecount.DomainSamples.build(
        field, bbox=((bb.XMin, bb.YMin, bb.ZMin), (bb.XMax, bb.YMax, bb.ZMax)),
        inside=lambda P: inout.inside(V, T, P), surface=(V, T), edges=edges,
        n_vertices=len(shape.Vertexes))


def test_node_count_prediction_guards_the_packing_constants():
    """The measured constants (core.nodecount.PACKING) predict an unseen case within 10 %;
    when this fails the node generator has changed: re-run bench_density.py --packing."""
    from freecad_fuzzymesh.core import nodecount
    from freecad_fuzzymesh.core.density import SpacingField
    shape = plate_with_hole()
    pats = [fm.Uniform(3.5), fm.Hole(walls(shape)[0], 0.7, 10.0)]
    field = SpacingField([p.to_core() for p in pats])
    pred = nodecount.predict(field, domain_samples(shape, field))
    m = fm.mesh_shape(shape, pats, kind="solid", smoothing=0)
    print("predicted %.0f, meshed %d" % (pred, len(m.nodes)))
    assert pred == pytest.approx(len(m.nodes), rel=0.10)
