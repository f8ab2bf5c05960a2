# SPDX-License-Identifier: LGPL-2.1-or-later
"""Coloured points in the 3-D view: a pattern's zone and the combined node density.

Both views sample the part's surfaces (its triangulation refined to a sample size) and colour
the samples: the zone view shows where one pattern reaches (its spacing there, with the anchor
itself drawn bold), the density view colours every sample by the combined spacing h(x) of all
patterns, the geometry's feature-size pattern included when it is on (fine red, coarse blue,
on a log scale).  The nodes are plain coin nodes added to the
view's scene graph; nothing is written to the document.
"""
import numpy as np

import FreeCAD

translate = FreeCAD.Qt.translate

MAX_SAMPLES = 30000


def surface_samples(shape, size=None):
    """(N, 3) points on the faces of *shape*, no two triangle corners further than *size*
    apart (default: 1/90 of the bounding-box diagonal), at most about MAX_SAMPLES."""
    from ..cad.anchors import refine_triangles
    diag = max(shape.BoundBox.DiagonalLength, 1e-9)
    size = float(size or diag / 90.0)
    floor = np.sqrt(max(shape.Area, 1e-12) / MAX_SAMPLES)
    size = max(size, floor)
    out = []
    for face in shape.Faces:
        pts, tris = face.tessellate(0.02 * diag)
        if not tris:
            continue
        V = np.array([[p.x, p.y, p.z] for p in pts], dtype=np.float64)
        V, T = refine_triangles(V, np.asarray(tris, dtype=np.int64), size)
        out.append(V[np.unique(T)])
    if not out:
        return np.zeros((0, 3))
    P = np.vstack(out)
    # one sample per cell of half the sample size (the 1-to-4 splits of thin triangles
    # crowd points along their short sides), then a seeded thinning down to the cap
    key = np.floor(P / (0.5 * size)).astype(np.int64)
    _, keep = np.unique(key, axis=0, return_index=True)
    P = P[np.sort(keep)]
    if len(P) > MAX_SAMPLES:
        pick = np.random.default_rng(0).choice(len(P), MAX_SAMPLES, replace=False)
        P = P[np.sort(pick)]
    return P


def spacing_colours(h, lo=None, hi=None):
    """RGB rows for spacings *h*: red at the finest (lo), through green, to blue at hi."""
    h = np.asarray(h, dtype=np.float64)
    lo = float(h.min() if lo is None else lo)
    hi = float(h.max() if hi is None else hi)
    if hi <= lo * (1 + 1e-9):
        t = np.zeros_like(h)
    else:
        t = (np.log(np.clip(h, lo, hi)) - np.log(lo)) / (np.log(hi) - np.log(lo))
    r = np.clip(1.5 - 2.0 * t, 0, 1) * (t < 0.75) + 0.0
    g = np.clip(1.0 - np.abs(2.0 * t - 1.0) * 1.2, 0, 1)
    b = np.clip(2.0 * t - 0.5, 0, 1)
    return np.column_stack([r, g, b])


class PointCloud:
    """Coloured points added to the scene graph of a 3-D view; ``remove()`` takes them out."""

    def __init__(self, view=None):
        from pivy import coin
        import FreeCADGui
        self.coin = coin
        self.view = view or FreeCADGui.ActiveDocument.ActiveView
        self.root = coin.SoSeparator()
        self.root.setName("FuzzyMeshPreview")
        self.view.getSceneGraph().addChild(self.root)

    def clear(self):
        self.root.removeAllChildren()

    def add(self, points, colours, size=4.0):
        coin = self.coin
        points = np.asarray(points, dtype=np.float64).reshape(-1, 3)
        if len(points) == 0:
            return
        colours = np.broadcast_to(np.asarray(colours, dtype=np.float64), (len(points), 3))
        sep = coin.SoSeparator()
        light = coin.SoLightModel()
        light.model = coin.SoLightModel.BASE_COLOR
        style = coin.SoDrawStyle()
        style.pointSize = float(size)
        binding = coin.SoMaterialBinding()
        binding.value = coin.SoMaterialBinding.PER_VERTEX
        mat = coin.SoMaterial()
        mat.diffuseColor.setValues(0, len(colours), colours.tolist())
        coords = coin.SoCoordinate3()
        coords.point.setValues(0, len(points), points.tolist())
        pset = coin.SoPointSet()
        pset.numPoints = len(points)
        for node in (light, style, binding, mat, coords, pset):
            sep.addChild(node)
        self.root.addChild(sep)

    def remove(self):
        try:
            self.view.getSceneGraph().removeChild(self.root)
        except Exception:  # the view was closed first: nothing left to remove
            pass

    @property
    def point_count(self):
        n = 0
        for i in range(self.root.getNumChildren()):
            sep = self.root.getChild(i)
            for j in range(sep.getNumChildren()):
                node = sep.getChild(j)
                if node.isOfType(self.coin.SoPointSet.getClassTypeId()):
                    n += node.numPoints.getValue()
        return n


