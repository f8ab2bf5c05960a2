# SPDX-License-Identifier: LGPL-2.1-or-later
"""The result pattern's numbers: a new node spacing from an error estimate, sampled on the old
mesh (the numeric core of ``freecad_fuzzymesh.resultpattern``).

**Spacing from the indicator.**  With the a-priori rate of elements of order p in d = 3
dimensions, an element of size h carries an error eta_e^2 ~ h^(2p + d).  Re-meshing it at
h' = r_e h makes r_e^-d elements of error eta_e^2 r_e^(2p + d) each, so the new error and
node count are

    eta'^2 = sum_e eta_e^2 r_e^(2p),     N' ~ sum_e r_e^-d.

The fewest nodes for eta' = eta_t (the target: ``target_error`` times the energy norm
sqrt(||u_h||^2 + eta^2)) come from a Lagrange multiplier (the optimal-mesh criterion of Li
and Bettess, and of Onate and Bugeda)::

    r_e = (eta_t^2 / S)^(1/(2p)) * eta_e^(-2/(2p + d)),     S = sum_e eta_e^(2d/(2p + d)),

which equidistributes the error density.  Each r_e is then clipped to [1/q, q] (q the
``max_ratio`` of one step, so one bad estimate cannot wreck a mesh, and a singularity, where
the local rate is below p, is approached over several steps), and the element's new spacing
is r_e times its old one (mean edge length / EDGE_PER_SPACING, FuzzyMesh's measured ratio
of mean edge length to node spacing).

**A field.**  Element values become corner-node values (the geometric mean of the elements
round each node), are clamped to [min_spacing, max_spacing] when given, and are graded on
the old mesh: the Lipschitz envelope along its edges with slope ``gradation - 1``
(:func:`.locate.lipschitz_envelope`), so neighbouring sizes never jump by more than the
ratio, as the gradation limit of the other patterns does.  The field at a point is the
linear interpolation of the node values in the old tetrahedron that holds it
(:class:`.locate.TetLocator`); outside the old mesh (a curved face beyond its chords), in
the nearest one.

**In the superposition** (:mod:`.density`) the pattern is a member like any other.  Its
membership is its normalised node density, as every pattern's is::

    mu(x) = (1/h(x) - 1/h_o) / (1/h_c - 1/h_o),

h_c its finest and h_o (just above) its coarsest spacing: 1 where the estimate asks for the
finest mesh, small where it allows the coarsest.  So it beats the Uniform base (membership
0) over the whole part, and may coarsen it; the user's local patterns keep their zones (in
their core, membership 1, they decide; in their grading zones, the larger membership does).
"""
import time

import numpy as np

from ..errors import InputError
from . import locate

EDGE_PER_SPACING = 1.14     # mean edge length / node spacing of FuzzyMesh meshes (README)
DIM = 3


def element_ratios(indicator, energy_sq, order, target_error, max_ratio):
    """r_e = h_new / h_old of every element (the optimal-mesh criterion, then clipped)."""
    eta = np.asarray(indicator, dtype=np.float64)
    p = int(order)
    if p not in (1, 2):
        raise InputError("the element order must be 1 or 2, got %r" % (order,))
    t = float(target_error)
    if not (np.isfinite(t) and 0 < t < 1):
        raise InputError("target_error is a relative error between 0 and 1 (0.05 is 5 %%), "
                         "got %r" % (target_error,))
    q = float(max_ratio)
    if not (np.isfinite(q) and q > 1):
        raise InputError("max_ratio (the largest change of the spacing in one step) must be "
                         "larger than 1, got %r" % (max_ratio,))
    e2 = float(np.sum(eta ** 2))
    total = float(energy_sq) + e2
    if not (total > 0) or e2 == 0:
        return np.full(len(eta), q)          # no error anywhere: as coarse as one step allows
    et2 = t * t * total
    S = float(np.sum(eta ** (2.0 * DIM / (2 * p + DIM))))
    K = (et2 / S) ** (1.0 / (2 * p))
    with np.errstate(divide="ignore"):
        r = K * eta ** (-2.0 / (2 * p + DIM))
    return np.clip(r, 1.0 / q, q)


def node_spacing(tets, element_spacing, n_nodes):
    """Corner-node values (n_nodes,): the geometric mean of the elements round each node
    (nodes of no element get the mean of all)."""
    T = np.asarray(tets)[:, :4].ravel()
    lh = np.repeat(np.log(np.asarray(element_spacing, dtype=np.float64)), 4)
    s = np.bincount(T, lh, minlength=n_nodes)
    c = np.bincount(T, minlength=n_nodes)
    out = np.full(n_nodes, float(np.exp(lh.mean())))
    used = c > 0
    out[used] = np.exp(s[used] / c[used])
    return out


