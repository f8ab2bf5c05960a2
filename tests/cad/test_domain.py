# SPDX-License-Identifier: LGPL-2.1-or-later
"""Node sampling of faces: closed-form surface points, trimmed domains, spacing on faces."""
import numpy as np

import FreeCAD
import Part

import freecad_fuzzymesh as fm
from freecad_fuzzymesh.cad.domain import Domain, FACE, surface_points
from freecad_fuzzymesh.core.density import SpacingField

V = FreeCAD.Vector


def test_closed_form_points_match_freecad():
    shapes = [Part.makeCylinder(3, 7, V(1, 2, 3), V(1, 1, 0.3)),
              Part.makeBox(4, 5, 6, V(1, 1, 1), V(0.2, 1, 0.1))]
    rng = np.random.default_rng(0)
    for shape in shapes:
        for face in shape.Faces:
            u0, u1, v0, v1 = face.ParameterRange
            UV = np.column_stack([rng.uniform(u0, u1, 50), rng.uniform(v0, v1, 50)])
            ref = np.array([tuple(face.valueAt(float(a), float(b))) for a, b in UV])
            assert np.abs(surface_points(face, UV) - ref).max() < 1e-9


def _inside_mask(bnd, tile):
    """FaceBoundary.inside_tiles on one tile as a mask over its whole lattice (i, j order)."""
    mu, mv = int(tile[4]), int(tile[5])
    _, (_, i, j) = bnd.inside_tiles([tile])
    mask = np.zeros(mu * mv, bool)
    mask[i * mv + j] = True
    return mask


def _scanline_reference(bnd, gu, gv):
    """The even-odd rule row by row, written plainly: the crossings of each row v = gv[k]
    with the wall segments whose v-span holds it (low end in, high end out), sorted along
    u and paired; (len(gu) * len(gv),) bool in meshgrid "ij" order."""
    S = bnd.segments[bnd.walls]
    a, b = bnd.uv[S[:, 0]], bnd.uv[S[:, 1]]
    vlo, vhi = np.minimum(a[:, 1], b[:, 1]), np.maximum(a[:, 1], b[:, 1])
    inside = np.zeros((len(gu), len(gv)), bool)
    for k, v in enumerate(gv):
        w = (vlo <= v) & (v < vhi)
        t = (v - a[w, 1]) / (b[w, 1] - a[w, 1])
        u = np.sort(a[w, 0] + t * (b[w, 0] - a[w, 0]))
        for m in range(0, len(u) - 1, 2):
            inside[(gu > u[m]) & (gu < u[m + 1]), k] = True
    return inside.ravel()


def _scanline_against_exact(shape, face_index, h, nu, nv):
    """FaceBoundary.inside_tiles on a lattice of the face against FreeCAD's exact test,
    away from the band that the chords of the boundary nodes cut off (the mesher's face
    nodes keep 0.85 h from the boundary nodes, so only points farther than h/2 matter)."""
    from scipy.spatial import cKDTree
    from freecad_fuzzymesh.cad.faceboundary import boundaries
    dom = Domain(shape)
    ns = dom.sample(SpacingField([fm.Uniform(h).to_core()]))
    face = dom.faces[face_index]
    bnd = boundaries(dom, ns, face_index)
    u0, u1, v0, v1 = face.ParameterRange
    gu = u0 + (np.arange(nu) + 0.5) * (u1 - u0) / nu
    gv = v0 + (np.arange(nv) + 0.5) * (v1 - v0) / nv
    UV = np.stack(np.meshgrid(gu, gv, indexing="ij"), axis=-1).reshape(-1, 2)
    got = _inside_mask(bnd, (u0, u1, v0, v1, nu, nv))
    exact = np.array([face.isPartOfDomain(float(a), float(b)) for a, b in UV])
    far = cKDTree(ns.points[np.unique(bnd.gid)]).query(surface_points(face, UV))[0] > 0.5 * h
    return got, exact, far


