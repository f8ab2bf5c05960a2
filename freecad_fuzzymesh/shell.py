# SPDX-License-Identifier: LGPL-2.1-or-later
"""The shell pipeline (kind="shell"): triangles or quadrilaterals on the faces of a shape.

``mesh_shell`` builds the field (``pipeline.field_stage``) and runs the driver
``_shell_pass`` once, or a few times to reach ``target_nodes``; its stages:

    faces ──► cad.Domain: nodes on vertices, edges, faces (shared edge nodes: conforming)
          ──► cad.facemesh: triangles per face in its (u, v) domain
          ──► Laplacian smoothing on the faces (paper, section 3.5)
          ──► quads=True: core.quads, the paper's section 3.6 (pairs -> quads, then every
              quad in four and every left-over triangle in three); quad_dominant=True keeps
              the pairs and the left-over triangles instead (a mixed quad4 / tria3 mesh)
          ──► smoothing again (core.smooth), nodes kept on their CAD face by Newton steps
              (cad.projection)
          ──► order 2: mid-side nodes on the CAD edge or face ──► Mesh

Progress, cancel and the stage timings (``stats["t_*"]``) are the driver's
(``pipeline.Run``).

Shells are made by picking faces of a solid (the paper's Fig. 1): the input may be a
Part.Shell, a Part.Face, a list of faces (e.g. some faces of a solid), a Compound of faces,
or a Solid (all of its faces).  Open shells are normal input.

Node groups "Face<i>" and "Edge<i>" number the faces and edges 1-based in the order of
``shape.Faces`` / ``shape.Edges`` of the meshed shape (for a list of faces: the compound made
of them, whose Faces are the list's faces in order); element groups "Face<i>" likewise.

For all-quad meshes the triangles are made at ``SPACING_FACTOR`` times the requested node
spacing, because both splits halve the edges (see ``core.quads``): the final quad edges
then come out at about h.
"""
import time

import numpy as np

from .cad.projection import SurfaceNodes
from .core import quads as cq
from .core.topology import EDGE, FACE, unique_edges
from .errors import GeometryError, InputError
from .fem.femmesh import Mesh
from .pipeline import Run, drop_unused_nodes, feature_stats, field_stage

# Triangle spacing / wanted quad edge length in the all-quad mode, measured on planar and
# curved faces (/usr/bin/python3 -m freecad_fuzzymesh.shell prints it): mean quad edge = h
# within 8 % (cap, plate and cylinder at h = 2, 3, 5).
SPACING_FACTOR = 2.0


def shell_shape(shape_or_faces):
    """A Part.Shape whose Faces are the faces to mesh (see module docstring)."""
    import Part
    if isinstance(shape_or_faces, (list, tuple)):
        faces = list(shape_or_faces)
        if not faces:
            raise InputError("no faces given: pass a Part.Shell, a Part.Face or a list of faces")
        for f in faces:
            if not isinstance(f, Part.Shape) or f.ShapeType != "Face":
                raise InputError("%r is not a Part.Face: pick faces (obj.Shape.Faces[i], or "
                                 "obj.Shape.getElement('Face3'))" % (f,))
        return Part.makeCompound(faces)
    if not isinstance(shape_or_faces, Part.Shape):
        raise InputError("expected a Part.Shape or a list of faces, got %s: pass obj.Shape"
                         % type(shape_or_faces).__name__)
    if shape_or_faces.isNull():
        raise GeometryError("the shape is empty (null): recompute its document object first")
    if not shape_or_faces.Faces:
        raise GeometryError("the shape has no faces (it is a %s): a shell mesh needs faces; "
                            "make a face of the wire first (Part.Face(wire))"
                            % shape_or_faces.ShapeType.lower())
    return shape_or_faces


def _smooth(geo, elements, fixed, iterations):
    """Laplacian smoothing on the faces (paper, section 3.5; core.smooth's guarded moves),
    each moved node put back on its face by Newton steps from its last (u, v)."""
    from .core.smooth import smooth_surface
    mask = np.zeros(len(geo.points), bool)
    mask[fixed] = True
    return smooth_surface(geo.points, elements, fixed_mask=mask, iterations=iterations,
                          project=lambda ids, pts: geo.project(pts, ids))


