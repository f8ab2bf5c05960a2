# SPDX-License-Identifier: LGPL-2.1-or-later
"""Mesh groups for named faces: node and element-face groups in a Fem.FemMesh, and the same
sets appended to a CalculiX / Abaqus input file.

A group is named by the user (``Fixed = Face1, Face6``) or by a node pattern that references
a sub-element of the shape (``Hole1`` for the first Hole pattern, anchored on "Edge3").  In the
FemMesh each group becomes

  ``<name>_Nodes``  type "Node": every node on the faces (mid-side nodes included), or on the
                    edges / at the vertices the group names
  ``<name>_Faces``  type "Face": the boundary faces of a solid mesh (ids of
                    ``fem.femmesh.to_femmesh``: boundary faces first, 1..F), or the shell
                    elements, on the named faces

which is how FreeCAD's CalculiX writer looks them up: ``femmesh.meshtools`` takes the first
group whose name starts with ``<constraint Name>_`` and has the wanted type, so a group named
after a constraint (``ConstraintFixed = Face1``) gives that constraint its nodes without a
geometric search.

In an .inp file (FreeCAD's writer puts out nodes and the highest-dimension elements only)
each group is appended as ``*NSET, NSET=<name>`` and, for solid meshes, as an element-face
surface ``*SURFACE, NAME=<name>, TYPE=ELEMENT`` (``element id, S<k>`` with CalculiX's
tetrahedron face numbers), or, for shells, ``*ELSET, ELSET=<name>``; a deck can then say
``*BOUNDARY`` / ``<name>, 1, 3`` or ``*DLOAD`` / ``<name>, P, 1.0``.
"""
import re

import numpy as np

from ..errors import InputError

_SUB = re.compile(r"^(Face|Edge|Vertex)([1-9][0-9]*)$")
_NAME = re.compile(r"^[A-Za-z_][A-Za-z0-9_]*$")

# CalculiX face numbers of a tetrahedron (C3D4 / C3D10), by its corner nodes 1..4
CCX_TET_FACES = ((0, 1, 2), (0, 3, 1), (1, 3, 2), (2, 3, 0))


def parse_group_spec(text):
    """("Fixed", ["Face1", "Face6"]) from "Fixed=Face1,Face6"; InputError when malformed."""
    name, sep, subs = text.partition("=")
    name = name.strip()
    if not sep or not _NAME.match(name):
        raise InputError("group %r: write NAME=Face3,Face5 (NAME of letters, digits and _)"
                         % text)
    items = [s.strip() for s in subs.split(",") if s.strip()]
    if not items:
        raise InputError("group %r names no face: write NAME=Face3,Face5" % text)
    for s in items:
        if not _SUB.match(s):
            raise InputError("group %s: %r is not a sub-element name like Face3, Edge2 or "
                             "Vertex1" % (name, s))
    return name, items


def _check_index(shape, kind, index, name):
    count = {"Face": len(shape.Faces), "Edge": len(shape.Edges),
             "Vertex": len(shape.Vertexes)}[kind]
    if index > count:
        raise InputError("group %s: %s%d does not exist, the shape has %d %s"
                         % (name, kind, index, count,
                            {"Face": "faces", "Edge": "edges", "Vertex": "vertices"}[kind]))


def face_elements(mesh, fi):
    """0-based ids (in FemMesh order) of the boundary faces / shell elements on face *fi*
    (0-based), and the nodes they use (mid-side nodes included)."""
    if mesh.is_solid:
        if mesh.boundary is None or mesh.boundary_face_ids is None:
            return np.zeros(0, np.int32), np.zeros(0, np.int32)
        sel = np.nonzero(mesh.boundary_face_ids == fi)[0]
        return sel.astype(np.int32), np.unique(mesh.boundary[sel]).astype(np.int32)
    sel = np.asarray(mesh.element_groups.get("Face%d" % (fi + 1), np.zeros(0, np.int32)),
                     np.int32)
    return sel, mesh.element_nodes(sel)


def _edge_nodes(mesh, shape, ei):
    """Nodes on edge *ei* (0-based): the nodes shared by the faces the edge bounds (an edge of
    one face only: the nodes of that face within a small distance of the edge)."""
    edge = shape.Edges[ei]
    faces = [fi for fi, f in enumerate(shape.Faces) if any(e.isSame(edge) for e in f.Edges)]
    sets = [set(face_elements(mesh, fi)[1].tolist()) for fi in faces]
    if len(sets) >= 2:
        common = set.intersection(*sets[:2])
        return np.array(sorted(common), np.int32)
    if not sets:
        return np.zeros(0, np.int32)
    cand = np.array(sorted(sets[0]), np.int32)
    pts = edge.discretize(Deflection=1e-3 * max(edge.Length, 1e-9))
    poly = np.array([(p.x, p.y, p.z) for p in pts])
    tol = 1e-3 * max(edge.Length, 1e-9) + 1e-9
    d = _dist_to_polyline(mesh.nodes[cand], poly)
    return cand[d <= tol]


def _dist_to_polyline(P, poly):
    best = np.full(len(P), np.inf)
    for a, b in zip(poly[:-1], poly[1:]):
        ab = b - a
        t = np.clip(((P - a) @ ab) / max(ab @ ab, 1e-300), 0.0, 1.0)
        best = np.minimum(best, np.linalg.norm(P - (a + t[:, None] * ab), axis=1))
    return best


