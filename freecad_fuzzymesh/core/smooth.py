# SPDX-License-Identifier: LGPL-2.1-or-later
"""Laplacian smoothing with guarded moves (paper, section 3.5; C kernel ``smooth.c``).

The paper replaces each node by the mean of its neighbours and repeats a few times.  We
keep that, with two guards that make it safe on any mesh:

* a move is refused when it would invert an element or lower the worst quality among
  the elements around the node (then the half-way point is tried for interior nodes);
* boundary nodes either stay (the default) or slide along their surface: their target is
  the mean of their neighbours *on the boundary*, handed to a caller-supplied projection
  ``project(node_ids, points) -> points`` that puts each point back on the node's CAD face
  or edge (the CAD projection lives in ``cad/``; this module never sees the geometry).

Interior nodes are swept in the kernel, Gauss-Seidel fashion: each node goes to the mean of
the other nodes of its tetrahedra (a neighbour counts once per tetrahedron it shares with
the node) if the guards allow.  Boundary targets are computed for all sliding nodes at once
(vectorised), projected by one callback call per iteration, then accepted or refused one
node at a time against the positions accepted so far, so that two neighbours moving at
once can never fold an element between them.  Cost: O(elements) per iteration.
"""
import ctypes

import numpy as np

from . import native
from .topology import TRIA_EDGES, QUAD_EDGES, unique_edges
from ..errors import InputError


def _lib():
    lib = native.load("smooth")
    P = ctypes.POINTER
    g = lib.fm_node_csr
    g.restype = ctypes.c_int
    g.argtypes = [P(ctypes.c_int32), ctypes.c_int64, ctypes.c_int32, ctypes.c_int64,
                  P(ctypes.c_int64), P(ctypes.c_int32)]
    h = lib.fm_laplace_tets
    h.restype = ctypes.c_int
    h.argtypes = [P(ctypes.c_double), ctypes.c_int64, P(ctypes.c_int32), ctypes.c_int64,
                  P(ctypes.c_int64), P(ctypes.c_int32), P(ctypes.c_int32), ctypes.c_int64,
                  ctypes.c_int32, P(ctypes.c_int64), ctypes.c_int64]
    f = lib.fm_guarded_moves
    f.restype = ctypes.c_int
    f.argtypes = [P(ctypes.c_double), ctypes.c_int64, P(ctypes.c_int32), ctypes.c_int64,
                  ctypes.c_int32, P(ctypes.c_double), P(ctypes.c_int64), P(ctypes.c_int32),
                  P(ctypes.c_int32), ctypes.c_int64, P(ctypes.c_double), ctypes.c_int32,
                  P(ctypes.c_int8)]
    return lib


def node_element_csr(elems, n):
    """(start, items): the elements around each node, as CSR arrays (int64, int32)."""
    e = native.as_i32(elems)
    start = np.zeros(n + 1, dtype=np.int64)
    items = np.zeros(e.size, dtype=np.int32)
    st = _lib().fm_node_csr(native.ptr(e, ctypes.c_int32), len(e), e.shape[1], n,
                            native.ptr(start, ctypes.c_int64), native.ptr(items, ctypes.c_int32))
    native.check(st, "node-element lists")
    return start, items


def _neighbour_mean(x, edges, n):
    """Mean of the edge neighbours of every node (NaN where a node has none)."""
    deg = np.bincount(edges.ravel(), minlength=n).astype(np.float64)
    acc = np.zeros((n, 3))
    for c in range(3):
        acc[:, c] = (np.bincount(edges[:, 0], weights=x[edges[:, 1], c], minlength=n)
                     + np.bincount(edges[:, 1], weights=x[edges[:, 0], c], minlength=n))
    with np.errstate(invalid="ignore", divide="ignore"):
        return acc / deg[:, None]


def hull_faces(tets):
    """Faces of a tet mesh that belong to one tetrahedron only (outward SMESH order):
    ``conform.boundary_faces``."""
    from .conform import boundary_faces
    return boundary_faces(tets)


def _project(project, ids, pts):
    out = np.asarray(project(ids, pts), dtype=np.float64)
    if out.shape != pts.shape:
        raise InputError("project(node_ids, points) must return an array of shape %s, got %s"
                         % (pts.shape, out.shape))
    return out


def _run(lib, x, el, k, normals, csr, ids, targets, halfway):
    ids = np.ascontiguousarray(ids, dtype=np.int32)
    tg = np.ascontiguousarray(targets, dtype=np.float64)
    acc = np.zeros(len(ids), dtype=np.int8)
    if not len(ids):
        return 0
    st = lib.fm_guarded_moves(
        native.ptr(x, ctypes.c_double), len(x), native.ptr(el, ctypes.c_int32), len(el), k,
        None if normals is None else native.ptr(normals, ctypes.c_double),
        native.ptr(csr[0], ctypes.c_int64), native.ptr(csr[1], ctypes.c_int32),
        native.ptr(ids, ctypes.c_int32), len(ids), native.ptr(tg, ctypes.c_double),
        int(halfway), native.ptr(acc, ctypes.c_int8))
    native.check(st, "guarded smoothing moves")
    return int((acc > 0).sum())