def _segments(faces):
    """dict (a, b) sorted node pair -> (edge index, parameter at a, parameter at b) for
    consecutive nodes along each CAD edge (*faces*: the cad.facemesh.FaceMesher)."""
    out = {}
    for ei in faces.ns.edge_nodes:
        ids, pars = faces.edge_nodes(ei)
        for k in range(len(ids) - 1):
            a, b = int(ids[k]), int(ids[k + 1])
            if a == b:
                continue
            ta, tb = float(pars[k]), float(pars[k + 1])
            out[(a, b) if a < b else (b, a)] = (ei, ta, tb) if a < b else (ei, tb, ta)
    return out


def _edge_label_mixed(parts, edges):
    """A face label for each edge, from any element of the (elements, labels) parts using it."""
    es, ls = [], []
    for el, lab in parts:
        if len(el):
            k = el.shape[1]
            table = np.array([[i, (i + 1) % k] for i in range(k)])
            es.append(np.sort(el[:, table].reshape(-1, 2), axis=1))
            ls.append(np.repeat(lab, k))
    e = np.vstack(es)
    lab = np.concatenate(ls)
    m = int(max(edges.max(initial=0), e.max(initial=0))) + 1
    key_e = e[:, 0].astype(np.int64) * m + e[:, 1]
    key = edges[:, 0].astype(np.int64) * m + edges[:, 1]
    order = np.argsort(key_e, kind="stable")
    pos = np.searchsorted(key_e[order], key)
    return lab[order][np.clip(pos, 0, len(order) - 1)]


def _mid_nodes(geo, edges, labels, segs, first_new):
    """New nodes at the mid-points of *edges* (on the CAD edge when the mesh edge lies on one,
    else on the face *labels*): extends *geo*, returns the segments after the split."""
    pts, kind, ent, uv = [], [], [], []
    new_segs = {}
    for i, (a, b) in enumerate(edges.tolist()):
        seg = segs.get((a, b))
        m = first_new + i
        if seg is not None:
            ei, ta, tb = seg
            tm = 0.5 * (ta + tb)
            pts.append(geo.edge_point(ei, tm))
            kind.append(EDGE)
            ent.append(ei)
            uv.append((np.nan, np.nan))
            new_segs[(a, m)] = (ei, ta, tm)      # a < b < m: keys stay sorted
            new_segs[(b, m)] = (ei, tb, tm)
        else:
            fi = int(labels[i])
            p, w = geo.face_point(fi, [a, b])
            pts.append(p)
            kind.append(FACE)
            ent.append(fi)
            uv.append(w)
    geo.extend(np.array(pts, dtype=np.float64).reshape(-1, 3), kind, ent,
               np.array(uv, dtype=np.float64).reshape(-1, 2))
    return new_segs


def _centre_nodes(geo, elements, labels):
    pts, uv = [], []
    for el, fi in zip(elements.tolist(), labels.tolist()):
        p, w = geo.face_point(int(fi), el)
        pts.append(p)
        uv.append(w)
    geo.extend(np.array(pts, dtype=np.float64).reshape(-1, 3), np.full(len(pts), FACE),
               np.asarray(labels, np.int32), np.array(uv, dtype=np.float64).reshape(-1, 2))


def _unfold_split(geo, split, quads, tris, n0):
    """The split's new nodes inside the faces sit on the CAD face; where a face curves
    strongly against the element split, the projected centre or mid-point can fold a child
    quad (``_folded``, against the normals of the straight children).
    Such nodes go back to their straight place (the chord's mid-point, the parent's
    centroid), where a child is as convex as its parent, until no child folds; the
    smoothing then moves them only where no element folds.  Returns how many moved."""
    children = split["quads"]
    straight = cq.split_points(geo.points[:n0], split, quads, tris)
    ref = cq.quad_normals(straight, children)
    free = geo.on == FACE
    free[:n0] = False
    moved = np.zeros(len(geo.points), bool)
    while True:
        bad = np.flatnonzero(_folded(geo.points, children, ref))
        ids = np.unique(children[bad].ravel()) if len(bad) else np.zeros(0, np.int64)
        ids = ids[free[ids] & ~moved[ids]]
        if not len(ids):
            return int(moved.sum())
        geo.points[ids] = straight[ids]
        moved[ids] = True


