"""The shell pipeline (kind="shell"): triangles or quadrilaterals on the faces of a shape.

    faces ──► cad.Domain: nodes on vertices, edges, faces (shared edge nodes: conforming)
          ──► cad.facemesh: triangles per face in its (u, v) domain
          ──► Laplacian smoothing on the faces (paper, section 3.5)
          ──► quads=True: core.quads, the paper's section 3.6 (pairs -> quads, then every
              quad in four and every left-over triangle in three); quad_dominant=True keeps
              the pairs and the left-over triangles instead
          ──► smoothing again, new nodes projected onto their CAD face
          ──► order 2: mid-side nodes on the CAD edge or face ──► Mesh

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

from .errors import GeometryError, InputError
from .core import quads as cq
from .core.mesh import Mesh

VERTEX, EDGE, FACE = 0, 1, 2
# Triangle spacing / wanted quad edge length in the all-quad mode, measured on planar and
# curved faces (bench: python3 -m freecad_fuzzymesh.shell): mean quad edge = h within 5 %.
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


class _Proj:
    """Projection of nodes back onto their CAD entity (face surface or edge curve)."""

    def __init__(self, dom, kind, entity):
        self.dom = dom
        self.kind = kind
        self.entity = entity

    def __call__(self, points, ids):
        out = np.array(points, dtype=np.float64)
        k = self.kind[ids]
        e = self.entity[ids]
        for fi in np.unique(e[k == FACE]):
            sel = np.nonzero((k == FACE) & (e == fi))[0]
            out[sel] = self.dom.project_to_face(int(fi), out[sel])
        for ei in np.unique(e[k == EDGE]):
            sel = np.nonzero((k == EDGE) & (e == ei))[0]
            out[sel] = self.dom.project_to_edge(int(ei), out[sel])
        return out


def _edge_keys(a, b):
    a = np.asarray(a, dtype=np.int64)
    b = np.asarray(b, dtype=np.int64)
    return np.minimum(a, b), np.maximum(a, b)


def _classify_new(edges, labels_of_edge, seg2edge):
    """Kind and entity of the mid-point of each parent edge."""
    kind = np.full(len(edges), FACE, np.int8)
    ent = np.asarray(labels_of_edge, dtype=np.int32).copy()
    for i, (a, b) in enumerate(edges.tolist()):
        ei = seg2edge.get((a, b))
        if ei is not None:
            kind[i] = EDGE
            ent[i] = ei
    return kind, ent


def _edge_label(elements, labels, edges):
    """A face label for each edge: the label of one element using it."""
    return _edge_label_mixed([(elements, labels)], edges)


def _split_segments(seg2edge, edges, first_new):
    """Segments on CAD edges after splitting each parent edge at its mid-point."""
    out = {}
    for i, (a, b) in enumerate(edges.tolist()):
        ei = seg2edge.get((a, b))
        if ei is None:
            continue
        m = first_new + i
        out[(min(a, m), max(a, m))] = ei
        out[(min(b, m), max(b, m))] = ei
    return out


def _second_order(points, elements, labels, kind, entity, seg2edge, proj):
    """Mid-side nodes (tria6: 01 12 20; quad8: 01 12 23 30) on the CAD edge or face."""
    k = elements.shape[1]
    table = np.array([[i, (i + 1) % k] for i in range(k)])
    e = np.sort(elements[:, table].reshape(-1, 2), axis=1)
    edges, inv = np.unique(e, axis=0, return_inverse=True)
    lab = _edge_label(elements, labels, edges)
    mk, me = _classify_new(edges, lab, seg2edge)
    n0 = len(points)
    mids = 0.5 * (points[edges[:, 0]] + points[edges[:, 1]])
    kind2 = np.concatenate([kind, mk])
    ent2 = np.concatenate([entity, me])
    proj.kind, proj.entity = kind2, ent2
    ids = np.arange(n0, n0 + len(edges))
    pts = np.vstack([points, mids])
    pts[ids] = proj(mids, ids)
    el2 = np.hstack([elements, n0 + inv.reshape(-1, k)]).astype(np.int32)
    seg2 = _split_segments(seg2edge, edges, n0)
    return pts, el2, kind2, ent2, seg2


def mesh_shell(shape_or_faces, field, order=1, quads=False, quad_dominant=False, smoothing=5,
               progress=None, min_quality=0.5):
    """Shell mesh of the faces of *shape_or_faces*; returns a :class:`Mesh`.

    field          spacing field (``core.density.SpacingField``): node spacing h(x)
    order          1 (tria3 / quad4) or 2 (tria6 / quad8, mid-side nodes on the geometry)
    quads          True: all-quad mesh by the paper's conversion (section 3.6)
    quad_dominant  with quads=True: pair triangles into quads, keep the left-over triangles
                   (linear elements only; mixed meshes are returned as quad4 + a "Triangles"
                   element group is not possible in one Mesh, so they are returned as the
                   quads in ``elements`` and the triangles in ``stats["triangles"]``)
    smoothing      Laplacian iterations (before and after the conversion)
    min_quality    smallest scaled Jacobian of a triangle pair accepted as a quad
    """
    from .cad.domain import Domain
    from .cad import facemesh
    from .mesher import _progress
    t0 = time.perf_counter()
    if order not in (1, 2):
        raise InputError("order must be 1 or 2, got %r" % (order,))
    shape = shell_shape(shape_or_faces)
    all_quad = bool(quads) and not quad_dominant
    tri_field = field.scaled(SPACING_FACTOR) if all_quad else field
    dom = Domain(shape)
    _progress(progress, 0.05, "nodes on vertices, edges and faces")
    ns = dom.sample(tri_field)
    stats = {"t_nodes": time.perf_counter() - t0}
    _progress(progress, 0.3, "triangles on the faces")
    fm = facemesh.FaceMesher(dom, ns)
    per_face = fm.mesh()
    tris = np.vstack([per_face[f] for f in sorted(per_face)]).astype(np.int64)
    labels = np.concatenate([np.full(len(per_face[f]), f, np.int32) for f in sorted(per_face)])
    seg2edge = facemesh.edge_segments(fm)
    points = ns.points.copy()
    kind = ns.kind.astype(np.int8).copy()
    entity = ns.entity.astype(np.int32).copy()
    stats["t_triangles"] = time.perf_counter() - t0 - stats["t_nodes"]
    proj = _Proj(dom, kind, entity)
    fixed = np.nonzero(kind != FACE)[0]
    if smoothing:
        _progress(progress, 0.5, "smoothing")
        points = cq.smooth_quads(points, tris, fixed, project=proj, iterations=int(smoothing))

    left_tris = np.zeros((0, 3), np.int64)
    if quads:
        _progress(progress, 0.6, "triangles to quadrilaterals")
        pairs, qd, _ = cq.match_triangles(points, tris, labels, min_quality=min_quality)
        left = np.ones(len(tris), bool)
        left[pairs.ravel()] = False
        qlabels = labels[pairs[:, 0]]
        rest, rlabels = tris[left], labels[left]
        stats.update(pairs=len(pairs), leftover_triangles=int(left.sum()))
        if all_quad:
            sp = cq.split_to_quads(len(points), qd, rest)
            par_labels = np.concatenate([qlabels, rlabels])
            edges = sp["edge_mid"]
            lab = _edge_label_mixed([(qd, qlabels), (rest, rlabels)], edges)
            mk, me = _classify_new(edges, lab, seg2edge)
            new_pts = cq.split_points(points, sp, qd, rest)
            n_mid = len(edges)
            kind = np.concatenate([kind, mk, np.full(len(qd) + len(rest), FACE, np.int8)])
            entity = np.concatenate([entity, me, par_labels]).astype(np.int32)
            proj.kind, proj.entity = kind, entity
            ids = np.arange(len(points), len(new_pts))
            new_pts[ids] = proj(new_pts[ids], ids)
            seg2edge = _split_segments(seg2edge, edges, len(points))
            points = new_pts
            elements = sp["quads"].astype(np.int64)
            labels = par_labels[sp["parent"]]
            stats["mid_nodes"] = n_mid
        else:
            elements = qd.astype(np.int64)
            labels = qlabels
            left_tris = rest
            left_labels = rlabels
        if smoothing:
            _progress(progress, 0.8, "smoothing the quadrilaterals")
            fixed = np.nonzero(kind != FACE)[0]
            points = cq.smooth_quads(points, elements, fixed, project=proj,
                                     iterations=int(smoothing))
        etype = "quad4"
    else:
        elements = tris
        etype = "tria3"

    if order == 2:
        if len(left_tris):
            raise InputError("second-order quad-dominant meshes are not supported: use "
                             "order=1, or quads=True without quad_dominant (all quads)")
        _progress(progress, 0.9, "second-order nodes on the geometry")
        points, elements, kind, entity, seg2edge = _second_order(
            points, elements, labels, kind, entity, seg2edge, proj)
        etype = {"quad4": "quad8", "tria3": "tria6"}[etype]

    node_groups, element_groups = _groups(dom, elements, labels, seg2edge, kind, entity,
                                          left_tris, left_labels if len(left_tris) else None)
    stats["t_total"] = time.perf_counter() - t0
    stats["nodes_kind"] = kind
    stats["nodes_entity"] = entity
    if len(left_tris):
        stats["triangles"] = left_tris.astype(np.int32)
        stats["triangle_faces"] = left_labels
    stats["element_faces"] = labels.astype(np.int32)
    _progress(progress, 1.0, "done")
    return Mesh(points, elements, etype, element_groups=element_groups,
                node_groups=node_groups, stats=stats)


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


def _groups(dom, elements, labels, seg2edge, kind, entity, left_tris, left_labels):
    node_groups, element_groups = {}, {}
    for fi in range(len(dom.faces)):
        sel = labels == fi
        ids = [elements[sel].ravel()]
        if left_labels is not None:
            ids.append(left_tris[left_labels == fi].ravel())
        allids = np.unique(np.concatenate(ids)) if ids else np.zeros(0)
        if len(allids):
            node_groups["Face%d" % (fi + 1)] = allids.astype(np.int32)
            element_groups["Face%d" % (fi + 1)] = np.nonzero(sel)[0].astype(np.int32)
    per_edge = {}
    for (a, b), ei in seg2edge.items():
        per_edge.setdefault(ei, set()).update((a, b))
    for ei in range(len(dom.edges)):
        s = per_edge.get(ei, set())
        s.update(np.nonzero((kind == EDGE) & (entity == ei))[0].tolist())
        if s:
            node_groups["Edge%d" % (ei + 1)] = np.array(sorted(s), dtype=np.int32)
    return node_groups, element_groups
