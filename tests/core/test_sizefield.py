# SPDX-License-Identifier: LGPL-2.1-or-later
"""The geometry's graded size field (core.sizefield) and its place in the superposition:
exact against brute force, Lipschitz at the ratio, a bound that never coarsens."""
import numpy as np
import pytest
from hypothesis import given, settings, strategies as st

from freecad_fuzzymesh.core import sizefield as sf
from freecad_fuzzymesh.core import patterns as cp
from freecad_fuzzymesh.core.density import SpacingField
from freecad_fuzzymesh.core.rays import RayTarget
from freecad_fuzzymesh.errors import InputError


def random_sources(rng, k, spread=100.0):
    return sf.Sources(rng.uniform(0, spread, (k, 3)), rng.uniform(0.1, 5.0, k),
                      rng.uniform(0.0, 2.0, k), rng.integers(1, 7, k))


@pytest.mark.parametrize("k", [1, 7, 8, 9, 100, 3000])
def test_field_equals_the_brute_force_minimum_of_cones(k):
    rng = np.random.default_rng(k)
    src = random_sources(rng, k)
    field = sf.SourceField(src, ratio=1.3)
    P = rng.uniform(-20, 120, (4000, 3))
    for scale in (1.0, 0.4, 3.0):
        exact = sf.brute_force(P, src, 0.3, scale)
        assert np.allclose(field.spacing(P, scale=scale), exact, rtol=0, atol=1e-12)
    # in any order of the points (the query starts from the previous winner)
    order = rng.permutation(len(P))
    assert np.allclose(field.spacing(P[order]), sf.brute_force(P[order], src, 0.3))


@settings(max_examples=30, deadline=None)
@given(st.integers(1, 60), st.integers(0, 2 ** 31 - 1), st.floats(1.05, 3.0))
def test_field_is_exact_for_any_sources_and_ratio(k, seed, ratio):
    rng = np.random.default_rng(seed)
    src = sf.Sources(rng.normal(0, 10, (k, 3)), rng.uniform(1e-3, 10, k),
                     rng.uniform(0, 3, k) * (rng.random(k) < 0.5))
    field = sf.SourceField(src, ratio=ratio)
    P = rng.normal(0, 15, (300, 3))
    assert np.allclose(field.spacing(P), sf.brute_force(P, src, ratio - 1.0), atol=1e-12)


def test_a_search_tolerance_stays_within_it_and_below_the_cap():
    rng = np.random.default_rng(8)
    src = random_sources(rng, 3000)
    exact = sf.SourceField(src, ratio=1.5)
    P = rng.uniform(0, 100, (20000, 3))
    cap = rng.uniform(1, 20, len(P))
    h0 = exact.spacing(P, cap=cap)
    for tol in (0.02, 0.1):
        h = sf.SourceField(src, ratio=1.5, tolerance=tol).spacing(P, cap=cap)
        assert np.all(h >= h0 - 1e-12) and np.all(h <= cap)
        assert np.all(h <= h0 / (1 - tol) + 1e-12)
    with pytest.raises(InputError):
        sf.SourceField(src, tolerance=0.5)


def test_winner_and_cap():
    rng = np.random.default_rng(3)
    src = random_sources(rng, 500)
    field = sf.SourceField(src, ratio=1.3)
    P = rng.uniform(0, 100, (2000, 3))
    h, who = field.spacing(P, winner=True)
    s = field.sources                       # the winner indexes the field's own order
    d = np.linalg.norm(P - s.points[who], axis=1)
    assert np.allclose(h, s.h[who] + 0.3 * np.maximum(d - s.radius[who], 0.0))
    cap = rng.uniform(0, 3, len(P))
    hc, wc = field.spacing(P, cap=cap, winner=True)
    assert np.allclose(hc, np.minimum(cap, h))
    assert np.all(wc[cap < h] == -1)


def test_the_field_grows_at_most_at_the_ratio():
    rng = np.random.default_rng(4)
    src = random_sources(rng, 800)
    for ratio in (1.2, 1.3, 1.6):
        field = sf.SourceField(src, ratio=ratio)
        P = rng.uniform(0, 100, (20000, 3))
        Q = P + rng.normal(0, 1.0, P.shape)
        slope = np.abs(field.spacing(P) - field.spacing(Q)) / np.linalg.norm(P - Q, axis=1)
        assert slope.max() <= ratio - 1.0 + 1e-9
        # and it is tight somewhere: the cones do grow at the full slope
        assert slope.max() > 0.9 * (ratio - 1.0)


