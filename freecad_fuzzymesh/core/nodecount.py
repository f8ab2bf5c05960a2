# SPDX-License-Identifier: LGPL-2.1-or-later
"""Node-count prediction and control (the paper's requirement (d): the user states how many
nodes, the mesher scales the density to match).

For a spacing field h the mesher places about

    N  =  n_vertices  +  c_e * Ie  +  c_s * Is  +  c_v * Iv  +  c_l * Ivl,
    Ie = integral over the edges ds / h,   Is = integral over the faces dA / h^2,
    Iv = integral dV / h^3 over the volume where the generator fills,
    Ivl = the same integral over the layout zones (where a pattern with explicit nodes,
          rings or a rosette, gives the spacing and its layout fills the zone),

nodes, where c_e, c_s, c_v, c_l are the packing constants of *our* node generator (paper,
section 3.3).  They are measured, not assumed: ``bench/bench_density.py --packing`` meshes a
set of shapes with ``mesh_shape``, computes the integrals of each and fits the constants
(c_s is net of the volume nodes the boundary layer displaces, so a fit on the total count
is what predicts the total count); :data:`PACKING` holds its output.  The generator packs a
uniform field differently from a graded one, hence one set of constants for each.

The integrals are quadratures built once per domain (:class:`DomainSamples`): the volume by
an octree over the bounding box, refined until no cell is larger than ``refine`` times the
smallest spacing at its centre and corners, classified by the caller's ``inside(P)``; the
faces by the boundary triangulation split 1 -> 4 on the same criterion; the edges by their
polylines split likewise.  Nothing here needs FreeCAD.

``scale_for_target(field, target, samples)`` returns the factor s with predict(field.scaled(s))
== target (exact power law for an ungraded field, a few secant steps with a gradation limit).
"""
import numpy as np

from ..errors import InputError

# Packing constants of the node generator, fitted on final node counts (order-1 meshes) by
# ``/usr/bin/python3 bench/bench_density.py --packing``; see that script for the shapes used.
# The generator packs a uniform field differently from a graded one, so there are two sets;
# ``predict`` picks by ``field.min_spacing() == field.max_spacing()``.
# Measured on the solid pipeline of main at e992867 (face candidates at 0.35 of the
# face's smallest spacing accepted at 0.85 h, volume nodes on an FCC lattice, explicit layout
# nodes fixed before the volume fill): fit residuals within 8 % for the 6 uniform cases
# (thin plates quantise the FCC layers) and 6 % for the 7 graded ones.  Re-run the fit
# whenever the node generator changes.
PACKING = {
    "uniform": {"volume": 1.2272, "surface": -0.0346, "edge": 0.9275},
    "graded": {"volume": 0.7799, "surface": 0.4383, "layout": 1.0733, "edge": 0.9271},
}


def constants_for(field, constants=None):
    """The flat {"volume", "surface", "edge"} constants that apply to ``field``."""
    c = PACKING if constants is None else constants
    if "volume" in c:
        return c
    uniform = field.min_spacing() == field.max_spacing()
    return c["uniform" if uniform else "graded"]


def _pts(P):
    return np.ascontiguousarray(P, dtype=np.float64).reshape(-1, 3)


