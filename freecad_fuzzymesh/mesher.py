# SPDX-License-Identifier: LGPL-2.1-or-later
"""The meshing pipeline: Part.Shape + node patterns -> Mesh.

    shape ──► cad.Domain ──► spacing field (fuzzy superposition of the patterns)
          ──► nodes on vertices, edges, faces (cad.domain) and in the volume (core.nodes)
          ──► Delaunay ──► mis-match removal (IN/OUT of element centroids, paper 3.4)
          ──► Laplacian smoothing (paper 3.5) ──► second order on the geometry ──► Mesh
"""
import math
import time

import numpy as np

from .errors import CancelledError, GeometryError, InputError, MeshingError
from .core.density import SpacingField
from .core.mesh import Mesh, TET_EDGES, TET_FACES
from .core import inout, nodes as core_nodes
from .core import native
from . import nodebudget

MAX_NODES_DEFAULT = 20_000_000
VOLUME_LATTICE = 0.5      # volume candidate lattice step, as a fraction of the smallest spacing


def _progress(cb, fraction, text):
    if cb is not None and cb(float(fraction), text) is False:
        raise CancelledError("meshing cancelled during: %s" % text)


def check_solid_shape(shape):
    """The solids of *shape*, or a GeometryError that says what the shape is and what to do."""
    import Part
    if not isinstance(shape, Part.Shape):
        raise InputError("expected a Part.Shape, got %s: pass part_object.Shape"
                         % type(shape).__name__)
    if shape.isNull():
        raise GeometryError("the shape is empty (null): recompute its document object first")
    solids = shape.Solids
    if not solids:
        kind = shape.ShapeType
        if shape.Shells:
            if all(s.isClosed() for s in shape.Shells):
                raise GeometryError(
                    "the shape is a closed %s but not a solid: make a solid of it "
                    "(Part.Solid(shell), or Part workbench > Convert to solid) and mesh that"
                    % kind.lower())
            raise GeometryError(
                "the shape is an open shell (%d free edges), which has no inside to fill with "
                "tetrahedra: mesh it with kind='shell', or close it and make a solid"
                % _free_edge_count(shape))
        if shape.Faces:
            raise GeometryError("the shape has faces but no solid: mesh it with kind='shell'")
        raise GeometryError(
            "the shape is a %s with no faces or solids (%d edges): a solid mesh needs a solid, "
            "e.g. extrude or revolve the wire first" % (kind.lower(), len(shape.Edges)))
    for i, solid in enumerate(solids):
        if any(not sh.isClosed() for sh in solid.Shells) or solid.Volume <= 0:
            raise GeometryError("solid %d is not closed (it is built from an open shell): "
                                "close its boundary, or mesh it with kind='shell'" % (i + 1))
    return solids


def _free_edge_count(shape):
    counts = {}
    for f in shape.Faces:
        for e in f.Edges:
            counts[e.hashCode()] = counts.get(e.hashCode(), 0) + 1
    return sum(1 for c in counts.values() if c == 1)


def bind_patterns(patterns, shape):
    """Each pattern completed from the shape it meshes (``Pattern.bind``: a Hole picked by a
    rim edge takes the whole wall of the hole it bounds)."""
    if patterns is None:
        return patterns
    if not isinstance(patterns, (list, tuple)):
        patterns = [patterns]
    return [p.bind(shape) if hasattr(p, "bind") else p for p in patterns]


def build_field(patterns, gradation=None):
    if patterns is None or (hasattr(patterns, "__len__") and len(patterns) == 0):
        raise InputError("no node pattern given: pass at least [fm.Uniform(spacing=...)]")
    if not isinstance(patterns, (list, tuple)):
        patterns = [patterns]
    cores = []
    for p in patterns:
        if not hasattr(p, "to_core"):
            raise InputError("%r is not a node pattern: use fm.Uniform(spacing=...) and the other "
                             "pattern classes" % (p,))
        cores.append(p.to_core())
    field = SpacingField(cores)
    if gradation is not None:
        from .core import gradation as grad
        field = grad.limit(field, float(gradation))
    return field


