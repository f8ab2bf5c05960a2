# SPDX-License-Identifier: LGPL-2.1-or-later
"""FreeCAD geometry -> the numeric anchors of node patterns (``core.patterns``).

    circular edge             -> Circle (centre, axis, radius)
    cylindrical face          -> Circle tube (centre at mid height, half_length)
    straight edge             -> Segment
    any other edge or a wire  -> Polyline, discretised within a deflection
    vertex / FreeCAD.Vector   -> Point
    face                      -> SampledFace of its triangulation, refined to a sample size
    BoundBox / box, sphere or cylinder solid -> Box / Sphere / Cylinder

A wrong pick raises GeometryError naming what was picked and what to pick instead.
"""
import numpy as np

import FreeCAD
import Part

from ..errors import GeometryError
from ..core import patterns as cp


def _xyz(v):
    return np.array([v.x, v.y, v.z], dtype=np.float64)


def _what(obj):
    if isinstance(obj, Part.Edge):
        return "an edge of type %s" % type(obj.Curve).__name__
    if isinstance(obj, Part.Face):
        return "a face of type %s" % type(obj.Surface).__name__
    return "a %s" % getattr(obj, "ShapeType", type(obj).__name__)


def _shape(obj):
    return obj.Shape if (hasattr(obj, "Shape") and not hasattr(obj, "ShapeType")) else obj


def point_anchor(obj):
    """Point from a vertex, a FreeCAD.Vector, or a shape made of a single vertex."""
    obj = _shape(obj)
    if isinstance(obj, FreeCAD.Vector):
        return cp.Point(_xyz(obj))
    if isinstance(obj, Part.Vertex):
        return cp.Point(_xyz(obj.Point))
    if hasattr(obj, "Vertexes") and len(obj.Vertexes) == 1 and not obj.Edges:
        return cp.Point(_xyz(obj.Vertexes[0].Point))
    raise GeometryError("expected a vertex (a corner or crack tip point), got %s: pick a vertex"
                        % _what(obj))


def circle_anchor(obj):
    """Circle from a circular edge (a full circle or an arc), tube from a cylindrical face."""
    obj = _shape(obj)
    if isinstance(obj, Part.Edge):
        c = obj.Curve
        if isinstance(c, Part.Circle):
            return cp.Circle(_xyz(c.Center), _xyz(c.Axis), c.Radius)
        if isinstance(c, Part.Line) or isinstance(c, getattr(Part, "LineSegment", ())):
            raise GeometryError("a Hole needs a circular edge, but this edge is a straight line: "
                                "pick the circular rim edge of the hole or its cylindrical "
                                "face; for a straight edge use EdgeRefinement")
        raise GeometryError("a Hole needs a circular edge, but this is %s: pick the circular "
                            "rim edge of the hole or its cylindrical face; for another curve "
                            "use EdgeRefinement" % _what(obj))
    if isinstance(obj, Part.Face):
        s = obj.Surface
        if isinstance(s, Part.Cylinder):
            u0, u1, v0, v1 = obj.ParameterRange
            axis = _xyz(s.Axis)
            axis /= np.linalg.norm(axis)
            centre = _xyz(s.Center) + axis * 0.5 * (v0 + v1)
            return cp.Circle(centre, axis, s.Radius, 0.5 * abs(v1 - v0))
        raise GeometryError("a Hole needs a cylindrical face, but this is %s: pick the hole's "
                            "cylindrical wall or its circular rim edge; for another face use "
                            "FaceRefinement" % _what(obj))
    raise GeometryError("a Hole needs a circular edge or a cylindrical face, got %s"
                        % _what(obj))


