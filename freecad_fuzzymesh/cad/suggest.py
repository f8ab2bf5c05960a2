# SPDX-License-Identifier: LGPL-2.1-or-later
"""Feature detection for pattern suggestions: holes, re-entrant edges and corners, fillets.

``suggest(shape, base_spacing)`` looks at the BRep and proposes node patterns where stresses
concentrate or the geometry is finer than the base spacing:

  hole              a concave cylindrical face going all the way round its axis (the solid is
                    outside the cylinder): a Hole on that face, so the whole wall is refined,
                    named with its circular rim edges; spacing so that about 24 nodes go round
                    it, extent one diameter
  re-entrant edge   an edge where the solid's interior angle exceeds 180 degrees: an
                    EdgeRefinement, spacing a third of the base, extent twice the base
  re-entrant corner a vertex where two or more re-entrant edges meet: a Corner
  fillet            a cylindrical or toroidal face that goes only part of the way round and
                    meets its neighbours tangentially: a FaceRefinement, spacing so that a
                    quarter turn gets about four elements (concave fillets first, then convex)

The convexity test of an edge: at its mid point p with tangent t, each face f_i gives the
direction d_i that runs from the edge into f_i (perpendicular to t, in f_i's tangent plane).
The two directions span the wedge of the solid at a convex edge and the empty wedge at a
re-entrant one, so the edge is re-entrant exactly when p + eps (d_1 + d_2) is outside the
solid.  Faces meeting tangentially (d_1 close to -d_2) are smooth and not an edge feature.

Sub-element names ("Face3", "Edge7") are those of ``shape`` (1-based, as FreeCAD's selection
names them).  No FreeCADGui import: this runs headless.
"""
import math

import numpy as np

import FreeCAD
import Part

from ..errors import InputError

SMOOTH = 0.1          # |d1 + d2| below this: tangent faces (about 6 degrees from flat)
RING_NODES = 24       # nodes round a hole
QUARTER_ELEMENTS = 4  # elements on a quarter turn of a fillet


class Suggestion:
    """One proposed pattern: ``type``, ``ref`` (sub-element name), numbers, and a reason."""

    def __init__(self, type, ref, spacing, extent, reason, depth=0.0, rank=0, related=()):
        self.type = type
        self.ref = ref
        self.related = [ref] + [r for r in related if r != ref]   # e.g. a hole's rim edges
        self.spacing = float(spacing)
        self.extent = float(extent)
        self.depth = float(depth)
        self.reason = reason
        self.rank = rank

    def as_dict(self):
        return {"type": self.type, "ref": self.ref, "related": self.related,
                "spacing": self.spacing,
                "extent": self.extent, "depth": self.depth, "reason": self.reason}

    def __repr__(self):
        return "Suggestion(%s on %s: spacing %.3g, extent %.3g; %s)" % (
            self.type, self.ref, self.spacing, self.extent, self.reason)


def _v(p):
    return np.array([p.x, p.y, p.z], dtype=np.float64)


def _index(items, item):
    for i, x in enumerate(items):
        if x.isSame(item):
            return i
    return -1


def _nice(x):
    """x rounded down to 2 significant digits (readable numbers in the panel)."""
    if x <= 0:
        return x
    e = math.floor(math.log10(x)) - 1
    return math.floor(x / 10 ** e) * 10 ** e


def _mid_point_radial(face):
    """At the middle of the face's parameter range: the point, the outward face normal, and
    the point's offset from the surface's axis (perpendicular to it)."""
    s = face.Surface
    u0, u1, v0, v1 = face.ParameterRange
    u, v = 0.5 * (u0 + u1), 0.5 * (v0 + v1)
    p = _v(face.valueAt(u, v))
    n = _v(face.normalAt(u, v))
    axis = _v(s.Axis)
    axis /= np.linalg.norm(axis)
    c = _v(s.Center)
    return p, n, c, (p - c) - np.dot(p - c, axis) * axis


def _is_concave_cylinder(face):
    p, n, c, radial = _mid_point_radial(face)
    return float(np.dot(n, radial)) < 0.0


def _full_turn(face):
    u0, u1 = face.ParameterRange[:2]
    return abs(u1 - u0) >= 2 * math.pi - 1e-6


def _into_face(face, p, t, n, eps):
    """Unit direction from edge point p into *face*, perpendicular to the edge tangent t."""
    d = np.cross(n, t)
    nd = np.linalg.norm(d)
    if nd < 1e-12:
        return None
    d /= nd
    best, best_dist = None, None
    for s in (1.0, -1.0):
        q = p + s * eps * d
        dist = face.distToShape(Part.Vertex(FreeCAD.Vector(*q)))[0]
        if best_dist is None or dist < best_dist:
            best, best_dist = s * d, dist
    return best


def _face_normal_at(face, p):
    u, v = face.Surface.parameter(FreeCAD.Vector(*p))
    return _v(face.normalAt(u, v))