class DomainSamples:
    """Quadrature points and weights of a domain's volume, faces and edges."""

    def __init__(self, volume_points=None, volume_weights=None, surface_points=None,
                 surface_weights=None, edge_points=None, edge_weights=None, n_vertices=0):
        def pair(P, w, name):
            P = np.zeros((0, 3)) if P is None else _pts(P)
            w = np.zeros(0) if w is None else np.asarray(w, dtype=np.float64).reshape(-1)
            if len(P) != len(w):
                raise InputError("%s: %d points but %d weights" % (name, len(P), len(w)))
            return P, w
        self.vp, self.vw = pair(volume_points, volume_weights, "volume samples")
        self.sp, self.sw = pair(surface_points, surface_weights, "surface samples")
        self.ep, self.ew = pair(edge_points, edge_weights, "edge samples")
        self.n_vertices = int(n_vertices)

    @classmethod
    def build(cls, field, bbox=None, inside=None, surface=None, edges=None, n_vertices=0,
              refine=0.5, max_cells=3_000_000):
        """Samples of a domain for ``field`` (and fields not much finer).

        bbox      ((xmin, ymin, zmin), (xmax, ymax, zmax)); with ``inside`` for the volume
        inside    callable (N, 3) -> (N,) bool, vectorised (e.g. the C IN/OUT kernel)
        surface   the boundary: a triangulation (V (n, 3), T (m, 3)) or (points, areas)
        edges     a list of (k, 3) polylines, or (points, lengths)
        n_vertices  the number of shape vertices (each gets one node)
        refine    largest cell / triangle / segment size as a fraction of the local spacing
        """
        vp = vw = sp = sw = ep = ew = None
        if bbox is not None:
            if inside is None:
                raise InputError("the volume integral needs inside(P) -> bool with the bbox")
            vp, vw = volume_quadrature(field, bbox, inside, refine, max_cells)
        if surface is not None:
            a, b = surface
            b = np.asarray(b)
            if b.ndim == 2 and b.shape[1] == 3 and np.issubdtype(b.dtype, np.integer):
                sp, sw = surface_quadrature(field, a, b, refine, max_cells)
            else:
                sp, sw = _pts(a), np.asarray(b, dtype=np.float64).reshape(-1)
        if edges is not None:
            if (isinstance(edges, tuple) and len(edges) == 2
                    and np.asarray(edges[1]).ndim == 1):
                ep, ew = _pts(edges[0]), np.asarray(edges[1], dtype=np.float64)
            else:
                ep, ew = edge_quadrature(field, edges, refine)
        return cls(vp, vw, sp, sw, ep, ew, n_vertices)

    def integrals(self, field):
        """(Iv, Is, Ie) for ``field``."""
        iv, ivl, i_s, ie = self.split_integrals(field)
        return iv + ivl, i_s, ie

    def split_integrals(self, field):
        """(Iv outside layout zones, Iv inside them, Is, Ie): a volume point is in a layout
        zone when the pattern that gives its spacing has an explicit layout (rings, rosette),
        whose nodes then fill that zone instead of the generator's."""
        iv = ivl = 0.0
        if len(self.vp):
            _, h, owner = field.evaluate(self.vp)
            lay = np.array([bool(getattr(p, "has_layout", False)) for p in field.patterns]
                           + [False])
            inl = lay[owner]
            f = self.vw / h ** 3
            iv, ivl = float(f[~inl].sum()), float(f[inl].sum())
        i_s = float(np.sum(self.sw / field.spacing(self.sp) ** 2)) if len(self.sp) else 0.0
        ie = float(np.sum(self.ew / field.spacing(self.ep))) if len(self.ep) else 0.0
        return iv, ivl, i_s, ie


def predict(field, samples, constants=None):
    """Predicted node count of ``field`` on the domain of ``samples``."""
    c = constants_for(field, constants)
    iv, ivl, i_s, ie = samples.split_integrals(field)
    return (samples.n_vertices + c["edge"] * ie + c["surface"] * i_s + c["volume"] * iv
            + c.get("layout", c["volume"]) * ivl)


def _power_scale(iv, i_s, ie, rest, target):
    """s > 0 with iv/s^3 + i_s/s^2 + ie/s = target - rest (decreasing in s: bisection on log)."""
    want = target - rest
    if want <= 0:
        raise InputError("target of %d nodes is not above the %d nodes the vertices alone need"
                         % (target, rest))
    f = lambda s: iv / s ** 3 + i_s / s ** 2 + ie / s - want  # noqa: E731
    lo, hi = 1e-6, 1e6
    for _ in range(200):
        mid = np.sqrt(lo * hi)
        if f(mid) > 0:
            lo = mid
        else:
            hi = mid
        if hi / lo < 1 + 1e-12:
            break
    return float(np.sqrt(lo * hi))


