# SPDX-License-Identifier: LGPL-2.1-or-later
"""The solid pipeline (kind="solid"), and ``mesh_shape``, the entry point of both.

``mesh_solid`` is the driver; each line of it is one stage, each stage a function with a
docstring of what it takes and gives, over one ``pipeline.MeshState``:

    field           pipeline.field_stage: fuzzy superposition of the patterns and the
                    geometry's pattern (core.density)
    boundary nodes  cad.domain.Domain.sample: vertices, edges, faces (paper 3.3)
    surface mesh    surface_mesh: every face in its (u, v) domain from the shared edge nodes
                    (cad.facemesh), closed and manifold per solid
    volume nodes    fill_volume: layout nodes, then bucketing inside that surface (core.nodes)
    Delaunay, recovery, classification
                    conform_solid: tetrahedra of all nodes, missing surface triangles
                    recovered, elements kept by a flood fill that does not cross the surface
                    (the paper's mis-match removal, 3.4, made exact: core.conform)
    smoothing and optimisation
                    smooth_and_optimize (paper 3.5; core.smooth, core.optimize),
                    split_slivers (core.steiner, then core.optimize again), remove_caps
    second order    make_second_order: mid-side nodes on the geometry
    result          check_solid_mesh, groups, ``fem.femmesh.Mesh``

The boundary of the result is exactly the surface mesh.  A stage that cannot do its job
raises MeshingError naming the solid and the face or edge; no stage hands its work to
another method behind the caller's back.  Progress, cancel and the stage timings
(``stats["t_*"]``) are the driver's (``pipeline.Run``).
"""
import time

import numpy as np

from . import nodebudget
from .core import inout, nodes as core_nodes
from .core.topology import EDGE, FACE, TET_EDGES, TET_VERTEX_FACE, VERTEX, VOLUME, unique_edges
from .errors import GeometryError, InputError, MeshingError
from .fem.femmesh import Mesh
from .pipeline import (MAX_NODES_DEFAULT, MeshState, Run, bind_patterns,  # noqa: F401
                       build_field, drop_unused_nodes, feature_stats, field_stage,
                       with_feature_size)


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
        stype = shape.ShapeType
        if shape.Shells:
            if all(s.isClosed() for s in shape.Shells):
                raise GeometryError(
                    "the shape is a closed %s but not a solid: make a solid of it "
                    "(Part.Solid(shell), or Part workbench > Convert to solid) and mesh that"
                    % stype.lower())
            raise GeometryError(
                "the shape is an open shell (%d free edges), which has no inside to fill with "
                "tetrahedra: mesh it with kind='shell', or close it and make a solid"
                % _free_edge_count(shape))
        if shape.Faces:
            raise GeometryError("the shape has faces but no solid: mesh it with kind='shell'")
        raise GeometryError(
            "the shape is a %s with no faces or solids (%d edges): a solid mesh needs a solid, "
            "e.g. extrude or revolve the wire first" % (stype.lower(), len(shape.Edges)))
    for i, solid in enumerate(solids):
        if any(not sh.isClosed() for sh in solid.Shells):
            raise GeometryError("solid %d is not closed (it is built from an open shell): "
                                "close its boundary, or mesh it with kind='shell'" % (i + 1))
    return solids


def _free_edge_count(shape):
    counts = {}
    for f in shape.Faces:
        for e in f.Edges:
            counts[e.hashCode()] = counts.get(e.hashCode(), 0) + 1
    return sum(1 for c in counts.values() if c == 1)


