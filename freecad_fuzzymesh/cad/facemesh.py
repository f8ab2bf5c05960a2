# SPDX-License-Identifier: LGPL-2.1-or-later
r"""Conforming triangles on the faces of a shape, each face meshed in its (u, v) domain.

For every face:

1. Boundary points (cad.faceboundary).  The nodes of the face's edges (shared with the
   neighbouring faces) get (u, v) from each edge's curve on that face, its p-curve, at the
   edge nodes' curve parameters.  A seam edge of a periodic face has two p-curves, a
   period apart: its nodes appear twice in (u, v), as two local points that stand for the
   same node.  A degenerated edge (a sphere's pole) is a segment in (u, v) that stands for
   one vertex: it gets several local points, all that vertex.
2. Interior points: the face nodes of the NodeSet, with the (u, v) they were sampled at.
3. The constrained triangulation in the C kernel (core.cdt), in (u, v) scaled by the
   surface metric (u by sqrt(E), v by sqrt(G), E and G of the first fundamental form
   averaged over the face; a cone without its apex is rolled out flat instead, an
   isometry, ``faceboundary._cone_development``): Delaunay; every boundary segment made an
   edge by flips
   (Sloan's method, the paper's ref. 13), which in two dimensions needs no new point, so
   the edge nodes stay those the neighbouring faces see::

        before: segment a-b crosses c-d        after the flip: a-b is an edge
              c                                      c
             /|\                                    / \
            / | \                                  /   \
           a  |  b                                a-----b
            \ | /                                  \   /
             \|/                                    \ /
              d                                      d

   then the triangles outside the trimmed face (holes, the hull's extra triangles) removed
   by a flood fill that changes side across each boundary segment (not across an edge
   lying inside the face, which stays a mesh edge); then, except on planes and cylinders
   (whose scaled (u, v) is an isometry), edges flipped where that raises the smallest 3-D
   angle of their two triangles -- a Delaunay-like mesh on the surface itself -- never
   making an edge between two boundary points.
   Boundary segments that cross in (u, v) (the chords of a small arc close to a large one)
   halve the segments of their CAD edges, and every face of those edges is meshed again.
4. Chords: an edge between two boundary nodes that is not a boundary segment spans the
   face; where its mid-point lies far from the surface (a curved face narrower than two
   spacings), the surface point there becomes a node and the face is triangulated again.
5. Local points are mapped back to node ids; triangles that collapse (two corners on a
   pole) are dropped; the triangles round a pole are rebuilt in the pole's tangent plane
   where they fold, and flipped where the 3-D angles ask for it; edges that face two
   very obtuse 3-D angles are flipped where (u, v) forbade it and the surface allows it
   (``_flip_in_3d``); triangles are oriented
   along the face's outward normal (counter-clockwise in (u, v) is along S_u x S_v;
   reversed faces turn round).

The result, over all faces, is a watertight surface mesh: closed and manifold when the
shape's faces close a volume, which is what the solid pipeline needs as its boundary.
"""

import numpy as np

from ..core import cdt
from ..core.quality import triangle_angles
from ..core.topology import FACE
from ..errors import InputError, MeshingError
from .faceboundary import boundaries, ordered_edge_nodes

CHORD_DEVIATION = 0.1   # a chord between boundary nodes farther than this x its length
CHORD_ROUNDS = 8        # rounds of chord nodes per face


class FaceError(MeshingError):
    """A face that could not be meshed: ``face_index`` (0-based) and the reason."""

    def __init__(self, fi, exc):
        super().__init__(str(exc), face=fi + 1)
        self.face_index = fi


class SegmentCrossing(MeshingError):
    """Boundary segments of a face that its triangulation cannot hold, because they cross
    other segments in (u, v) or run through a boundary point: ``edges`` are the CAD edges
    (0-based) whose segments should be split."""

    def __init__(self, message, edges):
        super().__init__(message)
        self.edges = set(int(e) for e in edges)


def _pair_keys(E):
    """One int64 per node pair (a, b) of an (n, 2) array of node ids: a * 2^31 + b."""
    E = np.asarray(E, dtype=np.int64).reshape(-1, 2)
    return (E[:, 0] << 31) + E[:, 1]


