# SPDX-License-Identifier: LGPL-2.1-or-later
"""Point location in tetrahedral meshes and the Lipschitz envelope on their edges
(core.locate, C kernel meshfield.c), against brute force and scipy; both kernels of the
adaptive loop (meshfield.c, spr.c) under AddressSanitizer and UBSan."""
import numpy as np
import pytest
from hypothesis import given, settings, strategies as st
from scipy.sparse import coo_matrix
from scipy.sparse.csgraph import dijkstra

from freecad_fuzzymesh.core import locate
from freecad_fuzzymesh.errors import InputError
from tetmesh import box


def _check_inside(X, T, P, elem, lam, inside):
    assert inside.all()
    assert (lam >= -1e-9).all() and np.allclose(lam.sum(axis=1), 1.0)
    Q = np.einsum("nk,nkc->nc", lam, X[T[elem]])
    assert np.abs(Q - P).max() < 1e-9


@settings(max_examples=10, deadline=None)
@given(seed=st.integers(0, 1000), n=st.integers(2, 8), jitter=st.floats(0.0, 0.3))
def test_points_inside_are_found_in_their_tetrahedron(seed, n, jitter):
    X, T = box(n, size=(2.0, 1.0, 0.5), jitter=jitter, seed=seed, origin=(-1.0, 3.0, 7.0))
    rng = np.random.default_rng(seed)
    P = rng.uniform(0.001, 0.999, (2000, 3)) * [2.0, 1.0, 0.5] + [-1.0, 3.0, 7.0]
    P = np.vstack([P, X[:50], X[T[:20]].mean(axis=1)])       # nodes and centroids too
    loc = locate.TetLocator(X, T)
    _check_inside(X, T, P, *loc.locate(P))


def test_strongly_graded_mesh():
    """Sizes from 1e-5 to 0.15 (x -> x^4 towards a corner): every level of the grids."""
    X, T = box(16, jitter=0.2, seed=2)
    X = X ** 4
    loc = locate.TetLocator(X, T)
    rng = np.random.default_rng(1)
    P = np.vstack([rng.uniform(0, 1, (3000, 3)) ** 4, rng.uniform(0.001, 0.999, (3000, 3))])
    _check_inside(X, T, P, *loc.locate(P))


def test_points_outside_get_the_nearest_boundary_tetrahedron():
    X, T = box(6, jitter=0.2, seed=4)
    loc = locate.TetLocator(X, T)
    rng = np.random.default_rng(3)
    P = rng.uniform(0.0, 1.0, (3000, 3))
    axis = rng.integers(0, 3, len(P))
    off = rng.uniform(1e-4, 0.05, len(P)) * rng.choice([-1, 1], len(P))
    P[np.arange(len(P)), axis] = np.where(off < 0, off, 1.0 + off)
    elem, lam, inside = loc.locate(P)
    assert not inside.any()
    assert (lam >= 0).all() and np.allclose(lam.sum(axis=1), 1.0)
    Q = np.einsum("nk,nkc->nc", lam, X[T[elem]])
    gap = np.abs(off)
    assert (np.linalg.norm(Q - P, axis=1) <= 2.0 * gap + 1e-12).all()
    far = np.array([[10.0, 10.0, 10.0], [-5.0, 0.5, 0.5], [0.5, 0.5, 1e6]])
    elem, lam, inside = loc.locate(far)
    assert not inside.any() and (elem >= 0).all() and (lam >= 0).all()


def test_interpolation_of_a_linear_field_is_exact_inside():
    X, T = box(5, jitter=0.25, seed=7)
    v = 3.0 * X[:, 0] - 2.0 * X[:, 1] + 0.5 * X[:, 2] + 1.0
    P = np.random.default_rng(2).uniform(0.01, 0.99, (500, 3))
    loc = locate.TetLocator(X, T)
    assert np.allclose(loc.interpolate(P, v), 3 * P[:, 0] - 2 * P[:, 1] + 0.5 * P[:, 2] + 1)


def test_bad_input():
    X, T = box(2)
    with pytest.raises(InputError, match="do not exist"):
        locate.TetLocator(X, T + 1000)
    with pytest.raises(InputError, match=r"\(M, 4\)"):
        locate.TetLocator(X, T[:0])


def _reference_envelope(v, E, w, g):
    n = len(v)
    G = coo_matrix((np.concatenate([g * w, v]),
                    (np.concatenate([E[:, 0], np.full(n, n)]),
                     np.concatenate([E[:, 1], np.arange(n)]))), shape=(n + 1, n + 1)).tocsr()
    G = G + G.T
    return dijkstra(G, directed=False, indices=n)[:n]


