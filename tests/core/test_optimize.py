# SPDX-License-Identifier: LGPL-2.1-or-later
"""Sliver removal: flips on hand-built configurations, invariants on jittered meshes."""
import math

import numpy as np
import pytest
from hypothesis import given, settings, strategies as st

from freecad_fuzzymesh.core import optimize, quality as q
from freecad_fuzzymesh.core.mesh import TET_FACES
from freecad_fuzzymesh.core.smooth import hull_faces
from freecad_fuzzymesh.errors import InputError


def orient(x, t):
    t = np.array(t, dtype=np.int32).reshape(-1, 4)
    neg = q.tet_volumes(x, t) < 0
    t[neg] = t[neg][:, [0, 2, 1, 3]]
    return t


def kuhn_box(n, jitter, seed=0):
    """A cube lattice of n^3 cells, 6 tetrahedra each; interior nodes jittered, face nodes
    jittered in their face, edge and corner nodes exact."""
    rng = np.random.default_rng(seed)
    g = np.stack(np.meshgrid(*[np.arange(n + 1)] * 3, indexing="ij"), -1).reshape(-1, 3).astype(float)
    idx = lambda i, j, k: (i * (n + 1) + j) * (n + 1) + k
    tets = []
    perms = [(0, 1, 2), (0, 2, 1), (1, 0, 2), (1, 2, 0), (2, 0, 1), (2, 1, 0)]
    for i in range(n):
        for j in range(n):
            for k in range(n):
                for p in perms:
                    c = [i, j, k]
                    vs = [idx(*c)]
                    for axis in p:
                        c[axis] += 1
                        vs.append(idx(*c))
                    tets.append(vs)
    on = (g == 0) | (g == n)
    nface = on.sum(axis=1)
    d = rng.uniform(-jitter, jitter, g.shape)
    d[on] = 0.0
    d[nface >= 2] = 0.0
    t = orient(g, tets)
    x = g + d
    while True:  # halve the jitter of the nodes of inverted tetrahedra until none is left
        bad = np.unique(t[q.tet_volumes(x, t) <= 0].ravel())
        if not len(bad):
            return x, t, nface
        d[bad] *= 0.5
        x = g + d


def faces_of(t):
    f = np.concatenate([t[:, list(face)] for face in TET_FACES])
    return np.sort(f, axis=1)


def check_valid(x, t):
    assert (q.tet_volumes(x, t) > 0).all()
    key, cnt = np.unique(faces_of(t), axis=0, return_counts=True)
    assert cnt.max() <= 2  # manifold: every face on one or two tetrahedra


def qmin(x, t):
    d = q.tet_dihedral_angles(x, t)
    return np.minimum(np.sin(np.radians(d)), 1).min()


def test_edge_removal_3_2():
    # three flat tetrahedra around a long edge de through the triangle abc: 3 -> 2
    s3 = math.sqrt(3) / 2
    x = np.array([[0, 0, 0], [1, 0, 0], [0.5, s3, 0], [0.5, s3 / 3, 0.8], [0.5, s3 / 3, -0.8]])
    t = orient(x, [[0, 1, 3, 4], [1, 2, 3, 4], [2, 0, 3, 4]])
    before = qmin(x, t)
    st_ = {}
    x2, t2 = optimize.improve(x, t, hull_faces(t), work_dihedral=60, stats=st_)
    assert st_["edge_removals"] == 1 and len(t2) == 2
    check_valid(x2, t2)
    assert math.fsum(q.tet_volumes(x2, t2)) == pytest.approx(math.fsum(q.tet_volumes(x, t)))
    assert qmin(x2, t2) > before
    assert set(map(tuple, faces_of(t2))) >= set(map(tuple, np.sort(hull_faces(t), 1)))