def scale_for_target(field, target, samples=None, constants=None, rebuild=None, **domain):
    """The factor s such that ``field.scaled(s)`` is predicted to give ``target`` nodes.

    ``samples``: a :class:`DomainSamples`; or pass the domain as keywords (bbox, inside,
    surface, edges, n_vertices) and the samples are built here.  An ungraded field scales
    exactly (Iv(s) = Iv / s^3 on the same samples), so the samples are never rebuilt for it;
    with a gradation limit the field changes shape with s, and the samples are rebuilt for
    the scaled field when s < 0.5.
    ``rebuild``: callable(field) -> DomainSamples used for that (default: the keywords)."""
    target = float(target)
    if not np.isfinite(target) or target < 1:
        raise InputError("target_nodes must be a positive number of nodes, got %r" % (target,))
    c = constants_for(field, constants)
    if samples is None:
        if not domain:
            raise InputError("scale_for_target needs DomainSamples or the domain keywords "
                             "(bbox, inside, surface, edges, n_vertices)")
        samples = DomainSamples.build(field, **domain)
        if rebuild is None:
            rebuild = lambda f: DomainSamples.build(f, **domain)  # noqa: E731
    s_total = 1.0
    for _ in range(4):
        s = _solve(field.scaled(s_total), target, samples, c)
        s_total *= s
        if rebuild is None or s >= 0.5 or getattr(field, "gradation", None) is None:
            break
        samples = rebuild(field.scaled(s_total))
    return s_total


def _solve(field, target, samples, c):
    iv, ivl, i_s, ie = samples.split_integrals(field)
    s = _power_scale(c["volume"] * iv + c.get("layout", c["volume"]) * ivl,
                     c["surface"] * i_s, c["edge"] * ie, samples.n_vertices, target)
    if getattr(field, "gradation", None) is None:
        return s
    # with a gradation limit the field is not a pure multiple: secant steps on log N(log s)
    def logn(s):
        return np.log(max(predict(field.scaled(s), samples, c), 1e-300))
    goal = np.log(target)
    s0, f0 = 1.0, logn(1.0)
    s1, f1 = s, logn(s)
    for _ in range(30):
        if abs(f1 - goal) < 1e-4 or f1 == f0:
            break
        ls = np.log(s1) - (f1 - goal) * (np.log(s1) - np.log(s0)) / (f1 - f0)
        s0, f0 = s1, f1
        s1 = float(np.exp(np.clip(ls, np.log(s1) - 2.0, np.log(s1) + 2.0)))
        f1 = logn(s1)
    return s1


# --------------------------------------------------------------------------- quadratures

