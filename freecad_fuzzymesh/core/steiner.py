# SPDX-License-Identifier: LGPL-2.1-or-later
"""Slivers that no flip can remove: one new interior node each.

Between two parallel faces about one spacing apart (a sheet, a thin rib) the surface meshes
of both sides can be translates of each other.  Four of their nodes then lie in one plane
across the wall, and the tetrahedron they make is flat; every flip of it needs a fifth node
that is not there, and none of its nodes may move (they are on the boundary).  The remedy is
a node inside the wall: the tetrahedra whose circumsphere contains the flat element's centre
(its Delaunay cavity, grown through faces that are not constrained) are replaced by the
tetrahedra joining that centre to the cavity's boundary faces, when every one of them is
positive and the worst is better than the worst it replaces.  The optimiser then smooths
the new nodes like any other interior node.

The work is per bad element (a handful on a mesh of a million), in Python over the
elements' face neighbours and boundary flags (``conform.faces_present`` and, but in the
first round where the optimiser hands its own on, ``conform.tet_neighbours``: built in C
once a round), not in the optimiser's kernel.
"""
import math

import numpy as np

from .topology import TET_FACE_APEX as _APEX, TET_FACES
from ..errors import InputError

WORST_DIHEDRAL = 10.0   # elements whose worst dihedral angle is under this are worked on
MAX_ELEMENTS = 2000     # at most this many per call (the optimiser has done the bulk)
MAX_GROWTH = 12         # rounds of adding the element behind a face the new node cannot see
ROUNDS = 3              # rebuild the neighbours and try the elements left near earlier insertions


def worst_angles(nodes, tets, quality=None):
    """Per element, the smaller of its smallest dihedral angle and 180 - its largest, in
    degrees (0 for a flat or inverted element): the arcsine of its smallest dihedral sine,
    sin = 3 V |e| / (2 A1 A2) at the edge e between faces of areas A1 and A2 (C kernel
    ``optimize.c``, the optimiser's own quality; *quality*: those values, already known)."""
    from .optimize import SIN_REGULAR, qualities
    q = qualities(nodes, tets) if quality is None else quality
    return np.degrees(np.arcsin(np.clip(q * SIN_REGULAR, 0.0, 1.0)))


def _in_sphere(P, t, p):
    """True where point *p* is strictly inside the circumsphere of element *t* (Python
    floats: a call per element of a cavity, where numpy's per-call cost would dominate)."""
    (ax, ay, az), (bx, by, bz), (cx, cy, cz), (dx, dy, dz) = P[t[:4]].tolist()
    px, py, pz = float(p[0]), float(p[1]), float(p[2])
    u = (bx - ax, by - ay, bz - az)
    v = (cx - ax, cy - ay, cz - az)
    w = (dx - ax, dy - ay, dz - az)
    r = (0.5 * (u[0] * u[0] + u[1] * u[1] + u[2] * u[2]),
         0.5 * (v[0] * v[0] + v[1] * v[1] + v[2] * v[2]),
         0.5 * (w[0] * w[0] + w[1] * w[1] + w[2] * w[2]))
    # the centre x solves [u; v; w] x = r (Cramer's rule on the cofactors)
    vw = (v[1] * w[2] - v[2] * w[1], v[2] * w[0] - v[0] * w[2], v[0] * w[1] - v[1] * w[0])
    wu = (w[1] * u[2] - w[2] * u[1], w[2] * u[0] - w[0] * u[2], w[0] * u[1] - w[1] * u[0])
    uv = (u[1] * v[2] - u[2] * v[1], u[2] * v[0] - u[0] * v[2], u[0] * v[1] - u[1] * v[0])
    det = u[0] * vw[0] + u[1] * vw[1] + u[2] * vw[2]
    if det == 0.0:
        return True          # flat: the sphere is unbounded on the side of p (or a plane)
    x = [(r[0] * vw[k] + r[1] * wu[k] + r[2] * uv[k]) / det for k in range(3)]
    if not all(math.isfinite(c) for c in x):
        return True
    r2 = x[0] * x[0] + x[1] * x[1] + x[2] * x[2]
    qx, qy, qz = px - ax - x[0], py - ay - x[1], pz - az - x[2]
    return qx * qx + qy * qy + qz * qz < r2 * (1.0 - 1e-12)


class _Adjacency:
    """The neighbour across each face of the round's elements (-1: none, or one that an
    insertion of this round has removed) and whether that face must stay."""

    def __init__(self, tets, boundary_faces, n_points, dead, known=None):
        from .conform import faces_present, tet_neighbours
        if known is not None:
            # the optimiser's array is per vertex (the face opposite it): TET_FACES order
            self.nb = np.asarray(known["neighbours"])[:, _APEX]
        else:
            self.nb = tet_neighbours(tets, n_points)
        self.blocked = faces_present(tets, boundary_faces, n_points, per_tet=True)[1]
        self.dead = dead

    def across(self, t, fi):
        if self.blocked[t, fi]:
            return -1
        u = int(self.nb[t, fi])
        return -1 if u < 0 or self.dead[u] else u


