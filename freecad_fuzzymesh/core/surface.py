# SPDX-License-Identifier: LGPL-2.1-or-later
"""Surface meshes (triangles, quads or both) as an OpenMesh PolyMesh, and their checks.

``SurfaceMesh(nodes, faces)`` holds a shell mesh; faces are an (F, 3) or (F, 4) array or a
list of both kinds.  The topology questions (edge adjacency, boundary loops, manifold and
closed checks) are answered from numpy arrays, so they work without OpenMesh; the
``polymesh`` property builds an ``openmesh.PolyMesh`` (half-edge structure, for users who
want OpenMesh's own algorithms) and ``write()`` saves OBJ / OFF / STL / PLY through it.

OpenMesh is optional: install it with ``python3 -m pip install openmesh`` (it builds from
source for Python 3.11; needs cmake and a C++ compiler).  Only ``polymesh`` and ``write``
need it, and they say so when it is missing.
"""
import os

import numpy as np

from ..errors import FuzzyMeshError, InputError

FORMATS = (".obj", ".off", ".stl", ".ply")


class MissingDependencyError(FuzzyMeshError, ImportError):
    """An optional package needed by the requested operation is not installed."""


def _openmesh():
    try:
        import openmesh
    except ImportError as exc:
        raise MissingDependencyError(
            "OpenMesh is not installed (%s): install it for FreeCAD's Python with "
            "'python3 -m pip install openmesh' (builds from source: needs cmake and g++), "
            "or export the mesh through FreeCAD instead" % exc) from None
    return openmesh


def _as_faces(faces):
    """(list of int32 arrays, one per face) from an array or a ragged list."""
    if isinstance(faces, np.ndarray) and faces.ndim == 2:
        f = np.ascontiguousarray(faces, dtype=np.int32)
        return [f[i] for i in range(len(f))], f
    out = [np.asarray(x, dtype=np.int32).ravel() for x in faces]
    return out, None


