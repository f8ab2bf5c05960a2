# SPDX-License-Identifier: LGPL-2.1-or-later
"""A FreeCAD shape seen by the mesher: vertices, edges, faces, a boundary triangulation.

Node placement follows the paper's order (section 3.3): vertices, then edges, then faces;
earlier nodes are fixed.  Edges get nodes by arc length so that the count follows the
integral of ds/h; faces get candidates on a (u, v) lattice fine enough for the surface
metric, accepted by their 3-D distance to the nodes already placed, so the 3-D spacing
follows h whatever the parametrisation (periodic seams and sphere poles included).
"""
import math

import numpy as np

import FreeCAD
import Part

from ..errors import GeometryError, InputError
from ..core import nodes as core_nodes

VERTEX, EDGE, FACE, VOLUME = 0, 1, 2, 3
ACCEPT_RATIO = 0.85   # a candidate is kept when no node is closer than ACCEPT_RATIO * h
LATTICE = 0.35        # face lattice step as a fraction of the local spacing


def _vec_array(vectors):
    return np.array([[v.x, v.y, v.z] for v in vectors], dtype=np.float64).reshape(-1, 3)


def surface_points(face, UV):
    """3-D points of face parameters (K, 2): closed form for planes and cylinders, else
    FreeCAD's evaluation point by point."""
    surf = face.Surface
    if isinstance(surf, (Part.Plane, Part.Cylinder)) and len(UV):
        o = _vec_array([face.valueAt(0.0, 0.0)])[0]
        if isinstance(surf, Part.Plane):
            du = _vec_array([face.valueAt(1.0, 0.0)])[0] - o
            dv = _vec_array([face.valueAt(0.0, 1.0)])[0] - o
            return o + UV[:, :1] * du + UV[:, 1:] * dv
        c = _vec_array([surf.Center])[0]
        ax = _vec_array([surf.Axis])[0]
        x0 = _vec_array([surf.value(0.0, 0.0)])[0]
        xa = _vec_array([surf.value(0.5 * math.pi, 0.0)])[0]
        vdir = _vec_array([surf.value(0.0, 1.0)])[0] - x0
        e1 = x0 - c - np.dot(x0 - c, ax) * ax
        e2 = xa - c - np.dot(xa - c, ax) * ax
        base = c + np.dot(x0 - c, ax) * ax
        u, v = UV[:, :1], UV[:, 1:]
        return base + np.cos(u) * e1 + np.sin(u) * e2 + v * vdir
    return _vec_array([face.valueAt(float(a), float(b)) for a, b in UV])


def _in_face_domain(face, UV, P, shape, bound, bound_h):
    """Which lattice parameters lie in the trimmed face.

    Planar faces: even-odd point-in-polygon of the boundary wires mapped to (u, v).
    Other faces: FreeCAD's exact test (``isPartOfDomain``, 10-30 us a call and more) runs only
    for lattice points within 0.8 h (3-D) of the face's boundary nodes, which are about h
    apart; the other points form connected regions of the lattice that the boundary does not
    cross, and one exact test decides each region.
    """
    from scipy import ndimage
    from scipy.spatial import cKDTree
    if isinstance(face.Surface, Part.Plane):
        return _in_plane_domain(face, UV)
    n = len(UV)
    if not len(bound):
        near = np.zeros(n, bool)
    else:
        d, j = cKDTree(bound).query(P, k=1)
        near = d <= 0.8 * bound_h[j]
    out = np.zeros(n, bool)
    idx = np.where(near)[0]
    out[idx] = [face.isPartOfDomain(float(UV[i, 0]), float(UV[i, 1])) for i in idx]
    labels, count = ndimage.label((~near).reshape(shape))
    labels = labels.ravel()
    if count:
        first = np.full(count + 1, -1)
        order = np.arange(n)[::-1]
        first[labels[order]] = order
        for lab in range(1, count + 1):
            i = first[lab]
            out[labels == lab] = face.isPartOfDomain(float(UV[i, 0]), float(UV[i, 1]))
    return out


def _in_plane_domain(face, UV):
    from matplotlib.path import Path
    surf = face.Surface
    size = face.BoundBox.DiagonalLength
    inside = np.zeros(len(UV), bool)
    for wire in face.Wires:
        if not wire.isClosed():   # an edge inside the face bounds no area (and OCC's
            continue              # discretisation of such a wire can end the process)
        pts = wire.discretize(Deflection=max(1e-5 * size, 1e-9))
        poly = np.array([surf.parameter(p) for p in pts])
        inside ^= Path(poly).contains_points(UV)
    return inside