def mesh_shape(shape, patterns, kind="solid", order=1, smoothing=5, target_nodes=None,
               quads=False, gradation=None, progress=None, max_nodes=MAX_NODES_DEFAULT):
    """Mesh *shape* with the spacing field of *patterns*; return a :class:`Mesh`.

    kind      "solid" (tetrahedra) or "shell" (triangles, or quads with quads=True)
    order     1 or 2 (mid-side nodes placed on the CAD geometry)
    smoothing Laplacian iterations (paper, section 3.5)
    target_nodes  an int: the spacing field is scaled so that the mesh has about this many
              nodes (solids and shells; within a few per cent)
    progress  callable(fraction, text); returning False cancels (CancelledError)
    """
    if kind not in ("solid", "shell"):
        raise InputError("kind must be 'solid' or 'shell', got %r" % (kind,))
    if order not in (1, 2):
        raise InputError("order must be 1 (linear) or 2 (quadratic), got %r" % (order,))
    if int(smoothing) < 0:
        raise InputError("smoothing must be a number of iterations >= 0, got %r" % (smoothing,))
    if target_nodes is not None and (int(target_nodes) < 4 or int(target_nodes) > max_nodes):
        raise InputError("target_nodes must be between 4 and %d, got %r" % (max_nodes, target_nodes))
    field = build_field(bind_patterns(patterns, shape), gradation)
    if kind == "shell":
        from . import shell
        return shell.mesh_shell(shape, field, order=order, quads=quads, smoothing=smoothing,
                                progress=progress, target_nodes=target_nodes)
    return _mesh_solid(shape, field, order, int(smoothing), target_nodes, progress, max_nodes)


