# SPDX-License-Identifier: LGPL-2.1-or-later
"""Boundary conformity helpers on hand-made meshes."""
import numpy as np
import pytest

from freecad_fuzzymesh.core import conform
from freecad_fuzzymesh.core.delaunay import delaunay_3d
from freecad_fuzzymesh.core.mesh import TET_FACES

CUBE_V = np.array([[0, 0, 0], [1, 0, 0], [1, 1, 0], [0, 1, 0],
                   [0, 0, 1], [1, 0, 1], [1, 1, 1], [0, 1, 1]], float)
CUBE_T = np.array([[0, 2, 1], [0, 3, 2], [4, 5, 6], [4, 6, 7], [0, 1, 5], [0, 5, 4],
                   [1, 2, 6], [1, 6, 5], [2, 3, 7], [2, 7, 6], [3, 0, 4], [3, 4, 7]])


def _closed_manifold(tris):
    e = np.sort(np.concatenate([tris[:, [0, 1]], tris[:, [1, 2]], tris[:, [2, 0]]]), axis=1)
    _, c = np.unique(e, axis=0, return_counts=True)
    return (c == 2).all()


def _signed_volume(P, tris):
    p = P[tris]
    return np.einsum("ij,ij->i", p[:, 0], np.cross(p[:, 1], p[:, 2])).sum() / 6


def test_split_keeps_surface_closed_and_oriented():
    tris, faces = CUBE_T.copy(), np.arange(12) // 2
    edges = np.array([[0, 2], [4, 6], [0, 1]])
    new_t, new_f, done = conform.split_edges(tris, faces, edges, n0=8)
    assert len(done) >= 2 and len(new_t) == 12 + 2 * len(done)
    P = np.vstack([CUBE_V, 0.5 * (CUBE_V[done[:, 0]] + CUBE_V[done[:, 1]])])
    assert _closed_manifold(new_t)
    assert np.isclose(_signed_volume(P, new_t), 1.0)
    # the face of each new triangle is that of the triangle it came from
    for t, f in zip(new_t, new_f):
        normal = np.cross(P[t[1]] - P[t[0]], P[t[2]] - P[t[0]])
        ref = CUBE_T[2 * f]
        ref_n = np.cross(CUBE_V[ref[1]] - CUBE_V[ref[0]], CUBE_V[ref[2]] - CUBE_V[ref[0]])
        assert np.dot(normal, ref_n) > 0


def test_encroaching_nodes_found():
    P = np.array([[0, 0, 0], [2, 0, 0], [0, 2, 0], [0.5, 0.5, 0.3], [5, 5, 5]], float)
    tri = np.array([[0, 1, 2]])
    movable = np.array([False, False, False, True, True])
    assert conform.encroaching(P, tri, movable).tolist() == [3]


def test_classify_recovers_the_region_a_surface_encloses():
    from freecad_fuzzymesh.core import inout
    from freecad_fuzzymesh.core.mesh import TET_FACES
    rng = np.random.default_rng(2)
    P = rng.uniform(-1, 2, (3000, 3))
    tets = delaunay_3d(P)
    c = P[tets].mean(axis=1)
    region = np.all((c > 0) & (c < 1), axis=1)
    # the surface: boundary faces of the region, as a Delaunay mesh has them
    f = tets[region][:, TET_FACES].reshape(-1, 3)
    key = np.sort(f, axis=1)
    _, inv, cnt = np.unique(key, axis=0, return_inverse=True, return_counts=True)
    S = f[cnt[inv] == 1]
    assert not conform.missing_triangles(tets, S, len(P)).any()
    keep = conform.classify(P, tets, S, lambda X: inout.inside(P, S, X, votes=3))
    assert np.array_equal(keep, region)


