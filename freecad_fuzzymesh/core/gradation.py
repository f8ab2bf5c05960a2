# SPDX-License-Identifier: LGPL-2.1-or-later
"""Gradation limit of the spacing field: fine and coarse zones join smoothly (paper, Fig. 4(e)).

A ratio ``q`` (for example 1.3) means a node's neighbour at distance h may have a spacing of at
most ``q * h``; in the continuum that is a Lipschitz bound on the spacing,

    |h(x) - h(y)| <= g |x - y|,      g = q - 1.

**Method: closed form per pattern, no background grid.**  Every pattern k's spacing is a
function of its anchor distance, phi_k(d) (= +inf where the pattern is not in force).  Its
lower Lipschitz envelope along that distance,

    psi_k(d) = min_{t <= d} [ phi_k(t) + g (d - t) ],

is computed once on a fine 1-D table (a cumulative minimum), and the graded field is

    h_g(x) = min( h(x), min_k psi_k(d_k(x)) ).

Each psi_k(d_k(x)) is g-Lipschitz in x (d_k is 1-Lipschitz, psi_k is g-Lipschitz and
non-decreasing), and h(x) >= psi_k(d_k(x)) for the pattern k that gives h(x), so h_g is exactly
the smallest of these cones: g-Lipschitz everywhere, never coarser than the superposed field,
and equal to it wherever the field already grades slowly enough.  Where two zones meet and
the max-membership winner is coarser than a neighbour's cone allows, the cone wins; that is
the smoothing of Fig. 4(e).  Cost: one extra table look-up per pattern and point; the bounding
box of the domain is not needed (``bbox`` is accepted for symmetry and ignored).
"""
import numpy as np

from ..errors import InputError

TABLE_SIZE = 4096


def check_ratio(ratio):
    try:
        q = float(ratio)
    except (TypeError, ValueError):
        raise InputError("the gradation ratio must be a number such as 1.3, got %r"
                         % (ratio,)) from None
    if not np.isfinite(q) or q <= 1.0:
        raise InputError("the gradation ratio must be larger than 1 (the largest growth of "
                         "the spacing from one node to the next, for example 1.3), got %r"
                         % (ratio,))
    return q


def limit(field, ratio=1.3, bbox=None):
    """The field with the gradation limit ``ratio`` (> 1): a new ``SpacingField`` whose
    ``spacing`` is min(h, cones of slope ratio - 1); ``scaled()`` keeps the limit."""
    return field.graded(check_ratio(ratio))


def cone_table(pattern, ratio, scale, hmax):
    """The 1-D envelope psi_k of one local pattern, scaled by ``scale``.

    Returns (lo, hi, step, psi, g): the box outside of which psi >= hmax (no effect), the
    table of envelope values at anchor distances 0, step, 2 step, ..., and the slope g for
    distances past the table.  Linear interpolation in the table keeps psi g-Lipschitz."""
    g = check_ratio(ratio) - 1.0
    hmin = pattern.min_spacing() * scale
    reach = pattern.r1 + max(hmax - hmin, 0.0) / g
    step = reach / (TABLE_SIZE - 1)
    d = np.arange(TABLE_SIZE) * step
    _, h = pattern.law_of_distance(d)
    phi = np.where(pattern.in_force(d), h * scale, np.inf)
    psi = g * d + np.minimum.accumulate(phi - g * d)
    # the cone has no effect once it reaches hmax: trim the table and the box there
    k = int(np.searchsorted(psi, hmax * (1.0 - 1e-12)))
    if 0 < k < len(psi) - 1:
        psi = psi[:k + 2]
        reach = d[k + 1]
    lo, hi = pattern.anchor.bbox()
    return lo - reach, hi + reach, step, psi, g


def max_growth(field, points, pairs):
    """Largest |h(p) - h(q)| / |p - q| over the index ``pairs`` (M, 2) of ``points``: a check
    that a field (or a mesh's neighbouring nodes) respects a gradation limit."""
    P = np.asarray(points, dtype=np.float64).reshape(-1, 3)
    pairs = np.asarray(pairs, dtype=np.int64).reshape(-1, 2)
    h = field.spacing(P)
    dist = np.linalg.norm(P[pairs[:, 0]] - P[pairs[:, 1]], axis=1)
    ok = dist > 0
    return float(np.max(np.abs(h[pairs[ok, 0]] - h[pairs[ok, 1]]) / dist[ok], initial=0.0))
