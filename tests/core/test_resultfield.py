# SPDX-License-Identifier: LGPL-2.1-or-later
"""The result pattern's numbers (core.resultfield): the new spacing from the indicator, its
grading on the old mesh, and its place in the fuzzy superposition (core.density)."""
import numpy as np
import pytest

from freecad_fuzzymesh.core import gradation, locate, patterns as cp, resultfield as rf
from freecad_fuzzymesh.core.density import SpacingField
from freecad_fuzzymesh.errors import InputError
from tetmesh import box

D = 3


@pytest.mark.parametrize("p", [1, 2])
def test_ratios_meet_the_target_with_the_error_equidistributed(p):
    rng = np.random.default_rng(p)
    eta = rng.uniform(0.01, 1.0, 500) ** 3
    energy = 100.0 * float(np.sum(eta ** 2))
    t = 0.02
    r = rf.element_ratios(eta, energy, p, t, max_ratio=1e9)
    # predicted error after re-meshing at the a-priori rate: the target
    new = np.sum(eta ** 2 * r ** (2 * p))
    assert new == pytest.approx(t * t * (energy + np.sum(eta ** 2)), rel=1e-9)
    # and every new element carries the same error
    per_element = eta ** 2 * r ** (2 * p + D)
    assert np.allclose(per_element, per_element[0], rtol=1e-9)
    # finer where the error is larger
    assert np.all(np.diff(r[np.argsort(eta)]) <= 1e-12)


def test_ratios_are_clipped_per_step():
    eta = np.array([1e-12, 1.0, 1e3])
    r = rf.element_ratios(eta, 1.0, 1, 0.05, max_ratio=3.0)
    assert r.min() >= 1 / 3 - 1e-15 and r.max() <= 3 + 1e-15
    assert r[0] == pytest.approx(3.0) and r[2] == pytest.approx(1 / 3)
    assert np.all(rf.element_ratios(np.zeros(4), 1.0, 2, 0.05, 2.0) == 2.0)
    with pytest.raises(InputError, match="target_error"):
        rf.element_ratios(eta, 1.0, 1, 5.0, 3.0)
    with pytest.raises(InputError, match="max_ratio"):
        rf.element_ratios(eta, 1.0, 1, 0.05, 1.0)


def _field_on_box(n=6):
    X, T = box(n, size=(10.0, 10.0, 10.0), jitter=0.2, seed=1)
    c = X[T[:, :4]].mean(axis=1)
    # large error near the corner at the origin
    eta = 1.0 / (0.5 + np.linalg.norm(c, axis=1)) ** 3
    size = np.full(len(T), 10.0 / n * 1.3)
    h = rf.spacing_from_estimate(X, T, eta, size, energy_sq=50 * np.sum(eta ** 2), order=1,
                                 target_error=0.05, max_ratio=4.0, gradation=1.3)
    return X, T, h


def test_spacing_is_finer_at_the_error_and_graded_on_the_mesh():
    X, T, h = _field_on_box()
    assert h[np.argmin(np.linalg.norm(X, axis=1))] == pytest.approx(h.min())
    E = locate.mesh_edges(T)
    w = np.linalg.norm(X[E[:, 0]] - X[E[:, 1]], axis=1)
    assert (np.abs(h[E[:, 0]] - h[E[:, 1]]) <= 0.3 * w * (1 + 1e-9)).all()
    # within the step ratio of the old spacing (mean edge 10/6 * 1.3, / 1.14)
    old = 10.0 / 6 * 1.3 / rf.EDGE_PER_SPACING
    assert h.min() >= old / 4 * (1 - 1e-9) and h.max() <= old * 4 * (1 + 1e-9)


