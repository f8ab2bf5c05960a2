# SPDX-License-Identifier: LGPL-2.1-or-later
r"""Triangle -> quadrilateral conversion of surface meshes (paper, section 3.6 and Fig. 10).

The paper meshes a shell with Delaunay triangles, joins two neighbouring triangles into one
quadrilateral, then splits every left-over triangle into three quadrilaterals and every
quadrilateral into four, which gives a mesh of quadrilaterals only:

    pair two triangles              split a triangle in three      split a quad in four

    d_______c      d_______c                 c                     3____m23____2
    |\      |      |       |                / \                    |     |     |
    | \  t2 |      |       |             m20   m12                 |     |     |
    |  \    |  ->  |   q   |             / \   / \              m30|_____g_____|m12
    | t1\   |      |       |            /   \ /   \                |     |     |
    |____\__|      |_______|           /     g     \               |     |     |
    a       b      a       b          /      |      \              0____m01____1
                                     a______m01______b

Edge mid-points are shared by the two elements on either side of an edge, so the result
conforms wherever the triangles did.  Both splits halve every edge, so a caller who wants
quadrilaterals of edge length h meshes the triangles at about twice that spacing
(``shell.SPACING_FACTOR``, measured there).

Pairing is a maximum-weight matching on the dual graph (triangles are its vertices, shared
edges its edges), with the quality of the quadrilateral two triangles would make as the
weight; pairs whose quad is worse than ``min_quality`` are not candidates.  Greedy pairing
(best pair first) is the classic heuristic; the local search here improves it with the
augmenting and alternating paths of length three that a matching algorithm would also use,
and an exact integer program (scipy's HiGHS) is available for small meshes.

Smoothing on the surface after the split is core.smooth's guarded Laplacian with the
caller's projection onto the CAD faces (``shell.py``).

Everything works on numpy arrays: ``nodes`` (N, 3) float64, triangles (T, 3) and quads
(Q, 4) int32 counter-clockwise about the outward normal.  No FreeCAD import.
"""
import numpy as np

from ..errors import InputError, MeshingError
from .topology import unique_edges

TRI_EDGES = np.array([[0, 1], [1, 2], [2, 0]])
# smallest scaled Jacobian of a triangle pair accepted as a quad (see match_triangles)
MIN_PAIR_QUALITY = 0.75
QUAD_EDGES = np.array([[0, 1], [1, 2], [2, 3], [3, 0]])


# ----------------------------------------------------------------------------- quality
def quad_normals(nodes, quads):
    """Unit normal of each quad from its diagonals, (d02 x d13) / |...|."""
    p = nodes[quads[:, :4]]
    n = np.cross(p[:, 2] - p[:, 0], p[:, 3] - p[:, 1])
    return n / (np.linalg.norm(n, axis=1, keepdims=True) + 1e-300)


def quad_scaled_jacobians(nodes, quads, normals=None):
    """(Q, 4) scaled Jacobian at each corner: |a x b| / (|a| |b|), a, b the edges leaving it,
    negative where a x b points against the quad's normal (a reflex or inverted corner).

    1 for a square, sin of the corner angle for a parallelogram; on a warped (non-planar)
    quad each corner is measured in its own plane, as Verdict does.  The normal is the
    quad's diagonal normal unless ``normals`` are given.
    """
    p = nodes[quads[:, :4]]
    n = quad_normals(nodes, quads) if normals is None else normals
    out = np.empty((len(quads), 4))
    for k in range(4):
        a = p[:, (k + 1) % 4] - p[:, k]
        b = p[:, (k + 3) % 4] - p[:, k]
        x = np.cross(a, b)
        sgn = np.where(np.einsum("ij,ij->i", x, n) < 0, -1.0, 1.0)
        out[:, k] = sgn * np.linalg.norm(x, axis=1) / (
            np.linalg.norm(a, axis=1) * np.linalg.norm(b, axis=1) + 1e-300)
    return out


def quad_angles(nodes, quads, normals=None):
    """(Q, 4) interior corner angles in degrees, each in the plane of its two edges (a reflex
    or inverted corner, a x b against the quad's normal, reads above 180)."""
    p = nodes[quads[:, :4]]
    n = quad_normals(nodes, quads) if normals is None else normals
    out = np.empty((len(quads), 4))
    for k in range(4):
        a = p[:, (k + 1) % 4] - p[:, k]
        b = p[:, (k + 3) % 4] - p[:, k]
        x = np.cross(a, b)
        ang = np.degrees(np.arctan2(np.linalg.norm(x, axis=1), np.einsum("ij,ij->i", a, b)))
        out[:, k] = np.where(np.einsum("ij,ij->i", x, n) < 0, 360.0 - ang, ang)
    return out


