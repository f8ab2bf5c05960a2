# SPDX-License-Identifier: LGPL-2.1-or-later
"""Real STEP parts: the hardest solids of the corpus, meshed with the default settings.

Ten files from public CAD libraries and CAx test rounds (tests/data/step, sources and
licences in tests/data/SOURCES.md; the whole corpus runs in bench/bench_corpus.py) with
what real parts bring: thin walls and narrow gaps, strips and edges far under the spacing,
split periodic faces, cone apices, B-spline exports, edges that meet only within the file's
tolerance, an assembly of 18 bodies.  Each listed solid is meshed at h = diag / 25 (its
bounding-box diagonal), one also at order 2, and must meet the targets of real parts:

* conforming: the boundary of the tetrahedra is exactly the surface mesh, closed and
  manifold, and no element is inverted (tetra10: no non-positive Jacobian);
* the volume within 1 % of the solid's (of a fine tessellation where OpenCASCADE's
  ``Shape.Volume`` disagrees with it by more than 0.2 %);
* the smallest dihedral angle at least 5 degrees, or at least 90 % of the smallest angle
  two faces of the solid make at a convex edge (the geometry's own), and the
  1st-percentile dihedral angle at least 25 degrees.
A solid that OpenCASCADE's own check finds invalid (the lever of the CAx-IF round bm2) may
fail, but loudly: a MeshingError that names the solid, the faces and what the check found.
"""
import math
import os

import numpy as np
import pytest

import Part

import freecad_fuzzymesh as fm
from freecad_fuzzymesh.core import quality
from freecad_fuzzymesh.core.mesh import TET_FACES
from freecad_fuzzymesh.errors import MeshingError

DATA = os.path.join(os.path.dirname(os.path.dirname(os.path.abspath(__file__))), "data", "step")
DIVISIONS = 25

CASES = [   # (file, solid number, order)
    ("occt_occ2368.step", 1, 1),             # 0.1 mm edges, cone and torus fillets
    ("pyocc_multiple_shapes_root.step", 2, 1),   # small cylinders, strips
    ("pyocc_multiple_shapes_root.step", 3, 1),   # a rib thinner than h
    ("trimesh_featuretype.step", 1, 1),      # 96 faces: pockets, holes, fillets
    ("trimesh_base_interface_ap203.step", 1, 1),  # long strips, coplanar quads
    ("caxif_xr2_rod.step", 1, 1),            # a rod of two half cylinders
    ("caxif_pr1_ct.step", 4, 1),             # two half cones meeting at the apex
    ("occt_bug28345_part.step", 2, 1),       # a small part of cylinders and cones
    ("caxif_io1_bspline_ca214.step", 1, 1),  # every face a B-spline
    ("caxif_as1_assembly_tu203.step", 11, 1),     # B-spline planes, STEP tolerances
    ("trimesh_featuretype.step", 1, 2),      # second order on the geometry
]


def _solid(name, k):
    shape = Part.Shape()
    shape.read(os.path.join(DATA, name))
    return shape.Solids[k - 1]


def _reference_volume(solid):
    pts, tris = solid.tessellate(1e-4 * solid.BoundBox.DiagonalLength)
    P = np.array([tuple(p) for p in pts])
    T = np.asarray(tris, np.int64).reshape(-1, 3)
    tess = float(np.einsum("ij,ij->i", P[T[:, 0]], np.cross(P[T[:, 1]], P[T[:, 2]])).sum()) / 6
    return tess if abs(solid.Volume - tess) > 2e-3 * abs(tess) else solid.Volume


def _smallest_wedge(solid, samples=5):
    """Smallest interior angle (degrees) of two faces at a convex edge of *solid*."""
    owners = {}
    for face in solid.Faces:
        for e in face.Edges:
            owners.setdefault(e.hashCode(), []).append((face, e))
    best = 180.0
    for pairs in owners.values():
        if len(pairs) != 2:
            continue
        (f1, e1), (f2, _) = pairs
        if e1.Degenerated or e1.Length <= 0:
            continue
        for t in np.linspace(e1.FirstParameter, e1.LastParameter, samples + 2)[1:-1]:
            p = e1.valueAt(float(t))
            tang = e1.tangentAt(float(t))
            if e1.Orientation == "Reversed":
                tang = -tang
            n1 = f1.normalAt(*f1.Surface.parameter(p))
            n2 = f2.normalAt(*f2.Surface.parameter(p))
            inward = n1.cross(tang)
            if inward.Length > 0 and inward.dot(n2) < 0:
                best = min(best, 180.0 - math.degrees(n1.getAngle(n2)))
    return best