def test_flip_2_3():
    # two flat tetrahedra on a big triangle abc, apexes d and e close to it: 2 -> 3
    s3 = math.sqrt(3) / 2
    x = np.array([[0, 0, 0], [1, 0, 0], [0.5, s3, 0], [0.5, s3 / 3, 0.25], [0.5, s3 / 3, -0.25]])
    t = orient(x, [[0, 1, 2, 3], [0, 1, 2, 4]])
    st_ = {}
    x2, t2 = optimize.improve(x, t, hull_faces(t), work_dihedral=60, smoothing=False, stats=st_)
    assert st_["flips23"] == 1 and len(t2) == 3
    check_valid(x2, t2)
    assert qmin(x2, t2) > qmin(x, t)
    # every new tetrahedron holds the new edge de
    assert all(3 in row and 4 in row for row in t2)


def test_flip_2_3_refused_on_a_boundary_face():
    s3 = math.sqrt(3) / 2
    x = np.array([[0, 0, 0], [1, 0, 0], [0.5, s3, 0], [0.5, s3 / 3, 0.25], [0.5, s3 / 3, -0.25]])
    t = orient(x, [[0, 1, 2, 3], [0, 1, 2, 4]])
    cons = np.vstack([hull_faces(t), [[0, 1, 2]]])
    x2, t2 = optimize.improve(x, t, cons, work_dihedral=60, smoothing=False)
    assert len(t2) == 2


def test_edge_removal_4_4_octahedron():
    # an octahedron split along its long axis ab: four needles become four tetrahedra
    # around a short diagonal
    x = np.array([[0, 0, 3.0], [0, 0, -3.0], [1, 0, 0], [0, 1, 0], [-1, 0, 0], [0, -1, 0]])
    t = orient(x, [[0, 1, 2, 3], [0, 1, 3, 4], [0, 1, 4, 5], [0, 1, 5, 2]])
    st_ = {}
    x2, t2 = optimize.improve(x, t, hull_faces(t), work_dihedral=60, smoothing=False, stats=st_)
    assert st_["edge_removals"] == 1 and len(t2) == 4
    check_valid(x2, t2)
    assert not any(0 in row and 1 in row for row in t2)
    assert qmin(x2, t2) > qmin(x, t)


def test_smart_smoothing_moves_a_free_vertex():
    # a vertex pushed near a face of its cavity is pulled back to a better place
    x, t, nface = kuhn_box(2, 0.0)
    centre = np.flatnonzero((x == 1).all(axis=1))[0]
    x[centre] += [0.45, 0.4, 0.35]
    t = orient(x, t)
    st_ = {}
    x2, t2 = optimize.improve(x, t, hull_faces(t), work_dihedral=40, flips=False, stats=st_)
    assert st_["moves"] >= 1
    assert np.array_equal(t2, t)
    moved = np.flatnonzero((x2 != x).any(axis=1))
    assert list(moved) == [centre]
    assert qmin(x2, t2) > qmin(x, t)


def run_invariants(n, jitter, seed, fixed_frac=0.0, labels=False):
    x, t, nface = kuhn_box(n, jitter, seed)
    x_shift = x.copy()
    rng = np.random.default_rng(seed + 1)
    fixed = rng.random(len(x)) < fixed_frac
    hull = hull_faces(t)
    lab = (x[t].mean(axis=1)[:, 0] > n / 2).astype(np.int32) if labels else None
    cons = hull
    if labels:
        # the interface between the two labels is a constrained face set
        f = np.concatenate([t[:, list(face)] for face in TET_FACES])
        owner = np.tile(lab, 4)
        key = np.sort(f, axis=1)
        _, inv = np.unique(key, axis=0, return_inverse=True)
        inv = inv.ravel()
        mixed = np.zeros(inv.max() + 1, bool)
        first = np.full(inv.max() + 1, -1)
        for i, (k, o) in enumerate(zip(inv, owner)):
            if first[k] < 0:
                first[k] = o
            elif first[k] != o:
                mixed[k] = True
        cons = np.vstack([hull, key[np.isin(inv, np.flatnonzero(mixed))]])
    st_ = {}
    out = optimize.improve(x, t, cons, fixed_mask=fixed, labels=lab, stats=st_)
    x2, t2 = out[0], out[1]
    np.testing.assert_array_equal(x, x_shift)  # input untouched
    check_valid(x2, t2)
    assert math.fsum(q.tet_volumes(x2, t2)) == pytest.approx(math.fsum(q.tet_volumes(x, t)), rel=1e-12)
    # boundary faces survive, their nodes and fixed nodes stay
    assert set(map(tuple, np.sort(cons, 1))) <= set(map(tuple, faces_of(t2)))
    still = np.zeros(len(x), bool)
    still[cons.ravel()] = True
    still |= fixed
    np.testing.assert_array_equal(x2[still], x[still])
    assert qmin(x2, t2) >= qmin(x, t) - 1e-12
    if labels:
        lab2 = out[2]
        assert len(lab2) == len(t2)
        # each label keeps its volume
        for v in (0, 1):
            assert math.fsum(q.tet_volumes(x2, t2[lab2 == v])) == pytest.approx(
                math.fsum(q.tet_volumes(x, t[lab == v])), rel=1e-12)
    return x, t, x2, t2, st_