def _folded(points, quads, ref):
    """(Q,) bool: a corner reflex in the quad's own frame (its diagonals' normal, as the
    solver's Jacobian sees it), or that normal against *ref* (the quad inside out)."""
    own = cq.quad_normals(points, quads)
    return ((cq.quad_scaled_jacobians(points, quads, own).min(axis=1) <= 0)
            | (np.einsum("ij,ij->i", own, ref) <= 0))


def _second_order(geo, elements, labels, segs):
    """Mid-side nodes (tria6: 01 12 20; quad8: 01 12 23 30) on the CAD edge or face."""
    k = elements.shape[1]
    edges, inv = unique_edges(elements, [[i, (i + 1) % k] for i in range(k)])
    lab = _edge_label_mixed([(elements, labels)], edges)
    n0 = len(geo.points)
    segs2 = _mid_nodes(geo, edges, lab, segs, n0)
    el2 = np.hstack([elements, n0 + inv.reshape(-1, k)]).astype(np.int32)
    return el2, segs2


def mesh_shell(shape_or_faces, field, order=1, quads=False, quad_dominant=False, smoothing=5,
               progress=None, min_quality=None, target_nodes=None, gradation=None,
               feature_size=True):
    """Shell mesh of the faces of *shape_or_faces*; returns a :class:`Mesh`.

    field          spacing field (``core.density.SpacingField``): node spacing h(x); or a
                   list of node patterns, made into the field here with the geometry's
                   pattern (``feature_size`` as in ``mesher.mesh_shape``: curvature, short
                   edges and narrow faces; a shell has no wall thickness) and ``gradation``
    order          1 (tria3 / quad4) or 2 (tria6 / quad8, mid-side nodes on the geometry)
    quads          True: all-quad mesh by the paper's conversion (section 3.6);
                   "dominant": the same as quad_dominant=True
    quad_dominant  with quads=True: pair triangles into quads, keep the left-over triangles
                   (order 1 only): a mixed mesh, the quads in ``elements`` (quad4) and the
                   left-over triangles in ``triangles`` (tria3), both in the element
                   groups, the FemMesh and its CalculiX element sets (see ``core.mesh``)
    smoothing      Laplacian iterations (before and after the conversion)
    min_quality    smallest scaled Jacobian of a triangle pair accepted as a quad; default
                   core.quads.MIN_PAIR_QUALITY (0.75) for all-quad meshes, whose pair quads
                   are split again, and 0.5 (corner angles in [30, 150]) for quad-dominant
    target_nodes   scale the spacing field so that the mesh has about this many nodes
                   (see :func:`_to_target`)
    """
    from .cad.domain import Domain
    if order not in (1, 2):
        raise InputError("order must be 1 or 2, got %r" % (order,))
    shape = shell_shape(shape_or_faces)
    t_field = None
    if not hasattr(field, "spacing"):
        field, t_field = field_stage(Run(progress), field, shape, gradation, feature_size,
                                     "shell")
    if isinstance(quads, str):
        if quads != "dominant":
            raise InputError("quads must be True, False or 'dominant', got %r" % (quads,))
        quads, quad_dominant = True, True
    all_quad = bool(quads) and not quad_dominant
    if min_quality is None:
        min_quality = cq.MIN_PAIR_QUALITY if all_quad else 0.5
    tri_field = field.scaled(SPACING_FACTOR) if all_quad else field
    dom = Domain(shape)

    def one_pass(f):
        return _shell_pass(shape, dom, f, order, quads, quad_dominant, all_quad, smoothing,
                           Run(progress), min_quality)
    if target_nodes is None:
        mesh = one_pass(tri_field)[0]
    else:
        kind = ("quad" if all_quad else "tria") + str(order)
        mesh = _to_target(dom, tri_field, int(target_nodes), one_pass, NODES_PER_SAMPLED[kind])
    if t_field is not None:
        feature_stats(mesh.stats, field, t_field)
    return mesh


TARGET_TOLERANCE = 0.02     # a pass within 2 % of the target is kept
TARGET_PASSES = 6
# final nodes per sampled node, the first guess of _to_target (a triangle mesh of N nodes has
# about 3 N edges and 2 N triangles; measured on a plate, a sphere and the bellows: tria6 4.0,
# all-quad 4.3, quad8 12.9); quad-dominant meshes keep the triangle mesh's nodes
NODES_PER_SAMPLED = {"tria1": 1.0, "tria2": 4.0, "quad1": 4.3, "quad2": 12.9}


