# SPDX-License-Identifier: LGPL-2.1-or-later
"""Local feature sizes of a shape: the spacing its geometry asks for, as size sources.

A user's spacing coarser than a feature of the part gives flat elements and chordal
volume loss: a 10 mm rod meshed at h = 8 has a hexagon for a section, a strip narrower
than h gets triangles as flat as the strip, a plate thinner than h one sliver layer.
``feature_sources(shape)`` measures what each part of the surface needs and returns it as
size sources (``core.sizefield.Sources``: balls with a wanted spacing and a reason), which
``patterns.FeatureSize`` turns into a graded bound of the spacing field:

================  ==========================================================================
reason            measure and wanted spacing
================  ==========================================================================
face curvature    the largest principal curvature k of each face: analytic for planes,
                  cylinders, spheres, cones and tori (from the radii at each sample); for
                  B-spline and other free-form faces, per facet of the face's
                  triangulation, the largest of the surface's values at the projections of
                  its centroid and vertices (the angle between neighbouring facets over
                  their distance where the surface has no bulk evaluator; the
                  triangulation is refined by angle, so a small fillet-like region of a
                  B-spline face is sampled as finely as a fillet).  With R = 1 / k:
                  h = min(R / per_radian, sqrt(8 delta R)): an element edge turns by at
                  most 1 / per_radian rad, and its sagitta h^2 / (8 R) is at most delta =
                  deviation * V / A (V / A the solid's volume per boundary area: half the
                  thickness of a plate, R / 2 of a rod).  A chord of sagitta s cuts off
                  2/3 s of its length in area, so the chordal volume loss stays below about
                  (2/3) deviation (no delta term for faces without a volume)
edge curvature    circles 1/R, other curves ``curvatureAt`` at 8 + 2 * (knots) parameters;
                  the same h along the edge
short edge        an edge of length L: h = L along it
narrow face       at samples of each boundary edge of a face, the distance w to the nearest
                  other boundary edge of the face that shares no vertex with it (the width of
                  a strip, the height of a short cylinder, the width of a slot face); h = w.
                  Faces whose edges all touch each other (discs, triangles): h = 4 A / P
wall thickness    a ray from each surface sample inward along the normal, against a closed
                  triangulation of the shape; the first wall it leaves by (a face turned
                  within 45 degrees of the ray) at distance t: h = t / (layers + 1/2), a
                  ball over the wall's mid-plane that reaches both faces.  (The node
                  generator keeps volume nodes 0.6 h off the faces and 0.95 h from the face
                  nodes: at h = t / 2 a 1 mm plate gets interior nodes in half of its area,
                  at t / 2.5 everywhere, so N element layers take h = t / (N + 1/2).)
narrow gap        the same ray outward: a face of the part within distance t that faces it:
                  h = t / gap_layers, a ball in the gap that reaches both faces
================  ==========================================================================

Samples are cells of the facets of one triangulation of the shape
(``MeshPart.meshFromShape``, deflection set by the shape's size and an angular one), each
facet cut into cells no larger than its curvature asks for and each cell quartered while
it is larger than the wall or gap its ray measured, so the sampling density is set by the
geometry, never by the mesh spacing; FreeCAD is called per face and per edge, never per sample (rays, widths and
curvature estimates are numpy and C).  Every spacing is floored at ``min_spacing`` (default
diag / 2000): a step or chamfer a thousandth of the part's size (a 0.1 mm shoulder on a
200 mm shaft) is meshed at its own width, while an edge or face of a STEP file's tolerance
size (gaps up to about diag / 1000 between edges that should meet) asks for no finer mesh
than that.

The result is independent of the user's patterns; where a source asks for more than the
user's spacing there, it has no effect (the field is min(h_user, h_geo)).
"""
import math
import time

import numpy as np

from ..core import sizefield as sf
from ..errors import GeometryError, InputError

PER_RADIAN = 1.0           # elements per radian of arc at least (measured default, docs/patterns.md)
DEVIATION = 0.0125         # chordal deviation allowed on curved faces, times the solid's V / A
RATIO = sf.DEFAULT_RATIO    # growth ratio of the geometry's field
LAYERS = 2                 # element layers through a thin wall
GAP_LAYERS = 1             # elements across a narrow gap
MIN_RELATIVE = 5e-4        # default floor of the spacing, times the bounding-box diagonal
DEFLECTION = 2e-3          # linear deflection of the sampling triangulation, times the diagonal
ANGULAR = 0.35             # its angular deflection (rad)
FACING = math.cos(math.radians(45.0))   # a ray's hit counts when the face is turned within 45 deg
ARTEFACT_DEFLECTIONS = 4   # hits on a touching face nearer than this many deflections: artefacts
CORNER_CURVATURE = 4.0     # a facet corner's curvature counts up to this x its centroid's
MAX_SAMPLES = 400_000      # sample cells, at most
MAX_LEVELS = 12            # quarterings of a cell, at most


# --------------------------------------------------------------------------- helpers

def _xyz(vectors):
    return np.array([(v.x, v.y, v.z) for v in vectors], dtype=np.float64).reshape(-1, 3)