def test_jittered_box_improves():
    x, t, x2, t2, st_ = run_invariants(6, 0.3, 3)
    p1 = lambda x, t: np.percentile(q.tet_dihedral_angles(x, t).min(axis=1), 1)
    assert p1(x2, t2) > p1(x, t) + 5.0
    assert st_["edge_removals"] > 0 and st_["moves"] > 0


def test_fixed_nodes_and_labels():
    run_invariants(5, 0.3, 7, fixed_frac=0.3, labels=True)


@settings(max_examples=8, deadline=None)
@given(st.integers(2, 4), st.floats(0.05, 0.35), st.integers(0, 10 ** 6))
def test_invariants_hypothesis(n, jitter, seed):
    run_invariants(n, jitter, seed)


def test_scale_invariance():
    x, t, _ = kuhn_box(4, 0.3, 11)
    hull = hull_faces(t)
    _, ta = optimize.improve(x, t, hull, smoothing=False)
    _, tb = optimize.improve(x * 1e-6, t, hull, smoothing=False)
    _, tc = optimize.improve(x * 1e6, t, hull, smoothing=False)
    assert np.array_equal(ta, tb) and np.array_equal(ta, tc)


def test_bad_input():
    x, t, _ = kuhn_box(1, 0.0)
    with pytest.raises(ValueError):
        optimize.improve(x, t[:, :3], None)
    with pytest.raises(ValueError):
        optimize.improve(x, t + 100, None)
    with pytest.raises(ValueError):
        optimize.improve(x, t, None, fixed_mask=np.zeros(3, bool))
    # an empty mesh comes back empty
    x2, t2 = optimize.improve(x, np.zeros((0, 4), np.int32), None)
    assert len(t2) == 0


SAN_FLAGS = "-fsanitize=address,undefined -fno-omit-frame-pointer -fno-sanitize-recover=undefined -g"
SAN_DRIVER = r"""
import sys
import numpy as np
sys.path.insert(0, %(root)r)
sys.path.insert(0, %(here)r)
from test_optimize import kuhn_box
from freecad_fuzzymesh.core import optimize, smooth, quality as q
from freecad_fuzzymesh.errors import MemoryLimitError
for n, j, seed in ((1, 0.0, 0), (3, 0.3, 1)):
    x, t, nface = kuhn_box(n, j, seed)
    hull = smooth.hull_faces(t)
    lab = (np.arange(len(t)) %% 2).astype(np.int32)
    optimize.improve(x, t, hull)
    optimize.improve(x, t, None, fixed_mask=nface > 0, labels=lab)
    # a flat and an inverted element in the input
    y = x.copy(); t2 = t.copy(); t2[0] = t2[0][[0, 2, 1, 3]]
    optimize.improve(y, t2, hull)
    xs = smooth.smooth_tets(x, t, iterations=3, fixed_mask=nface >= 2,
                            project=lambda ids, p: p)
    smooth.smooth_tets(x, t, iterations=3)
optimize.improve(np.zeros((0, 3)), np.zeros((0, 4), np.int32), None)
g = np.stack(np.meshgrid(np.arange(6.0), np.arange(6.0), indexing="ij"), -1).reshape(-1, 2)
g[(g > 0).all(1) & (g < 5).all(1)] += 0.3
e = np.array([[i * 6 + j, i * 6 + j + 6, i * 6 + j + 7] for i in range(5) for j in range(5)]
             + [[i * 6 + j, i * 6 + j + 7, i * 6 + j + 1] for i in range(5) for j in range(5)], np.int32)
smooth.smooth_surface(np.c_[g, np.zeros(len(g))], e, iterations=3)
import os
os.environ["FUZZYMESH_MEMORY_CAP_MB"] = "0.01"
x, t, nface = kuhn_box(4, 0.3, 3)
try:
    optimize.improve(x, t, None); raise SystemExit("no MemoryLimitError")
except MemoryLimitError:
    pass
print("SANITIZED-RUN-OK")
"""


