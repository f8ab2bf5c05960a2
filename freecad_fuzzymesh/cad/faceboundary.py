# SPDX-License-Identifier: LGPL-2.1-or-later
"""The boundary of one CAD face in its (u, v) parameter plane, from the shared edge nodes.

The nodes of the face's edges (``NodeSet.edge_nodes``, shared with the neighbouring faces)
get (u, v) from each edge's curve on the face (its p-curve, at the edge nodes' curve
parameters).  The result is a set of *local points* (u, v) with the node id each stands for,
and *segments* joining consecutive local points along each edge:

* a seam edge of a periodic face has two p-curves, a period apart: its nodes appear twice,
  as two local points that stand for the same node;
* a degenerated edge (a sphere's or cone's pole) is a segment in (u, v) that stands for one
  vertex: it gets several local points, all that vertex;
* an edge lying inside the face (oriented Internal or External) gives segments that are
  kept as mesh edges but do not bound the face (``walls`` is False for them);
* everything else appears once.  The p-curves of a STEP file's edges meet only within the
  file's tolerance, so the ends of two edges at one vertex may map to (u, v) points a
  little apart; they are merged within a fifth of the boundary spacing.  A p-curve stored a
  period away from its face is shifted back into the face's parameter range; an edge that
  OCC calls closed on a face that does not span the period (a periodic surface cut along
  its seam line) bounds the face once, by the p-curve that lies in the face's range.

The wall segments close loops in (u, v), so ``inside_tiles`` can classify whole lattices
of parameters by scanlines (even-odd crossings per lattice row, in C), with no call to
FreeCAD per point.
"""
import math

import numpy as np

from ..errors import MeshingError


def _snap_iso(uv, su, sv, span, rel=1e-9):
    """Make an (almost) iso-parametric p-curve exactly so: a seam at u = 0 evaluated from a
    B-spline p-curve wobbles by 1e-16, enough to leave slivers along it."""
    uv = np.array(uv, dtype=np.float64).reshape(-1, 2)
    if len(uv) > 1:
        for c, scale in ((0, su), (1, sv)):
            col = uv[:, c]
            if (col.max() - col.min()) * scale < rel * span:
                uv[:, c] = col[0]
    return uv


def face_metric(surface, k=9):
    """The metric of the face (*surface*: its cad.geomeval.SurfaceEval) on a k x k grid of
    its parameter range: (su, sv, su_max, sv_max, grid points), su and sv the
    root-mean-square |S_u| and |S_v| -- the scales that make (u, v) roughly isometric to
    the surface -- and su_max, sv_max their largest values."""
    u0, u1, v0, v1 = surface.range
    grid = np.stack(np.meshgrid(np.linspace(u0, u1, k), np.linspace(v0, v1, k),
                                indexing="ij"), axis=-1).reshape(-1, 2)
    P, du, dv = surface.derivatives(grid)
    lu = np.einsum("ij,ij->i", du, du)
    lv = np.einsum("ij,ij->i", dv, dv)
    su, sv = math.sqrt(float(lu.mean())), math.sqrt(float(lv.mean()))
    return (su or 1.0), (sv or 1.0), math.sqrt(float(lu.max())), math.sqrt(float(lv.max())), P


def ordered_edge_nodes(dom, ns, ei):
    """Node ids and curve parameters along edge ei, ends matched to the parameters.

    The end vertices are checked against the curve's end points, because a shape's
    ``Edge.Vertexes`` are not always listed in parameter order.  Cached on the NodeSet."""
    cache = ns.__dict__.setdefault("_ordered_edges", {})
    if ei in cache:
        return cache[ei]
    ids, pars = ns.edge_nodes[ei]
    ids = np.array(ids, dtype=np.int64)
    if len(ids) >= 2 and ids[0] != ids[-1]:
        q0, q1 = dom.curve(ei).points([pars[0], pars[-1]])
        x0, x1 = ns.points[ids[0]], ns.points[ids[-1]]
        d_keep = np.linalg.norm(x0 - q0) + np.linalg.norm(x1 - q1)
        d_swap = np.linalg.norm(x1 - q0) + np.linalg.norm(x0 - q1)
        if d_swap < d_keep:
            ids[0], ids[-1] = ids[-1], ids[0]
    cache[ei] = (ids, np.asarray(pars, dtype=np.float64))
    return cache[ei]