def _to_target(dom, field, target, one_pass, ratio):
    """The mesh of ``one_pass(field scaled)`` whose node count is nearest to *target*.

    The final node count is a multiple *ratio* of the sampled one (the nodes on vertices,
    edges and faces) that depends on the element kind (``NODES_PER_SAMPLED``).  The field is
    scaled, sampling alone (a small part of a pass), until the sampled count times that
    multiple is the target; a pass then meshes it and measures the multiple, and the next
    pass corrects by it.  Once two passes bracket the target (the all-quad splits make the
    multiple itself vary a little with the pairing), the next pass takes the geometric mean
    of their scales."""
    best = None
    over, under = [], []            # (scale, nodes) of passes above / below the target
    s = 1.0
    for k in range(TARGET_PASSES):
        if over and under:
            s = (max(over)[0] * min(under)[0]) ** 0.5
        else:
            s = _sampled_to(dom, field, s, target / ratio)
        mesh, n_sampled = one_pass(field.scaled(s) if s != 1.0 else field)
        n = len(mesh.nodes)
        err = abs(n / float(target) - 1.0)
        if best is None or err < best[0]:
            best = (err, mesh)
        if err <= TARGET_TOLERANCE or n_sampled == 0:
            break
        (over if n > target else under).append((s, n))
        ratio = n / float(n_sampled)
    mesh = best[1]
    mesh.stats.update(target_nodes=target, target_passes=k + 1)
    return mesh


def _sampled_to(dom, field, s, wanted, steps=12, tol=0.005):
    """The scale, starting from *s*, at which ``dom.sample(field.scaled(scale))`` gives
    about *wanted* nodes.

    The count is a step function of the scale (whole numbers of nodes on each edge and in
    each row of a face), so the scale steps by (n / wanted)^(1/2) (nodes on faces go as
    1/h^2, on edges as 1/h) until the target is bracketed, then bisects geometrically; the
    scale of the nearest count is returned."""
    lo = hi = best = None
    for _ in range(steps):
        n = dom.sample(field.scaled(s) if s != 1.0 else field).n
        if not n:
            break
        err = abs(n / wanted - 1.0)
        if best is None or err < best[0]:
            best = (err, s)
        if err <= tol:
            break
        if n > wanted:
            lo = s          # too many nodes: the spacing must grow
        else:
            hi = s
        s = (lo * hi) ** 0.5 if lo is not None and hi is not None else s * (n / wanted) ** 0.5
    return s if best is None else best[1]