def test_box_minimum_is_a_lower_bound_and_exact_on_points():
    rng = np.random.default_rng(5)
    src = random_sources(rng, 600)
    field = sf.SourceField(src)
    lo = rng.uniform(0, 100, (200, 3))
    hi = lo + rng.uniform(0, 15, (200, 3))
    m = field.box_min(lo, hi)
    X = lo[:, None, :] + rng.random((200, 300, 3)) * (hi - lo)[:, None, :]
    v = field.spacing(X.reshape(-1, 3)).reshape(200, 300).min(axis=1)
    assert np.all(m <= v + 1e-12)
    assert np.allclose(field.box_min(lo, lo), field.spacing(lo))


def test_empty_and_bad_sources():
    field = sf.SourceField(sf.Sources())
    assert np.all(np.isinf(field.spacing(np.zeros((5, 3)))))
    with pytest.raises(InputError):
        sf.Sources([[0, 0, 0]], [0.0])
    with pytest.raises(InputError):
        sf.Sources([[0, 0, np.nan]], [1.0])
    with pytest.raises(InputError):
        sf.SourceField(sf.Sources([[0, 0, 0]], [1.0]), ratio=1.0)


def bound(points, h, radius=0.0, ratio=1.3):
    return sf.FeatureSizeCore(sf.Sources(points, h, radius, sf.THICKNESS), ratio)


def test_bound_is_the_minimum_with_the_user_field_and_never_coarsens():
    hole = cp.HoleCore(cp.Circle((0, 0, 0), (0, 0, 1), 5.0), spacing=0.5, extent=15.0)
    user = SpacingField([cp.UniformCore(4.0), hole])
    geo = bound([[30, 0, 0], [3, 0, 0]], [0.8, 2.0])
    both = SpacingField([cp.UniformCore(4.0), hole, geo])
    rng = np.random.default_rng(6)
    P = rng.uniform(-40, 40, (20000, 3))
    hu = user.spacing(P)
    hg = geo.spacing(P)
    assert np.allclose(both.spacing(P), np.minimum(hu, hg))
    assert np.all(both.spacing(P) <= hu + 1e-12)           # never coarser than the user's
    mu, h, who = both.evaluate(P)
    finer = hg < hu
    assert np.all(mu[finer] == 1.0) and np.all(who[finer] == 2)
    assert np.all(who[~finer] != 2)
    # node-count control scales the bound's spacings, not its slope
    s2 = both.scaled(2.0)
    assert np.allclose(s2.spacing(P), np.minimum(2.0 * hu, geo.spacing(P, scale=2.0)))


def test_bound_follows_a_steeper_gradation_limit_of_the_field():
    geo = bound([[0, 0, 0]], [0.5], ratio=1.5)
    f = SpacingField([cp.UniformCore(10.0), geo], gradation=1.2)
    x = np.array([[5.0, 0, 0]])
    assert f.spacing(x)[0] == pytest.approx(0.5 + 0.2 * 5.0)
    g = SpacingField([cp.UniformCore(10.0), geo], gradation=2.0)
    assert g.spacing(x)[0] == pytest.approx(0.5 + 0.5 * 5.0)


def test_bound_removes_layout_nodes_where_it_is_finer():
    hole = cp.HoleCore(cp.Circle((0, 0, 0), (0, 0, 1), 5.0), spacing=1.0, extent=10.0)
    alone = SpacingField([cp.UniformCore(4.0), hole]).explicit_nodes()
    geo = bound([[8.0, 0, 0]], [0.2])
    X = SpacingField([cp.UniformCore(4.0), hole, geo]).explicit_nodes()
    assert 0 < len(X) < len(alone)
    f = SpacingField([cp.UniformCore(4.0), hole])
    assert np.all(geo.spacing(X) >= f.spacing(X) - 1e-12)


def test_min_and_max_spacing_with_a_bound():
    geo = bound([[0, 0, 0], [50, 0, 0]], [0.1, 1.0], radius=[0.0, 1.0])
    f = SpacingField([cp.UniformCore(4.0), geo])
    assert f.min_spacing() == pytest.approx(0.1)
    assert f.max_spacing() == pytest.approx(4.0)
    # over a box far from the finest source, the bound there
    assert f.min_spacing((48, -1, -1), (52, 1, 1)) == pytest.approx(1.0)
    assert f.min_spacing((20, 0, 0), (21, 0, 0)) == pytest.approx(
        min(0.1 + 0.3 * 20, 1.0 + 0.3 * 28, 4.0))
    with pytest.raises(InputError):
        SpacingField([geo])


