# SPDX-License-Identifier: LGPL-2.1-or-later
r"""Boundary conformity of a tetrahedral mesh (beyond the paper's section 3.4).

The paper removes mis-match elements by the IN/OUT test of their centroids and avoids
elements across the boundary by denser boundary nodes.  Here the surface mesh S (triangles
on the CAD faces) must be made of faces of the tetrahedra, and the elements are classified
by a flood fill that never crosses S:

1. ``missing_triangles``: the surface triangles that are not faces of the tetrahedra;
2. ``encroaching``: volume nodes inside the circumsphere (centred in the triangle's plane)
   of a surface triangle; removing them lets a Delaunay triangulation take the triangle;
3. ``split_edges``: where surface nodes themselves stop a triangle, its longest edge is split
   (the caller puts the new node on the CAD face or edge):

        c                 c
       / \               /|\
      a---b    ->       a-m-b       (both triangles of edge a-b are split)
       \ /               \|/
        d                 d

4. ``classify``: connected components of tetrahedra across faces that are not in S; a
   component touching the convex hull through a face not in S is outside, the others are
   decided by the IN/OUT test of their centroids, weighted by volume.
"""
import ctypes

import numpy as np

from . import native
from .topology import TET_FACES


def face_keys(tris, m):
    s = np.sort(tris, axis=1).astype(np.int64)
    return (s[:, 0] * m + s[:, 1]) * m + s[:, 2]



_face_keys = face_keys   # the former name

_FACES_I32 = np.ascontiguousarray(TET_FACES, dtype=np.int32)


def _graph():
    """The ``graph.c`` kernel, its functions bound once."""
    lib = native.load("graph")
    if not getattr(lib, "_fm_bound", False):
        i32p, i64p = ctypes.POINTER(ctypes.c_int32), ctypes.POINTER(ctypes.c_int64)
        lib.fm_tet_adjacency.restype = ctypes.c_int
        lib.fm_tet_adjacency.argtypes = [i32p, ctypes.c_int64, ctypes.c_int64, i32p,
                                         ctypes.c_int64, i64p]
        lib.fm_faces_present.restype = ctypes.c_int
        lib.fm_faces_present.argtypes = [i32p, ctypes.c_int64, ctypes.c_int64, i32p, i32p,
                                         ctypes.c_int64, ctypes.c_int64,
                                         ctypes.POINTER(ctypes.c_uint8),
                                         ctypes.POINTER(ctypes.c_uint8)]
        lib.fm_components.restype = ctypes.c_int
        lib.fm_components.argtypes = [i64p, ctypes.POINTER(ctypes.c_uint8), ctypes.c_int64,
                                      ctypes.c_int, ctypes.c_int64, i32p, i64p]
        lib._fm_bound = True
    return lib


def _tets_i32(tets):
    return np.ascontiguousarray(tets, dtype=np.int32).reshape(-1, 4)


def faces_present(tets, tris, n_points, per_tet=False):
    """Boolean mask: which triangles are faces of the tetrahedra (C kernel ``graph.c``:
    the triangles bucketed by their smallest node, linear in the tetrahedra); with
    ``per_tet`` also the (M, 4) mask of the tetrahedra's faces (TET_FACES order) that are
    among the triangles."""
    t = _tets_i32(tets)
    tr = np.ascontiguousarray(tris, dtype=np.int32).reshape(-1, 3)
    found = np.zeros(len(tr), np.uint8)
    tf = np.zeros((len(t), 4), np.uint8) if per_tet else None
    native.check(_graph().fm_faces_present(
        native.ptr(t, ctypes.c_int32), len(t), int(n_points),
        native.ptr(_FACES_I32, ctypes.c_int32), native.ptr(tr, ctypes.c_int32), len(tr),
        native.memory_cap_bytes(), native.ptr(found, ctypes.c_uint8),
        None if tf is None else native.ptr(tf, ctypes.c_uint8)),
        "faces of %d tetrahedra among %d triangles" % (len(t), len(tr)))
    if per_tet:
        return found.astype(bool), tf.astype(bool)
    return found.astype(bool)


def missing_triangles(tets, tris, n_points):
    """Boolean mask: which surface triangles are not faces of the tetrahedra."""
    return ~faces_present(tets, tris, n_points)