def quad_quality(nodes, quads):
    """Min over the corners of the scaled Jacobian, the pairing weight (1 square, <= 0 bad)."""
    if len(quads) == 0:
        return np.zeros(0)
    return quad_scaled_jacobians(nodes, quads).min(axis=1)


def quad_report(nodes, quads):
    """The quads' quality figures: angle range, scaled Jacobian percentiles."""
    ang = quad_angles(nodes, quads)
    sj = quad_quality(nodes, quads)
    return {"quads": int(len(quads)),
            "min_angle_deg": float(ang.min()) if len(quads) else float("nan"),
            "max_angle_deg": float(ang.max()) if len(quads) else float("nan"),
            "min_scaled_jacobian": float(sj.min()) if len(quads) else float("nan"),
            "p1_scaled_jacobian": float(np.percentile(sj, 1)) if len(quads) else float("nan"),
            "frac_sj_ge_0.3": float((sj >= 0.3).mean()) if len(quads) else float("nan")}


# ----------------------------------------------------------------------------- topology
def dual_pairs(tris):
    """Pairs of triangles sharing an edge: (P, 2) triangle ids, and the shared edge's
    local index in each, (P, 2).  Edges with more than two triangles are skipped."""
    edges, te = unique_edges(tris, TRI_EDGES)
    flat = te.ravel()
    order = np.argsort(flat, kind="stable")
    counts = np.bincount(flat, minlength=len(edges))
    starts = np.concatenate([[0], np.cumsum(counts)])
    two = np.nonzero(counts == 2)[0]
    i0 = order[starts[two]]
    i1 = order[starts[two] + 1]
    tri = np.stack([i0 // 3, i1 // 3], axis=1)
    loc = np.stack([i0 % 3, i1 % 3], axis=1)
    return tri.astype(np.int32), loc.astype(np.int32)


def pair_quads(tris, pairs, loc):
    """The quad (counter-clockwise, as the triangles) that each triangle pair makes.

    Triangle t1 = (a, b, c) with the shared edge (b, c) at local edge k: the quad is
    (a, b, d, c) where d is the far corner of t2.
    """
    t1 = tris[pairs[:, 0]]
    t2 = tris[pairs[:, 1]]
    k1 = loc[:, 0]
    k2 = loc[:, 1]
    r = np.arange(len(pairs))
    # shared edge of t1 is (t1[k1], t1[k1+1]); its far corner is t1[k1+2]
    b = t1[r, k1]
    c = t1[r, (k1 + 1) % 3]
    a = t1[r, (k1 + 2) % 3]
    d = t2[r, (k2 + 2) % 3]
    return np.stack([a, b, d, c], axis=1)


# ----------------------------------------------------------------------------- matching
def _greedy(n_tri, pairs, w):
    mate = np.full(n_tri, -1, dtype=np.int64)
    chosen = np.zeros(len(pairs), dtype=bool)
    for p in np.argsort(-w, kind="stable"):
        i, j = pairs[p]
        if mate[i] < 0 and mate[j] < 0:
            mate[i] = p
            mate[j] = p
            chosen[p] = True
    return mate, chosen


def _local_search(n_tri, pairs, w, mate, chosen, max_passes=20):
    """Improve a matching by paths of length <= 3 (alternating and augmenting).

    For a candidate pair e = (i, j) not in the matching, with i matched by e_i and j by e_j
    (either may be absent), replacing e_i, e_j by e, and re-matching the two freed partners
    to a free neighbour each if one exists, is applied when it raises the total weight.
    """
    inc = [[] for _ in range(n_tri)]
    for p, (i, j) in enumerate(pairs):
        inc[i].append(p)
        inc[j].append(p)

    def wt(p):
        return w[p] if p >= 0 else 0.0

    def other(p, t):
        i, j = pairs[p]
        return j if i == t else i

    def best_free(t, exclude):
        best, bw = -1, 0.0
        for q in inc[t]:
            o = other(q, t)
            if o not in exclude and mate[o] < 0 and w[q] > bw:
                best, bw = q, w[q]
        return best, bw

    for _ in range(max_passes):
        improved = False
        for e in np.argsort(-w, kind="stable"):
            if chosen[e]:
                continue
            i, j = pairs[e]
            ei, ej = mate[i], mate[j]
            if ei >= 0 and ei == ej:
                continue
            pi = other(ei, i) if ei >= 0 else -1
            pj = other(ej, j) if ej >= 0 else -1
            loss = wt(ei) + wt(ej)
            # freed partners pi, pj may pick up a free neighbour (not i, j, each other's)
            for q in (ei, ej):
                if q >= 0:
                    mate[pairs[q][0]] = -1
                    mate[pairs[q][1]] = -1
            mate[i] = mate[j] = e
            fi, gi = best_free(pi, {i, j}) if pi >= 0 else (-1, 0.0)
            if fi >= 0:
                mate[pi] = fi
                mate[other(fi, pi)] = fi
            fj, gj = best_free(pj, {i, j}) if pj >= 0 else (-1, 0.0)
            gain = w[e] + gi + gj - loss
            if gain > 1e-12:
                for q in (ei, ej):
                    if q >= 0:
                        chosen[q] = False
                chosen[e] = True
                if fi >= 0:
                    chosen[fi] = True
                if fj >= 0:
                    chosen[fj] = True
                    mate[pj] = fj
                    mate[other(fj, pj)] = fj
                improved = True
            else:   # undo
                if fi >= 0:
                    mate[pi] = -1
                    mate[other(fi, pi)] = -1
                mate[i] = mate[j] = -1
                for q in (ei, ej):
                    if q >= 0:
                        mate[pairs[q][0]] = q
                        mate[pairs[q][1]] = q
        if not improved:
            break
    return chosen


def _exact(n_tri, pairs, w, time_limit):
    from scipy.optimize import Bounds, LinearConstraint, milp
    from scipy import sparse
    e = len(pairs)
    rows = np.concatenate([pairs[:, 0], pairs[:, 1]])
    cols = np.concatenate([np.arange(e), np.arange(e)])
    a = sparse.csr_matrix((np.ones(2 * e), (rows, cols)), shape=(n_tri, e))
    res = milp(-w, constraints=LinearConstraint(a, 0, 1), integrality=np.ones(e),
               bounds=Bounds(0, 1), options={"time_limit": float(time_limit)})
    if res.x is None:
        raise MeshingError("the exact quad pairing found no solution (%s): use method='local'"
                           % res.message)
    return res.x > 0.5


def match_triangles(nodes, tris, labels=None, min_quality=MIN_PAIR_QUALITY, method="local",
                    time_limit=10.0):
    """Choose triangle pairs to join into quads (a maximum-weight matching, see module doc).

    nodes (N, 3), tris (T, 3) counter-clockwise; labels (T,) optional region (CAD face) of
    each triangle, pairs never join two regions; min_quality: smallest quad scaled
    Jacobian accepted (MIN_PAIR_QUALITY = 0.75 keeps every corner angle in [48.6, 131.4]
    degrees; 0.5 would allow [30, 150], but a pair quad with a 145 degree corner against a
    curved boundary leaves a folded child after the split).
    method: "greedy", "local" (greedy + length-3 path improvements, default) or "exact"
    (integer program, small meshes only; ``time_limit`` seconds).

    Returns ``pairs`` (P, 2) triangle ids, the quads (P, 4) they make, and their weights.
    """
    nodes = np.asarray(nodes, dtype=np.float64)
    tris = np.asarray(tris, dtype=np.int32).reshape(-1, 3)
    if method not in ("greedy", "local", "exact"):
        raise InputError("unknown pairing method %r: use 'greedy', 'local' or 'exact'" % method)
    pairs, loc = dual_pairs(tris)
    if labels is not None:
        labels = np.asarray(labels)
        same = labels[pairs[:, 0]] == labels[pairs[:, 1]]
        pairs, loc = pairs[same], loc[same]
    quads = pair_quads(tris, pairs, loc)
    w = quad_quality(nodes, quads)
    ok = w >= min_quality
    pairs, quads, w = pairs[ok], quads[ok], w[ok]
    n_tri = len(tris)
    if len(pairs) == 0:
        return pairs, quads, w
    if method == "exact":
        chosen = _exact(n_tri, pairs, w, time_limit)
    else:
        mate, chosen = _greedy(n_tri, pairs, w)
        if method == "local":
            chosen = _local_search(n_tri, pairs, w, mate, chosen)
    return pairs[chosen], quads[chosen], w[chosen]


# ----------------------------------------------------------------------------- splitting
def split_to_quads(n_nodes, quads, tris):
    """Split quads in four and triangles in three (Fig. 10), sharing edge mid-points.

    Returns a dict:
      quads      (4 Q + 3 T, 4) int32 new quads, counter-clockwise as their parents
      parent     (4 Q + 3 T,) int32: index of the parent element, quads first then triangles
      edge_mid   (E, 2) int32 the parent edges; node n_nodes + e is the mid-point of edge e
      centers    (Q + T,) new node ids of the element centres (quads first)
    New node ids run from n_nodes: first the edge mid-points, then the element centres.
    """
    quads = np.asarray(quads, dtype=np.int32).reshape(-1, 4)
    tris = np.asarray(tris, dtype=np.int32).reshape(-1, 3)
    q, t = len(quads), len(tris)
    e_q = np.sort(quads[:, QUAD_EDGES].reshape(-1, 2), axis=1)
    e_t = np.sort(tris[:, TRI_EDGES].reshape(-1, 2), axis=1)
    alle = np.concatenate([e_q, e_t])
    if len(alle):
        edges, inv = np.unique(alle, axis=0, return_inverse=True)
    else:
        edges, inv = np.zeros((0, 2), np.int64), np.zeros(0, np.int64)
    mid = n_nodes + inv.astype(np.int64)
    mq = mid[:4 * q].reshape(q, 4)          # mid of edge k = (k, k+1)
    mt = mid[4 * q:].reshape(t, 3)
    base = n_nodes + len(edges)
    cq = base + np.arange(q)
    ct = base + q + np.arange(t)
    out = []
    for k in range(4):          # corner k, mid of (k, k+1), centre, mid of (k-1, k)
        out.append(np.stack([quads[:, k], mq[:, k], cq, mq[:, (k + 3) % 4]], axis=1))
    for k in range(3):
        out.append(np.stack([tris[:, k], mt[:, k], ct, mt[:, (k + 2) % 3]], axis=1))
    new = np.concatenate(out) if out else np.zeros((0, 4), np.int64)
    parent = np.concatenate([np.tile(np.arange(q), 4), q + np.tile(np.arange(t), 3)])
    # group the children of each parent together (parent-major order)
    order = np.argsort(parent, kind="stable")
    return {"quads": new[order].astype(np.int32), "parent": parent[order].astype(np.int32),
            "edge_mid": edges.astype(np.int32),
            "centers": np.concatenate([cq, ct]).astype(np.int32)}


def split_points(nodes, split, quads, tris):
    """Straight positions of the new nodes of :func:`split_to_quads` (mid-points, centroids)."""
    em = split["edge_mid"]
    mids = 0.5 * (nodes[em[:, 0]] + nodes[em[:, 1]])
    cq = nodes[np.asarray(quads, dtype=np.int64).reshape(-1, 4)].mean(axis=1) if len(quads) \
        else np.zeros((0, 3))
    ct = nodes[np.asarray(tris, dtype=np.int64).reshape(-1, 3)].mean(axis=1) if len(tris) \
        else np.zeros((0, 3))
    return np.concatenate([nodes, mids, cq, ct])


# ----------------------------------------------------------------------------- helpers
def boundary_nodes(elements, edge_table):
    """Nodes on edges used by exactly one element (the mesh boundary)."""
    edges, inv = unique_edges(elements, edge_table)
    cnt = np.bincount(inv.ravel(), minlength=len(edges))
    b = edges[cnt == 1]
    return np.unique(b)


def triangles_to_quads(nodes, tris, labels=None, all_quad=True, min_quality=MIN_PAIR_QUALITY,
                       method="local"):
    """The conversion of section 3.6 on straight elements (no surface projection).

    all_quad=True: pairs -> quads, then every quad split in four and every left-over
    triangle in three: an all-quad mesh.  all_quad=False: quad-dominant, the pairs and the
    left-over triangles, nothing split.
    Returns ``(nodes, quads, tris)``; ``tris`` is empty in the all-quad mode.
    """
    nodes = np.asarray(nodes, dtype=np.float64)
    tris = np.asarray(tris, dtype=np.int32).reshape(-1, 3)
    pairs, quads, _ = match_triangles(nodes, tris, labels, min_quality, method)
    left = np.ones(len(tris), dtype=bool)
    left[pairs.ravel()] = False
    rest = tris[left]
    if not all_quad:
        return nodes, quads.astype(np.int32), rest
    split = split_to_quads(len(nodes), quads, rest)
    return split_points(nodes, split, quads, rest), split["quads"], np.zeros((0, 3), np.int32)