class ZonePreview:
    """The zone of one pattern: the surface samples it reaches, coloured by its spacing, and
    its anchor drawn in bold points."""

    def __init__(self, view=None):
        self.cloud = PointCloud(view)
        self._samples = {}

    def samples(self, shape):
        key = (shape.hashCode(), round(shape.Volume if shape.Solids else shape.Area, 6))
        if key not in self._samples:
            self._samples = {key: surface_samples(shape)}
        return self._samples[key]

    def show(self, pattern, shape, base_spacing):
        """Draw *pattern* (a public pattern) on *shape*; return the number of points drawn."""
        self.cloud.clear()
        pattern = pattern.bind(shape)          # as the mesher will use it
        core = pattern.to_core().resolved(float(base_spacing))
        P = self.samples(shape)
        if hasattr(core, "law_at"):            # a field on a mesh: it reaches everywhere
            h = core.spacing(P)
            self.cloud.add(P, spacing_colours(h), 4.0)
            return len(P)
        d = core.distance(P) if len(P) else np.zeros(0)
        inside = d <= core.r1 if hasattr(core, "r1") else d <= pattern.extent
        Q = P[inside]
        if len(Q):
            h = core.spacing(Q)
            self.cloud.add(Q, spacing_colours(h, pattern.spacing, max(base_spacing,
                                                                      pattern.spacing)), 4.0)
        A = anchor_points(pattern.anchor)
        self.cloud.add(A, (1.0, 0.0, 1.0), 7.0)
        return len(Q) + len(A)

    def clear(self):
        self.cloud.clear()

    def remove(self):
        self.cloud.remove()


def anchor_points(anchor, n=96):
    """Points that draw a numeric anchor (point, segment, polyline, circle, face, zone)."""
    from ..core import patterns as cp
    if isinstance(anchor, cp.Point):
        return anchor.c.reshape(1, 3)
    if isinstance(anchor, cp.Circle):
        t = np.linspace(0, 2 * np.pi, n, endpoint=False)
        ring = anchor.c + anchor.R * (np.cos(t)[:, None] * anchor.e1
                                      + np.sin(t)[:, None] * anchor.e2)
        if anchor.hl > 0:
            ring = np.vstack([ring + s * anchor.hl * anchor.n for s in (-1.0, 0.0, 1.0)])
        return ring
    if isinstance(anchor, cp.Segment):
        t = np.linspace(0, 1, n)[:, None]
        return anchor.a + t * (anchor.b - anchor.a)
    if isinstance(anchor, cp.Polyline):
        return anchor.resample(max(anchor.length() / n, 1e-9))[0] if hasattr(
            anchor, "resample") else anchor.V
    if isinstance(anchor, cp.SampledFace):
        return anchor.X[:: max(1, len(anchor.X) // 4000)]
    lo, hi = (np.asarray(v, dtype=np.float64) for v in anchor.bbox())
    return np.array([[x, y, z] for x in (lo[0], hi[0]) for y in (lo[1], hi[1])
                     for z in (lo[2], hi[2])])


def density_colours(field, P):
    """(spacing, RGB) of the combined field at points P."""
    h = np.asarray(field.spacing(P), dtype=np.float64)
    return h, spacing_colours(h)


class DensityPreview:
    """The combined node spacing of a mesh object's patterns on its part's surfaces."""

    def __init__(self, view=None):
        self.cloud = PointCloud(view)

    def show(self, mesh_obj):
        """Draw the density of *mesh_obj* (its patterns and the geometry's, as the mesher
        combines them); return (points drawn, min spacing, max spacing)."""
        from ..app.meshobject import patterns_of, feature_size_of
        from ..mesher import bind_patterns, build_field
        self.cloud.clear()
        shape = mesh_obj.Shape.Shape
        field = build_field(bind_patterns(patterns_of(mesh_obj), shape),
                            float(mesh_obj.Gradation) or None, shape=shape,
                            feature_size=feature_size_of(mesh_obj),
                            kind=mesh_obj.MeshKind.lower())
        P = surface_samples(shape)
        h, rgb = density_colours(field, P)
        self.cloud.add(P, rgb, 4.0)
        self.spacing = h                  # the spacing at each drawn point
        return len(P), float(h.min()), float(h.max())

    def remove(self):
        self.cloud.remove()
