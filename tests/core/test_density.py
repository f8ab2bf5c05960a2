# SPDX-License-Identifier: LGPL-2.1-or-later
"""Fuzzy superposition, explicit layouts, gradation and node-count control (paper, 3.2)."""
import numpy as np
import pytest
from hypothesis import given, settings, strategies as st
from scipy.integrate import trapezoid
from scipy.spatial import cKDTree

from freecad_fuzzymesh.core import patterns as cp
from freecad_fuzzymesh.core import gradation, nodecount
from freecad_fuzzymesh.core.density import SpacingField
from freecad_fuzzymesh.errors import InputError
import freecad_fuzzymesh as fm

RNG = np.random.default_rng(11)


def several():
    return [cp.UniformCore(4.0),
            cp.HoleCore(cp.Circle((20, 20, 5), (0, 0, 1), 4, 5), 0.5, 12),
            cp.CrackTipCore(cp.Point((40, 10, 5)), 0.3, 8),
            cp.GradedCore(cp.Segment((0, 0, 0), (100, 0, 0)), 1.0, 5, kind="edge",
                          grading="linear"),
            cp.GradedCore(cp.Box((30, 10, 0), (50, 30, 10)), 1.5, 0, kind="region"),
            cp.GradedCore(cp.Sphere((80, 30, 5), 4), 1.0, 3, kind="region",
                          outer_spacing=2.0),
            cp.GradedCore(cp.Point((100, 40, 10)), 0.5, 10, kind="corner",
                          grading="smooth")]


def reference(field, P):
    """The rule written out point by point."""
    out = []
    for x in P:
        best = (0.0, field.base)
        for p in field.patterns:
            if getattr(p, "is_global", False):
                continue
            mu = p.membership(x[None])[0]
            h = p.spacing(x[None])[0]
            if mu > 0 and (mu > best[0] or (mu == best[0] and h < best[1])):
                best = (mu, h)
        out.append(best)
    return np.array(out)


@settings(max_examples=25, deadline=None)
@given(st.integers(0, 2 ** 31 - 1))
def test_max_membership_rule_matches_pointwise_reference(seed):
    P = np.random.default_rng(seed).uniform([-5, -5, -2], [105, 45, 12], (60, 3))
    f = SpacingField(several())
    ref = reference(f, P)
    assert np.allclose(f.membership(P), ref[:, 0])
    assert np.allclose(f.spacing(P), ref[:, 1])
    assert np.allclose(f.scaled(0.5).spacing(P), 0.5 * ref[:, 1])


def test_chunked_evaluation_equals_small_batches():
    f = SpacingField(several())
    P = RNG.uniform([-5, -5, -2], [105, 45, 12], (150_000, 3))
    h = f.spacing(P)
    assert np.array_equal(h[:1000], f.spacing(P[:1000]))
    assert np.array_equal(h[-7:], f.spacing(P[-7:]))
    w = f.winner(P[:2000])
    assert w.min() >= 0 and w.max() < len(f.patterns)


def test_uniform_base_and_ties_to_finer():
    f = SpacingField([cp.UniformCore(4.0), cp.UniformCore(3.0)])
    assert np.all(f.spacing(RNG.random((10, 3))) == 3.0)
    a = cp.GradedCore(cp.Point((0, 0, 0)), 1.0, 5.0, outer_spacing=4.0)
    b = cp.GradedCore(cp.Point((0, 0, 0)), 0.5, 5.0, outer_spacing=4.0, grading="linear")
    f = SpacingField([cp.UniformCore(4.0), a, b])
    assert f.spacing(np.zeros((1, 3)))[0] == 0.5          # both mu = 1 at the core: finer wins
    assert f.min_spacing() == 0.5 and f.max_spacing() == 4.0


