# SPDX-License-Identifier: LGPL-2.1-or-later
"""What the solid and the shell driver share: the run (progress, cancel, the stage clock),
the mesh state the stages pass on, and the first stage, the spacing field.

A driver (``mesher.mesh_solid``, ``shell.mesh_shell``) is a short list of stage calls, each
inside ``run.stage(fraction, text, key)``: the progress callback hears of the stage before
it starts (returning False cancels: CancelledError), and the stage's wall time goes into
``stats[key]``, so every benchmark reads the same timings (``t_*`` keys of ``mesh.stats``).
"""
import contextlib
import time

import numpy as np

from .core.topology import VOLUME
from .errors import CancelledError, InputError

MAX_NODES_DEFAULT = 20_000_000


class Run:
    """Progress, cancel and the stage clock of one meshing run.

    progress  callable(fraction, text) or None; returning False cancels the run
    stats     the dict the timings go into (a new one when None)"""

    def __init__(self, progress=None, stats=None):
        self.callback = progress
        self.stats = {} if stats is None else stats

    def report(self, fraction, text):
        """Tell the callback; raise CancelledError when it answers False."""
        if self.callback is not None and self.callback(float(fraction), text) is False:
            raise CancelledError("meshing cancelled during: %s" % text)

    @contextlib.contextmanager
    def stage(self, fraction, text, key=None, stats=None):
        """``with run.stage(0.25, "volume nodes", "t_volume_nodes"):`` reports the stage,
        then times it into ``stats[key]`` (``self.stats`` unless *stats* is given)."""
        self.report(fraction, text)
        t = time.perf_counter()
        yield
        if key is not None:
            (self.stats if stats is None else stats)[key] = time.perf_counter() - t


def stage_times(stats):
    """The stage timings of a mesh's stats: ``{"surface_nodes": seconds, ...}`` for every
    ``t_*`` key the drivers wrote, in their order (what every benchmark prints)."""
    return {k[2:]: float(v) for k, v in stats.items()
            if k.startswith("t_") and isinstance(v, (int, float))}


class MeshState:
    """The mesh as it goes through the stages.

    points     (N, 3) float64 node positions
    on         (N,) int8 where each node lies on the CAD shape: core.topology VERTEX, EDGE,
               FACE or VOLUME
    entity     (N,) int32 the index of that vertex, edge or face (-1 for volume nodes)
    elements   (M, k) int32 (tetrahedra, triangles or quads), None before the mesh exists
    boundary   (F, 3) int32 boundary faces (solids), outward; boundary_face_ids (F,) their
               CAD faces
    region     (M,) int32 the solid of each element (solids)
    surface    (T, 3) int32 the surface mesh the elements must conform to (solids), and
               surface_face (T,) the CAD face of each of its triangles
    node_groups, element_groups  dict name -> int32 indices
    stats      dict of counts and timings (the run's)
    topology   what a stage knows of ``elements`` for the next one: "neighbours" (M, 4),
               the element across the face opposite each vertex (the classification's,
               then the optimiser's), and after the optimiser "quality" (its
               ``topology``); None when not known
    """

    def __init__(self, points, on, entity, stats=None):
        self.points = np.asarray(points, np.float64).reshape(-1, 3)
        self.on = np.asarray(on, np.int8)
        self.entity = np.asarray(entity, np.int32)
        self.elements = None
        self.boundary = None
        self.boundary_face_ids = None
        self.region = None
        self.surface = None
        self.surface_face = None
        self.node_groups = {}
        self.element_groups = {}
        self.stats = {} if stats is None else stats
        self.topology = None

    @classmethod
    def of_nodes(cls, ns, volume=None, stats=None):
        """The nodes of a ``cad.domain.NodeSet`` followed by *volume* nodes (K, 3)."""
        volume = np.zeros((0, 3)) if volume is None else volume
        return cls(np.vstack([ns.points, volume]),
                   np.concatenate([ns.on, np.full(len(volume), VOLUME, np.int8)]),
                   np.concatenate([ns.entity, np.full(len(volume), -1, np.int32)]), stats)

    @property
    def fixed(self):
        """Mask of the nodes on the CAD shape (vertices, edges, faces): smoothing keeps them."""
        return self.on != VOLUME


