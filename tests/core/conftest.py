# SPDX-License-Identifier: LGPL-2.1-or-later
"""Test set-up of tests/core: the independent Delaunay validity oracle (fixture ``dl_oracle``).

Nothing here calls the C kernel: orientations are certified with a float filter whose bound
is far above the rounding error and decided with exact rationals (fractions.Fraction) when
the filter is unsure; the empty-circumsphere property is decided with exact rationals;
volumes are summed with math.fsum and compared with scipy's ConvexHull.
"""
import math
from fractions import Fraction

import types

import numpy as np
import pytest

try:
    from scipy.spatial import ConvexHull, cKDTree
except ImportError:  # pragma: no cover
    ConvexHull = cKDTree = None


def _F(x):
    return Fraction(float(x))


def det_exact(rows):
    """Exact determinant of a small square matrix of Fractions (Bareiss-free Laplace)."""
    n = len(rows)
    if n == 1:
        return rows[0][0]
    if n == 2:
        return rows[0][0] * rows[1][1] - rows[0][1] * rows[1][0]
    total = Fraction(0)
    for j in range(n):
        if rows[0][j] == 0:
            continue
        minor = [r[:j] + r[j + 1:] for r in rows[1:]]
        term = rows[0][j] * det_exact(minor)
        total += term if j % 2 == 0 else -term
    return total


def orient_exact(simplex):
    """Exact sign of det[p1-p0, p2-p0, ...] for a simplex of d+1 points in R^d."""
    p = [[_F(c) for c in q] for q in simplex]
    rows = [[a - b for a, b in zip(q, p[0])] for q in p[1:]]
    d = det_exact(rows)
    return (d > 0) - (d < 0)


def insphere_exact(simplex, q):
    """> 0 iff q is strictly inside the circumsphere of the positively oriented simplex."""
    dim = len(q)
    qq = [_F(c) for c in q]
    rows = []
    for v in simplex:
        r = [_F(c) - c0 for c, c0 in zip(v, qq)]
        rows.append(r + [sum(x * x for x in r)])
    d = det_exact(rows)
    s = (d > 0) - (d < 0)
    # det of rows (x, lift) relative to q: inside <=> sign (-1)^(dim) * det > 0 (see tests)
    return s if dim == 2 else -s


def circumcenter_exact(simplex):
    """Exact circumcentre and squared radius of a non-degenerate simplex."""
    p = [[_F(c) for c in q] for q in simplex]
    dim = len(p[0])
    A = [[2 * (a - b) for a, b in zip(q, p[0])] for q in p[1:]]
    rhs = [sum(a * a for a in q) - sum(b * b for b in p[0]) for q in p[1:]]
    D = det_exact(A)
    c = []
    for k in range(dim):
        Ak = [row[:k] + [rhs[i]] + row[k + 1:] for i, row in enumerate(A)]
        c.append(det_exact(Ak) / D)
    r2 = sum((a - b) ** 2 for a, b in zip(c, p[0]))
    return c, r2


def check_orientation(points, cells):
    """Every cell positively oriented, decided exactly.  Returns the number of bad cells."""
    if len(cells) == 0:
        return 0
    P = points[cells]                       # (M, d+1, d)
    E = P[:, 1:, :] - P[:, :1, :]           # (M, d, d)
    if points.shape[1] == 2:
        l, r = E[:, 0, 0] * E[:, 1, 1], E[:, 0, 1] * E[:, 1, 0]
        det, perm = l - r, np.abs(l) + np.abs(r)
    else:
        det = (
            E[:, 0, 0] * (E[:, 1, 1] * E[:, 2, 2] - E[:, 1, 2] * E[:, 2, 1])
            - E[:, 0, 1] * (E[:, 1, 0] * E[:, 2, 2] - E[:, 1, 2] * E[:, 2, 0])
            + E[:, 0, 2] * (E[:, 1, 0] * E[:, 2, 1] - E[:, 1, 1] * E[:, 2, 0]))
        A = np.abs(E)
        perm = (A[:, 0, 0] * (A[:, 1, 1] * A[:, 2, 2] + A[:, 1, 2] * A[:, 2, 1])
                + A[:, 0, 1] * (A[:, 1, 0] * A[:, 2, 2] + A[:, 1, 2] * A[:, 2, 0])
                + A[:, 0, 2] * (A[:, 1, 0] * A[:, 2, 1] + A[:, 1, 1] * A[:, 2, 0]))
    sure = det > 1e-12 * perm               # the rounding error is below 1e-15 * perm
    bad = 0
    for i in np.flatnonzero(~sure):
        if orient_exact(points[cells[i]]) <= 0:
            bad += 1
    return bad