def _one_apex(xy, gid, segs, walls, nb, poles):
    """The plane points of a face with its pole's copies made one point (the first copy):
    (xy, gid, segments, walls, boundary count, the index of each kept segment among
    *segs*), segments between two copies dropped."""
    copies = np.flatnonzero(np.isin(gid[:nb], list(poles)))
    if len(copies) < 2:
        return xy, gid, segs, walls, nb, np.arange(len(segs))
    keep = np.ones(len(gid), bool)
    to = np.arange(len(gid))
    for p in set(gid[copies].tolist()):
        same = copies[gid[copies] == p]
        to[same] = same[0]
        keep[same[1:]] = False
    new_index = np.cumsum(keep) - 1
    S = new_index[to[np.asarray(segs, dtype=np.int64).reshape(-1, 2)]]
    live = S[:, 0] != S[:, 1]
    W = np.asarray(walls, dtype=bool)[live] if walls is not None else None
    return xy[keep], gid[keep], S[live], W, int(keep[:nb].sum()), np.flatnonzero(live)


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


FLIP3D_EXCESS = np.radians(20.0)   # _flip_in_3d: opposite angles over 180 + this
FLIP3D_GAIN = np.radians(2.0)      # _flip_in_3d: the smallest angle must grow by this
FLIP3D_PASSES = 4