def _mesh_solid(shape, field, order, smoothing, target_nodes, progress, max_nodes, optimise=True):
    from .cad.domain import Domain, VOLUME
    t0 = time.perf_counter()
    stats = {}
    solids = check_solid_shape(shape)
    dom = Domain(shape)
    fmap = {f.hashCode(): i for i, f in enumerate(dom.faces)}
    solid_faces = [sorted({fmap[f.hashCode()] for f in so.Faces if f.hashCode() in fmap})
                   for so in solids]
    nodebudget.check(shape, field, max_nodes, target_nodes)
    bverts = btris = None   # FreeCAD's tessellation: only for the centroid fallback

    attempt = 0
    while True:
        t1 = time.perf_counter()
        _progress(progress, 0.05, "nodes on vertices, edges and faces")
        ns = dom.sample(field)
        stats["t_surface_nodes"] = time.perf_counter() - t1
        t1 = time.perf_counter()
        _progress(progress, 0.15, "surface mesh")
        S, S_face = surface_mesh(dom, ns, solid_faces)
        stats["t_surface_mesh"] = time.perf_counter() - t1
        if S is None and len(solids) > 1:
            raise MeshingError("the surface mesh of the %d solids is not closed, so the solids "
                               "cannot be meshed together: mesh each solid on its own, or use "
                               "a finer spacing" % len(solids))
        # the volume is filled and tested against our own surface mesh when it is closed
        # (its outer part: faces of one solid only)
        if S is not None:
            outer = _outer_faces(solid_faces, len(dom.faces))
            fv, ft = ns.points, S[outer[S_face]]
        else:
            if bverts is None:
                t1 = time.perf_counter()
                bverts, btris = dom.boundary_triangulation()
                stats["t_boundary"] = time.perf_counter() - t1
            fv, ft = bverts, btris
        t1 = time.perf_counter()
        _progress(progress, 0.25, "volume nodes")
        lay = explicit_layout_nodes(field, ns.points, ns.h, fv, ft)
        fixed = np.vstack([ns.points, lay])
        vol = volume_nodes(field, fixed, np.concatenate([ns.h, field.spacing(lay)]), fv, ft)
        vol = np.vstack([lay, vol])
        stats["nodes_layout"] = len(lay)
        stats["t_volume_nodes"] = time.perf_counter() - t1
        n_total = ns.n + len(vol)
        if target_nodes is None or attempt >= 4 or abs(n_total / target_nodes - 1) < 0.02:
            break
        field = field.scaled((n_total / float(target_nodes)) ** (1.0 / 3.0))
        attempt += 1
    points = np.vstack([ns.points, vol])
    kind = np.concatenate([ns.kind, np.full(len(vol), VOLUME, np.int8)])
    entity = np.concatenate([ns.entity, np.full(len(vol), -1, np.int32)])
    stats.update(nodes_vertex=int((ns.kind == 0).sum()), nodes_edge=int((ns.kind == 1).sum()),
                 nodes_face=int((ns.kind == 2).sum()), nodes_volume=len(vol))

    stats["t_delaunay"] = stats["t_mismatch"] = 0.0
    conformed = None
    if S is not None:
        t1 = time.perf_counter()
        _progress(progress, 0.45, "Delaunay and boundary recovery")
        conformed = conform_solid(dom, field, points, kind, entity, S, S_face, stats,
                                  solid_faces)
        if conformed is None and len(solids) > 1:
            raise MeshingError("the boundary of the %d solids could not be recovered in the "
                               "tetrahedra: mesh each solid on its own, or use a finer spacing"
                               % len(solids))
        stats["t_delaunay"] = time.perf_counter() - t1
    stats["conforming"] = conformed is not None
    if conformed is None and bverts is None:
        bverts, btris = dom.boundary_triangulation()
    for attempt in range(0 if conformed is not None else 4):
        t1 = time.perf_counter()
        _progress(progress, 0.45, "Delaunay tetrahedralisation")
        tets = tetrahedralise(points)
        stats["t_delaunay"] += time.perf_counter() - t1

        t1 = time.perf_counter()
        _progress(progress, 0.65, "mis-match element removal")
        keep = remove_mismatch(points, tets, bverts, btris, field)
        keep = peel_boundary_slivers(points, tets, keep, kind != VOLUME)
        keep = repair_nonmanifold_edges(points, tets, keep, kind != VOLUME)
        tets = tets[keep]
        stats["t_mismatch"] += time.perf_counter() - t1
        if not len(tets):
            raise MeshingError("no tetrahedron is inside the shape: the spacing %g is probably too "
                               "coarse for its thinnest part; use a smaller spacing"
                               % field.min_spacing())
        # drop nodes no element uses
        used = np.zeros(len(points), bool)
        used[tets.ravel()] = True
        remap = np.cumsum(used) - 1
        points, kind, entity = points[used], kind[used], entity[used]
        tets = remap[tets].astype(np.int32)

        bfaces = boundary_faces(tets)
        node_faces = _node_face_sets(dom, kind, entity)
        bface_ids = _classify_boundary_faces(bfaces, node_faces)
        points, kind, entity = snap_exposed_nodes(dom, points, tets, bfaces, bface_ids, kind, entity)
        exposed = np.unique(bfaces[kind[bfaces] == VOLUME])
        if not len(exposed) or attempt == 3:
            break
        # volume nodes too close to the boundary: drop them and triangulate again
        drop = np.zeros(len(points), bool)
        drop[exposed] = True
        points, kind, entity = points[~drop], kind[~drop], entity[~drop]
    if conformed is not None:
        points, kind, entity, tets, bfaces, bface_ids, region, S, S_face = conformed
    else:
        region = np.zeros(len(tets), np.int32)
        stats["exposed_volume_nodes"] = int(len(exposed))

    t1 = time.perf_counter()
    _progress(progress, 0.75, "smoothing and sliver removal")
    from .core import smooth, optimize
    fixed_mask = kind != VOLUME
    if smoothing:
        points = smooth.smooth_tets(points, tets, fixed_mask=fixed_mask, iterations=smoothing,
                                    boundary_faces=bfaces)
    if optimise:
        opt = {}
        keep_faces = S if conformed is not None else bfaces
        points, tets, region = optimize.improve(points, tets, boundary_faces=keep_faces,
                                                fixed_mask=fixed_mask, labels=region, stats=opt)
        region = np.asarray(region, np.int32)
        stats["optimize"] = {k: v for k, v in opt.items() if np.isscalar(v)}
        if conformed is None:   # (improve keeps the surface triangles of a conforming mesh)
            bfaces = boundary_faces(tets)
            bface_ids = _classify_boundary_faces(bfaces, node_faces)
    stats["t_smooth"] = time.perf_counter() - t1
    node_groups = {}
    for fi in range(len(dom.faces)):
        ids = np.unique(bfaces[bface_ids == fi])
        node_groups["Face%d" % (fi + 1)] = ids.astype(np.int32)
    stats["nodes_kind"] = kind
    stats["nodes_entity"] = entity

    etype = "tetra4"
    elements = tets
    boundary = bfaces
    if order == 2:
        _progress(progress, 0.85, "second-order nodes on the geometry")
        t1 = time.perf_counter()
        points, elements, boundary = make_second_order(dom, points, tets, bfaces, bface_ids,
                                                       kind, entity, stats=stats)
        etype = "tetra10"
        stats["t_order2"] = time.perf_counter() - t1
    stats["t_total"] = time.perf_counter() - t0
    _progress(progress, 1.0, "done")
    mesh = Mesh(points, elements, etype, boundary=boundary, boundary_face_ids=bface_ids,
                element_groups={"Solid%d" % (k + 1): np.where(region == k)[0].astype(np.int32)
                                for k in range(len(solids))},
                node_groups=node_groups, stats=stats)
    return mesh


def _outer_faces(solid_faces, n_faces):
    """Mask of the faces that belong to one solid only (the outer boundary)."""
    count = np.zeros(n_faces, np.int32)
    for fs in solid_faces:
        count[fs] += 1
    return count == 1


