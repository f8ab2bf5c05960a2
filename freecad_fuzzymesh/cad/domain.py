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
from ..core.density import min_spacing_over

from ..core.topology import VERTEX, EDGE, FACE, VOLUME  # noqa: F401  (the classification)

CONTINUITY_ONLY = {"BOPAlgo GeomAbs_C0", "BOPAlgo_GeomAbs_C0"}   # validity_report: no fault
ACCEPT_RATIO = 0.85   # a candidate is kept when no node is closer than ACCEPT_RATIO * h
LATTICE = 0.35        # face lattice step as a fraction of the local spacing
TURN_PER_SEGMENT = 0.5 * math.pi   # largest turn of an edge's tangent along one segment


def _vec_array(vectors):
    return np.array([[v.x, v.y, v.z] for v in vectors], dtype=np.float64).reshape(-1, 3)


def surface_points(face, UV):
    """3-D points of face parameters (K, 2), evaluated in bulk (cad.geomeval)."""
    from .geomeval import SurfaceEval
    UV = np.asarray(UV, dtype=np.float64).reshape(-1, 2)
    if not len(UV):
        return np.zeros((0, 3))
    return SurfaceEval.of_face(face).points(UV)


def local_min_spacing(field, bound_box):
    """A lower bound of the field's spacing over a FreeCAD BoundBox (the field's global
    one for fields that cannot bound a region)."""
    lo = (bound_box.XMin, bound_box.YMin, bound_box.ZMin)
    hi = (bound_box.XMax, bound_box.YMax, bound_box.ZMax)
    return float(min_spacing_over(field, lo, hi)[0])


MAX_FACE_CANDIDATES = 4_000_000
TILE_CANDIDATES = 4_000    # a face lattice larger than this is made of tiles, each with its step
SPLIT_CANDIDATES = 256     # a tile with more candidates is cut where its bound is loose
TILE_LOOSE = 0.5          # loose: the tile's lower bound under this x the largest spacing on it
TILE_DEPTH = 10            # cuts of a tile at the most
TILE_SIDE = 200           # lattice steps (at the face's smallest spacing) along a first tile
SPACING_STRIDE = 3         # candidates: the field on every 3rd lattice point, interpolated between
FACE_JITTER = 1e-3         # candidates moved by up to this x the lattice step (_lattice_noise)
TILE_PAD = 0.5             # a tile's region: its sample points' box grown by this x its diagonal


