# SPDX-License-Identifier: LGPL-2.1-or-later
"""The Zienkiewicz-Zhu estimate (core.fe, core.estimate) on meshes of a box, numpy only.

A displacement field the elements represent exactly (linear for tetra4, quadratic for
tetra10) has a stress field the patch recovery reproduces, so the indicator is zero to
round-off; a smooth field that they do not gives an estimate that falls as h^p, i.e. as
N^(-p/3) in the node count."""
import math

import numpy as np
import pytest
from hypothesis import given, settings, strategies as st

from freecad_fuzzymesh.core import estimate as es, fe
from freecad_fuzzymesh.errors import InputError
from tetmesh import box

E, NU = 210000.0, 0.3


def test_mass_matrices_are_the_exact_integrals():
    M1 = fe.mass_matrix("tetra4")
    assert np.allclose(M1 * 20, np.ones((4, 4)) + np.eye(4), atol=1e-14)
    M2 = fe.mass_matrix("tetra10") * 420
    assert np.allclose(np.diag(M2), [6] * 4 + [32] * 6)
    assert np.allclose(M2, M2.T)
    assert math.isclose(fe.mass_matrix("tetra10").sum(), 1.0, rel_tol=1e-14)
    # corner-corner 1, corner to the mid of an edge through it -4, else -6; mid-mid 16 or
    # 8 (opposite edges)
    assert M2[0, 1] == pytest.approx(1) and M2[0, 4] == pytest.approx(-4)
    assert M2[0, 5] == pytest.approx(-6) and M2[4, 9] == pytest.approx(8)
    assert M2[4, 5] == pytest.approx(16)


@pytest.mark.parametrize("etype", ["tetra4", "tetra10"])
def test_shape_functions(etype):
    n = fe.nodes_per_element(etype)
    assert np.allclose(fe.shape_values(etype, fe.NODE_XI[:n]), np.eye(n))
    xi = np.random.default_rng(0).dirichlet(np.ones(4), 20)[:, 1:]
    assert np.allclose(fe.shape_values(etype, xi).sum(axis=1), 1.0)
    d = fe.shape_derivatives(etype, xi)
    assert np.allclose(d.sum(axis=1), 0.0)
    eps = 1e-6
    for k in range(3):
        step = np.zeros(3)
        step[k] = eps
        fd = (fe.shape_values(etype, xi + step) - fe.shape_values(etype, xi - step)) / (2 * eps)
        assert np.allclose(fd, d[:, :, k], atol=1e-8)


def test_element_stresses_of_the_kernel_match_numpy():
    """fm_tet_stresses (C) against fe.displacement_gradients (numpy), on tetra10 with curved
    edges (mid-side nodes moved off the chords) and straight ones."""
    X, T = box(3, order=2, jitter=0.2, seed=9)
    rng = np.random.default_rng(4)
    mids = np.unique(T[:40, 4:])
    X = X.copy()
    X[mids] += rng.uniform(-0.02, 0.02, (len(mids), 3))
    U = 1e-3 * np.stack([np.sin(X[:, 0]), X[:, 1] ** 2, X[:, 0] * X[:, 2]], axis=1)
    D = fe.elasticity(E, NU)
    Y, S, Sn = es.element_fields(X, T, "tetra10", U, D)
    xi_s, _ = fe.gauss4()
    ref = fe.voigt(fe.displacement_gradients(X[T], U[T], "tetra10",
                                             np.vstack([xi_s, fe.NODE_XI]))) @ D.T
    assert np.allclose(S, ref[:, :4], rtol=1e-10, atol=1e-12)
    assert np.allclose(Sn, ref[:, 4:], rtol=1e-10, atol=1e-12)
    assert np.allclose(Y, fe.shape_values("tetra10", xi_s) @ X[T])
    # and both against the plain isoparametric gradients
    G, _ = fe.gradients(X[T], "tetra10", xi_s)
    assert np.allclose(fe.strains(U[T], G) @ D.T, S, rtol=1e-10, atol=1e-12)
    flat = X.copy()
    flat[T[0, :4]] = flat[T[0, 0]]
    with pytest.raises(InputError, match="singular Jacobian"):
        es.element_fields(flat, T, "tetra10", U, D)


def test_elasticity_and_compliance_are_inverse():
    assert np.allclose(fe.elasticity(E, NU) @ fe.compliance(E, NU), np.eye(6), atol=1e-12)
    with pytest.raises(InputError, match="Poisson"):
        fe.elasticity(E, 0.5)
    with pytest.raises(InputError, match="Young"):
        fe.elasticity(-1.0, 0.3)


def _affine(X, seed):
    rng = np.random.default_rng(seed)
    return X @ rng.normal(size=(3, 3)).T * 1e-3 + rng.normal(size=3)


@pytest.mark.parametrize("etype,order", [("tetra4", 1), ("tetra10", 2)])
@pytest.mark.parametrize("recovery", ["spr", "average"])
def test_patch_test_linear_field_gives_zero(etype, order, recovery):
    X, T = box(4, order=order, jitter=0.25, seed=3)
    r = es.estimate(X, T, etype, _affine(X, 1), E, NU, recovery=recovery)
    assert r.energy_norm > 0.1
    assert r.error_norm <= 1e-12 * r.energy_norm
    assert r.indicator.max() <= 1e-12 * r.energy_norm
    # the recovered stress is the exact constant stress
    assert np.allclose(r.recovered, r.recovered[0], atol=1e-9 * np.abs(r.recovered).max())