def circumspheres(points, tris):
    """Centres (in the triangles' planes) and radii of the triangles' circumcircles."""
    a, b, c = points[tris[:, 0]], points[tris[:, 1]], points[tris[:, 2]]
    ab, ac = b - a, c - a
    n = np.cross(ab, ac)
    n2 = np.einsum("ij,ij->i", n, n)
    n2 = np.where(n2 > 0, n2, np.inf)
    num = (np.einsum("ij,ij->i", ac, ac)[:, None] * np.cross(n, ab)
           + np.einsum("ij,ij->i", ab, ab)[:, None] * np.cross(ac, n))
    centre = a + num / (2.0 * n2[:, None])
    radius = np.linalg.norm(centre - a, axis=1)
    return centre, radius


def encroaching(points, tris, movable, shrink=1e-9, per_triangle=False):
    """Indices of movable nodes strictly inside the circumsphere of some triangle; with
    ``per_triangle`` also a (T,) bool: which triangles have such a node."""
    from scipy.spatial import cKDTree
    idx = np.where(movable)[0]
    hit_any = np.zeros(len(tris), bool)
    if not len(idx) or not len(tris):
        return (np.zeros(0, np.int64), hit_any) if per_triangle else np.zeros(0, np.int64)
    centre, radius = circumspheres(points, tris)
    ok = np.where(np.isfinite(radius))[0]
    tree = cKDTree(points[idx])
    hits = tree.query_ball_point(centre[ok], radius[ok] * (1.0 - shrink))
    for t, h in zip(ok, hits):
        hit_any[t] = len(h) > 0
    found = np.unique(np.concatenate([np.asarray(h, np.int64) for h in hits] + [np.zeros(0, np.int64)]))
    return (idx[found], hit_any) if per_triangle else idx[found]


def split_edges(tris, tri_face, edges, n0):
    """Split surface edges (K, 2) with new node ids n0, n0 + 1, ...

    Only edges whose two triangles are not touched by another split of the same call are
    split (call again for the rest).  Returns (new_tris, new_tri_face, split) where split
    (S, 3) holds a, b, m for each split done, m in order from n0; the caller appends the new
    nodes (on the CAD geometry) in that order.  Triangles keep their orientation.
    """
    tris = np.array(tris, dtype=np.int64).reshape(-1, 3)
    faces = np.array(tri_face, dtype=np.int32)
    m = max(int(tris.max()) + 1 if len(tris) else 0, int(n0)) + 1
    e = np.stack([tris[:, [0, 1]], tris[:, [1, 2]], tris[:, [2, 0]]], axis=1)   # (T, 3, 2)
    key = np.minimum(e[..., 0], e[..., 1]) * m + np.maximum(e[..., 0], e[..., 1])
    flat = key.ravel()
    order = np.argsort(flat, kind="stable")
    sk = flat[order]
    used = np.zeros(len(tris), bool)
    add_t, add_f, done = [], [], []
    for a, b in np.asarray(edges, dtype=np.int64).reshape(-1, 2):
        k = min(a, b) * m + max(a, b)
        lo, hi = np.searchsorted(sk, k), np.searchsorted(sk, k, side="right")
        owners = order[lo:hi] // 3
        if len(owners) != 2 or used[owners].any():
            continue
        mid = int(n0) + len(done)
        done.append((a, b, mid))
        for i in owners:
            used[i] = True
            t = tris[i]
            q = [j for j in range(3) if {int(t[j]), int(t[(j + 1) % 3])} == {int(a), int(b)}][0]
            x, y, z = int(t[q]), int(t[(q + 1) % 3]), int(t[(q + 2) % 3])
            tris[i] = (x, mid, z)
            add_t.append((mid, y, z))
            add_f.append(faces[i])
    if add_t:
        tris = np.vstack([tris, np.array(add_t, np.int64)])
        faces = np.concatenate([faces, np.array(add_f, np.int32)])
    return tris.astype(np.int32), faces, np.array(done, np.int64).reshape(-1, 3)


