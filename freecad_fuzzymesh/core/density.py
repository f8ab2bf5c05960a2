# SPDX-License-Identifier: LGPL-2.1-or-later
"""Spacing field h(x) from node patterns by fuzzy superposition (paper, section 3.2).

Each numeric pattern k (see :mod:`.patterns`) has a membership mu_k(x) in [0, 1] (1 on its
core, 0 from its extent on) and a spacing law h_k(x).  The patterns combine by the paper's rule:

1. **Spacing.**  At each point the pattern with the largest membership gives the spacing::

       h(x) = s * h_k(x)     with  k = argmax_j mu_j(x)

   where ``s`` is the field's scale factor (node-count control).  Ties go to the finer
   spacing.  Global patterns (``Uniform``) have mu = 0 everywhere, so they give the spacing
   only where no local pattern reaches; a local pattern takes part only where mu_k > 0.  With
   several Uniform patterns the finest one is the base.  Without any, the base is the largest
   outer spacing of the local patterns.

2. **Explicit nodes.**  A node p of pattern A's layout (rings, rosette) is kept only where
   mu_A(p) >= mu_B(p) for every other pattern B (the paper's rule for Fig. 4), and
   mu_A(p) > 0.  Kept nodes of different patterns that end up closer than 0.7 x the finer
   local spacing, min(h(p), h(q)), are then thinned: the node with the larger own membership
   stays (the earlier pattern on a tie), which removes the "extra nodes" of Fig. 4(b).

3. **Gradation** (optional, ``gradation=ratio``, see :mod:`.gradation`): the spacing is then
   capped by a cone of slope ``ratio - 1`` grown out of every pattern's own law, so that it
   never grows by more than ``ratio`` from one node to the next.

Most patterns are laws of the distance from an anchor (``distance``, ``law_of_distance``).
A pattern that is a field sampled on a mesh (the result pattern, :mod:`.resultfield`)
answers for points directly instead: ``law_at(P)`` gives its membership, spacing and where
it is in force, ``cone(P, ratio, scale)`` its own graded envelope; it takes part in the
superposition by the same rule (rules 1 to 3), and so under rule 4 below.

4. **Bounds** (the geometry's feature-size pattern, ``core.sizefield.FeatureSizeCore``):
   a bound does not compete by membership; it caps the spacing that rules 1 and 3 give::

       h(x) = min( h_user(x), h_geo(x) )

   Its membership is 1 where h_geo(x) < h_user(x) (it wins there, and rule 2 then keeps
   no other pattern's layout node) and 0 elsewhere, so it never coarsens a user pattern's
   zone.  h_geo is graded on its own (slope ``ratio - 1`` of the bound, or of the field's
   gradation limit when that is steeper); the scale factor ``s`` multiplies its spacings
   too (node-count control scales the whole field; the gradation slopes, ball radii and the
   explicit layouts' rule do not change).

Spacing means node spacing, the distance between neighbouring nodes.
"""
import numpy as np

from ..errors import InputError


def _points(P):
    return np.ascontiguousarray(P, dtype=np.float64).reshape(-1, 3)


CHUNK = 65536          # points per pass: keeps the temporaries in cache


def _lookup(d, step, vals, slope):
    """Linear interpolation in a table sampled every ``step`` from 0, continued with
    ``slope`` past its end (+inf stays +inf)."""
    last = len(vals) - 1
    u = d * (1.0 / step)
    far = u > last
    np.minimum(u, last, out=u)
    i = np.minimum(u.astype(np.int64), last - 1)
    f = u - i
    out = vals[i] * (1.0 - f)
    out += vals[i + 1] * f
    if far.any():
        out[far] = vals[last] + slope * (d[far] - last * step)
    return out


def _cull(P, lo, hi):
    """Indices of the points of P inside the box [lo, hi] (x first, then y and z on the
    survivors: most points fail the first test)."""
    x = P[:, 0]
    m = x >= lo[0]
    m &= x <= hi[0]
    idx = np.flatnonzero(m)
    if idx.size == 0:
        return idx
    y = P[idx, 1]
    z = P[idx, 2]
    m = y >= lo[1]
    m &= y <= hi[1]
    m &= z >= lo[2]
    m &= z <= hi[2]
    return idx[m]


def min_spacing_over(field, lo, hi, default=None):
    """(B,) lower bounds of *field*'s spacing over the boxes [lo_j, hi_j] ((B, 3) each): in
    one call where the field can (``SpacingField.min_spacing_boxes``), box by box where it
    bounds one box (``min_spacing(lo, hi)``), *default* where it cannot (None: the field's
    global ``min_spacing()``)."""
    lo = np.asarray(lo, dtype=np.float64).reshape(-1, 3)
    hi = np.asarray(hi, dtype=np.float64).reshape(-1, 3)
    many = getattr(field, "min_spacing_boxes", None)
    if many is not None:
        return np.asarray(many(lo, hi), dtype=np.float64)
    out = np.empty(len(lo))
    for k in range(len(lo)):
        try:
            out[k] = float(field.min_spacing(lo[k], hi[k]))
        except TypeError:
            out[k:] = float(field.min_spacing() if default is None else default)
            break
    return out