def edge_convexity(shape, edge, faces, eps=None):
    """"reentrant", "convex" or "smooth" for an edge shared by two faces of a solid."""
    f1, f2 = faces
    a, b = edge.ParameterRange
    m = 0.5 * (a + b)
    p = _v(edge.valueAt(m))
    t = _v(edge.tangentAt(m))
    t /= np.linalg.norm(t)
    if eps is None:
        eps = max(1e-4, 1e-3 * shape.BoundBox.DiagonalLength, 0.01 * edge.Length)
        eps = min(eps, 0.05 * edge.Length, 0.02 * shape.BoundBox.DiagonalLength)
    d1 = _into_face(f1, p, t, _face_normal_at(f1, p), eps)
    d2 = _into_face(f2, p, t, _face_normal_at(f2, p), eps)
    if d1 is None or d2 is None:
        return "smooth"
    s = d1 + d2
    ns = np.linalg.norm(s)
    if ns < SMOOTH:
        return "smooth"
    q = p + eps * s / ns
    inside = shape.isInside(FreeCAD.Vector(*q), 0.01 * eps, False)
    return "convex" if inside else "reentrant"


def _solid_of(shape):
    if not isinstance(shape, Part.Shape) or shape.isNull():
        raise InputError("suggest() needs a Part.Shape with a solid, got %r" % (shape,))
    if not shape.Solids:
        raise InputError("suggest() needs a solid (it tells re-entrant from convex edges by "
                         "what is inside): make a solid of the shape first")
    return shape


def suggest(shape, base_spacing):
    """Proposed patterns for *shape* (a solid) at *base_spacing* (mm), most important first."""
    shape = _solid_of(shape)
    base = float(base_spacing)
    if not base > 0:
        raise InputError("base_spacing must be a positive length in mm, got %r" % (base_spacing,))
    out = []
    faces = shape.Faces
    edges = shape.Edges
    seen_circles = []

    for i, f in enumerate(faces):
        s = f.Surface
        if isinstance(s, Part.Cylinder) and _is_concave_cylinder(f) and _full_turn(f):
            c, ax, R = _v(s.Center), _v(s.Axis), s.Radius
            key = (R, ax / np.linalg.norm(ax))
            if any(abs(R - r) < 1e-6 and abs(abs(np.dot(a, key[1])) - 1) < 1e-9
                   and np.linalg.norm(np.cross(c - cc, a)) < 1e-6 for r, a, cc in seen_circles):
                continue
            seen_circles.append((R, key[1], c))
            rims = sorted({"Edge%d" % (_index(edges, e) + 1) for e in f.Edges
                           if isinstance(e.Curve, Part.Circle)})
            h = _nice(min(base / 2.0, 2 * math.pi * R / RING_NODES))
            out.append(Suggestion("Hole", "Face%d" % (i + 1), h, _nice(2.0 * R),
                                  "hole R=%.3g mm (rims %s)" % (R, ", ".join(rims) or "-"),
                                  rank=0, related=rims))

    reentrant = {}
    for j, e in enumerate(edges):
        anc = shape.ancestorsOfType(e, Part.Face)
        uniq = []
        for f in anc:
            if not any(f.isSame(g) for g in uniq):
                uniq.append(f)
        if len(uniq) != 2 or e.Length <= 0:
            continue
        if edge_convexity(shape, e, uniq) == "reentrant":
            reentrant[j] = e
            h = _nice(base / 3.0)
            out.append(Suggestion("EdgeRefinement", "Edge%d" % (j + 1), h, _nice(2.0 * base),
                                  "re-entrant edge, length %.3g mm" % e.Length, rank=1))

    counts = {}
    for j, e in reentrant.items():
        for v in e.Vertexes:
            k = _index(shape.Vertexes, v)
            counts[k] = counts.get(k, 0) + 1
    for k, n in sorted(counts.items()):
        if n >= 2:
            out.append(Suggestion("Corner", "Vertex%d" % (k + 1), _nice(base / 4.0),
                                  _nice(2.0 * base), "re-entrant corner of %d edges" % n, rank=1))

    for i, f in enumerate(faces):
        s = f.Surface
        if isinstance(s, Part.Cylinder) and not _full_turn(f):
            R, concave = s.Radius, _is_concave_cylinder(f)
        elif isinstance(s, Part.Toroid) and not _full_turn(f):
            R, concave = s.MinorRadius, None
        else:
            continue
        if not _tangent_to_neighbours(shape, f):
            continue
        if concave is None:
            concave = _is_concave_torus(f)
        h = _nice(min(base / 2.0, 0.5 * math.pi * R / QUARTER_ELEMENTS))
        out.append(Suggestion("FaceRefinement", "Face%d" % (i + 1), h, _nice(R + base),
                              "%s fillet R=%.3g mm" % ("concave" if concave else "convex", R),
                              rank=2 if concave else 3))
    out.sort(key=lambda s: s.rank)
    return out


def _tangent_to_neighbours(shape, face):
    """True when *face* meets at least two neighbouring faces smoothly (a fillet blends two
    faces; its end edges may meet the end faces at an angle)."""
    smooth = 0
    for e in face.Edges:
        anc = [g for g in shape.ancestorsOfType(e, Part.Face) if not g.isSame(face)]
        if not anc or e.Length <= 0:
            continue
        if edge_convexity(shape, e, (face, anc[0])) == "smooth":
            smooth += 1
    return smooth >= 2


def _is_concave_torus(face):
    p, n, c, r = _mid_point_radial(face)
    tube_centre = c + r / np.linalg.norm(r) * face.Surface.MajorRadius
    return float(np.dot(n, p - tube_centre)) < 0.0
