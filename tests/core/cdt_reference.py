# SPDX-License-Identifier: LGPL-2.1-or-later
"""A reference for the C face triangulation (core.cdt): the same steps in plain Python.

Segment recovery by flips (Sloan), the parity flood fill, the boundary-sliver flips and the
quality flips by the smallest 3-D angle, written with lists and sets.  The tests compare the
kernel against it; the mesher does not use it.
"""
import numpy as np

from freecad_fuzzymesh.errors import MeshingError


def _orient(p, a, b, c):
    return (p[b][0] - p[a][0]) * (p[c][1] - p[a][1]) - (p[b][1] - p[a][1]) * (p[c][0] - p[a][0])


class Triangulation:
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


def neighbours(tris, n):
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


def triangulate(xy):
    """Delaunay triangles (counter-clockwise) of the scaled (u, v) points, and neighbours."""
    from freecad_fuzzymesh.core.delaunay import delaunay_2d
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
    return tris, neighbours(tris, len(xy))


def min_angles(P, a, b, c):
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


def remove_boundary_slivers(tri, constrained, inside, rel=1e-10):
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

def classify(tri, constrained):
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

def improve(P, tri, constrained, inside, gid, nb=0, passes=12):
    """Flip edges where the smallest 3-D angle of their two triangles grows (step 6).

    Each pass scores every flippable edge at once (numpy), then flips the improving
    ones in order of gain, skipping an edge when one of its triangles has already been
    changed in this pass (the next pass looks at it again).
    """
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
        now = np.minimum(min_angles(P, ga, gb, gc), min_angles(P, gd, gc, gb))
        new = np.minimum(min_angles(P, ga, gb, gd), min_angles(P, ga, gd, gc))
        gain = new - now
        # a flip never makes an edge between two boundary points that is not a boundary
        # segment: such a chord spans the face and leaves its surface (see cad.facemesh)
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