def pcurve_uv(face, edge, params, surface=None):
    """(u, v) of the edge's curve on the face at the curve parameters (the stored p-curve,
    or the surface parameters of the edge's points where the face has none)."""
    from .geomeval import CurveEval
    return CurveEval.of_pcurve(face, edge, surface=surface).points(np.asarray(params, float))


def into_range(surface, uv):
    """A p-curve of a periodic surface (*surface*: the face's SurfaceEval) shifted by whole
    periods to the face's parameter range."""
    u0, u1, v0, v1 = surface.range
    uv = np.array(uv, dtype=np.float64).reshape(-1, 2)
    for c, lo, hi, T in ((0, u0, u1, surface.period_u), (1, v0, v1, surface.period_v)):
        if not len(uv) or not T:
            continue
        mid = 0.5 * (uv[:, c].min() + uv[:, c].max())
        k = math.floor((mid - lo) / T) if mid < lo or mid > hi else 0
        if k and not (lo <= mid - k * T <= hi):
            k = math.ceil((mid - hi) / T)
        if k:
            uv[:, c] -= k * T
    return uv


def _cone_development(face):
    """The cone of *face* rolled out flat, as a map (n, 2) (u, v) -> (n, 2) plane points,
    or None (not a cone, or a cone with its apex on the face).

    FreeCAD's cone is S(u, v) = C + (R + v sin a)(cos u X + sin u Y) + v cos a Z: v is the
    length along a generator, so a point lies rho = |v + R / sin a| from the apex, and the
    circle of that radius rolls out to an arc of rho |sin a| per radian of u.  Polar
    coordinates (rho, u |sin a|) are then an isometry of the cone onto the plane: Delaunay
    there is Delaunay on the surface.  The metric-scaled (u, v) is not, where the radius
    changes along the face: a cone from radius 15 to 0.3 is 50 times narrower in u at its
    small end than the mean, and the triangles made there fold in 3-D.  The apex, where
    the face reaches it (a degenerated edge), is the one point rho = 0: its copies in
    (u, v) all map there (``FaceMesher`` triangulates them as one point).  The map keeps
    the orientation of (u, v) (counter-clockwise stays along S_u x S_v)."""
    try:
        surf = face.Surface
    except (TypeError, RuntimeError):
        return None
    if type(surf).__name__ != "Cone":
        return None
    sa = math.sin(float(surf.SemiAngle))
    if abs(sa) < 1e-9:
        return None
    u0, u1, v0, v1 = face.ParameterRange
    c = float(surf.Radius) / sa
    a, b = v0 + c, v1 + c
    if a * b < -1e-12 * max(a * a, b * b):
        return None                      # the apex lies inside the face's range
    sign = 1.0 if (a if abs(a) >= abs(b) else b) > 0 else -1.0
    k = abs(sa)

    def plane(uv, flip=1.0):
        rho = np.maximum(sign * (uv[:, 1] + c), 0.0)
        th = (uv[:, 0] - u0) * k
        return np.column_stack([rho * np.cos(th), flip * rho * np.sin(th)])

    um, vm = 0.5 * (u0 + u1), 0.5 * (v0 + v1)
    du, dv = 1e-3 * max(u1 - u0, 1e-12), 1e-3 * max(v1 - v0, 1e-12)
    q = plane(np.array([[um, vm], [um + du, vm], [um, vm + dv]]))
    e1, e2 = q[1] - q[0], q[2] - q[0]
    flip = 1.0 if e1[0] * e2[1] - e1[1] * e2[0] > 0 else -1.0
    return lambda uv: plane(uv, flip)