def line_anchor(obj, deflection=0.05):
    """Segment from a straight edge; Circle from a full circle; Polyline from any other edge
    or a wire, discretised so that it departs from the curve by at most ``deflection``."""
    obj = _shape(obj)
    if isinstance(obj, Part.Edge):
        c = obj.Curve
        if isinstance(c, (Part.Line, getattr(Part, "LineSegment", Part.Line))):
            return cp.Segment(_xyz(obj.Vertexes[0].Point), _xyz(obj.Vertexes[-1].Point))
        if isinstance(c, Part.Circle) and obj.isClosed():
            return cp.Circle(_xyz(c.Center), _xyz(c.Axis), c.Radius)
        pts = obj.discretize(Deflection=max(float(deflection), 1e-6))
        return cp.Polyline(np.array([_xyz(p) for p in pts]), closed=obj.isClosed())
    if isinstance(obj, Part.Wire) or (hasattr(obj, "Edges") and obj.Edges and not obj.Faces):
        chunks = []
        for e in obj.Edges:
            pts = np.array([_xyz(p) for p in e.discretize(Deflection=max(deflection, 1e-6))])
            chunks.append(pts)
        if len(chunks) == 1:
            return cp.Polyline(chunks[0])
        # edges of a wire as one chain where they join, else all segments of each edge
        return _chain(chunks)
    raise GeometryError("expected an edge, got %s: pick an edge (or a wire)" % _what(obj))


def _chain(chunks):
    V = [chunks[0]]
    for c in chunks[1:]:
        if np.linalg.norm(V[-1][-1] - c[0]) > np.linalg.norm(V[-1][-1] - c[-1]):
            c = c[::-1]
        V.append(c)
    return cp.Polyline(np.vstack(V))


def point_or_line_anchor(obj, deflection=0.05):
    """Point from a vertex, else a line anchor (a crack tip or a crack front)."""
    shp = _shape(obj)
    if isinstance(shp, (FreeCAD.Vector, Part.Vertex)):
        return point_anchor(shp)
    if isinstance(shp, (Part.Edge, Part.Wire)):
        a = line_anchor(shp, deflection)
        if isinstance(a, cp.Circle):
            n = 96
            t = np.linspace(0, 2 * np.pi, n, endpoint=False)
            P = a.c + a.R * (np.cos(t)[:, None] * a.e1 + np.sin(t)[:, None] * a.e2)
            a = cp.Polyline(P, closed=True)
        return a
    raise GeometryError("a CrackTip needs the tip vertex or the crack-front edge, got %s"
                        % _what(shp))


def face_anchor(obj, sample=1.0):
    """SampledFace from a face: its triangulation with triangles refined until no edge is
    longer than ``sample`` (bounded to about 200 000 triangles)."""
    obj = _shape(obj)
    if not isinstance(obj, Part.Face):
        if hasattr(obj, "Faces") and len(obj.Faces) == 1:
            obj = obj.Faces[0]
        else:
            raise GeometryError("a FaceRefinement needs a face, got %s: pick one face"
                                % _what(obj))
    tol = max(0.1 * float(sample), 1e-4)
    pts, tris = obj.tessellate(tol)
    if not tris:
        raise GeometryError("the face could not be triangulated (is it valid?): check it with "
                            "Part > Check geometry")
    V = np.array([_xyz(p) for p in pts])
    T = np.array(tris, dtype=np.int64)
    floor = np.sqrt(max(obj.Area, 1e-12) / 200000.0)
    V, T = refine_triangles(V, T, max(float(sample), floor))
    return cp.SampledFace.from_triangulation(V, T)