def _unit_rows(V):
    n = np.sqrt(np.einsum("ij,ij->i", V, V))
    n[n == 0] = 1.0
    return V / n[:, None]


def _triangulate(shape, lin, ang):
    """(V, T, face index of each triangle) of one closed triangulation of the shape."""
    import MeshPart
    try:
        # (a copy: OCC stores the triangulation in the shape, which is the caller's)
        m = MeshPart.meshFromShape(Shape=shape.copy(), LinearDeflection=float(lin),
                                   AngularDeflection=float(ang), Relative=False, Segments=True)
    except RuntimeError as exc:   # OCC's mesher refuses a broken shape: say which
        raise GeometryError("the shape cannot be triangulated to measure its features (%s): "
                            "check it (Part > Check geometry), or mesh with feature_size=False"
                            % exc) from None
    pts, tris = m.Topology
    V = _xyz(pts)
    T = np.asarray(tris, dtype=np.int64).reshape(-1, 3)
    fid = np.full(len(T), -1, np.int64)
    if m.countSegments() == len(shape.Faces):
        for i in range(m.countSegments()):
            fid[np.asarray(m.getSegment(i), dtype=np.int64)] = i
    return V, T, fid


class _Cells:
    """Rectangular cells that tile the facets, in each facet's own frame.

    A facet with longest edge A-B (length L, unit e1) and apex C at height H above it
    (unit e2, foot at f along A-B) holds the points A + x e1 + y e2 with 0 <= y <= H and
    f y / H <= x <= L - (L - f) y / H.  It is cut into rows of height at most s and each
    row into cells of width at most s; ``refine`` quarters cells.  So a long thin facet (a
    cylinder's strip) becomes a row of cells along it, never a pile of thinner slivers,
    and the cell count is about area / s^2; with *most*, the sizes grow by one factor where
    the count would exceed it."""

    def __init__(self, A, B, C, s, most=None):
        lab = ((B - A) ** 2).sum(1)
        lbc = ((C - B) ** 2).sum(1)
        lca = ((A - C) ** 2).sum(1)
        r1 = (lbc >= lab) & (lbc >= lca)
        r2 = ~r1 & (lca >= lab)
        A2, B2, C2 = A.copy(), B.copy(), C.copy()
        A2[r1], B2[r1], C2[r1] = B[r1], C[r1], A[r1]
        A2[r2], B2[r2], C2[r2] = C[r2], A[r2], B[r2]
        e1 = B2 - A2
        L = np.sqrt((e1 * e1).sum(1))
        ok = L > 0
        e1[ok] /= L[ok, None]
        f = np.einsum("ij,ij->i", C2 - A2, e1)
        e2 = C2 - A2 - f[:, None] * e1
        H = np.sqrt((e2 * e2).sum(1))
        ok &= H > 1e-12 * np.maximum(L, 1e-300)
        e2[ok] /= H[ok, None]
        self.o, self.e1, self.e2, self.L, self.f, self.H = A2, e1, e2, L, f, H
        t = np.flatnonzero(ok)
        s = np.broadcast_to(np.asarray(s, dtype=np.float64), (len(A),))[t]
        if most is not None:
            # rows of height s, each at most ceil(L / s) cells wide: past *most* cells in
            # all, every size grows by one factor (a curvature without bound at a singular
            # point, or a floor far below the facets, must not ask for billions of them)
            est = float(np.sum((H[t] / s + 1.0) * (L[t] / s + 1.0)))
            if est > most:
                s = s * math.sqrt(est / most)
        ny = np.maximum(1, np.ceil(H[t] / s)).astype(np.int64)
        rows = np.repeat(t, ny)
        j = np.arange(len(rows)) - np.repeat(np.cumsum(ny) - ny, ny)
        dy = H[rows] / np.repeat(ny, ny)
        y = (j + 0.5) * dy
        x0 = f[rows] * y / H[rows]
        W = L[rows] - (L[rows] - f[rows]) * y / H[rows] - x0
        nx = np.maximum(1, np.ceil(W / np.repeat(s, ny))).astype(np.int64)
        self.tri = np.repeat(rows, nx)
        k = np.arange(len(self.tri)) - np.repeat(np.cumsum(nx) - nx, nx)
        self.dx = np.repeat(W / nx, nx)
        self.dy = np.repeat(dy, nx)
        self.x = np.repeat(x0, nx) + (k + 0.5) * self.dx
        self.y = np.repeat(y, nx)

    def __len__(self):
        return len(self.tri)

    def centres(self):
        t = self.tri
        return self.o[t] + self.x[:, None] * self.e1[t] + self.y[:, None] * self.e2[t]

    def size(self):
        """Half the diagonal of each cell: the radius of a ball that covers it."""
        return 0.5 * np.hypot(self.dx, self.dy)

    def take(self, m):
        c = object.__new__(_Cells)
        c.o, c.e1, c.e2, c.L, c.f, c.H = self.o, self.e1, self.e2, self.L, self.f, self.H
        c.tri, c.x, c.y, c.dx, c.dy = self.tri[m], self.x[m], self.y[m], self.dx[m], self.dy[m]
        return c

    def refine(self, m):
        """(the quarters of cells m whose centres lie in their facet, the cells of m none
        of whose quarters does: those stay whole, so the facet stays covered)."""
        t = np.repeat(self.tri[m], 4)
        qx = np.tile([-0.25, 0.25, -0.25, 0.25], len(m))
        qy = np.tile([-0.25, -0.25, 0.25, 0.25], len(m))
        dx = np.repeat(self.dx[m], 4)
        dy = np.repeat(self.dy[m], 4)
        x = np.repeat(self.x[m], 4) + qx * dx
        y = np.repeat(self.y[m], 4) + qy * dy
        H, L, f = self.H[t], self.L[t], self.f[t]
        inside = (y >= 0) & (y <= H) & (x >= f * y / H) & (x <= L - (L - f) * y / H)
        parent = np.repeat(np.arange(len(m)), 4)
        has = np.zeros(len(m), bool)
        has[parent[inside]] = True
        c = object.__new__(_Cells)
        c.o, c.e1, c.e2, c.L, c.f, c.H = self.o, self.e1, self.e2, self.L, self.f, self.H
        c.tri, c.x, c.y = t[inside], x[inside], y[inside]
        c.dx, c.dy = 0.5 * dx[inside], 0.5 * dy[inside]
        return c, m[~has]


