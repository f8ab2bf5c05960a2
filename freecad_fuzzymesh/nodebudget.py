# SPDX-License-Identifier: LGPL-2.1-or-later
"""The memory gate of the solid pipeline: refuse, before any node is made, a spacing field
that would give more nodes than memory allows.

The estimate integrates the graded field over the shape (``core.nodecount``: the node
generator's packing constants times the integrals of dV/h^3, dA/h^2 and ds/h), so a large
part with one small fine zone is estimated at what it will get, not as if its smallest
spacing filled the whole volume.  A bound from the smallest spacing comes first and costs
nothing; then a bound from the field's smallest spacing over boxes (an octree of the
bounding box, a few thousand box queries); only a field that fails both is integrated (on
a bounded quadrature, seconds on a part with many feature sources).
"""
import numpy as np

from .core.density import min_spacing_over
from .errors import MemoryLimitError

# quadrature cells per integral: the estimate is for the gate (is it above the limit?), so
# cells of about two local spacings do (refine 2); a capped octree stops refining, which
# undercounts only far past any limit that fits a machine
REFINE = 2.0
MAX_CELLS = 200_000
BOX_BOUND_BOXES = 4096     # boxes of the box bound at the most


def upper_bound(shape, field):
    """The node count if the smallest spacing held everywhere (an upper bound)."""
    h = field.min_spacing()
    return 1.45 * shape.Volume / h ** 3 + 2.0 * shape.Area / h ** 2


def box_bound(shape, field, limit, max_boxes=BOX_BOUND_BOXES):
    """An upper bound of the node count from the field's lower bounds over boxes: the
    volume term 1.45 V / h^3 on an octree of the bounding box (each box at the smallest
    spacing over it, the whole box counted), the boxes that hold most of it split until the
    bound is under *limit* or *max_boxes* are used; the surface term 2 A / h^2 per face, at
    the smallest spacing over the face's bounding box.  Costs a box query per box, no
    tessellation: it passes a field whose fine zones are small at a glance."""
    bb = shape.BoundBox
    lo0 = np.array([bb.XMin, bb.YMin, bb.ZMin], dtype=np.float64)
    hi0 = np.array([bb.XMax, bb.YMax, bb.ZMax], dtype=np.float64)
    faces = shape.Faces
    fb = [f.BoundBox for f in faces]
    h = min_spacing_over(field, [(b.XMin, b.YMin, b.ZMin) for b in fb],
                         [(b.XMax, b.YMax, b.ZMax) for b in fb])
    surface = float(np.sum(2.0 * np.array([f.Area for f in faces]) / h ** 2))
    if surface > limit:
        return surface
    lo, hi = lo0[None], np.maximum(hi0, lo0 + 1e-9 * max(bb.DiagonalLength, 1e-9))[None]

    def terms(lo, hi):
        return 1.45 * np.prod(hi - lo, axis=1) / min_spacing_over(field, lo, hi) ** 3

    t = terms(lo, hi)
    while surface + t.sum() > limit:
        # split the largest terms, which hold 90 % of the bound, in eight
        order = np.argsort(-t)
        k = int(np.searchsorted(np.cumsum(t[order]), 0.9 * t.sum())) + 1
        k = min(k, (max_boxes - len(t)) // 7)
        if k <= 0:
            break
        big, rest = order[:k], order[k:]
        mid = 0.5 * (lo[big] + hi[big])
        nlo, nhi = [], []
        for c in range(8):
            pick = np.array([(c >> a) & 1 for a in range(3)], dtype=bool)
            nlo.append(np.where(pick, mid, lo[big]))
            nhi.append(np.where(pick, hi[big], mid))
        nlo, nhi = np.vstack(nlo), np.vstack(nhi)
        lo, hi = np.vstack([lo[rest], nlo]), np.vstack([hi[rest], nhi])
        t = np.concatenate([t[rest], terms(nlo, nhi)])
    return float(surface + t.sum())


def estimate(shape, field, refine=REFINE, max_cells=MAX_CELLS):
    """Predicted node count of a solid mesh of *shape* with *field* (``core.nodecount``)."""
    from .core import inout, nodecount
    bb = shape.BoundBox
    pts, tris = shape.tessellate(max(1e-3 * bb.DiagonalLength, 1e-6))
    V = np.array([(p.x, p.y, p.z) for p in pts], dtype=np.float64).reshape(-1, 3)
    T = np.array(tris, dtype=np.int32).reshape(-1, 3)
    edges = []
    for e in shape.Edges:
        if e.Degenerated or e.Length <= 0:
            continue
        P = e.discretize(Deflection=max(1e-3 * bb.DiagonalLength, 1e-6))
        edges.append(np.array([(p.x, p.y, p.z) for p in P], dtype=np.float64))
    samples = nodecount.DomainSamples.build(
        field, bbox=((bb.XMin, bb.YMin, bb.ZMin), (bb.XMax, bb.YMax, bb.ZMax)),
        inside=lambda P: inout.inside(V, T, P, votes=3), surface=(V, T), edges=edges,
        n_vertices=len(shape.Vertexes), refine=refine, max_cells=max_cells)
    return float(nodecount.predict(field, samples))


def check(shape, field, max_nodes, target_nodes=None):
    """Raise MemoryLimitError when meshing *shape* with *field* would need more than
    *max_nodes* nodes; return the estimate (the bound when that alone passes; None with
    *target_nodes*, where the field is scaled to the target, which mesh_shape has checked)."""
    if target_nodes is not None:
        return None
    # the bounding box bounds the volume at no cost; OCC's exact Volume and Area (tens of
    # milliseconds a solid) are read only when that bound is over the limit
    bb = shape.BoundBox
    box = 1.45 * bb.XLength * bb.YLength * bb.ZLength / field.min_spacing() ** 3
    if box <= 0.5 * max_nodes:
        return box
    bound = upper_bound(shape, field)
    if bound <= max_nodes:
        return bound
    bound = box_bound(shape, field, max_nodes)
    if bound <= max_nodes:
        return bound
    est = estimate(shape, field)
    if est <= max_nodes:
        return est
    uniform = field.min_spacing() == field.max_spacing()
    raise MemoryLimitError(
        "the spacing field would need about %.3g nodes (limit %d), more than memory allows "
        "(smallest spacing %g): %s, or give target_nodes"
        % (est, max_nodes, field.min_spacing(),
           "use a larger spacing, and local patterns for the fine zones" if uniform else
           "use a larger base spacing, or make the fine zones smaller or coarser"))