@pytest.mark.parametrize("gradation", [None, 1.3])
def test_box_lower_bound_holds_and_follows_the_distance(gradation):
    """min_spacing(lo, hi) bounds the field from below over the box (random boxes, the
    field sampled densely in each), and far from a pattern's anchor it is the pattern's
    graded-out spacing there, not its finest."""
    f = SpacingField(several(), gradation=gradation)
    rng = np.random.default_rng(5)
    for _ in range(60):
        lo = rng.uniform([-10, -10, -5], [110, 50, 15])
        hi = lo + rng.uniform(0.5, 30, 3)
        P = rng.uniform(lo, hi, (4000, 3))
        bound = f.min_spacing(lo, hi)
        assert bound <= f.spacing(P).min() * (1 + 1e-12), (lo, hi)
    # 8 to 12 mm below the crack tip (extent 8) on the edge's segment: the bound is the
    # graded-out spacing there (about 3.4, or 2.2 graded), not the tip's 0.3
    lo, hi = np.array([40.0, -2.0, 4.0]), np.array([41.0, 2.0, 6.0])
    sampled = f.spacing(np.random.default_rng(1).uniform(lo, hi, (2000, 3))).min()
    assert 0.9 * sampled <= f.min_spacing(lo, hi) <= sampled


def test_no_base_pattern():
    with pytest.raises(InputError, match="Uniform"):
        SpacingField([cp.GradedCore(cp.Point((0, 0, 0)), 1.0, 5.0)])
    f = SpacingField([cp.GradedCore(cp.Point((0, 0, 0)), 1.0, 5.0, outer_spacing=3.0)])
    assert f.spacing(np.array([[9.0, 0, 0]]))[0] == 3.0
    with pytest.raises(InputError, match="no node pattern"):
        SpacingField([])
    with pytest.raises(InputError, match="to_core"):
        SpacingField([fm.Uniform(3.0)])


# --------------------------------------------------------------------------- Fig. 4

def fig4_field(crack_spacing=0.3):
    """A hole and a crack tip close together on the x axis, both with explicit layouts."""
    hole = cp.HoleCore(cp.Circle((0, 0, 0), (0, 0, 1), 3.0), 0.5, 9.0)
    tip = cp.CrackTipCore(cp.Point((15, 0, 0)), crack_spacing, 9.0, normal=(0, 0, 1))
    return SpacingField([cp.UniformCore(3.0), hole, tip]), hole, tip


@pytest.mark.parametrize("crack_spacing", [0.3, 0.5])
def test_fig4_superposition_of_hole_and_crack_tip(crack_spacing):
    field, hole, tip = fig4_field(crack_spacing)
    hole, tip = field.patterns[1], field.patterns[2]
    X, owner = field.explicit_nodes(return_owner=True)
    mu_h, mu_t = hole.membership(X), tip.membership(X)
    # 1. every kept node satisfies the max-membership rule of its own pattern
    assert np.all(mu_h[owner == 1] >= mu_t[owner == 1]) and np.all(mu_h[owner == 1] > 0)
    assert np.all(mu_t[owner == 2] >= mu_h[owner == 2]) and np.all(mu_t[owner == 2] > 0)
    assert (owner == 1).sum() > 100 and (owner == 2).sum() > 100
    # both layouts reach into the overlap and lose nodes there (Fig. 4(b) -> 4(e))
    raw_h, raw_t = hole.layout(), tip.layout()
    assert len(X) < len(raw_h) + len(raw_t)
    # 2. the density is the upper envelope of the two (Fig. 4(d)), along the line and off it
    t = np.linspace(-15, 30, 4001)
    for y in (0.0, 2.0, 5.0):
        P = np.column_stack([t, np.full_like(t, y), np.zeros_like(t)])
        mh, mt = hole.membership(P), tip.membership(P)
        assert np.allclose(field.membership(P), np.maximum(mh, mt))
        h = field.spacing(P)
        win_h = (mh >= mt) & (mh > 0)
        win_t = (mt > mh)
        assert np.allclose(h[win_h & ~((mh == mt) & (tip.spacing(P) < hole.spacing(P)))],
                           hole.spacing(P)[win_h & ~((mh == mt) & (tip.spacing(P) <
                                                                  hole.spacing(P)))])
        assert np.allclose(h[win_t], tip.spacing(P)[win_t])
        assert np.all(h[(mh == 0) & (mt == 0)] == 3.0)
        if crack_spacing == 0.5:        # same core and outer spacing: density = max density
            both = (mh > 0) | (mt > 0)
            dens = np.maximum(np.where(mh > 0, 1 / hole.spacing(P), 0),
                              np.where(mt > 0, 1 / tip.spacing(P), 0))
            assert np.allclose(1 / h[both], dens[both])
    # 3. no two kept nodes closer than 0.7 x the finer local spacing
    hx = field.spacing(X)
    pairs = cKDTree(X).query_pairs(hx.max(), output_type="ndarray")
    d = np.linalg.norm(X[pairs[:, 0]] - X[pairs[:, 1]], axis=1)
    assert np.all(d >= 0.7 * np.minimum(hx[pairs[:, 0]], hx[pairs[:, 1]]))
    # the plain superposition of Fig. 4(b) does violate it (the test has teeth)
    R = np.vstack([raw_h, raw_t])
    hr = field.spacing(R)
    pr = cKDTree(R).query_pairs(hr.max(), output_type="ndarray")
    dr = np.linalg.norm(R[pr[:, 0]] - R[pr[:, 1]], axis=1)
    assert np.any(dr < 0.7 * np.minimum(hr[pr[:, 0]], hr[pr[:, 1]]))