def mesh_shape(shape, patterns, kind="solid", order=1, smoothing=5, target_nodes=None,
               quads=False, gradation=None, progress=None, max_nodes=MAX_NODES_DEFAULT,
               feature_size=True):
    """Mesh *shape* with the spacing field of *patterns*; return a :class:`Mesh`.

    kind      "solid" (tetrahedra) or "shell" (triangles, or quads with quads=True)
    order     1 or 2 (mid-side nodes placed on the CAD geometry)
    smoothing Laplacian iterations (paper, section 3.5)
    target_nodes  an int: the spacing field is scaled so that the mesh has about this many
              nodes (solids and shells; within a few per cent)
    progress  callable(fraction, text); returning False cancels (CancelledError)
    feature_size  the geometry's pattern (``patterns.FeatureSize``): True adds the default
              one unless *patterns* holds one, a FeatureSize(...) adds that one, False none
    """
    if kind not in ("solid", "shell"):
        raise InputError("kind must be 'solid' or 'shell', got %r" % (kind,))
    if order not in (1, 2):
        raise InputError("order must be 1 (linear) or 2 (quadratic), got %r" % (order,))
    if int(smoothing) < 0:
        raise InputError("smoothing must be a number of iterations >= 0, got %r" % (smoothing,))
    if target_nodes is not None and (int(target_nodes) < 4 or int(target_nodes) > max_nodes):
        raise InputError("target_nodes must be between 4 and %d, got %r" % (max_nodes, target_nodes))
    if kind == "shell":
        from . import shell
        return shell.mesh_shell(shape, bind_patterns(patterns, shape), order=order, quads=quads,
                                smoothing=smoothing, progress=progress, target_nodes=target_nodes,
                                gradation=gradation, feature_size=feature_size)
    if feature_size is not False and feature_size is not None:
        check_solid_shape(shape)          # say what is wrong with the shape before measuring it
    run = Run(progress)
    field, t_field = field_stage(run, bind_patterns(patterns, shape), shape, gradation,
                                 feature_size, "solid")
    mesh = mesh_solid(shape, field, order, int(smoothing), target_nodes, run, max_nodes)
    feature_stats(mesh.stats, field, t_field)
    return mesh


def mesh_solid(shape, field, order, smoothing, target_nodes, run, max_nodes):
    """The solid driver: tetrahedra whose boundary is exactly the surface mesh of the
    shape's faces, or a MeshingError that names the solid and the face or edge where a stage
    failed.  *field* is the spacing field (stage 1, ``pipeline.field_stage``), *run* the
    ``pipeline.Run`` (progress, cancel, timings into ``run.stats``)."""
    from .cad.domain import Domain
    t0 = time.perf_counter()
    stats = run.stats
    solids = check_solid_shape(shape)
    dom = Domain(shape)
    fmap = {f.hashCode(): i for i, f in enumerate(dom.faces)}
    solid_faces = [sorted({fmap[f.hashCode()] for f in so.Faces if f.hashCode() in fmap})
                   for so in solids]
    nodebudget.check(shape, field, max_nodes, target_nodes)

    for attempt in range(5):             # target_nodes: rescale the field, at most 4 times
        with run.stage(0.05, "nodes on vertices, edges and faces", "t_surface_nodes"):
            ns = dom.sample(field)
        with run.stage(0.15, "surface mesh", "t_surface_mesh"):
            S, S_face = surface_mesh(dom, ns, solid_faces)
        with run.stage(0.25, "volume nodes", "t_volume_nodes"):
            vol = fill_volume(dom, field, ns, S, S_face, solid_faces, stats)
        n_total = ns.n + len(vol)
        if target_nodes is None or attempt >= 4 or abs(n_total / target_nodes - 1) < 0.02:
            break
        field = field.scaled((n_total / float(target_nodes)) ** (1.0 / 3.0))
    st = MeshState.of_nodes(ns, vol, stats)
    st.surface, st.surface_face = S, S_face
    stats.update(nodes_vertex=int((ns.on == VERTEX).sum()),
                 nodes_edge=int((ns.on == EDGE).sum()),
                 nodes_face=int((ns.on == FACE).sum()), nodes_volume=len(vol))

    with run.stage(0.45, "Delaunay and boundary recovery", "t_delaunay"):
        conform_solid(dom, st, solid_faces)
    stats["conforming"] = True
    with run.stage(0.75, "smoothing and sliver removal", "t_smooth"):
        smooth_and_optimize(st, smoothing)
    with run.stage(0.8, "slivers split by interior nodes", "t_steiner"):
        split_slivers(st)
    if len(solid_faces) == 1:
        # (several solids: a cap may touch an interface face, which the check below guards)
        remove_caps(dom, st)
    check_solid_mesh(dom, st.points, st.elements, st.boundary, st.region, solids, solid_faces,
                     st.surface, st.surface_face)
    for fi in range(len(dom.faces)):
        ids = np.unique(st.boundary[st.boundary_face_ids == fi])
        st.node_groups["Face%d" % (fi + 1)] = ids.astype(np.int32)
    st.element_groups = {"Solid%d" % (k + 1): np.where(st.region == k)[0].astype(np.int32)
                         for k in range(len(solids))}
    stats["nodes_kind"] = st.on
    stats["nodes_entity"] = st.entity
    etype = "tetra4"
    if order == 2:
        with run.stage(0.85, "second-order nodes on the geometry", "t_order2"):
            st.points, st.elements, st.boundary = make_second_order(
                dom, st.points, st.elements, st.boundary, st.boundary_face_ids, st.on,
                st.entity, stats=stats)
        etype = "tetra10"
    stats["t_total"] = time.perf_counter() - t0
    run.report(1.0, "done")
    return Mesh(st.points, st.elements, etype, boundary=st.boundary,
                boundary_face_ids=st.boundary_face_ids, element_groups=st.element_groups,
                node_groups=st.node_groups, stats=stats)