# --------------------------------------------------------------------------- curvature

def curvature_spacing(kappa, per_radian, delta=np.inf):
    """The spacing a curvature asks for: at most 1 / per_radian of the radius (an element
    edge turns by at most 1 / per_radian rad), and no larger than an edge whose sagitta
    over an arc of that radius is ``delta``: h = min(R / per_radian, sqrt(8 delta R));
    +inf where the curvature is 0."""
    k = np.asarray(kappa, dtype=np.float64)
    with np.errstate(divide="ignore", invalid="ignore"):
        h = np.minimum(1.0 / (per_radian * k), np.sqrt(8.0 * delta / k))
    return np.where(k > 0, h, np.inf)


def _face_curvature(face, cen, tri_local, V, normals):
    """Largest principal curvature at the facet centroids ``cen`` of one face."""
    surf = face.Surface
    name = type(surf).__name__
    n = len(cen)
    if name == "Plane":
        return np.zeros(n)
    if name in ("Cylinder", "Sphere"):
        return np.full(n, 1.0 / float(surf.Radius))
    if name in ("Cone", "Toroid"):
        c = np.array(tuple(surf.Apex if name == "Cone" else surf.Center))
        ax = np.array(tuple(surf.Axis))
        ax /= np.linalg.norm(ax)
        d = cen - c
        rho = np.sqrt(np.maximum((d * d).sum(1) - (d @ ax) ** 2, 0.0))
        rho = np.maximum(rho, 1e-12)
        if name == "Cone":
            return abs(math.cos(float(surf.SemiAngle))) / rho
        R, r = float(surf.MajorRadius), float(surf.MinorRadius)
        return np.maximum(1.0 / r, np.abs(rho - R) / (r * rho))
    kap = _surface_curvature(face, cen, tri_local, V)
    return _discrete_curvature(tri_local, cen, normals, V) if kap is None else kap


def _surface_curvature(face, cen, tris, V):
    """Largest principal curvature of each facet of a free-form face from its surface: the
    largest of the values at the projections of its centroid and of its three corners (a
    ridge between two centroids is seen at the corners), a corner's value taken at most
    CORNER_CURVATURE times the centroid's (a corner may be a singular point, the tip of a
    profile revolved about an axis it meets, where the curvature has no bound).  None
    where the face has no bulk evaluator, or where a value is not finite (the facets'
    angles decide then).

    The angles between neighbouring facets (``_discrete_curvature``) overestimate the
    curvature of needle-shaped facets many times over: the normal of a needle is set by
    its short side and tilts with the sagitta of its long sides, whatever its width.
    Such facets fan out from the poles of a B-spline sphere or ellipsoid, where they asked
    for 20 times the curvature the surface has."""
    from .geomeval import SurfaceEval
    try:
        ev = SurfaceEval.of_face(face)
    except (TypeError, ValueError, RuntimeError):
        return None
    if not ev.exact or not len(cen):
        return None
    n = len(cen)
    used = np.unique(tris)
    P = np.vstack([cen, V[used]])
    with np.errstate(all="ignore"):
        try:
            k = ev.max_curvature(ev.parameters(P))
        except (FloatingPointError, ValueError, np.linalg.LinAlgError):
            return None
    kc = k[:n]
    if not np.all(np.isfinite(kc)):
        return None
    at_corner = np.zeros(len(V))
    at_corner[used] = np.where(np.isfinite(k[n:]), k[n:], 0.0)
    return np.maximum(kc, np.minimum(at_corner[tris].max(axis=1), CORNER_CURVATURE * kc))


ANALYTIC = ("Plane", "Cylinder", "Sphere", "Cone", "Toroid")