def test_trimmed_domain_matches_exact_test():
    plate = Part.makeBox(100, 40, 10).cut(Part.makeCylinder(5, 10, V(50, 20, 0)))
    top = [i for i, f in enumerate(plate.Faces) if abs(f.CenterOfMass.z - 10) < 1e-9][0]
    got, exact, far = _scanline_against_exact(plate, top, 2.0, 120, 50)
    assert (~exact[far]).sum() > 0   # the hole is really there
    assert np.array_equal(got[far], exact[far])


def test_face_nodes_follow_the_spacing():
    shape = Part.makeSphere(20)
    dom = Domain(shape)
    ns = dom.sample(SpacingField([fm.Uniform(2.0).to_core()]))
    face_pts = ns.points[ns.kind == FACE]
    assert np.abs(np.linalg.norm(face_pts, axis=1) - 20).max() < 1e-9
    from scipy.spatial import cKDTree
    d, _ = cKDTree(ns.points).query(face_pts, k=2)
    assert 0.85 * 2.0 <= np.median(d[:, 1]) <= 1.15 * 2.0
    assert d[:, 1].min() >= 0.8 * 2.0


def test_trimmed_curved_face_matches_exact_test():
    # a cylinder with a radial hole: its side face (a seam, a periodic u) is trimmed by a
    # closed curve
    body = Part.makeCylinder(10, 40).cut(Part.makeCylinder(3, 30, V(-15, 0, 20), V(1, 0, 0)))
    side = [i for i, f in enumerate(body.Faces) if isinstance(f.Surface, Part.Cylinder)
            and abs(f.Surface.Radius - 10) < 1e-9][0]
    got, exact, far = _scanline_against_exact(body, side, 1.0, 180, 120)
    assert (~exact[far]).sum() > 100
    assert np.array_equal(got[far], exact[far])


def test_edge_nodes_run_along_the_curve_parameter():
    shape = Part.makeBox(10, 20, 30)
    dom = Domain(shape)
    ns = dom.sample(SpacingField([fm.Uniform(3.0).to_core()]))
    P = ns.points
    for ei, edge in enumerate(dom.edges):
        ids, pars = ns.edge_nodes[ei]
        ref = np.array([tuple(edge.valueAt(float(t))) for t in pars])
        assert np.abs(P[ids] - ref).max() < 1e-9, ei


def test_face_with_an_inner_edge():
    # a plane split by an edge inside it (an open wire of the face): sampled, not a crash
    s = Part.makePlane(40, 40).generalFuse([Part.makePlane(40, 10, V(0, 20, 0), V(0, 1, 0))])[0]
    dom = Domain(s)
    ns = dom.sample(SpacingField([fm.Uniform(4.0).to_core()]))
    big = [i for i, f in enumerate(dom.faces) if abs(f.Area - 1600) < 1e-6][0]
    assert (ns.entity[ns.kind == FACE] == big).sum() > 50


def test_face_candidates_follow_a_small_fine_spot():
    """A large face with one small fine zone: the lattice tiles are cut where their spacing
    bound is loose, so the candidates stay a small multiple of the nodes instead of filling
    the tiles around the spot at the spot's spacing."""
    from freecad_fuzzymesh.cad import domain
    plate = Part.makeBox(400, 400, 10)
    top = [i for i, f in enumerate(plate.Faces) if abs(f.CenterOfMass.z - 10) < 1e-9][0]
    spot = fm.Region(FreeCAD.BoundBox(198, 198, 8, 202, 202, 10), spacing=0.5, transition=20.0)
    field = SpacingField([fm.Uniform(20.0).to_core(), spot.to_core()])
    counted = []
    accept = domain.core_nodes.accept

    def counting(P, *args, **kw):           # the real acceptance, its candidates counted
        counted.append(len(P))
        return accept(P, *args, **kw)
    domain.core_nodes.accept = counting
    try:
        ns = Domain(plate).sample(field)
    finally:
        domain.core_nodes.accept = accept
    on_top = (ns.kind == FACE) & (ns.entity == top)
    P = ns.points[on_top]
    near = np.all(np.abs(P[:, :2] - 200) < 1.5, axis=1)
    from scipy.spatial import cKDTree
    d = cKDTree(P).query(P, k=2)[0][:, 1]
    assert near.sum() > 20 and 0.4 < np.median(d[near]) < 0.65          # fine at the spot
    far = (np.abs(P[:, :2] - 200).max(axis=1) > 100) & (np.abs(P[:, :2] - 200).max(axis=1) < 150)
    assert np.median(d[far]) > 15.0                                       # coarse far off
    print("face candidates", sum(counted), "face nodes", int((ns.kind == FACE).sum()))
    # (a lattice at the tiles' smallest spacing gave about 600 a node here)
    assert sum(counted) < 40 * int((ns.kind == FACE).sum())