def _match_faces(bf, S, S_face):
    """CAD face ids of the triangles *bf*, looked up among the surface triangles S."""
    from .core import conform
    m = int(max(bf.max(initial=0), S.max(initial=0))) + 2
    skey = conform._face_keys(S, m)
    order = np.argsort(skey)
    sk = skey[order]
    bkey = conform._face_keys(bf, m)
    pos = np.clip(np.searchsorted(sk, bkey), 0, len(sk) - 1)
    ids = S_face[order][pos].astype(np.int32)
    ids[sk[pos] != bkey] = -1
    return ids


def surface_mesh(dom, ns, solid_faces=None):
    """The surface mesh of the shape's faces (cad.facemesh) as (T, 3) triangles with their
    CAD face ids, or (None, None) when the surface of some solid is not closed and manifold."""
    from .cad.facemesh import mesh_faces
    try:
        per_face = mesh_faces(dom, ns)
    except Exception as exc:  # a face the parameter-space mesher cannot take: fall back
        import FreeCAD
        FreeCAD.Console.PrintWarning("FuzzyMesh: surface mesh failed (%s); using the "
                                     "centroid classification\n" % exc)
        return None, None
    tris = [np.asarray(t, np.int32).reshape(-1, 3) for _, t in sorted(per_face.items())]
    fids = [np.full(len(t), fi, np.int32) for fi, t in sorted(per_face.items())]
    if not tris:
        return None, None
    S = np.vstack(tris)
    S_face = np.concatenate(fids)
    for fs in (solid_faces or [list(range(len(dom.faces)))]):
        T = S[np.isin(S_face, fs)]
        e = np.sort(np.concatenate([T[:, [0, 1]], T[:, [1, 2]], T[:, [2, 0]]]), axis=1)
        _, cnt = np.unique(e, axis=0, return_counts=True)
        if not len(T) or (cnt != 2).any():
            return None, None
    return S, S_face


def conform_solid(dom, field, points, kind, entity, S, S_face, stats, solid_faces, rounds=16):
    """Tetrahedra whose boundary is exactly the surface mesh S (core.conform).

    Delaunay of all nodes; while surface triangles are missing, volume nodes that encroach
    on them are removed, or else the longest edge of each missing triangle is split by a node
    on the CAD face (or edge); then the tetrahedra are classified by a flood fill that does
    not cross S.  Returns (points, kind, entity, tets, boundary, boundary_face_ids), or None
    when the surface could not be recovered.
    """
    from .cad.domain import EDGE, FACE, VOLUME
    from .core import conform
    ns_surf = int((kind != VOLUME).sum())
    surf_P, surf_k, surf_e = points[:ns_surf], kind[:ns_surf], entity[:ns_surf]
    vol_P = points[ns_surf:]
    splits = removed = flips = 0
    history = []
    for _ in range(rounds):
        P = np.vstack([surf_P, vol_P])
        tets = tetrahedralise(P)
        tkeys = conform.tet_face_keys(tets, len(P))
        miss = conform.missing_triangles(tets, S, len(P), tkeys)
        if not miss.any():
            break
        history.append(int(miss.sum()))
        if len(history) >= 4 and history[-1] > max(history[-4:-1]):
            # refinement that makes more triangles go missing than it recovers diverges
            stats["conform_failure"] = "surface recovery diverged (%s triangles missing)" % \
                ", ".join(map(str, history))
            return None
        S, nflip = conform.flip_to_match(P, tets, S, S_face, miss, tkeys)
        flips += nflip
        if nflip:
            miss = conform.missing_triangles(tets, S, len(P), tkeys)
            if not miss.any():
                break
        movable = np.zeros(len(P), bool)
        movable[ns_surf:] = True
        enc, blocked = conform.encroaching(P, S[miss], movable, per_triangle=True)
        if len(enc):
            keep = np.ones(len(vol_P), bool)
            keep[enc - len(surf_P)] = False
            vol_P = vol_P[keep]
            removed += len(enc)
        # triangles that no volume node stops: surface nodes do, so refine the surface
        T = S[miss][~blocked]
        if not len(T):
            continue
        L = np.stack([np.linalg.norm(P[T[:, (k + 1) % 3]] - P[T[:, k]], axis=1) for k in range(3)], 1)
        k = L.argmax(axis=1)
        edges = np.stack([T[np.arange(len(T)), k], T[np.arange(len(T)), (k + 1) % 3]], axis=1)
        S, S_face, done = conform.split_edges(S, S_face, edges, n0=len(surf_P))
        if not len(done):
            stats["conform_failure"] = "%d surface triangles missing, no edge to split" % miss.sum()
            return None
        new_P, new_k, new_e = _split_nodes(dom, surf_P, surf_k, surf_e, S, S_face, done)
        surf_P = np.vstack([surf_P, new_P])
        surf_k = np.concatenate([surf_k, new_k])
        surf_e = np.concatenate([surf_e, new_e])
        ns_surf = len(surf_P)
        splits += len(done)
    else:
        stats["conform_failure"] = "%d surface triangles still missing after %d rounds" % (
            miss.sum(), rounds)
        return None
    stats["recovery_splits"] = splits
    stats["recovery_flips"] = flips
    stats["recovery_removed_volume_nodes"] = removed
    outer = _outer_faces(solid_faces, len(dom.faces))
    S_outer = S[outer[S_face]]
    inside = lambda X: inout.inside(P, S_outer, X)  # noqa: E731  (S is watertight: one ray)
    keep = conform.classify(P, tets, S, inside, tkeys)
    tets = tets[keep]
    tkeys = tkeys[keep]
    region = np.zeros(len(tets), np.int32)
    if len(solid_faces) > 1:
        region = conform.regions(P, tets, S, [S[np.isin(S_face, fs)] for fs in solid_faces],
                                 lambda T, X: inout.inside(P, T, X, votes=3))
    kind = np.concatenate([surf_k, np.full(len(vol_P), VOLUME, np.int8)])
    entity = np.concatenate([surf_e, np.full(len(vol_P), -1, np.int32)])
    used = np.zeros(len(P), bool)
    used[tets.ravel()] = True
    used[S.ravel()] = True
    remap = np.cumsum(used) - 1
    P, kind, entity = P[used], kind[used], entity[used]
    tets = remap[tets].astype(np.int32)
    S = remap[S].astype(np.int32)
    # the outer surface triangles, oriented outward as boundary faces of the kept tetrahedra
    # (face keys stay valid: the renumbering keeps the order of the nodes)
    bf = boundary_faces(tets, tkeys, len(used))
    ids = _match_faces(bf, S, S_face)
    if len(bf) != int(outer[S_face].sum()) or (ids < 0).any():
        stats["conform_failure"] = "%d boundary faces of the tetrahedra for %d surface " \
            "triangles (%d not on the surface)" % (len(bf), int(outer[S_face].sum()), (ids < 0).sum())
        return None
    return P, kind, entity, tets, bf, ids, region, S, S_face