class NodeSet:
    """Nodes placed on the boundary (and later the volume) of a domain.

    points (N,3); kind (N,) int8 VERTEX/EDGE/FACE/VOLUME; entity (N,) int32 the index of
    the vertex / edge / face in the shape's Vertexes / Edges / Faces; uv (N,2) face
    parameters of face nodes (NaN elsewhere); h (N,) spacing at each node;
    edge_nodes: edge index -> (node ids ordered along the edge, curve parameters).
    """

    def __init__(self):
        self._pts, self._kind, self._ent, self._uv, self._h = [], [], [], [], []
        self.edge_nodes = {}
        self.n = 0

    def add(self, pts, kind, entity, h, uv=None):
        pts = np.asarray(pts, dtype=np.float64).reshape(-1, 3)
        k = len(pts)
        ids = np.arange(self.n, self.n + k, dtype=np.int32)
        self._pts.append(pts)
        self._kind.append(np.full(k, kind, dtype=np.int8))
        self._ent.append(np.full(k, entity, dtype=np.int32))
        self._uv.append(np.full((k, 2), np.nan) if uv is None else np.asarray(uv, float).reshape(-1, 2))
        self._h.append(np.broadcast_to(np.asarray(h, dtype=np.float64), (k,)).copy())
        self.n += k
        return ids

    def _cat(self, parts, empty):
        return np.concatenate(parts) if parts else empty

    @property
    def points(self):
        return self._cat(self._pts, np.zeros((0, 3)))

    @property
    def kind(self):
        return self._cat(self._kind, np.zeros(0, np.int8))

    @property
    def entity(self):
        return self._cat(self._ent, np.zeros(0, np.int32))

    @property
    def uv(self):
        return self._cat(self._uv, np.zeros((0, 2)))

    @property
    def h(self):
        return self._cat(self._h, np.zeros(0))