def test_explicit_nodes_scale_with_field():
    field, _, _ = fig4_field()
    n1 = len(field.explicit_nodes())
    n2 = len(field.scaled(0.5).explicit_nodes())
    assert 3.0 < n2 / n1 < 5.0                        # planar layouts: about 4x the nodes
    assert len(SpacingField([cp.UniformCore(1.0)]).explicit_nodes()) == 0


# --------------------------------------------------------------------------- gradation

def test_gradation_is_lipschitz_and_below_the_field():
    f = SpacingField(several())
    for q in (1.2, 1.3, 1.5):
        g = gradation.limit(f, q)
        P = RNG.uniform([-5, -5, -2], [105, 45, 12], (20000, 3))
        Q = P + RNG.normal(size=P.shape) * 0.3
        hp, hq = g.spacing(P), g.spacing(Q)
        dist = np.linalg.norm(P - Q, axis=1)
        assert np.all(np.abs(hp - hq) <= (q - 1) * dist * (1 + 1e-6) + 1e-9)
        assert np.all(hp <= f.spacing(P) + 1e-12)
        # the max growth helper agrees
        pairs = np.column_stack([np.arange(len(P)), np.arange(len(P)) + len(P)])
        assert gradation.max_growth(g, np.vstack([P, Q]), pairs) <= (q - 1) * (1 + 1e-6)


def test_gradation_leaves_a_slow_field_alone_and_smooths_a_jump():
    hole = cp.HoleCore(cp.Circle((0, 0, 0), (0, 0, 1), 3.0), 0.5, 30.0, grading="linear")
    f = SpacingField([cp.UniformCore(3.0), hole])     # slope 2.5 / 30 < 0.3
    P = RNG.uniform(-40, 40, (5000, 3))
    assert np.allclose(f.graded(1.3).spacing(P), f.spacing(P), rtol=1e-3)
    box = cp.GradedCore(cp.Box((0, 0, 0), (1, 1, 1)), 0.2, 0.0, kind="region")
    g = SpacingField([cp.UniformCore(5.0), box]).graded(1.25)
    x = np.array([[0.5, 0.5, 0.5], [2.0, 0.5, 0.5], [100, 0, 0]])
    assert g.spacing(x) == pytest.approx([0.2, 0.2 + 0.25 * 1.0, 5.0], rel=2e-3)
    # scaling keeps the limit
    gs = g.scaled(2.0)
    assert gs.gradation == 1.25
    assert gs.spacing(x[1:2])[0] == pytest.approx(0.4 + 0.25, rel=2e-3)


def test_bad_gradation_ratio():
    f = SpacingField([cp.UniformCore(1.0)])
    for bad in (1.0, 0.5, -2, "a", float("inf")):
        with pytest.raises(InputError, match="gradation ratio"):
            gradation.limit(f, bad)


# --------------------------------------------------------------------------- node count

