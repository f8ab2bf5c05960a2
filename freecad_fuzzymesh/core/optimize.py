# SPDX-License-Identifier: LGPL-2.1-or-later
"""Sliver removal: topological flips and quality-driven smoothing (C kernel ``optimize.c``).

Delaunay meshes of well-spaced nodes hold slivers: four nearly co-circular nodes whose
tetrahedron is flat although every edge has the right length.  Smoothing alone cannot
remove them (the nodes are already where they should be); changing the connectivity
can.  :func:`improve` works on the tetrahedra whose smallest dihedral sine is under a
limit, worst first, and per pass

1. removes one of its edges (the 3-2 and 4-4 flips are edge removals with rings of three
   and four tetrahedra; rings up to seven are tried, each re-triangulated optimally), or
   flips one of its faces 2-3, whichever first makes the worst element of the cavity
   better;
2. moves the free vertices of the elements still bad: to the Laplacian position (paper,
   section 3.5), then along the quality gradient of the worst element around the vertex,
   keeping a move only when that worst element gets better ("smart" smoothing).

Boundary faces (and any internal interface the caller lists) are never flipped and their
vertices never move, so the surface triangulation comes out exactly as it went in; fixed
nodes stay put; no element is ever inverted.  Each pass costs O(elements).

The driving quality is min_e sin(theta_e) / sin(70.53 deg) over the six dihedral angles
theta_e, which penalises small and large dihedral angles alike.
"""
import ctypes
import math

import numpy as np

from . import native
from ..errors import InputError

SIN_REGULAR = 2.0 * math.sqrt(2.0) / 3.0


def _lib():
    lib = native.load("optimize")
    f = lib.fm_improve
    f.restype = ctypes.c_int
    P = ctypes.POINTER
    f.argtypes = [P(ctypes.c_double), ctypes.c_int64, P(ctypes.c_int32), P(ctypes.c_int64),
                  ctypes.c_int64, P(ctypes.c_int32), P(ctypes.c_int32), ctypes.c_int64,
                  P(ctypes.c_int8), P(ctypes.c_int8), ctypes.c_double, ctypes.c_int32,
                  ctypes.c_int32, P(ctypes.c_int64), P(ctypes.c_int32), P(ctypes.c_int32),
                  P(ctypes.c_double), ctypes.c_int64]
    q = lib.fm_tet_qualities
    q.restype = ctypes.c_int
    q.argtypes = [P(ctypes.c_double), ctypes.c_int64, P(ctypes.c_int32), ctypes.c_int64,
                  P(ctypes.c_double)]
    return lib


def quality_limit(angle_deg):
    """The scaled dihedral sine of an element whose worst dihedral angle is *angle_deg*."""
    return math.sin(math.radians(angle_deg)) / SIN_REGULAR


def qualities(nodes, tets):
    """(M,) the driving quality of each element (module doc): its smallest dihedral sine
    over the regular tetrahedron's, 0 for a flat element, -1 for an inverted one."""
    x = native.as_f64(np.asarray(nodes, dtype=np.float64).reshape(-1, 3), 3)
    t = native.as_i32(np.asarray(tets)[:, :4])
    out = np.empty(len(t))
    native.check(_lib().fm_tet_qualities(native.ptr(x, ctypes.c_double), len(x),
                                         native.ptr(t, ctypes.c_int32), len(t),
                                         native.ptr(out, ctypes.c_double)),
                 "qualities of %d tetrahedra" % len(t))
    return out


def _node_flags(mask, n, name):
    """(n,) int8 of a per-node bool mask for the kernel, or None for None."""
    if mask is None:
        return None
    out = np.ascontiguousarray(np.asarray(mask, dtype=bool).astype(np.int8))
    if out.shape != (n,):
        raise InputError("%s must have one entry per node" % name)
    return out


