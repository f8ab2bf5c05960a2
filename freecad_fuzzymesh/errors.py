# SPDX-License-Identifier: LGPL-2.1-or-later
"""One exception hierarchy for FuzzyMesh.

Every error a user can meet derives from :class:`FuzzyMeshError`.  Its message says what is
wrong *and* what to do about it, because it ends up in FreeCAD's report view or a CLI's stderr.
This module imports nothing, so the pure core can raise these errors too.
"""


class FuzzyMeshError(Exception):
    """Base class of every FuzzyMesh error."""


class InputError(FuzzyMeshError, ValueError):
    """The shape, a pattern or a setting cannot be meshed as given."""


class GeometryError(InputError):
    """The shape is not what the requested mesh kind needs (open shell, wire, no solid...)."""


class NativeError(FuzzyMeshError, RuntimeError):
    """A C kernel reported a failure (status code), or could not be built."""


class MemoryLimitError(NativeError, MemoryError):
    """A request would exceed the memory cap; nothing was allocated."""


class MeshingError(FuzzyMeshError, RuntimeError):
    """A meshing stage failed on valid input.

    ``solid``, ``face`` and ``edge`` name where, as 1-based indices of the meshed shape's
    ``Solids``, ``Faces`` and ``Edges`` (FreeCAD's ``Face3`` is face 3), or None; the GUI
    uses them to show the place.
    """

    def __init__(self, message, solid=None, face=None, edge=None):
        super().__init__(message)
        self.solid, self.face, self.edge = solid, face, edge


class CancelledError(FuzzyMeshError):
    """The user (or a progress callback) cancelled a meshing run."""
