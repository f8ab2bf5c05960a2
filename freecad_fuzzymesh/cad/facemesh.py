# SPDX-License-Identifier: LGPL-2.1-or-later
r"""Conforming triangles on the faces of a shape, each face meshed in its (u, v) domain.

For every face:

1. Boundary points.  The nodes of the face's edges (``NodeSet.edge_nodes``, shared with
   the neighbouring faces) get (u, v) from the edge's curve on that face (its p-curve,
   evaluated at the edge nodes' curve parameters).  A seam edge of a periodic face has two
   p-curves, at u and u + period: its nodes appear twice in (u, v), as two local points
   that stand for the same node.  A degenerated edge (a sphere's pole) is a segment in
   (u, v) that stands for one vertex: it gets several local points, all that vertex.
2. Interior points: the face nodes of the NodeSet, with the (u, v) they were sampled at.
3. Delaunay triangulation (core.delaunay) in (u, v) scaled by the surface metric (u by sqrt(E), v by
   sqrt(G), E and G of the first fundamental form averaged over the face), so that the
   triangles are not stretched by the parametrisation.
4. Boundary recovery by edge flips (Sloan's method, the paper's ref. 13): every boundary
   segment missing from the triangulation is made an edge by flipping the edges that cross
   it.  In two dimensions this always succeeds without new points, so the edge nodes stay
   exactly those of the NodeSet and the neighbouring faces need no update:

        before: segment a-b crosses c-d        after the flip: a-b is an edge
              c                                      c
             /|\                                    / \
            / | \                                  /   \
           a  |  b                                a-----b
            \ | /                                  \   /
             \|/                                    \ /
              d                                      d

5. Triangles outside the trimmed face (holes, the convex hull's extra triangles) are
   removed by a flood fill that changes side each time it crosses a boundary segment
   (not an edge lying inside the face, oriented Internal, which stays a mesh edge).
6. Edges are flipped where that raises the smallest 3-D angle of the two triangles (the
   flip must stay valid in (u, v) and may not touch a boundary segment): a Delaunay-like
   mesh on the surface itself, which the averaged metric of step 3 cannot give on
   surfaces whose metric varies (spheres, tori, B-splines).  Planes and cylinders skip it:
   their scaled (u, v) is an isometry.
7. Local points are mapped back to node ids; triangles that collapse (two corners on a
   pole) are dropped; triangles are oriented along the face's outward normal
   (counter-clockwise in (u, v) is along S_u x S_v; reversed faces turn round).

The result, over all faces, is a watertight surface mesh: closed and manifold when the
shape's faces close a volume, which is what the solid pipeline needs as its boundary.
"""
import math

import numpy as np

from ..errors import MeshingError
from .faceboundary import boundaries, ordered_edge_nodes

FACE_KIND = 2
CHORD_DEVIATION = 0.1   # a chord between boundary nodes farther than this x its length
CHORD_ROUNDS = 8        # rounds of chord nodes per face


def _orient(p, a, b, c):
    return (p[b][0] - p[a][0]) * (p[c][1] - p[a][1]) - (p[b][1] - p[a][1]) * (p[c][0] - p[a][0])


