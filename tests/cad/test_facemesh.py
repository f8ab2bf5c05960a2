"""Per-face triangles in (u, v): watertight, outward, seams and poles, boundary recovery."""
import numpy as np
import pytest

FreeCAD = pytest.importorskip("FreeCAD")
import Part  # noqa: E402

from freecad_fuzzymesh.cad.domain import Domain  # noqa: E402
from freecad_fuzzymesh.cad import facemesh  # noqa: E402
from freecad_fuzzymesh.core.density import SpacingField  # noqa: E402
from freecad_fuzzymesh.core.patterns import UniformCore  # noqa: E402
from freecad_fuzzymesh.core.surface import SurfaceMesh  # noqa: E402
from freecad_fuzzymesh.core.quality import triangle_angles  # noqa: E402


def _mesh(shape, h):
    dom = Domain(shape)
    ns = dom.sample(SpacingField([UniformCore(h)]))
    per_face = facemesh.mesh_faces(dom, ns)
    tris = np.vstack([per_face[f] for f in sorted(per_face)])
    return dom, ns, per_face, tris


def _signed_volume(p, t):
    return np.einsum("ij,ij->i", p[t[:, 0]], np.cross(p[t[:, 1]], p[t[:, 2]])).sum() / 6.0


SOLIDS = {
    "box": lambda: Part.makeBox(10, 6, 4),
    "cylinder": lambda: Part.makeCylinder(3, 8),                       # seam
    "sphere": lambda: Part.makeSphere(5),                              # seam + two poles
    "cap": lambda: Part.makeSphere(5, FreeCAD.Vector(), FreeCAD.Vector(0, 0, 1), 30, 90),
    "plate_with_hole": lambda: Part.makeBox(20, 10, 2).cut(
        Part.makeCylinder(2, 2, FreeCAD.Vector(10, 5, 0))),            # inner wire
    "torus": lambda: Part.makeTorus(6, 2),                             # doubly periodic
}


@pytest.mark.parametrize("name", sorted(SOLIDS))
def test_closed_manifold_outward(name):
    shape = SOLIDS[name]()
    dom, ns, per_face, tris = _mesh(shape, 1.0)
    s = SurfaceMesh(ns.points, tris)
    assert s.is_closed(), name                      # watertight, every edge twice, opposite
    assert s.euler_characteristic() == 2 - 2 * (name in ("torus", "plate_with_hole"))
    vol = _signed_volume(ns.points, tris)
    assert vol > 0                                 # outward: positive enclosed volume
    assert vol == pytest.approx(shape.Volume, rel=0.06)
    # every node of the NodeSet is used, and every triangle is well shaped
    assert len(np.unique(tris)) == ns.n
    ang = triangle_angles(ns.points, tris).min(axis=1)
    assert np.percentile(ang, 1) > 25 and ang.min() > 25      # poles included


def test_triangles_lie_on_their_face():
    shape = SOLIDS["cylinder"]()
    dom, ns, per_face, _ = _mesh(shape, 1.0)
    for fi, t in per_face.items():
        c = ns.points[t].mean(axis=1)
        d = np.linalg.norm(dom.project_to_face(fi, c) - c, axis=1)
        assert d.max() < 0.1                        # chordal error of a 1 mm mesh on R 3


def test_reversed_face_turns_round():
    face = Part.makePlane(4, 4)
    dom, ns, per_face, tris = _mesh(face, 1.0)
    n0 = np.cross(*(ns.points[tris[:, k]] - ns.points[tris[:, 0]] for k in (1, 2)))
    rev = face.reversed()
    dom, ns, _, tris_r = _mesh(rev, 1.0)
    n1 = np.cross(*(ns.points[tris_r[:, k]] - ns.points[tris_r[:, 0]] for k in (1, 2)))
    assert (n0[:, 2] > 0).all() and (n1[:, 2] < 0).all()


def test_boundary_segment_recovered_by_flips():
    # a Delaunay triangulation of these points has no edge 0-1: points 2, 3 sit close to it
    pts = np.array([[0, 0], [10, 0], [5, 0.4], [5, -0.4], [5, 3], [5, -3]], float)
    tris, nbr = facemesh._triangulate(pts)
    tri = facemesh._Triangulation([tuple(p) for p in pts], tris.tolist(), nbr.tolist())
    assert not tri.has_edge(0, 1)
    assert tri.recover(0, 1)
    assert tri.has_edge(0, 1)
    # still a valid triangulation: all triangles counter-clockwise, area preserved
    t = np.array(tri.t)
    a, b, c = pts[t[:, 0]], pts[t[:, 1]], pts[t[:, 2]]
    cr = (b[:, 0] - a[:, 0]) * (c[:, 1] - a[:, 1]) - (b[:, 1] - a[:, 1]) * (c[:, 0] - a[:, 0])
    assert (cr > 0).all()
    hull = 0.5 * cr.sum()
    assert hull == pytest.approx(2 * 0.5 * 10 * 3)   # the rhombus 0-4-1-5


def test_open_shell_of_picked_faces_shares_edge_nodes():
    box = Part.makeBox(10, 10, 10)
    faces = Part.makeCompound([box.Faces[0], box.Faces[2], box.Faces[4]])   # three around a corner
    dom, ns, per_face, tris = _mesh(faces, 2.0)
    s = SurfaceMesh(ns.points, tris)
    assert s.is_manifold() and not s.is_closed()
    assert len(s.boundary_loops()) == 1            # conforming along the shared edges
