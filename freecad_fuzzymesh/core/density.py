"""Spacing field h(x) from node patterns by fuzzy superposition (paper, section 3.2).

A numeric pattern has a membership mu(x) in [0, 1] and a spacing law h(x) inside its zone.
At each point the pattern with the largest membership gives the spacing:

    h(x) = h_k(x)   where   k = argmax_j mu_j(x)

(ties go to the finer spacing).  Spacing means node spacing, the distance between
neighbouring nodes.
"""
import numpy as np

from ..errors import InputError


class SpacingField:
    """The combined node spacing of a list of numeric patterns.

    ``patterns`` are objects with ``membership(P) -> (N,)`` and ``spacing(P) -> (N,)``
    taking (N, 3) float64 points.
    """

    def __init__(self, patterns, scale=1.0):
        if not patterns:
            raise InputError("no node pattern given: add at least a Uniform(spacing=...) pattern")
        self.patterns = list(patterns)
        self.scale = float(scale)

    def __call__(self, points):
        return self.spacing(points)

    def spacing(self, points):
        P = np.ascontiguousarray(points, dtype=np.float64).reshape(-1, 3)
        best_mu = np.full(len(P), -1.0)
        best_h = np.full(len(P), np.inf)
        for pat in self.patterns:
            mu = pat.membership(P)
            h = pat.spacing(P)
            take = (mu > best_mu) | ((mu == best_mu) & (h < best_h))
            best_mu = np.where(take, mu, best_mu)
            best_h = np.where(take, h, best_h)
        return best_h * self.scale

    def min_spacing(self):
        return min(p.min_spacing() for p in self.patterns) * self.scale

    def max_spacing(self):
        return max(p.max_spacing() for p in self.patterns) * self.scale

    def scaled(self, factor):
        return SpacingField(self.patterns, self.scale * factor)
