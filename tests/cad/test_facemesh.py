# SPDX-License-Identifier: LGPL-2.1-or-later
"""Per-face triangles in (u, v): watertight, outward, seams and poles, boundary recovery."""
import numpy as np
import pytest
from hypothesis import given, settings, strategies as st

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
    "cone_apex": lambda: Part.makeCone(5, 0, 10),                      # apex: a pole
    "ellipsoid": lambda: Part.makeSphere(5).transformGeometry(         # B-spline with poles
        FreeCAD.Matrix(2, 0, 0, 0, 0, 1, 0, 0, 0, 0, 0.7, 0, 0, 0, 0, 1)),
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
    assert vol == pytest.approx(shape.Volume, rel=0.08)
    # every node of the NodeSet is used, and every triangle is well shaped
    assert len(np.unique(tris)) == ns.n
    ang = triangle_angles(ns.points, tris).min(axis=1)
    assert np.percentile(ang, 1) > 25 and ang.min() > 20      # poles included, unsmoothed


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
    from freecad_fuzzymesh.core import cdt
    from freecad_fuzzymesh.core.delaunay import delaunay_2d
    pts = np.array([[0, 0], [10, 0], [5, 0.4], [5, -0.4], [5, 3], [5, -3]], float)
    t0 = np.sort(delaunay_2d(pts), axis=1).tolist()
    assert not any({0, 1} <= set(t) for t in t0)
    tris, info = cdt.triangulate(pts, [[0, 1]], walls=[False], classify=False)
    assert any({0, 1} <= set(t) for t in tris.tolist())
    assert info["recovery_flips"] > 0
    # still a valid triangulation: all triangles counter-clockwise, area preserved
    a, b, c = pts[tris[:, 0]], pts[tris[:, 1]], pts[tris[:, 2]]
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


def _hand_nodeset(dom, h):
    """A NodeSet built here (vertices, edges at about h, a face lattice), independent of
    Domain.sample: edge nodes shared, face nodes kept h/2 away from the edges."""
    from freecad_fuzzymesh.cad.domain import NodeSet, VERTEX, EDGE, FACE
    ns = NodeSet()
    vids = ns.add(dom.vertex_points, VERTEX, np.arange(len(dom.vertices)), h)
    vpos = dom.vertex_points
    for ei, e in enumerate(dom.edges):
        n = max(1, int(round(e.Length / h)))
        t = np.linspace(e.FirstParameter, e.LastParameter, n + 1)
        pts = np.array([[p.x, p.y, p.z] for p in (e.valueAt(float(x)) for x in t)])
        ends = [int(vids[np.argmin(np.linalg.norm(vpos - pts[k], axis=1))]) for k in (0, -1)]
        ids = ns.add(pts[1:-1], EDGE, ei, h)
        ns.edge_nodes[ei] = (np.concatenate([[ends[0]], ids, [ends[1]]]).astype(np.int32), t)
    bnd = ns.points.copy()
    for fi, f in enumerate(dom.faces):
        u0, u1, v0, v1 = f.ParameterRange
        g = np.stack(np.meshgrid(np.arange(u0 + h / 2, u1, h), np.arange(v0 + h / 2, v1, h)),
                     -1).reshape(-1, 2)
        g[:, 0] += 0.25 * h * (np.arange(len(g)) % 2)
        keep = [f.isPartOfDomain(float(a), float(b)) for a, b in g]
        g = g[np.array(keep, bool)]
        pts = np.array([[p.x, p.y, p.z] for p in (f.valueAt(float(a), float(b)) for a, b in g)])
        far = np.array([np.linalg.norm(bnd - p, axis=1).min() > 0.5 * h for p in pts], bool)
        ns.add(pts[far], FACE, fi, h, uv=g[far])
    return ns


def test_edge_inside_a_face_stays_an_edge_and_keeps_both_sides():
    V = FreeCAD.Vector
    base = Part.makePlane(40, 40)
    rib = Part.makePlane(40, 10, V(0, 20, 0), V(0, 1, 0))        # its foot lies inside base
    shape = Part.makeCompound(base.generalFuse([rib])[0].Faces)
    big = [i for i, f in enumerate(shape.Faces) if abs(f.Area - 1600) < 1e-6][0]
    assert any(e.Orientation == "Internal" for e in shape.Faces[big].Edges)
    dom = Domain(shape)
    ns = _hand_nodeset(dom, 2.0)
    fmr = facemesh.FaceMesher(dom, ns)
    tris = fmr.mesh_face(big)
    assert SurfaceMesh(ns.points, tris).area() == pytest.approx(1600.0, rel=1e-9)
    inner = [i for i, e in enumerate(shape.Faces[big].Edges) if e.Orientation == "Internal"][0]
    ei = fmr.emap[shape.Faces[big].Edges[inner].hashCode()]
    ids, _ = fmr.edge_nodes(ei)
    mesh_edges = {tuple(sorted(x)) for t in tris.tolist() for x in ((t[0], t[1]), (t[1], t[2]),
                                                                     (t[2], t[0]))}
    assert all(tuple(sorted((a, b))) in mesh_edges for a, b in zip(ids[:-1], ids[1:]))


@settings(max_examples=8, deadline=None)
@given(st.sampled_from(["box", "cylinder", "sphere", "torus", "plate_with_hole", "cap"]),
       st.floats(0.7, 2.5))
def test_watertight_at_any_spacing(name, h):
    shape = SOLIDS[name]()
    dom, ns, per_face, tris = _mesh(shape, h)
    s = SurfaceMesh(ns.points, tris)
    assert s.is_closed()
    assert s.euler_characteristic() == 2 - 2 * (name in ("torus", "plate_with_hole"))
    assert _signed_volume(ns.points, tris) > 0