def fill_volume(dom, field, ns, S, S_face, solid_faces, stats):
    """Stage: the volume nodes (K, 3) inside the closed surface mesh (S, S_face) of the
    nodes *ns*: the patterns' layout nodes that win, then the bucketing fill (paper 3.3).
    The volume is filled and tested against the outer part of the surface mesh, the faces
    of one solid only."""
    outer = _outer_faces(solid_faces, len(dom.faces))
    fv, ft = ns.points, S[outer[S_face]]
    lay = explicit_layout_nodes(field, ns.points, ns.h, fv, ft)
    fixed = np.vstack([ns.points, lay])
    vol = volume_nodes(field, fixed, np.concatenate([ns.h, field.spacing(lay)]), fv, ft)
    stats["nodes_layout"] = len(lay)
    return np.vstack([lay, vol])


def smooth_and_optimize(st, smoothing):
    """Stage: Laplacian smoothing of the volume nodes (paper 3.5; nodes on the CAD shape
    fixed, the boundary faces kept), then sliver removal by flips and smart smoothing
    (core.optimize) that keeps the surface triangles ``st.surface``; updates *st* (points,
    elements, region) and ``st.stats["optimize"]``."""
    from .core import smooth, optimize
    fixed_mask = st.fixed
    if smoothing:
        st.points = smooth.smooth_tets(st.points, st.elements, fixed_mask=fixed_mask,
                                       iterations=smoothing, boundary_faces=st.boundary)
    opt, topo = {}, {}
    known = st.topology.get("neighbours") if st.topology else None
    st.points, st.elements, region = optimize.improve(
        st.points, st.elements, boundary_faces=st.surface, fixed_mask=fixed_mask, labels=st.region,
        stats=opt, topology=topo, neighbours=known)
    st.region = np.asarray(region, np.int32)
    st.topology = topo
    st.stats["optimize"] = {k: v for k, v in opt.items() if np.isscalar(v)}


FOCUS_ELEMENTS = 100_000   # split_slivers: from this many elements the second run is focused


def split_slivers(st):
    """Stage: the slivers the optimiser leaves (worst dihedral angle under
    ``core.steiner.WORST_DIHEDRAL``, typically four boundary nodes in one plane across a thin
    wall) each get a new interior node where its Delaunay cavity allows (core.steiner); the
    optimiser then runs again, so the new nodes are smoothed like the other volume nodes.
    Updates *st* (points, on, entity, elements, region) and ``st.stats["steiner_nodes"]``,
    ``st.stats["steiner_tried"]``."""
    from .core import optimize, steiner
    st.points, st.elements, region, added = steiner.split_slivers(
        st.points, st.elements, st.surface, labels=st.region, stats=st.stats,
        topology=st.topology)
    st.topology = None
    st.region = np.asarray(region, np.int32)
    if not added:
        return
    st.on = np.concatenate([st.on, np.full(added, VOLUME, np.int8)])
    st.entity = np.concatenate([st.entity, np.full(added, -1, np.int32)])
    # the rest of the mesh was optimised already.  In a large mesh only the elements
    # around the new nodes (a vertex of an element of a new node) are worked on: a second
    # full run would retry every element the first left under its limit, a second's work
    # for a few new nodes; a smaller mesh gets the full run, whose further passes over the
    # rest lift its low tail (gmsh_part's 1st percentile: 25.5 degrees with it, 23.5 without)
    n = len(st.points)

    def nodes_of(rows):
        mask = np.zeros(n, bool)
        mask[st.elements[rows].ravel()] = True
        return mask

    if len(st.elements) < FOCUS_ELEMENTS:
        near, sub = None, np.ones(len(st.elements), bool)
        inside = np.ones(len(st.surface), bool)
    else:
        # the optimiser gets the elements round the new nodes and one more layer of
        # elements (its border, whose nodes it holds still), and works on the first only
        near = nodes_of((st.elements >= n - added).any(axis=1))
        sub = nodes_of(near[st.elements].any(axis=1))[st.elements].any(axis=1)
        inside = nodes_of(sub)[st.surface].all(axis=1)    # the surface triangles it reaches
    st.points, tets, region = optimize.improve(
        st.points, st.elements[sub], boundary_faces=st.surface[inside], fixed_mask=st.fixed,
        labels=st.region[sub], focus_mask=near)
    st.elements = np.vstack([st.elements[~sub], tets]).astype(st.elements.dtype)
    st.region = np.concatenate([st.region[~sub], region]).astype(np.int32)