def improve(nodes, tets, boundary_faces=None, fixed_mask=None, target_min_dihedral=18.0,
            max_passes=4, work_dihedral=30.0, labels=None, flips=True, smoothing=True,
            stats=None, focus_mask=None, topology=None, neighbours=None):
    """Flip and smooth a tetrahedral mesh until its slivers are gone (see module doc).

    nodes          (N, 3) float64; not modified (a moved copy is returned)
    tets           (M, 4) int32, SMESH-oriented (positive ``quality.tet_volumes``); flat or
                   inverted elements are accepted, scored <= 0 and worked on first
    boundary_faces (F, 3) int32 triangles that must remain faces of the mesh (the surface
                   mesh, internal interfaces); their nodes never move.  Hull faces of the
                   mesh are kept and their nodes frozen whether listed or not.
    fixed_mask     (N,) bool, nodes that must not move (CAD vertices, edges...)
    target_min_dihedral  the angle the worst element should reach; the work limit below is
                   never set under it
    work_dihedral  elements whose worst dihedral angle (or 180 - the largest) is under this
                   are worked on: it sets how far the low tail is pushed (the 1st percentile
                   ends about there) and the cost.  Over the corpus solids at diag / 25: 30
                   degrees gives 1st percentiles of median 30.2 (5th percentile 28.8) in
                   7.3 s of the smoothing stage; 33 degrees 31.0 (28.9) in 9.9 s
    max_passes     passes over the elements under the limit; a pass that changes nothing
                   ends the run
    labels         optional (M,) int labels (regions); flips never mix two labels, and the
                   labels of the returned tetrahedra are returned as a third value
    flips, smoothing  switch either part off (tests, studies)
    focus_mask     (N,) bool or None: only the elements with a node flagged are worked on
                   (the run after a few new nodes: the rest was optimised already)
    stats          optional dict, filled with passes / edge_removals / flips23 / moves /
                   left (elements still under the work limit) / cpu_flips / cpu_smoothing /
                   cpu_adjacency (CPU seconds of the kernel's stages)
    topology       optional dict, filled with the kernel's view of the returned mesh, for a
                   caller that works on it next (``core.steiner``): "neighbours" (M, 4)
                   int32, the element across the face opposite each vertex (-1: none);
                   "quality" (M,), as :func:`qualities`
    neighbours     optional (M, 4) int32 of *tets*, in that form (a classification has them):
                   checked, not found again; InputError when they are not the tets'

    Returns (nodes, tets) or (nodes, tets, labels).
    """
    x = np.array(nodes, dtype=np.float64, copy=True).reshape(-1, 3)
    t_in = native.as_i32(tets)
    if t_in.ndim != 2 or t_in.shape[1] != 4:
        raise InputError("tets must be an (M, 4) array, got shape %s" % (t_in.shape,))
    nt = len(t_in)
    if nt and (t_in.min() < 0 or t_in.max() >= len(x)):
        raise InputError("tets refer to nodes that do not exist")
    cap = nt + nt // 4 + 1024
    t = np.zeros((cap, 4), dtype=np.int32)
    t[:nt] = t_in
    if boundary_faces is None or len(boundary_faces) == 0:
        cons = np.zeros((0, 3), dtype=np.int32)
    else:
        cons = native.as_i32(boundary_faces)[:, :3].copy()
    if len(cons) and (cons.min() < 0 or cons.max() >= len(x)):
        raise InputError("boundary_faces refer to nodes that do not exist")
    fixed = _node_flags(fixed_mask, len(x), "fixed_mask")
    foc = _node_flags(focus_mask, len(x), "focus_mask")
    lab = None
    if labels is not None:
        lab = np.zeros(cap, dtype=np.int32)
        lab[:nt] = np.asarray(labels, dtype=np.int32)
    limit = quality_limit(max(float(work_dihedral), float(target_min_dihedral)))
    nt_io = ctypes.c_int64(nt)
    st = np.zeros(8, dtype=np.int64)
    nin = None
    if neighbours is not None:
        nin = native.as_i32(neighbours)
        if nin.shape != (nt, 4):
            raise InputError("improve: neighbours must be an (M, 4) array of the tets")
    want = topology is not None
    nei = np.empty((cap, 4), np.int32) if want else None
    qo = np.empty(cap) if want else None
    status = _lib().fm_improve(
        native.ptr(x, ctypes.c_double), len(x), native.ptr(t, ctypes.c_int32),
        ctypes.byref(nt_io), cap,
        None if lab is None else native.ptr(lab, ctypes.c_int32),
        native.ptr(cons, ctypes.c_int32), len(cons),
        None if fixed is None else native.ptr(fixed, ctypes.c_int8),
        None if foc is None else native.ptr(foc, ctypes.c_int8), limit, int(max_passes),
        int(bool(flips)) | 2 * int(bool(smoothing)),
        native.ptr(st, ctypes.c_int64),
        None if nin is None else native.ptr(nin, ctypes.c_int32),
        None if nei is None else native.ptr(nei, ctypes.c_int32),
        None if qo is None else native.ptr(qo, ctypes.c_double), native.memory_cap_bytes())
    if status == native.FM_ERR_ARG and nin is not None:
        raise InputError("improve: the neighbours given are not those of the tets (each must "
                         "hold the face and name the element back), or non-finite coordinates")
    if status == native.FM_ERR_ARG:
        raise InputError("improve: the mesh has a face shared by more than two tetrahedra or "
                         "non-finite coordinates; it must be a manifold tetrahedral mesh")
    native.check(status, "mesh optimisation")
    if stats is not None:
        stats.update(passes=int(st[0]), edge_removals=int(st[1]), flips23=int(st[2]),
                     moves=int(st[3]), left=int(st[4]), cpu_flips=st[5] * 1e-6,
                     cpu_smoothing=st[6] * 1e-6, cpu_adjacency=st[7] * 1e-6)
    out = t[:nt_io.value].copy()
    if want:
        m = nt_io.value
        topology.update(neighbours=nei[:m].copy(), quality=qo[:m].copy())
    if lab is not None:
        return x, out, lab[:nt_io.value].copy()
    return x, out