def _split_nodes(dom, P, kind, entity, S, S_face, done):
    """New surface nodes at the mid-points of split edges, on the CAD edge or face."""
    from .cad.domain import EDGE, FACE, VERTEX
    a, b = done[:, 0], done[:, 1]
    mid = 0.5 * (P[a] + P[b])
    new_k = np.full(len(done), FACE, np.int8)
    new_e = np.full(len(done), -1, np.int32)
    m = done[:, 2]
    for j in range(len(done)):
        faces = np.unique(S_face[(S == m[j]).any(axis=1)])
        ei = _common_edge(dom, kind[a[j]], entity[a[j]], kind[b[j]], entity[b[j]]) \
            if len(faces) > 1 else -1
        if ei >= 0:
            mid[j] = dom.project_to_edge(ei, mid[j:j + 1])[0]
            new_k[j], new_e[j] = EDGE, ei
        else:
            fi = int(faces[0])
            mid[j] = dom.project_to_face(fi, mid[j:j + 1])[0]
            new_k[j], new_e[j] = FACE, fi
    return mid, new_k, new_e


def _common_edge(dom, ka, ea, kb, eb):
    from .cad.domain import EDGE, VERTEX
    if ka == EDGE:
        return int(ea)
    if kb == EDGE:
        return int(eb)
    if ka == VERTEX and kb == VERTEX:
        for ei, vs in enumerate(dom.edge_vertices):
            if set(vs) == {int(ea), int(eb)}:
                return ei
    return -1


def volume_nodes(field, fixed, hfixed, bverts, btris, stats=None):
    """Interior nodes by the bucketing method (core.nodes.fill_volume, paper section 3.3).

    Lattice candidates make exactly coplanar node quadruples, which an exact Delaunay
    triangulation joins by zero-volume tetrahedra; a perturbation of 1e-3 h (seeded, so the
    mesh is reproducible) breaks those ties without changing the spacing.
    """
    X = core_nodes.fill_volume(bverts, btris, field, fixed, fixed_spacing=hfixed, stats=stats)
    rng = np.random.default_rng(20261213)
    return X + rng.uniform(-1e-3, 1e-3, X.shape) * field.spacing(X)[:, None]