def flip_to_match(points, tets, tris, tri_face, missing, return_flipped=False):
    r"""Flip surface diagonals so that missing triangles become faces of the tetrahedra.

    Co-circular surface nodes (planar faces sampled on a lattice) let the Delaunay
    triangulation pick the other diagonal of a quadrilateral of two surface triangles; where
    both triangles across that diagonal are faces of the tetrahedra and lie on one CAD face,
    the surface takes that diagonal instead of being refined:

        c---b        c---b
        | / |   ->   | \ |
        a---d        a---d

    Returns (tris, number of flips), with ``return_flipped`` also the (T,) mask of the
    triangles replaced (each now a face of the tetrahedra); orientation follows the original
    triangles' normals.
    """
    tris = np.array(tris, dtype=np.int64)
    m = int(max(tris.max(), tets.max())) + 2
    e = np.stack([tris[:, [0, 1]], tris[:, [1, 2]], tris[:, [2, 0]]], axis=1)
    ek = (np.minimum(e[..., 0], e[..., 1]) * m + np.maximum(e[..., 0], e[..., 1])).ravel()
    order = np.argsort(ek, kind="stable")
    sk = ek[order]
    # phase 1: every candidate flip of a missing triangle with a neighbour on its CAD face
    M = np.where(missing)[0]
    parts = []
    for q in range(3):
        a, b, c = tris[M, q], tris[M, (q + 1) % 3], tris[M, (q + 2) % 3]
        k = np.minimum(a, b) * m + np.maximum(a, b)
        lo = np.searchsorted(sk, k)
        hi = np.searchsorted(sk, k, side="right")
        two = (hi - lo) == 2
        lo2 = np.where(two, lo, 0)
        ta, tb = order[lo2] // 3, order[np.minimum(lo2 + 1, len(order) - 1)] // 3
        t2 = np.where(ta == M, tb, ta)
        ok = two & (tri_face[t2] == tri_face[M])
        d = tris[t2].sum(axis=1) - a - b
        sel = np.where(ok)[0]
        parts.append((M[sel], t2[sel], a[sel], b[sel], c[sel], d[sel]))
    t1, t2, a, b, c, d = (np.concatenate(x) for x in zip(*parts))
    if not len(t1):
        out = tris.astype(np.int32), 0
        return out + (np.zeros(len(tris), bool),) if return_flipped else out
    P = points
    n_ref = (np.cross(P[b] - P[a], P[c] - P[a]) +
             np.cross(P[tris[t2, 1]] - P[tris[t2, 0]], P[tris[t2, 2]] - P[tris[t2, 0]]))
    new = []
    for t in (np.stack([a, d, c], 1), np.stack([d, b, c], 1)):
        nn = np.cross(P[t[:, 1]] - P[t[:, 0]], P[t[:, 2]] - P[t[:, 0]])
        rev = np.einsum("ij,ij->i", nn, n_ref) <= 0
        t[rev] = t[rev][:, [0, 2, 1]]
        new.append(t)
    cands = list(zip(t1.tolist(), t2.tolist(), new[0], new[1]))
    # phase 2: one membership test for all candidate triangles, then the disjoint flips
    new_tris = np.array([c[2] for c in cands] + [c[3] for c in cands], dtype=np.int64)
    ok = faces_present(tets, new_tris, len(points))
    ok = ok[:len(cands)] & ok[len(cands):]
    used = np.zeros(len(tris), bool)
    flips = 0
    for (t1, t2, n1, n2), good in zip(cands, ok):
        if good and not used[t1] and not used[t2]:
            tris[t1], tris[t2] = n1, n2
            used[t1] = used[t2] = True
            flips += 1
    return (tris.astype(np.int32), flips) + ((used,) if return_flipped else ())


def boundary_faces(tets, n_points=None):
    """Faces used by exactly one tetrahedron, oriented outward (counter-clockwise seen from
    outside), tetrahedron by tetrahedron in TET_FACES order."""
    nb = tet_neighbours(tets, n_points)
    return np.asarray(tets)[:, TET_FACES][nb < 0].astype(np.int32)


def tet_neighbours(tets, n_points=None):
    """(M, 4) int64: the tetrahedron across each face of TET_FACES, -1 on the boundary
    (C kernel ``graph.c``: faces bucketed by their smallest node, linear in M); *n_points*
    defaults to the largest node index + 1."""
    t = _tets_i32(tets)
    if n_points is None:
        n_points = int(t.max()) + 1 if len(t) else 0
    nb = np.empty((len(t), 4), np.int64)
    native.check(_graph().fm_tet_adjacency(
        native.ptr(t, ctypes.c_int32), len(t), int(n_points),
        native.ptr(_FACES_I32, ctypes.c_int32), native.memory_cap_bytes(),
        native.ptr(nb, ctypes.c_int64)),
        "neighbours of %d tetrahedra" % len(t))
    return nb


