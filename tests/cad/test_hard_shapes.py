# SPDX-License-Identifier: LGPL-2.1-or-later
"""Shapes that real STEP parts bring, built here: each meshes conforming and valid.

Faces split along their periodic direction (two half cylinders, two half cones meeting at
the apex), a periodic face cut along its seam line, strips narrower than the spacing, edges
shorter than it, sphere and cone poles, a torus, a B-spline face with a poor
parametrisation, a B-spline ellipsoid (poles, seam, C0 surface) cones that taper to a
small or needle-thin end, and cones with their apex (made by Part and by a revolution) (edges that meet only within a STEP file's tolerance come from the corpus
test, tests/cad/test_corpus.py).  Every mesh must have
a boundary that is exactly its surface mesh (closed, manifold), no inverted element, and
the volume of the solid within the chordal error its spacing allows.
"""
import math

import numpy as np
import pytest

import FreeCAD
import Part

import freecad_fuzzymesh as fm
from freecad_fuzzymesh.core.mesh import TET_FACES

V = FreeCAD.Vector


def split_rod():
    """A rod of two half cylinders: its side is two faces, each narrower than 2 spacings."""
    a = Part.makeCylinder(5, 200, V(0, 0, 0), V(0, 0, 1), 180)
    b = a.copy()
    b.rotate(V(0, 0, 0), V(0, 0, 1), 180)
    return a.fuse(b).Solids[0]


def split_cone():
    """A cone of two half cones that meet at the apex."""
    a = Part.makeCone(50, 0, 100, V(0, 0, 0), V(0, 0, 1), 180)
    b = a.copy()
    b.rotate(V(0, 0, 0), V(0, 0, 1), 180)
    return a.fuse(b).Solids[0]


def seam_cut():
    """A half cylinder whose cut plane holds the cylinder's seam line."""
    return Part.makeCylinder(10, 20).common(Part.makeBox(30, 30, 30, V(-15, 0, -5))).Solids[0]


def chamfer_strip():
    """A block with a chamfer of 0.4 mm: a planar strip face far narrower than h = 6."""
    box = Part.makeBox(60, 30, 20)
    edge = [e for e in box.Edges if abs(e.BoundBox.ZMin - 20) < 1e-9 and
            abs(e.BoundBox.ZMax - 20) < 1e-9 and abs(e.BoundBox.YMin - 30) < 1e-9][0]
    return box.makeChamfer(0.4, [edge]).Solids[0]


def short_edges():
    """A block with a 0.5 mm step: edges far shorter than h = 5."""
    return Part.makeBox(50, 30, 20).fuse(Part.makeBox(20, 30, 0.5, V(0, 0, 20))).removeSplitter(
        ).Solids[0]


def sphere():
    return Part.makeSphere(20)


def torus():
    return Part.makeTorus(30, 8)


def ellipsoid():
    """A sphere scaled to semi-axes 30, 15, 10: one rational B-spline face, C0 in v, a seam
    and two poles, where the scale of u falls far below its mean."""
    m = FreeCAD.Matrix()
    m.scale(3, 1.5, 1)
    return Part.makeSphere(10).transformGeometry(m).Solids[0]


def tapered_pin():
    """A cone from radius 15 down to 0.3 over 40: 50 times narrower in u at its small end
    than on average (the scaled (u, v) plane folds there; the rolled-out cone does not)."""
    return Part.makeCone(15, 0.3, 40)


def needle_cone():
    """A cone whose top is a disc of radius 0.01, two thousandths of the spacing."""
    return Part.makeCone(15, 0.01, 40)


def cone_on_apex():
    """A full cone standing on its apex: the apex a degenerated edge of the cone face."""
    return Part.makeCone(0, 15, 40)


def revolved_cone():
    """A triangle revolved about one of its sides: a cone face made by the revolution, its
    apex at the parameter origin (radius 0 at v = 0), and a disc."""
    tri = Part.makePolygon([V(0, 0, 0), V(10, 0, 20), V(0, 0, 20), V(0, 0, 0)])
    return Part.Face(tri).revolve(V(0, 0, 0), V(0, 0, 1), 360).Solids[0]


def poor_bspline():
    """An extrusion of a B-spline through clustered points: its u runs very unevenly."""
    xs = np.concatenate([np.linspace(0, 1, 12), np.linspace(1.5, 60, 5)])
    pts = [V(float(x), 8 * math.sin(x / 10.0), 0) for x in xs]
    curve = Part.BSplineCurve()
    curve.interpolate(pts)
    edge = curve.toShape()
    wire = Part.Wire([edge, Part.makeLine(pts[-1], V(60, -20, 0)),
                      Part.makeLine(V(60, -20, 0), V(0, -20, 0)),
                      Part.makeLine(V(0, -20, 0), pts[0])])
    return Part.Face(wire).extrude(V(0, 0, 15))


CASES = [
    ("split_rod", split_rod, 8.0, 0.05),
    ("split_cone", split_cone, 7.0, 0.05),
    ("seam_cut", seam_cut, 3.0, 0.05),
    ("chamfer_strip", chamfer_strip, 6.0, 0.01),
    ("short_edges", short_edges, 5.0, 0.01),
    ("sphere", sphere, 4.0, 0.05),
    ("torus", torus, 4.0, 0.05),
    ("poor_bspline", poor_bspline, 3.0, 0.02),
    ("ellipsoid", ellipsoid, 4.2, 0.02),
    ("ellipsoid_fine", ellipsoid, 2.1, 0.02),
    ("tapered_pin", tapered_pin, 1.7, 0.02),
    ("needle_cone", needle_cone, 2.3, 0.02),
    ("cone_on_apex", cone_on_apex, 4.7, 0.03),
    ("cone_on_apex_fine", cone_on_apex, 0.78, 0.02),
    ("revolved_cone", revolved_cone, 0.69, 0.02),
]


def _boundary(tets):
    f = tets[:, TET_FACES].reshape(-1, 3)
    key = np.sort(f, axis=1)
    _, inv, cnt = np.unique(key, axis=0, return_inverse=True, return_counts=True)
    return f[cnt[inv.ravel()] == 1]


@pytest.fixture(scope="module", params=CASES, ids=[c[0] for c in CASES])
def meshed(request):
    name, build, h, tol = request.param
    shape = build()
    assert shape.isValid() and shape.ShapeType == "Solid", name
    return name, shape, tol, fm.mesh_shape(shape, [fm.Uniform(spacing=h)])


def test_boundary_is_the_closed_surface_mesh(meshed):
    name, shape, _, mesh = meshed
    assert mesh.stats["conforming"], name
    bnd = _boundary(mesh.elements)
    assert np.array_equal(np.unique(np.sort(bnd, axis=1), axis=0),
                          np.unique(np.sort(mesh.boundary[:, :3], axis=1), axis=0)), name
    e = np.sort(np.concatenate([bnd[:, [0, 1]], bnd[:, [1, 2]], bnd[:, [2, 0]]]), axis=1)
    _, cnt = np.unique(e, axis=0, return_counts=True)
    assert (cnt == 2).all(), name


def test_valid_and_volume_within_the_chordal_error(meshed):
    name, shape, tol, mesh = meshed
    q = mesh.quality()
    assert q["inverted"] == 0, name
    assert abs(mesh.volume() / shape.Volume - 1.0) < tol, (name, mesh.volume(), shape.Volume)


def test_every_cad_face_has_boundary_triangles(meshed):
    name, shape, _, mesh = meshed
    ids = set(mesh.boundary_face_ids.tolist())
    assert ids == set(range(len(shape.Faces))), name