def _asan_runtime():
    import shutil
    import subprocess
    cc = shutil.which("gcc")
    if not cc:
        return None
    path = subprocess.run([cc, "-print-file-name=libasan.so"], capture_output=True,
                          text=True).stdout.strip()
    return path if path and os.path.isabs(path) and os.path.exists(path) else None


import os  # noqa: E402


@pytest.mark.skipif(_asan_runtime() is None, reason="gcc with libasan is needed")
def test_kernels_under_asan_and_ubsan(tmp_path):
    import shutil
    import subprocess
    import sys
    here = os.path.dirname(os.path.abspath(__file__))
    root = os.path.dirname(os.path.dirname(here))
    env = dict(os.environ)
    env.update({"FUZZYMESH_CC": shutil.which("gcc"), "FUZZYMESH_CFLAGS": SAN_FLAGS,
                "FUZZYMESH_BUILD_DIR": str(tmp_path / "build"), "LD_PRELOAD": _asan_runtime(),
                "ASAN_OPTIONS": "detect_leaks=0:abort_on_error=0:halt_on_error=1",
                "UBSAN_OPTIONS": "print_stacktrace=1:halt_on_error=1"})
    env.pop("FUZZYMESH_MEMORY_CAP_MB", None)
    res = subprocess.run([sys.executable, "-c", SAN_DRIVER % {"root": root, "here": here}],
                         env=env, capture_output=True, text=True, timeout=600)
    report = res.stdout[-3000:] + "\n" + res.stderr[-6000:]
    for marker in ("AddressSanitizer", "runtime error", "UndefinedBehaviorSanitizer"):
        assert marker not in res.stderr, report
    assert res.returncode == 0, report
    assert "SANITIZED-RUN-OK" in res.stdout, report
    assert len(os.listdir(str(tmp_path / "build"))) >= 2


def test_focus_limits_the_work_to_the_flagged_nodes():
    """With a focus, only elements with a flagged node are worked on: no flag leaves the
    mesh as it is, every flag works like no focus, and with one corner of the box flagged
    only the nodes of its elements move and the elements away from them stay."""
    x, t, _ = kuhn_box(6, 0.3, seed=4)
    hull = hull_faces(t)
    none = np.zeros(len(x), bool)
    x0, t0 = optimize.improve(x, t, boundary_faces=hull, focus_mask=none)
    assert np.array_equal(x0, x) and np.array_equal(np.sort(t0, axis=1), np.sort(t, axis=1))
    xa, ta = optimize.improve(x, t, boundary_faces=hull, focus_mask=np.ones(len(x), bool))
    xb, tb = optimize.improve(x, t, boundary_faces=hull)
    assert np.array_equal(xa, xb) and np.array_equal(ta, tb)
    corner = np.linalg.norm(x - x.min(axis=0), axis=1) < 0.3 * np.ptp(x, axis=0).max()
    xc, tc = optimize.improve(x, t, boundary_faces=hull, focus_mask=corner)
    worked = np.zeros(len(x), bool)                       # the nodes of focused elements
    worked[t[corner[t].any(axis=1)].ravel()] = True
    moved = np.linalg.norm(xc - x, axis=1) > 0
    assert moved.any() and not moved[~worked].any()
    far = ~worked[t].any(axis=1)                          # no node shared with those
    kept = {tuple(sorted(e)) for e in tc.tolist()}
    assert far.sum() > len(t) // 3
    assert all(tuple(sorted(e)) in kept for e in t[far].tolist())
    check_valid(xc, tc)