def test_patch_test_quadratic_field_on_tetra10_gives_zero():
    X, T = box(4, order=2, jitter=0.25, seed=5)
    x, y, z = X.T
    U = 1e-3 * np.stack([x * x + y * z, y * y - 0.3 * x * z, z * x + 0.5 * y * y], axis=1)
    r = es.estimate(X, T, "tetra10", U, E, NU)
    assert r.error_norm <= 1e-11 * r.energy_norm
    # a field the elements do not represent (cubic) is seen
    c = es.estimate(X, T, "tetra10", U * X[:, :1], E, NU)
    assert c.error_norm > 1e-3 * c.energy_norm


@settings(max_examples=15, deadline=None)
@given(seed=st.integers(0, 10_000), n=st.integers(2, 4), jitter=st.floats(0.0, 0.3))
def test_patch_test_random_affine_fields(seed, n, jitter):
    X, T = box(n, size=(2.0, 1.0, 0.5), order=2, jitter=jitter, seed=seed)
    r = es.estimate(X, T, "tetra10", _affine(X, seed), E, NU)
    assert r.error_norm <= 1e-11 * r.energy_norm


def _smooth(X):
    x, y, z = X.T
    return 1e-3 * np.stack([np.sin(2 * x) * np.cos(y), np.cos(1.5 * y + z), np.sin(x + z)], 1)


@pytest.mark.parametrize("etype,order,sizes,rate", [("tetra4", 1, (4, 8, 16), 1 / 3),
                                                    ("tetra10", 2, (3, 6, 12), 2 / 3)])
def test_estimate_falls_at_the_element_rate(etype, order, sizes, rate):
    """Interpolated smooth field: eta ~ h^p, N ~ h^-3, so eta ~ N^(-p/3)."""
    rows = []
    for n in sizes:
        X, T = box(n, order=order)
        r = es.estimate(X, T, etype, _smooth(X), E, NU)
        rows.append((len(X), r.error_norm))
    N, eta = np.array(rows).T
    slope = np.polyfit(np.log(N), np.log(eta), 1)[0]
    assert -rate - 0.08 < slope < -rate + 0.05, (slope, rows)


def test_two_materials_are_recovered_apart():
    """A bar of two materials in series under the same uniaxial stress: each half has a
    uniform strain of its own, so the estimate is zero although the strain jumps."""
    X, T = box(4, size=(2.0, 1.0, 1.0), order=1)
    cx = X[T].mean(axis=1)[:, 0]
    Es = np.where(cx < 1.0, E, E / 3)
    sigma = 10.0
    x = X[:, 0]
    ux = np.where(x <= 1.0, sigma / E * x, sigma / E + sigma / (E / 3) * (x - 1.0))
    U = np.stack([ux, -NU * sigma * X[:, 1] / np.where(x <= 1.0, E, E / 3),
                  -NU * sigma * X[:, 2] / np.where(x <= 1.0, E, E / 3)], axis=1)
    # the lateral contraction differs between the halves; keep the field compatible by
    # leaving it out (a pure axial field): stresses then differ only in their lateral parts
    U[:, 1:] = 0.0
    r = es.estimate(X, T, "tetra4", U, Es, NU)
    assert r.error_norm <= 1e-12 * r.energy_norm
    one = es.estimate(X, T, "tetra4", U, E, NU)
    assert one.error_norm > 1e-3 * one.energy_norm


def test_bad_input_is_named():
    X, T = box(2, order=1)
    with pytest.raises(InputError, match="tetra4 and tetra10"):
        es.estimate(X, T[:, :3], "tria3", np.zeros_like(X), E, NU)
    with pytest.raises(InputError, match="one displacement vector a node"):
        es.estimate(X, T, "tetra4", np.zeros((3, 3)), E, NU)
    with pytest.raises(InputError, match="do not exist"):
        es.estimate(X, T + len(X), "tetra4", np.zeros_like(X), E, NU)
    with pytest.raises(InputError, match="Poisson"):
        es.estimate(X, T, "tetra4", np.zeros_like(X), E, 0.7)
    with pytest.raises(InputError, match="unknown recovery"):
        es.estimate(X, T, "tetra4", np.zeros_like(X), E, NU, recovery="magic")


def test_given_boundary_faces_give_the_same_estimate():
    X, T = box(4, order=2, jitter=0.2, seed=8)
    U = _smooth(X)
    a = es.estimate(X, T, "tetra10", U, E, NU)
    t = T[:, :4].astype(np.int64)
    faces = np.sort(np.concatenate([t[:, [0, 1, 2]], t[:, [0, 1, 3]], t[:, [0, 2, 3]],
                                    t[:, [1, 2, 3]]]), axis=1)
    u, cnt = np.unique(faces, axis=0, return_counts=True)
    b = es.estimate(X, T, "tetra10", U, E, NU, boundary=u[cnt == 1])
    assert np.allclose(a.indicator, b.indicator) and np.allclose(a.recovered, b.recovered)