def _quality(P, elems, centre):
    """Worst angle of *elems* (vertex -1 standing for *centre*), on their own points."""
    E = np.asarray(elems, np.int64)
    used, local = np.unique(E, return_inverse=True)
    pts = np.vstack([centre[None], P[used[used >= 0]]])   # -1 sorts first: row 0
    if used[0] >= 0:
        pts = pts[1:]
    return float(worst_angles(pts, local.reshape(E.shape)).min())


def _try_insert(P, tets, labels, adj, t0, touched, centre):
    """The new elements around *centre* replacing a cavity around element *t0*, or None."""
    lab = None if labels is None else labels[t0]
    cavity = {t0}
    stack = [t0]
    while stack:
        t = stack.pop()
        for fi in range(4):
            u = adj.across(t, fi)
            if u < 0 or u in cavity or (lab is not None and labels[u] != lab):
                continue
            if _in_sphere(P, tets[u], centre):
                cavity.add(u)
                stack.append(u)
    for _ in range(MAX_GROWTH):
        new, grow = [], None
        for t in cavity:
            for fi, f in enumerate(TET_FACES):
                u = adj.across(t, fi)
                if u >= 0 and u in cavity:
                    continue
                apex = _APEX[fi]
                if _signed6_face(P, tets[t], apex, centre) <= 0:
                    # the new node does not see this face from the cavity's side
                    if u < 0 or (lab is not None and labels[u] != lab):
                        return None
                    grow = u if grow is None else grow
                e = tets[t].copy()
                e[apex] = -1
                new.append(e)
        if grow is None:
            break
        cavity.add(grow)
    else:
        return None
    if any(int(v) in touched for t in cavity for v in tets[t]):
        return "busy"
    return cavity, new


def _signed6_face(P, tet, apex, p):
    """Six times the signed volume of *tet* with its vertex *apex* moved to point *p*."""
    q = P[tet[:4]].tolist()
    q[apex] = (float(p[0]), float(p[1]), float(p[2]))
    (ax, ay, az), (bx, by, bz), (cx, cy, cz), (dx, dy, dz) = q
    ux, uy, uz = bx - ax, by - ay, bz - az
    vx, vy, vz = cx - ax, cy - ay, cz - az
    wx, wy, wz = dx - ax, dy - ay, dz - az
    return -((uy * vz - uz * vy) * wx + (uz * vx - ux * vz) * wy + (ux * vy - uy * vx) * wz)


def split_slivers(nodes, tets, boundary_faces, labels=None, worst=WORST_DIHEDRAL, stats=None,
                  topology=None):
    """Insert one interior node in each element whose worst dihedral angle is under *worst*
    degrees where its Delaunay cavity allows it (see the module doc).

    nodes (N, 3), tets (M, 4) SMESH-oriented, boundary_faces (F, 3) faces that stay, labels
    optional (M,) region per element (a cavity never crosses two).  *topology*: the
    ``topology`` dict of ``optimize.improve`` for exactly these nodes and tets (its
    neighbours and qualities are then not found again).
    Returns
    (nodes, tets, labels, added): the nodes with the new ones appended (N + added rows),
    the elements, the labels (None if none were given) and the number of new nodes.
    """
    P = np.array(nodes, dtype=np.float64).reshape(-1, 3)
    T = np.asarray(tets, dtype=np.int64).reshape(-1, 4).copy()
    L = None if labels is None else np.asarray(labels).copy()
    S = np.asarray(boundary_faces, np.int64).reshape(-1, 3)
    added = tried = 0
    known = topology
    if known is not None and not (len(known["neighbours"]) == len(T) == len(known["quality"])):
        raise InputError("split_slivers: the topology given is not that of the elements")
    w = worst_angles(P, T, None if known is None else known["quality"])
    for _ in range(ROUNDS):
        bad = np.where(w < worst)[0]
        if not len(bad):
            break
        bad = bad[np.argsort(w[bad])][:MAX_ELEMENTS]
        dead = np.zeros(len(T), bool)
        adj = _Adjacency(T, S, len(P), dead, known)
        known = None                   # later rounds: the elements have changed
        touched = set()
        new_tets, new_lab, new_pts = [], [], []
        busy = 0
        for t0 in bad:
            if dead[t0]:
                continue
            tried += 1
            cand = P[T[t0]].mean(axis=0)
            res = _try_insert(P, T, L, adj, int(t0), touched, cand)
            if res == "busy":
                busy += 1
                continue
            if res is None:
                continue
            cavity, elems = res
            q_new = _quality(P, elems, cand)
            if not q_new > float(w[list(cavity)].min()) + 1e-9:
                continue
            E = np.array(elems, np.int64)
            E[E < 0] = len(P) + len(new_pts)
            for c in cavity:
                dead[c] = True
                touched.update(int(v) for v in T[c])
            new_pts.append(cand[None])
            new_tets.append(E)
            if L is not None:
                new_lab.append(np.full(len(E), L[t0], L.dtype))
            added += 1
        if not new_pts:
            break
        P = np.vstack([P] + new_pts)
        T = np.vstack([T[~dead]] + new_tets)
        w = np.concatenate([w[~dead], worst_angles(P, np.vstack(new_tets))])  # only the new
        if L is not None:
            L = np.concatenate([L[~dead]] + new_lab)
        if not busy:
            break
    if stats is not None:
        stats.update(steiner_nodes=added, steiner_tried=tried)
    return P, T.astype(np.int32), L, added