def explicit_layout_nodes(field, fixed, hfixed, bverts, btris):
    """The patterns' explicit layout nodes (rings round a hole, a crack-tip rosette) that win
    the superposition, lie inside the domain and keep clear of the boundary nodes."""
    X = field.explicit_nodes() if hasattr(field, "explicit_nodes") else np.zeros((0, 3))
    if not len(X):
        return X
    X = X[inout.inside(bverts, btris, X, votes=3)]
    if not len(X):
        return X
    keep = core_nodes.accept(X, field.spacing(X), fixed, hfixed, ratio=0.85)
    return X[keep]


def tetrahedralise(points):
    """Delaunay tetrahedra (native Bowyer-Watson kernel, core.delaunay), SMESH-oriented."""
    from .core import delaunay
    tets = delaunay.delaunay_3d(points)
    # the kernel orients det[b-a, c-a, d-a] > 0; SMESH stores the opposite orientation
    return np.ascontiguousarray(tets[:, [0, 2, 1, 3]], dtype=np.int32)


def orient_smesh(points, tets):
    p = points[tets]
    det = np.einsum("ij,ij->i", np.cross(p[:, 1] - p[:, 0], p[:, 2] - p[:, 0]), p[:, 3] - p[:, 0])
    flip = det > 0
    tets = tets.copy()
    tets[flip, 1], tets[flip, 2] = tets[flip, 2].copy(), tets[flip, 1].copy()
    return tets


def remove_mismatch(points, tets, bverts, btris, field):
    """Mask of the tetrahedra to keep: those whose centroid is inside the domain and whose
    volume is not zero.

    The paper's mis-match removal (section 3.4): Delaunay fills the convex hull, so elements
    in indentations and holes are removed by an IN/OUT test of their centroids.
    """
    p = points[tets]
    vol = -np.einsum("ij,ij->i", np.cross(p[:, 1] - p[:, 0], p[:, 2] - p[:, 0]), p[:, 3] - p[:, 0]) / 6
    h = field.spacing(p.mean(axis=1))
    flat = vol <= 1e-12 * h ** 3   # degenerate (coplanar hull nodes); slivers go to optimize
    inside = inout.inside(bverts, btris, p.mean(axis=1), votes=3)
    return inside & ~flat


def boundary_faces(tets, keys=None, n_points=None):
    """Faces used by exactly one tetrahedron, oriented outward (counter-clockwise)."""
    from .core.conform import tet_adjacency
    nb, _, _ = tet_adjacency(tets, keys, n_points)
    return tets[:, TET_FACES][nb < 0].astype(np.int32)


def peel_boundary_slivers(points, all_tets, keep, on_boundary, min_dihedral=12.0, passes=4):
    """Remove flat tetrahedra that lie against the boundary with all four nodes on it.

    Delaunay tetrahedra of surface nodes only are thin wedges between the chordal surface
    and the nodes beneath; removing them keeps every boundary node on the shape and loses
    only the wedge's volume.
    """
    from .core.quality import tet_dihedral_angles
    keep = keep.copy()
    for _ in range(passes):
        idx = np.where(keep)[0]
        tets = all_tets[idx]
        f = tets[:, TET_FACES].reshape(-1, 3)
        key = np.sort(f, axis=1)
        _, inv, cnt = np.unique(key, axis=0, return_inverse=True, return_counts=True)
        exposed = (cnt[inv] == 1).reshape(-1, 4).any(axis=1)
        allb = on_boundary[tets].all(axis=1)
        cand = np.where(exposed & allb)[0]
        if not len(cand):
            break
        dmin = tet_dihedral_angles(points, tets[cand]).min(axis=1)
        drop = cand[dmin < min_dihedral]
        if not len(drop):
            break
        keep[idx[drop]] = False
    return keep


def _edge_key(a, b, m):
    return np.minimum(a, b).astype(np.int64) * m + np.maximum(a, b)