def test_flood_components_match_scipy():
    """The C flood fill finds the components scipy's graph search finds, on random
    symmetric face graphs with blocked faces, and names them by their smallest element."""
    from scipy.sparse import coo_matrix
    from scipy.sparse.csgraph import connected_components
    from freecad_fuzzymesh.core.conform import flood_components
    rng = np.random.default_rng(5)
    for m in (1, 7, 300, 5000):
        nb = np.full((m, 4), -1, np.int64)
        blocked = np.zeros((m, 4), bool)
        # random pairs of free faces joined both ways; a quarter of the joins blocked
        free = [(e, f) for e in range(m) for f in range(4)]
        rng.shuffle(free)
        for (a, fa), (b, fb) in zip(free[0::2][: m], free[1::2][: m]):
            if a == b:
                continue
            nb[a, fa], nb[b, fb] = b, a
            blocked[a, fa] = blocked[b, fb] = rng.random() < 0.25
        n, label = flood_components(nb, blocked)
        ok = (nb >= 0) & ~blocked
        rows = np.repeat(np.arange(m), 4)[ok.ravel()]
        g = coo_matrix((np.ones(len(rows)), (rows, nb.ravel()[ok.ravel()])), shape=(m, m))
        n_ref, ref = connected_components(g, directed=False)
        assert n == n_ref
        # the same partition, and labels in the order of each component's smallest element
        pairs = set(zip(label.tolist(), ref.tolist()))
        assert len(pairs) == n
        first = np.array([np.flatnonzero(label == c).min() for c in range(n)])
        assert (np.diff(first) > 0).all()


def test_flood_components_rejects_bad_neighbour():
    from freecad_fuzzymesh.core.conform import flood_components
    from freecad_fuzzymesh.errors import NativeError
    nb = np.array([[1, -1, -1, -1], [7, -1, -1, -1]], np.int64)   # 7: no such element
    with pytest.raises(NativeError, match="invalid arguments"):
        flood_components(nb, np.zeros((2, 4), bool))


def _neighbours_by_sort(tets, n_points):
    """The reference: a stable sort of all face keys, equal neighbours joined."""
    from freecad_fuzzymesh.core.mesh import TET_FACES
    m = n_points + 1
    f = np.sort(tets[:, TET_FACES].reshape(-1, 3), axis=1).astype(np.int64)
    key = (f[:, 0] * m + f[:, 1]) * m + f[:, 2]
    order = np.argsort(key, kind="stable")
    ks = key[order]
    nb = np.full(len(key), -1, np.int64)
    same = np.flatnonzero(ks[1:] == ks[:-1])
    i, j = order[same], order[same + 1]
    nb[i], nb[j] = j // 4, i // 4
    return nb.reshape(-1, 4)


def test_tet_neighbours_match_sorted_face_keys():
    rng = np.random.default_rng(11)
    pts = rng.random((3000, 3))
    tets = delaunay_3d(pts)
    nb = conform.tet_neighbours(tets, len(pts))
    assert np.array_equal(nb, _neighbours_by_sort(tets, len(pts)))
    assert (nb >= 0).sum() % 2 == 0 and ((nb < 0).sum(axis=1) <= 3).all()
    # shuffled rows and a face met three times (an invalid mesh) as well
    odd = np.vstack([tets[rng.permutation(len(tets))][:500], [[0, 1, 2, 5], [0, 1, 2, 6], [0, 1, 2, 7]]])
    assert np.array_equal(conform.tet_neighbours(odd, len(pts)), _neighbours_by_sort(odd, len(pts)))
    assert conform.tet_neighbours(np.zeros((0, 4), np.int32), 0).shape == (0, 4)


def test_tet_neighbours_of_a_node_of_high_valence():
    # the centre of points on a sphere is a node of every tetrahedron: its bucket holds
    # three faces of each (thousands), the path a sort takes instead of the small buckets'
    rng = np.random.default_rng(5)
    d = rng.normal(size=(1500, 3))
    pts = np.vstack([[0.0, 0.0, 0.0], d / np.linalg.norm(d, axis=1)[:, None]])
    tets = delaunay_3d(pts)
    assert (tets == 0).any(axis=1).mean() > 0.9
    nb = conform.tet_neighbours(tets, len(pts))
    assert np.array_equal(nb, _neighbours_by_sort(tets, len(pts)))
    # a face met three times in the big bucket: joined as the stable sort joins it
    odd = np.vstack([tets, tets[:1], tets[:1]])
    assert np.array_equal(conform.tet_neighbours(odd, len(pts)), _neighbours_by_sort(odd, len(pts)))