def flood_components(nb, blocked):
    """Components of elements joined across faces that are not *blocked* ((M, k) arrays:
    neighbour across each face, -1 on the boundary): (count, label per element), labels
    numbered in the order of each component's smallest element (C kernel ``graph.c``)."""
    nb = np.ascontiguousarray(nb, dtype=np.int64)
    m, k = nb.shape if nb.ndim == 2 else (0, 1)
    bl = np.ascontiguousarray(blocked, dtype=np.uint8).reshape(m, k)
    label = np.empty(m, np.int32)
    count = ctypes.c_int64()
    native.check(_graph().fm_components(
        native.ptr(nb, ctypes.c_int64), native.ptr(bl, ctypes.c_uint8), m, k,
        native.memory_cap_bytes(), native.ptr(label, ctypes.c_int32), ctypes.byref(count)),
        "connected components of %d elements" % m)
    return int(count.value), label


def components(tets, tris, n_points=None, known=None):
    """Connected components of tetrahedra joined across faces that are not in *tris*:
    (count, label per tetrahedron, neighbours (M, 4), blocked (M, 4)).  *known*: the
    (neighbours, blocked) pair where the caller has it already (a Delaunay kernel's own
    adjacency, the per-element mask of ``faces_present``)."""
    if known is not None:
        nb, blocked = known
    else:
        if n_points is None:
            n_points = int(np.max(tets)) + 1 if len(tets) else 0
        nb = tet_neighbours(tets, n_points)
        blocked = faces_present(tets, tris, n_points, per_tet=True)[1]
    ncomp, label = flood_components(nb, blocked)
    return ncomp, label, nb, blocked


def classify(points, tets, tris, inside_fn, neighbours=False, known=None):
    """Boolean mask of the tetrahedra inside the surface *tris* (see module docstring);
    with ``neighbours`` also the (M, 4) neighbours of all the tetrahedra (for
    :func:`kept_boundary`); *known* as for :func:`components`."""
    from .quality import tet_volumes
    ncomp, label, nb, blocked = components(tets, tris, len(points), known)
    hull_open = ((nb < 0) & ~blocked).any(axis=1)
    outside = np.zeros(ncomp, bool)
    outside[np.unique(label[hull_open])] = True
    # a component lies wholly on one side of the surface: test a sample of its elements
    todo = sample_per_component(label, ncomp, ~outside)
    vol = np.abs(tet_volumes(points, tets[todo]))
    ins = inside_fn(points[tets[todo]].mean(axis=1)) if len(todo) else np.zeros(0, bool)
    w_in = np.bincount(label[todo], weights=vol * ins, minlength=ncomp)
    w_all = np.bincount(label[todo], weights=vol, minlength=ncomp)
    comp_inside = ~outside & (w_in > 0.5 * w_all)
    keep = comp_inside[label]
    return (keep, nb) if neighbours else keep


def kept_boundary(tets, keep, nb):
    """The boundary faces of ``tets[keep]`` (as :func:`boundary_faces` gives them, outward,
    tetrahedron by tetrahedron in TET_FACES order) from the neighbours *nb* of all of
    *tets*: a kept element's face is on the boundary where no element, or one not kept, is
    across it."""
    keep = np.asarray(keep, bool)
    kept = np.flatnonzero(keep)
    nk = nb[kept]
    out = (nk < 0) | ~keep[np.maximum(nk, 0)]
    # only the boundary faces are gathered (row-major: element by element, in face order)
    row, face = np.nonzero(out)
    return np.asarray(tets)[kept[row][:, None], TET_FACES[face]].astype(np.int32)


def sample_per_component(label, ncomp, wanted, per=64):
    """Indices of up to *per* elements of each wanted component (evenly spread)."""
    order = np.argsort(label, kind="stable")
    starts = np.searchsorted(label[order], np.arange(ncomp))
    ends = np.searchsorted(label[order], np.arange(ncomp), side="right")
    picks = []
    for c in np.where(wanted)[0]:
        n = ends[c] - starts[c]
        if n:
            picks.append(order[starts[c] + np.unique(np.linspace(0, n - 1, min(n, per)).astype(np.int64))])
    return np.concatenate(picks) if picks else np.zeros(0, np.int64)


