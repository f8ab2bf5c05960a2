# SPDX-License-Identifier: LGPL-2.1-or-later
"""FuzzyMesh: finite-element meshes from FreeCAD shapes by fuzzy node patterns.

The scripting API.  Importing this package does not import FreeCAD; the functions that need
it import it when called.

    import freecad_fuzzymesh as fm
    mesh = fm.mesh_shape(shape, [fm.Uniform(spacing=4.0)], kind="solid", order=2)
"""
from .errors import (FuzzyMeshError, InputError, GeometryError, NativeError,  # noqa: F401
                     MemoryLimitError, MeshingError, CancelledError)
from .registry import Pattern, pattern_from_dict  # noqa: F401
from .patterns import (Uniform, Region, Hole, CrackTip, Corner,  # noqa: F401
                       EdgeRefinement, FaceRefinement, save_patterns, load_patterns)
from .featurepattern import FeatureSize  # noqa: F401
from .fem.femmesh import Mesh  # noqa: F401
from .resultpattern import ResultRefinement  # noqa: F401

__version__ = "0.1.0"


def mesh_shape(shape, patterns, kind="solid", order=1, smoothing=5, target_nodes=None,
               quads=False, gradation=None, progress=None, feature_size=True):
    """Mesh a FreeCAD ``Part.Shape``; return a :class:`Mesh` (see ``mesher.mesh_shape``).

    ``feature_size``: True adds the geometry's pattern ``FeatureSize()`` unless *patterns*
    holds one, a ``FeatureSize(...)`` is added with those settings, False adds none."""
    from .mesher import mesh_shape as _mesh_shape
    return _mesh_shape(shape, patterns, kind=kind, order=order, smoothing=smoothing,
                       target_nodes=target_nodes, quads=quads, gradation=gradation,
                       progress=progress, feature_size=feature_size)


def make_mesh(doc, part_obj, patterns=None, name="FuzzyMesh", **settings):
    """Make a FuzzyMesh FEM mesh document object for *part_obj* (see ``app.meshobject``)."""
    from .app.meshobject import make_mesh as _make_mesh
    return _make_mesh(doc, part_obj, patterns, name=name, **settings)


def estimate_error(analysis, mesh_obj=None, result=None, recovery="spr"):
    """The Zienkiewicz-Zhu error estimate of a solved static analysis on its FuzzyMesh mesh
    (see ``fem.estimate.estimate_error``)."""
    from .fem.estimate import estimate_error as _estimate
    return _estimate(analysis, mesh_obj, result, recovery)


def adapt(analysis, mesh_obj=None, target_error=0.05, max_steps=6, quantity=None,
          quantity_tol=0.01, progress=None, **pattern):
    """Solve, estimate, re-mesh and solve again until the estimated error or a quantity of
    interest settles; returns the history (see ``fem.adapt.adapt``)."""
    from .fem.adapt import adapt as _adapt
    return _adapt(analysis, mesh_obj, target_error=target_error, max_steps=max_steps,
                  quantity=quantity, quantity_tol=quantity_tol, progress=progress, **pattern)