def test_many_lattices_in_one_pass_match_one_by_one():
    """FaceBoundary.inside_tiles (every tile of a face's lattice in one scanline pass, in C)
    gives the inside points of a plain row-by-row even-odd rule on each lattice alone, in
    the same order and with their tile and lattice indices, on trimmed faces, a periodic
    one among them."""
    from freecad_fuzzymesh.cad.faceboundary import boundaries
    body = Part.makeCylinder(10, 40).cut(Part.makeCylinder(3, 30, V(-15, 0, 20), V(1, 0, 0)))
    plate = Part.makeBox(100, 40, 10).cut(Part.makeCylinder(5, 10, V(50, 20, 0)))
    rng = np.random.default_rng(3)
    trimmed = 0
    for shape in (body, plate):
        dom = Domain(shape)
        ns = dom.sample(SpacingField([fm.Uniform(2.0).to_core()]))
        for fi in range(len(dom.faces)):
            bnd = boundaries(dom, ns, fi)
            u0, u1, v0, v1 = bnd.range
            tiles = []
            for _ in range(20):
                a, b = np.sort(rng.uniform(u0, u1, 2))
                c, d = np.sort(rng.uniform(v0, v1, 2))
                tiles.append((a, b, c, d, rng.integers(1, 30), rng.integers(1, 30)))
            UV, (t, i, j) = bnd.inside_tiles(tiles)
            ref_uv, ref_mask, ref_tij = [], [], []
            for k, (a, b, c, d, mu, mv) in enumerate(tiles):
                gu = a + (np.arange(mu) + 0.5) * (b - a) / mu
                gv = c + (np.arange(mv) + 0.5) * (d - c) / mv
                ref_mask.append(_scanline_reference(bnd, gu, gv))
                ref_uv.append(np.stack(np.meshgrid(gu, gv, indexing="ij"), -1).reshape(-1, 2))
                ii, jj = np.meshgrid(np.arange(mu), np.arange(mv), indexing="ij")
                ref_tij.append(np.column_stack([np.full(mu * mv, k), ii.ravel(), jj.ravel()]))
            mask = np.concatenate(ref_mask)
            assert len(UV) == mask.sum()
            if len(UV):
                assert np.abs(UV - np.vstack(ref_uv)[mask]).max() < 1e-12
                assert np.array_equal(np.column_stack([t, i, j]), np.vstack(ref_tij)[mask])
            trimmed += int((~mask).sum() > 0)
    assert trimmed >= 4         # the holes and the radial cut really cut lattices