def _face_lattice(points, bnd, box, su, sv, hmin, field):
    """Candidate face parameters: (UV, lattice) with UV (K, 2) the points inside the face
    of lattices of step LATTICE * h in the surface metric and *lattice* where they lie
    (``_inside_lattice``), or None when that would be more than MAX_FACE_CANDIDATES
    (``points`` maps (K, 2) parameters to (K, 3) points of the surface).

    A lattice at the face's smallest spacing everywhere costs area / h_min^2 candidates
    (a big face with one fine spot, a small hole or a narrow strip next to it, would be
    fine all over): past TILE_CANDIDATES the (u, v) range is cut into tiles about square in
    the surface metric, and each tile takes the step of the field's smallest spacing over
    its region in space (a lower bound from ``field.min_spacing(lo, hi)``), never finer
    than ``hmin``.  A tile whose lattice would still be large is cut (in four, or in two
    across its long side) while its lower bound is well under the largest spacing sampled
    on it (the fine spot is in part of it): the candidates follow the field, a few per
    node, however fine the face's finest spot."""
    u0, u1, v0, v1 = box
    step = LATTICE * hmin
    nu = max(2, int(math.ceil((u1 - u0) * su / step)))
    nv = max(2, int(math.ceil((v1 - v0) * sv / step)))
    if nu * nv <= TILE_CANDIDATES:
        return _inside_lattice(bnd, np.array([[u0, u1, v0, v1, nu, nv]], np.float64))
    # first tiles about square in the surface metric, each side TILE_SIDE steps at hmin
    tu = min(nu, max(1, int(math.ceil(nu / float(TILE_SIDE)))))
    tv = min(nv, max(1, int(math.ceil(nv / float(TILE_SIDE)))))
    eu = np.linspace(u0, u1, tu + 1)
    ev = np.linspace(v0, v1, tv + 1)
    # tiles as rows (u_a, u_b, v_a, v_b)
    T = np.array([(eu[i], eu[i + 1], ev[j], ev[j + 1]) for i in range(tu) for j in range(tv)])
    f3 = np.linspace(0.0, 1.0, 3)
    out = []
    total = 0
    for depth in range(TILE_DEPTH + 1):
        if not len(T):
            break
        # each tile's region in space: 3 x 3 surface points, grown by TILE_PAD x its metric
        # diagonal (a bulge of the surface between them; the field is Lipschitz, so a
        # region missed by d costs at most slope x d of the bound)
        du, dv = T[:, 1] - T[:, 0], T[:, 3] - T[:, 2]
        gu = T[:, 0, None] + du[:, None] * f3
        gv = T[:, 2, None] + dv[:, None] * f3
        uv = np.stack(np.broadcast_arrays(gu[:, :, None], gv[:, None, :]), axis=-1)
        X = points(uv.reshape(-1, 2)).reshape(len(T), 9, 3)
        mu_len, mv_len = du * su, dv * sv
        pad = TILE_PAD * np.hypot(mu_len, mv_len)
        ht = np.maximum(hmin, min_spacing_over(field, X.min(axis=1) - pad[:, None],
                                               X.max(axis=1) + pad[:, None], hmin))
        st = LATTICE * ht
        mu = np.maximum(1, np.ceil(mu_len / st)).astype(np.int64)
        mv = np.maximum(1, np.ceil(mv_len / st)).astype(np.int64)
        # the largest spacing sampled on a tile, for the tiles large enough to be cut
        split = mu * mv > SPLIT_CANDIDATES
        big = np.flatnonzero(split)
        hs = field.spacing(X[big].reshape(-1, 3)).reshape(len(big), 9).max(axis=1)
        split[big] = ht[big] < TILE_LOOSE * hs
        if depth == TILE_DEPTH:
            split[:] = False
        done = ~split
        total += int((mu[done] * mv[done]).sum())
        if total > MAX_FACE_CANDIDATES:
            return None
        out.append(np.column_stack([T[done], mu[done], mv[done]]))
        # a split tile is cut across its long side only while it is more than twice as
        # long as wide (in the metric), else in four: the tiles stay about square
        S = T[split]
        ls, ws = mu_len[split], mv_len[split]
        cu = ls > 0.5 * ws          # cut across u
        cv = ws > 0.5 * ls          # cut across v
        um = np.where(cu, 0.5 * (S[:, 0] + S[:, 1]), S[:, 1])
        vm = np.where(cv, 0.5 * (S[:, 2] + S[:, 3]), S[:, 3])
        parts = [np.column_stack([S[:, 0], um, S[:, 2], vm]),
                 np.column_stack([um, S[:, 1], S[:, 2], vm])[cu],
                 np.column_stack([S[:, 0], um, vm, S[:, 3]])[cv],
                 np.column_stack([um, S[:, 1], vm, S[:, 3]])[cu & cv]]
        T = np.vstack(parts)
    return _inside_lattice(bnd, np.vstack(out))


def _inside_lattice(bnd, tiles):
    """The lattice points of *tiles* inside the face (every tile tested in one pass), and
    where they are: (UV, (tiles, tile, i, j))."""
    UV, (t, i, j) = bnd.inside_tiles(tiles)
    return UV, (tiles, t, i, j)


def _tile_steps(tiles):
    """The (u, v) steps of the lattices of *tiles* (rows u_a, u_b, v_a, v_b, mu, mv)."""
    return (tiles[:, 1] - tiles[:, 0]) / tiles[:, 4], (tiles[:, 3] - tiles[:, 2]) / tiles[:, 5]