class Domain:
    """The unique vertices, edges and faces of a shape, and what the mesher asks of them."""

    def __init__(self, shape):
        if not isinstance(shape, Part.Shape):
            raise InputError("expected a Part.Shape, got %s: pass obj.Shape of a Part object"
                             % type(shape).__name__)
        if shape.isNull():
            raise GeometryError("the shape is empty (null): recompute the document object first")
        self.shape = shape
        self.vertices = list(shape.Vertexes)
        self.edges = list(shape.Edges)
        self.faces = list(shape.Faces)
        bb = shape.BoundBox
        self.lo = np.array([bb.XMin, bb.YMin, bb.ZMin])
        self.hi = np.array([bb.XMax, bb.YMax, bb.ZMax])
        self.size = float(np.linalg.norm(self.hi - self.lo))
        self._vmap = {v.hashCode(): i for i, v in enumerate(self.vertices)}
        self._emap = {e.hashCode(): i for i, e in enumerate(self.edges)}
        self.vertex_points = _vec_array([v.Point for v in self.vertices])
        self.edge_vertices = [[self._vmap.get(v.hashCode(), -1) for v in e.Vertexes] for e in self.edges]
        self.face_edges = [[self._emap[e.hashCode()] for e in f.Edges if e.hashCode() in self._emap]
                           for f in self.faces]
        self.edge_faces = [[] for _ in self.edges]
        for fi, eis in enumerate(self.face_edges):
            for ei in set(eis):
                self.edge_faces[ei].append(fi)

    # ---------------------------------------------------------------- boundary triangulation
    def boundary_triangulation(self, tolerance=None):
        """A closed triangulation of the boundary (FreeCAD's tessellation): (V,3), (T,3)."""
        tol = tolerance or max(1e-3 * self.size, 1e-6)
        pts, tris = self.shape.tessellate(tol)
        return _vec_array(pts), np.asarray(tris, dtype=np.int32).reshape(-1, 3)

    # ---------------------------------------------------------------- node sampling
    def sample(self, field, faces=None):
        """Nodes on vertices, edges and faces (all faces, or the given face indices)."""
        ns = NodeSet()
        vh = field.spacing(self.vertex_points) if len(self.vertices) else np.zeros(0)
        vids = ns.add(self.vertex_points, VERTEX, 0, vh)
        ns._ent[-1][:] = np.arange(len(self.vertices))
        face_set = range(len(self.faces)) if faces is None else faces
        used_edges = sorted({e for f in face_set for e in self.face_edges[f]}) if faces is not None \
            else range(len(self.edges))
        for ei in used_edges:
            self._sample_edge(ns, ei, field, vids)
        for fi in face_set:
            self._sample_face(ns, fi, field)
        return ns

    def _sample_edge(self, ns, ei, field, vids):
        edge = self.edges[ei]
        if edge.Degenerated or edge.Length < 1e-12 * max(self.size, 1.0):
            ns.edge_nodes[ei] = (np.array([vids[i] for i in self.edge_vertices[ei][:1]], np.int32),
                                 np.array([edge.FirstParameter]))
            return
        length = edge.Length
        hmin = field.min_spacing()
        n_poly = int(min(max(64, 8 * length / hmin), 200000))
        poly = _vec_array(edge.discretize(Number=n_poly + 1))
        seg = np.linalg.norm(np.diff(poly, axis=0), axis=1)
        s = np.concatenate([[0.0], np.cumsum(seg)])
        hp = field.spacing(poly)
        dens = 0.5 * (1.0 / hp[1:] + 1.0 / hp[:-1]) * seg
        w = np.concatenate([[0.0], np.cumsum(dens)])
        closed = edge.isClosed() if hasattr(edge, "isClosed") else edge.Closed
        nseg = max(3 if closed else 1, int(round(w[-1])))
        targets = np.linspace(0.0, w[-1], nseg + 1)[1:-1]
        s_nodes = np.interp(targets, w, s) * (length / s[-1])
        params = np.array([edge.getParameterByLength(float(x)) for x in s_nodes])
        pts = _vec_array([edge.valueAt(float(t)) for t in params])
        ids = ns.add(pts, EDGE, ei, field.spacing(pts) if len(pts) else np.zeros(0))
        # Edge.Vertexes are not always in parameter order: match the ends by position
        ends = self.edge_vertices[ei]
        first, last = vids[ends[0]], vids[ends[-1]]
        p0 = np.array(tuple(edge.valueAt(edge.FirstParameter)))
        if (np.linalg.norm(self.vertex_points[ends[-1]] - p0) <
                np.linalg.norm(self.vertex_points[ends[0]] - p0)):
            first, last = last, first
        order = np.concatenate([[first], ids, [last]]).astype(np.int32)
        pars = np.concatenate([[edge.FirstParameter], params, [edge.LastParameter]])
        ns.edge_nodes[ei] = (order, pars)

    def _sample_face(self, ns, fi, field):
        face = self.faces[fi]
        u0, u1, v0, v1 = face.ParameterRange
        # surface metric on a coarse grid: largest |S_u|, |S_v| and the smallest spacing
        k = 9
        us = np.linspace(u0, u1, k)
        vs = np.linspace(v0, v1, k)
        su = sv = 0.0
        probe = []
        for u in us:
            for v in vs:
                du, dv = face.derivative1At(float(u), float(v))
                su = max(su, du.Length)
                sv = max(sv, dv.Length)
                probe.append(face.valueAt(float(u), float(v)))
        hprobe = field.spacing(_vec_array(probe))
        fverts = sorted({v for e in self.face_edges[fi] for v in self.edge_vertices[e] if v >= 0})
        bound = ns.points[(np.isin(ns.entity, self.face_edges[fi]) & (ns.kind == EDGE)) |
                          (np.isin(ns.entity, fverts) & (ns.kind == VERTEX))]
        hmin = min(float(hprobe.min()), field.min_spacing() * 4.0)
        if len(bound):
            hmin = min(hmin, float(field.spacing(bound).min()))
        hmin = max(hmin, field.min_spacing())
        step = LATTICE * hmin
        nu = max(2, int(math.ceil((u1 - u0) * su / step)))
        nv = max(2, int(math.ceil((v1 - v0) * sv / step)))
        if nu * nv > 4_000_000:
            raise InputError("face %d would need %d surface candidates at spacing %g: use a coarser "
                             "spacing or a local pattern instead of a fine base spacing"
                             % (fi + 1, nu * nv, hmin))
        gu = u0 + (np.arange(nu) + 0.5) * (u1 - u0) / nu
        gv = v0 + (np.arange(nv) + 0.5) * (v1 - v0) / nv
        UV = np.stack(np.meshgrid(gu, gv, indexing="ij"), axis=-1).reshape(-1, 2)
        P = surface_points(face, UV)
        bound_h = field.spacing(bound) if len(bound) else np.zeros(0)
        keep = _in_face_domain(face, UV, P, (nu, nv), bound, bound_h)
        UV, P = UV[keep], P[keep]
        if not len(UV):
            return
        H = field.spacing(P)
        fixed_mask = np.isin(ns.kind, (VERTEX, EDGE))
        near = self.face_edges[fi]
        sel = fixed_mask & ((ns.kind == VERTEX) | np.isin(ns.entity, near))
        fixed = ns.points[sel]
        acc = core_nodes.accept(P, H, fixed, ns.h[sel], ratio=ACCEPT_RATIO)
        ns.add(P[acc], FACE, fi, H[acc], uv=UV[acc])

    # ---------------------------------------------------------------- projection
    def project_to_face(self, fi, points):
        face = self.faces[fi]
        surf = face.Surface
        out = np.empty_like(points)
        for i, p in enumerate(points):
            u, v = surf.parameter(FreeCAD.Vector(*p))
            q = surf.value(u, v)
            out[i] = (q.x, q.y, q.z)
        return out

    def project_to_edge(self, ei, points):
        curve = self.edges[ei].Curve
        out = np.empty_like(points)
        for i, p in enumerate(points):
            q = curve.value(curve.parameter(FreeCAD.Vector(*p)))
            out[i] = (q.x, q.y, q.z)
        return out

    def distance_to_shape(self, points):
        """Distance of each point to the shape's boundary (slow: tests and checks only)."""
        out = np.empty(len(points))
        for i, p in enumerate(points):
            out[i] = self.shape.distToShape(Part.Vertex(FreeCAD.Vector(*p)))[0]
        return out