def _pcurve_segments(face, n=24):
    """The face's boundary in (u, v) as segments (m, 2, 2), seams left out, and whether
    its seams run along v (u = const: its rays then go along v, parallel to them)."""
    segs = []
    seam_u = seam_v = False
    for e in face.Edges:
        if e.Degenerated:
            continue
        try:
            got = face.curveOnSurface(e)
            seam = e.isSeam(face)
        except RuntimeError:       # an edge without a p-curve: the face cannot be trimmed
            return None, False
        if got is None:
            return None, False
        c2, a, b = got[:3]
        if seam:
            p, q = c2.value(a), c2.value(b)
            if abs(p.x - q.x) <= abs(p.y - q.y):
                seam_u = True
            else:
                seam_v = True
            continue
        pts = [c2.value(float(t)) for t in np.linspace(a, b, n)]
        P = np.array([(p.x, p.y) for p in pts])
        segs.append(np.stack([P[:-1], P[1:]], axis=1))
    if not segs or (seam_u and seam_v):
        return None, False
    return np.concatenate(segs), seam_u


def _inside_uv(UV, segs, along_v):
    """Even-odd test of (u, v) points against boundary segments, by a ray along +u (along
    +v when ``along_v``)."""
    a, b = (1, 0) if along_v else (0, 1)
    x, y = UV[:, a][:, None], UV[:, b][:, None]
    p, q = segs[:, 0, :], segs[:, 1, :]
    py, qy, px, qx = p[:, b][None], q[:, b][None], p[:, a][None], q[:, a][None]
    straddle = (py > y) != (qy > y)
    with np.errstate(divide="ignore", invalid="ignore"):
        cross = px + (y - py) * (qx - px) / (qy - py)
    return ((straddle & (x < cross)).sum(axis=1) % 2) == 1


def _freeform_samples(face):
    """(points, largest principal curvature, sample spacing) on the parameter grid of a
    free-form face: 3 samples a knot span each way (9 to 61), kept inside its trimming.
    The triangulation of a B-spline face may step over a bump that this grid sees."""
    surf = face.Surface
    u0, u1, v0, v1 = face.ParameterRange
    nu = nv = 13
    try:
        nu = int(np.clip(3 * (surf.NbUKnots - 1) + 1, 9, 61))
        nv = int(np.clip(3 * (surf.NbVKnots - 1) + 1, 9, 61))
    except AttributeError:      # not a B-spline: a fixed grid
        pass
    gu = np.linspace(u0, u1, nu)
    gv = np.linspace(v0, v1, nv)
    UV = np.stack(np.meshgrid(gu, gv, indexing="ij"), axis=-1).reshape(-1, 2)
    periodic = surf.isUPeriodic() or surf.isVPeriodic()
    if not periodic:
        segs, along_v = _pcurve_segments(face)
        if segs is not None:
            UV = UV[_inside_uv(UV, segs, along_v)]
    pts, kap = [], []
    for u, v in UV:
        try:
            k = face.curvatureAt(float(u), float(v))
            p = face.valueAt(float(u), float(v))
        except RuntimeError:   # a singular point of the surface (OCC's error): skip it
            continue
        kap.append(max(abs(k[0]), abs(k[1])))
        pts.append(p)
    if not pts:
        return None
    X = _xyz(pts)
    step = 0.0
    if len(X) > 1:
        from scipy.spatial import cKDTree
        d, _ = cKDTree(X).query(X, k=2)
        step = float(np.median(d[:, 1]))
    return X, np.asarray(kap), step


def _discrete_curvature(tris, cen, normals, V):
    """Per facet: the largest angle to a neighbouring facet over the distance between their
    centroids across the edge they share (its part perpendicular to that edge: the long
    thin facets of a cylinder's strips are as far apart as the strips are wide), over the
    facets of one face (a facet without a neighbour gets 0)."""
    m = len(tris)
    if m < 2:
        return np.zeros(m)
    e = np.concatenate([tris[:, [0, 1]], tris[:, [1, 2]], tris[:, [2, 0]]])
    owner = np.tile(np.arange(m), 3)
    e = np.sort(e, axis=1)
    key = e[:, 0] * (int(e.max()) + 1) + e[:, 1]
    order = np.argsort(key, kind="stable")
    k = key[order]
    same = np.flatnonzero(k[1:] == k[:-1])
    a, b = owner[order[same]], owner[order[same + 1]]
    cosang = np.clip(np.einsum("ij,ij->i", normals[a], normals[b]), -1.0, 1.0)
    ed = e[order[same]]
    t = _unit_rows(V[ed[:, 1]] - V[ed[:, 0]])
    dc = cen[a] - cen[b]
    dc -= np.einsum("ij,ij->i", dc, t)[:, None] * t
    dist = np.linalg.norm(dc, axis=1)
    kap = np.where(dist > 0, np.arccos(cosang) / np.maximum(dist, 1e-300), 0.0)
    out = np.zeros(m)
    np.maximum.at(out, a, kap)
    np.maximum.at(out, b, kap)
    return out


# --------------------------------------------------------------------------- edges

