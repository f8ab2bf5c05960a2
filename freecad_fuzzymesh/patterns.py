"""Node patterns of the scripting API (paper, section 3.2).

A pattern is anchored on geometry and carries a spacing at its core; ``to_core()`` gives the
numeric pattern (``core.patterns``) that the spacing field combines by fuzzy superposition.
"""
from .core import patterns as _core


class Pattern:
    kind = None

    def to_core(self):
        raise NotImplementedError

    def to_dict(self):
        raise NotImplementedError


class Uniform(Pattern):
    """The base pattern: the same node spacing over the whole domain."""

    kind = "uniform"

    def __init__(self, spacing):
        self.spacing = _core.check_spacing(spacing)

    def to_core(self):
        return _core.UniformCore(self.spacing)

    def to_dict(self):
        return {"type": "Uniform", "spacing": self.spacing}

    def __repr__(self):
        return "Uniform(spacing=%g)" % self.spacing
