# SPDX-License-Identifier: LGPL-2.1-or-later
"""A Hole picked on one rim edge refines the whole bore, by every way in: the scripting API
(the README's example as written), the document objects and the command line.

The measure: the median nearest-neighbour distance of the nodes within 1 mm of the bore
wall, at each end of the bore (z within 1 mm of 0 and of 10).  A Hole bound only to its rim
circle gives about 0.5 at the picked rim and about 1.5 at the other end.
"""
import json
import os
import subprocess
import sys

import numpy as np
import pytest
from scipy.spatial import cKDTree

import FreeCAD
import Part

import freecad_fuzzymesh as fm

ROOT = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
CENTRE, RADIUS, THICK = (50.0, 20.0), 5.0, 10.0
# spacing is node spacing (docs/patterns.md): the pattern's core spacing 0.5 is what the
# nearest-neighbour distance at the wall should be; 15 % is the spread the node generator
# leaves on a graded field (NN/h 1.02-1.04 in BENCHMARKS.md) plus the median's noise on a
# few hundred nodes
REL = 0.15


def plate():
    return Part.makeBox(100, 40, THICK).cut(
        Part.makeCylinder(RADIUS, THICK, FreeCAD.Vector(CENTRE[0], CENTRE[1], 0)))


def rim_edge_names(shape):
    """{z of the rim: "EdgeN"} of the two circular rim edges."""
    return {round(e.Curve.Center.z, 6): "Edge%d" % (i + 1) for i, e in enumerate(shape.Edges)
            if isinstance(e.Curve, Part.Circle)}


def bore_end_spacing(X):
    """{0: median NN distance at the bottom end of the bore, 10: at the top end}."""
    X = np.asarray(X, dtype=np.float64)
    d, _ = cKDTree(X).query(X, k=2)
    nn = d[:, 1]
    near = np.abs(np.hypot(X[:, 0] - CENTRE[0], X[:, 1] - CENTRE[1]) - RADIUS) < 1.0
    out = {}
    for z0 in (0.0, THICK):
        sel = near & (np.abs(X[:, 2] - z0) < 1.0)
        assert sel.sum() >= 10, "no nodes at the bore end z = %g" % z0
        out[z0] = float(np.median(nn[sel]))
    return out


def corner_nodes(mesh):
    return mesh.nodes[np.unique(mesh.corner_elements())]


def test_readme_example_refines_both_ends_of_the_bore():
    plate = Part.makeBox(100, 40, 10).cut(Part.makeCylinder(5, 10, FreeCAD.Vector(50, 20, 0)))
    hole = [e for e in plate.Edges if hasattr(e.Curve, "Radius")][0]
    mesh = fm.mesh_shape(
        plate,
        [fm.Uniform(spacing=4.0), fm.Hole(hole, spacing=0.5, extent=15.0)],
        kind="solid",
        order=2,
        smoothing=5,
        target_nodes=None,
        quads=False,
    )
    s = bore_end_spacing(corner_nodes(mesh))
    print("README example, picked rim at z = %g: bore ends %s" % (hole.Curve.Center.z, s))
    for z0, h in s.items():
        assert h == pytest.approx(0.5, rel=REL), (z0, s)


def test_document_objects_bind_a_rim_edge_pattern():
    """A NodePattern child on either rim edge with Depth 0, and a Hole given to make_mesh
    (kept as JSON in PatternsData): each refines both ends of the bore."""
    from freecad_fuzzymesh.app import patternobject as po
    doc = FreeCAD.newDocument("bind")
    try:
        part = doc.addObject("Part::Feature", "Plate")
        part.Shape = plate()
        rims = rim_edge_names(part.Shape)
        a = fm.make_mesh(doc, part, [fm.Uniform(4.0)], name="Child", order=1)
        po.make_pattern(doc, a, "Hole", (part, rims[0.0]), spacing=0.5, extent=15.0)
        b = fm.make_mesh(doc, part, [fm.Uniform(4.0),
                                     fm.Hole((part, rims[THICK]), spacing=0.5, extent=15.0)],
                         name="Data", order=1)
        doc.recompute()
        for obj in (a, b):
            assert obj.Status.startswith("ok"), obj.Status
            X = np.array([[v.x, v.y, v.z] for v in obj.FemMesh.Nodes.values()])
            s = bore_end_spacing(X)
            print("%s: bore ends %s" % (obj.Name, s))
            for z0, h in s.items():
                assert h == pytest.approx(0.5, rel=REL), (obj.Name, z0, s)
    finally:
        FreeCAD.closeDocument(doc.Name)


def read_inp_nodes(path):
    X, on = [], False
    for line in open(path):
        if line.startswith("*"):
            on = line.upper().startswith("*NODE") and "PRINT" not in line.upper() \
                and "FILE" not in line.upper()
            continue
        if on and line.strip():
            X.append([float(v) for v in line.split(",")[1:4]])
    return np.array(X)


def test_cli_binds_a_rim_edge_pattern(tmp_path):
    shape = plate()
    step = str(tmp_path / "plate.step")
    shape.exportStep(step)
    rims = rim_edge_names(Part.read(step))
    pats = str(tmp_path / "patterns.json")
    with open(pats, "w") as f:
        json.dump([{"type": "Hole", "anchor": rims[0.0], "spacing": 0.5, "extent": 15}], f)
    out = str(tmp_path / "plate.inp")
    r = subprocess.run([sys.executable, "-m", "freecad_fuzzymesh", "mesh", step, "--spacing",
                        "4", "--order", "1", "--patterns", pats, "-q", "-o", out], cwd=ROOT,
                       env=dict(os.environ, PYTHONPATH=ROOT), capture_output=True, text=True,
                       timeout=300)
    assert r.returncode == 0, r.stderr
    s = bore_end_spacing(read_inp_nodes(out))
    print("CLI, Hole on %s: bore ends %s" % (rims[0.0], s))
    for z0, h in s.items():
        assert h == pytest.approx(0.5, rel=REL), (z0, s)


def test_a_rim_edge_without_a_wall_stays_a_rim():
    """bind() leaves a Hole whose shape has no matching wall as the rim circle, and an
    explicit depth as given."""
    rim = [e for e in plate().Edges if isinstance(e.Curve, Part.Circle)][0]
    h = fm.Hole(rim, 0.5, 15.0)
    assert h.bind(Part.makeBox(10, 10, 10)).anchor.hl == 0
    assert fm.Hole(rim, 0.5, 15.0, depth=2.0).bind(plate()).anchor.hl == 2.0