class _Polylines:
    """The shape's edges as polylines (``Edge.discretize``), all in a few arrays.

    P (n, 3) the points of every edge, edge by edge, ``start[e]:start[e + 1]`` those of
    edge e and ``arc`` their arc length along it; ``length`` (E,) (0 for degenerated and
    unreadable edges), ``verts`` (E, 2) vertex indices, ``faces`` (E, 2) indices of the
    first two faces an edge bounds (-1: none)."""

    def __init__(self, shape, deflection):
        self.edges = list(shape.Edges)
        E = len(self.edges)
        vmap = {v.hashCode(): i for i, v in enumerate(shape.Vertexes)}
        self.index = {e.hashCode(): i for i, e in enumerate(self.edges)}
        self.verts = np.full((E, 2), -1, np.int64)
        self.length = np.zeros(E)
        pts = []
        count = np.zeros(E, np.int64)
        for i, e in enumerate(self.edges):
            vs = [vmap.get(v.hashCode(), -1) for v in e.Vertexes][:2]
            self.verts[i, :len(vs)] = vs
            if len(vs) == 1:
                self.verts[i, 1] = vs[0]
            if e.Degenerated or not e.Length > 0:
                continue
            try:
                X = _xyz(e.discretize(Deflection=deflection))
            except RuntimeError:       # an edge OCC cannot discretise: its two ends
                X = _xyz([e.valueAt(e.FirstParameter), e.valueAt(e.LastParameter)])
            if len(X) < 2:
                continue
            pts.append(X)
            count[i] = len(X)
            self.length[i] = float(e.Length)
        self.start = np.concatenate([[0], np.cumsum(count)])
        self.P = np.vstack(pts) if pts else np.zeros((0, 3))
        lab = np.repeat(np.arange(E), count)
        seg = np.linalg.norm(np.diff(self.P, axis=0), axis=1) if len(self.P) else np.zeros(0)
        seg = np.concatenate([[0.0], seg])
        seg[self.start[:-1][count > 0]] = 0.0          # each edge starts at arc 0
        cum = np.cumsum(seg)
        has = count > 0
        self.arc = cum - np.repeat(cum[self.start[:-1][has]], count[has])
        self.poly_length = np.zeros(E)
        self.poly_length[has] = self.arc[self.start[1:][has] - 1]
        self.faces = np.full((E, 2), -1, np.int64)
        self.face_edges = []
        for fi, f in enumerate(shape.Faces):
            mine = []
            self.face_edges.append(mine)
            for e in f.Edges:
                i = self.index.get(e.hashCode())
                if i is None:
                    continue
                mine.append(i)
                if self.faces[i, 0] < 0:
                    self.faces[i, 0] = fi
                elif self.faces[i, 0] != fi and self.faces[i, 1] < 0:
                    self.faces[i, 1] = fi

    def sample(self, eids, steps):
        """Points along edges ``eids`` every ``steps`` (per edge) at most, both ends
        included: (points (m, 3), edge of each, arc length of each)."""
        eids = np.asarray(eids, np.int64)
        L = self.poly_length[eids]
        n = np.clip(np.ceil(L / np.maximum(steps, 1e-300)), 1, 20000).astype(np.int64)
        lab = np.repeat(eids, n + 1)
        k = np.arange(len(lab)) - np.repeat(np.cumsum(n + 1) - (n + 1), n + 1)
        q = k * np.repeat(L / n, n + 1)
        # one interpolation over all edges: arc lengths offset edge by edge
        off = np.concatenate([[0.0], np.cumsum(self.poly_length + 1.0)])
        u = self.arc + np.repeat(off[:-1], np.diff(self.start))
        x = q + off[lab]
        X = np.column_stack([np.interp(x, u, self.P[:, c]) for c in range(3)])
        return X, lab, q


def _edge_curvature(edge, samples):
    """None (straight), a number (a circle's curvature) or (points, curvature) sampled at
    8 + 2 * knots parameters (``curvatureAt``)."""
    name = type(edge.Curve).__name__
    if name in ("Line", "LineSegment"):
        return None
    if name == "Circle":
        return 1.0 / float(edge.Curve.Radius)
    t0, t1 = float(edge.FirstParameter), float(edge.LastParameter)
    nk = int(getattr(edge.Curve, "NbKnots", 2) or 2)
    n = int(min(200, max(samples, 8 + 2 * nk)))
    pts, kap = [], []
    for t in np.linspace(t0, t1, n):
        try:
            kap.append(abs(float(edge.curvatureAt(float(t)))))
            pts.append(edge.valueAt(float(t)))
        except RuntimeError:   # a parameter where the curvature is undefined: skip it
            continue
    if not pts:
        return None
    return _xyz(pts), np.asarray(kap)


class _Acc:
    """Source arrays gathered stage by stage, made into one ``Sources`` at the end."""

    def __init__(self):
        self.parts = []

    def add(self, points, h, radius, reason):
        P = np.asarray(points, dtype=np.float64).reshape(-1, 3)
        if len(P):
            n = len(P)
            self.parts.append((P, np.broadcast_to(np.asarray(h, np.float64), (n,)),
                               np.broadcast_to(np.asarray(radius, np.float64), (n,)),
                               np.full(n, reason, np.int8)))

    def sources(self):
        if not self.parts:
            return sf.Sources()
        return sf.Sources(*(np.concatenate([p[k] for p in self.parts]) for k in range(4)))