def anchor_seeds(field, ring=16):
    """Points on the anchors of the field's local patterns (their cores): a point, the ends
    and middle of a segment, the vertices of a polyline, rings of a circle or tube, the
    corners and centre of a box, the centre of a sphere, the axis of a cylinder, the samples
    of a face.  A fine zone smaller than an octree cell lies between its corner samples; a
    seed inside the cell still sees it."""
    from . import patterns as cp
    out = []
    t = np.linspace(0.0, 2.0 * np.pi, ring, endpoint=False)
    for p in getattr(field, "patterns", []):
        a = getattr(p, "anchor", None)
        if a is None:
            continue
        lo, hi = (np.asarray(v, dtype=np.float64).reshape(3) for v in a.bbox())
        pts = [0.5 * (lo + hi)]
        if isinstance(a, cp.Point):
            pts.append(a.c)
        elif isinstance(a, cp.Segment):
            pts += [a.a, a.b]
        elif isinstance(a, cp.Polyline):
            pts += list(a.V)
        elif isinstance(a, (cp.Circle, cp.Cylinder)):
            e1, e2 = getattr(a, "e1", None), getattr(a, "e2", None)
            if e1 is None:
                e1, e2 = cp._basis(a.n)
            r = a.R if isinstance(a, cp.Circle) else 0.0
            for z in ((-a.hl, 0.0, a.hl) if a.hl > 0 else (0.0,)):
                pts += list(a.c + z * a.n + r * (np.cos(t)[:, None] * e1
                                                  + np.sin(t)[:, None] * e2))
        elif isinstance(a, cp.Box):
            pts += [np.array([x, y, z]) for x in (lo[0], hi[0]) for y in (lo[1], hi[1])
                    for z in (lo[2], hi[2])]
        elif isinstance(a, cp.Sphere):
            pts.append(a.c)
        elif isinstance(a, cp.SampledFace):
            pts += list(a.X[:: max(1, len(a.X) // 4096)])
        out.append(np.array(pts, dtype=np.float64).reshape(-1, 3))
    return np.vstack(out) if out else np.zeros((0, 3))


def _cell_keys(X, origin, size):
    """A hash of the octree cell (of side *size* on the grid from *origin*) holding each X."""
    g = np.floor((X - origin) / size).astype(np.int64)
    return (g[:, 0] * 73856093) ^ (g[:, 1] * 19349663) ^ (g[:, 2] * 83492791)


def _corner_minimum(field, C, lo, size, corners):
    """The smallest spacing at the 8 corners of each cell (centres *C*, one grid of side
    *size* from *lo*), each corner asked once however many cells share it."""
    g = np.rint((C - lo) / size - 0.5).astype(np.int64)
    K = (g[None, :, :] + ((corners + 1) // 2).astype(np.int64)[:, None, :]).reshape(-1, 3)
    m = K.max(axis=0) + 1
    key = (K[:, 0] * m[1] + K[:, 1]) * m[2] + K[:, 2]
    uk, inv = np.unique(key, return_inverse=True)
    U = np.column_stack([uk // (m[1] * m[2]), (uk // m[2]) % m[1], uk % m[2]])
    hc = field.spacing(lo + U * size)
    return hc[inv.reshape(-1)].reshape(8, len(C)).min(axis=0)


def volume_quadrature(field, bbox, inside, refine=0.5, max_cells=3_000_000, seeds=None):
    """Octree cell centres inside the domain and their volumes.  A cell is split in eight
    while its size exceeds ``refine`` x the smallest spacing at its centre and 8 corners, and
    at the *seeds* inside it (default: ``anchor_seeds(field)``)."""
    lo, hi = (np.asarray(b, dtype=np.float64).reshape(3) for b in bbox)
    ext = hi - lo
    if np.any(ext <= 0):
        raise InputError("the bounding box %s - %s is empty" % (lo.tolist(), hi.tolist()))
    root = max(float(ext.max()) / 64.0, refine * field.max_spacing())
    n = np.maximum(1, np.ceil(ext / root).astype(np.int64))
    size = ext / n
    g = [lo[k] + (np.arange(n[k]) + 0.5) * size[k] for k in range(3)]
    C = np.stack(np.meshgrid(*g, indexing="ij"), axis=-1).reshape(-1, 3)
    corners = np.array([[i, j, k] for i in (-1, 1) for j in (-1, 1) for k in (-1, 1)], float)
    S = anchor_seeds(field) if seeds is None else _pts(seeds)
    S = S[np.all((S >= lo) & (S <= hi), axis=1)]
    hS = field.spacing(S) if len(S) else np.zeros(0)
    leaves_c, leaves_w = [], []
    for _ in range(40):
        if not len(C):
            break
        h = np.minimum(field.spacing(C), _corner_minimum(field, C, lo, size, corners))
        if len(S):
            # the finest seed in each cell (cells of one level lie on one grid from lo)
            ks = _cell_keys(S, lo, size)
            order = np.argsort(ks, kind="stable")
            ks, hs = ks[order], hS[order]
            first = np.r_[True, ks[1:] != ks[:-1]]
            uk = ks[first]
            hmin = np.minimum.reduceat(hs, np.flatnonzero(first))
            kc = _cell_keys(C, lo, size)
            pos = np.clip(np.searchsorted(uk, kc), 0, len(uk) - 1)
            hit = uk[pos] == kc
            h[hit] = np.minimum(h[hit], hmin[pos[hit]])
        split = size.max() > refine * h
        keep = ~split
        if keep.any():
            leaves_c.append(C[keep])
            leaves_w.append(np.full(int(keep.sum()), float(np.prod(size))))
        C = C[split]
        if len(C) * 8 + sum(len(x) for x in leaves_c) > max_cells:
            leaves_c.append(C)
            leaves_w.append(np.full(len(C), float(np.prod(size))))
            break
        size = size / 2.0
        C = np.vstack([C + 0.5 * size * o for o in corners])
    C = np.vstack(leaves_c)
    w = np.concatenate(leaves_w)
    ins = np.asarray(inside(C), dtype=bool).reshape(-1)
    if len(ins) != len(C):
        raise InputError("inside(P) returned %d values for %d points" % (len(ins), len(C)))
    return C[ins], w[ins]


def surface_quadrature(field, V, T, refine=0.5, max_cells=3_000_000):
    """Centroids and areas of a triangulation split 1 -> 4 until no edge exceeds ``refine``
    x the smallest spacing at its corners and centroid."""
    V = _pts(V)
    T = np.asarray(T, dtype=np.int64).reshape(-1, 3)
    A, B, C = V[T[:, 0]], V[T[:, 1]], V[T[:, 2]]
    out_p, out_w = [], []
    for _ in range(30):
        if not len(A):
            break
        G = (A + B + C) / 3.0
        h = field.spacing(np.vstack([A, B, C, G])).reshape(4, len(A)).min(axis=0)
        longest = np.maximum.reduce([np.linalg.norm(B - A, axis=1),
                                     np.linalg.norm(C - B, axis=1),
                                     np.linalg.norm(A - C, axis=1)])
        split = longest > refine * h
        area = 0.5 * np.linalg.norm(np.cross(B - A, C - A), axis=1)
        if (~split).any():
            out_p.append(G[~split])
            out_w.append(area[~split])
        if 4 * split.sum() + sum(len(x) for x in out_p) > max_cells:
            out_p.append(G[split])
            out_w.append(area[split])
            break
        A, B, C = A[split], B[split], C[split]
        ab, bc, ca = 0.5 * (A + B), 0.5 * (B + C), 0.5 * (C + A)
        A, B, C = (np.vstack([A, ab, ca, ab]), np.vstack([ab, B, bc, bc]),
                   np.vstack([ca, bc, C, ca]))
    if not out_p:
        return np.zeros((0, 3)), np.zeros(0)
    return np.vstack(out_p), np.concatenate(out_w)


def edge_quadrature(field, polylines, refine=0.5):
    """Segment mid points and lengths of polylines split until no segment exceeds
    ``refine`` x the smallest spacing at its ends and middle."""
    out_p, out_w = [], []
    for pl in polylines:
        P = _pts(pl)
        if len(P) < 2:
            continue
        A, B = P[:-1], P[1:]
        for _ in range(30):
            if not len(A):
                break
            M = 0.5 * (A + B)
            h = field.spacing(np.vstack([A, B, M])).reshape(3, len(A)).min(axis=0)
            L = np.linalg.norm(B - A, axis=1)
            split = L > refine * h
            out_p.append(M[~split])
            out_w.append(L[~split])
            A, B, M = A[split], B[split], M[split]
            A, B = np.vstack([A, M]), np.vstack([M, B])
    if not out_p:
        return np.zeros((0, 3)), np.zeros(0)
    return np.vstack(out_p), np.concatenate(out_w)


def fit_packing(rows):
    """Packing constants from measured meshes.

    ``rows``: dicts with ``nodes`` (final count), ``n_vertices``, ``Iv``, ``Is``, ``Ie``,
    optionally ``Ivl`` (the part of Iv in layout zones, then ``Iv`` is the rest) and ``edge``
    (the number of edge nodes).  c_e is the ratio of edge nodes to Ie (edges are sampled by
    arc length, so that ratio hardly varies); the others are the relative least-squares fit
    of the rest (each mesh weighs the same whatever its size); c_layout is fitted only when
    some row has layout nodes.
    Returns ({"volume", "surface", "edge"[, "layout"]}, relative residuals of the total)."""
    Iv = np.array([r["Iv"] for r in rows], dtype=np.float64)
    Ivl = np.array([r.get("Ivl", 0.0) for r in rows], dtype=np.float64)
    Is = np.array([r["Is"] for r in rows], dtype=np.float64)
    Ie = np.array([r["Ie"] for r in rows], dtype=np.float64)
    nv = np.array([r["n_vertices"] for r in rows], dtype=np.float64)
    n = np.array([r["nodes"] for r in rows], dtype=np.float64)
    w = 1.0 / np.maximum(n, 1.0)
    cols, names = [Iv, Is], ["volume", "surface"]
    if np.any(Ivl > 0):
        cols.append(Ivl)
        names.append("layout")
    y = n - nv
    if all(r.get("edge") is not None for r in rows) and Ie.sum() > 0:
        ce = float(sum(r["edge"] for r in rows) / Ie.sum())
        y = y - ce * Ie
    else:
        cols.append(Ie)
        names.append("edge")
        ce = None
    M = np.column_stack(cols)
    coef, *_ = np.linalg.lstsq(M * w[:, None], y * w, rcond=None)
    c = {k: float(v) for k, v in zip(names, coef)}
    if ce is not None:
        c["edge"] = ce
    pred = nv + c["volume"] * Iv + c["surface"] * Is + c["edge"] * Ie + c.get("layout", 0) * Ivl
    return c, pred / n - 1.0