def smooth_tets(nodes, tets, fixed_mask=None, iterations=5, project=None, boundary_mask=None,
                boundary_faces=None, stats=None):
    """Laplacian smoothing of a tetrahedral mesh; returns the new (N, 3) node array.

    nodes          (N, 3); not modified
    tets           (M, 4) int32, SMESH-oriented
    fixed_mask     (N,) bool: nodes that never move (CAD vertices, edge nodes...)
    iterations     Laplacian sweeps (the pipeline's ``smoothing=``)
    project        None: boundary nodes stay.  Otherwise ``project(ids, points)`` returns
                   the points moved onto the surface (or edge) that node ``ids[i]`` lies on,
                   and boundary nodes slide along it.
    boundary_mask  (N,) bool: the boundary nodes (default: the nodes of the hull faces)
    boundary_faces (F, 3) surface triangles, whose edges define the neighbours of boundary
                   nodes (default: the hull faces)
    stats          optional dict: moves accepted per iteration (interior, boundary)
    """
    x = np.array(nodes, dtype=np.float64, copy=True).reshape(-1, 3)
    t = native.as_i32(tets, 4)
    n = len(x)
    if len(t) and (t.min() < 0 or t.max() >= n):
        raise InputError("tets refer to nodes that do not exist")
    if iterations <= 0 or not len(t):
        return x
    fixed = np.zeros(n, bool) if fixed_mask is None else np.asarray(fixed_mask, bool).copy()
    if fixed.shape != (n,):
        raise InputError("fixed_mask must have one entry per node")
    if boundary_faces is None:
        bf = hull_faces(t)
    else:
        bf = native.as_i32(boundary_faces)[:, :3]
    if boundary_mask is None:
        bmask = np.zeros(n, bool)
        bmask[bf.ravel()] = True
    else:
        bmask = np.asarray(boundary_mask, bool)
    used = np.zeros(n, bool)
    used[t.ravel()] = True
    inner = np.flatnonzero(used & ~bmask & ~fixed).astype(np.int32)
    outer = np.flatnonzero(used & bmask & ~fixed).astype(np.int32) if project is not None else None
    csr = node_element_csr(t, n)
    lib = _lib()
    log = []
    if outer is None or not len(outer):
        # interior nodes only: every sweep in the kernel
        moves = np.zeros(int(iterations), dtype=np.int64)
        st = lib.fm_laplace_tets(native.ptr(x, ctypes.c_double), n, native.ptr(t, ctypes.c_int32),
                                 len(t), native.ptr(csr[0], ctypes.c_int64),
                                 native.ptr(csr[1], ctypes.c_int32), native.ptr(inner, ctypes.c_int32),
                                 len(inner), int(iterations), native.ptr(moves, ctypes.c_int64),
                                 native.memory_cap_bytes())
        native.check(st, "Laplacian smoothing")
        log = [(int(m), 0) for m in moves]
    else:
        sedges = unique_edges(bf, TRIA_EDGES)[0]
        one = np.zeros(1, dtype=np.int64)
        for _ in range(int(iterations)):
            st = lib.fm_laplace_tets(native.ptr(x, ctypes.c_double), n,
                                     native.ptr(t, ctypes.c_int32), len(t),
                                     native.ptr(csr[0], ctypes.c_int64),
                                     native.ptr(csr[1], ctypes.c_int32),
                                     native.ptr(inner, ctypes.c_int32), len(inner), 1,
                                     native.ptr(one, ctypes.c_int64), native.memory_cap_bytes())
            native.check(st, "Laplacian smoothing")
            sg = _neighbour_mean(x, sedges, n)[outer]
            ok = np.isfinite(sg).all(axis=1)
            ids = outer[ok]
            mo = 0
            if len(ids):
                mo = _run(lib, x, t, 4, None, csr, ids, _project(project, ids, sg[ok]), False)
            log.append((int(one[0]), mo))
    if stats is not None:
        stats["moves"] = log
    return x


def smooth_surface(nodes, elems, fixed_mask=None, iterations=5, project=None, stats=None):
    """Laplacian smoothing of a triangle (M, 3) or quad (M, 4) surface mesh.

    Nodes on free edges (the border of the meshed faces) and fixed nodes stay.  With
    *project* (see :func:`smooth_tets`) every moved node is put back on its surface; without
    it the nodes move in space, which suits planar faces only.  A move is refused when it
    folds an element (against its normal before the iteration) or lowers the worst
    element's quality around the node.
    """
    x = np.array(nodes, dtype=np.float64, copy=True).reshape(-1, 3)
    e = native.as_i32(elems)
    if e.ndim != 2 or e.shape[1] not in (3, 4):
        raise InputError("elems must be an (M, 3) or (M, 4) array, got shape %s" % (e.shape,))
    n = len(x)
    if len(e) and (e.min() < 0 or e.max() >= n):
        raise InputError("elements refer to nodes that do not exist")
    if iterations <= 0 or not len(e):
        return x
    k = e.shape[1]
    pairs = TRIA_EDGES if k == 3 else QUAD_EDGES
    all_e = np.concatenate([e[:, list(p)] for p in pairs])
    key = np.sort(all_e, axis=1)
    uniq, cnt = np.unique(key, axis=0, return_counts=True)
    fixed = np.zeros(n, bool) if fixed_mask is None else np.asarray(fixed_mask, bool).copy()
    fixed[uniq[cnt == 1].ravel()] = True
    used = np.zeros(n, bool)
    used[e.ravel()] = True
    ids = np.flatnonzero(used & ~fixed).astype(np.int32)
    csr = node_element_csr(e, n)
    lib = _lib()
    from .quality import surface_normals
    log = []
    for _ in range(int(iterations)):
        normals = np.ascontiguousarray(surface_normals(x, e))
        tg = _neighbour_mean(x, uniq, n)[ids]
        if project is not None:
            tg = _project(project, ids, tg)
        log.append(_run(lib, x, e, k, normals, csr, ids, tg, project is None))
    if stats is not None:
        stats["moves"] = log
    return x