# --------------------------------------------------------------------------- the sources

def feature_sources(shape, layers=LAYERS, per_radian=PER_RADIAN, gap_layers=GAP_LAYERS,
                    min_spacing=None, curvature=True, thickness=True, gaps=True,
                    short_edges=True, small_faces=True, deviation=DEVIATION, stats=None):
    """The local feature sizes of *shape* (a solid, compound of solids, shell or faces) as
    ``core.sizefield.Sources`` (module docstring).  Wall thickness and gaps need a closed
    solid and are measured only when the shape has solids.  ``stats`` (a dict) receives the
    time of each stage and the source counts."""
    import Part
    if not isinstance(shape, Part.Shape) or shape.isNull():
        raise InputError("feature_sources needs a Part.Shape, got %r" % (shape,))
    if not (layers > 0 and per_radian > 0 and gap_layers > 0):
        raise InputError("layers, per_radian and gap_layers must be positive, got %r, %r, %r"
                         % (layers, per_radian, gap_layers))
    t0 = time.perf_counter()
    st = {} if stats is None else stats
    diag = float(shape.BoundBox.DiagonalLength)
    if not diag > 0:
        return sf.Sources()
    floor = float(min_spacing) if min_spacing else MIN_RELATIVE * diag
    solid = bool(shape.Solids)
    # the chordal deviation curved faces and edges may have: a fraction of the solid's
    # volume per boundary area (none for faces without a volume)
    delta = np.inf
    if solid and deviation:
        vol, area = abs(float(shape.Volume)), float(shape.Area)
        if vol > 0 and area > 0:
            delta = float(deviation) * vol / area
    st["deviation"] = delta
    curv = lambda k: curvature_spacing(k, per_radian, delta)  # noqa: E731
    acc = _Acc()

    pl = _Polylines(shape, DEFLECTION * diag)
    t1 = time.perf_counter()
    st["t_edges"] = t1 - t0
    real = np.flatnonzero(pl.length > 0)
    if short_edges and len(real):
        X, lab, _ = pl.sample(real, 0.5 * pl.poly_length[real])
        L = pl.length[lab]
        acc.add(X, L, 0.25 * L, sf.SHORT_EDGE)
    if curvature:
        _edge_curvature_sources(pl, real, curv, floor, acc)
    t2 = time.perf_counter()
    st["t_edge_sources"] = t2 - t1
    if small_faces:
        _narrow_faces(shape, pl, floor, acc)
    t3 = time.perf_counter()
    st["t_faces"] = t3 - t2

    # ---- free-form faces: curvature on their parameter grid
    if curvature:
        for face in shape.Faces:
            if type(face.Surface).__name__ in ANALYTIC:
                continue
            got = _freeform_samples(face)
            if got is None:
                continue
            X, kap, step = got
            h = curv(kap)
            ok = np.isfinite(h)
            acc.add(X[ok], h[ok], 0.5 * step, sf.FACE_CURVATURE)
    t3b = time.perf_counter()
    st["t_freeform"] = t3b - t3
    t3 = t3b

    V, T, fid = _triangulate(shape, DEFLECTION * diag, ANGULAR)
    t4 = time.perf_counter()
    st["t_triangulation"] = t4 - t3
    st["facets"] = len(T)
    if len(T):
        _facet_sources(shape, V, T, fid, layers, curv, gap_layers, floor, curvature,
                       solid and thickness, solid and gaps, diag, st, acc)
    st["t_facets"] = time.perf_counter() - t4
    src = acc.sources()
    src = src.select(src.h < diag).floored(floor)
    st["sources_measured"] = len(src)
    src = src.merged()
    st["sources"] = len(src)
    st["reasons"] = src.summary()
    st["t_total"] = time.perf_counter() - t0
    return src


def _edge_curvature_sources(pl, real, curv, floor, acc):
    circles, steps, hs = [], [], []
    for i in real:
        ck = _edge_curvature(pl.edges[i], 16)
        if ck is None:
            continue
        if not isinstance(ck, tuple):               # a circle: constant curvature
            h = float(curv(ck))
            circles.append(i)
            steps.append(max(h, floor))
            hs.append(h)
            continue
        pts, kap = ck
        ok = kap > 0
        if not ok.any():
            continue
        h = curv(kap[ok])
        step = max(float(h.min()), floor)
        X, _, _ = pl.sample([i], step)
        # the curvature at the resampled points: that of the nearest sample
        j = np.argmin(((X[:, None, :] - pts[ok][None]) ** 2).sum(-1), axis=1)
        acc.add(X, h[j], 0.5 * step, sf.EDGE_CURVATURE)
    if circles:
        X, lab, _ = pl.sample(circles, np.array(steps))
        pos = np.searchsorted(np.asarray(circles), lab)
        acc.add(X, np.asarray(hs)[pos], 0.5 * np.minimum(np.asarray(steps)[pos],
                                                         pl.length[lab]), sf.EDGE_CURVATURE)