def box_samples(field, L=(20.0, 10.0, 5.0)):
    lo, hi = np.zeros(3), np.array(L)
    inside = lambda P: np.all((P >= lo) & (P <= hi), axis=1)  # noqa: E731
    V = np.array([[x, y, z] for x in (0, L[0]) for y in (0, L[1]) for z in (0, L[2])])
    T = np.array([[0, 1, 3], [0, 3, 2], [4, 6, 7], [4, 7, 5], [0, 4, 5], [0, 5, 1],
                  [2, 3, 7], [2, 7, 6], [0, 2, 6], [0, 6, 4], [1, 5, 7], [1, 7, 3]])
    edges = [np.array([V[a], V[b]]) for a, b in
             [(0, 1), (0, 2), (0, 4), (1, 3), (1, 5), (2, 3), (2, 6), (3, 7), (4, 5), (4, 6),
              (5, 7), (6, 7)]]
    return nodecount.DomainSamples.build(field, bbox=(lo, hi), inside=inside, surface=(V, T),
                                         edges=edges, n_vertices=8)


def test_integrals_of_a_uniform_field_are_exact():
    f = SpacingField([cp.UniformCore(0.5)])
    s = box_samples(f)
    iv, i_s, ie = s.integrals(f)
    assert iv == pytest.approx(1000 / 0.125, rel=1e-9)
    assert i_s == pytest.approx(2 * (200 + 100 + 50) / 0.25, rel=1e-9)
    assert ie == pytest.approx(4 * 35 / 0.5, rel=1e-9)


def test_volume_integral_of_a_graded_field_converges():
    p = cp.GradedCore(cp.Point((0, 0, 0)), 0.2, 4.0, grading="linear", outer_spacing=2.0)
    f = SpacingField([cp.UniformCore(2.0), p])
    inside = lambda P: np.linalg.norm(P, axis=1) <= 6.0  # noqa: E731
    vp, vw = nodecount.volume_quadrature(f, ((-6, -6, -6), (6, 6, 6)), inside, refine=0.5)
    iv = np.sum(vw / f.spacing(vp) ** 3)
    r = np.linspace(0, 6, 200001)
    h = np.minimum(0.2 + 1.8 * r / 4.0, 2.0)
    exact = trapezoid(4 * np.pi * r ** 2 / h ** 3, r)
    assert iv == pytest.approx(exact, rel=0.02)


def test_volume_integral_sees_a_fine_zone_between_the_samples():
    """A fine zone far smaller than the root cells (50), more than its extent away from
    every cell centre and corner (all on multiples of 25): the anchor seeds make the octree
    refine to it; without them the integral misses it."""
    zone = cp.GradedCore(cp.Box((510, 510, 235), (515, 515, 240)), 0.5, 8.0, kind="region",
                         outer_spacing=50.0)
    f = SpacingField([cp.UniformCore(50.0), zone])
    bbox = ((0, 0, 0), (1000, 1000, 500))
    inside = lambda P: np.ones(len(P), bool)  # noqa: E731
    vp, vw = nodecount.volume_quadrature(f, bbox, inside, refine=1.0, max_cells=500_000)
    iv = float(np.sum(vw / f.spacing(vp) ** 3))
    blind, bw = nodecount.volume_quadrature(f, bbox, inside, refine=1.0, max_cells=500_000,
                                            seeds=np.zeros((0, 3)))
    iv_blind = float(np.sum(bw / f.spacing(blind) ** 3))
    base = 5e8 / 50.0 ** 3
    # the zone's core alone: 125 mm^3 at h = 0.5, 1000 in the integral
    assert iv - base > 1000
    assert iv_blind - base < 0.1 * (iv - base)
    seeds = nodecount.anchor_seeds(f)
    assert len(seeds) == 9 and np.allclose(seeds[0], (512.5, 512.5, 237.5))