class FaceBoundary:
    """Local boundary points and segments of face *fi* (see the module docstring).

    uv (nb, 2) parameters; gid (nb,) node ids; segments (s, 2) local indices; walls (s,)
    bool (False for edges inside the face); seg_edge (s,) the CAD edge of each segment;
    poles: node ids of degenerated edges; sides:
    edge index -> the number of times the edge bounds the face (2 for a seam);
    su, sv: the metric scales (root mean square; su_max, sv_max the largest, probe the
    surface points they were measured at); range (u0, u1, v0, v1); span and tol (scaled units).
    """

    def __init__(self, dom, ns, fi):
        self.fi = fi
        face = dom.faces[fi]
        surface = dom.surface(fi)
        self.su, self.sv, self.su_max, self.sv_max, self.probe = face_metric(surface)
        su, sv = self.su, self.sv
        u0, u1, v0, v1 = self.range = face.ParameterRange
        self.span = span = max((u1 - u0) * su, (v1 - v0) * sv, 1e-300)
        self.tol = tol = 1e-7 * span
        self.developed = _cone_development(face)
        # planes, cylinders and rolled-out cones: the triangulation plane is an isometry
        self.isometric = self.developed is not None or \
            type(face.Surface).__name__ in ("Plane", "Cylinder")
        loc_uv, loc_gid, segs, walls, seg_edge = [], [], [], [], []
        self.poles = set()
        self.sides = {}       # edge index -> how many times the edge bounds the face (1, 2)
        index = {}
        occ = []
        emap = dom._emap
        for e in face.Edges:
            ei = emap.get(e.hashCode())
            if ei is None:
                raise MeshingError("an edge of face %d is not an edge of the shape" % (fi + 1))
            occ.append((ei, e, (not e.Degenerated) and e.isSeam(face)))
        bnodes = [ordered_edge_nodes(dom, ns, ei)[0] for ei, _, _ in occ]
        bnodes = np.concatenate(bnodes) if bnodes else np.zeros(0, np.int64)
        merge = max(tol, 0.2 * float(ns.h[bnodes].min())) if len(bnodes) else tol

        def local(gid, uv, within):
            key_pts = index.setdefault(gid, [])
            x = (uv[0] * su, uv[1] * sv)
            for (q, li) in key_pts:
                if abs(q[0] - x[0]) <= within and abs(q[1] - x[1]) <= within:
                    return li
            li = len(loc_uv)
            loc_uv.append(uv)
            loc_gid.append(gid)
            key_pts.append((x, li))
            return li

        times = {}
        for ei, _, _ in occ:
            times[ei] = times.get(ei, 0) + 1
        for ei, e, seam in occ:
            ids, pars = ordered_edge_nodes(dom, ns, ei)
            versions = [e, e.reversed()] if seam else [e]
            if seam:
                probe = pars[[0, len(pars) // 2, -1]]
                keep = []
                for ev in versions:
                    q = pcurve_uv(face, ev, probe, surface)
                    keep.append(bool(((q[:, 0] >= u0 - tol / su) & (q[:, 0] <= u1 + tol / su) &
                                      (q[:, 1] >= v0 - tol / sv) & (q[:, 1] <= v1 + tol / sv)
                                      ).all()))
                if keep.count(True) == 1:
                    versions = [versions[keep.index(True)]]
            self.sides[ei] = len(versions)
            wall = e.Orientation not in ("Internal", "External")
            for ev in versions:
                if e.Degenerated:
                    # one vertex standing for a segment in (u, v): several local copies
                    r = face.curveOnSurface(ev)
                    t0, t1 = r[1], r[2]
                    a = np.array([r[0].value(t0).x, r[0].value(t0).y])
                    b = np.array([r[0].value(t1).x, r[0].value(t1).y])
                    length = math.hypot((b[0] - a[0]) * su, (b[1] - a[1]) * sv)
                    k = max(3, int(round(length / float(ns.h[ids[0]]))))
                    uvs = _snap_iso(np.array([a + (b - a) * s for s in np.linspace(0, 1, k + 1)]),
                                    su, sv, span)
                    li = [local(int(ids[0]), uv, tol) for uv in uvs]
                    self.poles.add(int(ids[0]))
                else:
                    uvs = _snap_iso(into_range(surface, pcurve_uv(face, ev, pars, surface)), su, sv, span)
                    if len(ids) > 2 and times[ei] == 1 and not seam:
                        # an edge that bounds the face once: its inner nodes are on no
                        # other edge, so each is a new local point, in order; only its end
                        # vertices may be shared (or meet within the merging distance)
                        first = local(int(ids[0]), uvs[0], merge)
                        base = len(loc_uv)
                        loc_uv.extend(uvs[1:-1])
                        loc_gid.extend(ids[1:-1].tolist())
                        li = np.r_[first, np.arange(base, len(loc_uv)),
                                   local(int(ids[-1]), uvs[-1], merge)]
                    else:
                        li = [local(int(g), uv, merge) for g, uv in zip(ids, uvs)]
                li = np.asarray(li, dtype=np.int64)
                keep = li[:-1] != li[1:]
                segs.append(np.column_stack([li[:-1][keep], li[1:][keep]]))
                n_new = int(keep.sum())
                walls.extend([wall] * n_new)
                seg_edge.extend([ei] * n_new)
        self.uv = np.array(loc_uv, dtype=np.float64).reshape(-1, 2)
        self.gid = np.array(loc_gid, dtype=np.int64)
        self.segments = (np.concatenate(segs).astype(np.int64) if segs
                         else np.zeros((0, 2), np.int64))
        self.walls = np.array(walls, dtype=bool)
        self.seg_edge = np.array(seg_edge, dtype=np.int64)

    def scaled(self, uv):
        """(u, v) -> the plane the face is triangulated in: u and v scaled by the face's
        metric, or, on a cone without its apex, the cone rolled out flat (an isometry)."""
        u0, _, v0, _ = self.range
        uv = np.asarray(uv, dtype=np.float64).reshape(-1, 2)
        if self.developed is not None:
            return self.developed(uv)
        return np.column_stack([(uv[:, 0] - u0) * self.su, (uv[:, 1] - v0) * self.sv])

    def inside_tiles(self, tiles):
        """The points of many lattices that lie inside the wall loops, in one pass: *tiles* is
        (K, 6) rows (u_a, u_b, v_a, v_b, mu, mv), each the lattice of mu x mv cell centres of
        its (u, v) rectangle; returns (UV, (tile, i, j)): the inside points, tile after tile,
        each in ``meshgrid(gu, gv, indexing="ij")`` order, with their tile and lattice
        indices.  The even-odd rule by scanlines on every lattice row at once (in C:
        ``core.nodes.tile_inside``)."""
        from ..core import nodes as core_nodes
        S = self.segments[self.walls]
        walls = np.hstack([self.uv[S[:, 0]], self.uv[S[:, 1]]])
        return core_nodes.tile_inside(tiles, walls)


def boundaries(dom, ns, fi):
    """The FaceBoundary of face fi, built once per NodeSet (until its edges change)."""
    cache = ns.__dict__.setdefault("_face_boundaries", {})
    if fi not in cache:
        cache[fi] = FaceBoundary(dom, ns, fi)
    return cache[fi]


def forget_edges(dom, ns, edges):
    """Drop the cached node orders of *edges* and the boundaries of the faces they bound
    (after nodes were added to those edges)."""
    ordered = ns.__dict__.setdefault("_ordered_edges", {})
    faces = ns.__dict__.setdefault("_face_boundaries", {})
    for ei in edges:
        ordered.pop(ei, None)
        for fi in dom.edge_faces[ei]:
            faces.pop(fi, None)