def drop_unused_nodes(used, points, *per_node):
    """The nodes marked *used* (bool mask), renumbered in their order: returns
    (remap, points[used], each per-node array[used]); ``remap[old]`` is the new index of a
    used node (-1 before the first one, meaningless for unused ones)."""
    remap = np.cumsum(used) - 1
    return (remap, points[used]) + tuple(a[used] for a in per_node)


# ---------------------------------------------------------------------- stage: the field
def bind_patterns(patterns, shape):
    """Each pattern completed from the shape it meshes (``Pattern.bind``: a Hole picked by a
    rim edge takes the whole wall of the hole it bounds)."""
    if patterns is None:
        return patterns
    if not isinstance(patterns, (list, tuple)):
        patterns = [patterns]
    return [p.bind(shape) if hasattr(p, "bind") else p for p in patterns]


def with_feature_size(patterns, shape, feature_size=True, kind="solid"):
    """*patterns* with the geometry's pattern added and bound to *shape*.

    ``feature_size``: True adds ``FeatureSize()`` unless the list holds a FeatureSize, a
    ``FeatureSize(...)`` instance is added (in place of the list's own), False adds none.
    Every FeatureSize of the list is bound to *shape* (shells: without wall thickness and
    gaps)."""
    from .featurepattern import FeatureSize
    patterns = list(patterns)
    have = [p for p in patterns if isinstance(p, FeatureSize)]
    if isinstance(feature_size, FeatureSize):
        patterns = [p for p in patterns if not isinstance(p, FeatureSize)] + [feature_size]
    elif feature_size is True and not have:
        patterns.append(FeatureSize())
    elif feature_size not in (True, False, None):
        raise InputError("feature_size must be True, False or a FeatureSize(...) pattern, "
                         "got %r" % (feature_size,))
    out = []
    for p in patterns:
        if isinstance(p, FeatureSize):
            p = (p.for_surfaces() if kind == "shell" else p).bind(shape)
        out.append(p)
    return out


def build_field(patterns, gradation=None, shape=None, feature_size=False, kind="solid"):
    """The spacing field (``core.density.SpacingField``) of *patterns*, gradation-limited
    when *gradation* is a ratio.  With *shape*, the geometry's pattern is added and bound to
    it first (``with_feature_size``; ``feature_size`` True adds the default)."""
    from .core.density import SpacingField
    if patterns is None or (hasattr(patterns, "__len__") and len(patterns) == 0):
        raise InputError("no node pattern given: pass at least [fm.Uniform(spacing=...)]")
    if not isinstance(patterns, (list, tuple)):
        patterns = [patterns]
    for p in patterns:
        if not hasattr(p, "to_core"):
            raise InputError("%r is not a node pattern: use fm.Uniform(spacing=...) and the other "
                             "pattern classes" % (p,))
    if shape is not None:
        patterns = with_feature_size(patterns, shape, feature_size, kind)
    cores = [p.to_core() for p in patterns]
    field = SpacingField(cores)
    if gradation is not None:
        from .core import gradation as grad
        field = grad.limit(field, float(gradation))
    return field


def field_stage(run, patterns, shape, gradation, feature_size, kind):
    """Stage 1: the spacing field of *patterns* (bound to *shape* already: ``bind_patterns``)
    with the geometry's pattern; returns (field, seconds), for ``feature_stats``."""
    run.report(0.0, "feature sizes of the geometry")
    t = time.perf_counter()
    field = build_field(patterns, gradation, shape=shape, feature_size=feature_size, kind=kind)
    return field, time.perf_counter() - t


def feature_stats(stats, field, t_field):
    """The geometry pattern's figures in a mesh's stats: its time, its sources by reason."""
    stats["t_features"] = t_field
    for b in getattr(field, "bounds", []):
        stats["feature_sources"] = len(b.sources)
        stats["feature_reasons"] = b.sources.summary()