def check_empty_spheres(points, cells, sample, rng):
    """On *sample* random cells, no input point strictly inside the circumsphere (exact).
    Returns the number of violations found."""
    if len(cells) == 0:
        return 0
    tree = cKDTree(points)
    idx = rng.choice(len(cells), size=min(sample, len(cells)), replace=False)
    scale = float(np.abs(points).max())
    bad = 0
    for i in idx:
        simplex = points[cells[i]]
        c, r2 = circumcenter_exact(simplex)
        cf = np.array([float(x) for x in c])
        rf = math.sqrt(float(r2))
        # generous float pre-selection; every candidate is then decided exactly
        margin = 1e-9 * (rf * rf + float(cf @ cf) + scale * scale)
        rad = math.sqrt(rf * rf + margin)
        cand = np.array([j for j in tree.query_ball_point(cf, rad) if j not in cells[i]], dtype=np.int64)
        if len(cand) == 0:
            continue
        d2 = ((points[cand] - cf) ** 2).sum(axis=1)
        # far enough from the sphere in floating point: decided; the rest exactly
        bad += int((d2 < rf * rf - margin).sum())
        for j in cand[np.abs(d2 - rf * rf) <= margin]:
            q = [_F(x) for x in points[j]]
            if sum((a - b) ** 2 for a, b in zip(q, c)) < r2:
                bad += 1
    return bad


def measure_sum(points, cells):
    """Total volume (area) of the cells, summed with compensation (math.fsum)."""
    if len(cells) == 0:
        return 0.0
    P = points[cells]
    E = P[:, 1:, :] - P[:, :1, :]
    if points.shape[1] == 2:
        v = (E[:, 0, 0] * E[:, 1, 1] - E[:, 0, 1] * E[:, 1, 0]) / 2.0
    else:
        v = (E[:, 0, 0] * (E[:, 1, 1] * E[:, 2, 2] - E[:, 1, 2] * E[:, 2, 1])
             - E[:, 0, 1] * (E[:, 1, 0] * E[:, 2, 2] - E[:, 1, 2] * E[:, 2, 0])
             + E[:, 0, 2] * (E[:, 1, 0] * E[:, 2, 1] - E[:, 1, 1] * E[:, 2, 0])) / 6.0
    return math.fsum(v.tolist())


def hull_measure(points):
    """Volume (area) of the convex hull, by scipy's ConvexHull."""
    return float(ConvexHull(points).volume)


def measures(points, cells):
    """(total measure of the cells, measure of the convex hull), both exactly in rationals
    (the cells' signed measures; the hull by a monotone chain in 2-D, by its facets in 3-D):
    in floating point the cell sum cancels on sets far from the origin (an offset of 1e6 at
    a scale of 0.1) and Qhull gives up on nearly flat ones."""
    X = [tuple(_F(c) for c in p) for p in np.asarray(points)]
    dim = len(X[0])
    fact = 2 if dim == 2 else 6
    cells_measure = sum((det_exact([[a - b for a, b in zip(X[j], X[c[0]])] for j in c[1:]])
                         for c in np.asarray(cells).tolist()), Fraction(0)) / fact
    hull = _hull_area_exact(X) if dim == 2 else _hull_volume_exact(X)
    return float(cells_measure), float(hull)


def _cross2(o, a, b):
    return (a[0] - o[0]) * (b[1] - o[1]) - (a[1] - o[1]) * (b[0] - o[0])


def _hull_2d(P):
    """Convex hull (counter-clockwise, no collinear points) of 2-D points, exactly."""
    P = sorted(set(P))
    lower, upper = [], []
    for p in P:
        while len(lower) >= 2 and _cross2(lower[-2], lower[-1], p) <= 0:
            lower.pop()
        lower.append(p)
    for p in reversed(P):
        while len(upper) >= 2 and _cross2(upper[-2], upper[-1], p) <= 0:
            upper.pop()
        upper.append(p)
    return lower[:-1] + upper[:-1]


def _hull_area_exact(X):
    hull = _hull_2d(X)
    n = len(hull)
    twice = sum((hull[i][0] * hull[(i + 1) % n][1] - hull[(i + 1) % n][0] * hull[i][1]
                 for i in range(n)), Fraction(0)) if n >= 3 else Fraction(0)
    return abs(twice) / 2