def refine_triangles(V, T, size):
    """Split triangles 1 -> 4 at edge mid points until every edge is at most ``size``
    (non-conforming between levels; it only feeds distance samples)."""
    done_V, done_T = [V], []
    offset = 0
    cur_V, cur_T = V, T
    for _ in range(12):
        A, B, C = cur_V[cur_T[:, 0]], cur_V[cur_T[:, 1]], cur_V[cur_T[:, 2]]
        longest = np.maximum.reduce([np.linalg.norm(B - A, axis=1), np.linalg.norm(C - B, axis=1),
                                     np.linalg.norm(A - C, axis=1)])
        big = longest > size
        done_T.append(cur_T[~big] + offset)
        if not big.any():
            break
        A, B, C = A[big], B[big], C[big]
        m = len(A)
        ab, bc, ca = 0.5 * (A + B), 0.5 * (B + C), 0.5 * (C + A)
        nv = np.vstack([A, B, C, ab, bc, ca])                 # 6 m vertices
        i = np.arange(m)
        a, b, c, iab, ibc, ica = (i, i + m, i + 2 * m, i + 3 * m, i + 4 * m, i + 5 * m)
        nt = np.vstack([np.column_stack([a, iab, ica]), np.column_stack([iab, b, ibc]),
                        np.column_stack([ica, ibc, c]), np.column_stack([iab, ibc, ica])])
        offset = sum(len(x) for x in done_V)
        done_V.append(nv)
        cur_V, cur_T = nv, nt
    else:
        done_T.append(cur_T + offset)
    return np.vstack(done_V), np.vstack(done_T)


def zone_anchor(obj):
    """Box, Sphere or Cylinder from a BoundBox or a box / sphere / cylinder solid."""
    if isinstance(obj, FreeCAD.BoundBox):
        return cp.Box((obj.XMin, obj.YMin, obj.ZMin), (obj.XMax, obj.YMax, obj.ZMax))
    shp = _shape(obj)
    if not hasattr(shp, "Faces") or not shp.Faces:
        raise GeometryError("a Region needs a box, sphere or cylinder, got %s" % _what(shp))
    surfs = [f.Surface for f in shp.Faces]
    bb = shp.BoundBox
    spheres = [s for s in surfs if isinstance(s, Part.Sphere)]
    cyls = [s for s in surfs if isinstance(s, Part.Cylinder)]
    planes = [s for s in surfs if isinstance(s, Part.Plane)]
    if spheres and len(spheres) == len(surfs):
        s = spheres[0]
        return cp.Sphere(_xyz(s.Center), s.Radius)
    if len(cyls) == 1 and len(planes) == 2 and len(surfs) == 3:
        s = cyls[0]
        axis = _xyz(s.Axis)
        axis /= np.linalg.norm(axis)
        z = np.array([np.dot(_xyz(v.Point) - _xyz(s.Center), axis) for v in shp.Vertexes])
        if len(z) < 2:
            f = shp.Faces[surfs.index(s)]
            z = np.array(f.ParameterRange[2:])
        centre = _xyz(s.Center) + axis * 0.5 * (z.min() + z.max())
        return cp.Cylinder(centre, axis, s.Radius, 0.5 * (z.max() - z.min()))
    box_volume = bb.XLength * bb.YLength * bb.ZLength
    if (len(planes) == len(surfs) == 6 and hasattr(shp, "Volume")
            and abs(shp.Volume - box_volume) <= 1e-6 * max(box_volume, 1e-12)):
        return cp.Box((bb.XMin, bb.YMin, bb.ZMin), (bb.XMax, bb.YMax, bb.ZMax))
    raise GeometryError("a Region needs an axis-aligned box, a sphere or a cylinder; this "
                        "solid is neither: use its BoundBox (shape.BoundBox) or a primitive")


def hole_wall(circle, shape, tol=1e-6):
    """The tube of the cylindrical face of ``shape`` that a rim circle bounds, or None.

    A face matches when its radius and axis are the circle's and the circle's centre lies on
    its axis within its axial range (so picking either rim edge of a through hole finds the
    whole wall)."""
    shape = _shape(shape)
    scale = max(1.0, circle.R)
    best = None
    for f in getattr(shape, "Faces", []):
        s = f.Surface
        if not isinstance(s, Part.Cylinder) or abs(s.Radius - circle.R) > tol * scale * 10:
            continue
        tube = circle_anchor(f)
        if abs(abs(float(tube.n @ circle.n)) - 1.0) > 1e-9:
            continue
        v = circle.c - tube.c
        z = float(v @ tube.n)
        off = np.linalg.norm(v - z * tube.n)
        if off > tol * scale * 10 or abs(z) > tube.hl + tol * scale * 10:
            continue
        if best is None or tube.hl > best.hl:
            best = tube
    return best
