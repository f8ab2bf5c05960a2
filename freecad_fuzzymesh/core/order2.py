# SPDX-License-Identifier: LGPL-2.1-or-later
"""Second-order elements whose mid-side nodes sit on the geometry, and never fold.

A mid-side node of a boundary edge goes on the CAD edge or face (``mesher`` for tetra10,
``shell`` for tria6 / quad8).  Where an edge is long against the curvature, that node lies
so far off the chord that the curved element folds: its Jacobian changes sign somewhere
between the nodes.  :func:`unfold` puts such mid-side nodes back on their straight chord,
element by element, until every element has a positive Jacobian at its nodes and centre,
and says how many it moved; an element that is still not positive with every mid-side node
straight has inverted corners, which is an error.

    curved mid-node        straightened
        .-~~-.                 ____
    a  /      \\  b        a  /    \\  b      the chord mid-point is off the CAD surface
      '--------'            '------'        by the sagitta, never inside out
"""
import numpy as np

from ..errors import MeshingError
from .topology import TET_EDGES, TRIA_EDGES, QUAD_EDGES

# (corner count, corner pairs of the mid-side nodes in node order) per element type
MID_EDGES = {"tetra10": (4, TET_EDGES), "tria6": (3, TRIA_EDGES), "quad8": (4, QUAD_EDGES)}

# an element whose smallest sampled Jacobian ratio is at or below this is unfolded: a
# margin above 0, so that the straightened mesh keeps a few per cent of its straight
# Jacobian everywhere
MIN_RATIO = 0.05


def chord_points(points, elements, element_type):
    """(M, k) node ids of the mid-side nodes and (M, k, 3) the mid-points of their chords."""
    nc, pairs = MID_EDGES[element_type]
    mids = elements[:, nc:]
    corners = elements[:, :nc]
    chord = 0.5 * (points[corners[:, pairs[:, 0]]] + points[corners[:, pairs[:, 1]]])
    return mids, chord


def unfold(points, elements, element_type, min_ratio=MIN_RATIO, what="element"):
    """*points* with the mid-side nodes of folding elements put on their chord.

    Returns (points, straightened): the node ids moved back to the chord (those already on
    it are not counted).  Raises MeshingError when an element is not positive even with all
    its mid-side nodes straight (its corners are inverted: a fault of the linear mesh)."""
    from .quality import signed_jacobian_ratios
    points = np.array(points, dtype=np.float64, copy=True)
    elements = np.asarray(elements)
    mids, chord = chord_points(points, elements, element_type)
    nc, pairs = MID_EDGES[element_type]
    corners = elements[:, :nc]
    length = np.linalg.norm(points[corners[:, pairs[:, 0]]] - points[corners[:, pairs[:, 1]]],
                            axis=2)
    moved = set()
    active = np.arange(len(elements))
    while len(active):
        r = signed_jacobian_ratios(points, elements[active], element_type).min(axis=1)
        bad = active[~(r > min_ratio)]
        if not len(bad):
            break
        # in each folding element, the mid-node furthest off its chord (against the
        # chord's length) goes back first; the others stay on the geometry if they can
        off = np.linalg.norm(points[mids[bad]] - chord[bad], axis=2) / np.maximum(
            length[bad], 1e-300)
        k = off.argmax(axis=1)
        pick = off[np.arange(len(bad)), k] > 0.0
        if not pick.any():
            break                      # every mid-node of the folding elements is straight
        rows, cols = bad[pick], k[pick]
        m = mids[rows, cols]
        points[m] = chord[rows, cols]
        moved.update(m.tolist())
        # a straightened node changes every element round it: look at those again
        active = np.flatnonzero(np.isin(mids, m).any(axis=1) | np.isin(np.arange(
            len(elements)), bad))
    r = signed_jacobian_ratios(points, elements, element_type).min(axis=1)
    worst = np.flatnonzero(~(r > 0))
    if len(worst):
        raise MeshingError(
            "%d %s(s) of the second-order mesh have a non-positive Jacobian even with straight "
            "edges (first: element %d, ratio %.3g): the linear mesh is inverted there; use a "
            "finer spacing where the shape is thin or strongly curved"
            % (len(worst), what, int(worst[0]) + 1, float(r[worst[0]])))
    return points, np.array(sorted(moved), dtype=np.int64)