def repair_nonmanifold_edges(points, tets, keep, on_boundary, rounds=8):
    """Make every boundary edge manifold after the centroid test.

    Around an edge where the kept tetrahedra form two separate fans, four boundary faces meet.
    Of the fans of kept and of removed tetrahedra around the edge, the one of least volume
    is flipped (a removed fan put back, or a kept fan removed), preferring fans whose nodes
    all lie on the boundary so no interior node becomes a boundary node.
    """
    from .core.quality import tet_volumes
    keep = keep.copy()
    m = len(points) + 1
    vol = tet_volumes(points, tets)
    flat = 1e-6 * np.median(np.abs(vol)) if len(vol) else 0.0
    te = tets[:, TET_EDGES]                              # (M, 6, 2)
    all_keys = _edge_key(te[..., 0], te[..., 1], m)      # (M, 6)
    for _ in range(rounds):
        kt = tets[keep]
        f = kt[:, TET_FACES].reshape(-1, 3)
        key = np.sort(f, axis=1)
        _, inv, cnt = np.unique(key, axis=0, return_inverse=True, return_counts=True)
        bf = f[cnt[inv] == 1]
        e = np.sort(bf[:, [0, 1, 1, 2, 2, 0]].reshape(-1, 2), axis=1)
        ek, ecnt = np.unique(e[:, 0].astype(np.int64) * m + e[:, 1], return_counts=True)
        bad = ek[ecnt > 2]
        if not len(bad):
            break
        hit = np.isin(all_keys, bad)
        rows, cols = np.nonzero(hit)
        order = np.argsort(all_keys[rows, cols], kind="stable")
        rows = rows[order]
        keys = all_keys[hit][order] if False else all_keys[rows, cols[order]]
        starts = np.flatnonzero(np.r_[True, keys[1:] != keys[:-1]])
        ends = np.r_[starts[1:], len(keys)]
        for s0, s1 in zip(starts, ends):
            ring = rows[s0:s1]
            a, b = divmod(int(keys[s0]), m)
            groups = _fans(tets[ring], a, b, keep[ring])
            best = None
            for members, kept in groups:
                t_ids = ring[members]
                if not kept and (vol[t_ids] <= flat).any():
                    continue
                cost = np.abs(vol[t_ids]).sum()
                safe = on_boundary[tets[t_ids]].all()
                score = (0 if safe else 1, cost)
                if best is None or score < best[0]:
                    best = (score, t_ids, kept)
            if best is not None and len(groups) > 2:
                keep[best[1]] = not best[2]
    return keep


def _fans(ring_tets, a, b, kept):
    """Split the tetrahedra around edge (a, b) into fans: maximal runs of equal keep-state
    joined through their faces that contain the edge."""
    n = len(ring_tets)
    others = [tuple(int(v) for v in t if v != a and v != b) for t in ring_tets]
    parent = list(range(n))

    def find(i):
        while parent[i] != i:
            parent[i] = parent[parent[i]]
            i = parent[i]
        return i
    by_vertex = {}
    for i, (c, d) in enumerate(others):
        for v in (c, d):
            by_vertex.setdefault(v, []).append(i)
    for v, lst in by_vertex.items():
        for i, j in zip(lst, lst[1:]):
            if kept[i] == kept[j]:
                parent[find(i)] = find(j)
    out = {}
    for i in range(n):
        out.setdefault(find(i), []).append(i)
    return [(np.array(v), bool(kept[v[0]])) for v in out.values()]


def snap_exposed_nodes(dom, points, tets, bfaces, bface_ids, kind, entity):
    """Volume nodes that ended on the boundary (where no fan could be flipped safely) are
    moved onto the CAD face of their boundary triangles, unless that inverts an element."""
    from .cad.domain import FACE, VOLUME
    from .core.quality import tet_volumes
    exposed = np.unique(bfaces[kind[bfaces].max(axis=1) == VOLUME])
    exposed = exposed[kind[exposed] == VOLUME]
    if not len(exposed):
        return points, kind, entity
    points, kind, entity = points.copy(), kind.copy(), entity.copy()
    for n in exposed:
        faces = bface_ids[(bfaces == n).any(axis=1)]
        faces = faces[faces >= 0]
        if not len(faces):
            continue
        fi = int(np.bincount(faces).argmax())
        old = points[n].copy()
        points[n] = dom.project_to_face(fi, points[n:n + 1])[0]
        around = tets[(tets == n).any(axis=1)]
        if (tet_volumes(points, around) <= 0).any():
            points[n] = old
        else:
            kind[n], entity[n] = FACE, fi
    return points, kind, entity


def _node_face_sets(dom, kind, entity):
    """For each node, the set of CAD faces it lies on (frozenset), empty for volume nodes."""
    from .cad.domain import VERTEX, EDGE, FACE
    vfaces = [set() for _ in dom.vertices]
    for ei, fs in enumerate(dom.edge_faces):
        for vi in dom.edge_vertices[ei]:
            if vi >= 0:
                vfaces[vi].update(fs)
    out = []
    for k, e in zip(kind, entity):
        if k == FACE:
            out.append(frozenset((int(e),)))
        elif k == EDGE:
            out.append(frozenset(dom.edge_faces[e]))
        elif k == VERTEX:
            out.append(frozenset(vfaces[e]))
        else:
            out.append(frozenset())
    return out