def remove_caps(dom, st):
    """Stage (one solid): flat tetrahedra on the boundary with two faces on one CAD face
    are taken out by the boundary's 2-2 flip (core.conform.remove_boundary_caps), except
    where the new diagonal would join two nodes of one CAD edge; the boundary faces become
    ``st.surface``."""
    from .core import conform
    on, ent = st.on, st.entity
    st.elements, st.boundary, st.boundary_face_ids, ncap = conform.remove_boundary_caps(
        st.points, st.elements, st.boundary, st.boundary_face_ids,
        lambda a, b: _on_one_edge(dom, on[a], ent[a], on[b], ent[b]))
    st.region = np.zeros(len(st.elements), np.int32)
    st.stats["boundary_caps_removed"] = ncap
    st.surface, st.surface_face = st.boundary, st.boundary_face_ids


def _outer_faces(solid_faces, n_faces):
    """Mask of the faces that belong to one solid only (the outer boundary)."""
    count = np.zeros(n_faces, np.int32)
    for fs in solid_faces:
        count[fs] += 1
    return count == 1


def _solid_of_face(solid_faces, fi):
    """1-based index of the (first) solid that face *fi* (0-based) bounds, or None."""
    for k, fs in enumerate(solid_faces):
        if fi in fs:
            return k + 1
    return None


def _match_faces(bf, S, S_face):
    """CAD face ids of the triangles *bf*, looked up among the surface triangles S."""
    from .core import conform
    m = int(max(bf.max(initial=0), S.max(initial=0))) + 2
    skey = conform.face_keys(S, m)
    order = np.argsort(skey)
    sk = skey[order]
    bkey = conform.face_keys(bf, m)
    pos = np.clip(np.searchsorted(sk, bkey), 0, len(sk) - 1)
    ids = S_face[order][pos].astype(np.int32)
    ids[sk[pos] != bkey] = -1
    return ids


def surface_mesh(dom, ns, solid_faces=None):
    """The surface mesh of the shape's faces (cad.facemesh) as (T, 3) triangles with their
    CAD face ids.  Raises MeshingError naming the solid and the face (or the CAD edge) when a
    face cannot be meshed or the surface of a solid is not closed and manifold."""
    from .cad.facemesh import FaceMesher, FaceError
    solid_faces = solid_faces or [list(range(len(dom.faces)))]
    try:
        per_face = FaceMesher(dom, ns).mesh()
    except FaceError as exc:
        fi = exc.face_index
        raise MeshingError("solid %s, %s: %s" % (_solid_of_face(solid_faces, fi),
                                                dom.describe_face(fi), exc),
                           solid=_solid_of_face(solid_faces, fi), face=fi + 1) from None
    tris, fids = [], []
    for fi in range(len(dom.faces)):
        tris.append(np.asarray(per_face[fi], np.int32).reshape(-1, 3))
        fids.append(np.full(len(tris[-1]), fi, np.int32))
    S = np.vstack(tris) if tris else np.zeros((0, 3), np.int32)
    S_face = np.concatenate(fids) if fids else np.zeros(0, np.int32)
    for k, fs in enumerate(solid_faces):
        sel = np.isin(S_face, fs)
        check_closed_surface(dom, ns, S[sel], S_face[sel], k + 1)
    return S, S_face


