# SPDX-License-Identifier: LGPL-2.1-or-later
"""Bucketing node generation (paper, section 3.3).

Two entry points, both behind the C kernel ``native/nodes.c``:

``accept(candidates, h, fixed, hfixed, ratio)``
    criterion (b) alone: keeps a candidate when no node accepted before it (fixed nodes first,
    then candidates in the order given) lies closer than ``ratio * min(h_candidate, h_node)``.
    The pipeline uses it for the nodes of edges and faces.

``fill_volume(surface_vertices, surface_triangles, field, fixed_points, fixed_spacing)``
    the volume nodes: the paper's super-hexahedron split into buckets, candidates on a lattice
    finer than the local spacing visited bucket by bucket, each kept when it is inside the
    domain (criterion (a)), at least ``margin * h`` from the surface, and no earlier node is
    closer than ``ratio * (h_c + h_n) / 2`` (criterion (b)).  Earlier nodes (vertices, edges,
    faces) are fixed.

How the volume fill follows a graded field
------------------------------------------
The spacing field is a Python object, so it is sampled here, once, on a background grid
and the C kernel interpolates it.  The super box is a grid of root cubes of side
``S0 = 2 h_max`` (h_max capped at half the box); a cube is split into 8 while its side is
larger than ``BUCKET_SIDE`` (3) times the smallest spacing sampled on it, so buckets (the
leaves) have a side of one and a half to three local spacings, small where the field is fine
and large where it is coarse (an octree per root cube).  Each bucket carries 27 samples, on
the corners of its 8 half-cells, and the kernel interpolates trilinearly in a half-cell, a
background cell of at most one and a half local spacings.  (Buckets of one to two spacings
gave node counts within 1 % of these on real parts and 5 % on the graded plate of
``bench/bench_nodes.py``, with twice the buckets, and the time went into sampling the field
for them and classifying them against the surface.)  A uniform
field (``min_spacing() == max_spacing()``) needs no samples and no splitting.

In the kernel, buckets are classified once: those that the surface (grown by the margin)
comes near are boundary buckets; the others are joined across faces into regions which are
outside when they touch the super-box border and otherwise classified by one ray-parity test
each (so an interior void is outside, as it should be).  Outside buckets produce no
candidate, inside ones skip criterion (a), boundary ones test each candidate against the
margin (point-to-triangle distance) and by ray parity.  Criterion (b) looks first at the
node that rejected the previous candidate, then at the candidate's bucket, then at the
neighbouring buckets: the root cubes around it for a uniform field, or, in an octree, a list
made once per bucket of the buckets close enough to hold a conflicting node (found by a
descent that prunes every subtree too far away for its largest spacing).  Each test costs a
bounded number of distance computations, so the total cost is proportional to the node
count.  Memory: the node count is estimated as ``DENSITY * integral dV / h^3`` (from the
enclosed volume, or level by level while the octree is built) and compared with the cap
before anything large is allocated.

The lattice and the rule
------------------------
Candidates of a bucket lie on a cubic lattice of step at most ``h_min(bucket) / lattice``.
With the default ``lattice = sqrt 2`` and ``ratio = 0.95`` two lattice neighbours along an
axis (0.71 h apart) conflict and two diagonal ones (1.0 h) do not, so in a uniform field the
greedy visit picks every other lattice point: a face-centred cubic packing with
nearest-neighbour distance exactly h, about 1.41 nodes per h^3 (``DENSITY``), two candidates
per node, and no near-coincident pair.  A uniform field uses buckets of three lattice steps,
all aligned, so the packing runs across bucket borders.  In a graded field the rule is
``ratio * (h_c + h_n) / 2`` (the spacing at the midpoint, to first order), so the packing
follows the field on both sides of a gradient; the median of nearest-neighbour distance / h
is about 1.0 (1.00 uniform, 1.02-1.04 graded in ``bench/bench_nodes.py``), and no two nodes
are closer than ``ratio`` times the smaller spacing.
"""
import ctypes
import math

import numpy as np

from . import inout, native
from ..errors import InputError, MemoryLimitError

_D = ctypes.POINTER(ctypes.c_double)
_I64 = ctypes.POINTER(ctypes.c_int64)