def _flip_in_3d(G, P, fixed_keys, on_boundary, passes=FLIP3D_PASSES):
    """Flips that the (u, v) plane forbids and the surface asks for (step 5).

    The kernel's quality flips keep both triangles counter-clockwise in the scaled (u, v)
    plane.  Where that plane is far from isometric (near a pole of a rational B-spline
    sphere, the scale of u falls to a fraction of its mean) an edge can keep two 3-D
    angles near 140 degrees facing it -- far from Delaunay on the surface, and the volume
    mesh's Delaunay then has the other diagonal, a surface triangle that no boundary
    recovery brings back.  Such an edge (opposite 3-D angles summing to more than
    180 + FLIP3D_EXCESS degrees) is flipped where the smallest angle of the pair grows,
    both new triangles face the way the old pair did, the edge is no boundary segment
    (*fixed_keys*), and the new one joins no two boundary nodes (*on_boundary*, a mask of
    node ids: it would be a chord across the face) nor exists already.  Vectorised
    detection; the loop runs over the few edges found.  G (T, 3) node ids, its
    orientation kept; returns the new G."""
    G = np.array(G, dtype=np.int64).reshape(-1, 3)
    for _ in range(passes):
        if len(G) < 2:
            return G
        a = G.ravel()
        b = G[:, [1, 2, 0]].ravel()
        c = G[:, [2, 0, 1]].ravel()
        tri = np.repeat(np.arange(len(G)), 3)
        key = _pair_keys(np.column_stack([np.minimum(a, b), np.maximum(a, b)]))
        order = np.argsort(key, kind="stable")
        ks = key[order]
        same = np.flatnonzero(ks[1:] == ks[:-1])
        if not len(same):
            return G
        h1, h2 = order[same], order[same + 1]
        # the angle at each half-edge's opposite corner (half-edge 3 t + k faces corner
        # k + 2 of triangle t)
        ang = np.radians(triangle_angles(P, G))[:, [2, 0, 1]].ravel()
        excess = ang[h1] + ang[h2] - np.pi
        cand = np.flatnonzero((excess > FLIP3D_EXCESS) & (a[h1] == b[h2]) & (b[h1] == a[h2]))
        cand = cand[~np.isin(ks[same[cand]], fixed_keys)]
        if not len(cand):
            return G
        added = set()           # the edges this pass made (ks: the ones it began with)
        done = set()
        flipped = False
        for k in cand[np.argsort(-excess[cand])].tolist():
            i, j = int(tri[h1[k]]), int(tri[h2[k]])
            if i in done or j in done:
                continue
            x, y = int(a[h1[k]]), int(b[h1[k]])        # G[i] holds x -> y, G[j] y -> x
            c1, c2 = int(c[h1[k]]), int(c[h2[k]])
            if c1 == c2 or (on_boundary[c1] and on_boundary[c2]):
                continue
            new_key = (min(c1, c2) << 31) + max(c1, c2)
            at = int(np.searchsorted(ks, new_key))
            if new_key in added or (at < len(ks) and ks[at] == new_key):
                continue
            n1, n2 = [x, c2, c1], [c2, y, c1]
            old = np.array([G[i], G[j]])
            new = np.array([n1, n2])
            nold = np.cross(P[old[:, 1]] - P[old[:, 0]], P[old[:, 2]] - P[old[:, 0]]).sum(axis=0)
            nnew = np.cross(P[new[:, 1]] - P[new[:, 0]], P[new[:, 2]] - P[new[:, 0]])
            if not (nnew @ nold > 0).all():
                continue
            if _min_angles(P, new[:, 0], new[:, 1], new[:, 2]).min() < \
                    _min_angles(P, old[:, 0], old[:, 1], old[:, 2]).min() + FLIP3D_GAIN:
                continue
            G[i], G[j] = n1, n2
            added.add(new_key)
            done.update((i, j))
            flipped = True
        if not flipped:
            return G
    return G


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
        planar = type(face.Surface).__name__ == "Plane"
        # the boundary segments as sorted node pairs, keyed (no Python per segment)
        fixed = np.sort(bnd.gid[bnd.segments].reshape(-1, 2), axis=1)
        fixed_keys = np.unique(_pair_keys(fixed))
        fixed_pairs = set(map(tuple, fixed.tolist())) if bnd.poles else None   # poles only
        for _ in range(CHORD_ROUNDS):
            interior = np.nonzero((ns.on == FACE) & (ns.entity == fi))[0]
            T, gid = self._triangulate_face(face, bnd, interior)
            G = gid[T]
            ok = (G[:, 0] != G[:, 1]) & (G[:, 1] != G[:, 2]) & (G[:, 2] != G[:, 0])
            G = G[ok]
            if bnd.poles and self.improve and bnd.developed is None:
                G = self._improve_poles(G, bnd.poles, fixed_pairs, set(bnd.gid.tolist()))
            if planar:
                break
            on_bnd = np.zeros(len(ns.points), bool)
            on_bnd[bnd.gid] = True
            if self.improve and not bnd.isometric:
                G = _flip_in_3d(G, ns.points, fixed_keys, on_bnd)
            new_uv, new_p, new_h = self._chord_nodes(bnd, G, fixed_keys, on_bnd)
            if not len(new_uv) and bnd.poles:
                new_uv, new_p, new_h = self._pole_rings(bnd, G)
            if not len(new_uv):
                break
            ns.add(new_p, FACE, fi, new_h, uv=new_uv)
        if face.Orientation == "Reversed":
            G = G[:, [0, 2, 1]]
        return G.astype(np.int32)

    def _chord_nodes(self, bnd, G, fixed_keys, on_bnd):
        """New face nodes where an edge between two boundary nodes cuts through the solid.

        An edge of the face's triangles that joins two boundary nodes without being a
        boundary segment spans the face from side to side; on a curved face (a half
        cylinder whose width is under two spacings, a cone near its apex) such a chord runs
        far inside the surface and can coincide with a chord of the neighbouring face.
        Where the chord's mid-point lies more than CHORD_DEVIATION times its length from
        the surface point of its (u, v) mid-point, that surface point becomes a node (the
        geometry overrules the spacing there).  *fixed_keys*: the sorted ``_pair_keys`` of
        the face's boundary segments; *on_bnd*: the mask of the face's boundary nodes."""
        empty = np.zeros((0, 2)), np.zeros((0, 3)), np.zeros(0)
        if not len(G):
            return empty
        E = np.sort(np.concatenate([G[:, [0, 1]], G[:, [1, 2]], G[:, [2, 0]]]), axis=1)
        E = np.unique(E[on_bnd[E].all(axis=1)], axis=0).astype(np.int64)
        E = E[~np.isin(_pair_keys(E), fixed_keys)]
        if not len(E):
            return empty
        P = self.ns.points
        mid = 0.5 * (P[E[:, 0]] + P[E[:, 1]])
        L = np.linalg.norm(P[E[:, 0]] - P[E[:, 1]], axis=1)
        # the chord's (u, v) mid-point, between the local copies of its ends (a seam or a
        # pole node has several) that lie closest in the scaled plane; a projection of the
        # 3-D mid-point would be ill-posed (near a cylinder's axis, say)
        copies = {}
        ends = np.flatnonzero(np.isin(bnd.gid, E))     # the local copies of the chords' ends
        for li, g in zip(ends.tolist(), bnd.gid[ends].tolist()):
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

    POLE_RING = 3     # _pole_rings: nodes put round a pole whose triangles fold onto it

    def _pole_rings(self, bnd, G):
        """New face nodes round a pole whose triangles do not go round it: fewer than three
        nodes about the pole, or one triangle twice (the two sides of a seam each joining
        the pole to the same two nodes: the first ring round a cone's apex, where the
        spacing stops at its floor and the circle shrinks on).  POLE_RING nodes at the
        parameter distance of the pole's nearest neighbour, spread along the pole's segment
        in (u, v), none within a fifth of that neighbour's distance of a node of the face."""
        empty = np.zeros((0, 2)), np.zeros((0, 3)), np.zeros(0)
        P = self.ns.points
        on_face = set(bnd.gid.tolist())
        mine = np.union1d(np.flatnonzero((self.ns.on == FACE) & (self.ns.entity == bnd.fi)),
                          bnd.gid)
        out_uv, out_h = [], []
        for pole in sorted(bnd.poles):
            fan = G[(G == pole).any(axis=1)]
            if not len(fan) or ((fan == pole).sum(axis=1) != 1).any():
                continue
            ring = np.unique(fan[fan != pole])
            twice = len(np.unique(np.sort(fan, axis=1), axis=0)) < len(fan)
            if len(ring) >= 3 and not twice:
                continue
            seg = bnd.uv[bnd.gid == pole]
            if len(seg) < 2:
                continue
            along = int(np.argmax(seg.max(axis=0) - seg.min(axis=0)))   # the pole's segment
            radial = 1 - along
            c0 = float(np.median(seg[:, radial]))
            dist = np.linalg.norm(P[ring] - P[pole], axis=1)
            near = int(ring[np.argmin(dist)])
            cand = bnd.uv[bnd.gid == near] if near in on_face else self.ns.uv[[near]]
            r = float(cand[np.argmin(np.abs(cand[:, radial] - c0)), radial])
            lo, hi = float(seg[:, along].min()), float(seg[:, along].max())
            uv = np.empty((self.POLE_RING, 2))
            uv[:, along] = lo + (np.arange(self.POLE_RING) + 0.5) / self.POLE_RING * (hi - lo)
            uv[:, radial] = r
            X = self.dom.surface(bnd.fi).points(uv)
            d = np.linalg.norm(X[:, None, :] - P[mine][None, :, :], axis=2).min(axis=1)
            ok = d > 0.2 * float(dist.min())
            out_uv.append(uv[ok])
            out_h.append(np.full(int(ok.sum()), float(dist.min())))
        if not sum(len(u) for u in out_uv):
            return empty
        uv = np.vstack(out_uv)
        return uv, self.dom.surface(bnd.fi).points(uv), np.concatenate(out_h)

    def _triangulate_face(self, face, bnd, interior):
        """Steps 3-6 of the module docstring in the C kernel (core.cdt): (triangles of local
        points, node id of each local point)."""
        ns = self.ns
        uv = bnd.uv
        if len(interior):
            uv = np.vstack([uv, ns.uv[interior]])
        gid = np.concatenate([bnd.gid, interior.astype(np.int64)])
        if len(uv) < 3:
            raise MeshingError("the face has fewer than 3 nodes: use a smaller spacing")
        # on planes, cylinders and rolled-out cones the plane is an isometry: Delaunay there
        # is Delaunay on the surface already (and 3-D flips would thin a cone's apex fan
        # to two triangles, the same one twice across the seam)
        improve = self.improve and not bnd.isometric
        nb = len(bnd.gid)
        xy, segs, walls = bnd.scaled(uv), bnd.segments, bnd.walls
        seg_index = np.arange(len(segs))     # the face's segment of each one triangulated
        if bnd.developed is not None and bnd.poles:
            # a rolled-out cone: the copies of its apex are one point, the sector's corner
            xy, gid, segs, walls, nb, seg_index = _one_apex(xy, gid, segs, walls, nb,
                                                            bnd.poles)
        try:
            tris, _ = cdt.triangulate(xy, segs, walls=walls,
                                      xyz=ns.points[gid] if improve else None,
                                      improve=improve, no_chords=nb)
        except cdt.CDTInputError as exc:
            if exc.kind in ("crossing", "through") and exc.segments:
                raise SegmentCrossing(
                    "boundary segments of the face cross in its parameter space (%s): use a "
                    "smaller spacing near this face" % exc,
                    bnd.seg_edge[seg_index[list(exc.segments)]]) from None
            if exc.kind == "duplicate":
                raise MeshingError("two of the face's nodes coincide in its parameter space "
                                   "(%s): the face's edges come closer than its tolerance; "
                                   "use a larger spacing or repair the shape" % exc) from None
            raise MeshingError("the face's boundary in its parameter space is not closed "
                               "(%s): its edges do not meet within the merging tolerance; "
                               "repair the shape (Part > Check geometry, Refine shape)"
                               % exc) from None
        return tris.astype(np.int64), gid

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
        bound = [(k, (k + 1) % len(poly)) for k in range(len(poly))]
        index = {g: k for k, g in enumerate(pts)}
        interior = [(index[a], index[b]) for a, b in fixed_edges
                    if a != b and a in index and b in index]
        walls = {(min(x), max(x)) for x in bound}
        interior = [e for e in interior if (min(e), max(e)) not in walls]
        try:
            tris, _ = cdt.triangulate(X, bound + interior,
                                      walls=[True] * len(bound) + [False] * len(interior),
                                      improve=False)
        except InputError:        # the projection folds, or the ring crosses itself
            return None
        out = [[pts[v] for v in t] for t in tris.tolist()]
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