def _narrow_faces(shape, pl, floor, acc):
    """Sources of the faces' widths (module docstring), added to ``acc``: for samples of
    the edges of each face, the nearest sample of an edge of that face that shares no
    vertex with theirs, refined to the exact distance to that edge's two segments there."""
    from scipy.spatial import cKDTree
    real = np.flatnonzero(pl.length > 0)
    if len(real) < 2:
        return
    steps = np.maximum(pl.poly_length[real] / 8.0, floor)
    X, lab, q = pl.sample(real, steps)
    n = len(X)
    E = len(pl.edges)
    first = np.full(E + 1, 0, np.int64)
    cnt = np.bincount(lab, minlength=E)
    first[1:] = np.cumsum(cnt)
    idx = np.arange(n)
    prev = np.maximum(idx - 1, first[lab])
    nxt = np.minimum(idx + 1, first[lab + 1] - 1)
    w = np.full(n, np.inf)
    near = np.full(n, -1, np.int64)
    faces = None
    for fi, mine in enumerate(pl.face_edges):
        eids = np.unique(np.asarray([i for i in mine if cnt[i] > 0], np.int64))
        if len(eids) < 2:
            continue
        V = pl.verts[eids]
        share = ((V[:, None, 0, None] == V[None, :, :]) | (V[:, None, 1, None] == V[None, :, :]))
        share = (share & (V[None, :, :] >= 0)).any(-1) | np.eye(len(eids), dtype=bool)
        if share.all():
            if len(eids) > 3:
                continue
            # every edge touches every other (a disc, a triangle): the mean width
            if faces is None:
                faces = shape.Faces
            wf = 4.0 * float(faces[fi].Area) / float(pl.length[eids].sum())
            step = max(wf, floor)
            Y, _, _ = pl.sample(eids, np.full(len(eids), step))
            acc.add(Y, wf, 0.5 * step, sf.NARROW_FACE)
            continue
        sel = np.concatenate([np.arange(first[e], first[e + 1]) for e in eids])
        loc = np.repeat(np.arange(len(eids)), cnt[eids])
        P = X[sel]
        if len(P) <= 1500:
            D = np.sqrt(((P[:, None, :] - P[None, :, :]) ** 2).sum(-1))
            D[share[loc[:, None], loc[None, :]]] = np.inf
            j = D.argmin(axis=1)
            d = D[np.arange(len(P)), j]
        else:
            k = min(len(P), 48)
            dd, jj = cKDTree(P).query(P, k=k)
            ok = ~share[loc[:, None], loc[jj]]
            pick = ok.argmax(axis=1)
            r = np.arange(len(P))
            d = np.where(ok[r, pick], dd[r, pick], np.inf)
            j = jj[r, pick]
        better = d < w[sel]
        w[sel[better]] = d[better]
        near[sel[better]] = sel[j[better]]
    m = np.flatnonzero(near >= 0)
    g = near[m]
    for other in (prev[g], nxt[g]):
        w[m] = np.minimum(w[m], _segment_distance(X[m], X[g], X[other]))
    # per edge: sources at its samples, or along it at its smallest width where that is
    # finer than the samples
    spacing = pl.poly_length / np.maximum(cnt - 1, 1)
    wmin = np.full(E, np.inf)
    np.minimum.at(wmin, lab, w)
    fin = np.isfinite(w)
    coarse = fin & (wmin[lab] >= spacing[lab])
    acc.add(X[coarse], w[coarse], 0.5 * spacing[lab[coarse]], sf.NARROW_FACE)
    for e in np.flatnonzero(np.isfinite(wmin) & (wmin < spacing)):
        sel = slice(first[e], first[e + 1])
        step = max(float(wmin[e]), floor)
        Y, _, qy = pl.sample([e], step)
        big = 10.0 * pl.length[e] + 1.0
        wy = np.interp(qy, q[sel], np.minimum(w[sel], big))
        ok = wy < big
        acc.add(Y[ok], wy[ok], 0.5 * step, sf.NARROW_FACE)


def _segment_distance(X, A, B):
    """Distance from each point X_i to the segment A_i B_i."""
    U = B - A
    L2 = np.einsum("ij,ij->i", U, U)
    t = np.where(L2 > 0, np.einsum("ij,ij->i", X - A, U) / np.maximum(L2, 1e-300), 0.0)
    t = np.clip(t, 0.0, 1.0)
    D = X - A - t[:, None] * U
    return np.sqrt(np.einsum("ij,ij->i", D, D))


def _adjacent_faces(faces):
    """Codes a * n + b (a <= b) of the pairs of faces that are one face or touch (share an
    edge or a vertex)."""
    n = len(faces)
    owners = {}
    for fi, face in enumerate(faces):
        for v in face.Vertexes:
            owners.setdefault(v.hashCode(), set()).add(fi)
    codes = {fi * n + fi for fi in range(n)}
    for fs in owners.values():
        fs = sorted(fs)
        codes.update(a * n + b for i, a in enumerate(fs) for b in fs[i:])
    return n, np.array(sorted(codes), np.int64)