def test_faces_present_matches_face_keys():
    rng = np.random.default_rng(3)
    pts = rng.random((2000, 3))
    tets = delaunay_3d(pts)
    faces = tets[:, TET_FACES].reshape(-1, 3)
    some = faces[rng.choice(len(faces), 400, replace=False)]
    tris = np.vstack([some[:, rng.permutation(3)],                   # faces, nodes in any order
                      rng.integers(0, len(pts), (400, 3)),           # mostly not faces
                      some[:50]])                                    # a triangle twice
    m = len(pts) + 1
    ref = np.isin(conform.face_keys(tris, m), conform.face_keys(faces, m))
    got = conform.faces_present(tets, tris, len(pts))
    assert ref[:400].all() and not ref[400:800].all()
    assert np.array_equal(got, ref)
    assert np.array_equal(conform.missing_triangles(tets, tris, len(pts)), ~ref)
    # the other way round: which faces of each tetrahedron are among the triangles
    got2, per_tet = conform.faces_present(tets, tris, len(pts), per_tet=True)
    assert np.array_equal(got2, ref) and per_tet.shape == (len(tets), 4)
    ref_t = np.isin(conform.face_keys(faces, m), conform.face_keys(tris, m)).reshape(-1, 4)
    assert ref_t.sum() >= 400 and np.array_equal(per_tet, ref_t)
    assert conform.faces_present(tets, np.zeros((0, 3), np.int32), len(pts)).shape == (0,)
    # triangles on the low nodes only (the mesher's surface nodes come first): the faces
    # with a node past theirs are skipped, and the answer stays the one of the keys
    low = faces[(faces < 700).all(axis=1)]
    assert len(low) > 50
    tris_low = np.vstack([low[:, ::-1], rng.integers(0, 700, (200, 3))])
    ref_low = np.isin(conform.face_keys(faces, m), conform.face_keys(tris_low, m)).reshape(-1, 4)
    got_low, per_tet_low = conform.faces_present(tets, tris_low, len(pts), per_tet=True)
    assert got_low[:len(low)].all() and np.array_equal(per_tet_low, ref_low)
    assert np.array_equal(got_low, np.isin(conform.face_keys(tris_low, m),
                                           conform.face_keys(faces, m)))
    from freecad_fuzzymesh.errors import NativeError
    with pytest.raises(NativeError, match="invalid arguments"):
        conform.faces_present(tets, [[0, 1, len(pts)]], len(pts))


def test_tet_neighbours_rejects_bad_node():
    from freecad_fuzzymesh.errors import NativeError
    with pytest.raises(NativeError, match="invalid arguments"):
        conform.tet_neighbours(np.array([[0, 1, 2, 9]]), 4)


def test_kept_boundary_is_the_boundary_of_the_kept_tetrahedra():
    """From the neighbours of the whole mesh, the boundary of a subset equals the one
    computed on the subset alone (same faces, same order, outward)."""
    rng = np.random.default_rng(5)
    pts = rng.random((1500, 3))
    tets = delaunay_3d(pts)
    nb = conform.tet_neighbours(tets, len(pts))
    keep = np.linalg.norm(pts[tets].mean(axis=1) - 0.5, axis=1) < 0.35
    assert 0 < keep.sum() < len(tets)
    got = conform.kept_boundary(tets, keep, nb)
    ref = conform.boundary_faces(tets[keep])
    assert len(got) > 100 and np.array_equal(got, ref)
    assert np.array_equal(conform.kept_boundary(tets, np.ones(len(tets), bool), nb),
                          conform.boundary_faces(tets))


def test_flip_to_match_takes_the_diagonal_the_tetrahedra_have():
    """Four co-circular nodes of a planar face: whichever diagonal the Delaunay tetrahedra
    chose, a surface quadrilateral split along the other one is flipped to it, and the mask
    of flipped triangles says which (all of them then faces of the tetrahedra)."""
    P = np.array([[0, 0, 0], [1, 0, 0], [1, 1, 0], [0, 1, 0], [0.5, 0.5, 0.8],
                  [0.5, 0.5, -0.8]], float)
    tets = delaunay_3d(P)
    flips = []
    for quad in ([[0, 1, 2], [0, 2, 3]], [[0, 1, 3], [1, 2, 3]]):
        tris = np.array(quad, np.int32)
        miss = conform.missing_triangles(tets, tris, len(P))
        new, nflip, flipped = conform.flip_to_match(P, tets, tris, np.zeros(2, np.int32), miss,
                                                    return_flipped=True)
        assert not conform.missing_triangles(tets, new, len(P)).any()
        if miss.any():
            assert nflip == 1 and flipped.all()
            assert {tuple(sorted(t)) for t in new.tolist()} != {tuple(sorted(t)) for t in quad}
        else:
            assert nflip == 0 and not flipped.any() and np.array_equal(new, tris)
        # the normals keep the side of the original triangles (+z for both quads here)
        n = np.cross(P[new[:, 1]] - P[new[:, 0]], P[new[:, 2]] - P[new[:, 0]])
        assert (n[:, 2] > 0).all()
        flips.append(nflip)
    assert sorted(flips) == [0, 1]     # the tetrahedra have exactly one of the diagonals