def regions(points, tets, tris, solid_tris, inside_fn):
    """Region (solid) index of each tetrahedron of a mesh of several solids.

    Components of tetrahedra that do not cross the surface *tris* (outer and shared faces)
    each lie in one solid; the solid is the one whose closed surface ``solid_tris[k]``
    contains most of the component's volume (``inside_fn(T, X)`` tests points X against
    the triangles T)."""
    from .quality import tet_volumes
    ncomp, label, nb, blocked = components(tets, tris)
    todo = sample_per_component(label, ncomp, np.ones(ncomp, bool))
    vol = np.abs(tet_volumes(points, tets[todo]))
    cent = points[tets[todo]].mean(axis=1)
    score = np.zeros((ncomp, len(solid_tris)))
    for k, T in enumerate(solid_tris):
        score[:, k] = np.bincount(label[todo], weights=vol * inside_fn(T, cent), minlength=ncomp)
    return score.argmax(axis=1)[label].astype(np.int32)


def remove_boundary_caps(points, tets, bfaces, bface_ids, is_fixed=None,
                         min_dihedral=10.0, rounds=4):
    r"""Remove flat tetrahedra that sit on the boundary with two faces on one CAD face.

    Such a "cap" joins the two triangles of a quadrilateral of the surface mesh and is flat
    where the face is flat (four nodes of a planar strip, a co-circular quadrilateral): no
    node of it may move and no flip inside the volume removes it.  Taking it out is the
    boundary's 2-2 flip -- the quadrilateral takes its other diagonal, still on the same
    CAD face -- and changes the volume by the cap's own (near zero) volume::

        boundary abc + acd, cap abcd        ->      boundary abd + bcd (seen from outside)

    Only caps with exactly two boundary faces, both of the same CAD face id, whose common
    edge (a, b) is not fixed (``is_fixed(a, b)``: a segment of a CAD edge, such as a seam),
    and whose smallest dihedral angle is under *min_dihedral* degrees are removed.
    Returns (tets, bfaces, bface_ids, number removed); boundary faces stay outward.
    """
    from .quality import tet_dihedral_angles
    tets = np.asarray(tets)
    bfaces = np.asarray(bfaces)
    bface_ids = np.asarray(bface_ids)
    removed = 0
    for _ in range(rounds):
        on_b = faces_present(tets, bfaces, len(points), per_tet=True)[1]
        cand = np.flatnonzero(on_b.sum(axis=1) == 2)
        if not len(cand):
            break
        dmin = tet_dihedral_angles(points, tets[cand]).min(axis=1)
        cand = cand[dmin < min_dihedral]
        # the boundary faces of the candidates, looked up among the sorted face keys
        m = len(points) + 1
        bkey = face_keys(bfaces, m)
        order = np.argsort(bkey)
        sk = bkey[order]
        tf = tets[:, TET_FACES]                                   # (M, 4, 3)
        pos = np.zeros(on_b.shape, np.int64)
        if len(cand):
            ck = face_keys(tf[cand].reshape(-1, 3), m)
            pos[cand] = np.clip(np.searchsorted(sk, ck), 0, len(sk) - 1).reshape(-1, 4)
        drop, add_f, add_id, gone = [], [], [], set()
        for t in cand.tolist():
            faces = np.flatnonzero(on_b[t])
            b = order[pos[t, faces]]                              # boundary face indices
            if bface_ids[b[0]] != bface_ids[b[1]] or b[0] in gone or b[1] in gone:
                continue
            shared = set(bfaces[b[0]].tolist()) & set(bfaces[b[1]].tolist())
            if len(shared) != 2 or (is_fixed is not None and is_fixed(*sorted(shared))):
                continue
            others = [k for k in range(4) if k not in faces]
            drop.append(t)
            gone.update(int(x) for x in b)
            for k in others:                     # the remaining mesh lies beyond: reversed
                add_f.append(tf[t, k][::-1])
                add_id.append(bface_ids[b[0]])
        if not drop:
            break
        keep_t = np.ones(len(tets), bool)
        keep_t[drop] = False
        keep_b = np.ones(len(bfaces), bool)
        keep_b[list(gone)] = False
        tets = tets[keep_t]
        bfaces = np.vstack([bfaces[keep_b], np.array(add_f, dtype=bfaces.dtype)])
        bface_ids = np.concatenate([bface_ids[keep_b], np.array(add_id, dtype=bface_ids.dtype)])
        removed += len(drop)
    return tets, bfaces, bface_ids, removed