def check_closed_surface(dom, ns, T, T_face, solid):
    """Raise MeshingError unless the triangles T of one solid form a closed, manifold
    surface: every edge in exactly two triangles."""
    if not len(T):
        raise MeshingError("solid %d: its faces have no triangles: use a smaller spacing"
                           % solid, solid=solid)
    e = np.sort(np.concatenate([T[:, [0, 1]], T[:, [1, 2]], T[:, [2, 0]]]), axis=1)
    ef = np.concatenate([T_face, T_face, T_face])
    # each edge as one integer key (a 1-D sort, far cheaper than unique rows)
    e64 = e.astype(np.int64)
    key = e64[:, 0] * (int(e64.max()) + 1) + e64[:, 1]
    uk, inv, cnt = np.unique(key, return_inverse=True, return_counts=True)
    bad = np.flatnonzero(cnt != 2)
    if not len(bad):
        return
    inv = inv.ravel()
    uniq = e[np.unique(inv, return_index=True)[1]]
    k = bad[0]
    a, b = (int(x) for x in uniq[k])
    faces = sorted({int(f) for f in ef[inv == k]})
    where = ", ".join(dom.describe_face(f) for f in faces)
    on_edge = None
    for n in (a, b):
        if ns.on[n] == EDGE:
            on_edge = int(ns.entity[n])
    if ns.on[a] == VERTEX and ns.on[b] == VERTEX:
        on_edge = dom.edge_between(int(ns.entity[a]), int(ns.entity[b]))
    edge_txt = (" along %s" % dom.describe_edge(on_edge)) if on_edge is not None else ""
    if cnt[k] > 2:
        what = ("%d triangles of %s share one mesh edge%s: the faces meet through the "
                "solid at this spacing (a curved or thin part meshed with too few nodes)"
                % (cnt[k], where, edge_txt))
    else:
        what = ("the mesh of %s has a free edge%s: a CAD edge of this face is not shared "
                "with its neighbour" % (where, edge_txt))
    raise MeshingError("solid %d: the surface mesh is not closed at %d edge(s); first: %s. "
                       "Use a smaller spacing near these faces (a local pattern), or keep the "
                       "feature-size pattern on" % (solid, len(bad), what),
                       solid=solid, face=faces[0] + 1 if faces else None,
                       edge=None if on_edge is None else on_edge + 1)


def check_solid_mesh(dom, points, tets, bfaces, region, solids, solid_faces, S, S_face,
                     rel_tol=1e-6):
    """The final check of a conforming solid mesh: no inverted element; the boundary of
    every solid's tetrahedra is exactly that solid's surface triangles; and the tetrahedra
    fill the volume the outer surface mesh encloses (the outer boundary already equals the
    surface mesh, checked in conform_solid)."""
    from .core import conform
    from .core.quality import tet_volumes
    vol = tet_volumes(points, tets)
    if (vol <= 0).any():
        raise MeshingError("%d tetrahedra are inverted or flat after optimisation (a bug): "
                           "please report it with the shape" % int((vol <= 0).sum()))
    m = len(points) + 1
    if len(solid_faces) > 1:
        for k, fs in enumerate(solid_faces):
            own = conform.boundary_faces(tets[region == k])
            want = S[np.isin(S_face, fs)]
            if not np.array_equal(np.sort(conform.face_keys(own, m)),
                                  np.sort(conform.face_keys(want, m))):
                raise MeshingError("solid %d: the boundary of its tetrahedra is not its surface "
                                   "mesh (%d faces for %d triangles; a bug): please report it "
                                   "with the shape" % (k + 1, len(own), len(want)), solid=k + 1)
    a, b, c = points[bfaces[:, 0]], points[bfaces[:, 1]], points[bfaces[:, 2]]
    enclosed = float(np.einsum("ij,ij->i", a, np.cross(b, c)).sum()) / 6.0
    filled = float(vol.sum())
    if abs(filled - enclosed) > rel_tol * max(abs(enclosed), 1e-300) + 1e-12:
        raise MeshingError("the tetrahedra fill %.6g of the %.6g their surface mesh encloses "
                           "(a bug): please report it with the shape" % (filled, enclosed))


