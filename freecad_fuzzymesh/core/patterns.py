"""Numeric node patterns: what the core sees of a user's pattern (paper, section 3.2)."""
import numpy as np

from ..errors import InputError


def check_spacing(value, name="spacing"):
    try:
        h = float(value)
    except (TypeError, ValueError):
        raise InputError("%s must be a number of millimetres, got %r" % (name, value)) from None
    if not np.isfinite(h) or h <= 0:
        raise InputError("%s must be a positive length, got %r: give the node spacing in mm, "
                         "for example Uniform(spacing=5.0)" % (name, value))
    return h


class UniformCore:
    """The base pattern: membership 0 everywhere (any local pattern wins where it reaches),
    constant spacing."""

    kind = "uniform"

    def __init__(self, spacing):
        self.h = check_spacing(spacing)

    def membership(self, P):
        return np.zeros(len(P))

    def spacing(self, P):
        return np.full(len(P), self.h)

    def min_spacing(self):
        return self.h

    def max_spacing(self):
        return self.h