def _artefact(t, hit, f_from, fid, near_pair, near_t):
    """Ray hits closer than the sampling triangulation can tell (a few deflections) on the
    ray's own face or a face that touches it: where two faces meet at a tangent
    or shallow concave edge their facets cross within the deflection, and a ray from near
    the edge finds a "wall" of any thickness down to zero.  A wall or gap between faces that
    do not touch is measured at any distance."""
    n, codes = near_pair
    out = np.zeros(len(t), bool)
    m = np.isfinite(t) & (t < near_t) & (hit >= 0)
    if not m.any():
        return out
    a, b = f_from[m].astype(np.int64), fid[hit[m]].astype(np.int64)
    lo, hi = np.minimum(a, b), np.maximum(a, b)
    out[m] = (lo >= 0) & np.isin(lo * n + hi, codes)
    return out


def _facet_sources(shape, V, T, fid, layers, curv, gap_layers, floor, curvature,
                   thickness, gaps, diag, st, acc):
    from ..core.rays import RayTarget
    faces = shape.Faces
    A0, B0, C0 = V[T[:, 0]], V[T[:, 1]], V[T[:, 2]]
    N0 = _unit_rows(np.cross(B0 - A0, C0 - A0))
    cen0 = (A0 + B0 + C0) / 3.0
    # the wanted spacing of each facet from the curvature of its face
    hc = np.full(len(T), np.inf)
    if curvature:
        for fi in np.unique(fid[fid >= 0]):
            sel = np.flatnonzero(fid == fi)
            local = T[sel]
            kap = _face_curvature(faces[int(fi)], cen0[sel], local, V, N0[sel])
            hc[sel] = curv(kap)
    target = RayTarget(V, T) if (thickness or gaps) else None
    tmin = 1e-9 * diag
    near_pair = _adjacent_faces(faces)
    near_t = ARTEFACT_DEFLECTIONS * DEFLECTION * diag
    # the samples: cells of the facets, no larger than the facet's curvature asks for
    # (nor diag / 16), quartered while larger than what the rays find
    cells = _Cells(A0, B0, C0, np.maximum(np.minimum(hc, diag / 16.0), floor), most=MAX_SAMPLES)
    rays = 0
    total = len(cells)
    for level in range(MAX_LEVELS + 1):
        tri = cells.tri
        cen = cells.centres()
        size = cells.size()
        N = N0[tri]
        want = hc[tri].copy()
        tw = tg = None
        if thickness:
            tw, hit = target.first_hit(cen, -N, skip=tri, tmin=tmin)
            rays += len(cen)
            ok = np.isfinite(tw)
            ok[ok] = np.abs(np.einsum("ij,ij->i", N0[hit[ok]], N[ok])) >= FACING
            ok &= ~_artefact(tw, hit, fid[tri], fid, near_pair, near_t)
            tw[~ok] = np.inf
            want = np.minimum(want, tw / (layers + 0.5))
        if gaps:
            tg, hit = target.first_hit(cen, N, skip=tri, tmin=tmin)
            rays += len(cen)
            ok = np.isfinite(tg)
            ok[ok] = np.abs(np.einsum("ij,ij->i", N0[hit[ok]], N[ok])) >= FACING
            ok &= ~_artefact(tg, hit, fid[tri], fid, near_pair, near_t)
            tg[~ok] = np.inf
            want = np.minimum(want, tg / gap_layers)
        want = np.maximum(want, floor)
        # a cell is fine enough when its curvature ball is no larger than the spacing it
        # asks for and no larger than the wall or gap it measured (the thickness ball,
        # of radius sqrt((t/2)^2 + size^2), then reaches at most 1.12 t from the wall)
        enough = hc[tri].copy()
        if thickness:
            enough = np.minimum(enough, tw)
        if gaps:
            enough = np.minimum(enough, tg)
        split = (size > np.maximum(enough, floor)) & (size > 0.5 * floor)
        if level == MAX_LEVELS or total + 3 * int(split.sum()) > MAX_SAMPLES:
            split[:] = False
        if split.any():
            finer, whole = cells.refine(np.flatnonzero(split))
            split[whole] = False            # cells that cannot be quartered stay as they are
        d = np.flatnonzero(~split)
        if len(d):
            if curvature:
                m = d[np.isfinite(hc[tri[d]])]
                acc.add(cen[m], hc[tri[m]], size[m], sf.FACE_CURVATURE)
            if thickness:
                m = d[np.isfinite(tw[d])]
                half = 0.5 * tw[m]
                acc.add(cen[m] - N[m] * half[:, None], tw[m] / (layers + 0.5),
                        np.sqrt(half * half + size[m] ** 2), sf.THICKNESS)
            if gaps:
                m = d[np.isfinite(tg[d])]
                half = 0.5 * tg[m]
                acc.add(cen[m] + N[m] * half[:, None], tg[m] / gap_layers,
                        np.sqrt(half * half + size[m] ** 2), sf.GAP)
        if not split.any():
            break
        total += len(finer) - int(split.sum())
        cells = finer
    st["rays"] = rays
    st["samples"] = total
