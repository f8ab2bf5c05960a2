# SPDX-License-Identifier: LGPL-2.1-or-later
"""Boundary-conforming solid meshes on the suite of issue 5.

For each part: the boundary of the tetrahedra is exactly the surface mesh (closed, manifold,
each surface triangle used once); shared faces of a CompSolid are faces of both regions;
volume within 0.5 % on curved parts at spacing <= R/10 (1e-9 on planar ones); boundary nodes
on the shape; no inverted or zero-volume element; node spacing follows the field.
"""
import math

import numpy as np
import pytest
from scipy.spatial import cKDTree

import FreeCAD
import Part

import freecad_fuzzymesh as fm
from freecad_fuzzymesh.cad.domain import Domain
from freecad_fuzzymesh.core.mesh import TET_FACES
from freecad_fuzzymesh.core.quality import tet_volumes

V = FreeCAD.Vector


def plate_with_hole():
    return Part.makeBox(30, 20, 4).cut(Part.makeCylinder(5, 4, V(15, 10, 0)))


def bracket():
    """An L bracket, filleted inside, with two holes in its base and one in its wall."""
    base = Part.makeBox(45, 20, 5).fuse(Part.makeBox(5, 20, 30)).removeSplitter()
    inner = [e for e in base.Edges if abs(e.BoundBox.XMin - 5) < 1e-6 and abs(e.BoundBox.XMax - 5) < 1e-6
             and abs(e.BoundBox.ZMin - 5) < 1e-6 and abs(e.BoundBox.ZMax - 5) < 1e-6]
    b = base.makeFillet(5, inner)
    for x in (22, 36):
        b = b.cut(Part.makeCylinder(5, 5, V(x, 10, 0)))
    return b.cut(Part.makeCylinder(5, 5, V(0, 10, 20), V(1, 0, 0)))


def revolved():
    pts = [V(10, 0, 0), V(17, 0, 0), V(17, 0, 4), V(13, 0, 8), V(13, 0, 12), V(10, 0, 12)]
    face = Part.Face(Part.makePolygon(pts + [pts[0]]))
    return face.revolve(V(0, 0, 0), V(0, 0, 1), 360)


def lofted():
    def section(z, r, k):
        pts = [V(r * (1 + 0.25 * math.cos(3 * t + k)) * math.cos(t),
                 0.7 * r * math.sin(t), z) for t in np.linspace(0, 2 * math.pi, 13)[:-1]]
        c = Part.BSplineCurve()
        c.interpolate(pts, PeriodicFlag=True)
        return Part.Wire(c.toShape())
    return Part.makeLoft([section(0, 20, 0), section(25, 14, 0.5), section(50, 18, 1.0)], True)


def compsolid():
    """A box and a cylinder inside it, fused into two solids that share the cylinder wall."""
    a = Part.makeBox(30, 20, 20)
    b = Part.makeCylinder(6, 20, V(15, 10, 0))
    return a.generalFuse([b])[0]


def thin_walled():
    """An open box, walls 2 mm: the top face of the box itself removed by makeThickness."""
    box = Part.makeBox(60, 40, 30)
    top = next(f for f in box.Faces if abs(f.CenterOfMass.z - 30) < 1e-9)
    return box.makeThickness([top], -2.0, 1e-3)


# name: (shape, spacing, smallest radius of curvature or None for planar parts)
SUITE = {
    "box": (lambda: Part.makeBox(50, 30, 20), 3.0, None),
    "plate_with_hole": (plate_with_hole, 0.5, 5.0),
    "sphere": (lambda: Part.makeSphere(20), 2.0, 20.0),
    "torus": (lambda: Part.makeTorus(8, 4), 0.4, 4.0),
    "bracket": (bracket, 0.5, 5.0),
    "revolved": (revolved, 1.0, 10.0),
    "lofted": (lofted, 1.2, 12.0),
    "compsolid": (compsolid, 0.6, 6.0),
    "thin_walled": (thin_walled, 1.0, None),
}


@pytest.fixture(scope="module", params=sorted(SUITE))
def case(request):
    make, h, radius = SUITE[request.param]
    shape = make()
    assert shape.isValid()
    mesh = fm.mesh_shape(shape, [fm.Uniform(spacing=h)], order=1)
    return request.param, shape, h, radius, mesh