class SpacingField:
    """The combined node spacing of a list of numeric patterns (rule in the module docstring).

    ``patterns``: numeric patterns (``core.patterns``).  Local patterns whose outer spacing was
    left open get the base spacing.  ``scale`` multiplies every spacing (extents stay).
    ``gradation``: None, or the largest allowed growth ratio between neighbouring nodes (> 1).

    ``spacing(P)``       (N,) node spacing at (N, 3) points
    ``membership(P)``    (N,) largest membership (the paper's density curve, Fig. 4(d))
    ``winner(P)``        (N,) index into ``patterns`` of the pattern that gives the spacing
                         (-1 where the base comes from local patterns' outer spacing)
    ``evaluate(P)``      (membership, spacing, winner) in one pass
    ``explicit_nodes()`` (K, 3) layout nodes that survive the max-membership rule
    ``scaled(f)``        the same field with every spacing times f
    """

    def __init__(self, patterns, scale=1.0, gradation=None):
        if not patterns:
            raise InputError("no node pattern given: add at least a Uniform(spacing=...) pattern")
        pats = list(patterns)
        for p in pats:
            if not hasattr(p, "membership") or not hasattr(p, "spacing"):
                raise InputError("%r is not a numeric node pattern: pass pattern.to_core()" % (p,))
        glob = [p for p in pats if getattr(p, "is_global", False)]
        if glob:
            base = min(p.h for p in glob)
        else:
            given = [p.ho for p in pats if getattr(p, "ho", None) is not None]
            base = max(given) if given else None
            if base is None:
                raise InputError("no base spacing: add a Uniform(spacing=...) pattern, or give "
                                 "the local patterns an outer_spacing")
        self.base = float(base)
        self.patterns = [p.resolved(self.base) for p in pats]
        user = [p for p in self.patterns if not getattr(p, "is_bound", False)]
        if not user:
            raise InputError("the feature-size pattern only bounds the spacing: add a "
                             "Uniform(spacing=...) pattern")
        # a bound's sources that are coarser than every user spacing can never win
        hmax_user = max(p.max_spacing() for p in user)
        self.patterns = [p.pruned(hmax_user) if getattr(p, "is_bound", False) else p
                         for p in self.patterns]
        self.scale = float(scale)
        if not np.isfinite(self.scale) or self.scale <= 0:
            raise InputError("the spacing scale factor must be positive, got %r" % (scale,))
        if gradation is not None:
            from .gradation import check_ratio
            gradation = check_ratio(gradation)
        self.gradation = gradation
        self._local = [(k, p) for k, p in enumerate(self.patterns)
                       if not getattr(p, "is_global", False) and not getattr(p, "is_bound", False)]
        self._bounds = [(k, p) for k, p in enumerate(self.patterns)
                        if getattr(p, "is_bound", False)]
        self._base_index = next((k for k, p in enumerate(self.patterns)
                                 if getattr(p, "is_global", False) and p.h == self.base), -1)
        self._tables = None
        self._suffix = {}

    # ------------------------------------------------------------------ evaluation
    def __call__(self, points):
        return self.spacing(points)

    def _graded_tables(self):
        if self._tables is None:
            from .gradation import cone_table
            hmax = self.max_spacing()
            self._tables = [None if hasattr(p, "law_at") else
                            cone_table(p, self.gradation, self.scale, hmax)
                            for _, p in self._local]
        return self._tables

    def _suffix_min(self, j):
        """min(psi[i:]) of pattern j's cone table, for every i (cached)."""
        if j not in self._suffix:
            psi = self._graded_tables()[j][3]
            self._suffix[j] = np.minimum.accumulate(psi[::-1])[::-1]
        return self._suffix[j]

    def _graded_reach(self):
        """Largest anchor distance at which each pattern's cone still matters."""
        return [None if t is None else len(t[3]) * t[2] for t in self._graded_tables()]

    def _evaluate(self, P, owner=False):
        if len(P) <= CHUNK:
            return self._evaluate_chunk(P, owner)
        parts = [self._evaluate_chunk(P[s:s + CHUNK], owner) for s in range(0, len(P), CHUNK)]
        mu = np.concatenate([p[0] for p in parts])
        h = np.concatenate([p[1] for p in parts])
        who = np.concatenate([p[2] for p in parts]) if owner else None
        return mu, h, who

    def _evaluate_chunk(self, P, owner):
        n = len(P)
        if n == 0:
            z = np.zeros(0)
            return z, z, (np.zeros(0, np.int64) if owner else None)
        best_mu = np.zeros(n)
        best_h = np.full(n, self.base)
        who = np.full(n, self._base_index, dtype=np.int64) if owner else None
        graded = self.gradation is not None
        if graded:
            tables = self._graded_tables()
            cone = np.full(n, np.inf)
            reach = self._graded_reach()
        else:
            reach = [getattr(p, "r1", None) for _, p in self._local]
        # a spatially coherent chunk (the mesher's bucketed candidates) skips most patterns
        # (per-column reductions: a reduction over axis 0 of an (N, 3) array is far slower)
        plo = np.array([P[:, 0].min(), P[:, 1].min(), P[:, 2].min()]) if n else np.zeros(3)
        phi = np.array([P[:, 0].max(), P[:, 1].max(), P[:, 2].max()]) if n else np.zeros(3)
        for j, (k, pat) in enumerate(self._local):
            sampled = hasattr(pat, "law_at")
            if graded and not sampled:
                lo, hi, step, vals, slope = tables[j]
            else:
                lo, hi = pat.lo, pat.hi
            if np.any(lo > phi) or np.any(hi < plo):
                continue
            idx = _cull(P, lo, hi)
            if idx.size == 0:
                continue
            if sampled:
                mu, h, f = pat.law_at(P[idx])
                if graded:
                    cone[idx] = np.minimum(cone[idx], pat.cone(P[idx], self.gradation,
                                                               self.scale))
                if not f.all():
                    idx, mu, h = idx[f], mu[f], h[f]
                    if idx.size == 0:
                        continue
            else:
                d = pat.distance(P[idx], reach[j])
                if graded:
                    cone[idx] = np.minimum(cone[idx], _lookup(d, step, vals, slope))
                f = pat.in_force(d)
                if not f.all():
                    idx = idx[f]
                    d = d[f]
                    if idx.size == 0:
                        continue
                mu, h = pat.law_of_distance(d)
            bm = best_mu[idx]
            bh = best_h[idx]
            take = (mu > bm) | ((mu == bm) & (h < bh))
            if not take.all():
                idx, mu, h = idx[take], mu[take], h[take]
            best_mu[idx] = mu
            best_h[idx] = h
            if owner:
                who[idx] = k
        best_h *= self.scale
        if graded:
            np.minimum(best_h, cone, out=best_h)
        for k, bound in self._bounds:
            hb = bound.spacing(P, self.scale, cap=best_h, gradation=self.gradation)
            finer = hb < best_h
            if finer.any():
                best_h[finer] = hb[finer]
                best_mu[finer] = 1.0
                if owner:
                    who[finer] = k
        return best_mu, best_h, who

    def spacing(self, points):
        return self._evaluate(_points(points))[1]

    def membership(self, points):
        return self._evaluate(_points(points))[0]

    def winner(self, points):
        return self._evaluate(_points(points), owner=True)[2]

    def evaluate(self, points):
        """(membership, spacing, winner) in one pass."""
        return self._evaluate(_points(points), owner=True)

    def min_spacing(self, lo=None, hi=None):
        """A lower bound of the spacing: everywhere, or (with ``lo``, ``hi``) over that box."""
        if lo is None:
            return min(p.min_spacing() for p in self.patterns) * self.scale
        return float(self.min_spacing_boxes(lo, hi)[0])

    def min_spacing_boxes(self, lo, hi):
        """(B,) lower bounds of the spacing over the boxes [lo_j, hi_j] ((B, 3) each).

        The superposition takes the base or a pattern's law where it is in force, and the
        graded field the smaller of that and the cones: each is bounded over a box from the
        box's distance to the anchor's bounding box (a lower bound of the anchor distance),
        the laws and cones growing with the distance; the bounds (the geometry's sources)
        by their own box query."""
        lo = np.asarray(lo, dtype=np.float64).reshape(-1, 3)
        hi = np.asarray(hi, dtype=np.float64).reshape(-1, 3)
        out = np.full(len(lo), self.base * self.scale)
        graded = self.gradation is not None
        tables = self._graded_tables() if graded else None
        for j, (k, pat) in enumerate(self._local):
            table = tables[j] if graded else None
            plo, phi = (table[0], table[1]) if table is not None else (pat.lo, pat.hi)
            meets = np.all((plo <= hi) & (phi >= lo), axis=1)
            if not meets.any():
                continue
            if not hasattr(pat, "law_of_distance"):
                out[meets] = np.minimum(out[meets], pat.min_spacing() * self.scale)
                continue
            alo, ahi = pat.anchor.bbox()
            d0 = np.linalg.norm(np.maximum(0.0, np.maximum(alo - hi[meets], lo[meets] - ahi)),
                                axis=1)
            if table is not None:
                step, psi = table[2], table[3]
                i = (d0 // step).astype(np.int64)
                ok = i < len(psi)
                b = np.full(len(d0), np.inf)
                b[ok] = self._suffix_min(j)[i[ok]]
            else:
                f = pat.in_force(d0)
                h0 = pat.law_of_distance(d0)[1]
                if pat.ho is not None:
                    h0 = np.minimum(h0, pat.ho)
                b = np.where(f, h0 * self.scale, np.inf)
            out[meets] = np.minimum(out[meets], b)
        for k, bound in self._bounds:
            out = np.minimum(out, bound.box_min(lo, hi, self.scale, self.gradation))
        return out

    def max_spacing(self):
        return max(p.max_spacing() for p in self.patterns
                   if not getattr(p, "is_bound", False)) * self.scale

    @property
    def bounds(self):
        """The bound patterns (the geometry's feature-size pattern), in pattern order."""
        return [p for _, p in self._bounds]

    def without_bounds(self):
        """The same field without its bounds (the user's patterns alone)."""
        return SpacingField([p for p in self.patterns if not getattr(p, "is_bound", False)],
                            self.scale, self.gradation)

    def scaled(self, factor):
        return SpacingField(self.patterns, self.scale * float(factor), self.gradation)

    def graded(self, ratio):
        return SpacingField(self.patterns, self.scale, ratio)

    # ------------------------------------------------------------------ explicit layouts
    def explicit_nodes(self, return_owner=False, min_distance=0.7):
        """Layout nodes that survive the superposition, (K, 3) float64.

        A node p of pattern A's layout is kept when mu_A(p) > 0 and mu_A(p) >= mu_B(p) for
        every other pattern B (paper, section 3.2); then, of two kept nodes closer than
        ``min_distance`` x min(h(p), h(q)), the one with the smaller own membership goes (the
        later pattern on a tie).  With ``return_owner`` also the (K,) index into ``patterns``
        of each node's pattern."""
        X_all, mu_all, own_all = [], [], []
        for k, pat in self._local:
            X = pat.layout(self.scale)
            if X is None or len(X) == 0:
                continue
            X = _points(X)
            mu_own = _membership(pat, X)
            keep = mu_own > 0
            for k2, other in self._local:
                if k2 == k:
                    continue
                idx = _cull(X, other.lo, other.hi)
                if idx.size:
                    keep[idx] &= mu_own[idx] >= _membership(other, X[idx])
            if self._bounds and keep.any():
                # where the geometry's bound is finer than the user's patterns it wins
                idx = np.flatnonzero(keep)
                h_user = self.without_bounds().spacing(X[idx])
                for _, bound in self._bounds:
                    hb = bound.spacing(X[idx], self.scale, cap=h_user, gradation=self.gradation)
                    keep[idx[hb < h_user]] = False
            X_all.append(X[keep])
            mu_all.append(mu_own[keep])
            own_all.append(np.full(int(keep.sum()), k, dtype=np.int64))
        if not X_all:
            X = np.zeros((0, 3))
            return (X, np.zeros(0, np.int64)) if return_owner else X
        X = np.vstack(X_all)
        mu = np.concatenate(mu_all)
        own = np.concatenate(own_all)
        if len(X) > 1 and min_distance > 0:
            h = self.spacing(X)
            order = np.lexsort((own, -mu))                 # larger mu first, then pattern order
            X, mu, own, h = X[order], mu[order], own[order], h[order]
            keep = _thin(X, min_distance * h)
            X, own = X[keep], own[keep]
        return (X, own) if return_owner else X


def _membership(pat, X):
    """The membership of a local pattern at the points X (0 where it is not in force)."""
    if hasattr(pat, "law_at"):
        mu, _, f = pat.law_at(X)
        return np.where(f, mu, 0.0)
    return pat.law_of_distance(pat.distance(X))[0]


def _thin(X, r):
    """Greedy thinning in the given priority order: node i stays unless an earlier kept node
    j lies closer than min(r_i, r_j)."""
    n = len(X)
    try:
        from scipy.spatial import cKDTree
        lists = cKDTree(X).query_ball_point(X, r)
    except ImportError:                                          # pragma: no cover
        lists = []
        for i in range(n):
            dd = np.sqrt(((X - X[i]) ** 2).sum(1))
            lists.append(np.flatnonzero(dd < r[i]).tolist())
    keep = np.ones(n, bool)
    for i in range(n):
        nb = lists[i]
        if len(nb) <= 1:
            continue
        for j in nb:
            if j < i and keep[j]:
                if np.linalg.norm(X[i] - X[j]) < min(r[i], r[j]):
                    keep[i] = False
                    break
    return keep