# the boundary recovery gives up when it has split more surface edges than this fraction of
# the surface nodes (or this many, on small meshes): the surface mesh is then being remade
RECOVERY_SPLITS = 0.5
RECOVERY_SPLITS_MIN = 2000


def conform_solid(dom, st, solid_faces, rounds=24):
    """Stages Delaunay, recovery and classification: tetrahedra whose boundary is exactly
    the surface mesh ``st.surface`` (core.conform).

    Takes *st* with its nodes (surface nodes first, then volume nodes) and its surface mesh
    (``surface``, ``surface_face``).  Delaunay of all nodes; while surface triangles are
    missing, volume nodes that encroach on them are removed, or else the longest edge of each
    missing triangle is split by a node on the CAD face (or edge); then the tetrahedra are
    classified by a flood fill that does not cross the surface.  Gives *st* its nodes (unused
    ones dropped), ``elements``, ``boundary`` (outward), ``boundary_face_ids``, ``region``
    and the recovered surface; raises MeshingError, naming the solid and face, when the
    surface cannot be recovered.
    """
    from .core import conform
    points, on, entity, stats = st.points, st.on, st.entity, st.stats
    S, S_face = st.surface, st.surface_face
    ns_surf = int((on != VOLUME).sum())
    surf_P, surf_k, surf_e = points[:ns_surf], on[:ns_surf], entity[:ns_surf]
    vol_P = points[ns_surf:]
    splits = removed = flips = 0
    history = []
    n_surface = ns_surf

    def failure(why, faces):
        """The MeshingError of a failed recovery; *faces*: the CAD face of each missing
        surface triangle."""
        fcount = np.bincount(faces, minlength=len(dom.faces))
        worst = [int(f) for f in np.argsort(-fcount)[:3] if fcount[f]]
        solid = _solid_of_face(solid_faces, worst[0]) if worst else None
        where = ", ".join(dom.describe_face(f) for f in worst) or "no face"
        invalid = dom.validity_report()
        if invalid:
            return MeshingError(
                "solid %s: %s; the missing triangles lie on %s. The shape is not a valid "
                "solid: OpenCASCADE's check (Part > Check geometry, BOP check on) reports %s. "
                "Repair the CAD model (Part > Check geometry lists the faces and edges) and "
                "mesh again" % (solid, why, where, invalid),
                solid=solid, face=worst[0] + 1 if worst else None)
        return MeshingError(
            "solid %s: %s; the missing triangles lie on %s. The surface mesh there is too "
            "coarse or too distorted for the volume: use a smaller spacing near these faces "
            "(a local pattern), or keep the feature-size pattern on" % (solid, why, where),
            solid=solid, face=worst[0] + 1 if worst else None)

    live = _RecoveryTets()
    for _ in range(rounds):
        P = np.vstack([surf_P, vol_P])
        tets = live.tetrahedra(P, len(surf_P))
        present, tet_on_surface = conform.faces_present(tets, S, len(P), per_tet=True)
        miss = ~present
        if not miss.any():
            break
        S, nflip, flipped = conform.flip_to_match(P, tets, S, S_face, miss,
                                                  return_flipped=True)
        flips += nflip
        if nflip:
            miss = miss & ~flipped       # a flipped pair is two faces of the tetrahedra
            tet_on_surface = None        # of the surface before the flips
            if not miss.any():
                break
        # the faces of the triangles missing now (the splits below renumber S)
        miss_faces = S_face[miss]
        Tm = P[S[miss]]
        area = 0.5 * float(np.linalg.norm(np.cross(Tm[:, 1] - Tm[:, 0], Tm[:, 2] - Tm[:, 0]),
                                          axis=1).sum())
        history.append((int(miss.sum()), area))
        if (len(history) >= 4 and area > max(a for _, a in history[-4:-1])) or \
                splits > max(RECOVERY_SPLITS_MIN, RECOVERY_SPLITS * n_surface):
            # splitting halves the missing triangles: while their area shrinks the recovery
            # converges (to the scale of the thin wall or gap that hides them), even where
            # their number grows, and one round may undo part of the last; refinement that
            # leaves more missing area than any of the three rounds before, or that would
            # remake the surface mesh, diverges
            raise failure("the boundary recovery diverged (%s surface triangles missing in "
                          "the last rounds, %s mm^2)" % (
                              ", ".join(str(n) for n, _ in history[-4:]),
                              ", ".join("%.3g" % a for _, a in history[-4:])), S_face[miss])
        movable = np.zeros(len(P), bool)
        movable[ns_surf:] = True
        enc, blocked = conform.encroaching(P, S[miss], movable, per_triangle=True)
        if len(enc):
            keep = np.ones(len(vol_P), bool)
            keep[enc - len(surf_P)] = False
            vol_P = vol_P[keep]
            removed += len(enc)
            live.reset()
        # triangles that no volume node stops: surface nodes do, so refine the surface
        T = S[miss][~blocked]
        if not len(T):
            continue
        L = np.stack([np.linalg.norm(P[T[:, (k + 1) % 3]] - P[T[:, k]], axis=1) for k in range(3)], 1)
        k = L.argmax(axis=1)
        edges = np.stack([T[np.arange(len(T)), k], T[np.arange(len(T)), (k + 1) % 3]], axis=1)
        S_new, S_face_new, done = conform.split_edges(S, S_face, edges, n0=len(surf_P))
        if not len(done):
            raise failure("%d surface triangles are missing from the tetrahedra and none of "
                          "their edges can be split" % miss.sum(), S_face[miss])
        S, S_face = S_new, S_face_new
        new_P, new_k, new_e = _split_nodes(dom, surf_P, surf_k, surf_e, S, S_face, done)
        surf_P = np.vstack([surf_P, new_P])
        surf_k = np.concatenate([surf_k, new_k])
        surf_e = np.concatenate([surf_e, new_e])
        ns_surf = len(surf_P)
        splits += len(done)
    else:
        raise failure("%d surface triangles are still missing from the tetrahedra after %d "
                      "rounds of boundary recovery" % (len(miss_faces), rounds), miss_faces)
    stats["recovery_splits"] = splits
    stats["recovery_flips"] = flips
    stats["recovery_removed_volume_nodes"] = removed
    outer = _outer_faces(solid_faces, len(dom.faces))
    S_outer = S[outer[S_face]]
    inside = lambda X: inout.inside(P, S_outer, X)  # noqa: E731  (S is watertight: one ray)
    if tet_on_surface is None:
        tet_on_surface = conform.faces_present(tets, S, len(P), per_tet=True)[1]
    keep, nb = conform.classify(P, tets, S, inside, neighbours=True,
                                known=(live.neighbours, tet_on_surface))
    # the outer surface triangles, oriented outward as boundary faces of the kept tetrahedra
    bf = conform.kept_boundary(tets, keep, nb)
    # the kept elements' neighbours, for the optimiser (-1 across the surface), per vertex
    # (the face opposite it) as its kernel holds them
    new_index = np.cumsum(keep) - 1
    nbk = nb[keep]
    nbk = np.where((nbk >= 0) & keep[np.maximum(nbk, 0)], new_index[np.maximum(nbk, 0)], -1)
    tets = tets[keep]
    if not len(tets):
        raise MeshingError("no tetrahedron is inside the surface mesh (a bug): please report "
                           "it with the shape")
    region = np.zeros(len(tets), np.int32)
    if len(solid_faces) > 1:
        region = conform.regions(P, tets, S, [S[np.isin(S_face, fs)] for fs in solid_faces],
                                 lambda T, X: inout.inside(P, T, X, votes=3))
    on = np.concatenate([surf_k, np.full(len(vol_P), VOLUME, np.int8)])
    entity = np.concatenate([surf_e, np.full(len(vol_P), -1, np.int32)])
    used = np.zeros(len(P), bool)
    used[tets.ravel()] = True
    used[S.ravel()] = True
    remap, P, on, entity = drop_unused_nodes(used, P, on, entity)
    tets = remap[tets].astype(np.int32)
    S = remap[S].astype(np.int32)
    bf = remap[bf].astype(np.int32)
    ids = _match_faces(bf, S, S_face)
    n_outer = int(outer[S_face].sum())
    if len(bf) != n_outer or (ids < 0).any():
        stray = ids < 0
        raise MeshingError(
            "the boundary of the tetrahedra is not the surface mesh: %d boundary faces for %d "
            "surface triangles, %d not on the surface (the classification left a pocket; a "
            "bug): please report it with the shape" % (len(bf), n_outer, int(stray.sum())))
    st.points, st.on, st.entity = P, on, entity
    st.elements, st.boundary, st.boundary_face_ids, st.region = tets, bf, ids, region
    st.surface, st.surface_face = S, S_face
    st.topology = {"neighbours": nbk[:, TET_VERTEX_FACE].astype(np.int32)}


