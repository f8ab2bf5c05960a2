# SPDX-License-Identifier: LGPL-2.1-or-later
"""Property-based tests of the Delaunay kernels (hypothesis): the invariants of
test_delaunay.py on small random sets drawn from tiny integer grids -- so duplicates,
co-planar, co-linear and co-spherical subsets are frequent -- scaled by 1, 1e9, 1e-9 or an
arbitrary factor, and checked exhaustively with exact rationals.
"""
import numpy as np
import pytest

hypothesis = pytest.importorskip("hypothesis")
pytest.importorskip("scipy.spatial")   # the oracle's convex hull
from hypothesis import HealthCheck, given, settings, strategies as st  # noqa: E402

from freecad_fuzzymesh.core import delaunay  # noqa: E402

SETTINGS = settings(max_examples=60, deadline=None,
                    suppress_health_check=[HealthCheck.too_slow, HealthCheck.data_too_large])

scales = st.sampled_from([1.0, 1e9, 1e-9, 0.1, 3.0e5])
offsets = st.sampled_from([0.0, 0.5, 1e6])


def point_sets(dim, max_n):
    coord = st.integers(min_value=-3, max_value=3)
    return st.lists(st.tuples(*([coord] * dim)), min_size=0, max_size=max_n)


def check_all(points, tri, cells, oracle):
    dim = points.shape[1]
    affine = oracle.affine_dim_exact(points) if len(points) else -1
    if affine < dim:
        assert cells.shape == (0, dim + 1)
        return
    assert tri.check() == {"links": 0, "orientation": 0, "delaunay": 0, "hull": 0}
    for c in cells:                          # every element positively oriented, exactly
        assert oracle.orient_exact(points[c]) > 0
    for c in cells:                          # no point strictly inside a circumsphere
        inside = [oracle.insphere_exact(points[c], q) for j, q in enumerate(points) if j not in c]
        assert max(inside, default=-1) <= 0
    vol, hull = oracle.measures(points, cells)
    assert vol == pytest.approx(hull, rel=1e-9, abs=0)
    assert oracle.check_neighbors(cells, tri.neighbors()) == 0
    dup = tri.duplicates()
    used = np.zeros(len(points), dtype=bool)
    used[cells.ravel()] = True
    assert np.array_equal(used, dup < 0)
    k = np.flatnonzero(dup >= 0)
    assert np.array_equal(points[k], points[dup[k]])


@SETTINGS
@given(pts=point_sets(3, 28), scale=scales, offset=offsets)
def test_delaunay_3d_properties(pts, scale, offset, dl_oracle):
    p = (np.array(pts, dtype=float).reshape(-1, 3) + offset) * scale
    tri = delaunay.Delaunay3D(p)
    check_all(p, tri, tri.tetrahedra(), dl_oracle)
    assert len(delaunay.delaunay_3d(p)) == len(tri.tetrahedra())


@SETTINGS
@given(pts=point_sets(2, 40), scale=scales, offset=offsets)
def test_delaunay_2d_properties(pts, scale, offset, dl_oracle):
    p = (np.array(pts, dtype=float).reshape(-1, 2) + offset) * scale
    tri = delaunay.Delaunay2D(p)
    check_all(p, tri, tri.triangles(), dl_oracle)


@settings(max_examples=30, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(batches=st.lists(point_sets(3, 12), min_size=1, max_size=4), scale=scales)
def test_incremental_batches_3d(batches, scale, dl_oracle):
    """Inserting in batches gives a valid triangulation of all points given so far."""
    tri = delaunay.Delaunay3D()
    seen = []
    for b in batches:
        q = np.array(b, dtype=float).reshape(-1, 3) * scale
        tri.insert(q)
        seen.append(q)
    p = np.concatenate(seen)
    check_all(p, tri, tri.tetrahedra(), dl_oracle)


# arbitrary doubles, within the range the predicates assume (no underflow: see fm_predicates.h):
# zero or 1e-6 < |x| <= 1e3, drawn directly (a filter on st.floats rejects too many draws)
coord_f = st.one_of(st.just(0.0), st.floats(1e-6, 1e3, exclude_min=True),
                    st.floats(-1e3, -1e-6, exclude_max=True))


@settings(max_examples=40, deadline=None)
@given(pts=st.lists(st.tuples(coord_f, coord_f, coord_f), min_size=5, max_size=25))
def test_delaunay_3d_arbitrary_floats(pts, dl_oracle):
    p = np.array(pts, dtype=float)
    tri = delaunay.Delaunay3D(p)
    check_all(p, tri, tri.tetrahedra(), dl_oracle)