@pytest.fixture(scope="module", params=CASES,
                ids=["%s-s%d-o%d" % c for c in CASES])
def meshed(request):
    name, k, order = request.param
    solid = _solid(name, k)
    h = solid.BoundBox.DiagonalLength / DIVISIONS
    return request.param, solid, fm.mesh_shape(solid, [fm.Uniform(spacing=h)], order=order)


def test_conforming_closed_and_valid(meshed):
    case, solid, mesh = meshed
    assert mesh.stats["conforming"], case
    tets = mesh.corner_elements()
    f = tets[:, TET_FACES].reshape(-1, 3)
    key = np.sort(f, axis=1)
    _, inv, cnt = np.unique(key, axis=0, return_inverse=True, return_counts=True)
    bnd = f[cnt[inv.ravel()] == 1]
    assert np.array_equal(np.unique(np.sort(bnd, axis=1), axis=0),
                          np.unique(np.sort(mesh.boundary[:, :3], axis=1), axis=0)), case
    e = np.sort(np.concatenate([bnd[:, [0, 1]], bnd[:, [1, 2]], bnd[:, [2, 0]]]), axis=1)
    _, ecnt = np.unique(e, axis=0, return_counts=True)
    assert (ecnt == 2).all(), case
    assert mesh.quality()["inverted"] == 0, case
    if mesh.order == 2:
        assert quality.tet10_jacobian_ratios(mesh.nodes, mesh.elements).min() > 0, case


def test_volume_within_one_percent(meshed):
    case, solid, mesh = meshed
    ref = _reference_volume(solid)
    assert abs(mesh.volume() / ref - 1.0) <= 0.01, (case, mesh.volume(), ref)


def test_no_slivers(meshed):
    case, solid, mesh = meshed
    q = quality.tet_summary(mesh.nodes, mesh.corner_elements())
    assert q["min_dihedral_deg"] >= min(5.0, 0.9 * _smallest_wedge(solid)), (case, q)
    assert q["p1_dihedral_deg"] >= 25.0, (case, q)


def test_invalid_solid_fails_loudly():
    """The bm2 lever: Part's BOP check reports BOPAlgo_InvalidCurveOnSurface, and a rib end
    lies 0.1 mm inside the boss it meets; the surface cannot be recovered there."""
    solid = _solid("caxif_bm2_lever.step", 1)
    with pytest.raises(ValueError):
        solid.check(True)
    h = solid.BoundBox.DiagonalLength / DIVISIONS
    with pytest.raises(MeshingError) as err:
        fm.mesh_shape(solid, [fm.Uniform(spacing=h)])
    msg = str(err.value)
    assert msg.startswith("solid 1:"), msg
    assert "not a valid solid" in msg and "InvalidCurveOnSurface" in msg, msg
    assert err.value.solid == 1 and err.value.face is not None, msg


def test_outside_cubes_pruned_keep_every_inside_region():
    """gmsh_part (from the corpus; its licence keeps it out of tests/data): graded octree
    cubes found wholly outside the solid stay big next to layers of small boundary cubes.
    The kernel's neighbour probes must not reach across those layers (a probe a quarter of
    the big cube's side out joined an inside region to the outside and dropped 7 % of the
    volume nodes): pruned or not, the volume nodes are the same."""
    from test_geomeval import corpus_dir
    from freecad_fuzzymesh import mesher
    from freecad_fuzzymesh.core import nodes as core_nodes
    path = corpus_dir()
    assert path is not None, "no STEP corpus found: set FUZZYMESH_CORPUS"
    solid = Part.read(os.path.join(path, "gmsh_part.step")).Solids[0]
    calls = []
    fill = core_nodes.fill_volume

    def keep(*a, **k):
        calls.append((a, dict(k)))
        return fill(*a, **k)
    mesher.core_nodes.fill_volume = keep
    try:
        fm.mesh_shape(solid, [fm.Uniform(spacing=solid.BoundBox.DiagonalLength / DIVISIONS)])
    finally:
        mesher.core_nodes.fill_volume = fill
    (a, k), = calls
    st, st_full = {}, {}
    pruned = fill(*a, **dict(k, stats=st))
    outside = core_nodes._outside_cells
    core_nodes._outside_cells = lambda *x: None
    try:
        full = fill(*a, **dict(k, stats=st_full))
    finally:
        core_nodes._outside_cells = outside
    assert st["buckets"] < st_full["buckets"]
    assert len(full) > 500 and abs(len(pruned) - len(full)) <= 0.005 * len(full), (
        len(pruned), len(full))