def _shell_pass(shape, dom, tri_field, order, quads, quad_dominant, all_quad, smoothing,
                run, min_quality):
    """The shell driver, one run at the spacing field *tri_field* (already scaled for the
    all-quad splits): boundary nodes, surface mesh, smoothing, quads, second order, result.
    Returns (Mesh, number of sampled nodes)."""
    from .cad import facemesh
    t0 = time.perf_counter()
    stats = {}
    with run.stage(0.05, "nodes on vertices, edges and faces", "t_nodes", stats):
        ns = dom.sample(tri_field)
    with run.stage(0.3, "triangles on the faces", "t_triangles", stats):
        faces = facemesh.FaceMesher(dom, ns)
        per_face = faces.mesh()
        tris = np.vstack([per_face[f] for f in sorted(per_face)]).astype(np.int64)
        labels = np.concatenate([np.full(len(per_face[f]), f, np.int32)
                                 for f in sorted(per_face)])
        segs = _segments(faces)
        geo = SurfaceNodes(dom, ns)
    fixed = np.nonzero(geo.on != FACE)[0]
    if smoothing:
        with run.stage(0.5, "smoothing"):
            geo.sync(_smooth(geo, tris, fixed, int(smoothing)))

    left_tris = np.zeros((0, 3), np.int64)
    left_labels = None
    if quads:
        run.report(0.6, "triangles to quadrilaterals")
        pairs, qd, _ = cq.match_triangles(geo.points, tris, labels, min_quality=min_quality)
        left = np.ones(len(tris), bool)
        left[pairs.ravel()] = False
        qlabels = labels[pairs[:, 0]]
        rest, rlabels = tris[left], labels[left]
        stats.update(pairs=len(pairs), leftover_triangles=int(left.sum()))
        if all_quad:
            n0 = len(geo.points)
            sp = cq.split_to_quads(n0, qd, rest)
            edges = sp["edge_mid"]
            lab = _edge_label_mixed([(qd, qlabels), (rest, rlabels)], edges)
            segs = _mid_nodes(geo, edges, lab, segs, n0)
            _centre_nodes(geo, qd, qlabels)
            _centre_nodes(geo, rest, rlabels)
            stats["split_nodes_straightened"] = _unfold_split(geo, sp, qd, rest, n0)
            par_labels = np.concatenate([qlabels, rlabels])
            elements = sp["quads"].astype(np.int64)
            labels = par_labels[sp["parent"]]
            stats["mid_nodes"] = len(edges)
        else:
            elements = qd.astype(np.int64)
            labels = qlabels
            left_tris, left_labels = rest, rlabels
        if smoothing:
            run.report(0.8, "smoothing the quadrilaterals")
            fixed = np.nonzero(geo.on != FACE)[0]
            geo.sync(_smooth(geo, elements, fixed, int(smoothing)))
        etype = "quad4"
    else:
        elements = tris
        etype = "tria3"

    _check_topology(elements, left_tris, shape, faces, segs, stats)
    if order == 2:
        if len(left_tris):
            raise InputError("second-order quad-dominant meshes are not supported: use "
                             "order=1, or quads=True without quad_dominant (all quads)")
        run.report(0.9, "second-order nodes on the geometry")
        elements, segs = _second_order(geo, elements, labels, segs)
        etype = {"quad4": "quad8", "tria3": "tria6"}[etype]
        # a mid-side node on the geometry must not fold its element: back to the chord
        from .core import order2
        geo.points, moved = order2.unfold(geo.points, elements, etype)
        stats["order2_straightened"] = int(len(moved))
    points, kind, entity = geo.points, geo.on, geo.entity

    node_groups, element_groups = _groups(dom, elements, labels, segs, kind, entity,
                                          left_tris, left_labels)
    # a node no element uses (none is expected) would be a free node for the solver
    used = np.zeros(len(points), bool)
    used[np.asarray(elements).ravel()] = True
    if len(left_tris):
        used[np.asarray(left_tris).ravel()] = True
    if not used.all():
        remap, points, kind, entity = drop_unused_nodes(used, points, kind, entity)
        elements = remap[elements]
        left_tris = remap[left_tris] if len(left_tris) else left_tris
        node_groups = {k: remap[v[used[v]]].astype(np.int32) for k, v in node_groups.items()}
        stats["unused_nodes_dropped"] = int((~used).sum())
    stats["t_total"] = time.perf_counter() - t0
    stats["nodes_kind"] = kind
    stats["nodes_entity"] = entity
    stats["element_faces"] = (np.concatenate([labels, left_labels]) if len(left_tris)
                              else labels).astype(np.int32)
    run.report(1.0, "done")
    return Mesh(points, elements, etype, element_groups=element_groups,
                node_groups=node_groups, stats=stats,
                triangles=left_tris if len(left_tris) else None), ns.n


def _check_topology(elements, left_tris, shape, faces, segs, stats):
    """Every mesh edge inside a face must join two elements walked in opposite directions;
    an edge on a CAD edge joins as many elements as the CAD edge has face sides (1 on a free
    edge, 2 between two faces or on a seam, 3 at a T-joint of a stiffened shell); faces
    that close a volume give a closed mesh.  A failure here is a bug, not bad input."""
    from .errors import MeshingError
    k = 4 if elements.shape[1] in (4, 8) else 3
    parts = [elements[:, :k]] + ([left_tris] if len(left_tris) else [])
    a = np.concatenate([np.asarray(p)[:, i] for p in parts for i in range(p.shape[1])])
    b = np.concatenate([np.asarray(p)[:, (i + 1) % p.shape[1]] for p in parts
                        for i in range(p.shape[1])])
    key = np.stack([np.minimum(a, b), np.maximum(a, b)], axis=1)
    edges, inv, cnt = np.unique(key, axis=0, return_inverse=True, return_counts=True)
    sides = {}
    for fi in range(len(faces.dom.faces)):
        for ei, n in faces.boundary(fi).sides.items():
            sides[ei] = sides.get(ei, 0) + n
    want = np.full(len(edges), 2)
    on_cad = np.zeros(len(edges), bool)
    for i, (x, y) in enumerate(edges.tolist()):
        seg = segs.get((x, y))
        if seg is not None:
            want[i] = sides.get(seg[0], 1)
            on_cad[i] = True
    # inside a face: the two uses run in opposite directions
    fwd = np.bincount(inv, weights=(a < b).astype(float), minlength=len(edges))
    wrong = (cnt != want) | (~on_cad & (fwd != 1))
    if wrong.any():
        i = int(np.nonzero(wrong)[0][0])
        raise MeshingError("the shell mesh is not conforming at %d edge(s) (first: nodes %s, "
                           "%d element(s) where %d belong): please report this shape; a "
                           "different spacing may avoid it"
                           % (int(wrong.sum()), tuple(edges[i]), cnt[i], want[i]))
    stats["free_edges"] = int((cnt == 1).sum())
    closed = len(shape.Shells) > 0 and all(sh.isClosed() for sh in shape.Shells) and \
        sum(len(sh.Faces) for sh in shape.Shells) == len(shape.Faces)
    if closed and stats["free_edges"]:
        raise MeshingError("the shape's faces close a volume but the mesh has %d free edge(s): "
                           "please report this shape" % stats["free_edges"])