def _split_nodes(dom, P, on, entity, S, S_face, done):
    """New surface nodes at the mid-points of split edges, on the CAD edge or face."""
    a, b = done[:, 0], done[:, 1]
    mid = 0.5 * (P[a] + P[b])
    new_k = np.full(len(done), FACE, np.int8)
    new_e = np.full(len(done), -1, np.int32)
    m = done[:, 2]
    for j in range(len(done)):
        faces = np.unique(S_face[(S == m[j]).any(axis=1)])
        ei = _common_edge(dom, on[a[j]], entity[a[j]], on[b[j]], entity[b[j]]) \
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
    if ka == EDGE:
        return int(ea)
    if kb == EDGE:
        return int(eb)
    if ka == VERTEX and kb == VERTEX:
        for ei, vs in enumerate(dom.edge_vertices):
            if set(vs) == {int(ea), int(eb)}:
                return ei
    return -1


def _on_one_edge(dom, ka, ea, kb, eb):
    """Whether two nodes (on, entity) lie on one CAD edge (its interior or its ends)."""
    if ka == EDGE and kb == EDGE:
        return int(ea) == int(eb)
    if ka == EDGE and kb == VERTEX:
        return int(eb) in dom.edge_vertices[int(ea)]
    if ka == VERTEX and kb == EDGE:
        return int(ea) in dom.edge_vertices[int(eb)]
    if ka == VERTEX and kb == VERTEX:
        return dom.edge_between(int(ea), int(eb)) is not None
    return False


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