def test_scale_for_target_hits_the_prediction():
    c = {"volume": 0.7, "surface": 0.4, "edge": 1.0}
    f = SpacingField([cp.UniformCore(1.0),
                      cp.GradedCore(cp.Point((10, 5, 2.5)), 0.2, 4.0)])
    s = box_samples(f)
    for target in (2000, 8000):
        k = nodecount.scale_for_target(f, target, s, constants=c)
        assert nodecount.predict(f.scaled(k), s, c) == pytest.approx(target, rel=1e-6)
        g = f.graded(1.3)
        k = nodecount.scale_for_target(g, target, s, constants=c)
        assert nodecount.predict(g.scaled(k), s, c) == pytest.approx(target, rel=1e-3)
    # with the domain as keywords; a graded field gets samples rebuilt for the finer field
    g = SpacingField([cp.UniformCore(1.0),
                      cp.GradedCore(cp.Point((5, 2.5, 2.5)), 0.2, 2.0)]).graded(1.3)
    kw = _box_kw((10.0, 5.0, 5.0))
    k = nodecount.scale_for_target(g, 3000, constants=c, **kw)
    assert k < 0.5
    fine = nodecount.DomainSamples.build(g.scaled(k), **kw)
    assert nodecount.predict(g.scaled(k), fine, c) == pytest.approx(3000, rel=0.03)
    with pytest.raises(InputError, match="target"):
        nodecount.scale_for_target(f, 0, s)
    with pytest.raises(InputError, match="vertices"):
        nodecount.scale_for_target(f, 5, s, constants=c)


def _box_kw(L=(20.0, 10.0, 5.0)):
    lo, hi = np.zeros(3), np.array(L)
    return dict(bbox=(lo, hi), inside=lambda P: np.all((P >= lo) & (P <= hi), axis=1))


def test_fit_packing_recovers_constants():
    rows = []
    for iv, i_s, ie in ((1000, 600, 120), (2300, 1150, 180), (9000, 3300, 300)):
        rows.append(dict(Iv=iv, Is=i_s, Ie=ie, n_vertices=8,
                         nodes=8 + 0.75 * iv + 0.3 * i_s + 0.9 * ie))
    c, res = nodecount.fit_packing(rows)
    assert c["volume"] == pytest.approx(0.75) and c["surface"] == pytest.approx(0.3)
    assert np.max(np.abs(res)) < 1e-9


# --------------------------------------------------------------------------- plots

def test_plots_write_png(tmp_path):
    from freecad_fuzzymesh.core import plots
    field, _, _ = fig4_field()
    a = tmp_path / "line.png"
    b = tmp_path / "slice.png"
    plots.plot_line(field, (-12, 0, 0), (28, 0, 0), path=str(a), nodes=field.explicit_nodes())
    plots.plot_slice(field.graded(1.3), (8, 0, 0), (1, 0, 0), (0, 1, 0), (44, 26), n=80,
                     path=str(b))
    assert a.stat().st_size > 5000 and b.stat().st_size > 5000
    t, P, h, mus, env = plots.line_samples(field, (0, 0, 0), (10, 0, 0), 11)
    assert mus.shape == (3, 11) and np.allclose(env, mus.max(axis=0))


@settings(max_examples=15, deadline=None)
@given(st.integers(0, 2 ** 31 - 1), st.integers(2, 4))
def test_explicit_nodes_rule_for_random_pattern_sets(seed, count):
    r = np.random.default_rng(seed)
    specs = [(r.choice(["hole", "tip", "shell"]), r.uniform(0, 20), r.uniform(0, 10),
              r.uniform(0.3, 1.0), r.uniform(4.0, 9.0)) for _ in range(count)]
    pats = [cp.UniformCore(3.0)]
    for kind, x, y, h, ext in specs:
        if kind == "hole":
            pats.append(cp.HoleCore(cp.Circle((x, y, 0), (0, 0, 1), 2.0), h, ext))
        elif kind == "tip":
            pats.append(cp.CrackTipCore(cp.Point((x, y, 0)), h, ext, normal=(0, 0, 1)))
        else:
            pats.append(cp.CrackTipCore(cp.Point((x, y, 0)), h, ext))
    f = SpacingField(pats)
    X, own = f.explicit_nodes(return_owner=True)
    mus = np.array([p.membership(X) for p in f.patterns])
    assert np.all(mus[own, np.arange(len(X))] >= mus.max(axis=0))
    if len(X) > 1:
        hx = f.spacing(X)
        pr = cKDTree(X).query_pairs(hx.max(), output_type="ndarray")
        d = np.linalg.norm(X[pr[:, 0]] - X[pr[:, 1]], axis=1)
        assert np.all(d >= 0.7 * np.minimum(hx[pr[:, 0]], hx[pr[:, 1]]))
