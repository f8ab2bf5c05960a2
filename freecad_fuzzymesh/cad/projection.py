# SPDX-License-Identifier: LGPL-2.1-or-later
"""Nodes on the faces of a shape, and how new ones are put on the surface (the shell
pipeline's mid-side and centre nodes, its smoothing's projection).

``SurfaceNodes`` keeps, beside the positions, each node's CAD classification (``on``:
core.topology VERTEX, EDGE, FACE; ``entity``) and the face parameters of face nodes; the
edge projections are ``cad.domain.Domain``'s.
"""
import numpy as np

from ..core.topology import EDGE, FACE


def _max_metric(face, k=7):
    """Largest |S_u| and |S_v| over a k x k grid of the face's parameter box."""
    u0, u1, v0, v1 = face.ParameterRange
    mu = mv = 0.0
    for u in np.linspace(u0, u1, k):
        for v in np.linspace(v0, v1, k):
            du, dv = face.derivative1At(float(u), float(v))
            mu, mv = max(mu, du.Length), max(mv, dv.Length)
    return mu, mv


class SurfaceNodes:
    """Where each node lies on the CAD shape, and how new nodes are put on it.

    on / entity per node (VERTEX, EDGE, FACE and the index of that vertex, edge or face);
    uv (N, 2): the face parameters of face nodes (NaN for the others).  Face points are
    found by Newton's method on the surface from a nearby (u, v), a few microseconds each,
    where ``Surface.parameter`` (a global projection) costs a millisecond on B-spline and
    revolved surfaces; periodic parameters are unwrapped so that a mid-point next to a seam
    is taken on the right side of it, and next to a pole the 3-D mean is projected.
    """

    def __init__(self, dom, ns):
        self.dom = dom
        self.on = ns.on.astype(np.int8).copy()
        self.entity = ns.entity.astype(np.int32).copy()
        self.uv = ns.uv.astype(np.float64).copy()
        self.points = ns.points.copy()
        self.periods = []
        self.bounds = []
        self.metric = []
        self.planes = {}
        for fi, f in enumerate(dom.faces):
            s = f.Surface
            pu = s.UPeriod() if s.isUPeriodic() else None
            pv = s.VPeriod() if s.isVPeriodic() else None
            self.periods.append((pu, pv))
            self.metric.append(_max_metric(f))
            try:
                b = s.bounds()
            except Exception:           # some surfaces have none: no clamping then
                b = (-np.inf, np.inf, -np.inf, np.inf)
            self.bounds.append((-np.inf if pu else b[0], np.inf if pu else b[1],
                                -np.inf if pv else b[2], np.inf if pv else b[3]))
            if type(s).__name__ == "Plane":
                o = f.valueAt(0.0, 0.0)
                du, dv = f.derivative1At(0.0, 0.0)
                J = np.array([[du.x, du.y, du.z], [dv.x, dv.y, dv.z]])
                self.planes[fi] = (np.array([o.x, o.y, o.z]), J, np.linalg.inv(J @ J.T))

    def extend(self, points, on, entity, uv):
        self.points = np.vstack([self.points, points])
        self.on = np.concatenate([self.on, np.asarray(on, np.int8)])
        self.entity = np.concatenate([self.entity, np.asarray(entity, np.int32)])
        self.uv = np.vstack([self.uv, uv])

    # ------------------------------------------------------------------ surface points
    def plane_uv(self, fi, P):
        """Exact (u, v) of the projections of points P (M, 3) onto planar face fi."""
        o, J, G = self.planes[fi]
        return ((np.asarray(P, dtype=np.float64).reshape(-1, 3) - o) @ J.T) @ G

    def plane_point(self, fi, uv):
        o, J, _ = self.planes[fi]
        return o + np.asarray(uv).reshape(-1, 2) @ J

    def newton(self, fi, p, guess, iters=8):
        """(u, v) of the point of face fi's surface nearest to p, starting from guess."""
        if fi in self.planes:
            return tuple(self.plane_uv(fi, p)[0])
        face = self.dom.faces[fi]
        lo_u, hi_u, lo_v, hi_v = self.bounds[fi]
        u = min(max(float(guess[0]), lo_u), hi_u)
        v = min(max(float(guess[1]), lo_v), hi_v)
        for _ in range(iters):
            q = face.valueAt(u, v)
            du, dv = face.derivative1At(u, v)
            r = (p[0] - q.x, p[1] - q.y, p[2] - q.z)
            a = du.x * du.x + du.y * du.y + du.z * du.z
            b = du.x * dv.x + du.y * dv.y + du.z * dv.z
            c = dv.x * dv.x + dv.y * dv.y + dv.z * dv.z
            ru = du.x * r[0] + du.y * r[1] + du.z * r[2]
            rv = dv.x * r[0] + dv.y * r[1] + dv.z * r[2]
            if a < 1e-10 * (a + c) or c < 1e-10 * (a + c):
                # at a pole one parameter does not move the point: step in the other only,
                # keep the first one where the guess put it
                if a >= c:
                    su, sv = ru / a, 0.0
                else:
                    su, sv = 0.0, rv / (c + 1e-300)
            else:
                det = a * c - b * b
                if det <= 0:
                    break
                su = (c * ru - b * rv) / det
                sv = (a * rv - b * ru) / det
            u = min(max(u + su, lo_u), hi_u)   # never past the edge of a non-periodic
            v = min(max(v + sv, lo_v), hi_v)   # parameter (past a pole lies a fold)
            if su * su * a + sv * sv * c < 1e-24 * (1.0 + a + c):
                break
        return u, v

    def _unwrap(self, fi, uv, ref):
        pu, pv = self.periods[fi]
        uv = np.array(uv, dtype=np.float64)
        if pu:
            uv[0] += pu * np.round((ref[0] - uv[0]) / pu)
        if pv:
            uv[1] += pv * np.round((ref[1] - uv[1]) / pv)
        return uv

    def _guess(self, fi, ids):
        for n in ids:
            if self.on[n] == FACE and self.entity[n] == fi and not np.isnan(self.uv[n, 0]):
                return self.uv[n]
        q = self.points[ids[0]]
        import FreeCAD
        u, v = self.dom.faces[fi].Surface.parameter(FreeCAD.Vector(*q))
        return np.array([u, v])

    def face_point(self, fi, ids, positions=None):
        """Point and (u, v) on face fi for a new node among nodes *ids* (an edge's mid-point,
        an element's centre).

        Normally the surface point at the mean of their (u, v) (periodic parameters taken
        next to the first one): it stays on the surface between them even where the face
        bends sharply.  Next to a pole nodes a few millimetres apart can differ in u by
        anything up to the period; where the parameter spread is much longer than the
        nodes' 3-D spread the new node is the projection of their 3-D mean instead."""
        P = self.points if positions is None else positions
        ids = list(ids)
        ref = self._guess(fi, ids)
        uvs = []
        for n in ids:
            if self.on[n] == FACE and self.entity[n] == fi and not np.isnan(self.uv[n, 0]):
                uv = self.uv[n]
            else:
                uv = self.newton(fi, P[n], ref)
            uvs.append(self._unwrap(fi, uv, ref))
        uvs = np.array(uvs)
        c = P[ids].mean(axis=0)
        spread = 2.0 * max(float(np.linalg.norm(P[n] - c)) for n in ids)
        mu, mv = self.metric[fi]
        if (np.ptp(uvs[:, 0]) * mu > 4.0 * spread or np.ptp(uvs[:, 1]) * mv > 4.0 * spread):
            near = min(range(len(ids)), key=lambda k: float(np.sum((P[ids[k]] - c) ** 2)))
            m = np.array(self.newton(fi, c, uvs[near]))
        else:
            m = uvs.mean(axis=0)
        q = self.dom.faces[fi].valueAt(float(m[0]), float(m[1]))
        return (q.x, q.y, q.z), m

    def edge_point(self, ei, t):
        q = self.dom.edges[ei].valueAt(float(t))
        return (q.x, q.y, q.z)

    def project(self, points, ids):
        """Smoothing callback: the moved face nodes back onto their face (Newton from their
        last (u, v); planes exactly); edge nodes onto their edge."""
        out = np.array(points, dtype=np.float64).reshape(-1, 3)
        ids = np.asarray(ids, dtype=np.int64)
        on, ent = self.on[ids], self.entity[ids]
        for fi in np.unique(ent[on == FACE]).tolist():
            sel = np.nonzero((on == FACE) & (ent == fi))[0]
            if fi in self.planes:
                uv = self.plane_uv(fi, out[sel])
                out[sel] = self.plane_point(fi, uv)
                self.uv[ids[sel]] = uv
                continue
            face = self.dom.faces[fi]
            for k in sel.tolist():
                n = int(ids[k])
                g = self.uv[n] if not np.isnan(self.uv[n, 0]) else self._guess(fi, [n])
                u, v = self.newton(fi, out[k], g, iters=4)
                q = face.valueAt(u, v)
                out[k] = (q.x, q.y, q.z)
                self.uv[n] = (u, v)
        for k in np.nonzero(on == EDGE)[0].tolist():
            out[k] = self.dom.project_to_edge(int(ent[k]), out[k:k + 1])[0]
        return out

    def sync(self, points):
        """Take *points* (after smoothing) as the node positions; refresh face parameters."""
        self.points = np.array(points, dtype=np.float64)
        face_nodes = np.nonzero(self.on == FACE)[0]
        for fi in np.unique(self.entity[face_nodes]).tolist():
            sel = face_nodes[self.entity[face_nodes] == fi]
            if fi in self.planes:
                self.uv[sel] = self.plane_uv(fi, self.points[sel])
                continue
            for n in sel.tolist():
                self.uv[n] = self.newton(fi, self.points[n], self.uv[n], iters=3)