def test_sources_coarser_than_every_user_spacing_are_dropped():
    geo = bound([[0, 0, 0], [10, 0, 0]], [1.0, 9.0])
    f = SpacingField([cp.UniformCore(4.0), geo])
    assert len(f.bounds[0].sources) == 1


def test_rays_first_hit_on_a_box_surface():
    # the unit cube's 12 triangles, outward
    V = np.array([[0, 0, 0], [1, 0, 0], [1, 1, 0], [0, 1, 0],
                  [0, 0, 1], [1, 0, 1], [1, 1, 1], [0, 1, 1]], float)
    T = np.array([[0, 2, 1], [0, 3, 2], [4, 5, 6], [4, 6, 7], [0, 1, 5], [0, 5, 4],
                  [2, 3, 7], [2, 7, 6], [1, 2, 6], [1, 6, 5], [0, 4, 7], [0, 7, 3]])
    tgt = RayTarget(V, T)
    O = np.array([[0.5, 0.5, 0.0], [0.2, 0.3, 0.5], [0.5, 0.5, 2.0], [0.5, 0.5, 0.5]])
    D = np.array([[0, 0, 1], [1, 0, 0], [0, 0, 1], [0, 0, -3.0]])
    t, tri = tgt.first_hit(O, D, tmin=1e-9)
    assert t[0] == pytest.approx(1.0) and tri[0] in (2, 3)
    assert t[1] == pytest.approx(0.8) and tri[1] in (8, 9)
    assert np.isinf(t[2]) and tri[2] == -1
    assert t[3] == pytest.approx(0.5)
    t, _ = tgt.first_hit(O, D, tmax=[0.5, 0.5, 9, 9], tmin=1e-9)
    assert np.isinf(t[0]) and np.isinf(t[1])
    rng = np.random.default_rng(1)
    O = rng.uniform(0.01, 0.99, (500, 3))
    D = rng.normal(size=(500, 3))
    t, _ = tgt.first_hit(O, D)
    D /= np.linalg.norm(D, axis=1)[:, None]
    X = O + t[:, None] * D
    assert np.isfinite(t).all()
    assert (np.isclose(X, 0, atol=1e-9) | np.isclose(X, 1, atol=1e-9)).any(axis=1).all()


def test_merged_sources_are_fewer_and_never_coarser():
    # clusters of near-identical sources, as the feature scan makes them along a fillet
    rng = np.random.default_rng(5)
    centres = rng.uniform(0, 100, (40, 3))
    pts = np.repeat(centres, 50, axis=0) + rng.normal(0, 0.05, (2000, 3))
    h = np.repeat(rng.uniform(0.5, 4.0, 40), 50) * rng.uniform(0.9, 1.1, 2000)
    src = sf.Sources(pts, h, rng.uniform(0, 0.3, 2000), rng.integers(1, 7, 2000))
    merged = src.merged()
    assert len(merged) < len(src) / 5
    slope = 0.3
    P = np.vstack([rng.uniform(-10, 110, (3000, 3)), pts[::7] + rng.normal(0, 0.5, (286, 3))])
    exact = sf.brute_force(P, src, slope)
    got = sf.brute_force(P, merged, slope)
    assert np.all(got <= exact + 1e-12)               # never coarser
    # finer by at most one spacing level and the slope over the grown radius
    grow = np.sqrt(3) * sf.MERGE_CELL * sf.MERGE_LEVEL * h.max()
    assert np.all(got >= exact / sf.MERGE_LEVEL - slope * grow - 1e-12)
    # every source's reason survives with its finest member
    assert set(np.unique(merged.reason)) <= set(np.unique(src.reason))


def test_merged_keeps_sources_that_are_apart():
    rng = np.random.default_rng(6)
    src = sf.Sources(rng.uniform(0, 1000, (50, 3)), rng.uniform(0.5, 1.0, 50))
    assert src.merged() is src


def lattice_lines(rng, n_lines, per_line, lo, hi, step):
    """Points as the mesher asks for them: runs of consecutive points along lines."""
    start = rng.uniform(lo, hi, (n_lines, 3))
    axis = np.eye(3)[rng.integers(0, 3, n_lines)] * step[:, None]
    return (start[:, None, :] + np.arange(per_line)[None, :, None] * axis[:, None, :]).reshape(-1, 3)