@pytest.mark.parametrize("labels", [False, True])
def test_topology_out_is_the_returned_mesh_s(labels):
    # after flips and moves, the kernel's neighbours and qualities of the
    # compacted elements are those found from scratch on the returned mesh
    from freecad_fuzzymesh.core.conform import tet_neighbours
    from freecad_fuzzymesh.core.topology import TET_FACE_APEX as _APEX
    n = 5
    x, t, _ = kuhn_box(n, 0.3, seed=7)
    hull = hull_faces(t)
    lab = (x[t].mean(axis=1)[:, 0] > n / 2).astype(np.int32) if labels else None
    # inner faces constrained as well (never flipped)
    f = faces_of(t)
    key, inv, cnt = np.unique(f, axis=0, return_inverse=True, return_counts=True)
    inner = key[cnt == 2][::40]
    cons = np.vstack([hull, inner]).astype(np.int32)
    st_, topo = {}, {}
    out = optimize.improve(x, t, cons, labels=lab, work_dihedral=40, stats=st_, topology=topo)
    x2, t2 = out[0], out[1]
    assert st_["flips23"] + st_["edge_removals"] > 0     # the elements changed
    assert topo["neighbours"].shape == (len(t2), 4)
    np.testing.assert_array_equal(topo["neighbours"][:, _APEX], tet_neighbours(t2, len(x2)))
    np.testing.assert_allclose(topo["quality"], optimize.qualities(x2, t2), rtol=0, atol=1e-12)


def test_neighbours_given_give_the_same_result_and_wrong_ones_are_refused():
    # the classification's neighbours stand for the kernel's own: the same mesh comes out;
    # neighbours that are not the tets' (a swapped pair, one pointing to itself, one-sided)
    # are an InputError, not a corrupt mesh or a crash
    from freecad_fuzzymesh.core.conform import tet_neighbours
    from freecad_fuzzymesh.core.topology import TET_FACE_APEX as _APEX
    x, t, _ = kuhn_box(4, 0.3, seed=11)
    hull = hull_faces(t)
    nb = tet_neighbours(t, len(x))                  # TET_FACES order
    per_vertex = np.empty_like(nb)
    per_vertex[:, _APEX] = nb
    a = optimize.improve(x, t, hull, work_dihedral=40)
    b = optimize.improve(x, t, hull, work_dihedral=40, neighbours=per_vertex)
    np.testing.assert_array_equal(a[0], b[0])
    np.testing.assert_array_equal(a[1], b[1])
    inner = np.argwhere(per_vertex >= 0)
    r, c = inner[0]
    bad = []
    w = per_vertex.copy(); w[r, [c, (c + 1) % 4]] = w[r, [(c + 1) % 4, c]]; bad.append(w)
    w = per_vertex.copy(); w[r, c] = r; bad.append(w)
    w = per_vertex.copy(); w[r, c] = -1; bad.append(w)
    w = per_vertex.copy(); w[r, c] = len(t); bad.append(w)
    # an element given twice, each copy naming the other across every face
    x3 = np.array([[0, 0, 0], [1, 0, 0], [0, 1, 0], [0, 0, 1]], float)
    t3 = orient(x3, [[0, 1, 2, 3], [0, 1, 2, 3]])
    with pytest.raises(InputError, match="neighbours"):
        optimize.improve(x3, t3, None, neighbours=np.array([[1] * 4, [0] * 4], np.int32))
    for w in bad:
        if np.array_equal(w, per_vertex):
            continue
        with pytest.raises(InputError, match="neighbours"):
            optimize.improve(x, t, hull, neighbours=w)
    with pytest.raises(InputError, match="neighbours"):
        optimize.improve(x, t, hull, neighbours=per_vertex[:-1])