@settings(max_examples=10, deadline=None)
@given(seed=st.integers(0, 1000), slope=st.floats(0.05, 2.0))
def test_lipschitz_envelope_is_the_graph_distance_transform(seed, slope):
    X, T = box(5, jitter=0.25, seed=seed)
    E = locate.mesh_edges(T)
    w = np.linalg.norm(X[E[:, 0]] - X[E[:, 1]], axis=1)
    v = np.random.default_rng(seed).uniform(0.01, 2.0, len(X))
    out = locate.lipschitz_envelope(v, E, w, slope)
    assert np.allclose(out, _reference_envelope(v, E, w, slope), rtol=1e-12, atol=1e-12)
    assert (out <= v + 1e-15).all()
    assert (np.abs(out[E[:, 0]] - out[E[:, 1]]) <= slope * w * (1 + 1e-12) + 1e-15).all()
    # a field that already grades slowly enough is left as it is
    flat = 1.0 + 0.5 * slope * X[:, 0]
    assert np.allclose(locate.lipschitz_envelope(flat, E, w, slope), flat)


SANITIZED = r"""
import os, sys
import numpy as np
sys.path.insert(0, %(root)r)
sys.path.insert(0, %(here)r)
from freecad_fuzzymesh.core import locate
from freecad_fuzzymesh.errors import MemoryLimitError
from tetmesh import box
rng = np.random.default_rng(0)
for n, jitter, power in ((1, 0.0, 1), (3, 0.3, 1), (8, 0.2, 4)):
    X, T = box(n, jitter=jitter, seed=n)
    X = X ** power
    loc = locate.TetLocator(X, T)
    P = np.vstack([rng.uniform(-0.5, 1.5, (5000, 3)), X, [[1e9, -1e9, 0.0]]])
    elem, lam, inside = loc.locate(P)
    assert (elem >= 0).all() and (elem < len(T)).all()
    E = locate.mesh_edges(T)
    w = np.linalg.norm(X[E[:, 0]] - X[E[:, 1]], axis=1)
    locate.lipschitz_envelope(rng.uniform(0.1, 1.0, len(X)), E, w, 0.3)
from freecad_fuzzymesh.core import estimate, fe
for order, et in ((1, "tetra4"), (2, "tetra10")):
    for n in (1, 2, 4):
        X, T = box(n, order=order, jitter=0.2, seed=n)
        estimate.estimate(X, T, et, 1e-3 * np.sin(X), 2e5, 0.3)
X, T = box(2, order=2)
X[T[0, :4]] = X[T[0, 0]]
try:
    estimate.element_fields(X, T, "tetra10", np.zeros_like(X), fe.elasticity(2e5, 0.3))
    raise SystemExit("no InputError")
except Exception as exc:
    assert "singular" in str(exc), exc
flat = np.array([[0, 0, 0], [1, 0, 0], [0, 1, 0], [1, 1, 0], [0, 0, 1.0]])
locate.TetLocator(flat, [[0, 1, 2, 3], [0, 1, 2, 4]]).locate(rng.random((100, 3)))
os.environ["FUZZYMESH_MEMORY_CAP_MB"] = "1"
X, T = box(12)
try:
    locate.TetLocator(X, T); raise SystemExit("no MemoryLimitError")
except MemoryLimitError:
    pass
print("SANITIZED-RUN-OK")
"""


def test_kernel_under_asan_and_ubsan(tmp_path):
    import os
    import shutil
    import subprocess
    import sys
    gcc = shutil.which("gcc")
    rt = gcc and subprocess.run([gcc, "-print-file-name=libasan.so"], capture_output=True,
                                text=True).stdout.strip()
    if not (rt and os.path.isabs(rt) and os.path.exists(rt)):
        pytest.skip("gcc with libasan is needed")
    here = os.path.dirname(os.path.abspath(__file__))
    root = os.path.dirname(os.path.dirname(here))
    env = dict(os.environ, FUZZYMESH_CC=gcc, FUZZYMESH_BUILD_DIR=str(tmp_path / "build"),
               FUZZYMESH_CFLAGS="-fsanitize=address,undefined -fno-omit-frame-pointer "
                                "-fno-sanitize-recover=undefined -g",
               LD_PRELOAD=rt, ASAN_OPTIONS="detect_leaks=0:halt_on_error=1",
               UBSAN_OPTIONS="print_stacktrace=1:halt_on_error=1")
    env.pop("FUZZYMESH_MEMORY_CAP_MB", None)
    res = subprocess.run([sys.executable, "-c", SANITIZED % {"root": root, "here": here}],
                         env=env, capture_output=True, text=True, timeout=600)
    report = res.stdout[-2000:] + "\n" + res.stderr[-4000:]
    for marker in ("AddressSanitizer", "runtime error", "UndefinedBehaviorSanitizer"):
        assert marker not in res.stderr, report
    assert res.returncode == 0 and "SANITIZED-RUN-OK" in res.stdout, report