def group_sets(mesh, shape, name, subs):
    """(face element ids, node ids), 0-based, of sub-elements *subs* ("Face3", "Edge2", ...)."""
    faces, nodes = [], []
    for sub in subs:
        m = _SUB.match(sub)
        if not m:
            raise InputError("group %s: %r is not a sub-element name like Face3" % (name, sub))
        kind, index = m.group(1), int(m.group(2))
        _check_index(shape, kind, index, name)
        if kind == "Face":
            e, n = face_elements(mesh, index - 1)
            faces.append(e)
            nodes.append(n)
        elif kind == "Edge":
            nodes.append(_edge_nodes(mesh, shape, index - 1))
        else:
            p = shape.Vertexes[index - 1].Point
            d = np.linalg.norm(mesh.nodes - np.array([p.x, p.y, p.z]), axis=1)
            nodes.append(np.array([int(np.argmin(d))], np.int32))
    f = np.unique(np.concatenate(faces)) if faces else np.zeros(0, np.int32)
    n = np.unique(np.concatenate(nodes)) if nodes else np.zeros(0, np.int32)
    return f.astype(np.int32), n.astype(np.int32)


def pattern_groups(patterns, shape=None):
    """{group name: [sub-element names]} for the patterns that reference a sub-element:
    "<Type><k>" for the k-th pattern of that type (Hole1, CrackTip2, ...).  A Hole on its rim
    edge also takes the cylindrical faces that edge bounds (the hole wall), when *shape* is
    given."""
    out, count = {}, {}
    for p in patterns:
        t = type(p).__name__
        count[t] = count.get(t, 0) + 1
        ref = getattr(p, "ref", None)
        if not (isinstance(ref, str) and _SUB.match(ref)):
            continue
        subs = [ref]
        if t == "Hole" and ref.startswith("Edge") and shape is not None:
            i = int(ref[4:]) - 1
            if i < len(shape.Edges):
                edge = shape.Edges[i]
                subs += ["Face%d" % (fi + 1) for fi, f in enumerate(shape.Faces)
                         if type(f.Surface).__name__ == "Cylinder"
                         and any(e.isSame(edge) for e in f.Edges)]
        out["%s%d" % (t, count[t])] = subs
    return out


def mesh_groups(mesh, shape, named):
    """{name: (face ids, node ids)} (0-based) for {name: [sub-element names]}."""
    out = {}
    for name, subs in named.items():
        if not _NAME.match(name):
            raise InputError("group name %r: use letters, digits and _" % name)
        out[name] = group_sets(mesh, shape, name, subs)
    return out


def add_to_femmesh(femmesh, groups):
    """Add ``<name>_Nodes`` / ``<name>_Faces`` groups (1-based ids) to a Fem.FemMesh."""
    for name in sorted(groups):
        faces, nodes = groups[name]
        if len(nodes):
            gid = femmesh.addGroup(name + "_Nodes", "Node")
            femmesh.addGroupElements(gid, (nodes + 1).tolist())
        if len(faces):
            gid = femmesh.addGroup(name + "_Faces", "Face")
            femmesh.addGroupElements(gid, (faces + 1).tolist())
    return femmesh


def _read_inp_elements(path):
    """{element id: [node ids]} of the *ELEMENT blocks of an .inp file (a row that ends with
    a comma continues on the next line)."""
    elems = {}
    in_el, cont, cur = False, False, None
    with open(path) as f:
        for line in f:
            s = line.strip()
            if not s or s.startswith("**"):
                continue
            if s.startswith("*"):
                in_el, cont = s.upper().startswith("*ELEMENT"), False
                continue
            if not in_el:
                continue
            vals = [int(v) for v in s.split(",") if v.strip()]
            if cont:
                elems[cur].extend(vals)
            else:
                cur = vals[0]
                elems[cur] = vals[1:]
            cont = s.endswith(",")
    return elems


def inp_text(mesh, groups, inp_path):
    """The *NSET / *SURFACE (solids) or *ELSET (shells) lines for *groups*, for an .inp file
    that FreeCAD's writer made from ``mesh.to_femmesh()`` (read back for the element ids and
    the node order it used)."""
    lines = ["**", "** Groups of named faces (FuzzyMesh)"]
    face_of = None
    if mesh.is_solid and any(len(f) for f, _ in groups.values()):
        elems = _read_inp_elements(inp_path)
        face_of = {}
        for eid, nds in elems.items():
            c = nds[:4]
            for k, (a, b, d) in enumerate(CCX_TET_FACES):
                face_of[frozenset((c[a], c[b], c[d]))] = (eid, k + 1)
    n_boundary = 0 if mesh.boundary is None or not mesh.is_solid else len(mesh.boundary)
    for name in sorted(groups):
        faces, nodes = groups[name]
        if len(nodes):
            lines.append("*NSET, NSET=%s" % name)
            lines += _rows((nodes + 1).tolist())
        if not len(faces):
            continue
        if mesh.is_solid:
            lines.append("*SURFACE, NAME=%s, TYPE=ELEMENT" % name)
            for fi in faces.tolist():
                key = frozenset(int(v) + 1 for v in mesh.boundary[fi, :3])
                hit = face_of.get(key)
                if hit is None:
                    raise InputError("internal: boundary face %d of group %s is not a face of "
                                     "a tetrahedron in %s" % (fi + 1, name, inp_path))
                lines.append("%d, S%d" % hit)
        else:
            lines.append("*ELSET, ELSET=%s" % name)
            lines += _rows((faces + 1 + n_boundary).tolist())
    return "\n".join(lines) + "\n"


def _rows(ids, per_line=10):
    return [", ".join(str(i) for i in ids[k:k + per_line]) + ","
            for k in range(0, len(ids), per_line)]