class _Triangulation:
    """A mutable 2-D triangulation: triangles (lists, CCW) and neighbours (opposite corner k)."""

    def __init__(self, pts, tris, nbr):
        self.p = pts
        self.t = [list(x) for x in tris]
        self.n = [list(x) for x in nbr]
        self.vt = [set() for _ in range(len(pts))]
        for i, tr in enumerate(self.t):
            for v in tr:
                self.vt[v].add(i)

    def edge_tris(self, a, b):
        return [t for t in self.vt[a] & self.vt[b]]

    def has_edge(self, a, b):
        return len(self.vt[a] & self.vt[b]) > 0

    def flip(self, t, k):
        """Flip the edge opposite corner k of triangle t; returns False if not convex."""
        u = self.n[t][k]
        if u < 0:
            return False
        tr, ur = self.t[t], self.t[u]
        a, b, c = tr[k], tr[(k + 1) % 3], tr[(k + 2) % 3]
        j = [i for i in range(3) if ur[i] != b and ur[i] != c][0]
        d = ur[j]
        p = self.p
        if _orient(p, a, b, d) <= 0 or _orient(p, a, d, c) <= 0:
            return False
        n_ab = self.n[t][(k + 2) % 3]
        n_ca = self.n[t][(k + 1) % 3]
        # u = (d, c, b) from j: opposite c is edge (b, d), opposite b is edge (d, c)
        jc = [i for i in range(3) if ur[i] == c][0]
        jb = [i for i in range(3) if ur[i] == b][0]
        n_bd = self.n[u][jc]
        n_dc = self.n[u][jb]
        self.t[t] = [a, b, d]
        self.n[t] = [n_bd, u, n_ab]
        self.t[u] = [a, d, c]
        self.n[u] = [n_dc, n_ca, t]
        if n_bd >= 0:
            self.n[n_bd][self.n[n_bd].index(u)] = t
        if n_ca >= 0:
            self.n[n_ca][self.n[n_ca].index(t)] = u
        self.vt[c].discard(t)
        self.vt[b].discard(u)
        self.vt[a].add(u)
        self.vt[d].add(t)
        return True

    def flip_edge(self, a, b):
        ts = self.edge_tris(a, b)
        if len(ts) != 2:
            return False
        t = ts[0]
        k = [i for i in range(3) if self.t[t][i] != a and self.t[t][i] != b][0]
        return self.flip(t, k)

    # ---------------------------------------------------------------- segment recovery
    def _crosses(self, a, b, c, d):
        """Segment c-d crosses segment a-b in their interiors."""
        p = self.p
        o1 = _orient(p, a, b, c)
        o2 = _orient(p, a, b, d)
        o3 = _orient(p, c, d, a)
        o4 = _orient(p, c, d, b)
        return o1 * o2 < 0 and o3 * o4 < 0

    def crossing_edges(self, a, b):
        out = set()
        for t in self.vt[a]:
            tr = self.t[t]
            for k in range(3):
                c, d = tr[(k + 1) % 3], tr[(k + 2) % 3]
                if a in (c, d) or b in (c, d):
                    continue
                if self._crosses(a, b, c, d):
                    out.add((min(c, d), max(c, d)))
        if not out:
            return []
        # march from a towards b collecting the edges crossed
        result = list(out)
        frontier = list(out)
        seen = set(out)
        while frontier:
            c, d = frontier.pop()
            for t in self.edge_tris(c, d):
                tr = self.t[t]
                for k in range(3):
                    x, y = tr[(k + 1) % 3], tr[(k + 2) % 3]
                    e = (min(x, y), max(x, y))
                    if e in seen or a in e or b in e:
                        continue
                    if self._crosses(a, b, e[0], e[1]):
                        seen.add(e)
                        result.append(e)
                        frontier.append(e)
        return result

    def recover(self, a, b, max_iter=10000):
        if self.has_edge(a, b):
            return True
        queue = self.crossing_edges(a, b)
        it = 0
        while queue and it < max_iter:
            it += 1
            c, d = queue.pop(0)
            if not self.has_edge(c, d):
                continue
            ts = self.edge_tris(c, d)
            if len(ts) != 2:
                continue
            t = ts[0]
            k = [i for i in range(3) if self.t[t][i] not in (c, d)][0]
            x = self.t[t][k]
            if self.flip(t, k):
                y = self.t[t][2]        # the flip made t = (x, c-or-d, y): new edge x-y
                if self._crosses(a, b, x, y):
                    queue.append((min(x, y), max(x, y)))
            else:
                queue.append((c, d))
        return self.has_edge(a, b)