def _hull_volume_exact(X):
    """Volume of the convex hull of full-dimensional 3-D points, exactly: every supporting
    plane through three points is a facet; each facet polygon (its points' 2-D hull in the
    plane's dominant projection) is fanned into pyramids from the centroid."""
    P = sorted(set(X))
    n = len(P)
    o = tuple(sum(p[k] for p in P) / n for k in range(3))
    sub = lambda a, b: (a[0] - b[0], a[1] - b[1], a[2] - b[2])  # noqa: E731

    def cross(u, v):
        return (u[1] * v[2] - u[2] * v[1], u[2] * v[0] - u[0] * v[2], u[0] * v[1] - u[1] * v[0])

    def dot(u, v):
        return u[0] * v[0] + u[1] * v[1] + u[2] * v[2]

    seen, total = set(), Fraction(0)
    for i in range(n):
        for j in range(i + 1, n):
            for k in range(j + 1, n):
                nrm = cross(sub(P[j], P[i]), sub(P[k], P[i]))
                if nrm == (0, 0, 0):
                    continue
                d = [dot(nrm, sub(p, P[i])) for p in P]
                if min(d) < 0 < max(d):
                    continue
                on = frozenset(m for m in range(n) if d[m] == 0)
                if on in seen:
                    continue
                seen.add(on)
                axis = max(range(3), key=lambda a: abs(nrm[a]))
                keep = [a for a in range(3) if a != axis]
                proj = {(P[m][keep[0]], P[m][keep[1]]): P[m] for m in on}
                poly = [proj[q] for q in _hull_2d(list(proj))]
                for t in range(1, len(poly) - 1):
                    total += abs(det_exact([sub(poly[0], o), sub(poly[t], o),
                                            sub(poly[t + 1], o)]))
    return total / 6


def check_neighbors(cells, nbrs):
    """Neighbour relation symmetric and consistent with shared faces.  Returns bad count."""
    m, k = cells.shape
    bad = 0
    ii, jj = np.nonzero(nbrs >= 0)
    n = nbrs[ii, jj]
    # the neighbour must point back
    back = (nbrs[n] == ii[:, None]).sum(axis=1)
    bad += int((back != 1).sum())
    # and share the face opposite vertex j: k-1 common vertices, not the opposite one
    face_ok = np.ones(len(ii), dtype=bool)
    for c in range(k):
        v = cells[ii, c]
        present = (cells[n] == v[:, None]).any(axis=1)
        face_ok &= np.where(c == jj, ~present, present)
    bad += int((~face_ok).sum())
    # hull faces (-1) appear once, interior faces twice: key each face by its sorted vertices
    f = np.sort(np.concatenate([np.delete(cells, c, axis=1) for c in range(k)]), axis=1)
    f = f.astype(np.int64)
    nb = np.concatenate([nbrs[:, c] for c in range(k)])
    bits = 21 if k == 4 else 31
    assert cells.max() < (1 << bits)
    key = f[:, 0]
    for c in range(1, k - 1):
        key = (key << bits) | f[:, c]
    order = np.argsort(key, kind="stable")
    ks = key[order]
    starts = np.r_[True, ks[1:] != ks[:-1]]
    grp = np.cumsum(starts) - 1
    cnt = np.bincount(grp)[grp]
    nbs = nb[order]
    bad += int(((cnt == 1) & (nbs != -1)).sum() + ((cnt == 2) & (nbs == -1)).sum() + (cnt > 2).sum())
    return bad


def affine_dim_exact(points):
    """Exact affine dimension of a small point set (0 .. d)."""
    pts = [tuple(_F(c) for c in p) for p in points]
    if not pts:
        return -1
    p0 = pts[0]
    rows = []
    for p in pts[1:]:
        v = [a - b for a, b in zip(p, p0)]
        cand = rows + [v]
        if _rank(cand) > len(rows):
            rows = cand
    return len(rows)


def _rank(rows):
    m = [list(r) for r in rows]
    rank, ncol = 0, len(m[0]) if m else 0
    for c in range(ncol):
        piv = next((i for i in range(rank, len(m)) if m[i][c] != 0), None)
        if piv is None:
            continue
        m[rank], m[piv] = m[piv], m[rank]
        for i in range(len(m)):
            if i != rank and m[i][c] != 0:
                f = m[i][c] / m[rank][c]
                m[i] = [a - f * b for a, b in zip(m[i], m[rank])]
        rank += 1
    return rank


@pytest.fixture(scope="session")
def dl_oracle():
    """The checks above, as a namespace: dl_oracle.check_orientation(points, cells), ..."""
    names = ["det_exact", "orient_exact", "insphere_exact", "circumcenter_exact",
             "check_orientation", "check_empty_spheres", "measure_sum", "hull_measure", "measures",
             "check_neighbors", "affine_dim_exact"]
    return types.SimpleNamespace(**{n: globals()[n] for n in names})