class SurfaceMesh:
    """A polygonal surface mesh: nodes (N, 3) float64 and faces of 3 or 4 nodes, CCW outward."""

    def __init__(self, nodes, faces):
        self.nodes = np.ascontiguousarray(nodes, dtype=np.float64).reshape(-1, 3)
        self.faces, arr = _as_faces(faces)
        n = len(self.nodes)
        for f in self.faces:
            if len(f) < 3 or f.min() < 0 or f.max() >= n:
                raise InputError("face %s has fewer than 3 nodes or node ids outside 0..%d: "
                                 "check the element array" % (list(f), n - 1))
        self._polymesh = None
        self._half = None

    @classmethod
    def from_mesh(cls, mesh):
        """From a core ``Mesh`` of tria3/tria6/quad4/quad8 elements, or quads and triangles
        (corner nodes only)."""
        if mesh.is_solid:
            faces = mesh.boundary[:, :3] if mesh.boundary is not None else None
            if faces is None:
                raise InputError("this solid mesh has no boundary faces to make a surface of")
            return cls(mesh.nodes, faces)
        blocks = mesh.corner_blocks()
        if len(blocks) == 1:
            return cls(mesh.nodes, blocks[0])
        return cls(mesh.nodes, [f for b in blocks for f in b])

    # ------------------------------------------------------------------ topology (numpy)
    def half_edges(self):
        """(H, 2) directed edges (a -> b) of every face in order, and (H,) their face ids."""
        if self._half is None:
            a = np.concatenate([f for f in self.faces]) if self.faces else np.zeros(0, np.int32)
            b = np.concatenate([np.roll(f, -1) for f in self.faces]) if self.faces \
                else np.zeros(0, np.int32)
            fid = np.concatenate([np.full(len(f), i, np.int32) for i, f in enumerate(self.faces)]) \
                if self.faces else np.zeros(0, np.int32)
            self._half = (np.stack([a, b], axis=1), fid)
        return self._half

    def edges(self):
        """Unique undirected edges (E, 2), and how many faces use each (E,)."""
        he, _ = self.half_edges()
        e, cnt = np.unique(np.sort(he, axis=1), axis=0, return_counts=True)
        return e, cnt

    def edge_faces(self):
        """dict (a, b) sorted -> list of face ids using that edge."""
        he, fid = self.half_edges()
        out = {}
        for (a, b), f in zip(np.sort(he, axis=1).tolist(), fid.tolist()):
            out.setdefault((a, b), []).append(f)
        return out

    def boundary_edges(self):
        e, cnt = self.edges()
        return e[cnt == 1]

    def boundary_loops(self):
        """Closed loops of boundary edges, each a list of node ids in the faces' direction."""
        he, _ = self.half_edges()
        key = np.sort(he, axis=1)
        e, inv, cnt = np.unique(key, axis=0, return_inverse=True, return_counts=True)
        bnd = he[cnt[inv] == 1]
        nxt = {}
        for a, b in bnd.tolist():
            nxt.setdefault(a, []).append(b)
        loops, seen = [], set()
        for start in list(nxt):
            for b0 in list(nxt[start]):
                if (start, b0) in seen:
                    continue
                loop, a, b = [start], start, b0
                while True:
                    seen.add((a, b))
                    if b == start:
                        break
                    loop.append(b)
                    cand = [c for c in nxt.get(b, []) if (b, c) not in seen]
                    if not cand:
                        break
                    a, b = b, cand[0]
                loops.append(loop)
        return loops

    def non_manifold_edges(self):
        """Edges used by more than two faces, or twice in the same direction (flipped faces)."""
        he, _ = self.half_edges()
        e, cnt = self.edges()
        bad = [tuple(x) for x in e[cnt > 2].tolist()]
        d, dcnt = np.unique(he, axis=0, return_counts=True)
        bad += [tuple(sorted(x)) for x in d[dcnt > 1].tolist()]
        return sorted(set(bad))

    def non_manifold_vertices(self):
        """Vertices whose faces do not form one fan (two cones touching at a point)."""
        he, fid = self.half_edges()
        n = len(self.nodes)
        # faces around each vertex, linked through shared edges containing that vertex
        bad = []
        ef = self.edge_faces()
        vf = [[] for _ in range(n)]
        for i, f in enumerate(self.faces):
            for v in f.tolist():
                vf[v].append(i)
        for v in range(n):
            fs = vf[v]
            if len(fs) < 2:
                continue
            parent = {f: f for f in fs}

            def find(x):
                while parent[x] != x:
                    parent[x] = parent[parent[x]]
                    x = parent[x]
                return x
            for f in fs:
                face = self.faces[f].tolist()
                k = face.index(v)
                for w in (face[k - 1], face[(k + 1) % len(face)]):
                    for g in ef[tuple(sorted((v, w)))]:
                        if g in parent:
                            parent[find(g)] = find(f)
            if len({find(f) for f in fs}) > 1:
                bad.append(v)
        return bad

    def is_manifold(self):
        return not self.non_manifold_edges() and not self.non_manifold_vertices()

    def is_closed(self):
        """Closed and manifold: every edge used by exactly two faces in opposite directions."""
        e, cnt = self.edges()
        return bool(len(e)) and bool((cnt == 2).all()) and self.is_manifold()

    def euler_characteristic(self):
        used = np.unique(np.concatenate(self.faces)) if self.faces else np.zeros(0)
        e, _ = self.edges()
        return int(len(used) - len(e) + len(self.faces))

    def area(self):
        import math
        tot = []
        for f in self.faces:
            p = self.nodes[f]
            c = p.mean(axis=0)
            for k in range(len(f)):
                tot.append(0.5 * np.linalg.norm(np.cross(p[k] - c, p[(k + 1) % len(f)] - c)))
        return math.fsum(tot)

    # ------------------------------------------------------------------ OpenMesh
    @property
    def polymesh(self):
        """The mesh as an ``openmesh.PolyMesh`` (built once).  Raises if a face cannot be added
        (OpenMesh rejects faces that would make an edge or vertex non-manifold)."""
        if self._polymesh is None:
            om = _openmesh()
            m = om.PolyMesh()
            vh = [m.add_vertex(p) for p in self.nodes]
            rejected = []
            for i, f in enumerate(self.faces):
                fh = m.add_face([vh[k] for k in f.tolist()])
                if not fh.is_valid():
                    rejected.append(i)
            if rejected:
                raise InputError("OpenMesh rejected %d non-manifold face(s) (first: %d): the "
                                 "surface mesh is not a manifold; check non_manifold_edges()"
                                 % (len(rejected), rejected[0]))
            self._polymesh = m
        return self._polymesh

    def openmesh_boundary_vertices(self):
        """Boundary vertices as OpenMesh sees them (a cross-check of boundary_loops())."""
        m = self.polymesh
        return sorted(v.idx() for v in m.vertices() if m.is_boundary(v))

    def write(self, path, binary=False):
        """Write OBJ, OFF, STL or PLY (by the file name's extension) through OpenMesh.

        STL holds triangles only: quads are split along their 0-2 diagonal for it.
        """
        ext = os.path.splitext(path)[1].lower()
        if ext not in FORMATS:
            raise InputError("cannot write %r: use one of %s" % (path, ", ".join(FORMATS)))
        om = _openmesh()
        mesh = self
        if ext == ".stl" and any(len(f) != 3 for f in self.faces):
            tri = []
            for f in self.faces:
                for k in range(1, len(f) - 1):
                    tri.append([f[0], f[k], f[k + 1]])
            mesh = SurfaceMesh(self.nodes, np.array(tri, dtype=np.int32))
        ok = om.write_mesh(path, mesh.polymesh, binary=bool(binary))
        if ok is False or not os.path.exists(path):
            raise FuzzyMeshError("OpenMesh could not write %r: check the folder exists and is "
                                 "writable" % path)
        return path