def _neighbours(tris, n):
    """(T, 3) neighbour across the edge opposite each corner (-1 on the hull)."""
    t = np.asarray(tris, dtype=np.int64)
    a = t[:, [1, 2, 0]].ravel()          # edge opposite corner k runs t[k+1] -> t[k+2]
    b = t[:, [2, 0, 1]].ravel()
    key = a * n + b
    order = np.argsort(key)
    sk = key[order]
    want = b * n + a                    # the same edge, walked the other way
    pos = np.clip(np.searchsorted(sk, want), 0, len(sk) - 1)
    hit = sk[pos] == want
    nb = np.where(hit, order[pos] // 3, -1)
    return nb.reshape(-1, 3)


class FaceError(MeshingError):
    """A face that could not be meshed: ``face_index`` (0-based) and the reason."""

    def __init__(self, fi, exc):
        super().__init__(str(exc), face=fi + 1)
        self.face_index = fi


class SegmentCrossing(MeshingError):
    """Boundary segments of a face that its triangulation cannot hold, because they cross
    other segments in (u, v) or run through a boundary point: ``edges`` are the CAD edges
    (0-based) whose segments should be split."""

    def __init__(self, bnd, xy, lost, gid):
        segs = bnd.segments
        edges = set()
        for k in lost:
            edges.add(int(bnd.seg_edge[k]))
            a, b = xy[segs[k, 0]], xy[segs[k, 1]]
            c, d = xy[segs[:, 0]], xy[segs[:, 1]]

            def orient(p, q, r):
                return (q[..., 0] - p[..., 0]) * (r[..., 1] - p[..., 1]) - \
                    (q[..., 1] - p[..., 1]) * (r[..., 0] - p[..., 0])
            o1, o2 = orient(a, b, c), orient(a, b, d)
            o3, o4 = orient(c, d, a), orient(c, d, b)
            cross = (o1 * o2 <= 0) & (o3 * o4 <= 0)
            shared = ((segs == segs[k, 0]) | (segs == segs[k, 1])).any(axis=1)
            edges.update(int(e) for e in bnd.seg_edge[cross & ~shared])
        k = lost[0]
        super().__init__("%d boundary segment(s) of the face cross others in its parameter "
                         "space (first: nodes %d-%d): use a smaller spacing near this face"
                         % (len(lost), gid[segs[k, 0]], gid[segs[k, 1]]))
        self.edges = edges


def _triangulate(xy):
    """Delaunay triangles (counter-clockwise) of the scaled (u, v) points, and neighbours."""
    from ..core.delaunay import delaunay_2d
    tris, dup = delaunay_2d(xy, return_duplicates=True)
    dup = np.asarray(dup)
    if np.any(dup >= 0):
        raise MeshingError("%d face point(s) coincide in the face's parameter space: the "
                           "face's nodes are closer than its tolerance; use a larger spacing"
                           % int(np.sum(dup >= 0)))
    tris = np.asarray(tris, dtype=np.int64)
    # a canonical order -- each triangle from its smallest vertex, triangles sorted -- so
    # that the greedy steps after this one do not depend on the kernel's cell storage
    if len(tris):
        k = np.argmin(tris, axis=1)
        tris = tris[np.arange(len(tris))[:, None], (k[:, None] + np.arange(3)) % 3]
        tris = tris[np.lexsort((tris[:, 2], tris[:, 1], tris[:, 0]))]
    return tris, _neighbours(tris, len(xy))


def _min_angles(P, a, b, c):
    """Smallest 3-D angle (radians) of each triangle (a, b, c), 0 for degenerate ones."""
    pa, pb, pc = P[a], P[b], P[c]
    out = np.full(len(a), np.pi)
    for x, y, z in ((pa, pb, pc), (pb, pc, pa), (pc, pa, pb)):
        u = y - x
        v = z - x
        nu = np.linalg.norm(u, axis=1)
        nv = np.linalg.norm(v, axis=1)
        cos = np.einsum("ij,ij->i", u, v) / np.maximum(nu * nv, 1e-300)
        ang = np.arccos(np.clip(cos, -1.0, 1.0))
        ang[(nu == 0) | (nv == 0)] = 0.0
        out = np.minimum(out, ang)
    return out


class FaceMesher:
    """Triangles of the faces of a :class:`~freecad_fuzzymesh.cad.domain.Domain`."""

    def __init__(self, dom, ns, improve=True):
        self.dom = dom
        self.ns = ns
        self.improve = improve
        self.emap = {e.hashCode(): i for i, e in enumerate(dom.edges)}
        self._edge_cache = {}

    @property
    def points(self):
        """The node coordinates (face meshing may add chord nodes to the NodeSet)."""
        return self.ns.points

    def edge_nodes(self, ei):
        """Node ids and curve parameters along edge ei (cad.faceboundary.ordered_edge_nodes)."""
        return ordered_edge_nodes(self.dom, self.ns, ei)

    def boundary(self, fi):
        """The FaceBoundary of face fi (local boundary points and segments in (u, v))."""
        return boundaries(self.dom, self.ns, fi)

    def mesh_face(self, fi):
        """Triangles (T, 3) of node ids on face fi, oriented along its outward normal."""
        face = self.dom.faces[fi]
        ns = self.ns
        bnd = self.boundary(fi)
        segs = [tuple(x) for x in bnd.segments.tolist()]
        planar = type(face.Surface).__name__ == "Plane"
        fixed = {(min(a, b), max(a, b)) for a, b in bnd.gid[bnd.segments].tolist()}
        for _ in range(CHORD_ROUNDS):
            interior = np.nonzero((ns.kind == FACE_KIND) & (ns.entity == fi))[0]
            tri, inside, gid = self._triangulate_face(face, bnd, segs, interior)
            T = np.array([tri.t[i] for i in range(len(tri.t)) if inside[i]],
                         dtype=np.int64).reshape(-1, 3)
            G = gid[T]
            ok = (G[:, 0] != G[:, 1]) & (G[:, 1] != G[:, 2]) & (G[:, 2] != G[:, 0])
            G = G[ok]
            if bnd.poles and self.improve:
                G = self._improve_poles(G, bnd.poles, fixed, set(bnd.gid.tolist()))
            if planar:
                break
            new_uv, new_p, new_h = self._chord_nodes(face, bnd, G, fixed)
            if not len(new_uv):
                break
            ns.add(new_p, FACE_KIND, fi, new_h, uv=new_uv)
        if face.Orientation == "Reversed":
            G = G[:, [0, 2, 1]]
        return G.astype(np.int32)

    def _chord_nodes(self, face, bnd, G, fixed):
        """New face nodes where an edge between two boundary nodes cuts through the solid.

        An edge of the face's triangles that joins two boundary nodes without being a
        boundary segment spans the face from side to side; on a curved face (a half
        cylinder whose width is under two spacings, a cone near its apex) such a chord runs
        far inside the surface and can coincide with a chord of the neighbouring face.
        Where the chord's mid-point lies more than CHORD_DEVIATION times its length from
        the surface point of its (u, v) mid-point, that surface point becomes a node (the
        geometry overrules the spacing there)."""
        empty = np.zeros((0, 2)), np.zeros((0, 3)), np.zeros(0)
        if not len(G):
            return empty
        on_bnd = np.zeros(len(self.ns.points), bool)
        on_bnd[bnd.gid] = True
        E = np.sort(np.concatenate([G[:, [0, 1]], G[:, [1, 2]], G[:, [2, 0]]]), axis=1)
        E = np.unique(E[on_bnd[E].all(axis=1)], axis=0)
        E = [e for e in E.tolist() if tuple(e) not in fixed]
        if not E:
            return empty
        E = np.array(E, dtype=np.int64)
        P = self.ns.points
        mid = 0.5 * (P[E[:, 0]] + P[E[:, 1]])
        L = np.linalg.norm(P[E[:, 0]] - P[E[:, 1]], axis=1)
        # the chord's (u, v) mid-point, between the local copies of its ends (a seam or a
        # pole node has several) that lie closest in the scaled plane; a projection of the
        # 3-D mid-point would be ill-posed (near a cylinder's axis, say)
        copies = {}
        for li, g in enumerate(bnd.gid.tolist()):
            copies.setdefault(g, []).append(li)
        xy = bnd.scaled(bnd.uv)
        uv = np.empty((len(E), 2))
        for k, (a, b) in enumerate(E.tolist()):
            ca, cb = copies[a], copies[b]
            i, j = min(((i, j) for i in ca for j in cb),
                       key=lambda ij: float(np.sum((xy[ij[0]] - xy[ij[1]]) ** 2)))
            uv[k] = 0.5 * (bnd.uv[i] + bnd.uv[j])
        S = self.dom.surface(bnd.fi).points(uv)
        sel = np.flatnonzero(np.linalg.norm(S - mid, axis=1) > CHORD_DEVIATION * L)
        if not len(sel):
            return empty
        # one new node per place: none within a twentieth of the chord of a node of the
        # face or of another new node (a narrow strip needs nodes closer than its chords)
        from scipy.spatial import cKDTree
        near = np.unique(G)
        d, _ = cKDTree(P[near]).query(S[sel])
        sel = sel[d > 0.05 * L[sel]]
        keep = []
        for i in sel[np.argsort(-L[sel])]:
            if all(np.linalg.norm(S[i] - S[j]) > 0.05 * max(L[i], L[j]) for j in keep):
                keep.append(i)
        keep = np.array(keep, dtype=np.int64)
        return uv[keep].reshape(-1, 2), S[keep].reshape(-1, 3), L[keep]

    def _triangulate_face(self, face, bnd, segs, interior):
        """Steps 3-6 of the module docstring: (triangulation, inside flags, node id of each
        local point)."""
        ns = self.ns
        uv = bnd.uv
        if len(interior):
            uv = np.vstack([uv, ns.uv[interior]])
        gid = np.concatenate([bnd.gid, interior.astype(np.int64)])
        if len(uv) < 3:
            raise MeshingError("the face has fewer than 3 nodes: use a smaller spacing")
        xy = bnd.scaled(uv)
        tris, nbr = _triangulate(xy)
        tri = _Triangulation([tuple(p) for p in xy.tolist()], tris.tolist(), nbr.tolist())
        constrained = {(min(a, b), max(a, b)) for a, b in segs}
        for a, b in segs:
            tri.recover(a, b)
        # a later recovery may have undone an earlier one: once more for those
        for a, b in [s for s in constrained if not tri.has_edge(*s)]:
            tri.recover(a, b)
        lost = [k for k, (a, b) in enumerate(segs) if not tri.has_edge(a, b)]
        if lost:
            raise SegmentCrossing(bnd, xy, lost, gid)
        inner = {(min(a, b), max(a, b)) for (a, b), w in zip(segs, bnd.walls) if not w}
        inside = self._classify(tri, constrained - inner)
        self._remove_boundary_slivers(tri, constrained, inside)
        if self.improve and type(face.Surface).__name__ not in ("Plane", "Cylinder"):
            # on planes and cylinders the scaled (u, v) is an isometry: Delaunay there is
            # Delaunay on the surface already
            self._improve(tri, constrained, inside, gid, len(bnd.gid))
        return tri, inside, gid

    @staticmethod
    def _remove_boundary_slivers(tri, constrained, inside, rel=1e-10):
        """Flip away inside triangles of (nearly) zero area in (u, v) with two boundary sides.

        Three consecutive nodes of a straight boundary (a seam, an iso-parametric p-curve)
        are collinear up to rounding; when the middle one lies a hair outside, Delaunay
        fills the hair with a sliver that the flood fill counts as inside.  Flipping its
        third side gives two proper triangles (the quad is convex: the middle node bulges).
        """
        p = tri.p
        for _ in range(3):
            changed = False
            for t in range(len(tri.t)):
                if not inside[t]:
                    continue
                a, b, c = tri.t[t]
                area2 = _orient(p, a, b, c)
                l2 = max((p[x][0] - p[y][0]) ** 2 + (p[x][1] - p[y][1]) ** 2
                         for x, y in ((a, b), (b, c), (c, a)))
                if area2 > rel * l2:
                    continue
                for k in range(3):
                    x, y = tri.t[t][(k + 1) % 3], tri.t[t][(k + 2) % 3]
                    u = tri.n[t][k]
                    if (min(x, y), max(x, y)) in constrained or u < 0 or not inside[u]:
                        continue
                    if tri.flip(t, k):
                        changed = True
                        break
            if not changed:
                break

    def _refan(self, pole, ring, ref, fixed_edges, boundary, extra=()):
        """Triangles of the cavity round *pole* bounded by *ring* (directed edges x -> y of
        the removed triangles (pole, x, y)), made in the pole's tangent plane: Delaunay of
        the projected ring and pole, ring edges recovered, outside removed.  None when the
        ring is not one simple chain or the projection folds."""
        P = self.ns.points
        succ = {}
        for x, y in ring:
            if x in succ:
                return None
            succ[x] = y
        targets = set(succ.values())
        heads = [x for x in succ if x not in targets]
        if len(heads) > 1:
            return None
        start = heads[0] if heads else next(iter(succ))
        order = [start]
        while order[-1] in succ and len(order) <= len(succ):
            nxt = succ[order[-1]]
            if nxt == start:
                break
            order.append(nxt)
        closed = bool(order) and succ.get(order[-1]) == start
        if len(order) != len(succ) + (0 if closed else 1):
            return None
        poly = order if closed else [pole] + order
        pts = poly + ([pole] if closed else [])
        pts += sorted(set(extra) - set(pts))    # nodes of the cavity off its ring (folds)
        if len(set(pts)) != len(pts):
            return None
        e1 = np.cross(ref, [1.0, 0.0, 0.0])
        if np.linalg.norm(e1) < 0.5:
            e1 = np.cross(ref, [0.0, 1.0, 0.0])
        e1 /= np.linalg.norm(e1)
        e2 = np.cross(ref, e1)
        X = np.array([[(P[g] - P[pole]) @ e1, (P[g] - P[pole]) @ e2] for g in pts])
        try:
            tris, nbr = _triangulate(X)
        except MeshingError:
            return None
        tri = _Triangulation([tuple(q) for q in X.tolist()], tris.tolist(), nbr.tolist())
        bound = [(k, (k + 1) % len(poly)) for k in range(len(poly))]
        index = {g: k for k, g in enumerate(pts)}
        interior = [(index[a], index[b]) for a, b in fixed_edges if a in index and b in index]
        interior = [e for e in interior if (min(e), max(e)) not in
                    {(min(x), max(x)) for x in bound}]
        for a, b in bound + interior:
            if not tri.recover(a, b):
                return None
        walls = {(min(a, b), max(a, b)) for a, b in bound}
        if any(not tri.has_edge(a, b) for a, b in walls):
            return None
        inside = self._classify(tri, walls)
        out = [[pts[v] for v in t] for t, ok in zip(tri.t, inside) if ok]
        if len({v for t in out for v in t}) != len(pts):
            return None                         # a node would be left out
        for t in out:
            n = np.cross(P[t[1]] - P[t[0]], P[t[2]] - P[t[0]])
            if n @ ref <= 0:
                return None
            for k in range(3):
                a, b = t[k], t[(k + 1) % 3]
                if a in boundary and b in boundary and (min(a, b), max(a, b)) not in fixed_edges:
                    return None                 # a chord across the face (see _chord_nodes)
        return out

    def _improve_poles(self, G, poles, fixed_edges, boundary=frozenset(), passes=6):
        """Rebuild and improve the triangles round collapsed poles (step 7).

        In (u, v) a pole is a segment of distinct points, and near it the averaged metric is
        far off: a triangle there may join the pole to two nodes of one meridian (a needle
        in 3-D) or fold over its neighbour, which step 6 cannot see.  Each pole's triangles
        are replaced, when one of them is folded or flat, by a triangulation of their cavity
        made in the pole's tangent plane (:meth:`_refan`); then the edges with an end on the
        pole or its first ring are flipped where the smallest 3-D angle grows and both new
        triangles face the way the old pair did.
        A pole whose cavity cannot be redone that way keeps its triangles.
        """
        P = self.ns.points
        G = [list(t) for t in G.tolist()]

        def normal(t):
            a, b, c = P[t[0]], P[t[1]], P[t[2]]
            return np.cross(b - a, c - a)

        def angle(t):
            return _min_angles(P, *[np.array([v]) for v in t])[0]

        for pole in poles:
            fan = [i for i, t in enumerate(G) if pole in t]
            if len(fan) < 2:
                continue
            ref = sum(normal(G[i]) for i in fan)
            nref = np.linalg.norm(ref)
            if nref == 0:
                continue
            ref = ref / nref
            out = {}
            folded = False
            for i in fan:
                t = G[i]
                k = t.index(pole)
                x, y = t[(k + 1) % 3], t[(k + 2) % 3]
                if x == pole or y == pole:
                    continue
                if (y, x) in out:
                    del out[(y, x)]          # a folded pair: the edge is inside the fan
                    folded = True
                else:
                    out[(x, y)] = True
                e2 = max(float(np.sum((P[t[m]] - P[t[m - 1]]) ** 2)) for m in range(3))
                if normal(t) @ ref <= 1e-3 * e2:
                    folded = True            # a needle, or a triangle turned over
            if folded:
                new = self._refan(pole, out, ref, fixed_edges, boundary,
                                  extra=[v for i in fan for v in G[i] if v != pole])
                if new is not None:
                    fan_set = set(fan)
                    G = [t for i, t in enumerate(G) if i not in fan_set] + new
            # flips near the pole -- edges with an end on the pole's first ring, the spokes
            # included -- where the 3-D angle criterion asks for them: the (u, v) flips of
            # step 6 cannot make them where the parameter space is most distorted
            for _ in range(passes):
                edges = {}
                for i, t in enumerate(G):
                    for k in range(3):
                        a, b = t[k], t[(k + 1) % 3]
                        edges.setdefault((min(a, b), max(a, b)), []).append(i)
                ring = {v for t in G if pole in t for v in t}
                flipped = False
                done = set()
                for (a, b), ts in list(edges.items()):
                    if len(ts) != 2 or (a not in ring and b not in ring) or (a, b) in fixed_edges:
                        continue
                    i, j = ts
                    if i in done or j in done:
                        continue
                    c = [v for v in G[i] if v != a and v != b][0]
                    d = [v for v in G[j] if v != a and v != b][0]
                    if c == d or (min(c, d), max(c, d)) in edges:
                        continue
                    if c in boundary and d in boundary:
                        # a new edge between two boundary nodes would be a chord across
                        # the face (see _chord_nodes): not made by a flip
                        continue
                        continue
                    ti = G[i]
                    k = ti.index(a)
                    if ti[(k + 1) % 3] == b:       # G[i] = (a, b, c), G[j] = (b, a, d)
                        n1, n2 = [a, d, c], [d, b, c]
                    else:                          # G[i] = (b, a, c), G[j] = (a, b, d)
                        n1, n2 = [a, c, d], [c, b, d]
                    pair = normal(G[i]) + normal(G[j])
                    if normal(n1) @ pair <= 0 or normal(n2) @ pair <= 0:
                        continue
                    if min(angle(n1), angle(n2)) > min(angle(G[i]), angle(G[j])) + 1e-9:
                        G[i], G[j] = n1, n2
                        done.update((i, j))
                        flipped = True
                if not flipped:
                    break
        return np.array(G, dtype=np.int64).reshape(-1, 3)

    @staticmethod
    def _classify(tri, constrained):
        nt = len(tri.t)
        label = [-1] * nt
        queue = []
        for i in range(nt):
            for k in range(3):
                if tri.n[i][k] < 0:
                    a, b = tri.t[i][(k + 1) % 3], tri.t[i][(k + 2) % 3]
                    lab = 1 if (min(a, b), max(a, b)) in constrained else 0
                    if label[i] < 0:
                        label[i] = lab
                        queue.append(i)
        while queue:
            i = queue.pop()
            for k in range(3):
                j = tri.n[i][k]
                if j < 0 or label[j] >= 0:
                    continue
                a, b = tri.t[i][(k + 1) % 3], tri.t[i][(k + 2) % 3]
                cross = (min(a, b), max(a, b)) in constrained
                label[j] = label[i] ^ (1 if cross else 0)
                queue.append(j)
        return [lab == 1 for lab in label]

    def _improve(self, tri, constrained, inside, gid, nb, passes=12):
        """Flip edges where the smallest 3-D angle of their two triangles grows (step 6).

        Each pass scores every flippable edge at once (numpy), then flips the improving
        ones in order of gain, skipping an edge when one of its triangles has already been
        changed in this pass (the next pass looks at it again).
        """
        P = self.ns.points
        for _ in range(passes):
            T = np.array(tri.t, dtype=np.int64)
            N = np.array(tri.n, dtype=np.int64)
            ins = np.array(inside, dtype=bool)
            t_idx, k_idx = np.nonzero((N >= 0) & ins[:, None])
            u_idx = N[t_idx, k_idx]
            keep = ins[u_idx] & (t_idx < u_idx)
            t_idx, k_idx, u_idx = t_idx[keep], k_idx[keep], u_idx[keep]
            if not len(t_idx):
                return
            a = T[t_idx, k_idx]
            b = T[t_idx, (k_idx + 1) % 3]
            c = T[t_idx, (k_idx + 2) % 3]
            U = T[u_idx]
            d = np.where((U[:, 0] != b) & (U[:, 0] != c), U[:, 0],
                         np.where((U[:, 1] != b) & (U[:, 1] != c), U[:, 1], U[:, 2]))
            ga, gb, gc, gd = gid[a], gid[b], gid[c], gid[d]
            now = np.minimum(_min_angles(P, ga, gb, gc), _min_angles(P, gd, gc, gb))
            new = np.minimum(_min_angles(P, ga, gb, gd), _min_angles(P, ga, gd, gc))
            gain = new - now
            # a flip never makes an edge between two boundary points that is not a boundary
            # segment: such a chord spans the face and leaves its surface (see _chord_nodes)
            chord = (a < nb) & (d < nb)
            cand = np.nonzero((gain > 1e-9) & (ga != gd) & ~chord)[0]
            if not len(cand):
                return
            cand = cand[np.argsort(-gain[cand])]
            touched = set()
            flips = 0
            for i in cand.tolist():
                t, u = int(t_idx[i]), int(u_idx[i])
                if t in touched or u in touched:
                    continue
                bb, cc = int(b[i]), int(c[i])
                if (min(bb, cc), max(bb, cc)) in constrained:
                    continue
                k = tri.t[t].index(int(a[i])) if int(a[i]) in tri.t[t] else -1
                if k < 0 or tri.n[t][k] != u:
                    continue
                if tri.flip(t, k):
                    touched.update((t, u))
                    flips += 1
            if not flips:
                return

    def mesh(self, faces=None, rounds=6):
        """dict face index -> (T, 3) int32 node ids, for all faces or the given ones.

        Where the chords of two edges of a face cross in its (u, v) plane (a small arc
        close to a large one, a strip's sides), the segments of those edges are halved and
        every face they bound is meshed again, up to *rounds* times."""
        fs = list(range(len(self.dom.faces)) if faces is None else faces)
        out = {}
        todo = list(fs)
        for r in range(rounds + 1):
            redo = set()
            for fi in todo:
                try:
                    out[fi] = self.mesh_face(fi)
                except SegmentCrossing as exc:
                    if r == rounds:
                        raise FaceError(fi, exc) from None
                    self.dom.refine_edges(self.ns, sorted(exc.edges))
                    redo.update(f for ei in exc.edges for f in self.dom.edge_faces[ei])
                    redo.add(fi)
                except MeshingError as exc:
                    raise FaceError(fi, exc) from None
            todo = [f for f in fs if f in redo]
            if not todo:
                break
        return out


def mesh_faces(dom, ns, faces=None, improve=True):
    """Triangles of each face: dict face index -> (T, 3) node ids (see module docstring)."""
    return FaceMesher(dom, ns, improve=improve).mesh(faces)


def edge_segments(mesher):
    """dict (a, b) sorted node pair -> edge index, for consecutive nodes along each edge."""
    out = {}
    for ei in mesher.ns.edge_nodes:
        ids, _ = mesher.edge_nodes(ei)
        for a, b in zip(ids[:-1].tolist(), ids[1:].tolist()):
            if a != b:
                out[(min(a, b), max(a, b))] = ei
    return out