def _classify_boundary_faces(bfaces, node_faces):
    ids = np.full(len(bfaces), -1, np.int32)
    for i, (a, b, c) in enumerate(bfaces):
        common = node_faces[a] & node_faces[b] & node_faces[c]
        if common:
            ids[i] = min(common)
        else:
            # a triangle across a CAD edge (tangent faces): the face most of its nodes are on
            votes = {}
            for n in (a, b, c):
                for f in node_faces[n]:
                    votes[f] = votes.get(f, 0) + 1
            if votes:
                ids[i] = max(sorted(votes), key=votes.get)
    return ids


def make_second_order(dom, points, tets, bfaces, bface_ids, kind, entity, stats=None):
    """tetra10 (and tria6 boundary faces) with mid-side nodes of boundary edges on the CAD
    shape, except where that folds an element: those stay on the straight chord
    (``core.order2.unfold``), counted in ``stats["order2_straightened"]``."""
    import Part
    e = tets[:, TET_EDGES].reshape(-1, 2)
    key = np.sort(e, axis=1).astype(np.int64)
    m = len(points) + 1
    uk, inv = np.unique(key[:, 0] * m + key[:, 1], return_inverse=True)
    uniq = np.stack([uk // m, uk % m], axis=1)
    mids = 0.5 * (points[uniq[:, 0]] + points[uniq[:, 1]])
    # boundary edges, with the CAD faces of the two boundary triangles on each
    be = bfaces[:, [0, 1, 1, 2, 2, 0]].reshape(-1, 2)
    bkey = np.sort(be, axis=1)
    bface_of_edge = np.repeat(bface_ids, 3)
    pos = _row_lookup(uniq, bkey)
    f_lo = np.full(len(uniq), np.iinfo(np.int32).max)
    f_hi = np.full(len(uniq), -1)
    np.minimum.at(f_lo, pos, bface_of_edge)
    np.maximum.at(f_hi, pos, bface_of_edge)
    boundary = f_hi >= 0
    # an edge between two CAD faces lies on the CAD edge they share: project on that edge
    on_edge = np.where(boundary & (f_lo != f_hi))[0]
    edge_of = np.full(len(uniq), -1)
    for j in on_edge:
        a, b = uniq[j]
        ei = _common_edge(dom, kind[a], entity[a], kind[b], entity[b])
        if ei < 0:
            shared = set(dom.face_edges[f_lo[j]]) & set(dom.face_edges[f_hi[j]])
            ei = min(shared) if len(shared) == 1 else -1
        edge_of[j] = ei
    for ei in np.unique(edge_of[edge_of >= 0]):
        sel = np.where(edge_of == ei)[0]
        if not isinstance(dom.edges[ei].Curve, Part.Line):
            mids[sel] = dom.project_to_edge(int(ei), mids[sel])
    on_face = boundary & (edge_of < 0)
    for fi in np.unique(f_hi[on_face]):
        sel = np.where(on_face & (f_hi == fi))[0]
        if not isinstance(dom.faces[fi].Surface, Part.Plane):
            mids[sel] = dom.project_to_face(int(fi), mids[sel])
    n0 = len(points)
    points2 = np.vstack([points, mids])
    tet10 = np.hstack([tets, (n0 + inv.reshape(-1, 6)).astype(np.int32)])
    # curving must not fold an element: straighten the mid-nodes of those it would
    from .core import order2
    points2, moved = order2.unfold(points2, tet10, "tetra10", what="tetrahedron")
    if stats is not None:
        stats["order2_straightened"] = int(len(moved))
    # boundary tria6: mid-nodes of 01 12 20
    bmid = n0 + pos.reshape(-1, 3)
    tria6 = np.hstack([bfaces, bmid]).astype(np.int32)
    return points2, tet10.astype(np.int32), tria6


def _row_lookup(table, rows):
    """Index in *table* (sorted unique rows of 2 ints) of each row of *rows*."""
    m = int(max(table.max(initial=0), rows.max(initial=0))) + 1
    tk = table[:, 0].astype(np.int64) * m + table[:, 1]
    rk = rows[:, 0].astype(np.int64) * m + rows[:, 1]
    idx = np.searchsorted(tk, rk)
    if len(rk) and (idx.max() >= len(tk) or not np.array_equal(tk[idx], rk)):
        raise MeshingError("internal: a boundary edge is not an edge of the tetrahedra")
    return idx