def _lattice_noise(UV, steps):
    """(K, 2) numbers in [-1, 1], a hash of each point's lattice cell in (u, v): the same
    for the same place of the same parametrisation (two faces of a plate alike)."""
    cell = np.floor(UV / steps).astype(np.int64).view(np.uint64)
    with np.errstate(over="ignore"):
        h = cell[:, 0] * np.uint64(0x9E3779B97F4A7C15) ^ cell[:, 1] * np.uint64(0xC2B2AE3D27D4EB4F)
        h ^= h >> np.uint64(29)
        h *= np.uint64(0xBF58476D1CE4E5B9)
        h ^= h >> np.uint64(32)
    lo = (h & np.uint64(0xFFFF)).astype(np.float64)
    hi = ((h >> np.uint64(16)) & np.uint64(0xFFFF)).astype(np.float64)
    return np.column_stack([lo, hi]) / 32767.5 - 1.0


def _lattice_spacing(points, field, lattice, stride):
    """The field at lattice points (``_face_lattice``'s second value), sampled on every
    *stride*-th point of each tile's lattice along u and v (and its last) and interpolated
    bilinearly in between: the field is Lipschitz and smooth at that scale, and the samples
    cost a 1 / stride^2 part of the points'."""
    tiles, t, i, j = lattice
    mu = tiles[:, 4].astype(np.int64)
    mv = tiles[:, 5].astype(np.int64)
    # coarse nodes per tile along u: 0, stride, 2 stride, ..., and mu - 1
    cu = (mu - 2) // stride + 2
    cu[mu == 1] = 1
    cv = (mv - 2) // stride + 2
    cv[mv == 1] = 1
    ncoarse = cu * cv
    off = np.cumsum(ncoarse) - ncoarse
    ct = np.repeat(np.arange(len(tiles)), ncoarse)
    loc = np.arange(int(ncoarse.sum())) - off[ct]
    a, b = loc // cv[ct], loc % cv[ct]
    ia = np.minimum(a * stride, mu[ct] - 1)
    jb = np.minimum(b * stride, mv[ct] - 1)
    du, dv = _tile_steps(tiles)
    cuv = np.column_stack([tiles[ct, 0] + (ia + 0.5) * du[ct], tiles[ct, 2] + (jb + 0.5) * dv[ct]])
    hc = field.spacing(points(cuv))
    # each point's coarse cell and its place in it, bilinear there (in C: a pass over the
    # points, which are many)
    return core_nodes.tile_interp(t, i, j, mu, mv, cu, cv, off, stride, hc)