class _RecoveryTets:
    """The Delaunay tetrahedra of the nodes [surface nodes, volume nodes] through the rounds
    of boundary recovery, SMESH-oriented.  A round that only adds surface nodes (edge
    splits, appended to the surface nodes) inserts them into the live triangulation of the
    round before instead of triangulating every node again; a round that removes volume
    nodes starts over (``reset``).  The triangulation holds the nodes in the order it got
    them, [first surface nodes, volume nodes, added surface nodes]: its tetrahedra are
    renumbered to the caller's order.  ``neighbours``: the (M, 4) elements across the
    TET_FACES faces of the last tetrahedra returned, -1 on the hull (the kernel's own
    adjacency, as ``conform.tet_neighbours`` would find it)."""

    def __init__(self):
        self.tri = None

    def reset(self):
        self.tri = None

    def tetrahedra(self, P, ns):
        """The tetrahedra of the nodes P (the first *ns* of them the surface nodes)."""
        from .core import delaunay
        nv = len(P) - ns
        if self.tri is None or nv != self.nv or ns < self.ns:
            self.tri = delaunay.Delaunay3D(P)
            self.ns0 = self.ns = ns
            self.nv = nv
        elif ns > self.ns:
            self.tri.insert(P[self.ns:ns])
            self.ns = ns
        t, self.neighbours = self.tri.smesh_cells()
        if ns > self.ns0:
            n0 = self.ns0
            remap = np.concatenate([np.arange(n0), ns + np.arange(nv),
                                    n0 + np.arange(ns - n0)]).astype(np.int32)
            t = remap[t]
        return t


def make_second_order(dom, points, tets, bfaces, bface_ids, on, entity, stats=None):
    """tetra10 (and tria6 boundary faces) with mid-side nodes of boundary edges on the CAD
    shape, except where that folds an element: those stay on the straight chord
    (``core.order2.unfold``), counted in ``stats["order2_straightened"]``."""
    import Part
    uniq, inv = unique_edges(tets, TET_EDGES)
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
        ei = _common_edge(dom, on[a], entity[a], on[b], entity[b])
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