def spacing_from_estimate(nodes, tets, indicator, size, energy_sq, order, target_error=0.05,
                          max_ratio=3.0, gradation=1.3, min_spacing=None, max_spacing=None):
    """Corner-node spacing (N,) of the new mesh (see the module docstring)."""
    X = np.asarray(nodes, dtype=np.float64).reshape(-1, 3)
    T = np.asarray(tets)[:, :4]
    eta = np.asarray(indicator, dtype=np.float64).ravel()
    size = np.asarray(size, dtype=np.float64).ravel()
    if len(eta) != len(T) or len(size) != len(T):
        raise InputError("one indicator and one size an element are needed (%d elements, %d "
                         "indicators, %d sizes)" % (len(T), len(eta), len(size)))
    if not (np.isfinite(eta).all() and (eta >= 0).all() and (size > 0).all()):
        raise InputError("the indicators must be finite and >= 0, the sizes positive")
    r = element_ratios(eta, energy_sq, order, target_error, max_ratio)
    h = node_spacing(T, r * size / EDGE_PER_SPACING, len(X))
    if min_spacing is not None:
        h = np.maximum(h, float(min_spacing))
    if max_spacing is not None:
        h = np.minimum(h, float(max_spacing))
    return graded(X, T, h, gradation)


def check_gradation(ratio):
    g = float(ratio)
    if not (np.isfinite(g) and g > 1):
        raise InputError("gradation must be larger than 1 (the largest growth of the spacing "
                         "from one node to the next, e.g. 1.3), got %r" % (ratio,))
    return g


def graded(nodes, tets, h, ratio):
    """*h* (corner-node values) limited to growth *ratio* along the mesh's edges."""
    g = check_gradation(ratio)
    E = locate.mesh_edges(tets, len(nodes))
    w = np.linalg.norm(nodes[E[:, 0]] - nodes[E[:, 1]], axis=1)
    return locate.lipschitz_envelope(h, E, w, g - 1.0)


class ResultCore:
    """A spacing field given by values at the corner nodes of a tetrahedral mesh (see the
    module docstring); a local numeric pattern of :class:`.density.SpacingField`."""

    kind = "result"
    is_global = False
    has_layout = False

    def __init__(self, nodes, tets, node_spacing):
        X = np.ascontiguousarray(nodes, dtype=np.float64).reshape(-1, 3)
        T = np.ascontiguousarray(np.asarray(tets)[:, :4], dtype=np.int32)
        h = np.ascontiguousarray(node_spacing, dtype=np.float64).ravel()
        if len(h) != len(X):
            raise InputError("one spacing a node is needed (%d nodes, %d values)"
                             % (len(X), len(h)))
        if not (np.isfinite(h).all() and (h > 0).all()):
            raise InputError("the spacing of a result pattern must be positive everywhere")
        used = np.unique(T)
        self.nodes, self.tets, self.h = X, T, h
        self.hc = float(h[used].min())
        self.ho = float(h[used].max()) * (1.0 + 1e-6)
        lo, hi = X[used].min(axis=0), X[used].max(axis=0)
        pad = 0.05 * float(np.max(hi - lo)) + self.ho
        self.lo, self.hi = lo - pad, hi + pad
        self._locator = None
        self._cones = {}
        self.seconds = 0.0          # spent answering points (locator build included)
        self.evaluations = 0

    @property
    def locator(self):
        if self._locator is None:
            t = time.perf_counter()
            self._locator = locate.TetLocator(self.nodes, self.tets)
            self.seconds += time.perf_counter() - t
        return self._locator

    def _interpolate(self, P, values):
        t = time.perf_counter()
        elem, lam, _ = self.locator.locate(P)
        out = np.einsum("nk,nk->n", lam, values[self.tets[elem]])
        self.seconds += time.perf_counter() - t
        self.evaluations += len(P)
        return out

    # ---- the SpacingField protocol
    def resolved(self, base):
        return self

    def law_at(self, P):
        """(membership, spacing, in force) at the points P."""
        P = np.ascontiguousarray(P, dtype=np.float64).reshape(-1, 3)
        h = self._interpolate(P, self.h)
        if self.ho > self.hc * (1 + 2e-6):
            mu = (1.0 / h - 1.0 / self.ho) / (1.0 / self.hc - 1.0 / self.ho)
            np.clip(mu, 0.0, 1.0, out=mu)
        else:
            mu = np.ones(len(P))
        return mu, h, np.ones(len(P), bool)

    def cone(self, P, ratio, scale):
        """The field scaled by *scale* and graded to *ratio* on the mesh, at P."""
        key = (float(ratio), float(scale))
        v = self._cones.get(key)
        if v is None:
            v = graded(self.nodes, self.tets, self.h * float(scale), ratio)
            self._cones = {key: v}
        return self._interpolate(np.ascontiguousarray(P, dtype=np.float64).reshape(-1, 3), v)

    def membership(self, P):
        return self.law_at(P)[0]

    def spacing(self, P):
        return self.law_at(P)[1]

    def min_spacing(self):
        return self.hc

    def max_spacing(self):
        return self.ho

    def layout(self, scale=1.0):
        return None

    def describe(self):
        return {"kind": self.kind, "nodes": len(self.nodes), "elements": len(self.tets),
                "spacing": (self.hc, self.ho)}