class NodeSet:
    """Nodes placed on the boundary (and later the volume) of a domain.

    points (N,3); on (N,) int8 VERTEX/EDGE/FACE/VOLUME (``kind`` is its former name);
    entity (N,) int32 the index of
    the vertex / edge / face in the shape's Vertexes / Edges / Faces; uv (N,2) face
    parameters of face nodes (NaN elsewhere); h (N,) spacing at each node;
    edge_nodes: edge index -> (node ids ordered along the edge, curve parameters).

    The arrays grow by doubling, so adding a face's nodes costs what they are, not what
    the set holds; the properties are views of the first N rows (read them, do not keep
    them across an ``add``).
    """

    _FIELDS = (("points", (3,), np.float64, 0.0), ("on", (), np.int8, 0),
               ("entity", (), np.int32, 0), ("uv", (2,), np.float64, np.nan),
               ("h", (), np.float64, 0.0))

    def __init__(self):
        self.edge_nodes = {}
        self.n = 0
        self._cap = 0
        self._arrays = {name: np.zeros((0,) + shape, dtype) for name, shape, dtype, _ in
                        self._FIELDS}

    def _reserve(self, n):
        if n <= self._cap:
            return
        cap = max(n, 2 * self._cap, 1024)
        for name, shape, dtype, fill in self._FIELDS:
            new = np.full((cap,) + shape, fill, dtype)
            new[:self.n] = self._arrays[name][:self.n]
            self._arrays[name] = new
        self._cap = cap

    def add(self, pts, on, entity, h, uv=None):
        pts = np.asarray(pts, dtype=np.float64).reshape(-1, 3)
        k = len(pts)
        ids = np.arange(self.n, self.n + k, dtype=np.int32)
        self._reserve(self.n + k)
        sl = slice(self.n, self.n + k)
        A = self._arrays
        A["points"][sl] = pts
        A["on"][sl] = on
        A["entity"][sl] = entity
        A["uv"][sl] = np.nan if uv is None else np.asarray(uv, float).reshape(-1, 2)
        A["h"][sl] = h
        self.n += k
        return ids

    @property
    def points(self):
        return self._arrays["points"][:self.n]

    @property
    def on(self):
        return self._arrays["on"][:self.n]

    kind = on            # the former name

    @property
    def entity(self):
        return self._arrays["entity"][:self.n]

    @property
    def uv(self):
        return self._arrays["uv"][:self.n]

    @property
    def h(self):
        return self._arrays["h"][:self.n]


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
        # the wires of each face as lists of edge indices, an edge listed once per occurrence
        # (a seam twice); OrderedEdges walks a wire's occurrences, Edges lists each edge once
        self.face_wires = [[[self._emap[e.hashCode()] for e in w.OrderedEdges
                             if e.hashCode() in self._emap] for w in f.Wires if w.isClosed()]
                           for f in self.faces]
        self._surfaces, self._curves = {}, {}
        self.edge_faces = [[] for _ in self.edges]
        for fi, eis in enumerate(self.face_edges):
            for ei in set(eis):
                self.edge_faces[ei].append(fi)

    # ---------------------------------------------------------------- bulk evaluators
    def surface(self, fi):
        """The bulk evaluator (cad.geomeval.SurfaceEval) of face fi, built once."""
        ev = self._surfaces.get(fi)
        if ev is None:
            from .geomeval import SurfaceEval
            ev = self._surfaces[fi] = SurfaceEval.of_face(self.faces[fi])
        return ev

    def curve(self, ei):
        """The bulk evaluator (cad.geomeval.CurveEval) of edge ei, built once."""
        ev = self._curves.get(ei)
        if ev is None:
            from .geomeval import CurveEval
            ev = self._curves[ei] = CurveEval.of_edge(self.edges[ei])
        return ev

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
        vids = ns.add(self.vertex_points, VERTEX, np.arange(len(self.vertices)), vh)
        face_set = range(len(self.faces)) if faces is None else faces
        used_edges = sorted({e for f in face_set for e in self.face_edges[f]}) if faces is not None \
            else range(len(self.edges))
        plans = {ei: self._edge_plan(ei, field) for ei in used_edges}
        self._wire_minimum(plans, face_set)
        for ei in used_edges:
            self._place_edge_nodes(ns, ei, plans[ei], field, vids)
        for fi in face_set:
            self._sample_face(ns, fi, field)
        return ns

    def _edge_plan(self, ei, field):
        """How edge ei is divided: None for a degenerated (or null) edge, else a dict with its
        arc-length polyline, the integral of ds/h along it, and the segment count."""
        edge = self.edges[ei]
        if edge.Degenerated or edge.Length < 1e-12 * max(self.size, 1.0):
            return None
        ce = self.curve(ei)
        length = ce.length
        hmin = local_min_spacing(field, edge.BoundBox)
        n_poly = int(min(max(64, 8 * length / hmin), 200000))
        t0, t1 = ce.range
        tp = np.linspace(t0, t1, n_poly + 1)
        poly = ce.points(tp)
        seg = np.linalg.norm(np.diff(poly, axis=0), axis=1)
        # the polyline's chord lengths, scaled to the exact length (the node parameters
        # below come from exact arc lengths)
        s = np.concatenate([[0.0], np.cumsum(seg)]) * (length / max(float(seg.sum()), 1e-300))
        hp = field.spacing(poly)
        dens = 0.5 * (1.0 / hp[1:] + 1.0 / hp[:-1]) * seg
        w = np.concatenate([[0.0], np.cumsum(dens)])
        closed = edge.isClosed() if hasattr(edge, "isClosed") else edge.Closed
        # a curve turns by at most TURN_PER_SEGMENT per segment (a full circle gets four,
        # a half circle two): the chords of a coarser curve cross those of its neighbours
        # in the faces it bounds.  (Curvature proper is the feature-size pattern's: it
        # grades the spacing of the faces round the curve too, which a count of edge
        # segments alone cannot.)
        d = np.diff(poly, axis=0)
        d = d[seg > 0] / seg[seg > 0, None]
        turn = float(np.arccos(np.clip(np.einsum("ij,ij->i", d[1:], d[:-1]), -1.0, 1.0)).sum())
        nseg = max(3 if closed else 1, int(round(w[-1])),
                   int(math.ceil(turn / TURN_PER_SEGMENT - 1e-9)))
        return {"s": s, "w": w, "length": length, "nseg": nseg, "t": tp}

    def _wire_minimum(self, plans, face_set):
        """Every closed wire of a face gets at least three segments, so that the face has
        a triangle to make (two short edges, or one edge and a short one, would give a wire
        of two nodes): the longest edges of such a wire get more."""
        for fi in face_set:
            for wire in self.face_wires[fi]:
                live = [ei for ei in set(wire) if plans.get(ei) is not None]
                if not live:
                    continue
                # a seam counts twice in its wire, once per side
                while sum(plans[ei]["nseg"] * wire.count(ei) for ei in live) < 3:
                    longest = max(live, key=lambda e: plans[e]["length"] / plans[e]["nseg"])
                    plans[longest]["nseg"] += 1

    def _place_edge_nodes(self, ns, ei, plan, field, vids):
        edge = self.edges[ei]
        if plan is None:
            ns.edge_nodes[ei] = (np.array([vids[i] for i in self.edge_vertices[ei][:1]], np.int32),
                                 np.array([edge.FirstParameter]))
            return
        s, w, nseg = plan["s"], plan["w"], plan["nseg"]
        ce = self.curve(ei)
        targets = np.linspace(0.0, w[-1], nseg + 1)[1:-1]
        s_nodes = np.interp(targets, w, s)
        params = ce.parameters_at_lengths(s_nodes) if len(s_nodes) else np.zeros(0)
        pts = ce.points(params) if len(params) else np.zeros((0, 3))
        ids = ns.add(pts, EDGE, ei, field.spacing(pts) if len(pts) else np.zeros(0))
        # Edge.Vertexes are not always in parameter order: match the ends by position
        ends = self.edge_vertices[ei]
        first, last = vids[ends[0]], vids[ends[-1]]
        p0 = ce.points([edge.FirstParameter])[0]
        if (np.linalg.norm(self.vertex_points[ends[-1]] - p0) <
                np.linalg.norm(self.vertex_points[ends[0]] - p0)):
            first, last = last, first
        order = np.concatenate([[first], ids, [last]]).astype(np.int32)
        pars = np.concatenate([[edge.FirstParameter], params, [edge.LastParameter]])
        ns.edge_nodes[ei] = (order, pars)

    def _sample_face(self, ns, fi, field):
        """Face nodes: candidates on a lattice of the face's (u, v) range, fine enough for
        the surface metric, kept when they lie inside the face's boundary loops (scanlines
        in (u, v), cad.faceboundary) and no node is closer than ACCEPT_RATIO * h in 3-D."""
        from .faceboundary import boundaries
        face = self.faces[fi]
        bnd = boundaries(self, ns, fi)
        u0, u1, v0, v1 = bnd.range
        # the largest |S_u|, |S_v| over the face and the smallest spacing on it set the step
        se = self.surface(fi)
        su, sv = bnd.su_max, bnd.sv_max
        hprobe = field.spacing(bnd.probe)
        gb = np.unique(bnd.gid)
        fmin = local_min_spacing(field, face.BoundBox)
        hmin = min(float(hprobe.min()), fmin * 4.0)
        if len(gb):
            hmin = min(hmin, float(ns.h[gb].min()))
        hmin = max(hmin, fmin)
        found = _face_lattice(se.points, bnd, (u0, u1, v0, v1), su, sv, hmin, field)
        if found is None:
            raise InputError("%s would need more than %d surface candidates at spacing %g: use "
                             "a coarser spacing or a local pattern instead of a fine base spacing"
                             % (self.describe_face(fi), MAX_FACE_CANDIDATES, hmin))
        UV, lattice = found
        if not len(UV):
            return
        # a lattice's nodes lie four by four on circles, and the volume triangulation's
        # exact in-sphere test is its slowest where five points are cospherical; a
        # thousandth of a step breaks that and changes no acceptance.  The offset is a hash
        # of the place in (u, v), so that faces parametrised alike (two sides of a plate)
        # keep their nodes opposite each other, as without it
        steps = np.column_stack(_tile_steps(lattice[0]))[lattice[1]]
        UV = UV + FACE_JITTER * steps * _lattice_noise(UV, steps)
        P = se.points(UV)
        H = _lattice_spacing(se.points, field, lattice, SPACING_STRIDE)
        acc = core_nodes.accept(P, H, ns.points[gb], ns.h[gb], ratio=ACCEPT_RATIO)
        ns.add(P[acc], FACE, fi, H[acc], uv=UV[acc])

    def refine_edges(self, ns, edges):
        """Halve the segments of *edges*: a node at the parameter mid-point of every
        segment (the faces that share an edge see the same new nodes)."""
        from .faceboundary import forget_edges
        for ei in edges:
            ids, pars = ns.edge_nodes[ei]
            if len(ids) < 2:
                continue
            mid = 0.5 * (np.asarray(pars[:-1]) + np.asarray(pars[1:]))
            pts = self.curve(ei).points(mid)
            h = 0.5 * np.linalg.norm(ns.points[ids[1:]] - ns.points[ids[:-1]], axis=1)
            new = ns.add(pts, EDGE, ei, h)
            order = np.empty(len(ids) + len(new), np.int32)
            order[0::2], order[1::2] = ids, new
            both = np.empty(len(order))
            both[0::2], both[1::2] = pars, mid
            ns.edge_nodes[ei] = (order, both)
        forget_edges(self, ns, edges)

    # ---------------------------------------------------------------- names for messages
    def validity_report(self):
        """What OpenCASCADE's own check of the shape (``Shape.check(True)``, the BOP
        argument analyser of Part > Check geometry) finds wrong with it, as one line, or None
        where it finds nothing.  Asked for only when a stage failed: it explains a failure,
        it never decides a path.  ``GeomAbs_C0`` is left out: it says that a surface or a
        curve is only C0-continuous (a rational B-spline sphere, many STEP exports), which
        the boolean operations mind and a valid solid may be."""
        try:
            self.shape.check(True)
        except ValueError as err:
            lines = [ln for ln in str(err).splitlines() if ln.startswith("Error in")]
            found = {ln.split(":", 1)[1].strip() for ln in lines if ":" in ln}
            faults = found - CONTINUITY_ONLY
            if faults:
                return ", ".join(sorted(faults))
            if lines and all(":" in ln for ln in lines):
                return None                      # C0 continuity alone
            return str(err).strip()
        return None

    def describe_face(self, fi):
        """'face 15 (Cylinder, 1631 mm^2)' for the 0-based face index *fi*."""
        f = self.faces[fi]
        return "face %d (%s, %.4g mm^2)" % (fi + 1, type(f.Surface).__name__, f.Area)

    def describe_edge(self, ei):
        """'edge 3 (Line, 0.25 mm)' for the 0-based edge index *ei*."""
        e = self.edges[ei]
        what = "degenerated" if e.Degenerated else type(e.Curve).__name__
        return "edge %d (%s, %.4g mm)" % (ei + 1, what, e.Length)

    def edge_between(self, va, vb):
        """0-based index of an edge joining vertices va and vb (0-based), or None."""
        for ei, vs in enumerate(self.edge_vertices):
            if set(vs) == {va, vb}:
                return ei
        return None

    # ---------------------------------------------------------------- projection
    def project_to_face(self, fi, points, guess=None):
        """The points (n, 3) moved to their nearest points on face fi's surface."""
        return self.surface(fi).project(np.asarray(points, dtype=np.float64).reshape(-1, 3),
                                        guess)[1]

    def project_to_edge(self, ei, points):
        """The points (n, 3) moved to their nearest points on edge ei's curve."""
        return self.curve(ei).project(np.asarray(points, dtype=np.float64).reshape(-1, 3))[1]

    def distance_to_shape(self, points):
        """Distance of each point to the shape's boundary (slow: tests and checks only)."""
        out = np.empty(len(points))
        for i, p in enumerate(points):
            out[i] = self.shape.distToShape(Part.Vertex(FreeCAD.Vector(*p)))[0]
        return out
