# SPDX-License-Identifier: LGPL-2.1-or-later
"""One row of docs/validation.md as a test: the stress concentration factor of a plate with a
hole from CalculiX on a FuzzyMesh mesh with a Hole pattern, within 2 % of Heywood's formula."""
import os
import shutil
import sys
import tempfile

import pytest

ROOT = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
sys.path.insert(0, os.path.join(ROOT, "bench"))
import validate_plate_hole as v  # noqa: E402


@pytest.mark.skipif(not (shutil.which("ccx") or os.path.exists("/usr/bin/ccx")),
                    reason="CalculiX (ccx) is not installed")
def test_hole_pattern_kt_within_two_percent():
    import freecad_fuzzymesh as fm
    shape = v.quarter_plate()
    rim = [e for e in shape.Edges if hasattr(e.Curve, "Radius")][0]
    # the Hole pattern alone, as in docs/validation.md (the geometry's pattern would give
    # the 2 mm plate two element layers through its thickness everywhere)
    mesh = fm.mesh_shape(shape, [fm.Uniform(3.0), fm.Hole(rim, spacing=0.8, extent=10.0,
                                                          depth=v.T)], order=2,
                         feature_size=False)
    work = tempfile.mkdtemp(prefix="fuzzymesh_kt_test_")
    try:
        kt, kt_mid, _ = v.solve(mesh, shape, work)
    finally:
        shutil.rmtree(work, ignore_errors=True)
    assert len(mesh.nodes) < 5000
    assert abs(kt / v.heywood() - 1) < 0.02, (kt, v.heywood())
    assert kt_mid >= kt