RATIO = 0.95       # spacing rule: no two nodes closer than RATIO * min(h1, h2)
MARGIN = 0.6       # no volume node closer than MARGIN * h to the surface
LATTICE = math.sqrt(2.0)  # candidates per local spacing along each axis
JITTER = 0.0       # candidate displacement as a fraction of the lattice step (0 .. 0.45)
# accepted nodes per unit of  integral dV / h^3  (measured on boxes for RATIO, LATTICE);
# used for the memory estimate and the output capacity
DENSITY = 1.42
_BYTES_PER_NODE = 96       # kernel node store + output + share of buckets
_BYTES_PER_CELL = 1400     # one bucket while it is built (samples and temporaries)
BUCKET_SIDE = 3.0  # a cube of the octree is split while its side is over this x its spacing
_MAX_DEPTH = 40
_CHUNK = 8192             # cubes sampled at once (bounded temporaries)

_OFF27 = np.array([(a, b, c) for a in range(3) for b in range(3) for c in range(3)],
                  dtype=np.float64) * 0.5
_OFF27I = (2 * _OFF27).astype(np.int64)     # the same offsets in half-cell units
_OFF8 = np.array([((j >> 2) & 1, (j >> 1) & 1, j & 1) for j in range(8)], dtype=np.int64)
# a child cube's samples at even offsets (its corners, edge midpoints... 8 of its 27) are
# samples of its parent: _EVEN27 their indices, _FROM_PARENT[j] the parent's indices for
# child j (offset _OFF8[j] + the even offset halved)
_EVEN27 = np.flatnonzero((_OFF27I % 2 == 0).all(axis=1))
_FROM_PARENT = np.array([[int(((o + _OFF27I[m] // 2) * [9, 3, 1]).sum()) for m in _EVEN27]
                         for o in _OFF8], dtype=np.int64)


_BOUND = {}     # id of a loaded library -> the library, its argument types set


def _lib():
    """The nodes kernel with its functions' argument types, set once per loaded library
    (the face sampling calls it a few times a face)."""
    lib = native.load("nodes")
    if _BOUND.get(id(lib)) is lib:
        return lib
    f = lib.fm_accept
    f.restype = ctypes.c_int
    f.argtypes = [_D, _D, ctypes.c_int64, _D, _D, ctypes.c_int64, ctypes.c_double,
                  ctypes.POINTER(ctypes.c_int8), ctypes.c_int64]
    g = lib.fm_fill_volume
    g.restype = ctypes.c_int
    g.argtypes = [_D, ctypes.c_int64, ctypes.POINTER(ctypes.c_int32), ctypes.c_int64,
                  _D, ctypes.c_double, _I64,
                  ctypes.c_int64, _I64, _D, ctypes.c_double, ctypes.POINTER(ctypes.c_int8),
                  ctypes.c_void_p, _D, _D, ctypes.c_int64,
                  ctypes.c_double, ctypes.c_double, ctypes.c_double, ctypes.c_double,
                  _D, ctypes.c_int64, _I64, _I64, ctypes.c_int64]
    tin = lib.fm_tile_inside
    tin.restype = ctypes.c_int
    tin.argtypes = [_D, ctypes.c_int64, _D, ctypes.c_int64, ctypes.c_int64, _D,
                    _I64, _I64, _I64, _I64, ctypes.c_int64]
    ti = lib.fm_tile_interp
    ti.restype = ctypes.c_int
    ti.argtypes = [_I64, _I64, _I64, ctypes.c_int64] + [_I64] * 5 + [ctypes.c_int64,
                   ctypes.c_int64, _D, ctypes.c_int64, _D]
    c = lib.fm_cells_touched
    c.restype = ctypes.c_int
    c.argtypes = [_D, ctypes.c_int64, ctypes.POINTER(ctypes.c_int32), ctypes.c_int64, _D,
                  ctypes.c_double, ctypes.c_double, _I64, ctypes.c_int64, ctypes.c_int64,
                  ctypes.POINTER(ctypes.c_uint8), ctypes.c_int64]
    _BOUND[id(lib)] = lib
    return lib


def accept(candidates, h, fixed=None, hfixed=None, ratio=0.85):
    """Boolean mask of the accepted candidates (see module docstring)."""
    c = native.as_f64(candidates, 3)
    hc = np.ascontiguousarray(np.broadcast_to(h, (len(c),)), dtype=np.float64)
    if fixed is None:
        fixed = np.zeros((0, 3))
    f = native.as_f64(fixed, 3)
    hf = np.ascontiguousarray(np.broadcast_to(hfixed if hfixed is not None else 1.0, (len(f),)),
                              dtype=np.float64)
    out = np.zeros(len(c), dtype=np.int8)
    st = _lib().fm_accept(native.ptr(f, ctypes.c_double), native.ptr(hf, ctypes.c_double), len(f),
                          native.ptr(c, ctypes.c_double), native.ptr(hc, ctypes.c_double), len(c),
                          float(ratio), native.ptr(out, ctypes.c_int8), native.memory_cap_bytes())
    native.check(st, "node acceptance")
    return out.astype(bool)


def tile_inside(tiles, walls):
    """The cell centres of lattice tiles that lie inside a face's boundary loops: *tiles*
    (K, 6) rows (u_a, u_b, v_a, v_b, mu, mv); *walls* (W, 4) the loops' segments (a_u, a_v,
    b_u, b_v) in the (u, v) plane.  Each lattice row is a scanline, inside between pairs of
    crossings along u (the even-odd rule).  Returns (UV (n, 2), (tile, i, j)), tile after
    tile, i then j.  C kernel ``fm_tile_inside``; used by ``cad.faceboundary``."""
    T = np.ascontiguousarray(tiles, dtype=np.float64).reshape(-1, 6)
    W = np.ascontiguousarray(walls, dtype=np.float64).reshape(-1, 4)
    # room for every lattice point: one pass of the kernel (the caller bounds the count)
    cap = int((T[:, 4].astype(np.int64) * T[:, 5].astype(np.int64)).sum()) if len(T) else 0
    uv = np.empty((cap, 2))
    idx = np.empty((3, cap), np.int64)
    n = ctypes.c_int64(0)
    st = _lib().fm_tile_inside(native.ptr(T, ctypes.c_double), len(T),
                               native.ptr(W, ctypes.c_double), len(W), cap,
                               native.ptr(uv, ctypes.c_double), native.ptr(idx[0], ctypes.c_int64),
                               native.ptr(idx[1], ctypes.c_int64),
                               native.ptr(idx[2], ctypes.c_int64), ctypes.byref(n),
                               native.memory_cap_bytes())
    native.check(st, "face lattice points inside the boundary")
    k = n.value
    return uv[:k], (idx[0, :k], idx[1, :k], idx[2, :k])


def tile_interp(t, i, j, mu, mv, cu, cv, off, stride, hc):
    """The field at lattice points (i, j) of tiles t, interpolated bilinearly from its
    samples hc on each tile's coarse nodes (every *stride*-th lattice index along u and v,
    and the last; tile k has mu[k] x mv[k] lattice points, cu[k] x cv[k] coarse nodes, row
    after row from hc[off[k]]).  C kernel ``fm_tile_interp``; used by the face lattices of
    ``cad.domain``."""
    ar = [np.ascontiguousarray(a, dtype=np.int64) for a in (t, i, j, mu, mv, cu, cv, off)]
    h = np.ascontiguousarray(hc, dtype=np.float64)
    out = np.empty(len(ar[0]))
    st = _lib().fm_tile_interp(*[native.ptr(a, ctypes.c_int64) for a in ar[:3]], len(ar[0]),
                               *[native.ptr(a, ctypes.c_int64) for a in ar[3:]], len(ar[3]),
                               int(stride), native.ptr(h, ctypes.c_double), len(h),
                               native.ptr(out, ctypes.c_double))
    native.check(st, "spacing at the face candidates")
    return out


# ----------------------------------------------------------------------------------------
# input checks
# ----------------------------------------------------------------------------------------

def _surface(vertices, triangles):
    try:
        V = np.ascontiguousarray(vertices, dtype=np.float64)
        T = np.asarray(triangles)
    except (TypeError, ValueError) as exc:
        raise InputError("the boundary triangulation must be numeric arrays: %s" % exc) from None
    if V.ndim != 2 or V.shape[1] != 3 or T.ndim != 2 or T.shape[1] != 3:
        raise InputError("the boundary triangulation must be vertices (V, 3) and triangles "
                         "(T, 3); got shapes %s and %s" % (V.shape, T.shape))
    if len(T) < 4 or len(V) < 4:
        raise InputError("the boundary triangulation is empty or too small to enclose a volume "
                         "(%d vertices, %d triangles)" % (len(V), len(T)))
    if not np.issubdtype(T.dtype, np.integer):
        if not np.all(np.isfinite(T)) or np.any(T != np.round(T)):
            raise InputError("triangle vertex indices must be integers")
    if not np.all(np.isfinite(V)):
        raise InputError("the boundary triangulation has non-finite vertex coordinates "
                         "(NaN or infinity)")
    if T.min() < 0 or T.max() >= len(V):
        raise InputError("the boundary triangulation refers to vertices that do not exist "
                         "(indices %d..%d for %d vertices)" % (T.min(), T.max(), len(V)))
    T = np.ascontiguousarray(T, dtype=np.int32)
    # closed: every edge is shared by an even number of triangles (two for a manifold)
    e = np.sort(np.concatenate([T[:, [0, 1]], T[:, [1, 2]], T[:, [2, 0]]]), axis=1)
    e = e[e[:, 0] != e[:, 1]].astype(np.int64)
    key = e[:, 0] * len(V) + e[:, 1]
    _, counts = np.unique(key, return_counts=True)
    n_open = int(np.count_nonzero(counts % 2))
    if n_open:
        raise InputError("the boundary triangulation is not closed: %d edges bound an odd number "
                         "of triangles; volume nodes need a watertight surface (check the shape "
                         "is a closed solid)" % n_open)
    ext = V.max(0) - V.min(0)
    if not np.all(ext > 1e-12 * max(float(ext.max()), 1e-300)):
        raise InputError("the boundary triangulation is flat: it encloses no volume")
    return V, T


def _volume(V, inside, n=16):
    """Enclosed volume, whatever the triangles' orientation: the inside fraction of a
    stratified n^3 sample of the bounding box, by ray parity (*inside*, an
    ``inout.InsideTest`` of the surface; only used for estimates)."""
    lo, hi = V.min(0), V.max(0)
    g = (np.indices((n, n, n)).reshape(3, -1).T + 0.5) / n
    g += np.random.default_rng(7).uniform(-0.4, 0.4, g.shape) / n
    P = lo + g * (hi - lo)
    frac = float(np.count_nonzero(inside(P))) / len(P)
    return max(frac, 0.5 / len(P)) * float(np.prod(hi - lo))


def _number(value, name, lo, hi):
    try:
        x = float(value)
    except (TypeError, ValueError):
        raise InputError("%s must be a number, got %r" % (name, value)) from None
    if not (math.isfinite(x) and lo <= x <= hi):
        raise InputError("%s must be between %g and %g, got %r" % (name, lo, hi, value))
    return x


def _field_bounds(field):
    try:
        hmin, hmax = float(field.min_spacing()), float(field.max_spacing())
    except (TypeError, ValueError) as exc:
        raise InputError("the spacing field gives no usable bounds: %s" % exc) from None
    if not (math.isfinite(hmin) and hmin > 0):
        raise InputError("the spacing field's smallest spacing must be a positive length, got "
                         "%r" % hmin)
    if math.isnan(hmax) or hmax < hmin:
        raise InputError("the spacing field's largest spacing %r is below its smallest %r"
                         % (hmax, hmin))
    return hmin, hmax


def _spacing(field, P, hcap):
    h = np.asarray(field.spacing(P), dtype=np.float64).reshape(-1)
    if len(h) != len(P):
        raise InputError("the spacing field returned %d values for %d points" % (len(h), len(P)))
    if not np.all(np.isfinite(h) | (h == np.inf)) or not np.all(h > 0):
        raise InputError("the spacing field returned a spacing that is not a positive length "
                         "(h <= 0 or NaN): check the patterns' spacings")
    return np.minimum(h, hcap)


def _memory_error(what, nbytes, cap):
    raise MemoryLimitError(
        "%s would need about %.3g GB, more than the memory cap of %.3g GB: use a larger spacing, "
        "local patterns for the fine zones, or raise FUZZYMESH_MEMORY_CAP_MB"
        % (what, nbytes / 1e9, cap / 1e9))


# ----------------------------------------------------------------------------------------
# buckets
# ----------------------------------------------------------------------------------------

def _outside_cells(V, T, lo, s, cells, inside=None):
    """Boolean mask of the cubes (integer *cells* of side *s* from *lo*) that no surface
    triangle's bounding box reaches and whose centre is outside the surface: they hold no
    node, and their spacing is never read (C kernel ``fm_cells_touched``, then one ray test
    per free cube, by *inside* (an ``inout.InsideTest`` of V, T) or ``inout.inside``).  None
    when the triangles would cover too many cubes to look up cheaply (large triangles
    against small cubes), or the cubes span too far to key."""
    n = len(cells)
    if not n:
        return np.zeros(0, bool)
    c = np.ascontiguousarray(cells, dtype=np.int64)
    lo = np.ascontiguousarray(lo, dtype=np.float64)
    touched = np.zeros(n, np.uint8)
    eps = 1e-9 * (float(np.abs(V).max()) + s)
    st = _lib().fm_cells_touched(
        native.ptr(V, ctypes.c_double), len(V), native.ptr(T, ctypes.c_int32), len(T),
        native.ptr(lo, ctypes.c_double), float(s), eps, native.ptr(c, ctypes.c_int64), n,
        8 * (n + len(T)), native.ptr(touched, ctypes.c_uint8), native.memory_cap_bytes())
    if st == native.FM_ERR_LIMIT:
        return None
    native.check(st, "cubes reached by the surface")
    out = np.zeros(n, bool)
    free = np.flatnonzero(touched == 0)
    if len(free):
        P = lo + (cells[free] + 0.5) * s
        out[free] = ~(inout.inside(V, T, P) if inside is None else inside(P))
    return out


def _buckets(field, lo_bb, hi_bb, vol, hmin, hmax, margin, lattice, cap, V=None, T=None,
             inside=None):
    """Root grid and octree of buckets with their spacing samples (see module docstring).

    With the surface (V, T), cubes of the octree that lie wholly outside it are neither
    sampled nor split (``_outside_cells``, asking *inside* if given): they hold no node, and
    the kernel is told so (``known_out``).

    Returns (root_lo, S0, root_n, child, samples or None, h_const, est_nodes, known_out or
    None)."""
    ext = hi_bb - lo_bb
    uniform = hmax <= hmin * (1.0 + 1e-12)
    # a spacing larger than half the box changes nothing: at most one node fits
    hcap = hmin if uniform else max(min(hmax, 0.5 * float(ext.max())), hmin)
    # uniform: three lattice steps of h / lattice per bucket side (an FCC packing for
    # lattice = sqrt 2); graded: the octree below splits root cubes of two spacings
    S0 = 3.0 * hmin / lattice if uniform else 2.0 * hcap
    pad = 1e-3 * S0       # any pad > 0: buckets at the super-box border are outside
    n = np.ceil((ext + 2 * pad) / S0)
    nroot = float(np.prod(n))
    if uniform:
        est = DENSITY * vol / hmin ** 3
        need = est * _BYTES_PER_NODE + nroot * 64
        if need > cap:
            _memory_error("%.3g volume nodes at spacing %g" % (est, hmin), need, cap)
    elif nroot * _BYTES_PER_CELL > cap:
        _memory_error("a bucket grid of %.3g cubes" % nroot, nroot * _BYTES_PER_CELL, cap)
    n = n.astype(np.int64)
    lo = 0.5 * (lo_bb + hi_bb) - 0.5 * n * S0
    if uniform:
        nt = int(np.prod(n))
        return (lo, S0, n, np.full(nt, -1, dtype=np.int64), None, hmin, DENSITY * vol / hmin ** 3,
                None)

    bbox_vol = float(np.prod(np.maximum(ext, 1e-300)))
    fill = vol / bbox_vol
    cells = np.indices(n).reshape(3, -1).T.astype(np.int64)
    levels = []          # (split mask, samples) per level
    est_done = 0.0       # estimated nodes in the buckets found so far
    out_part = 0.0       # the part of the bounding box in cubes found outside the surface
    inherited = None     # the samples a level's cubes have from their parents (NaN: none)
    for level in range(_MAX_DEPTH + 1):
        s = S0 / 2.0 ** level
        h = np.full((len(cells), 27), np.nan) if inherited is None else inherited
        outside = _outside_cells(V, T, lo, s, cells, inside) if V is not None else None
        if outside is None:
            outside = np.zeros(len(cells), bool)
        h[outside] = hmin     # never read; small, so that no bound of the octree grows
        todo = np.flatnonzero(~outside)
        for k in range(0, len(todo), _CHUNK):
            # neighbouring cubes share their face and edge samples, and a cube has 8 of its
            # parent's: each distinct lattice point still unknown is evaluated once (about
            # a quarter of the 27 per cube)
            rows = todo[k:k + _CHUNK]
            sub = h[rows]
            need = np.isnan(sub)
            if not need.any():
                continue
            q = (2 * cells[rows, None, :] + _OFF27I[None, :, :]).reshape(-1, 3)[need.ravel()]
            q0 = q - q.min(axis=0)
            if q0.max() < (1 << 21):
                key = (q0[:, 0] << 42) | (q0[:, 1] << 21) | q0[:, 2]
                _, first, inv = np.unique(key, return_index=True, return_inverse=True)
            else:
                _, first, inv = np.unique(q0, axis=0, return_index=True, return_inverse=True)
            P = lo + q[first] * (0.5 * s)
            sub[need] = _spacing(field, P, hcap)[inv.ravel()]
            h[rows] = sub
        # split where the side is over BUCKET_SIDE spacings, but never a cube that lies
        # wholly outside the surface's bounding box (it holds no node)
        c_lo = lo + cells * s
        split = ((s > BUCKET_SIDE * h.min(axis=1)) & np.all(c_lo < hi_bb, axis=1)
                 & np.all(c_lo + s > lo_bb, axis=1) & ~outside)
        if level == _MAX_DEPTH:
            split[:] = False
        # estimated nodes per cube: its part of the bounding box, at the solid's fill ratio
        part = np.prod(np.clip(np.minimum(c_lo + s, hi_bb) - np.maximum(c_lo, lo_bb), 0, None),
                       axis=1)
        hm = h.mean(axis=1)
        dens = part * (fill * DENSITY) / (hm * hm * hm)
        # the solid lies in the rest of the box: its fill ratio there is higher
        out_part += float(part[outside].sum())
        dens[outside] = 0.0
        boost = bbox_vol / max(bbox_vol - out_part, 1e-12 * bbox_vol)
        est_done += float(dens[~split].sum())
        est_all = (est_done + float(dens[split].sum())) * boost
        nsplit = int(np.count_nonzero(split))
        ncells = sum(len(sp) for sp, _, _ in levels) + len(h) + 8 * nsplit
        need = ncells * _BYTES_PER_CELL + est_all * _BYTES_PER_NODE
        if need > cap:
            _memory_error("%.3g nodes in %.3g buckets" % (est_all, ncells), need, cap)
        levels.append((split, h, outside))
        if not nsplit:
            break
        cells = ((2 * cells[split])[:, None, :] + _OFF8[None, :, :]).reshape(-1, 3)
        inherited = np.full((nsplit, 8, 27), np.nan)
        inherited[:, :, _EVEN27] = h[split][:, _FROM_PARENT]
        inherited = inherited.reshape(-1, 27)
    sizes = [len(sp) for sp, _, _ in levels]
    base = np.concatenate([[0], np.cumsum(sizes)])
    child = np.full(int(base[-1]), -1, dtype=np.int64)
    for k, (split, _, _) in enumerate(levels):
        idx = np.flatnonzero(split)
        child[base[k] + idx] = base[k + 1] + 8 * np.arange(len(idx), dtype=np.int64)
    samples = np.ascontiguousarray(np.concatenate([h for _, h, _ in levels]))
    known_out = np.ascontiguousarray(np.concatenate([o for _, _, o in levels]), dtype=np.int8)
    return lo, S0, n, child, samples, 0.0, est_done * boost, known_out


def fill_volume(surface_vertices, surface_triangles, field, fixed_points, fixed_spacing=None,
                ratio=RATIO, margin=MARGIN, lattice=LATTICE, jitter=JITTER, stats=None):
    """Volume nodes strictly inside a closed surface, spaced by *field* (paper, section 3.3).

    surface_vertices (V, 3), surface_triangles (T, 3) int: a closed (watertight) boundary
        triangulation, orientation free.
    field: ``spacing(P) -> (N,)``, ``min_spacing()``, ``max_spacing()`` (core.density).
    fixed_points (F, 3): nodes placed before (vertices, edges, faces); their spacing is
        *fixed_spacing* (scalar or (F,)), or the field's at those points when None.
    ratio: a node is kept when no earlier node is closer than ``ratio * min(h, h_other)``.
    margin: no node closer than ``margin * h`` to the surface.
    lattice: candidates per local spacing along each axis (finer = more regular, slower).
    jitter: moves each candidate by up to this fraction of the lattice step (deterministic).
    stats: an optional dict that receives bucket counts and the number of candidates.

    Returns (K, 3) float64, in bucket order; the same input gives the same output.
    Raises InputError on bad input and MemoryLimitError, before allocating, when the estimated
    node count  DENSITY * integral dV / h^3  does not fit the memory cap.
    """
    V, T = _surface(surface_vertices, surface_triangles)
    ratio = _number(ratio, "ratio", 1e-3, 10.0)
    margin = _number(margin, "margin", 0.0, 10.0)
    lattice = _number(lattice, "lattice", 1.0, 16.0)
    jitter = _number(jitter, "jitter", 0.0, 0.45)
    hmin, hmax = _field_bounds(field)
    if fixed_points is None:
        fixed_points = np.zeros((0, 3))
    F = np.asarray(fixed_points, dtype=np.float64)
    if F.size == 0:
        F = np.zeros((0, 3))
    if F.ndim != 2 or F.shape[1] != 3:
        raise InputError("fixed_points must be an (F, 3) array, got shape %s" % (F.shape,))
    if not np.all(np.isfinite(F)):
        raise InputError("fixed_points has non-finite coordinates (NaN or infinity)")
    F = np.ascontiguousarray(F)
    if fixed_spacing is None:
        HF = _spacing(field, F, np.inf) if len(F) else np.zeros(0)
    else:
        try:
            HF = np.ascontiguousarray(np.broadcast_to(np.asarray(fixed_spacing, dtype=np.float64),
                                                      (len(F),)))
        except ValueError:
            raise InputError("fixed_spacing must be a number or one value per fixed "
                             "point") from None
    if len(HF) and not (np.all(np.isfinite(HF)) and np.all(HF > 0)):
        raise InputError("fixed_spacing must be positive lengths")
    HF = np.ascontiguousarray(HF, dtype=np.float64)
    # one index of the surface's triangles for every IN/OUT question of the fill: the volume
    # estimate, the octree's outside cubes at each level, the kernel's candidates
    with inout.InsideTest(V, T) as test:
        V, T = test.vertices, test.triangles     # the arrays the index points into
        lo_bb, hi_bb = V.min(axis=0), V.max(axis=0)
        cap = native.memory_cap_bytes()
        root_lo, S0, root_n, child, samples, h_const, est, known_out = _buckets(
            field, lo_bb, hi_bb, _volume(V, test), hmin, hmax, margin, lattice, cap, V, T, test)
        lib = _lib()
        root_lo = np.ascontiguousarray(root_lo, dtype=np.float64)
        root_n = np.ascontiguousarray(root_n, dtype=np.int64)
        samples_p = native.ptr(samples, ctypes.c_double) if samples is not None else None
        st4 = np.zeros(4, dtype=np.int64)
        n_out = ctypes.c_int64(0)
        capacity = int(1.3 * est * (RATIO / ratio) ** 3) + 1024
        for _ in range(2):
            out = np.empty((capacity, 3), dtype=np.float64)
            st = lib.fm_fill_volume(
                native.ptr(V, ctypes.c_double), len(V), native.ptr(T, ctypes.c_int32), len(T),
                native.ptr(root_lo, ctypes.c_double), float(S0), native.ptr(root_n, ctypes.c_int64),
                len(child), native.ptr(child, ctypes.c_int64), samples_p, float(h_const),
                None if known_out is None else native.ptr(known_out, ctypes.c_int8),
                test.handle(0),
                native.ptr(F, ctypes.c_double), native.ptr(HF, ctypes.c_double), len(F),
                ratio, margin, lattice, jitter,
                native.ptr(out, ctypes.c_double), capacity, ctypes.byref(n_out),
                native.ptr(st4, ctypes.c_int64), cap)
            native.check(st, "volume node generation")
            if n_out.value <= capacity:
                break
            capacity = n_out.value
    if stats is not None:
        stats.update(buckets=len(child), buckets_inside=int(st4[0]), buckets_outside=int(st4[1]),
                     buckets_boundary=int(st4[2]), candidates=int(st4[3]), estimate=est)
    return out[:n_out.value].copy()