def test_boundary_is_exactly_the_surface_mesh(case):
    name, shape, h, radius, mesh = case
    assert mesh.stats["conforming"], name
    tets = mesh.elements
    f = tets[:, TET_FACES].reshape(-1, 3)
    key = np.sort(f, axis=1)
    uniq, inv, cnt = np.unique(key, axis=0, return_inverse=True, return_counts=True)
    assert cnt.max() <= 2
    boundary = np.sort(mesh.boundary, axis=1)
    once = uniq[cnt == 1]
    # every boundary face of the tetrahedra is a surface triangle and vice versa
    assert len(once) == len(boundary)
    assert np.array_equal(np.unique(boundary, axis=0), once)
    # closed and manifold
    e = np.sort(np.concatenate([boundary[:, [0, 1]], boundary[:, [1, 2]], boundary[:, [0, 2]]]), axis=1)
    _, ecnt = np.unique(e, axis=0, return_counts=True)
    assert (ecnt == 2).all()
    assert (mesh.boundary_face_ids >= 0).all()


def test_compsolid_regions_share_their_faces():
    shape = compsolid()
    mesh = fm.mesh_shape(shape, [fm.Uniform(spacing=1.2)], order=1)
    g = mesh.element_groups
    assert set(g) == {"Solid1", "Solid2"}
    assert len(g["Solid1"]) + len(g["Solid2"]) == len(mesh.elements)
    faces = []
    for k in ("Solid1", "Solid2"):
        f = mesh.elements[g[k]][:, TET_FACES].reshape(-1, 3)
        key = np.sort(f, axis=1)
        u, c = np.unique(key, axis=0, return_counts=True)
        faces.append(u[c == 1])
    a = {tuple(x) for x in faces[0]}
    b = {tuple(x) for x in faces[1]}
    shared = a & b
    assert len(shared) > 20
    # the shared faces are those on the cylinder wall
    pts = mesh.nodes[np.array(sorted(shared))]
    assert np.abs(np.hypot(pts[..., 0] - 15, pts[..., 1] - 10) - 6).max() < 1e-6
    for k, so in zip(("Solid1", "Solid2"), shape.Solids):
        v = tet_volumes(mesh.nodes, mesh.elements[g[k]]).sum()
        assert abs(v / so.Volume - 1) < 0.01


def reference_volume(shape):
    """The CAD volume.  For free-form (B-spline) faces OCC's mass properties are not exact
    (on the lofted part here they are 3.6 % high), so the reference is the volume of a fine
    tessellation, which converges (27339.7, 27353.6, 27356.0 at tolerances 0.1, 0.01, 0.002; 0.01 is used)."""
    if not any(isinstance(f.Surface, Part.BSplineSurface) for f in shape.Faces):
        return shape.Volume
    V, T = Domain(shape).boundary_triangulation(0.01)
    p = V[T]
    return math.fsum(np.einsum("ij,ij->i", p[:, 0], np.cross(p[:, 1], p[:, 2]))) / 6.0


def test_volume(case):
    name, shape, h, radius, mesh = case
    err = abs(mesh.volume() / reference_volume(shape) - 1)
    if radius is None:
        assert err <= 1e-9, (name, err)
    else:
        assert h <= radius / 10 + 1e-12
        assert err <= 0.005, (name, err)


def test_no_inverted_or_flat_element(case):
    name, shape, h, radius, mesh = case
    vol = tet_volumes(mesh.nodes, mesh.elements)
    assert vol.min() > 1e-6 * h ** 3, name


def test_boundary_nodes_on_the_shape(case):
    name, shape, h, radius, mesh = case
    ids = np.unique(mesh.boundary)
    rng = np.random.default_rng(0)
    sample = rng.choice(ids, size=min(200, len(ids)), replace=False)
    d = Domain(shape).distance_to_shape(mesh.nodes[sample])
    assert d.max() <= 1e-6, (name, d.max())


def test_spacing_follows_the_field(case):
    """Node spacing against the field the mesher used: the Uniform spacing, bounded by the
    geometry's pattern (finer in the thin walls, at the small radii)."""
    from freecad_fuzzymesh.mesher import build_field
    name, shape, h, radius, mesh = case
    field = build_field([fm.Uniform(spacing=h)], shape=shape, feature_size=True)
    d, _ = cKDTree(mesh.nodes).query(mesh.nodes, k=2)
    ratio = np.median(d[:, 1] / field.spacing(mesh.nodes))
    assert 0.85 <= ratio <= 1.15, (name, ratio)