@pytest.mark.parametrize("seed", [0, 1])
@pytest.mark.parametrize("tol", [0.0, 0.02])
def test_values_and_winners_against_brute_force_on_coherent_and_spread_points(seed, tol):
    # the evaluation may share work between consecutive points (blocks, a neighbour's
    # search); every point must still get its own answer: clusters of fine sources beside
    # large balls, runs of points along lines and scattered ones, caps mixed with NaN
    rng = np.random.default_rng(seed)
    k = 4000
    centres = np.vstack([rng.normal(30, 3, (k // 2, 3)), rng.uniform(0, 100, (k - k // 2, 3))])
    src = sf.Sources(centres, np.exp(rng.uniform(np.log(0.05), np.log(8.0), k)),
                     rng.uniform(0, 6.0, k) * (rng.random(k) < 0.3))
    field = sf.SourceField(src, ratio=1.5, tolerance=tol)
    P = np.vstack([lattice_lines(rng, 100, 40, -10, 110, rng.uniform(0.05, 2.0, 100)),
                   rng.uniform(-20, 120, (1500, 3)), rng.normal(30, 4, (1000, 3))])
    cap = rng.uniform(0.5, 30, len(P))
    cap[rng.random(len(P)) < 0.3] = np.nan
    for scale, slope, c in ((1.0, None, None), (0.7, 0.25, cap), (2.0, 1.0, cap)):
        g = field.slope if slope is None else slope
        exact = sf.brute_force(P, src, g, scale)
        capped = exact if c is None else np.fmin(exact, c)
        h, who = field.spacing(P, scale=scale, cap=c, slope=slope, winner=True)
        s = field.sources                       # the winner indexes the field's own order
        assert np.all(h >= capped - 1e-12)
        assert np.all(h <= capped / (1 - tol) + 1e-12)
        if c is not None:
            assert np.all(~(h > c))                          # never above a cap
        won = who >= 0
        d = np.linalg.norm(P[won] - s.points[who[won]], axis=1)
        v = scale * s.h[who[won]] + g * np.maximum(d - s.radius[who[won]], 0.0)
        assert np.allclose(h[won], v, rtol=0, atol=1e-12)    # the winner gives the value
        stayed = np.inf if c is None else np.where(np.isnan(c), np.inf, c)
        assert np.all(h[~won] == np.broadcast_to(stayed, h.shape)[~won])


def test_exact_where_large_coarse_balls_share_the_tree_with_fine_points():
    """The second bound of a node (its centres' box, the smallest h - g r): fine points on
    a plane beside large balls of coarse spacing (a thick wall's sources by a fillet's), at
    the build's slope, a shallower and a steeper one, and scales that keep or drop it."""
    rng = np.random.default_rng(11)
    fine = np.column_stack([rng.uniform(0, 40, 3000), rng.uniform(0, 40, 3000), np.zeros(3000)])
    big = rng.uniform(0, 40, (400, 3))
    src = sf.Sources(np.vstack([fine, big]),
                     np.concatenate([rng.uniform(0.1, 0.4, 3000), rng.uniform(2.0, 4.0, 400)]),
                     np.concatenate([np.zeros(3000), rng.uniform(3.0, 8.0, 400)]))
    field = sf.SourceField(src, ratio=1.5)
    P = np.vstack([rng.uniform(-5, 45, (3000, 3)),
                   np.stack(np.meshgrid(*[np.linspace(0, 40, 15)] * 3, indexing="ij"),
                            axis=-1).reshape(-1, 3)])
    for scale, slope in ((1.0, None), (1.0, 0.2), (1.0, 0.9), (0.5, None), (2.0, 0.9)):
        g = 0.5 if slope is None else slope
        exact = sf.brute_force(P, src, g, scale)
        assert np.allclose(field.spacing(P, scale=scale, slope=slope), exact, rtol=0,
                           atol=1e-12)
        lo = P[:200] - 1.0
        assert (field.box_min(lo, P[:200] + 1.0, scale=scale, slope=slope)
                <= exact[:200] + 1e-12).all()
    # with the mesher's tolerance: within it, never above the cap
    tol = sf.SourceField(src, ratio=1.5, tolerance=0.02)
    exact = sf.brute_force(P, src, 0.5)
    got = tol.spacing(P, cap=np.full(len(P), 3.0))
    assert (got <= np.minimum(exact / 0.98, 3.0) + 1e-12).all()
    assert (got >= np.minimum(exact, 3.0) - 1e-12).all()