def test_the_pattern_joins_the_superposition():
    X, T, h = _field_on_box()
    core = rf.ResultCore(X, T, h)
    hole = cp.HoleCore(cp.Circle((10, 10, 5), (0, 0, 1), 2.0, 5.0), 0.2, 2.0, core=0.5,
                       rings=False)
    field = SpacingField([cp.UniformCore(5.0), core, hole])
    rng = np.random.default_rng(0)
    P = rng.uniform(0.2, 9.8, (4000, 3))
    mu, hh, who = field.evaluate(P)
    far = np.linalg.norm(P[:, :2] - [10, 10], axis=1) > 4.6      # out of the hole's reach
    # away from the hole the result pattern decides everywhere (it beats the base) ...
    assert (who[far] == 1).all()
    assert np.allclose(hh[far], locate.TetLocator(X, T).interpolate(P[far], h))
    # ... in the hole's core the hole does
    core_pts = np.column_stack([10 - 2.3 * np.ones(50), 10 * np.ones(50),
                                np.linspace(1, 9, 50)])
    mu, hh, who = field.evaluate(core_pts)
    assert (who == 2).all() and np.allclose(hh, 0.2)
    # membership: the normalised density, 1 at the finest spacing
    m = core.membership(X)
    assert m.max() == pytest.approx(1.0) and m.min() >= 0


def test_graded_field_and_points_outside():
    X, T, h = _field_on_box()
    core = rf.ResultCore(X, T, h * np.where(X[:, 0] > 5, 3.0, 1.0))     # a jump to grade
    field = SpacingField([cp.UniformCore(5.0), core], gradation=1.2)
    P = np.random.default_rng(2).uniform(0, 10, (20000, 3))
    E = locate.mesh_edges(np.asarray(__import__("scipy.spatial", fromlist=["Delaunay"])
                                     .Delaunay(P).simplices))
    # growth bounded along the old mesh's edges; inside its (jittered) elements it may
    # exceed the slope by their shape factor
    assert gradation.max_growth(field, P, E) <= 0.2 * 1.5
    out = np.array([[-1.0, 5, 5], [11.0, 5, 5], [5, 5, 10.5]])
    v = core.spacing(out)
    assert (v >= core.hc - 1e-12).all() and (v <= core.ho).all()


def test_bad_values_are_refused():
    X, T = box(2)
    with pytest.raises(InputError, match="positive"):
        rf.ResultCore(X, T, np.zeros(len(X)))
    with pytest.raises(InputError, match="one spacing a node"):
        rf.ResultCore(X, T, np.ones(3))
    with pytest.raises(InputError, match="gradation"):
        rf.graded(X, T, np.ones(len(X)), 1.0)


def test_result_pattern_user_pattern_and_geometry_bound_combine():
    """The three kinds together: the superposition of the user's and the result pattern
    (rules 1-3), then the geometry's bound as h = min(h_user, h_geo) (rule 4)."""
    from freecad_fuzzymesh.core import sizefield as sf
    X, T, h = _field_on_box()
    res = rf.ResultCore(X, T, h)
    hole = cp.HoleCore(cp.Circle((10, 10, 5), (0, 0, 1), 2.0, 5.0), 0.2, 2.0, core=0.5,
                       rings=False)
    geo = sf.FeatureSizeCore(sf.Sources([[10.0, 0.0, 5.0]], [0.05], 0.0, sf.THICKNESS), 1.3)
    for grad in (None, 1.3):
        user = SpacingField([cp.UniformCore(5.0), res, hole], gradation=grad)
        both = SpacingField([cp.UniformCore(5.0), res, hole, geo], gradation=grad)
        P = np.random.default_rng(3).uniform(0.2, 9.8, (6000, 3))
        hu, hg = user.spacing(P), geo.spacing(P, cap=user.spacing(P), gradation=grad)
        mu, hb, who = both.evaluate(P)
        assert np.allclose(hb, np.minimum(hu, hg))
        finer = hg < hu
        assert finer.any() and (~finer).any()
        assert (who[finer] == 3).all() and (mu[finer] == 1.0).all()
        # where the bound is coarser, the user's and the result pattern keep their say
        _, _, who_u = user.evaluate(P)
        assert (who[~finer] == who_u[~finer]).all()
        assert set(np.unique(who[~finer])) >= {1}
        # a box lower bound over all three (the result pattern has no cone table)
        lo, hi = np.array([0.5, 0.5, 0.5]), np.array([3.0, 3.0, 3.0])
        inside = np.all((P >= lo) & (P <= hi), axis=1)
        assert both.min_spacing(lo, hi) <= hb[inside].min() + 1e-12