def _groups(dom, elements, labels, seg2edge, kind, entity, left_tris, left_labels):
    """Node groups Face<i> and Edge<i>, element groups Face<i> (the left-over triangles of a
    mixed mesh numbered after the quads, as in ``core.mesh``)."""
    node_groups, element_groups = {}, {}
    for fi in range(len(dom.faces)):
        sel = labels == fi
        ids = [elements[sel].ravel()]
        members = [np.nonzero(sel)[0]]
        if left_labels is not None:
            tsel = left_labels == fi
            ids.append(left_tris[tsel].ravel())
            members.append(len(elements) + np.nonzero(tsel)[0])
        allids = np.unique(np.concatenate(ids)) if ids else np.zeros(0)
        if len(allids):
            node_groups["Face%d" % (fi + 1)] = allids.astype(np.int32)
            element_groups["Face%d" % (fi + 1)] = np.concatenate(members).astype(np.int32)
    per_edge = {}
    for (a, b), seg in seg2edge.items():
        per_edge.setdefault(seg[0], set()).update((a, b))
    for ei in range(len(dom.edges)):
        s = per_edge.get(ei, set())
        s.update(np.nonzero((kind == EDGE) & (entity == ei))[0].tolist())
        if s:
            node_groups["Edge%d" % (ei + 1)] = np.array(sorted(s), dtype=np.int32)
    return node_groups, element_groups


def measure_spacing(spacings=(2.0, 3.0, 5.0)):
    """Mean quad edge length / h of all-quad meshes of a plate, a cylinder's side and a
    spherical cap: the measurement behind SPACING_FACTOR.  Returns rows of
    (surface, h, quads, mean edge / h)."""
    import FreeCAD
    import Part
    from .core.density import SpacingField
    from .core.patterns import UniformCore
    cyl = [f for f in Part.makeCylinder(10, 30).Faces if type(f.Surface).__name__ == "Cylinder"][0]
    cap = [f for f in Part.makeSphere(20, FreeCAD.Vector(), FreeCAD.Vector(0, 0, 1), 40, 90).Faces
           if type(f.Surface).__name__ == "Sphere"][0]
    rows = []
    for name, shape in (("plate", Part.makePlane(60, 40)), ("cylinder", cyl), ("cap", cap)):
        for h in spacings:
            m = mesh_shell(shape, SpacingField([UniformCore(h)]), quads=True)
            e = np.unique(np.sort(m.elements[:, cq.QUAD_EDGES].reshape(-1, 2), axis=1), axis=0)
            mean = float(np.linalg.norm(m.nodes[e[:, 0]] - m.nodes[e[:, 1]], axis=1).mean())
            rows.append((name, h, len(m.elements), mean / h))
    return rows


if __name__ == "__main__":
    from .freecad_env import ensure
    ensure()
    print("SPACING_FACTOR = %g: triangles at %g h, then the split"
          % (SPACING_FACTOR, SPACING_FACTOR))
    for name, h, n, ratio in measure_spacing():
        print("%-8s h = %4.1f  %5d quads  mean quad edge = %.3f h" % (name, h, n, ratio))