def test_candidate_spacing_interpolation_is_exact_for_a_linear_field():
    """The face candidates' spacing comes from every third lattice point of each tile,
    interpolated bilinearly (domain._lattice_spacing): on a plane, where (u, v) maps
    linearly to space, a field linear in space is reproduced exactly at every candidate of
    tiles of any size (1 x 1 to 29 x 29 points, the strides' remainders all met), and any
    field is interpolated between the samples on either side of each point."""
    from freecad_fuzzymesh.cad import domain
    face = Part.makePlane(30, 20, V(1, 2, 3), V(0.3, 0.4, 1)).Faces[0]
    dom = Domain(face)
    se = dom.surface(0)

    class Linear:
        def spacing(self, P):
            return 2.0 + np.asarray(P) @ np.array([0.05, -0.02, 0.03])

    rng = np.random.default_rng(5)
    u0, u1, v0, v1 = face.ParameterRange
    tiles = []
    for mu in range(1, 30, 4):
        for mv in (1, 2, 3, 4, 5, 7, 11, 29):
            a, b = np.sort(rng.uniform(u0, u1, 2))
            c, d = np.sort(rng.uniform(v0, v1, 2))
            tiles.append((a, b, c, d, mu, mv))
    tiles = np.array(tiles, np.float64)
    n = (tiles[:, 4] * tiles[:, 5]).astype(np.int64)
    t = np.repeat(np.arange(len(tiles)), n)
    loc = np.arange(int(n.sum())) - np.repeat(np.cumsum(n) - n, n)
    i, j = loc // tiles[t, 5].astype(np.int64), loc % tiles[t, 5].astype(np.int64)
    du = (tiles[:, 1] - tiles[:, 0]) / tiles[:, 4]
    dv = (tiles[:, 3] - tiles[:, 2]) / tiles[:, 5]
    uv = np.column_stack([tiles[t, 0] + (i + 0.5) * du[t], tiles[t, 2] + (j + 0.5) * dv[t]])
    exact = Linear().spacing(se.points(uv))
    for stride in (1, 2, 3, 5):
        got = domain._lattice_spacing(se.points, Linear(), (tiles, t, i, j), stride)
        assert np.abs(got - exact).max() < 1e-9, stride

    class Wavy:             # far from linear on the scale of a coarse cell
        def spacing(self, P):
            P = np.asarray(P)
            return 2.0 + np.sin(1.3 * P[:, 0]) * np.cos(0.9 * P[:, 1]) + 0.1 * P[:, 2]

    def bracket(m, stride, x):          # the sample indices on either side of x
        nodes = sorted(set(range(0, m, stride)) | {m - 1})
        lo = max(n for n in nodes if n <= x)
        hi = min((n for n in nodes if n > x), default=lo)
        return lo, hi

    wavy = Wavy()
    for stride in (2, 3, 5):
        got = domain._lattice_spacing(se.points, wavy, (tiles, t, i, j), stride)
        for k in range(len(got)):
            a, b, c, d, mu, mv = tiles[t[k]]
            (i0, i1), (j0, j1) = bracket(int(mu), stride, i[k]), bracket(int(mv), stride, j[k])
            fu = (i[k] - i0) / (i1 - i0) if i1 > i0 else 0.0
            fv = (j[k] - j0) / (j1 - j0) if j1 > j0 else 0.0
            corners = [(a + (ii + 0.5) * du[t[k]], c + (jj + 0.5) * dv[t[k]])
                       for ii in (i0, i1) for jj in (j0, j1)]
            h00, h01, h10, h11 = wavy.spacing(se.points(np.array(corners)))
            ref = (1 - fu) * ((1 - fv) * h00 + fv * h01) + fu * ((1 - fv) * h10 + fv * h11)
            assert abs(got[k] - ref) < 1e-9, (stride, k)


def test_a_c0_surface_is_no_fault_of_the_solid():
    """A sphere scaled into an ellipsoid is one rational B-spline face, C0 in v: Part's BOP
    check lists 'BOPAlgo GeomAbs_C0' for it, which the boolean operations mind and a valid
    solid may have; a failure on it must not call the solid invalid.  A real fault (a face
    cut out of the box leaves an open shell, which Part's check names) still is one."""
    m = FreeCAD.Matrix()
    m.scale(3, 1.5, 1)
    ell = Part.makeSphere(10).transformGeometry(m).Solids[0]
    try:
        ell.check(True)
        raised = ""
    except ValueError as err:
        raised = str(err)
    assert "GeomAbs_C0" in raised           # FreeCAD's check does flag it
    assert Domain(ell).validity_report() is None
    box = Part.makeBox(10, 10, 10)
    broken = Part.Solid(Part.Shell(box.Faces[:5]))
    assert Domain(broken).validity_report()
